"""Time to coverage and coverage AUC on synthetic curves whose crossings are known."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sensemap_bench.explore.coverage_times import (
    aggregate_times,
    coverage_auc,
    episode_times,
    level_key,
    time_keys,
    time_to_coverage,
)


def test_first_crossing_of_each_level():
    t = np.array([0.0, 10.0, 20.0, 30.0, 40.0, 50.0])
    c = np.array([0.0, 0.45, 0.5, 0.79, 0.85, 0.91])
    assert time_to_coverage(t, c, 0.5) == 20.0  # reached exactly counts
    assert time_to_coverage(t, c, 0.8) == 40.0
    assert time_to_coverage(t, c, 0.9) == 50.0
    assert math.isnan(time_to_coverage(t, c, 0.95))  # never reached: NaN, not the episode's end


def test_auc_of_a_step_curve_up_to_the_horizon():
    t = np.array([0.0, 10.0, 30.0])
    c = np.array([0.2, 0.5, 1.0])
    # 0.2 for 10 s, 0.5 for 20 s, then 1.0 held from 30 s to the 60 s horizon
    assert coverage_auc(t, c, 60.0) == pytest.approx((2 + 10 + 30) / 60)
    # a horizon before the end cuts the curve
    assert coverage_auc(t, c, 20.0) == pytest.approx((2 + 5) / 20)
    with pytest.raises(ValueError, match="horizon"):
        coverage_auc(t, c, 0.0)


def test_compute_clock_shifts_the_crossings():
    t = np.array([0.0, 10.0, 20.0])
    c = np.array([0.1, 0.6, 0.95])
    compute = np.array([0.5, 2.0, 4.0])
    out = episode_times(t, c, compute, horizon_s=100.0)
    assert out[level_key(0.5)] == 10.0 and out[level_key(0.5, "compute")] == 12.0
    assert out[level_key(0.95)] == 20.0 and out[level_key(0.95, "compute")] == 24.0
    assert out["coverage_auc_compute"] < out["coverage_auc"]


def test_aggregate_says_how_many_episodes_each_mean_runs_over():
    rows = [{"time_to_rho90_s": 100.0}, {"time_to_rho90_s": 300.0}, {"time_to_rho90_s": float("nan")}]
    agg = aggregate_times(rows, ("time_to_rho90_s",))
    assert agg["time_to_rho90_s_mean"] == 200.0 and agg["time_to_rho90_s_std"] == 100.0
    assert agg["time_to_rho90_s_n"] == 2 and agg["time_to_rho90_s_reached"] == pytest.approx(2 / 3)
    none = aggregate_times([{"time_to_rho90_s": float("nan")}], ("time_to_rho90_s",))
    assert none["time_to_rho90_s_n"] == 0 and "time_to_rho90_s_mean" not in none


def test_level_names():
    assert time_keys()[:4] == ("time_to_rho50_s", "time_to_rho80_s", "time_to_rho90_s", "time_to_rho95_s")
    assert level_key(0.8, "compute") == "time_to_rho80_compute_s"
