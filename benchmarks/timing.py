"""One timing discipline for every benchmark: equal warm-up and repeats for ours and the reference,
interleaved so that load from other processes hits all sides alike.

    from timing import interleaved
    t = interleaved({"ours": f, "ref": g}, repeats=7, warmup=2)
    t["ours"].best_ms, t["ours"].median_ms, t["ours"].repeats

Every comparison in ``benchmarks/`` goes through :func:`interleaved` (a test checks it), and every JSON
records :func:`settings` of what it compared plus ``sensemap_bench.hardware.cpu_summary()``;
:func:`ratio` divides two sides only when they were timed alike. Memory: :func:`in_fresh_process`
runs one job in a new interpreter and returns its own peak RSS.
"""

from __future__ import annotations

import contextlib
import json
import multiprocessing
import os
import resource
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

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


def interleaved(fns: dict[str, Callable[[], Any]], repeats: int, warmup: int,
                cpu_clock: Callable[[], float] = time.thread_time) -> dict[str, Timing]:
    """Time each callable: warm-up for all, then ``repeats`` rounds of A B C …, so each side gets the
    same repeats and warm-up and a burst of load hits every side in the same round. ``cpu_clock``:
    the calling thread's CPU time (right for one-thread code), or ``time.process_time`` for code that
    runs on several threads."""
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
            t0, c0 = time.perf_counter(), cpu_clock()
            last[name] = fn()
            wall[name].append((time.perf_counter() - t0) * 1e3)
            cpu[name].append((cpu_clock() - c0) * 1e3)
    return {n: Timing(min(wall[n]), statistics.median(wall[n]), min(cpu[n]), repeats, warmup, last.get(n))
            for n in fns}


def steal_s() -> float | None:
    """CPU time the hypervisor gave other guests while this machine's CPUs wanted to run, since boot, in
    seconds (``/proc/stat`` steal, all CPUs); None where the kernel does not report it. On a shared
    virtual machine the wall-time figures of an interval carry its increase."""
    try:
        with open("/proc/stat") as f:
            fields = f.readline().split()
        return int(fields[8]) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return None


def ratio(timings: dict[str, Timing], ref: str, ours: str, stat: str = "best_ms") -> float:
    """``ref / ours`` on ``stat``; refuses sides timed under different repeats or warm-up."""
    a, b = timings[ref], timings[ours]
    if (a.repeats, a.warmup) != (b.repeats, b.warmup):
        raise ValueError(f"ratio {ref}/{ours}: timed with repeats/warm-up {a.repeats}/{a.warmup} "
                         f"and {b.repeats}/{b.warmup}; a ratio needs the same for both")
    return getattr(a, stat) / getattr(b, stat)


def settings(timings: dict[str, Timing]) -> dict[str, dict[str, int]]:
    """``{"repeats": {name: n}, "warmup": {name: n}}`` for a benchmark JSON."""
    return {"repeats": {n: t.repeats for n, t in timings.items()},
            "warmup": {n: t.warmup for n, t in timings.items()}}


def peak_rss_mb(children: bool = False) -> float:
    """Peak resident memory of this process (or of its waited-for children) in MiB (Linux: ru_maxrss in KiB)."""
    who = resource.RUSAGE_CHILDREN if children else resource.RUSAGE_SELF
    return resource.getrusage(who).ru_maxrss / 1024.0


def _rss_now_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def _own_peak_mb() -> float:
    """This process's own peak RSS (``VmHWM``: the high-water mark of its current address space).
    Not ``ru_maxrss``: after fork + exec (a spawned interpreter) Linux carries the forking parent's
    peak into it, so a small child of a big parent would report the parent's size."""
    with contextlib.suppress(OSError), open("/proc/self/status") as f:  # no /proc (not Linux): ru_maxrss
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    return peak_rss_mb()


def _child(conn, fn: Callable[..., Any], args: tuple) -> None:
    try:
        start = _rss_now_mb()
        out = fn(*args)
        conn.send((True, out, {"peak_rss_mb": _own_peak_mb(), "start_rss_mb": start,
                               "children_peak_rss_mb": peak_rss_mb(children=True)}))
    except BaseException as exc:  # noqa: BLE001 - reported to the parent, which raises
        conn.send((False, f"{type(exc).__name__}: {exc}", None))
    finally:
        conn.close()


def in_fresh_process(fn: Callable[..., Any], *args: Any) -> tuple[Any, dict[str, float]]:
    """``fn(*args)`` in a freshly spawned interpreter, so that its peak RSS is its own (a process's
    peak never goes down, and a forked child starts with its parent's pages). Returns fn's result
    (picklable) and ``peak_rss_mb`` (the child's own peak), ``start_rss_mb`` (its RSS when fn began:
    interpreter + imports) and ``children_peak_rss_mb`` (the largest peak of the child's own
    waited-for children, e.g. forked pool workers, whose RSS counts the pages they share with the
    child). ``fn`` must be importable (a module-level function)."""
    ctx = multiprocessing.get_context("spawn")
    recv, send = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child, args=(send, fn, args))
    proc.start()
    send.close()
    try:
        ok, out, mem = recv.recv()
    except EOFError:
        proc.join()
        raise RuntimeError(f"in_fresh_process({getattr(fn, '__name__', fn)}): child died, exit code "
                           f"{proc.exitcode}") from None
    proc.join()
    if not ok:
        raise RuntimeError(f"in_fresh_process({getattr(fn, '__name__', fn)}): {out}")
    return out, {k: round(v, 1) for k, v in mem.items()}


def write_json(out: Path, res: dict, indent: int = 1) -> None:
    """A benchmark's figures to ``out``, atomically (sorted keys): a run cut short keeps the last file."""
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(res, indent=indent, sort_keys=True) + "\n")
    os.replace(tmp, out)


def print_figures(res: dict, digits: int = 3) -> None:
    """One ``key  value`` line per figure, keys aligned."""
    width = max(len(k) for k in res)
    for k, v in res.items():
        print(f"{k:<{width}}  {v:.{digits}f}" if isinstance(v, float) else f"{k:<{width}}  {v}")


def reset_peak_rss() -> None:
    """Linux: writing 5 to clear_refs resets VmHWM (the peak RSS) to the current RSS."""
    with contextlib.suppress(OSError):  # not Linux: the peak stays the process's whole-life peak
        Path("/proc/self/clear_refs").write_text("5")


def vm_hwm_mb() -> float:
    """The peak RSS since the last ``reset_peak_rss`` (Linux VmHWM), MB."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024.0
    return peak_rss_mb()
