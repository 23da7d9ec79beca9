"""One timing discipline for every benchmark: equal warm-up and repeats for ours and the reference,
interleaved so that load from other processes hits all sides alike.

    from timing import interleaved
    t = interleaved({"ours": f, "ref": g}, repeats=7, warmup=2)
    t["ours"].best_ms, t["ours"].median_ms, t["ours"].repeats

Every comparison in ``benchmarks/`` goes through :func:`interleaved` (a test checks it), and every JSON
records :func:`settings` of what it compared plus ``sensemap_bench.hardware.cpu_summary()``.
"""

from __future__ import annotations

import resource
import statistics
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


@dataclass(frozen=True)
class Timing:
    """Wall and thread-CPU times of ``repeats`` calls after ``warmup`` untimed ones."""

    best_ms: float
    median_ms: float
    cpu_best_ms: float  # thread CPU time: less sensitive to other processes on a shared machine
    repeats: int
    warmup: int
    last: Any = None  # what the last call returned (for equality checks of the outputs)


def interleaved(fns: dict[str, Callable[[], Any]], repeats: int, warmup: int) -> dict[str, Timing]:
    """Time each callable: warm-up for all, then ``repeats`` rounds of A B C …, so each side gets the
    same repeats and warm-up and a burst of load hits every side in the same round."""
    if repeats < 1 or warmup < 0:
        raise ValueError(f"interleaved: repeats must be >= 1 and warmup >= 0, got {repeats}, {warmup}")
    last = {}
    for name, fn in fns.items():
        for _ in range(warmup):
            last[name] = fn()
    wall: dict[str, list[float]] = {n: [] for n in fns}
    cpu: dict[str, list[float]] = {n: [] for n in fns}
    for _ in range(repeats):
        for name, fn in fns.items():
            t0, c0 = time.perf_counter(), time.thread_time()
            last[name] = fn()
            wall[name].append((time.perf_counter() - t0) * 1e3)
            cpu[name].append((time.thread_time() - c0) * 1e3)
    return {n: Timing(min(wall[n]), statistics.median(wall[n]), min(cpu[n]), repeats, warmup, last.get(n))
            for n in fns}


def settings(timings: dict[str, Timing]) -> dict[str, dict[str, int]]:
    """``{"repeats": {name: n}, "warmup": {name: n}}`` for a benchmark JSON."""
    return {"repeats": {n: t.repeats for n, t in timings.items()},
            "warmup": {n: t.warmup for n, t in timings.items()}}


def peak_rss_mb(children: bool = False) -> float:
    """Peak resident memory of this process (or of its waited-for children) in MiB (Linux: ru_maxrss in KiB)."""
    who = resource.RUSAGE_CHILDREN if children else resource.RUSAGE_SELF
    return resource.getrusage(who).ru_maxrss / 1024.0
