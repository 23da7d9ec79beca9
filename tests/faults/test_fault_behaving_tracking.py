"""Stores, runs, weights and files a job is pointed at that cannot serve it, met by the app's real
``main`` (in-process): exit 1, one line naming the URI, run, file or key, and the job's run FAILED
(or, where the store itself cannot be used, no run anywhere).

Behaving cases tested elsewhere: unreachable servers (tests/tracking/test_tracking_cli.py), a bad
checkpoint file or predictor run and a non-training run to evaluate (tests/faults/test_fault_inputs.py).
"""

from __future__ import annotations

import random

import pytest
from mlflow.tracking import MlflowClient

from sensemap_bench.metrics import backbones
from tests.faults.faults_helpers import app_in_process, job_failed, one_line, run_status, statuses
from tests.helpers.data import make_tiny_dataset

EXPLORE = ["task=explore", "task.maps=1", "task.starts=1", "task.workers=1", "task.progress=false",
           "dataset.source.kinds=[apartment]"]


@pytest.mark.slow
def test_unsupported_tracking_uri(store, monkeypatch, capsys):
    res = app_in_process(["task=world_stats", "tracking.uri=foo://bar"], store, monkeypatch, capsys)
    assert res.code == 1, res.stderr
    line = one_line(res.stderr, "MLflow tracking URI 'foo://bar' cannot be used: ")
    assert "unsupported URI 'foo://bar'" in line
    assert statuses(store.uri) == []  # nothing went to the default store either


@pytest.mark.slow
def test_evaluate_an_unknown_run(store, monkeypatch, capsys):
    res = app_in_process(["task=evaluate", "run_id=nope", "++pretrained=false"], store, monkeypatch, capsys)
    run_id = job_failed(res, "EvaluateError", f"run_id=nope: no such MLflow run at {store.uri} (Run with id=nope not")
    assert run_status(store.uri, run_id) == "FAILED" and statuses(store.uri) == ["FAILED"]


@pytest.mark.slow
def test_evaluate_a_training_run_that_left_no_checkpoint(store, monkeypatch, capsys):
    """A training run that failed before its first checkpoint: its config is there, no weights."""
    client = MlflowClient(store.uri)
    exp = client.create_experiment("sensemap-bench")
    source = client.create_run(exp, tags={"task": "train"}).info.run_id
    client.log_text(source, "model: {name: unet}\nseed: 0\n", "config/config.yaml")
    client.set_terminated(source, "FAILED")
    res = app_in_process(["task=evaluate", f"run_id={source}", "++pretrained=false"], store, monkeypatch, capsys)
    run_id = job_failed(
        res, "EvaluateError",
        f"run {source}: no checkpoint artifact checkpoints/best.ckpt and no local file (no checkpoint_dir tag)",
    )
    assert run_status(store.uri, run_id) == "FAILED" and statuses(store.uri) == ["FAILED", "FAILED"]


#: backbone -> the overrides that make a training need it and only it
NEEDS = {
    backbones.VGG16: ["loss=mix", "evaluation.test.lpips=false", "evaluation.test.fid=false"],
    backbones.ALEXNET: ["loss=mse", "evaluation.test.lpips=true", "evaluation.test.fid=false"],
    backbones.FID_INCEPTION: ["loss=mse", "evaluation.test.lpips=false", "evaluation.test.fid=true"],
}


@pytest.mark.slow
@pytest.mark.parametrize("name", list(NEEDS))
def test_missing_pretrained_weights(name, store, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("TORCH_HOME", str(tmp_path / "torch"))
    args = ["task=train", "model=unet", "pretrained=true", f"++dataset.root={tmp_path / 'unused'}", *NEEDS[name]]
    res = app_in_process(args, store, monkeypatch, capsys)
    folder = tmp_path / "torch" / "hub" / "checkpoints"
    run_id = job_failed(
        res, "MissingWeightsError", f"missing pretrained weights {backbones.WEIGHT_FILES[name]} ("
    )
    line = one_line(res.stderr, f"put the file(s) in {folder}/ (nothing is downloaded), or set pretrained=false")
    assert [w for w in backbones.WEIGHT_FILES.values() if w in line] == [backbones.WEIGHT_FILES[name]]
    assert run_status(store.uri, run_id) == "FAILED" and statuses(store.uri) == ["FAILED"]


@pytest.mark.slow
def test_corrupt_pretrained_weights(store, tmp_path, monkeypatch, capsys):
    folder = tmp_path / "torch" / "hub" / "checkpoints"
    folder.mkdir(parents=True)
    bad = folder / backbones.WEIGHT_FILES[backbones.VGG16]
    # seeded noise: os.urandom made torch.load fail with IndexError/KeyError instead of UnpicklingError in
    # about 1 run in 11 (measured over 300 draws), and this test failed in CI
    bad.write_bytes(random.Random(0).randbytes(4096))
    monkeypatch.setenv("TORCH_HOME", str(tmp_path / "torch"))
    dataset = make_tiny_dataset(tmp_path / "ds", n_train=4, n_test=2)
    args = ["task=train", "model=unet", "pretrained=true", f"++dataset.root={dataset}", *NEEDS[backbones.VGG16],
            "datamodule.batch_size=2"]
    res = app_in_process(args, store, monkeypatch, capsys)
    run_id = job_failed(res, "ValueError", f"{bad}: cannot read as a torch state dict (UnpicklingError: ")
    assert one_line(res.stderr, f"{bad}: cannot read").endswith(f"(building loss) (traceback: artifact "
                                                                 f"error/traceback.txt of MLflow run {run_id})")
    assert run_status(store.uri, run_id) == "FAILED" and statuses(store.uri) == ["FAILED"]


@pytest.mark.slow
def test_explore_with_a_checkpoint_that_does_not_exist(store, tmp_path, monkeypatch, capsys):
    missing = tmp_path / "no_such.ckpt"
    args = [*EXPLORE, "explorer=sensemap", f"explorer.predictor.checkpoint={missing}"]
    res = app_in_process(args, store, monkeypatch, capsys)
    run_id = job_failed(res, "FileNotFoundError", f"explorer.predictor.checkpoint: {missing} is not a file")
    assert run_status(store.uri, run_id) == "FAILED" and statuses(store.uri) == ["FAILED"]


@pytest.mark.slow
def test_explore_with_a_starts_file_without_its_header(store, tmp_path, monkeypatch, capsys):
    starts = tmp_path / "starts.csv"
    starts.write_text("map,x,y\nfoo,1,2\n")
    res = app_in_process([*EXPLORE, f"task.starts_file={starts}"], store, monkeypatch, capsys)
    run_id = job_failed(
        res, "ValueError",
        f"task.starts_file: {starts}, line 1: header ['map', 'x', 'y']: expected map_id and one of x_m,y_m",
    )
    assert run_status(store.uri, run_id) == "FAILED" and statuses(store.uri) == ["FAILED"]
