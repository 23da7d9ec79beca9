"""End-to-end: the Hydra app's runs as MLflow sees them (issue 2 acceptance), in subprocesses."""

from __future__ import annotations

import signal
from pathlib import Path

import pytest
from mlflow.tracking import MlflowClient

from tests.helpers.app import (
    TEST_SEARCHPATH,
    run_app,
    search,
    start_app,
    wait_for_file,
)


def artifact_paths(client: MlflowClient, run_id: str, path: str | None = None) -> set[str]:
    out = set()
    for info in client.list_artifacts(run_id, path):
        out |= artifact_paths(client, run_id, info.path) if info.is_dir else {info.path}
    return out


def children_of(runs, parent_id):
    return runs[runs["tags.mlflow.parentRunId"] == parent_id].sort_values("tags.mlflow.runName")


# the smallest real task: layout statistics of a few procedural plans (no dataset, no training)
WORLD_STATS = [
    "task=world_stats",
    "~task.sources.houseexpo",
    "~task.sources.kth",
    "task.sources.procedural.n_plans=3",
]


@pytest.mark.slow
def test_multirun_makes_parent_and_one_child_per_job(store):
    out = run_app(["-m", *WORLD_STATS, "seed=3,4"], store.env, store.root)
    assert out.returncode == 0, out.stderr[-3000:]

    runs = search(store.uri)
    parents = runs[runs["tags.sensemap.role"] == "sweep"]
    assert len(parents) == 1 and len(runs) == 3, runs[["run_id", "status", "tags.mlflow.runName"]]
    parent = parents.iloc[0]
    assert parent.status == "FINISHED" and parent["tags.mlflow.runName"].startswith("sweep world_stats ")
    kids = children_of(runs, parent.run_id)
    assert list(kids["params.seed"]) == ["3", "4"]
    assert set(kids.status) == {"FINISHED"}
    # named from the task and the job number (seeded runs would repeat MLflow's random names)
    assert list(kids["tags.mlflow.runName"]) == ["world_stats #0", "world_stats #1"]
    assert set(kids["tags.sweep_id"]) == {parent["tags.sweep_id"]}
    assert set(kids["tags.task"]) == {"world_stats"}
    assert kids["tags.git_commit"].str.fullmatch(r"[0-9a-f]{40}").all(), kids["tags.git_commit"]
    assert set(kids["tags.git_dirty"]) <= {"true", "false"}
    assert set(kids["tags.package_version"]) != {"unknown"}
    assert list(kids["params.task.sources.procedural.n_plans"]) == ["3", "3"]
    assert list(kids["params.task.sources.procedural.seed"]) == ["3", "4"]  # interpolations resolved
    assert "params.task.sources.kth.root" not in kids or kids["params.task.sources.kth.root"].isna().all()
    assert list(kids["metrics.procedural.plans"]) == [3.0, 3.0]

    client = MlflowClient(store.uri)
    for run_id in kids.run_id:
        files = artifact_paths(client, run_id)
        assert {"config/config.yaml", "config/overrides.yaml", "world_stats.json"} <= files, files
        assert any(f.startswith("logs/") and f.endswith(".log") for f in files), files
        text = Path(client.download_artifacts(run_id, "config/config.yaml", str(store.root))).read_text()
        assert "name: world_stats" in text and "${" not in text
        overrides = Path(
            client.download_artifacts(run_id, "config/overrides.yaml", str(store.root))
        ).read_text()
        assert "task.sources.procedural.n_plans=3" in overrides


@pytest.mark.slow
def test_raising_job_ends_failed_with_traceback_and_others_finish(store):
    """Hydra runs every job of the batch, then re-raises the first failure (exit code 1)."""
    out = run_app(["-m", "task=sbtest_fail", "seed=0,1,2", TEST_SEARCHPATH], store.env, store.root)
    assert out.returncode == 1
    # the app prints the error as one line (the traceback is the run's artifact)
    (line,) = [line for line in out.stderr.splitlines() if "deliberate" in line]
    assert line.startswith("ValueError: sbtest deliberate failure for seed=1 (traceback: artifact")
    assert "Traceback" not in out.stderr

    runs = search(store.uri)  # the store is still readable
    parent = runs[runs["tags.sensemap.role"] == "sweep"].iloc[0]
    kids = children_of(runs, parent.run_id)
    assert dict(zip(kids["params.seed"], kids.status)) == {"0": "FINISHED", "1": "FAILED", "2": "FINISHED"}
    assert parent.status == "FAILED"
    assert "RUNNING" not in set(runs.status)

    client = MlflowClient(store.uri)
    failed = kids[kids.status == "FAILED"].run_id.iloc[0]
    path = client.download_artifacts(failed, "error/traceback.txt", str(store.root))
    text = Path(path).read_text()
    assert "Traceback" in text and "ValueError: sbtest deliberate failure for seed=1" in text
    # the finished siblings logged everything
    for run_id in kids[kids.status == "FINISHED"].run_id:
        assert len(client.get_metric_history(run_id, "loss")) == 3


@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_interrupted_run_ends_killed(store, tmp_path, signum):
    ready = tmp_path / "ready"
    app = start_app(
        ["-m", "task=sbtest_wait", f"task.ready_file={ready}", "seed=0,1", TEST_SEARCHPATH],
        store.env,
        store.root,
        tmp_path / "app.log",
    )
    wait_for_file(ready, 90, app.proc)
    app.signal(signum)
    rc = app.wait(60)
    assert rc != 0, app.output()[-2000:]

    runs = search(store.uri)
    statuses = dict(zip(runs["tags.mlflow.runName"].str.split(" ").str[0], runs.status))
    # job 0 was interrupted inside its run, job 1 never started; the sweep parent is closed too
    assert statuses.pop("sbtest_wait") == "KILLED", statuses
    assert len(statuses) == 1 and next(iter(statuses.values())) == "KILLED", statuses
