"""Faults injected into the real app: SIGKILL mid dataset build; SIGKILL mid training + a corrupt checkpoint.

(Resume after a plain SIGKILL in training, and the failing job of a multirun, are tested in
tests/train/test_train_task.py and tests/tracking/test_tracking_app.py.)
"""

from __future__ import annotations

import signal
import time
from pathlib import Path

import pytest
import torch
from mlflow.tracking import MlflowClient

from sensemap_bench.data import layout
from tests.helpers.app import run_app, search, start_app
from tests.helpers.data import make_tiny_dataset
from tests.helpers.models import base_overrides, small_conf

BUILD = [
    "task=build_dataset", "task.progress=false", "dataset.samples=120", "dataset.crop_size=32",
    "dataset.sample_every_k=3", "dataset.samples_per_episode=3", "dataset.source.n_plans=20",
    "dataset.source.kinds=[apartment]", "world.meters_per_pixel=0.125", "world.lidar.range_px=16",
    "world.lidar.beams=180", "dataset.workers=1",
]  # fmt: skip


def wait_for(predicate, timeout: float, proc, what: str) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        if proc.poll() is not None:
            raise AssertionError(f"app exited ({proc.returncode}) before {what}")
        time.sleep(0.02)
    raise AssertionError(f"timed out waiting for {what}")


@pytest.mark.slow
@pytest.mark.timeout(240)
def test_sigkill_during_dataset_build_then_rerun_verifies(store, tmp_path):
    datasets = store.root / "data" / "datasets"

    def finished_shards():
        return [p for p in datasets.glob(".*.partial/shards/*") if not p.name.startswith(".tmp-")]

    app = start_app(BUILD, store.env, store.root, tmp_path / "build1.log")
    wait_for(lambda: len(finished_shards()) >= 2, 120, app.proc, "two finished shards")
    app.signal(signal.SIGKILL)
    assert app.wait(30) == -signal.SIGKILL
    partial = [p for p in datasets.iterdir() if p.name.endswith(".partial")]
    assert len(partial) == 1 and not [
        p for p in datasets.iterdir() if p.is_dir() and not p.name.startswith(".")
    ]
    kept = len(finished_shards())

    out = run_app(BUILD, store.env, store.root, timeout=180)
    assert out.returncode == 0, out.stderr[-3000:]
    (dataset,) = [p for p in datasets.iterdir() if p.is_dir() and not p.name.startswith(".")]
    assert not partial[0].exists()
    # every file on disk is listed in the manifest with a matching SHA-256, PNGs decode, pairs complete
    splits = layout.validate_dataset(dataset, check_hashes=True)
    assert sum(len(v) for v in splits.values()) == 120

    runs = search(store.uri).set_index("status")
    # the SIGKILLed job could not close its run: the rerun marked it KILLED (its owner is gone) and
    # reused the finished shards
    assert sorted(runs.index) == ["FINISHED", "KILLED"]
    assert f"owner process {app.proc.pid}" in runs.loc["KILLED", "tags.sensemap.killed_reason"]
    assert runs.loc["FINISHED", "metrics.shards_reused"] == kept >= 2


def train_args(root: Path, dataset: Path, conf: Path, epochs: int) -> list[str]:
    return [
        "-cp",
        str(conf),
        "model=unet",
        "loss=mse",
        *base_overrides(root, dataset, epochs, "faults"),
        "datamodule.batch_size=2",
        "evaluation.test.fid=false",
        "evaluation.test.lpips=false",
        "callbacks.tracking.grid_every=100",
    ]


def saved_epoch(path: Path) -> int | None:
    try:
        return int(torch.load(path, map_location="cpu", weights_only=False)["epoch"])
    except Exception:  # noqa: BLE001 - not (completely) written yet
        return None


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_sigkill_in_training_with_corrupt_last_checkpoint_falls_back_and_finishes(store, tmp_path):
    """SIGKILL after epoch >= 2, then truncate last.ckpt: the rerun names the bad file, resumes from the
    kept predecessor (one epoch earlier) into the same run, and finishes."""
    dataset = make_tiny_dataset(tmp_path / "ds", n_train=16, n_test=3)
    conf = small_conf(tmp_path / "conf")
    epochs = 6
    args = train_args(store.root, dataset, conf, epochs)
    env = {**store.env, "OMP_NUM_THREADS": "1"}
    ckpts = store.root / "outputs" / "checkpoints"

    app = start_app(args, env, store.root, tmp_path / "train1.log")
    last = []

    def two_epochs_saved():
        last[:] = list(ckpts.glob("*/last.ckpt"))
        return bool(last) and (saved_epoch(last[0]) or 0) >= 2

    wait_for(two_epochs_saved, 240, app.proc, "epoch 2's checkpoint")
    app.signal(signal.SIGKILL)
    app.wait(30)
    killed_at = saved_epoch(last[0])
    previous = last[0].with_name("last.prev.ckpt")
    assert previous.is_file() and saved_epoch(previous) == killed_at - 1
    last[0].write_bytes(last[0].read_bytes()[:4096])  # a torn write

    out = run_app(args, env, store.root, timeout=240)
    assert out.returncode == 0, out.stderr[-3000:]
    assert f"{last[0]}: unreadable checkpoint" in out.stdout + out.stderr
    assert "falling back to the previous checkpoint" in out.stdout + out.stderr
    assert (last[0].parent / "last.corrupt.ckpt").is_file()

    runs = search(store.uri, "faults")
    train = runs[runs["tags.task"] == "train"]
    assert len(train) == 1 and train.status.iloc[0] == "FINISHED"  # the same run, continued
    assert int(train["tags.resumed_from_epoch"].iloc[0]) == killed_at - 1
    history = MlflowClient(store.uri).get_metric_history(train.run_id.iloc[0], "train/loss")
    assert sorted({m.step for m in history}) == list(range(epochs))
