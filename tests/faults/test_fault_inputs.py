"""Bad files and run ids given to the explorer and the evaluator, and an unusable ROS map: one line
naming the key or the file (the full path: every ROS map is called ``map.yaml``)."""

from __future__ import annotations

import logging
import random

import cv2
import numpy as np
import pytest
import torch
from mlflow.tracking import MlflowClient

from sensemap_bench.data.simulate import MapJob, SimSettings, simulate_map
from sensemap_bench.explore.predictor import load_predictor
from sensemap_bench.explore.predictor_choice import check_predictor_run
from sensemap_bench.world.rosmap import load_rosmap
from tests.faults.faults_helpers import APP_TIMEOUT, failed_with, statuses
from tests.helpers.app import run_app

EXPLORE = [
    "task=explore",
    "explorer=sensemap",
    "task.maps=1",
    "task.starts=1",
    "task.workers=2",
    "task.progress=false",
    "dataset.source.kinds=[apartment]",
]


@pytest.fixture(params=["random_bytes", "truncated"])
def bad_checkpoint(request, tmp_path):
    path = tmp_path / f"{request.param}.ckpt"
    if request.param == "random_bytes":
        path.write_bytes(random.Random(0).randbytes(4096))  # seeded: the same bytes every run
    else:
        torch.save({"state_dict": {"model.w": torch.zeros(64, 64)}, "hyper_parameters": {}}, path)
        path.write_bytes(path.read_bytes()[:1500])
    return path


def test_bad_checkpoint_names_the_file(bad_checkpoint):
    with pytest.raises(ValueError) as err:
        load_predictor(checkpoint=bad_checkpoint)
    assert str(err.value).startswith(f"load_predictor: {bad_checkpoint} is not a readable checkpoint")
    assert "\n" not in str(err.value)


def test_unknown_predictor_run_names_key_and_store(store):
    with pytest.raises(ValueError) as err:
        check_predictor_run("nope", store.uri)
    assert str(err.value).startswith(f"explorer.predictor.run_id='nope': no such MLflow run in {store.uri} (")


def non_training_run(uri: str) -> str:
    client = MlflowClient(uri)
    exp = client.get_experiment_by_name("sensemap-bench") or client.get_experiment(
        client.create_experiment("sensemap-bench")
    )
    run = client.create_run(exp.experiment_id, tags={"task": "build_dataset"})
    client.set_terminated(run.info.run_id)
    return run.info.run_id


def test_predictor_run_that_is_not_a_training_run(store):
    run_id = non_training_run(store.uri)
    with pytest.raises(
        ValueError, match=f"run_id='{run_id}': run is a build_dataset run, not a training run"
    ):
        check_predictor_run(run_id, store.uri)


def test_one_pixel_ros_map_warning_names_the_file(tmp_path, caplog, compose):
    folder = tmp_path / "rosmaps" / "lab_b"
    folder.mkdir(parents=True)
    cv2.imwrite(str(folder / "map.pgm"), np.full((1, 1), 254, np.uint8))
    (folder / "map.yaml").write_text("image: map.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    cfg = compose("dataset=rosmap", "dataset.crop_size=32")
    job = MapJob(0, "rosmap", "map", load_rosmap(folder / "map.yaml"))
    with caplog.at_level(logging.WARNING):
        samples, meta = simulate_map(job, SimSettings.from_cfg(cfg))
    assert samples == [] and meta["skipped"] == "no start cell"
    (line,) = [r.getMessage() for r in caplog.records if "no valid start cell" in r.getMessage()]
    assert str(folder / "map.yaml") in line


@pytest.mark.slow
def test_bad_checkpoint_through_the_app(store, bad_checkpoint):
    """Met in a pool worker's initializer (2 workers): the worker's own error, not a hang or a
    BrokenProcessPool."""
    out = run_app(
        [*EXPLORE, f"explorer.predictor.checkpoint={bad_checkpoint}"],
        store.env,
        store.root,
        timeout=APP_TIMEOUT,
    )
    failed_with(out, f"{bad_checkpoint} is not a readable checkpoint")
    assert statuses(store.uri, "explore") == ["FAILED"]


@pytest.mark.slow
def test_unknown_predictor_run_through_the_app(store):
    out = run_app([*EXPLORE, "explorer.predictor.run_id=nope"], store.env, store.root, timeout=APP_TIMEOUT)
    failed_with(out, "explorer.predictor.run_id='nope': no such MLflow run in")
    assert statuses(store.uri, "explore") == ["FAILED"]


@pytest.mark.slow
def test_evaluate_a_non_training_run_through_the_app(store):
    run_id = non_training_run(store.uri)
    out = run_app(
        ["task=evaluate", f"run_id={run_id}", "++pretrained=false"],
        store.env,
        store.root,
        timeout=APP_TIMEOUT,
    )
    failed_with(out, f"run_id={run_id}: a build_dataset run, not a training run")
    assert statuses(store.uri, "evaluate") == ["FAILED"]
