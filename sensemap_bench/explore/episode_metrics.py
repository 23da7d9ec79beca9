"""Episode metrics: coverage ρ (Eq. 11), reconstruction accuracy RA (Eq. 12), curves, aggregates.

Which map is M, and which region R each sum runs over (paper Sec. 5.4, source lines 413-421):

* ρ (Eq. 11) = Σ_R I(M free) / Σ_R I(M_true free), with M = the **observation map** (what the LiDAR
  saw) for every explorer, and R = the **explorable region** (ground-truth free cells 8-connected to
  the start, ``episode.explorable_region``). The paper calls ρ "exploration coverage" and plots it
  over time for the frontier explorer too (Fig. 7), which has no reconstruction; on the predicted
  map, ρ would count cells called free without being seen (and could exceed 1). R leaves out free
  pockets sealed off by walls, which no explorer can ever see.
* RA (Eq. 12) = Σ_R I(M free)·I(M_true free) / Σ_R I(M free): a **precision**, with M = the
  explorer's **final map** (SenseMap: the binarised M_PROB, Alg. 2 line 229; frontier: the
  observation's free cells, for which the paper reports no RA) and R = the **whole map** (every cell
  the final map calls free counts, also those outside the building or in sealed pockets; over the
  explorable region alone the ratio would be 1 by construction).
* ``ra_recall`` = Σ_R' I(M free)·I(M_true free) / Σ_R' I(M_true free) over R' = the explorable
  region: how much of the free space the final map recovers (not in the paper; kept because
  precision alone rewards claiming little).
"""

from __future__ import annotations

import numpy as np


def coverage_eq11(m_free: np.ndarray, region: np.ndarray) -> float:
    """ρ (Eq. 11) over ``region`` (truly free by construction): |M free ∩ region| / |region|."""
    n = int(np.count_nonzero(region))
    return float(np.count_nonzero(m_free & region)) / n if n else 0.0


def ra_eq12(m_free: np.ndarray, true_free: np.ndarray) -> float:
    """RA (Eq. 12) over the whole map: |M free ∩ M_true free| / |M free| (0 when M calls nothing free)."""
    n = int(np.count_nonzero(m_free))
    return float(np.count_nonzero(m_free & true_free)) / n if n else 0.0


def ra_recall(m_free: np.ndarray, region: np.ndarray) -> float:
    """Share of the explorable region the final map calls free: |M free ∩ region| / |region|."""
    return coverage_eq11(m_free, region)


def coverage_on_grid(times: np.ndarray, coverage: np.ndarray, grid_s: np.ndarray) -> np.ndarray:
    """Coverage at each time of ``grid_s``: the last value recorded at or before it (a step function;
    after the episode ended the final coverage holds)."""
    times = np.asarray(times, dtype=np.float64)
    coverage = np.asarray(coverage, dtype=np.float64)
    if times.ndim != 1 or times.shape != coverage.shape or len(times) == 0:
        raise ValueError(f"coverage_on_grid: times {times.shape} and coverage {coverage.shape} must be equal, non-empty 1-D")
    idx = np.searchsorted(times, grid_s, side="right") - 1
    return np.where(idx >= 0, coverage[np.clip(idx, 0, None)], 0.0)


def time_grid(max_time_s: float, dt_s: float) -> np.ndarray:
    """Sample times 0, dt, ..., up to and including ``max_time_s``, for coverage curves."""
    return np.arange(0.0, max_time_s + 0.5 * dt_s, dt_s)


def aggregate(rows: list[dict], keys: tuple[str, ...]) -> dict[str, float]:
    """Mean and std (population) of numeric per-episode columns: ``{key}_mean`` / ``{key}_std``."""
    out: dict[str, float] = {}
    for k in keys:
        vals = np.array([float(r[k]) for r in rows if k in r], dtype=np.float64)
        if len(vals):
            out[f"{k}_mean"] = float(vals.mean())
            out[f"{k}_std"] = float(vals.std())
    return out


SUMMARY_KEYS = ("exploration_time_s", "time_with_compute_s", "compute_s", "path_length_m", "coverage", "ra",
                "ra_recall", "predictions", "steps", "plans", "collisions", "dropped_targets", "wall_s")
