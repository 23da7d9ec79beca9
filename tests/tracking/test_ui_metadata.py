"""What the MLflow UI shows of a run: experiment kind, run name, Dataset and Source columns (issue 17)."""

from __future__ import annotations

import json

from mlflow.tracking import MlflowClient
from omegaconf import OmegaConf

from sensemap_bench.data import layout
from sensemap_bench.tracking import provenance
from sensemap_bench.tracking.inputs import log_dataset
from sensemap_bench.tracking.run import run_name, tracked_run
from sensemap_bench.tracking.store import EXPERIMENT_KIND, EXPERIMENT_KIND_TAG


def test_run_names_say_task_choices_scale_and_job():
    choices = {"model": "unet", "loss": "mix", "dataset": "procedural", "explorer": "frontier"}
    assert run_name("train", choices, None, "demo") == "train unet+mix demo"
    assert run_name("train", choices, 3, "demo") == "train unet+mix demo #3"
    explore = {**choices, "explorer": "sensemap"}
    assert run_name("explore", explore, 0, "paper") == "explore sensemap+procedural paper #0"
    assert run_name("build_dataset", choices, None, "demo") == "build_dataset procedural demo"
    assert run_name("world_stats", choices, 1) == "world_stats #1"  # custom scale is left out
    assert run_name("report", {}, None, "demo") == "report demo"


def test_entry_point_and_source_tags(monkeypatch):
    monkeypatch.setattr("sys.argv", ["/x/sensemap_bench/__main__.py", "task=train"])
    assert provenance.entry_point() == "python -m sensemap_bench"
    monkeypatch.setattr("sys.argv", ["/venv/bin/sensemap-bench"])
    tags = provenance.mlflow_source_tags("a" * 40)
    assert tags["mlflow.source.name"] == "sensemap-bench" and tags["mlflow.source.type"] == "LOCAL"
    assert tags["mlflow.source.git.commit"] == "a" * 40 and tags["mlflow.user"]
    assert "mlflow.source.git.commit" not in provenance.mlflow_source_tags("unknown")


def dataset_folder(root, counts):
    records = [
        layout.SampleRecord(f"m_{split}_{k}.png", split, "synthetic", "m", 0, k, 0.0, 1.0, 0.1, 0.5, "h", "h")
        for split, n in counts.items()
        for k in range(n)
    ]
    root.mkdir(parents=True)
    layout.write_manifest(root / layout.MANIFEST, records)
    return root


def test_run_is_tagged_named_and_logs_its_dataset(store, tmp_path):
    cfg = OmegaConf.create(
        {
            "task": {"name": "train"},
            "seed": 0,
            "scale": "demo",
            "tracking": {"uri": store.uri, "experiment": "ui-meta", "artifact_root": str(tmp_path / "art")},
        }
    )
    ds = dataset_folder(tmp_path / "procedural-0123456789ab", {"train": 5, "test": 2})
    with tracked_run(cfg) as run:
        log_dataset(run, ds, "training")
    client = MlflowClient(store.uri)
    experiment = client.get_experiment_by_name("ui-meta")
    assert experiment.tags[EXPERIMENT_KIND_TAG] == EXPERIMENT_KIND == "custom_model_development"
    got = client.get_run(run.run_id)
    assert got.info.run_name == "train demo"  # no Hydra choices outside the app
    assert got.data.tags["mlflow.source.type"] == "LOCAL" and got.data.tags["mlflow.source.name"]
    assert got.data.tags["mlflow.source.git.commit"] == got.data.tags["git_commit"]
    (item,) = got.inputs.dataset_inputs
    assert item.dataset.name == "procedural-0123456789ab" and len(item.dataset.digest) == 12
    assert json.loads(item.dataset.profile) == {"samples": 7, "samples_test": 2, "samples_train": 5}
    assert ds.as_uri() in item.dataset.source and item.dataset.source_type == "local"
    assert {(t.key, t.value) for t in item.tags} == {("mlflow.data.context", "training")}


def test_an_existing_experiment_gets_the_kind_tag(store, tmp_path):
    client = MlflowClient(store.uri)
    client.create_experiment("old", artifact_location=(tmp_path / "art").as_uri())
    cfg = OmegaConf.create({"task": {"name": "stats"}, "tracking": {"uri": store.uri, "experiment": "old"}})
    with tracked_run(cfg):
        pass
    assert client.get_experiment_by_name("old").tags[EXPERIMENT_KIND_TAG] == EXPERIMENT_KIND
