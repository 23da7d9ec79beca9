"""``task=build_dataset``: build (or find) the configured dataset and log what was built."""

from __future__ import annotations

import logging

from omegaconf import DictConfig

from sensemap_bench.data import layout
from sensemap_bench.data.builder import BuildReport, build_dataset, check_report_splits
from sensemap_bench.data.identity import dataset_tags
from sensemap_bench.tracking.inputs import log_dataset
from sensemap_bench.tracking.run import TrackedRun

log = logging.getLogger(__name__)


def run(cfg: DictConfig, tracked: TrackedRun) -> BuildReport:
    """Build (or reuse) and validate the dataset ``cfg`` describes, logging its identity and build figures to
    ``tracked``."""
    report = build_dataset(cfg, progress=bool(cfg.task.get("progress", True)), require_splits=True)
    check_report_splits(report, cfg)  # also a dataset built before, by a build that did not check
    if cfg.task.get("validate", True):
        layout.validate_dataset(report.path)
    tracked.set_tags({**dataset_tags(cfg), "dataset_id": report.dataset_id, "dataset_path": str(report.path)})
    log_dataset(tracked, report.path, "build")
    tracked.log_metrics({
        "samples": report.samples, "samples_train": report.train, "samples_test": report.test,
        "maps_train": report.maps.get("train", 0), "maps_test": report.maps.get("test", 0),
        "build_seconds": report.seconds, "shards_reused": report.shards_reused,
        **({"samples_per_s": report.samples_per_s} if report.built else {}),
    })
    for name in (layout.MANIFEST, layout.CONFIG):
        if (report.path / name).is_file():
            tracked.log_artifact(report.path / name, "dataset")
    state = "built" if report.built else "already there"
    print(f"dataset {report.dataset_id} ({state}): {report.path}\n"
          f"  {report.samples} samples: train {report.train} ({report.maps.get('train', 0)} maps), "
          f"test {report.test} ({report.maps.get('test', 0)} maps); {report.seconds:.1f} s")
    return report
