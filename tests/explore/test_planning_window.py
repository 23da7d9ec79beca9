"""Planning in the known box with an early-stopping search gives the full-map answer.

The reference below is the plain algorithm: classify, inflate and search over the *whole* map, one
Dijkstra to every cell, clusters scored with exact distances. The explorers must choose the same
waypoint, along a path of the same length, at every re-plan of an episode.
"""

import math

import numpy as np
import pytest

from baselines.frontier import FrontierExplorer
from sensemap_bench.explore.astar import distance_field, nearest_target, reachable_region
from sensemap_bench.explore.crop import Bounds
from sensemap_bench.explore.episode import EpisodeSettings, run_episode
from sensemap_bench.explore.frontier_explorer import PlanOutcome, Target
from sensemap_bench.explore.frontiers import find_clusters
from sensemap_bench.explore.sensemap_explorer import GroundTruthPredictor, SenseMapExplorer
from sensemap_bench.world.lidar import Lidar
from sensemap_bench.world.types import Pose
from tests.explore.reference import dijkstra


def full_map_plan(ex, pose, banned):
    """The reference planner: everything over the whole map, distances from a full Dijkstra."""
    ex._view = Bounds(0, ex.shape[0], 0, ex.shape[1])
    ex._classes = ex._passable = None
    free, uncertain, _ = ex.classes()
    passable = ex.passable(pose)
    field_ = distance_field(passable, pose.cell)
    dist = np.where(banned, np.inf, field_.dist) if banned is not None else field_.dist
    clusters = find_clusters(ex.planning_map(), free, uncertain, dist,
                             min_size=max(1, math.ceil(ex.min_cluster_m / ex.mpp)),
                             connectivity=ex.frontier_connectivity)
    ex._view = ex._classes = ex._passable = None
    cost = np.where(clusters.reachable, ex.score(clusters), np.inf)
    if not clusters.n or not np.isfinite(cost).any():
        return None
    i = int(np.argmin(cost))
    return tuple(int(v) for v in clusters.target[i]), float(field_.dist[tuple(clusters.target[i])])


class Checked:
    """Wraps an explorer's ``plan`` and compares every answer with the reference planner."""

    def __init__(self, ex):
        self.ex, self.plans = ex, 0
        inner = ex.plan

        def plan(pose, banned=None) -> PlanOutcome:
            ref = full_map_plan(ex, pose, banned)
            out = inner(pose, banned)
            got: Target | None = out.target
            assert (got is None) == (ref is None)
            if got is not None:
                assert got.cell == ref[0]
                assert got.path.length == pytest.approx(ref[1], abs=1e-9)
                assert tuple(got.path.cells[0]) == pose.cell and tuple(got.path.cells[-1]) == got.cell
            self.plans += 1
            return out

        ex.plan = plan


@pytest.mark.parametrize("make", [
    lambda world: FrontierExplorer(),
    lambda world: SenseMapExplorer(GroundTruthPredictor(world.grid), crop_px=64, w_prob=10.0),
], ids=["frontier", "sensemap"])
@pytest.mark.slow
@pytest.mark.parametrize("tell_changed", [True, False], ids=["scan-box", "box-from-map"])
def test_every_replan_matches_the_full_map_planner(office_world, make, tell_changed):
    ex = make(office_world)
    checked = Checked(ex)
    if not tell_changed:  # an episode loop that does not pass the scan's box: tight box from the map
        observe = ex.observe
        ex.observe = lambda obs, pose, step, changed=None: observe(obs, pose, step)
    res = run_episode(office_world, ex, Lidar(beams=360, range_px=40), Pose(20.5, 110.5, 0.0),
                      EpisodeSettings(step_m=0.3, max_steps=400))
    assert checked.plans > 20
    assert res.coverage > 0.5


def test_window_is_smaller_than_the_map_early_on(office_world):
    ex = FrontierExplorer()
    run_episode(office_world, ex, Lidar(beams=360, range_px=30), Pose(20.5, 110.5, 0.0),
                EpisodeSettings(step_m=0.3, max_steps=2))
    v = ex.view()
    assert (v.r1 - v.r0) * (v.c1 - v.c0) < 0.5 * office_world.grid.size


@pytest.mark.parametrize("seed", range(6))
def test_nearest_target_exact_where_it_decides(seed):
    rng = np.random.default_rng(seed)
    passable = rng.random((40, 50)) > 0.25
    start = (20, 25)
    passable[start] = True
    reach = reachable_region(passable, start)
    ref = dijkstra(passable, start)
    np.testing.assert_array_equal(reach, np.isfinite(ref))
    cells = np.argwhere(reach)
    targets = cells[rng.choice(len(cells), size=min(12, len(cells)), replace=False)]
    a = rng.uniform(0, 5, len(targets))
    d, path = nearest_target(passable, start, targets, a, b=0.7)
    exact = ref[targets[:, 0], targets[:, 1]]
    best = int(np.argmin(a + 0.7 * exact))
    assert tuple(path.cells[-1]) == tuple(targets[best])
    assert path.length == pytest.approx(exact[best])
    assert d[best] == pytest.approx(exact[best])
    assert np.all(d <= exact + 1e-9)  # the others: lower bounds
    assert np.all(a + 0.7 * d >= a[best] + 0.7 * exact[best] - 1e-9)  # ... that already cost more


def test_nearest_target_rejects_non_positive_weight():
    with pytest.raises(ValueError, match="b must be > 0"):
        nearest_target(np.ones((5, 5), bool), (2, 2), np.array([[0, 0]]), np.zeros(1), b=0.0)
