"""Time to coverage and the area under the coverage curve: comparisons that hold when explorers stop
at different coverages (the paper's Table 6 compares mean times of runs ending at ρ 0.91 vs 0.88).

An episode's coverage is a step function of time (``coverage_on_grid``'s rule: the value recorded
at or before t, the final value after the episode ended). For a level ρ*, the time to ρ* is the
first recorded time whose coverage reaches it; an episode that never does records NaN, and the
aggregate says over how many episodes its mean runs (``_n``) and which share reached it (``_reached``).

The same on the compute-inclusive clock (simulated motion time + measured prediction, fusion and
planning time up to that step), because onboard compute is the paper's point.
"""

from __future__ import annotations

import math

import numpy as np

#: ρ levels of the time-to-coverage columns (names ``time_to_rho50_s`` ... ``time_to_rho95_s``)
LEVELS: tuple[float, ...] = (0.5, 0.8, 0.9, 0.95)


def level_key(level: float, clock: str = "sim") -> str:
    """Column name of a level: ``time_to_rho80_s`` (simulated) / ``time_to_rho80_compute_s``."""
    tag = f"{round(level * 100):02d}"
    return f"time_to_rho{tag}_s" if clock == "sim" else f"time_to_rho{tag}_compute_s"


def _check(times: np.ndarray, coverage: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(times, dtype=np.float64)
    c = np.asarray(coverage, dtype=np.float64)
    if t.ndim != 1 or t.shape != c.shape or len(t) == 0:
        raise ValueError(f"coverage curve: times {t.shape} and coverage {c.shape} must be equal, non-empty 1-D")
    if np.any(np.diff(t) < 0):
        raise ValueError("coverage curve: times must be non-decreasing")
    return t, c


def time_to_coverage(times: np.ndarray, coverage: np.ndarray, level: float) -> float:
    """First time at which ``coverage`` reaches ``level`` (NaN if it never does)."""
    t, c = _check(times, coverage)
    hit = np.flatnonzero(c >= level - 1e-12)
    return float(t[hit[0]]) if len(hit) else math.nan


def coverage_auc(times: np.ndarray, coverage: np.ndarray, horizon_s: float) -> float:
    """Mean coverage over [0, horizon] (area under the step curve / horizon, in [0, 1]): 1 would be
    everything seen at t = 0; the final coverage holds after the episode ended."""
    if horizon_s <= 0:
        raise ValueError(f"coverage_auc: horizon must be > 0, got {horizon_s}")
    t, c = _check(times, coverage)
    edges = np.clip(np.append(t, horizon_s), 0.0, horizon_s)
    widths = np.diff(edges)
    return float(np.sum(c * np.maximum(widths, 0.0)) / horizon_s)


def episode_times(times: np.ndarray, coverage: np.ndarray, compute_s: np.ndarray | None,
                  horizon_s: float, levels: tuple[float, ...] = LEVELS) -> dict[str, float]:
    """Per-episode columns: time to each level on both clocks, and the AUC on both clocks."""
    out: dict[str, float] = {}
    clocks = {"sim": np.asarray(times, dtype=np.float64)}
    if compute_s is not None:
        clocks["compute"] = clocks["sim"] + np.asarray(compute_s, dtype=np.float64)
    for clock, t in clocks.items():
        for lv in levels:
            out[level_key(lv, clock)] = time_to_coverage(t, coverage, lv)
        out["coverage_auc" if clock == "sim" else "coverage_auc_compute"] = coverage_auc(t, coverage, horizon_s)
    return out


def aggregate_times(rows: list[dict], keys: tuple[str, ...]) -> dict[str, float]:
    """``_mean``/``_std`` over the episodes that reached the level, ``_n`` their number and
    ``_reached`` their share (a mean over few episodes must say so)."""
    out: dict[str, float] = {}
    for k in keys:
        vals = np.array([float(r[k]) for r in rows if k in r], dtype=np.float64)
        if not len(vals):
            continue
        ok = vals[np.isfinite(vals)]
        out[f"{k}_n"] = float(len(ok))
        out[f"{k}_reached"] = float(len(ok)) / len(vals)
        if len(ok):
            out[f"{k}_mean"] = float(ok.mean())
            out[f"{k}_std"] = float(ok.std())
    return out


def time_keys(levels: tuple[float, ...] = LEVELS) -> tuple[str, ...]:
    """Metric names of the time-to-coverage levels, simulated time first, then with compute time."""
    return tuple(level_key(lv, c) for c in ("sim", "compute") for lv in levels)
