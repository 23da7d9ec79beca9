"""``sensemap_safe``: a predictor that claims every unknown cell is obstacle makes the paper's SenseMap
explorer stop early (and the episode says so); the safe one goes on and reaches frontier's coverage."""

from __future__ import annotations

import numpy as np

from baselines.frontier import FrontierExplorer
from sensemap_bench.explore.episode import EpisodeSettings, run_episode
from sensemap_bench.explore.safe_explorer import SafeSenseMapExplorer
from sensemap_bench.explore.sensemap_explorer import GroundTruthPredictor, SenseMapExplorer
from sensemap_bench.world.lidar import Lidar
from sensemap_bench.world.types import Pose
from tests.helpers.maps import make_world


def two_rooms() -> np.ndarray:
    g = np.ones((70, 110), np.uint8)
    g[5:-5, 5:-5] = 0
    g[5:-5, 54:57] = 1  # a wall between two rooms ...
    g[30:42, 54:57] = 0  # ... with a door
    g[5:25, 25:27] = 1  # a half wall in the first room
    return g


def always_obstacle(onehot: np.ndarray) -> np.ndarray:
    return np.ones(onehot.shape[1:], np.float32)


def episode(world, explorer, settings: EpisodeSettings | None = None):
    return run_episode(world, explorer, Lidar(beams=180, range_px=24, seed=3), Pose(15.5, 50.5, 0.0),
                       settings or EpisodeSettings(max_time_s=900), keep_maps=False)


def test_safe_reaches_frontier_coverage_where_sensemap_stops_early():
    world = make_world(two_rooms(), radius_px=2.0)
    base = episode(world, FrontierExplorer(smooth_paths=True))
    paper = episode(world, SenseMapExplorer(always_obstacle, 48, w_prob=10.0, smooth_paths=True))
    safe = episode(world, SafeSenseMapExplorer(always_obstacle, 48, w_prob=10.0, smooth_paths=True))
    assert base.coverage > 0.95
    assert paper.coverage < base.coverage - 0.2 and paper.stop_reason.startswith("no_")
    assert paper.observed_frontiers_left and paper.row()["observed_frontiers_left"] == 1  # said, not silent
    assert safe.coverage >= base.coverage - 0.01 and not safe.observed_frontiers_left
    assert safe.extra["fallback_targets"] > 0 and safe.row()["fallback_targets"] == safe.extra["fallback_targets"]


def test_safe_with_a_good_predictor_falls_back_less_than_with_a_bad_one():
    world = make_world(two_rooms(), radius_px=2.0)
    good = episode(world, SafeSenseMapExplorer(GroundTruthPredictor(world.grid), 48, w_prob=10.0, smooth_paths=True))
    bad = episode(world, SafeSenseMapExplorer(always_obstacle, 48, w_prob=10.0, smooth_paths=True))
    assert good.coverage > 0.95 and not good.observed_frontiers_left
    # the oracle's fused map still closes cells the LiDAR never saw, so it falls back near the end too
    assert good.extra["fallback_plans"] < bad.extra["fallback_plans"]


def test_coverage_target_stops_the_episode():
    world = make_world(two_rooms(), radius_px=2.0)
    r = episode(world, SafeSenseMapExplorer(always_obstacle, 48, smooth_paths=True),
                EpisodeSettings(max_time_s=900, coverage_target=0.5))
    assert r.stop_reason == "coverage_target" and 0.5 <= r.coverage < 0.9
