"""The whole report from the known store: files, every format, self-contained HTML, warnings."""

from __future__ import annotations

import base64
import re
from pathlib import Path

import pandas as pd
import pytest

from sensemap_bench.report import cells, schema
from sensemap_bench.report.build import ReportSettings, build_report, natural_key
from tests.helpers.report_store import EXPERIMENT

REPO_PAPER = Path(__file__).resolve().parents[2] / "reports" / "paper_values.yaml"
UI = "http://ui.test:5000"


@pytest.fixture(scope="module")
def built(store, tmp_path_factory):
    reports = tmp_path_factory.mktemp("reports")
    settings = ReportSettings(store.uri, EXPERIMENT, "demo", reports, ui_base=UI, paper_values=REPO_PAPER)
    report, out = build_report(settings)
    return report, out


def test_files_written(built):
    report, out = built
    assert out.name == "demo"
    for name in ("report.md", "report.html", "report.tex", "cells.csv", "figures/fig7_coverage.png",
                 "figures/fig7_coverage.svg", "figures/qualitative_prediction.png",
                 "figures/qualitative_exploration.png"):
        assert (out / name).is_file(), name
    for spec in (*schema.STATS_TABLES, *schema.TABLES):
        assert (out / "tables" / f"{spec.id}.csv").is_file() and (out / "tables" / f"{spec.id}.tex").is_file()
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".")]  # temp folders cleaned up
    assert [f.name for f in report.figures] == ["fig7", "qualitative_prediction", "qualitative_exploration"]
    assert all(f.png.is_file() for f in report.figures)


def test_rebuild_replaces_old_outputs_and_keeps_other_tasks_files(store, tmp_path):
    settings = ReportSettings(store.uri, EXPERIMENT, "demo", tmp_path, paper_values=REPO_PAPER,
                              qualitative=False)
    (tmp_path / "demo" / "figures").mkdir(parents=True)
    (tmp_path / "demo" / "figures" / "stale.png").write_bytes(b"old")
    (tmp_path / "demo" / "dataset_stats.md").write_text("the stats task's")
    build_report(settings)
    assert (tmp_path / "demo" / "dataset_stats.md").read_text() == "the stats task's"
    assert not (tmp_path / "demo" / "figures" / "stale.png").exists()
    assert not (tmp_path / "demo" / "figures" / "qualitative_prediction.png").exists()


def test_csv_has_every_cell(built):
    report, out = built
    cells = pd.read_csv(out / "cells.csv", keep_default_na=False)
    assert len(cells) == sum(len(t.rows) * len(t.spec.columns) for t in report.tables)
    for t in report.tables:
        for r in t.rows:
            for c in t.spec.columns:
                line = cells[(cells.table == t.spec.id) & (cells.row == r.row.id) & (cells.column == c.id)]
                assert len(line) == 1
                got = line.iloc[0]
                cell = r.cells[c.id]
                assert (float(got.ours) if got.ours != "" else None) == cell.ours
                assert (float(got.paper) if got.paper != "" else None) == cell.paper
                assert got.run_id == (r.run.run_id if r.run else "")
                assert got.command == (r.command or "")
    fid = cells[(cells.table == "table4") & (cells.row == "unet/mix") & (cells.column == "fid")].iloc[0]
    assert str(fid.uncalibrated).lower() == "true" and fid.weights == "random"


def test_markdown_shows_cells_links_missing_and_skips(built, store):
    _, out = built
    md = (out / "report.md").read_text()
    run = store.ids["sensemapnet/mix"]
    assert f"[{run[:8]}]({UI}/#/experiments/{store.experiment_id}/runs/{run})" in md
    line = next(ln for ln in md.splitlines() if ln.startswith("| UNet + MSE |"))
    assert line.count("—") == 3 + 4  # three metrics, then run/dataset/scale/weights
    # every published value beside ours; the UNet hybrid conflict (Tables 4/5) marked and footnoted
    assert "| UNet + hybrid | 0.610 | 0.720 | 0.410† | 0.740‡ | 151.50† | 281.99‡ |" in md
    assert md.count("‡ The paper contradicts itself on UNet with the hybrid loss") == 2  # under Tables 4, 5
    assert "| UNet | 43.57 | 0.720 | 0.69" not in md or "0.690‡" in md
    assert "n/a" not in "\n".join(ln for ln in md.splitlines() if ln.startswith("| SenseMapLarge"))
    assert "random (uncalibrated)" in md and cells.UNCALIBRATED_NOTE in md
    assert "| SenseMapNet | 14.36 | 14.36 | 0.720 | 0.780 | 0.330 | 0.680 | 99.75 | 239.79 |" in md
    assert ("- `python -m sensemap_bench task=train experiment=demo model=unet loss=mse` "
            "(table4 / UNet + MSE; extra_prediction / UNet + MSE)") in md
    assert md.count("model=unet loss=mse`") == 1  # one line per command, naming every cell it fills
    for key in ("failed", "partial", "running"):
        assert store.ids[key] in md
    assert "![Fig. 7: coverage ρ vs time](figures/fig7_coverage.png)" in md
    # under Table 6: the Eq. 11/12 rule, M per explorer, and the episodes that hit a limit
    assert tables_rule_line(md).startswith("- ρ (Eq. 11): M = the observation map")
    assert "SenseMap: ρ on observation, RA on reconstruction" in md
    assert "SenseMap: observed_override=True, distance=path; SenseMapLarge: observed_override=True" in md
    assert ("Episodes that hit a limit (task.episode.max_time_s or max_steps) instead of finishing: "
            "Frontier-base 1 of 2, SenseMap 0 of 2, SenseMapLarge 0 of 2.") in md
    lama = store.ids["lama_fourier/lama"][:8]
    assert f"- no metric {schema.M_LATENCY} in the run: LaMa-Fourier ({lama})" in md  # said, not hidden


