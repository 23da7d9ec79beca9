"""``task=stats``: the paper's Tables 1–3 for the configured dataset, beside the paper's values.

Writes ``dataset_stats.md``, ``dataset_stats.csv`` (long format: split, frame, table, row, statistic,
ours, paper and both as crop shares), ``dataset_counts.csv`` (per-sample counts) and
``dataset_contact_sheet.png`` under ``task.out_dir`` (``reports/<scale>/``), logs them and the headline
numbers to the run, and prints the Markdown.
"""

from __future__ import annotations

import logging
from pathlib import Path

from omegaconf import DictConfig

from sensemap_bench.data import dataset_stats, ensure_dataset
from sensemap_bench.data.identity import dataset_tags
from sensemap_bench.tracking.inputs import log_dataset
from sensemap_bench.tracking.run import TrackedRun

log = logging.getLogger(__name__)


def run(cfg: DictConfig, tracked: TrackedRun) -> dataset_stats.StatsResult:
    """Compute the dataset's per-category statistics (Tables 1-3) for each obstacle frame, write and log
    them."""
    root = ensure_dataset(cfg, progress=bool(cfg.task.get("progress", True)))
    out = Path(str(cfg.task.out_dir))
    out.mkdir(parents=True, exist_ok=True)
    frames = [int(f) for f in cfg.task.get("frames", [0])]
    counts = dataset_stats.collect_counts(root, frames=frames, workers=int(cfg.task.get("workers", 1) or 1),
                                  progress=bool(cfg.task.get("progress", True)),
                                  verify=bool(cfg.task.get("verify", False)))
    paper = dataset_stats.paper_values()
    result = dataset_stats.compute_tables(counts, paper)
    title = f"Dataset statistics: {root.name}"
    md = dataset_stats.markdown(result, title, paper)
    files = {
        "md": out / "dataset_stats.md",
        "csv": out / "dataset_stats.csv",
        "counts": out / "dataset_counts.csv",
    }
    files["md"].write_text(md + "\n")
    result.table.to_csv(files["csv"], index=False)
    counts.to_csv(files["counts"], index=False)
    n_sheet = int(cfg.task.get("contact_sheet", 8) or 0)
    if n_sheet:
        files["sheet"] = dataset_stats.contact_sheet(root, out / "dataset_contact_sheet.png", n=n_sheet)
    tracked.set_tags({**dataset_tags(cfg), "dataset_id": root.name, "dataset_path": str(root)})
    log_dataset(tracked, root, "statistics")
    tracked.log_metrics(dataset_stats.headline(result))
    for path in files.values():
        tracked.log_artifact(path, "stats")
    print(md)
    log.info("stats written to %s", out)
    return result
