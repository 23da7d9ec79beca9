"""Ctrl-C (SIGINT) and SIGTERM to a running job: its run ends KILLED, one line says so, and the exit
code is 128 + the signal (130, 143), so a scheduler tells pre-emption from failure. Real signals to
real app processes (their whole process group, as a terminal's Ctrl-C or a scheduler's kill does)."""

from __future__ import annotations

import signal

import pytest
import torch

from tests.faults.faults_helpers import WAIT, one_line, runs_of, unet_train_args, wait_until
from tests.helpers.app import start_app, wait_for_file
from tests.helpers.data import make_tiny_dataset
from tests.helpers.models import small_conf

CASES = [(signal.SIGINT, 130), (signal.SIGTERM, 143)]


@pytest.mark.slow
@pytest.mark.parametrize(("signum", "code"), CASES, ids=["SIGINT", "SIGTERM"])
def test_signal_inside_a_job_ends_its_run_killed(store, tmp_path, signum, code):
    ready = tmp_path / "ready"
    app = start_app([*WAIT, f"task.ready_file={ready}"], store.env, store.root, tmp_path / "app.log")
    wait_for_file(ready, 300, app.proc)
    app.signal(signum)
    assert app.wait(120) == code, app.output()[-3000:]
    line = one_line(app.output(), "Interrupted by", signal.Signals(signum).name)
    (run,) = runs_of(store.uri, "sbtest_wait").itertuples()
    assert run.status == "KILLED" and run.run_id in line and "ended KILLED" in line


def saved_epoch(path) -> int | None:
    try:
        return int(torch.load(path, map_location="cpu", weights_only=False)["epoch"])
    except Exception:  # noqa: BLE001 - not (completely) written yet
        return None


@pytest.mark.slow
@pytest.mark.timeout(900)
@pytest.mark.parametrize(("signum", "code"), CASES, ids=["SIGINT", "SIGTERM"])
def test_signal_during_training(store, tmp_path, signum, code):
    """Mid-fit (Lightning turns Ctrl-C into SystemExit(1) of its own): KILLED, 130/143, one line that
    says the same command resumes; and it does, into the same run."""
    dataset = make_tiny_dataset(tmp_path / "ds", n_train=24, n_test=2)
    conf = small_conf(tmp_path / "conf")
    args = unet_train_args(conf, store.root, dataset, 40)
    env = {**store.env, "OMP_NUM_THREADS": "1"}
    app = start_app(args, env, store.root, tmp_path / "train.log")
    ckpts = store.root / "outputs" / "checkpoints"
    wait_until(
        lambda: any(saved_epoch(p) is not None for p in ckpts.glob("*/last.ckpt")),
        600,
        app.proc,
        "the first epoch's checkpoint",
    )
    app.signal(signum)
    assert app.wait(180) == code, app.output()[-3000:]
    out = app.output()
    assert "Traceback" not in out, out[-3000:]
    line = one_line(out, "Interrupted by", signal.Signals(signum).name)
    (run,) = runs_of(store.uri, "train").itertuples()
    assert run.status == "KILLED" and run.run_id in line and "the same command resumes it" in line
