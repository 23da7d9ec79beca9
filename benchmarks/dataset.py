"""Dataset build throughput and memory: simulation + PNG encoding + manifest, on the build's workers.

    python benchmarks/dataset.py [--quick] [--workers 2] [--kth-samples N]

Builds fresh datasets in a temp folder, each in a fresh process: the demo setting (128×128 crops,
L = 64 px) and the paper setting (640×640, L = 320 px) on the procedural source, and the paper preset
on the real KTH floors (``experiment=paper dataset=kth``) when ``../shared/data/kth_floorplans`` is
there. Every figure is measured wall-clock time of the build with ``workers`` worker processes (the
machine may be shared: ``cpu.loadavg_1m`` says how busy it was). Writes ``reports/bench/dataset.json``:

* ``samples_per_s_128`` / ``samples_per_s_640`` (``build_seconds_*``, ``samples_*``, ``maps_*``);
* ``paper_build_minutes``: the paper's 23,049 samples at the measured procedural 640 rate;
* ``paper_build_minutes_kth``: the paper preset on KTH — measured when ``--kth-samples`` is the
  preset's full count (``paper_build_minutes_kth_projected`` false), else the preset's sample
  target at the measured rate of ``kth_samples_built`` samples (true); null without the data;
* ``memory_mb.build_worker_<S>``: the largest peak RSS of the build's worker processes,
  ``memory_mb.build_main_<S>`` the peak RSS of the process that ran the build.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from hydra import compose, initialize_config_dir
from timing import in_fresh_process

from sensemap_bench.config import conf_dir
from sensemap_bench.data.builder import build_dataset
from sensemap_bench.hardware import cpu_summary

PAPER_SAMPLES = 23049  # paper Sec. 5.1: 23,049 crops
KTH_DIR = ROOT.parent / "shared" / "data" / "kth_floorplans"


def measure(overrides: list[str], workers: int, out_dir: str) -> dict:
    """One fresh build (run it through ``in_fresh_process``): wall time, samples, maps, PNG size."""
    logging.basicConfig(level=logging.WARNING)
    with initialize_config_dir(str(conf_dir()), version_base="1.3"):
        cfg = compose("config", overrides=[*overrides, f"dataset.workers={workers}", f"paths.datasets={out_dir}"])
    report = build_dataset(cfg, progress=False)
    size = sum(p.stat().st_size for p in report.path.rglob("*.png"))
    return {"samples": report.samples, "seconds": report.seconds, "maps": sum(report.maps.values()),
            "mb_per_1000": size / max(report.samples, 1) * 1000 / 1e6}


def preset_samples(overrides: list[str]) -> int:
    """Number of samples the dataset preset selected by ``overrides`` builds."""
    with initialize_config_dir(str(conf_dir()), version_base="1.3"):
        return int(compose("config", overrides=overrides).dataset.samples)


def run(overrides: list[str], workers: int, tmp: Path, tag: str, res: dict) -> dict:
    """Build the dataset for ``overrides`` in a fresh process with ``workers``; returns the build record, and
    writes its throughput and peak memory into ``res`` under keys ending in ``tag``."""
    r, mem = in_fresh_process(measure, overrides, workers, str(tmp / tag))
    res[f"samples_per_s_{tag}"] = round(r["samples"] / r["seconds"], 3)
    res[f"build_seconds_{tag}"] = round(r["seconds"], 1)
    res[f"samples_{tag}"], res[f"maps_{tag}"] = r["samples"], r["maps"]
    res[f"memory_mb.build_worker_{tag}"] = mem["children_peak_rss_mb"] if workers > 1 else None
    res[f"memory_mb.build_main_{tag}"] = mem["peak_rss_mb"]
    return r


def main(argv: list[str] | None = None) -> dict:
    """Run the dataset-build benchmark from the command line; returns the JSON record written."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small builds")
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    ap.add_argument("--kth-samples", type=int, default=None,
                    help="KTH build size (default: the paper preset's full count; --quick: 48)")
    ap.add_argument("--out", default=str(ROOT / "reports" / "bench" / "dataset.json"))
    args = ap.parse_args(argv)
    n128, n640 = (48, 24) if args.quick else (600, 240)
    res: dict = {"workers": args.workers, "quick": args.quick, "cpu": cpu_summary()}
    with tempfile.TemporaryDirectory(prefix="bench-dataset-") as tmp:
        run(["experiment=demo", "dataset=procedural", f"dataset.samples={n128}"], args.workers, Path(tmp), "128", res)
        r640 = run(["experiment=paper", "dataset=procedural", f"dataset.samples={n640}"], args.workers,
                   Path(tmp), "640", res)
        res["paper_build_minutes"] = round(PAPER_SAMPLES / (r640["samples"] / r640["seconds"]) / 60.0, 2)
        res["mb_per_1000_samples_640"] = round(r640["mb_per_1000"], 2)
        res["paper_build_minutes_kth"] = res["paper_build_minutes_kth_projected"] = None
        if KTH_DIR.is_dir():
            n = args.kth_samples or (48 if args.quick else None)
            extra = [f"dataset.samples={n}"] if n else []
            rk = run(["experiment=paper", "dataset=kth", *extra], args.workers, Path(tmp), "kth", res)
            # a full build's own count (it ends early when the floors give fewer crops), else the
            # preset's target count at the measured rate
            full = preset_samples(["experiment=paper", "dataset=kth"]) if n else rk["samples"]
            res["paper_build_minutes_kth"] = round(full / (rk["samples"] / rk["seconds"]) / 60.0, 2)
            res["paper_build_minutes_kth_projected"] = n is not None
            res["kth_samples_built"] = rk["samples"]
        else:
            res["paper_build_minutes_kth_missing"] = f"{KTH_DIR} not found"
    res["loadavg_1m_end"] = round(os.getloadavg()[0], 2)
    print(f"{'metric':<36}{'value':>14}")
    for k, v in res.items():
        print(f"{k:<36}{v!s:>14}")
    print(f"paper build target: <= 30 min ({'ok' if res['paper_build_minutes'] <= 30 else 'OVER'})")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=2, sort_keys=True) + "\n")
    return res


if __name__ == "__main__":
    main()
