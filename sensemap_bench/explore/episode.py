"""One exploration episode (paper Alg. 2): scan → update maps → choose a waypoint → A* → drive.

Loop, from a start pose until no reachable frontier is left or a limit is hit:

1. LiDAR scan on the true map, written into the observation map; the explorer updates its planning
   map (the SenseMap explorer predicts and fuses here).
2. With no current waypoint, or when it was reached or became invalid (no longer a frontier cell of
   the planning map, or its remaining path no longer passable), the explorer re-plans: one Dijkstra
   from the robot, frontier clusters, the cheapest reachable cluster, the path to its waypoint.
3. The robot moves ``step_m`` along the path (rotate to the new heading, then drive; simulated time
   from the :class:`MotionModel`), checked for collision on the *true* map, and scans again.

Never an endless loop: a waypoint the robot cannot make progress towards (a collision, or standing on
it without clearing it) is banned with a small disk around it and recorded in ``dropped_targets``
(for good, or with ``ban_expire_steps`` for that many steps and one more try before the episode ends);
clusters with no reachable cell are skipped (counted in ``unreachable_clusters``); and simulated time
and step count are capped.

Time: ``sim_time_s`` is the motion model's time (the paper's exploration time); ``compute_s`` the
measured wall time of prediction, fusion and planning (the LiDAR simulation itself is not robot
compute and is not counted); ``time_with_compute_s`` their sum, for the onboard-compute view.
Per step the curve keeps both clocks, so time to coverage (``coverage_times``) is known on each.

An explorer that plans on something other than the observation map (SenseMap: the fused
prediction) can run out of frontiers while the observation map still has reachable ones: the
episode then says so (``observed_frontiers_left``), so an early stop is never silent.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import cv2
import numpy as np

from sensemap_bench.explore.astar import disk_kernel
from sensemap_bench.explore.crop import Bounds
from sensemap_bench.explore.episode_metrics import ra_eq12, ra_recall
from sensemap_bench.explore.frontier_explorer import FrontierExplorerBase, Target
from sensemap_bench.explore.smoothing import polyline_cells
from sensemap_bench.world.robot import MotionModel, Robot
from sensemap_bench.world.types import FREE, Pose, new_observation_map


@dataclass(frozen=True)
class EpisodeSettings:
    """Episode limits and motion; distances in metres, converted with the map's resolution."""

    step_m: float = 0.25
    #: above 2x the paper's frontier mean (2,335.56 s, Table 6 line 432) so no ordinary episode meets it
    max_time_s: float = 5000.0
    max_steps: int = 20000
    linear_speed_mps: float = 0.5
    angular_speed_rps: float = 1.0
    #: planning keeps cell centres this much farther than the robot radius from obstacles, so the
    #: straight moves between cell centres never bring the true disk onto an obstacle cell centre.
    inflation_margin_px: float = 1.0
    ban_radius_px: float = 3.0
    #: collision test of the robot's disk on the true map: exact (True) or the clearance bound that
    #: can report a collision where the disk fits (``Robot.exact``; False: the dataset builder's rule)
    exact_collision: bool = False
    #: a ban is lifted after this many steps, and all of them before the episode would end with no
    #: reachable frontier; a cell that fails again after its ban was lifted stays banned
    #: (None: every ban is for good, the dataset builder's rule)
    ban_expire_steps: int | None = None
    curve_dt_s: float = 10.0
    #: stop once ρ reaches this (None: explore until no frontier is left or a limit is hit)
    coverage_target: float | None = None

    def __post_init__(self):
        if self.step_m <= 0 or self.max_time_s <= 0 or self.max_steps <= 0 or self.curve_dt_s <= 0:
            raise ValueError(f"EpisodeSettings: step_m, max_time_s, max_steps, curve_dt_s must be > 0, got {self}")
        if self.ban_expire_steps is not None and self.ban_expire_steps < 1:
            raise ValueError(f"task.episode.ban_expire_steps: expected an integer >= 1 or null, got {self.ban_expire_steps}")
        if self.coverage_target is not None and not 0.0 < self.coverage_target <= 1.0:
            raise ValueError(f"task.episode.coverage_target: expected in (0, 1] or null, got {self.coverage_target}")

    @property
    def motion(self) -> MotionModel:
        """The robot's motion model from its linear and angular speeds."""
        return MotionModel(self.linear_speed_mps, self.angular_speed_rps)


