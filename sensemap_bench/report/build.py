"""Build a study's report from the MLflow store and write it under ``reports/<study>/``.

Layout written (atomically: a temporary folder renamed into place, so a crashed build never leaves a
half-old, half-new report)::

    reports/<study>/report.md  report.html  report.tex  cells.csv  claims.json
                    tables/<table>.csv  tables/<table>.tex
                    figures/fig7_coverage.{png,svg}  figures/qualitative_*.png
"""

from __future__ import annotations

import dataclasses
import json
import logging
import re
import shutil
import tempfile
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

import pandas as pd

from sensemap_bench.report import cells, claims, figures, html_page, latex, markdown, paper, query, schema
from sensemap_bench.report.tables import (
    DEFAULT_UI_BASE,
    TableResult,
    build_stats_tables,
    build_table,
    check_stats,
    exploration_notes,
    exploration_rule_notes,
    predictor_notes,
)

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ReportSettings:
    """Where a report reads its runs (tracking store, experiment, study) and where it writes."""
    tracking_uri: str
    experiment: str
    study: str
    reports_dir: Path
    ui_base: str = DEFAULT_UI_BASE
    paper_values: Path | None = None
    qualitative: bool = True
    max_images: int = 8
    #: input side at which the claims' "lightweight" latency of the four models is measured in this
    #: run (None: not measured, that claim is not judged)
    claims_latency_px: int | None = None

    @property
    def out_dir(self) -> Path:
        """The study's report folder, ``reports_dir/study``."""
        return Path(self.reports_dir) / self.study


def natural_key(text: str) -> list:
    """Sort ``epoch_9.png`` before ``epoch_10.png``."""
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", text)]


def coverage_figure(tables: dict[str, TableResult], settings: ReportSettings, work: Path,
                    warnings: list[str]) -> cells.Figure | None:
    """Fig. 7 from the curve artifacts of the Table 6 runs; a run with a bad curve is left out."""
    bands, labels = {}, {}
    for r in tables[schema.FIGURE7_TABLE.id].rows:
        if r.run is None:
            continue
        explorer = r.row.filters.get("explorer", r.row.id)
        try:
            path = query.download_artifact(settings.tracking_uri, r.run.run_id, schema.CURVE_ARTIFACT,
                                           work / "curves" / r.run.run_id)
            if path is None:
                warnings.append(f"fig7/{r.row.id}: run {r.run.run_id} has no artifact {schema.CURVE_ARTIFACT}")
                continue
            time_s, curves = figures.read_curve(path, f"{schema.CURVE_ARTIFACT} of run {r.run.run_id}")
            bands[explorer] = figures.coverage_band(time_s, curves)
            labels[explorer] = r.row.label
        except (ValueError, OSError) as exc:
            warnings.append(f"fig7/{r.row.id}: curve skipped: {exc}")
    if not bands:
        return None
    fig = figures.plot_coverage(bands, labels)
    png, svg = figures.save(fig, work / "out" / "figures" / "fig7_coverage")
    runs = ", ".join(f"{labels[k]} {b.episodes} episodes" for k, b in bands.items())
    return cells.Figure("fig7", "Fig. 7: coverage ρ vs time", png,
                         f"Mean (line) and ±1 std over episodes (band); {runs}.", (svg,))


def image_run(r) -> str:
    """The run whose image artifacts show this row: an evaluate run's source training run."""
    return r.run.source_run_id or r.run.run_id


