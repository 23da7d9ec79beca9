"""``task=report`` through the Hydra app: reports per study, logged as artifacts of a report run."""

from __future__ import annotations

import pytest
from mlflow.tracking import MlflowClient

from sensemap_bench.app import run_task
from tests.helpers.report_store import EXPERIMENT


def report_runs(uri: str):
    client = MlflowClient(tracking_uri=uri)
    exp = client.get_experiment_by_name(EXPERIMENT)
    return client, client.search_runs([exp.experiment_id], "tags.task = 'report'",
                                      order_by=["attributes.start_time DESC"])


def artifact_files(client, run_id, path=None):
    out = set()
    for f in client.list_artifacts(run_id, path):
        out |= artifact_files(client, run_id, f.path) if f.is_dir else {f.path}
    return out


@pytest.mark.slow
def test_report_task_reports_every_study(store, tmp_path, monkeypatch, compose):
    monkeypatch.setenv("SENSEMAP_ROOT", str(tmp_path))
    cfg = compose("task=report", f"tracking.uri={store.uri}", "task.qualitative=false", "task.claims_latency_px=32")
    written = run_task(cfg)
    assert set(written) >= {"demo", "paper"}
    assert written["demo"] == tmp_path / "reports" / "demo"
    assert (tmp_path / "reports" / "demo" / "report.html").is_file()
    assert "0.990" in (tmp_path / "reports" / "paper" / "report.md").read_text()  # the paper-scale run
    client, runs = report_runs(store.uri)
    run = runs[0]
    assert run.info.status == "FINISHED"
    files = artifact_files(client, run.info.run_id, "report")
    assert {"report/demo/report.html", "report/demo/report.md", "report/demo/cells.csv",
            "report/demo/figures/fig7_coverage.png", "report/paper/report.tex"} <= files
    assert set(run.data.tags["report.studies"].split(",")) == set(written)
    assert run.data.metrics["report.rows_missing"] >= 1


@pytest.mark.slow
def test_make_report_command(made_report):
    """What ``make report`` runs, in a subprocess, on the known store, for one study."""
    assert made_report.returncode == 0, made_report.stderr[-3000:]
    assert sorted(p.name for p in (made_report.root / "reports").iterdir()) == ["demo"]
    md = (made_report.root / "reports" / "demo" / "report.md").read_text()
    assert "python -m sensemap_bench task=train experiment=demo model=unet loss=mse" in md
    assert "missing unet" not in made_report.stderr