@dataclass
class StepState:
    """What ``on_step`` receives after every scan (the dataset builder samples crops from it).

    ``obs_map`` is the live observation map (copy it if you keep it)."""

    step: int
    pose: Pose
    obs_map: np.ndarray
    sim_time_s: float
    world: object
    explorer: FrontierExplorerBase


@dataclass
class EpisodeResult:
    """Everything an episode reports; maps are full-size arrays (None when ``keep_maps=False``)."""

    explorer: str
    map_id: str
    start: Pose
    stop_reason: str
    steps: int
    sim_time_s: float
    compute_s: float
    path_length_m: float
    coverage: float  # ρ, Eq. 11: observation map over the explorable region (explore/episode_metrics.py)
    ra: float  # RA, Eq. 12: precision of the final map's free cells, over the whole map
    ra_recall: float  # the final map's free cells over the explorable region
    predictions: int
    plans: int
    collisions: int
    unreachable_clusters: int
    dropped_targets: list[tuple[int, int]]
    curve_time_s: np.ndarray
    curve_coverage: np.ndarray
    wall_s: float = 0.0
    timings: dict = field(default_factory=dict)
    trajectory: np.ndarray | None = None
    maps: dict | None = None
    #: cumulative compute (prediction + fusion + planning) at each curve point
    curve_compute_s: np.ndarray | None = None
    turn_time_s: float = 0.0
    targets_abandoned: int = 0
    region_m2: float = 0.0
    #: the episode stopped for want of frontiers on the planning map while the observation map still
    #: had reachable ones (only possible when the planning map is not the observation map)
    observed_frontiers_left: bool = False
    #: horizon of the coverage AUC (the episode's time limit)
    horizon_s: float = 3600.0
    #: explorer-specific counters (``ExplorerStats.extra``, e.g. sensemap_safe's fallback plans)
    extra: dict = field(default_factory=dict)

    @property
    def time_with_compute_s(self) -> float:
        """Simulated time plus the measured compute time of planning and prediction."""
        return self.sim_time_s + self.compute_s

    def coverage_figures(self) -> dict:
        """Time to ρ 0.5/0.8/0.9/0.95 on both clocks, coverage AUC, and the efficiency figures."""
        from sensemap_bench.explore.coverage_times import episode_times
        from sensemap_bench.explore.efficiency import efficiency

        times = episode_times(self.curve_time_s, self.curve_coverage, self.curve_compute_s, self.horizon_s)
        eff = efficiency(self.path_length_m, self.coverage * self.region_m2, self.plans, self.sim_time_s,
                         self.turn_time_s, self.targets_abandoned)
        return {**times, **eff, "observed_frontiers_left": int(self.observed_frontiers_left)}

    def row(self) -> dict:
        """A flat per-episode record (one CSV row)."""
        return {
            "explorer": self.explorer, "map_id": self.map_id,
            "start_x": self.start.x, "start_y": self.start.y, "start_theta": self.start.theta,
            "stop_reason": self.stop_reason, "steps": self.steps,
            "exploration_time_s": self.sim_time_s, "compute_s": self.compute_s,
            "time_with_compute_s": self.time_with_compute_s, "path_length_m": self.path_length_m,
            "coverage": self.coverage, "ra": self.ra, "ra_recall": self.ra_recall,
            "predictions": self.predictions, "plans": self.plans, "collisions": self.collisions,
            "unreachable_clusters": self.unreachable_clusters, "dropped_targets": len(self.dropped_targets),
            "wall_s": self.wall_s, **{f"t_{k}": v for k, v in self.timings.items()},
            **self.coverage_figures(), **self.extra,
        }