def qualitative_figure(tables: list[TableResult], images: tuple[str, str], name: str, title: str,
                       settings: ReportSettings, work: Path, warnings: list[str]) -> cells.Figure | None:
    """One PNG per selected run (``images`` = (artifact folder, "first" | "last")), stacked."""
    prefix, pick = images
    panels, seen = [], set()
    for t in tables:
        for r in t.rows:
            if r.run is None or len(panels) >= settings.max_images:
                continue
            run_id = image_run(r)
            if run_id in seen:
                continue
            seen.add(run_id)
            try:
                pngs = sorted(query.list_files(settings.tracking_uri, run_id, prefix), key=natural_key)
                if not pngs:
                    warnings.append(f"{name}/{r.row.id}: run {run_id} has no PNG under {prefix}/")
                    continue
                chosen = pngs[-1] if pick == "last" else pngs[0]
                path = query.download_artifact(settings.tracking_uri, run_id, chosen, work / "images" / run_id)
                if path is not None:
                    panels.append((f"{r.row.label}\n{run_id[:8]}: {Path(chosen).name}", figures.read_png(path)))
            except (ValueError, OSError, SyntaxError) as exc:
                warnings.append(f"{name}/{r.row.id}: image of run {run_id} skipped: {exc}")
    if not panels:
        return None
    fig = figures.qualitative_grid(panels)
    (png,) = figures.save(fig, work / "out" / "figures" / name, ("png",))
    return cells.Figure(name, title, png, f"{'Last' if pick == 'last' else 'First'} PNG under "
                         f"{prefix}/ of each run in the tables above.")


def stats_tables(frame: pd.DataFrame, settings: ReportSettings, work: Path) -> list[TableResult]:
    """Tables 1-3 from the newest FINISHED stats run of the study whose CSV artifact reads."""
    skipped: list[query.Skip] = []
    for _, run in query.candidates(frame, ("stats",), {}).iterrows():
        rid, status = run["run_id"], str(run["status"])
        if status != query.FINISHED:
            skipped.append(query.Skip("table1-3", "stats", rid, status, f"run status {status}"))
            continue
        try:
            path = query.download_artifact(settings.tracking_uri, rid, schema.STATS_ARTIFACT, work / "stats" / rid)
            if path is None:
                skipped.append(query.Skip("table1-3", "stats", rid, status, f"no artifact {schema.STATS_ARTIFACT}"))
                continue
            stats = check_stats(pd.read_csv(path), f"{schema.STATS_ARTIFACT} of run {rid}")
        except (ValueError, OSError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
            skipped.append(query.Skip("table1-3", "stats", rid, status, f"unreadable statistics: {exc}"))
            continue
        return build_stats_tables(run, stats, settings.study, settings.ui_base, tuple(skipped))
    return build_stats_tables(None, None, settings.study, settings.ui_base, tuple(skipped))


SAMPLES_SEEN = "train/samples_seen"  # logged by tasks/train.py


def samples_seen(tables: dict[str, TableResult], frame: pd.DataFrame) -> list[tuple[str, str, float | None]]:
    """(row label, run id, training samples seen) for each model row of Tables 4-5 with a run."""
    out, seen = [], set()
    col = f"metrics.{SAMPLES_SEEN}"
    for spec in (schema.TABLE4, schema.TABLE5):
        for r in tables[spec.id].rows:
            if r.run is None or r.run.run_id in seen:
                continue
            seen.add(r.run.run_id)
            value = None
            if col in frame:
                match = frame.loc[frame["run_id"] == r.run.run_id, col]
                value = None if match.empty or pd.isna(match.iloc[0]) else float(match.iloc[0])
            out.append((r.row.label, r.run.run_id, value))
    return out


def build_report(settings: ReportSettings, frame: pd.DataFrame | None = None) -> tuple[cells.Report, Path]:
    """Query, tabulate, draw and write the report; returns it and the folder it was written to."""
    values = paper.load(settings.paper_values)
    if frame is None:
        frame = query.load_runs(settings.tracking_uri, settings.experiment, settings.study)
    results = {spec.id: build_table(spec, frame, values, settings.study, settings.ui_base)
               for spec in schema.TABLES}
    t6 = results[schema.TABLE6.id]
    results[schema.TABLE6.id] = dataclasses.replace(
        t6, notes=t6.notes + exploration_notes(t6) + exploration_rule_notes(t6, frame) + predictor_notes(t6, frame))
    latency = claims.measure_latency(settings.claims_latency_px) if settings.claims_latency_px else None
    judged = claims.judge(results, frame, latency)
    settings.reports_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=settings.reports_dir, prefix=f".{settings.study}.") as tmp:
        work = Path(tmp)
        (work / "out").mkdir()
        dataset = stats_tables(frame, settings, work)
        warnings = skip_messages([s for t in (*dataset, *results.values()) for s in t.skipped])
        figs = [coverage_figure(results, settings, work, warnings)]
        if settings.qualitative:
            train = [t for t in results.values() if t.spec.task == "train"]
            explore = [results[schema.TABLE6.id]]
            figs.append(qualitative_figure(train, schema.TRAIN_IMAGES, "qualitative_prediction",
                                           "Figs. 4-5: ground truth | observation | prediction",
                                           settings, work, warnings))
            figs.append(qualitative_figure(explore, schema.EXPLORE_IMAGES, "qualitative_exploration",
                                           "Fig. 6: final maps per explorer (first episode)", settings, work,
                                           warnings))
        if figs[0] is None and any(r.run is not None for r in results[schema.TABLE6.id].rows):
            warnings.append(f"fig7: no coverage curve ({schema.CURVE_ARTIFACT}) in any Table 6 run")
        for w in warnings:
            log.warning("report %s: %s", settings.study, w)
        report = cells.Report(
            study=settings.study,
            generated=datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
            tracking_uri=settings.tracking_uri,
            paper_source=values.source or values.path,
            tables=(*dataset, *results.values()),
            figures=[f for f in figs if f is not None],
            warnings=warnings,
            claims=judged,
            samples_seen=samples_seen(results, frame),
        )
        write(report, work / "out")
        report.figures = [relocate(f, work / "out", settings.out_dir) for f in report.figures]
        replace_dir(work / "out", settings.out_dir)
    return report, settings.out_dir


