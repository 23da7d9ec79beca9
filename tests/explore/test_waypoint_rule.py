"""The waypoint rule: give a target up once it stops being a frontier (default) or drive on to it while
its path stays passable (``commit_to_target``, the paper's Alg. 2)."""

from __future__ import annotations

import numpy as np
import pytest

from sensemap_bench.explore.frontier_explorer import FrontierExplorerBase
from sensemap_bench.world.types import UNKNOWN, Pose


@pytest.mark.parametrize("commit", [False, True])
def test_a_target_seen_before_arrival(commit):
    obs = np.full((40, 60), UNKNOWN, np.float32)
    obs[9:31, 4:50] = 1.0  # a corridor: walls above, below and behind the robot ...
    obs[10:30, 5:30] = 0.0  # ... seen free up to column 30, unknown beyond
    obs[10:30, 30:50] = UNKNOWN
    ex = FrontierExplorerBase(smooth_paths=True, commit_to_target=commit)
    ex.reset(obs.shape, 0.05, 2.0)
    pose = Pose(8.5, 20.5)
    ex.observe(obs, pose, 0)
    target = ex.plan(pose).target
    assert target is not None and target.cell[1] == 29  # the frontier at the edge of what was seen
    assert ex.target_valid(target, pose, target.path.cells)
    obs[10:30, 30:50] = 0.0  # a later scan sees past the target: it is no frontier any more
    ex.observe(obs, pose, 1)
    assert ex.target_valid(target, pose, target.path.cells) == commit
    obs[18:23, 15:17] = 1.0  # a wall across the path ends the target under both rules
    ex.observe(obs, pose, 2)
    assert not ex.target_valid(target, pose, target.path.cells)


def test_keep_target_m_keeps_a_waypoint_while_unknown_cells_are_near_it():
    obs = np.full((40, 80), UNKNOWN, np.float32)
    obs[9:31, 4:70] = 1.0
    obs[10:30, 5:30] = 0.0  # seen free up to column 30, unknown beyond
    obs[10:30, 30:69] = UNKNOWN
    ex = FrontierExplorerBase(smooth_paths=True, keep_target_m=0.5)  # 10 cells at 0.05 m/px
    ex.reset(obs.shape, 0.05, 2.0)
    pose = Pose(8.5, 20.5)
    ex.observe(obs, pose, 0)
    target = ex.plan(pose).target
    assert target is not None and target.cell[1] == 29
    obs[10:30, 30:36] = 0.0  # seen 6 cells past it: no frontier, but unknown 7 cells away
    ex.observe(obs, pose, 1)
    assert ex.target_valid(target, pose, target.path.cells)
    ex.keep_target_m = 0.0  # the default: only its 3x3 neighbourhood counts
    assert not ex.target_valid(target, pose, target.path.cells)
    ex.keep_target_m = 0.5
    obs[10:30, 36:45] = 0.0  # nothing unknown within 10 cells any more
    ex.observe(obs, pose, 2)
    assert not ex.target_valid(target, pose, target.path.cells)
