"""The episode rules of issue 19: an exact collision test and bans that expire.

With the clearance bound a disk that fits can be called a collision; each such "collision" bans the
waypoint for good, and on this seeded map the bans eat the reachable frontiers until the episode ends
with no reachable frontier at ρ 0.73. Either rule alone gives the map back."""

from __future__ import annotations

import numpy as np
import pytest

from baselines.frontier import FrontierExplorer
from sensemap_bench.explore.episode import EpisodeSettings, _Bans, run_episode
from sensemap_bench.world.lidar import Lidar
from tests.helpers.maps import make_world, random_grid


def episode(**rules):
    world = make_world(random_grid(np.random.default_rng(0), n=120, walls=10, pillars=10), radius_px=3.2)
    start = world.sample_start(np.random.default_rng(0))
    return run_episode(world, FrontierExplorer(smooth_paths=True), Lidar(beams=360, range_px=40), start,
                       EpisodeSettings(max_time_s=2000, **rules), keep_maps=False)


@pytest.fixture(scope="module")
def builder_rules():
    return episode()


def test_the_builder_rules_end_early_on_false_collisions(builder_rules):
    assert builder_rules.stop_reason == "no_reachable_frontier"
    assert builder_rules.coverage < 0.8
    assert builder_rules.collisions > 10 and len(builder_rules.dropped_targets) == builder_rules.collisions


def test_exact_collision_test_explores_the_map(builder_rules):
    res = episode(exact_collision=True)
    assert res.collisions == 0 and not res.dropped_targets
    assert res.coverage > 0.99 > builder_rules.coverage


def test_bans_that_expire_give_the_frontiers_back(builder_rules):
    res = episode(ban_expire_steps=100)  # the same false collisions, but a ban is not for good
    assert res.collisions > 0
    assert res.coverage > 0.99 > builder_rules.coverage


def test_bans_expire_lift_and_stay_after_a_second_failure():
    bans = _Bans((20, 20), 1.0, expire=5)
    bans.add((10, 10), step=0)
    assert bans.mask[10, 10] and bans.mask[10, 11] and not bans.mask[10, 12]
    bans.expire_at(4)
    assert bans.mask[10, 10]
    bans.expire_at(5)
    assert not bans.mask.any()
    bans.add((10, 11), step=6)  # inside the lifted disk: for good
    bans.add((3, 3), step=6)
    assert bans.lift()  # (3, 3) goes, (10, 11) stays
    assert bans.mask[10, 11] and not bans.mask[3, 3]
    assert not bans.lift()
    bans.expire_at(1000)
    assert bans.mask[10, 11]
    assert bans.cells == [(10, 10), (10, 11), (3, 3)]


def test_permanent_bans_without_expiry():
    bans = _Bans((20, 20), 1.0, expire=None)
    bans.add((5, 5), step=0)
    bans.expire_at(10 ** 6)
    assert not bans.lift() and bans.mask[5, 5]


def test_ban_expire_steps_must_be_positive():
    with pytest.raises(ValueError, match="ban_expire_steps"):
        EpisodeSettings(ban_expire_steps=0)
