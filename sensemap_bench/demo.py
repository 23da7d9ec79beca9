"""``make demo``: the whole study at demo scale on the embedded store, as the commands a user would type.

Each step is one ``python -m sensemap_bench`` invocation (so each is a real, separately tracked
MLflow run or sweep), run in order; the wall time of each is printed and the total at the end.
"""

from __future__ import annotations

import argparse
import shlex
import subprocess
import sys
import time
from pathlib import Path

PRESET = ["experiment=demo"]
#: The training sweeps run two jobs at once on one intra-op thread each (Hydra's joblib launcher):
#: two processes keep both cores busy where one process on two threads scales ~1.6x, and a fixed
#: thread count keeps the numerics independent of the machine's load (``task.threads=auto`` is not).
PARALLEL_TRAIN = ["hydra/launcher=local_parallel", "hydra.launcher.n_jobs=2", "task.threads=1"]

#: (title, arguments after ``python -m sensemap_bench``)
STEPS: list[tuple[str, list[str]]] = [
    ("dataset", ["task=build_dataset", *PRESET]),
    ("dataset statistics (Tables 1-3)", ["task=stats", *PRESET]),
    ("training: Table 4 (UNet, SenseMapNet x MSE, mix)",
     ["-m", "task=train", *PRESET, *PARALLEL_TRAIN, "model=unet,sensemapnet", "loss=mse,mix"]),
    ("training: Table 5 (LaMa-Fourier, SenseMapNetLarge)",
     ["-m", "task=train", *PRESET, *PARALLEL_TRAIN, "model=lama_fourier,sensemapnet_large", "loss=mix"]),
    # one budget, one model per row: the SenseMap explorers plan with Table 4/5's hybrid-loss models
    ("exploration: Table 6 (frontier, SenseMap, SenseMapLarge)",
     ["-m", "task=explore", *PRESET, "explorer=frontier,sensemap,sensemap_large",
      "task.maps=3", "task.starts=2", "task.pngs=2"]),
    ("report", ["task=report", *PRESET]),
]


def main(argv: list[str] | None = None) -> int:
    """Run the CPU demo's steps in order, printing each step's time; returns the exit code of the first
    failing step (0 if all pass)."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--dry-run", action="store_true", help="print the commands, run nothing")
    parser.add_argument("extra", nargs="*", help="overrides appended to every step")
    args = parser.parse_args(argv)
    total = time.perf_counter()
    timings: list[tuple[str, float]] = []
    for title, step in STEPS:
        cmd = [sys.executable, "-m", "sensemap_bench", *step, *args.extra]
        print(f"\n== {title}\n$ {shlex.join(cmd[1:])}", flush=True)
        if args.dry_run:
            continue
        start = time.perf_counter()
        result = subprocess.run(cmd, check=False)  # the exit code is reported below
        timings.append((title, time.perf_counter() - start))
        if result.returncode != 0:
            print(f"demo step failed ({title}), exit code {result.returncode}", file=sys.stderr)
            return result.returncode
    if not args.dry_run:
        print("\n== demo timings")
        for title, seconds in timings:
            print(f"{seconds:8.1f} s  {title}")
        print(f"{time.perf_counter() - total:8.1f} s  total")
        print_results()
    return 0


def print_results(study: str = "demo") -> None:
    """Where the results are: the report files, the store, and the command that opens the MLflow UI."""
    from sensemap_bench.config import project_root

    root = project_root()
    reports = root / "reports" / study
    store = root / "mlflow.db"
    print(f"\n== results\nreport:  {reports / 'report.html'}")
    for path in sorted(reports.glob("report.*")) + sorted(reports.glob("*.png")):
        if path.name != "report.html":
            print(f"         {path}")
    print(f"MLflow store: {store} (artifacts in {root / 'mlartifacts'})")
    print(f"MLflow UI:    make ui   (= {Path(sys.executable).parent / 'mlflow'} ui --backend-store-uri "
          f"sqlite:///{store} --default-artifact-root {root / 'mlartifacts'} --port 5000), "
          "then open http://127.0.0.1:5000, choose Model training and the sensemap-bench experiment")


if __name__ == "__main__":
    sys.exit(main())