def explorable_region(grid: np.ndarray, start: Pose) -> np.ndarray:
    """Ground-truth free cells 8-connected to the start cell: the region coverage and RA are over
    (free pockets sealed off by walls can never be seen, so they are not part of the task)."""
    free = (grid == 0).astype(np.uint8)
    _, labels = cv2.connectedComponents(free, connectivity=8)
    lab = labels[start.cell]
    if lab == 0:
        raise ValueError(f"start pose {start} lies in an obstacle cell")
    return labels == lab


class _PathFollower:
    """Moves a point along a cell path (cell centres, or the target's shortcut vertices) in steps of
    fixed length."""

    def __init__(self, target: Target, pose: Pose):
        cells = target.path.cells
        self.smoothed = target.waypoints is not None
        if self.smoothed:
            cells = cells[target.waypoints]
        self.cells = cells
        self.pts = np.stack([cells[:, 1] + 0.5, cells[:, 0] + 0.5], axis=1).astype(np.float64)
        self.k = min(len(cells), 1)  # next point to approach (0 is the start cell)
        self.pos = np.array([pose.x, pose.y], np.float64)

    @property
    def done(self) -> bool:
        return self.k >= len(self.pts)

    def remaining_cells(self) -> np.ndarray:
        if not self.smoothed:
            return self.cells[max(self.k - 1, 0) :]
        # the cells under the straight drives still ahead (what must stay passable)
        return polyline_cells(np.vstack([self.pos[None], self.pts[self.k :]]))

    def advance(self, step_px: float) -> np.ndarray:
        """The polyline driven in this step: current position, the path vertices passed, the new
        position (checking and timing the chord instead would cut the path's corners)."""
        pos = self.pos.copy()
        out = [pos.copy()]
        budget = step_px
        while budget > 1e-12 and self.k < len(self.pts):
            d = float(np.hypot(*(self.pts[self.k] - pos)))
            if d <= budget:
                pos = self.pts[self.k].copy()
                budget -= d
                self.k += 1
            else:
                pos = pos + (self.pts[self.k] - pos) * (budget / d)
                budget = 0.0
            out.append(pos.copy())
        return np.array(out)


