"""``explorer=sensemap_safe``: SenseMap that never ends a mission on a prediction alone.

The paper's SenseMap explorer (Alg. 1) stops when the *fused* map has no frontier left. A predictor
that claims unknown space (an always-obstacle one, or a weak demo model) closes frontiers the LiDAR
never saw, and the mission ends at a low ρ without saying why. This explorer lets the prediction
choose the frontier while the fused map has reachable ones; when it has none, it plans like the
classic frontier explorer on the observation map until those are gone too (or the episode's
``task.episode.coverage_target`` is met). It re-tries the fused map at every planning call, so the
prediction guides again as soon as it offers a frontier.

A waypoint is checked by the planner that chose it (a classic waypoint stays valid while it is a
frontier of the observation map, whatever the prediction says about it).
"""

from __future__ import annotations

from sensemap_bench.explore.crop import Bounds
from sensemap_bench.explore.frontier_explorer import FrontierExplorerBase, PlanOutcome, Target
from sensemap_bench.explore.sensemap_explorer import SenseMapExplorer
from sensemap_bench.world.types import Pose


class SafeSenseMapExplorer(SenseMapExplorer):
    """SenseMap on the fused map, classic frontier on the observation map when the fused one is done."""

    name = "sensemap_safe"

    def __init__(self, predictor, crop_px: int, **kw):
        super().__init__(predictor, crop_px, **kw)
        self.classic = FrontierExplorerBase(
            min_cluster_m=self.min_cluster_m, goal_tolerance_m=self.goal_tolerance_m,
            frontier_connectivity=self.frontier_connectivity, smooth_paths=self.smooth_paths,
            commit_to_target=self.commit_to_target, keep_target_m=self.keep_target_m)
        self._from_classic: Target | None = None

    def reset(self, shape, meters_per_pixel, robot_radius_px, margin_px: float = 1.0) -> None:
        """Reset both the predicting and the classic explorer for a new episode."""
        super().reset(shape, meters_per_pixel, robot_radius_px, margin_px)
        self.classic.reset(shape, meters_per_pixel, robot_radius_px, margin_px)
        self._from_classic = None
        self.stats.extra.update(fallback_plans=0, fallback_targets=0)

    def observe(self, obs, pose: Pose, step: int, changed: Bounds | None = None) -> None:
        """Feed the new observation to both explorers."""
        super().observe(obs, pose, step, changed)
        self.classic.observe(obs, pose, step, changed)

    def plan(self, pose: Pose, banned=None) -> PlanOutcome:
        """Plan on the predicted map, falling back to the classic explorer's target when the predicted plan
        fails."""
        outcome = super().plan(pose, banned)
        self._from_classic = None
        if outcome.target is not None:
            return outcome
        fallback = self.classic.plan(pose, banned)
        self.stats.planning_s += fallback.seconds  # one planning call: ``plans`` counted it already
        self.stats.unreachable_seen += fallback.n_unreachable
        self.stats.extra["fallback_plans"] += 1
        if fallback.target is None:
            return PlanOutcome(None, outcome.n_clusters + fallback.n_clusters,
                               outcome.n_unreachable + fallback.n_unreachable, outcome.seconds + fallback.seconds)
        self.stats.extra["fallback_targets"] += 1
        self._from_classic = fallback.target
        self.last_clusters = self.classic.last_clusters
        return PlanOutcome(fallback.target, fallback.n_clusters, fallback.n_unreachable,
                           outcome.seconds + fallback.seconds)

    def target_valid(self, target: Target, pose: Pose, remaining) -> bool:
        """Whether the current target is still worth pursuing, judged by the explorer that chose it."""
        if target is self._from_classic:
            before = self.classic.stats.planning_s
            ok = self.classic.target_valid(target, pose, remaining)
            self.stats.planning_s += self.classic.stats.planning_s - before
            return ok
        return super().target_valid(target, pose, remaining)
