"""``task=report`` (``make report``): each study's report under ``reports/<study>/``, also logged as
artifacts ``report/<study>/...`` of this run.

Which studies: ``task.study`` when given; else the preset's (``experiment=demo`` → ``demo``); else every
study with train/explore/stats runs in the store. See ``sensemap_bench.report`` for what a report holds.
"""

from __future__ import annotations

import logging
from pathlib import Path

from omegaconf import DictConfig

from sensemap_bench.report import query
from sensemap_bench.report.build import ReportSettings, build_report
from sensemap_bench.tracking.provenance import hydra_choices
from sensemap_bench.tracking.run import TrackedRun, tracking_settings

log = logging.getLogger(__name__)


def studies_to_report(cfg: DictConfig, uri: str, experiment: str) -> list[str]:
    """``task.study`` if set, else the preset's scale, else every study present in the store."""
    if cfg.task.get("study"):
        return [str(cfg.task.study)]
    scale = str(cfg.get("scale", "custom"))
    if scale != "custom":
        return [scale]
    preset = hydra_choices().get("experiment")
    if preset and preset not in ("null", "None"):
        return [preset]  # experiment=<preset> names the study even when its scale did not apply
    found = query.studies(query.load_runs(uri, experiment))
    if not found:
        log.warning("no train/explore/stats runs in %s (experiment %s): nothing to report", uri, experiment)
    return found


def run(cfg: DictConfig, tracked_run: TrackedRun) -> dict[str, Path]:
    """Build the report of each configured study from the tracking store; returns the written files by name."""
    uri, experiment, _ = tracking_settings(cfg)
    written: dict[str, Path] = {}
    totals = {"rows": 0, "rows_missing": 0, "warnings": 0}
    for study in studies_to_report(cfg, uri, experiment):
        settings = ReportSettings(
            tracking_uri=uri,
            experiment=experiment,
            study=study,
            reports_dir=Path(cfg.task.reports_dir),
            ui_base=str(cfg.task.ui_base),
            paper_values=Path(cfg.task.paper_values) if cfg.task.get("paper_values") else None,
            qualitative=bool(cfg.task.get("qualitative", True)),
            max_images=int(cfg.task.get("max_images", 8)),
            claims_latency_px=(int(cfg.task.get("claims_latency_px") or 640)
                               if cfg.task.get("claims_latency", True) else None),
        )
        report, out_dir = build_report(settings)
        tracked_run.log_artifacts(out_dir, f"report/{study}")
        rows = sum(len(t.rows) for t in report.tables)
        missing = len(report.missing_commands)
        totals["rows"] += rows
        totals["rows_missing"] += missing
        totals["warnings"] += len(report.warnings)
        log.info("report %s: %d/%d rows filled, %d warnings -> %s", study, rows - missing, rows,
                 len(report.warnings), out_dir / "report.html")
        for cmd, cells in report.commands:
            log.info("  to fill %s: %s", "; ".join(cells), cmd)
        written[study] = out_dir
    tracked_run.set_tags({"report.studies": ",".join(written) or "none"})
    tracked_run.log_metrics({f"report.{k}": v for k, v in totals.items()})
    return written