def run_episode(
    world,
    explorer: FrontierExplorerBase,
    lidar,
    start: Pose,
    settings: EpisodeSettings = EpisodeSettings(),
    on_step: Callable[[StepState], None] | None = None,
    keep_maps: bool = True,
) -> EpisodeResult:
    """Explore ``world`` (a ``WorldMap``: grid, meters_per_pixel, robot_radius_px) from ``start``."""
    wall0 = time.perf_counter()
    grid = world.grid
    mpp = float(world.meters_per_pixel)
    radius = float(world.robot_radius_px)
    robot = Robot(radius, exact=settings.exact_collision)
    if getattr(world, "clearance", None) is not None:
        robot.use_clearance(grid, world.clearance)
    if not robot.is_free(grid, start.x, start.y):
        raise ValueError(f"{world.map_id}: start pose {start} collides with the map (radius {radius} px)")
    region = explorable_region(grid, start)
    n_region = int(region.sum())
    motion = settings.motion
    step_px = settings.step_m / mpp

    obs = new_observation_map(grid.shape)
    explorer.reset(grid.shape, mpp, radius, settings.inflation_margin_px)
    bans = _Bans(grid.shape, settings.ban_radius_px, settings.ban_expire_steps)
    dropped = bans.cells
    t_scan = 0.0

    seen = Bounds(0, 0, 0, 0)  # box of every scan patch so far: obs is unknown outside it

    def scan(pose: Pose) -> Bounds | None:
        nonlocal t_scan, seen
        t0 = time.perf_counter()
        box = Bounds.of_scan(lidar.update(obs, grid, pose))
        t_scan += time.perf_counter() - t0
        seen = seen.union(box) if box is not None else Bounds(0, grid.shape[0], 0, grid.shape[1])
        return box

    def coverage() -> float:  # ρ (Eq. 11), metrics.coverage_eq11 restricted to the scanned box
        sl = seen.slices
        return float(np.count_nonzero((obs[sl] == FREE) & region[sl])) / max(n_region, 1)

    def ban(cell: tuple[int, int]) -> None:
        bans.add(cell, step)

    pose = start
    step = 0
    sim_t = 0.0
    path_px = 0.0
    turn_s = 0.0
    abandoned = 0
    collisions = 0

    def compute_so_far() -> float:
        st = explorer.stats
        return st.prediction_s + st.fusion_s + st.planning_s

    explorer.observe(obs, pose, step, changed=scan(pose))
    times, covs, traj = [0.0], [coverage()], [(pose.x, pose.y, pose.theta)]
    computes = [compute_so_far()]
    if on_step is not None:
        on_step(StepState(step, pose, obs, sim_t, world, explorer))

    target: Target | None = None
    follower: _PathFollower | None = None
    stop = "step_limit"
    tol_px = explorer.goal_tolerance_m / mpp
    while True:
        if sim_t >= settings.max_time_s:
            stop = "time_limit"
            break
        if step >= settings.max_steps:
            stop = "step_limit"
            break
        if settings.coverage_target is not None and covs[-1] >= settings.coverage_target:
            stop = "coverage_target"
            break
        if target is None:
            bans.expire_at(step)
            outcome = explorer.plan(pose, bans.mask)
            if outcome.target is None and outcome.n_clusters and bans.lift():
                continue  # what failed once gets one more try before the episode ends on it
            if outcome.target is None:
                stop = "no_frontier" if outcome.n_clusters == 0 else "no_reachable_frontier"
                break
            target = outcome.target
            follower = _PathFollower(target, pose)
            if follower.done:  # standing on a frontier the scans cannot clear: give it up
                ban(target.cell)
                target = None
                continue
        k_before = follower.k
        poly = follower.advance(step_px)
        seg = np.diff(poly, axis=0)
        lengths = np.hypot(seg[:, 0], seg[:, 1])
        dist = float(lengths.sum())
        moved = np.concatenate([[True], lengths > 1e-9])
        free = dist >= 1e-9 and robot.polyline_free(grid, poly[moved])
        if not free:
            collisions += dist >= 1e-9
            follower.k = k_before
            ban(target.cell)
            target = None
            continue
        new = poly[-1]
        last = seg[lengths > 1e-9][-1]
        heading = math.atan2(last[1], last[0])
        drive_dt, turn_dt = motion.path_times(poly, mpp, start_theta=pose.theta)
        sim_t += drive_dt + turn_dt
        turn_s += turn_dt
        path_px += dist
        follower.pos = new
        pose = Pose(float(new[0]), float(new[1]), heading)
        step += 1
        explorer.observe(obs, pose, step, changed=scan(pose))
        times.append(sim_t)
        covs.append(coverage())
        traj.append((pose.x, pose.y, pose.theta))
        if on_step is not None:
            on_step(StepState(step, pose, obs, sim_t, world, explorer))
        tr, tc = target.cell
        reached = follower.done or math.hypot(tc + 0.5 - pose.x, tr + 0.5 - pose.y) <= tol_px
        if reached or not explorer.target_valid(target, pose, follower.remaining_cells()):
            abandoned += not reached
            target = None
        computes.append(compute_so_far())

    left = stop.startswith("no_") and explorer.planning_map() is not obs and _observed_frontier_left(
        obs, pose, step, bans.mask, explorer, mpp, radius, settings.inflation_margin_px)
    st = explorer.stats
    recon = explorer.reconstruction()
    ra = ra_eq12(recon, grid == 0)
    maps = None
    if keep_maps:
        pred = explorer.prediction_map()
        maps = {
            "ground_truth": grid.copy(), "planning": explorer.planning_map().copy(), "observation": obs.copy(),
            "prediction": None if pred is None else pred.copy(), "binarised": recon.copy(),
        }
    return EpisodeResult(
        explorer=explorer.name, map_id=str(getattr(world, "map_id", "")), start=start, stop_reason=stop,
        steps=step, sim_time_s=sim_t, compute_s=st.prediction_s + st.fusion_s + st.planning_s,
        path_length_m=path_px * mpp, coverage=covs[-1], ra=ra, ra_recall=ra_recall(recon, region),
        predictions=st.predictions, plans=st.plans, collisions=collisions,
        unreachable_clusters=st.unreachable_seen, dropped_targets=dropped,
        curve_time_s=np.asarray(times), curve_coverage=np.asarray(covs),
        wall_s=time.perf_counter() - wall0,
        timings={"scan_s": t_scan, "prediction_s": st.prediction_s, "fusion_s": st.fusion_s,
                 "planning_s": st.planning_s},
        trajectory=np.asarray(traj), maps=maps,
        curve_compute_s=np.asarray(computes), turn_time_s=turn_s, targets_abandoned=abandoned + len(dropped),
        region_m2=n_region * mpp * mpp, observed_frontiers_left=bool(left), horizon_s=settings.max_time_s,
        extra=dict(st.extra),
    )


