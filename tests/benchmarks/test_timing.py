"""The shared benchmark timing helper, and that the benchmarks compare through it.

Acceptance of issue 15: every ratio names its reference kind, and every comparison uses the same
repeats and warm-up for both sides. ``interleaved`` guarantees the second by construction; the
static checks below make sure the benchmarks time their comparisons with it (no private timing
loops) and record the settings and the reference kinds in their JSON.
"""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from benchmarks.timing import Timing, in_fresh_process, interleaved, ratio, settings, steal_s

BENCH = Path(__file__).resolve().parents[2] / "benchmarks"

#: The benchmarks whose comparisons go through ``timing`` (all of them that compare).
CHECKED = ("models.py", "explore.py", "world.py", "dataset.py", "report.py", "training.py", "onboard.py")
#: Functions allowed to read a clock themselves: each times one whole job with no reference beside it.
WALL_CLOCK_ONLY = {
    ("models.py", "main"): "bench_seconds / latency_seconds: how long the benchmark ran",
    ("explore.py", "bench_episodes"): "episodes per minute of the demo setting, no reference",
    ("report.py", "build"): "report_build_s, no reference",
    ("training.py", "on_train_batch_start"): "Timer: the timed batches of each fit, one callback on every path",
    ("training.py", "on_train_batch_end"): "Timer: the timed batches of each fit, one callback on every path",
    ("training.py", "main"): "seconds.<case>: how long each case ran, no reference",
    ("onboard.py", "variants"): "how long each variant took to prepare (export, calibration), no reference",
    ("onboard.py", "main"): "bench_seconds / train_seconds: how long the benchmark ran",
}
CLOCKS = {"perf_counter", "perf_counter_ns", "thread_time", "process_time", "monotonic", "time"}


def test_interleaved_gives_every_side_the_same_warmup_and_repeats_in_rounds():
    calls = []
    fns = {name: (lambda name=name: calls.append(name) or name) for name in "abc"}
    t = interleaved(fns, repeats=3, warmup=2)
    assert calls == ["a", "a", "b", "b", "c", "c"] + ["a", "b", "c"] * 3
    assert [(t[n].repeats, t[n].warmup, t[n].last) for n in "abc"] == [(3, 2, "a"), (3, 2, "b"), (3, 2, "c")]
    assert all(0 <= v.best_ms <= v.median_ms for v in t.values())
    assert settings(t) == {"repeats": {"a": 3, "b": 3, "c": 3}, "warmup": {"a": 2, "b": 2, "c": 2}}
    with pytest.raises(ValueError, match="repeats must be >= 1"):
        interleaved(fns, repeats=0, warmup=0)


def test_interleaved_reads_the_cpu_clock_it_is_given():
    """Multi-threaded sides are timed on the process's CPU clock: the one passed is the one read."""
    ticks = iter(range(100))
    t = interleaved({"a": lambda: None, "b": lambda: None}, repeats=2, warmup=0, cpu_clock=lambda: 2.0 * next(ticks))
    assert t["a"].cpu_best_ms == t["b"].cpu_best_ms == 2000.0
    assert next(ticks) == 8  # two reads a call, four calls


def test_steal_is_a_growing_count_of_seconds(monkeypatch):
    first = steal_s()
    assert first is not None and 0 <= first <= steal_s()
    # a kernel that reports no steal column: None, not a crash
    monkeypatch.setattr("builtins.open", lambda *a, **k: __import__("io").StringIO("cpu  1 2 3 4\n"))
    assert steal_s() is None


def test_ratio_refuses_sides_timed_differently():
    t = {"ref": Timing(10.0, 12.0, 9.0, 5, 1), "ours": Timing(2.0, 3.0, 1.5, 5, 1),
         "odd": Timing(1.0, 1.0, 1.0, 4, 1)}
    assert ratio(t, "ref", "ours") == 5.0
    assert ratio(t, "ref", "ours", "median_ms") == 4.0
    assert ratio(t, "ref", "ours", "cpu_best_ms") == 6.0
    with pytest.raises(ValueError, match="same for both"):
        ratio(t, "ref", "odd")


def allocate_and_touch(mb: int) -> int:
    block = np.ones(mb * 2**20 // 8)
    return int(block.size)


def fail() -> None:
    raise KeyError("broken job")


@pytest.mark.slow
def test_in_fresh_process_reports_the_jobs_own_peak_memory():
    n, mem = in_fresh_process(allocate_and_touch, 200)
    assert n == 200 * 2**20 // 8
    assert mem["peak_rss_mb"] - mem["start_rss_mb"] >= 180  # the 200 MB it touched, not the parent's
    _small, mem_small = in_fresh_process(allocate_and_touch, 1)
    assert mem_small["peak_rss_mb"] < mem["peak_rss_mb"] - 150
    ballast = np.ones(400 * 2**20 // 8)  # a big parent must not inflate a small child's figure
    _, mem_ballast = in_fresh_process(allocate_and_touch, 1)
    assert mem_ballast["peak_rss_mb"] < mem["peak_rss_mb"] - 150, (mem_ballast, ballast.size)
    with pytest.raises(RuntimeError, match="KeyError.*broken job"):
        in_fresh_process(fail)


def _functions(tree: ast.Module):
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            yield node


def _clock_calls(fn: ast.AST) -> list[int]:
    out = []
    for node in ast.walk(fn):
        if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr in CLOCKS
                and isinstance(node.func.value, ast.Name) and node.func.value.id == "time"):
            out.append(node.lineno)
    return out


@pytest.mark.parametrize("module", CHECKED)
def test_benchmarks_time_comparisons_only_through_the_shared_helper(module):
    source = (BENCH / module).read_text()
    tree = ast.parse(source)
    for fn in _functions(tree):
        lines = _clock_calls(fn)
        # A nested function is checked with its parent: only report the innermost offender.
        if (lines and (module, fn.name) not in WALL_CLOCK_ONLY
                and not any(_clock_calls(inner) for inner in _functions(ast.Module(fn.body, [])) if inner is not fn)):
            pytest.fail(f"benchmarks/{module}:{lines[0]} {fn.name} reads a clock itself; time comparisons "
                        f"with timing.interleaved (or list a whole-job timer in WALL_CLOCK_ONLY)")
    module_clocks = [n.lineno for n in tree.body
                     if not isinstance(n, (ast.FunctionDef, ast.ClassDef)) and _clock_calls(n)]
    assert not module_clocks, f"benchmarks/{module}: clock read at module level, line {module_clocks}"
    assert "cpu_summary()" in source, f"benchmarks/{module} must record hardware.cpu_summary() in its JSON"


@pytest.mark.parametrize("module", CHECKED)
def test_every_ratio_names_its_reference_kind_and_records_its_settings(module):
    source = (BENCH / module).read_text()
    if "speedup" not in source and "_ratio" not in source:
        return  # this benchmark reports no ratio
    assert "interleaved(" in source or "time_variants(" in source
    assert "settings(" in source, f"benchmarks/{module}: record timing.settings of every comparison"
    assert "ref_kind" in source, f"benchmarks/{module}: name the reference kind of every ratio"


def test_the_benchmark_files_named_here_exist():
    assert all((BENCH / m).is_file() for m in CHECKED)
    for (module, fn) in WALL_CLOCK_ONLY:
        assert fn in {f.name for f in _functions(ast.parse((BENCH / module).read_text()))}, (module, fn)