def tables_rule_line(md: str) -> str:
    return next(ln for ln in md.split("## Table 6")[1].splitlines() if ln.startswith("- ρ (Eq. 11)"))


def test_html_is_self_contained(built):
    report, out = built
    page = (out / "report.html").read_text()
    assert not re.search(r"<(script|link|iframe)\b", page)
    srcs = re.findall(r"src='([^']*)'", page)
    assert len(srcs) == len(report.figures) == page.count("<img")
    for src in srcs:
        assert src.startswith("data:image/png;base64,")
        assert base64.b64decode(src.split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"
    assert "url(" not in page  # no external CSS resources either
    assert "<span class='badge'>uncalibrated</span>" in page
    assert page.count("<table>") == len(report.tables) + bool(report.claims)  # the tables, then Claims
    assert "python -m sensemap_bench task=train experiment=demo model=unet loss=mse" in page


def test_latex_booktabs_rows_are_balanced(built):
    report, out = built
    for t in report.tables:
        tex = (out / "tables" / f"{t.spec.id}.tex").read_text()
        assert tex.count("\\toprule") == tex.count("\\midrule") == tex.count("\\bottomrule") == 1
        body = tex.split("\\midrule")[1].split("\\bottomrule")[0].strip().splitlines()
        assert len(body) == len(t.rows)
        per = 2 if t.spec.has_paper else 1
        assert all(line.count(" & ") == per * len(t.spec.columns) + 4 for line in body)
        assert tex.count("{") == tex.count("}")
    full = (out / "report.tex").read_text()
    assert "UNet + MSE & --- & 0.360" in full and "lama\\_fourier" not in full  # labels, not ids
    assert "0.740$^\\ddagger$" in full
    assert "0.410$^\\dagger$" in full
    assert f"\\href{{{UI}/\\#/experiments/" in full


def test_warnings_list_skipped_runs(built, store):
    report, _ = built
    text = "\n".join(report.warnings)
    for key in ("failed", "partial", "running"):
        assert store.ids[key] in text
    assert not [w for w in report.warnings if w.startswith("fig7")]


def test_broken_curve_is_skipped_with_a_warning(store, tmp_path):
    from mlflow.tracking import MlflowClient

    from tests.helpers.report_store import make_run

    client = MlflowClient(tracking_uri=store.uri)
    bad = tmp_path / "explore"
    bad.mkdir()
    (bad / "curves.csv").write_text("time_s,coverage\n0,0\n")
    rid = make_run(client, store.experiment_id, 1_900_000_000_000,
                   {"task": "explore", "scale": "broken", "explorer": "frontier", "dataset": "procedural"},
                   {schema.M_TIME: 1.0, schema.M_COVERAGE: 0.5, schema.M_RA: 0.5}, "FINISHED",
                   {"explore": bad / "curves.csv"})
    report, out = build_report(ReportSettings(store.uri, EXPERIMENT, "broken", tmp_path / "r",
                                              paper_values=REPO_PAPER))
    assert report.table("table6").row("frontier").run.run_id == rid
    assert any(rid in w and "episode columns ep0" in w for w in report.warnings)
    assert any(w.startswith("fig7: no coverage curve") for w in report.warnings)
    assert [f.name for f in report.figures] == []
    assert "sensemap_bench task=explore experiment=broken explorer=sensemap`" in (out / "report.md").read_text()


def test_natural_key_orders_epochs():
    names = ["images/epoch_10.png", "images/epoch_2.png", "images/epoch_9.png"]
    assert sorted(names, key=natural_key) == ["images/epoch_2.png", "images/epoch_9.png", "images/epoch_10.png"]


def test_number_formats():
    col = schema.Column("t", "T", "m", ".1f")
    cell = lambda p: cells.Cell(1.0, p)
    assert cells.paper_text(cell(2335.56), col) == "2335.56"  # published digits are kept
    assert cells.paper_text(cell(0.91), schema.Column("c", "C", "m", ".3f")) == "0.910"
    assert cells.paper_text(cell(None), col) == "n/a"
    assert cells.paper_text(cells.Cell(1.0, None, paper_note="not reported"), col) == "not reported"
    assert cells.paper_text(cells.Cell(1.0, 0.74, paper_mark="‡"), schema.Column("c", "C", "m", ".3f")) == "0.740‡"
    assert cells.paper_text(cell(2609427612.08), schema.Column("v", "V", "m", "auto")) == "2,609,427,612.08"
    assert [cells.number(v, "auto") for v in (107041.81, 47.93, 0.41)] == ["107,042", "47.93", "0.410"]


def test_scale_shows_a_disagreeing_tag(built):
    import dataclasses

    report, _ = built
    run = report.table("table4").row("unet/mix").run
    assert cells.scale_text(run) == "demo"
    assert cells.scale_text(dataclasses.replace(run, scale_tag="custom")) == "demo (tag custom)"