class _Bans:
    """Waypoints the robot could not make progress towards, each banned with a disk around it.

    ``expire`` None: every ban is for good. Else a ban is lifted ``expire`` steps after it was made,
    or by ``lift`` (before the episode would end with no reachable frontier): a collision on the way
    or a frontier not cleared from one spot does not mean the place is out of reach once the map
    around it has changed; a failure inside a lifted ban's disk is for good, so no place is tried
    more than twice.
    """

    def __init__(self, shape: tuple[int, int], radius_px: float, expire: int | None):
        self.disk = disk_kernel(radius_px).astype(bool)
        self.expire = expire
        self.mask = np.zeros(shape, bool)
        self.permanent = np.zeros(shape, bool)
        self.lifted = np.zeros(shape, bool)
        self.temporary: list[tuple[tuple[int, int], int]] = []  # (cell, step), oldest first
        self.cells: list[tuple[int, int]] = []

    def _stamp(self, m: np.ndarray, cell: tuple[int, int]) -> None:
        h = self.disk.shape[0] // 2
        r, c = cell
        r0, r1 = max(r - h, 0), min(r + h + 1, m.shape[0])
        c0, c1 = max(c - h, 0), min(c + h + 1, m.shape[1])
        m[r0:r1, c0:c1] |= self.disk[r0 - (r - h) : r1 - (r - h), c0 - (c - h) : c1 - (c - h)]

    def add(self, cell: tuple[int, int], step: int) -> None:
        self.cells.append(cell)
        self._stamp(self.mask, cell)
        if self.expire is None or self.lifted[cell]:
            self._stamp(self.permanent, cell)
        else:
            self.temporary.append((cell, step))

    def _release(self, n: int) -> None:
        for cell, _ in self.temporary[:n]:
            self._stamp(self.lifted, cell)
        self.temporary = self.temporary[n:]
        self.mask[:] = self.permanent
        for cell, _ in self.temporary:
            self._stamp(self.mask, cell)

    def expire_at(self, step: int) -> None:
        """Lift the bans made ``expire`` or more steps before ``step``."""
        if self.expire is None:
            return
        n = 0
        while n < len(self.temporary) and step - self.temporary[n][1] >= self.expire:
            n += 1
        if n:
            self._release(n)

    def lift(self) -> bool:
        """Lift every ban that is not for good; whether there was one."""
        if not self.temporary:
            return False
        self._release(len(self.temporary))
        return True


def _observed_frontier_left(obs: np.ndarray, pose: Pose, step: int, banned: np.ndarray,
                            explorer: FrontierExplorerBase, mpp: float, radius: float, margin: float) -> bool:
    """Whether the classic rules (observation map, same cluster size) still find a reachable frontier."""
    classic = FrontierExplorerBase(explorer.min_cluster_m, explorer.goal_tolerance_m, explorer.frontier_connectivity)
    classic.reset(obs.shape, mpp, radius, margin)
    classic.observe(obs, pose, step)
    return classic.plan(pose, banned).target is not None