def skip_messages(skips: list[query.Skip]) -> list[str]:
    """One line per skipped run (a run skipped by several tables is named once, with its cells)."""
    where: dict[tuple[str, str, str], list[str]] = {}
    for s in skips:
        where.setdefault((s.run_id, s.status, s.reason), []).append(f"{s.table}/{s.row}")
    return [f"skipped run {rid} ({status}): {reason} [{', '.join(cells)}]"
            for (rid, status, reason), cells in where.items()]


def relocate(fig: cells.Figure, old: Path, new: Path) -> cells.Figure:
    """``fig`` with its files' paths moved from folder ``old`` to folder ``new``."""
    move = lambda p: new / p.relative_to(old)
    return cells.Figure(fig.name, fig.title, move(fig.png), fig.caption, tuple(move(p) for p in fig.extra))


def write(report: cells.Report, out: Path) -> None:
    """Write every report format (Markdown, HTML, LaTeX, cells CSV, claims JSON, per-table CSVs) into
    ``out``."""
    (out / "tables").mkdir(parents=True, exist_ok=True)
    (out / "report.md").write_text(markdown.to_markdown(report))
    (out / "report.html").write_text(html_page.to_html(report))
    (out / "report.tex").write_text("\n".join(latex.latex_table(t) for t in report.tables))
    (out / "cells.csv").write_text(cells.to_csv(report.tables))
    (out / "claims.json").write_text(json.dumps({"study": report.study, "generated": report.generated,
                                                 "summary": claims.summary(report.claims),
                                                 "claims": [c.to_json() for c in report.claims]},
                                                indent=2, ensure_ascii=False) + "\n")
    for t in report.tables:
        (out / "tables" / f"{t.spec.id}.csv").write_text(cells.to_csv([t]))
        (out / "tables" / f"{t.spec.id}.tex").write_text(latex.latex_table(t))


def replace_dir(src: Path, dst: Path) -> None:
    """Move each entry of ``src`` into ``dst``, replacing the entry of the same name.

    Only the report's own entries are touched: other tasks write into ``reports/<study>/`` too (the
    stats task's ``dataset_stats.*``), and those files stay.
    """
    dst.mkdir(parents=True, exist_ok=True)
    for entry in sorted(src.iterdir()):
        target = dst / entry.name
        old = dst / f".{entry.name}.old"
        if old.exists():
            shutil.rmtree(old) if old.is_dir() else old.unlink()
        if target.exists():
            target.rename(old)
        entry.rename(target)
        if old.exists():
            shutil.rmtree(old) if old.is_dir() else old.unlink()
