"""Report build benchmark: wall time and peak memory of building one study's report.

    python benchmarks/report.py [--out reports/bench/report.json]

The store is the report tests' known MLflow store (``tests/helpers/report_store.py``: every Table 4/5
row but one, three explorers with coverage curves and final-map PNGs, training image grids, a stats
run, plus runs the report must skip), built in a temp folder; the ``demo`` study's report (Markdown,
HTML, LaTeX, CSV, figures) is then built in a fresh process. Keys: ``memory_mb.report_build`` (peak
RSS of that process), ``memory_mb.report_build_start`` (its RSS after imports), ``report_build_s``.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from timing import in_fresh_process

from sensemap_bench.hardware import cpu_summary


def build(uri: str, experiment: str, reports: str) -> dict:
    """Build the demo study's report (run it through ``in_fresh_process``)."""
    from sensemap_bench.report.build import ReportSettings, build_report

    t0 = time.perf_counter()
    report, out = build_report(ReportSettings(uri, experiment, "demo", Path(reports),
                                              paper_values=ROOT / "reports" / "paper_values.yaml"))
    return {"seconds": time.perf_counter() - t0, "rows": sum(len(t.rows) for t in report.tables),
            "files": sum(1 for p in Path(out).rglob("*") if p.is_file())}


def main(argv: list[str] | None = None) -> dict:
    """Run the report-build benchmark from the command line; returns the JSON record written."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "reports" / "bench" / "report.json"))
    args = ap.parse_args(argv)
    from tests.helpers.report_store import EXPERIMENT, build_store

    with tempfile.TemporaryDirectory(prefix="bench-report-") as tmp:
        store = build_store(Path(tmp) / "store")
        info, mem = in_fresh_process(build, store.uri, EXPERIMENT, str(Path(tmp) / "reports"))
    res = {"memory_mb.report_build": mem["peak_rss_mb"], "memory_mb.report_build_start": mem["start_rss_mb"],
           "report_build_s": round(info["seconds"], 2), "report_rows": info["rows"],
           "report_files": info["files"], "cpu": cpu_summary()}
    for k, v in res.items():
        print(f"{k:<30} {v}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=2, sort_keys=True) + "\n")
    return res


if __name__ == "__main__":
    main()
