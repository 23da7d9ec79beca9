"""Runs record their owning process; a later job marks RUNNING runs of dead owners KILLED (with the
reason); two identical resumable jobs never share a run or a checkpoint folder (a lock per config)."""

from __future__ import annotations

import signal
import socket
import subprocess
import sys

import pytest
from mlflow.tracking import MlflowClient

from sensemap_bench.tracking import owner as owners
from tests.faults.faults_helpers import (
    APP_TIMEOUT,
    METRICS,
    WAIT,
    failed_with,
    runs_of,
    statuses,
    unet_train_args,
)
from tests.helpers.app import REPO, run_app, start_app, wait_for_file
from tests.helpers.data import make_tiny_dataset
from tests.helpers.models import small_conf


def test_owner_of_this_process_is_alive():
    assert owners.owner_alive(owners.this_process().tags()) is True


def test_owner_that_exited_is_dead():
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    tags = {
        **owners.this_process().tags(),
        owners.TAG_PID: str(child.pid),
        owners.TAG_PROC_START: owners.proc_start(child.pid),
    }
    child.wait()
    assert owners.owner_alive(tags) is False


def test_reused_pid_is_not_the_owner():
    """Same pid, another start time (a later process got the number): the owner is gone."""
    tags = owners.this_process().tags()
    boot, ticks = tags[owners.TAG_PROC_START].split("/")
    assert owners.owner_alive({**tags, owners.TAG_PROC_START: f"{boot}/{int(ticks) - 100}"}) is False
    assert owners.owner_alive({**tags, owners.TAG_PROC_START: f"another-boot/{ticks}"}) is False


def test_owner_on_another_host_or_unrecorded_cannot_be_told():
    tags = owners.this_process().tags()
    assert owners.owner_alive({**tags, owners.TAG_HOST: socket.gethostname() + "-elsewhere"}) is None
    assert owners.owner_alive({}) is None


LOCK_AND_EXIT = (
    "import sys; from pathlib import Path; from sensemap_bench.tracking import owner;"
    "owner.job_lock(Path(sys.argv[1]), 'k1', 'train').__enter__()"
)


def test_job_lock_refuses_a_second_holder(tmp_path):
    with owners.job_lock(tmp_path, "k1", "train"):
        probe = subprocess.run(
            [sys.executable, "-c", LOCK_AND_EXIT, str(tmp_path)],
            capture_output=True,
            text=True,
            timeout=60,
            env={"PYTHONPATH": str(REPO)},
            check=False,
        )
        assert probe.returncode == 1 and "JobLocked: an identical train job" in probe.stderr
        assert f"process {__import__('os').getpid()} on" in probe.stderr
    with owners.job_lock(tmp_path, "k1", "train"):  # released on exit
        pass


@pytest.mark.slow
def test_sigkilled_run_is_marked_killed_by_the_next_job(store, tmp_path):
    ready = tmp_path / "ready"
    app = start_app([*WAIT, f"task.ready_file={ready}"], store.env, store.root, tmp_path / "app.log")
    wait_for_file(ready, 300, app.proc)
    app.signal(signal.SIGKILL)
    assert app.wait(120) == -signal.SIGKILL
    assert statuses(store.uri, "sbtest_wait") == ["RUNNING"]  # nobody could close it

    out = run_app(METRICS, store.env, store.root, timeout=APP_TIMEOUT)
    assert out.returncode == 0, out.stderr[-3000:]
    (killed,) = runs_of(store.uri, "sbtest_wait").itertuples()
    assert killed.status == "KILLED"
    reason = MlflowClient(store.uri).get_run(killed.run_id).data.tags[owners.TAG_KILLED_REASON]
    assert f"owner process {app.proc.pid} on {socket.gethostname()}" in reason
    assert statuses(store.uri, "sbtest_metrics") == ["FINISHED"]


@pytest.mark.slow
def test_a_live_jobs_run_is_left_alone(store, tmp_path):
    ready = tmp_path / "ready"
    app = start_app(
        [*WAIT, f"task.ready_file={ready}", "task.seconds=900"], store.env, store.root, tmp_path / "app.log"
    )
    try:
        wait_for_file(ready, 300, app.proc)
        out = run_app(METRICS, store.env, store.root, timeout=APP_TIMEOUT)
        assert out.returncode == 0, out.stderr[-3000:]
        assert statuses(store.uri, "sbtest_wait") == ["RUNNING"]
    finally:
        app.signal(signal.SIGTERM)
        app.wait(120)
    assert statuses(store.uri, "sbtest_wait") == ["KILLED"]


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_two_identical_train_commands_started_together(store, tmp_path):
    """One trains (one run, one checkpoint folder), the other stops at once naming the lock's holder."""
    dataset = make_tiny_dataset(tmp_path / "ds", n_train=8, n_test=2)
    conf = small_conf(tmp_path / "conf")
    args = unet_train_args(conf, store.root, dataset, 2)
    env = {**store.env, "OMP_NUM_THREADS": "1"}
    apps = [start_app(args, env, store.root, tmp_path / f"{i}.out", tmp_path / f"{i}.err") for i in range(2)]
    codes = sorted(app.wait(800) for app in apps)
    assert codes == [0, 1], [app.errors()[-2000:] for app in apps]
    (loser,) = [app for app in apps if app.proc.returncode == 1]
    winner = next(app for app in apps if app.proc.returncode == 0)
    failed_with(
        subprocess.CompletedProcess([], 1, loser.output(), loser.errors()),
        "an identical train job (same config, run key",
        f"process {winner.proc.pid} on",
    )
    assert statuses(store.uri, "train") == ["FINISHED"]
    assert len(list((store.root / "outputs" / "checkpoints").iterdir())) == 1
