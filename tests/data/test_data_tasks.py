"""End to end through the app: task=build_dataset, then task=stats (tables, CSV, sheet, MLflow)."""

from __future__ import annotations

import pandas as pd
import pytest

from sensemap_bench.data import layout
from tests.helpers.app import REPO, app_env, run_app

TINY = [
    "dataset.samples=12", "dataset.crop_size=32", "dataset.sample_every_k=3", "dataset.samples_per_episode=3",
    "dataset.source.n_plans=8", "dataset.source.kinds=[apartment]", "world.meters_per_pixel=0.125",
    "world.lidar.range_px=16", "world.lidar.beams=180", "scale=testscale",
    "dataset.starts_per_map=1",  # 3 crops a map: 12 samples span train and test maps (a build must serve both)
]


@pytest.mark.slow
def test_build_then_stats_through_the_app(tmp_path):
    env = app_env(tmp_path)
    common = [*TINY, f"tracking.uri=sqlite:///{tmp_path}/mlflow.db", f"paths.reports={tmp_path}/reports",
              f"paths.datasets={tmp_path}/datasets"]
    for task in ("build_dataset", "stats"):
        proc = run_app([f"task={task}", *common], env, REPO, timeout=600)
        assert proc.returncode == 0, proc.stderr[-3000:]
    assert "Table 3: coverage" in proc.stdout
    (dataset,) = [p for p in (tmp_path / "datasets").iterdir() if not p.name.startswith(".")]
    layout.validate_dataset(dataset)
    out = tmp_path / "reports" / "testscale"
    table = pd.read_csv(out / "dataset_stats.csv")
    assert set(table.frame) == {0, 2} and (table.paper.notna()).any()
    assert (out / "dataset_contact_sheet.png").stat().st_size > 1000

    from mlflow.tracking import MlflowClient

    client = MlflowClient(f"sqlite:///{tmp_path}/mlflow.db")
    runs = client.search_runs([e.experiment_id for e in client.search_experiments()])
    by_task = {r.data.tags.get("task"): r for r in runs}
    assert by_task["build_dataset"].data.metrics["samples"] == 12
    stats_run = by_task["stats"]
    assert 0 < stats_run.data.metrics["frame0/coverage_mean"] <= 1
    arts = {a.path for a in client.list_artifacts(stats_run.info.run_id, "stats")}
    assert "stats/dataset_stats.md" in arts
