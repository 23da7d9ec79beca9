"""What every frontier explorer shares: planning-map classes, passable region, cluster search, targets.

An explorer keeps its own *planning map* (the observation map for the classic explorer, the fused
probability map for SenseMap), classifies it into free / uncertain / obstacle, finds frontier
clusters between free and uncertain, scores them (``score``, the one thing subclasses change), and
sends the robot to the best reachable one. Distances are path lengths over the passable region
(free cells not within the robot radius of an obstacle), so "nearest" means nearest to drive to
(``distance="centroid"``: the straight line to the cluster centroid instead, as the paper's Eq. 7); a
cluster that cannot be reached is known at once from the region's 4-connected component and skipped,
and one Dijkstra from the robot, stopped once no farther cluster can be cheaper, gives the rest.

All of it runs inside the *known box*: the bounding box of the cells the planning map holds other
than unknown, grown by each scan's patch (``observe(changed=...)``) plus a 2-cell margin. Outside it
the map is unknown everywhere, so no free, obstacle, frontier or passable cell lies there and the
result is the same as over the whole map (asserted in the tests), at a cost that follows the
explored part: early in an episode, and for every crop of the dataset builder, a small window of a
large building.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from sensemap_bench.explore.astar import Path, disk_kernel, inflate, nearest_target, reachable_region
from sensemap_bench.explore.crop import Bounds
from sensemap_bench.explore.frontiers import Clusters, find_clusters
from sensemap_bench.explore.smoothing import shortcut
from sensemap_bench.world.types import UNKNOWN, Pose

#: cells kept around the known box (>= 1: a free cell at the box's edge still sees its unknown neighbour)
VIEW_MARGIN = 2


@dataclass(frozen=True)
class Target:
    """A chosen waypoint: the cell, the path to it (from the robot's cell) and the cluster it serves."""

    cell: tuple[int, int]
    path: Path
    cluster_size: int
    cost: float
    #: indices into ``path.cells`` of the vertices to drive through (None: every cell centre)
    waypoints: np.ndarray | None = None


@dataclass
class PlanOutcome:
    """The result of one planning call: a target (None = nothing left to explore) and bookkeeping."""

    target: Target | None
    n_clusters: int
    n_unreachable: int
    seconds: float


@dataclass
class ExplorerStats:
    """Counters an episode reports (predictions are 0 for the classic explorer)."""

    predictions: int = 0
    prediction_s: float = 0.0
    fusion_s: float = 0.0
    planning_s: float = 0.0
    plans: int = 0
    unreachable_seen: int = 0
    extra: dict = field(default_factory=dict)


class FrontierExplorerBase:
    """Frontier exploration on a planning map; subclasses define the map, its classes and the score.

    ``min_cluster_m``: clusters shorter than this (metres, ≈ cells·m/px) are ignored; ``goal_tolerance_m``:
    the waypoint counts as reached within this distance; ``smooth_paths``: drive the any-angle
    shortcut of the grid path (``explore.smoothing``) instead of its cell-centre staircase (off by
    default so the dataset builder's policy keeps its bytes; the explorer configs turn it on);
    ``commit_to_target``: keep driving to a waypoint until it is reached or its path is blocked, as
    the paper's Alg. 2 does ("while G is available and P ≠ G"), instead of giving it up as soon as a
    scan or prediction makes it stop being a frontier cell; ``keep_target_m``: a waypoint stays a
    target while an uncertain cell of the planning map lies within this distance of it (a square
    window; 0: its 3×3 neighbourhood, i.e. while it is a frontier cell), so a robot that comes near
    enough to see past it does not give it up for a fragment in another direction.
    """

    name = "base"
    #: the map M of ρ (Eq. 11) and of RA (Eq. 12) for this explorer (explore/episode_metrics.py says why)
    rho_map = "observation"
    ra_map = "observation (free cells; the paper reports no RA without a prediction)"

    #: how a cluster's distance is measured: "path" (the path length to its waypoint, what the robot
    #: will drive) or "centroid" (straight-line distance from the robot to the cluster's centroid, as the
    #: paper's Eq. 7 C.dis, source line 233)
    DISTANCES = ("path", "centroid")

    def __init__(self, min_cluster_m: float = 0.25, goal_tolerance_m: float = 0.1,
                 frontier_connectivity: int = 8, distance: str = "path", smooth_paths: bool = False,
                 commit_to_target: bool = False, keep_target_m: float = 0.0):
        if min_cluster_m < 0 or goal_tolerance_m < 0 or keep_target_m < 0:
            raise ValueError(f"{type(self).__name__}: min_cluster_m, goal_tolerance_m and keep_target_m must be >= 0")
        if distance not in self.DISTANCES:
            raise ValueError(f"explorer.distance: expected one of {self.DISTANCES}, got {distance!r}")
        self.distance = distance
        self.min_cluster_m = float(min_cluster_m)
        self.goal_tolerance_m = float(goal_tolerance_m)
        self.frontier_connectivity = int(frontier_connectivity)
        self.smooth_paths = bool(smooth_paths)
        self.commit_to_target = bool(commit_to_target)
        self.keep_target_m = float(keep_target_m)
        self.stats = ExplorerStats()
        self.shape: tuple[int, int] = (0, 0)
        self.mpp = 0.05
        self.radius_px = 0.0
        self._passable: np.ndarray | None = None
        self.last_clusters: Clusters | None = None

    # ------------------------------------------------------------------ lifecycle
    def reset(self, shape: tuple[int, int], meters_per_pixel: float, robot_radius_px: float,
              margin_px: float = 1.0) -> None:
        """New episode. Planning keeps cell centres farther than ``robot_radius_px + margin_px`` from
        obstacles; the margin covers the robot driving *between* cell centres."""
        self.shape = (int(shape[0]), int(shape[1]))
        self.mpp = float(meters_per_pixel)
        self.body_px = float(robot_radius_px)
        self.radius_px = float(robot_radius_px) + float(margin_px)
        self.stats = ExplorerStats()
        self._passable = None
        self._classes = None
        self._known: Bounds | None = None
        self._view: Bounds | None = None
        self.last_clusters = None
        self._escape = disk_kernel(self.radius_px + 1.5).astype(bool)

    def observe(self, obs: np.ndarray, pose: Pose, step: int, changed: Bounds | None = None) -> None:
        """Called after every scan with the updated observation map (in place, never copied).

        ``changed``: the box the scan may have written (the episode passes the scan's patch); None
        = not known, the box of every known cell is recomputed from ``obs`` (a pass over the map).
        """
        self.obs = obs
        self.extend_known(changed if changed is not None else Bounds.of_mask(obs != UNKNOWN))
        self.extend_known(Bounds.of_cell(pose.cell))

    def extend_known(self, box: Bounds) -> None:
        """Grow the known box (a subclass that writes its planning map elsewhere calls this too)."""
        self._known = box if self._known is None else self._known.union(box)
        self._view = None
        self._passable = None
        self._classes = None

    def view(self) -> Bounds:
        """The window every planning step works in: the known box plus ``VIEW_MARGIN``, on the map."""
        if self._view is None:
            known = self._known if self._known is not None else Bounds(0, self.shape[0], 0, self.shape[1])
            self._view = known.padded(VIEW_MARGIN, self.shape)
        return self._view

    # ------------------------------------------------------------------ to override
    def planning_map(self) -> np.ndarray:
        """float32 map (0 free, 1 obstacle, 0.5 unknown scale) the explorer plans on."""
        return self.obs

    def classify(self, m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(free, uncertain, obstacle) bool masks of ``m``, a window of the planning map (cell-wise:
        unknown must come out uncertain)."""
        return m == 0.0, m == UNKNOWN, m == 1.0

    def score_terms(self, clusters: Clusters) -> tuple[np.ndarray, float]:
        """The cost of cluster i is ``a[i] + b·dist[i]`` (``b > 0``; dist in pixels): returns (a, b).
        Classic: path length, (0, 1). The form lets planning stop its search at the cheapest cluster."""
        return np.zeros(clusters.n), 1.0

    def score(self, clusters: Clusters) -> np.ndarray:
        """Cost per cluster (lower is better; inf = unreachable), from ``score_terms``."""
        a, b = self.score_terms(clusters)
        return a + b * clusters.dist

    def reconstruction(self) -> np.ndarray:
        """The final binarised map as bool free mask (for RA)."""
        return self.obs == 0.0

    def prediction_map(self) -> np.ndarray | None:
        """The last predicted map, for pictures; None for an explorer that does not predict."""
        return None

    # ------------------------------------------------------------------ shared machinery
    def classes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``classify`` of the view (``view()``'s window), cached until the next ``observe``."""
        if self._classes is None:
            self._classes = self.classify(self.planning_map()[self.view().slices])
        return self._classes

    def class_maps(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``classify`` of the whole planning map (for tests and pictures; planning uses the view)."""
        return self.classify(self.planning_map())

    def passable(self, pose: Pose) -> np.ndarray:
        """(In the view's window.) Free cells farther than the planning radius from any obstacle of the planning map, plus,
        right around the robot, the free cells that still clear the robot's body by half a diagonal
        step: a robot that finds itself inside a freshly inflated zone (a wall seen late) can drive
        out instead of being stuck, without being sent into the wall."""
        if self._passable is None:
            free, _, obstacle = self.classes()
            passable = free & ~inflate(obstacle, self.radius_px)
            v = self.view()
            r, c = pose.cell[0] - v.r0, pose.cell[1] - v.c0
            h = self._escape.shape[0] // 2
            pad = int(np.ceil(self.body_px)) + 2
            r0, r1 = max(r - h - pad, 0), min(r + h + pad + 1, passable.shape[0])
            c0, c1 = max(c - h - pad, 0), min(c + h + pad + 1, passable.shape[1])
            body_ok = free[r0:r1, c0:c1] & ~inflate(obstacle[r0:r1, c0:c1], self.body_px + 0.75)
            disk = np.zeros((r1 - r0, c1 - c0), bool)
            dr0, dc0 = r - h - r0, c - h - c0  # disk's top-left inside the window (may be negative)
            k = self._escape
            kr0, kc0 = max(-dr0, 0), max(-dc0, 0)
            kr1 = min(k.shape[0], disk.shape[0] - dr0)
            kc1 = min(k.shape[1], disk.shape[1] - dc0)
            disk[dr0 + kr0 : dr0 + kr1, dc0 + kc0 : dc0 + kc1] = k[kr0:kr1, kc0:kc1]
            passable[r0:r1, c0:c1] |= disk & body_ok
            self._passable = passable
        return self._passable

    def plan(self, pose: Pose, banned: np.ndarray | None = None) -> PlanOutcome:
        """Choose the next waypoint: Dijkstra from the robot, clusters, scores, cheapest reachable one.

        ``banned`` marks cells that failed before (the robot could not get there); they are treated as
        unreachable, so a cluster falls back on its other cells or is dropped.
        """
        t0 = time.perf_counter()
        free, uncertain, _ = self.classes()
        passable = self.passable(pose)
        v = self.view()
        start = (pose.cell[0] - v.r0, pose.cell[1] - v.c0)
        reach = reachable_region(passable, start)
        if banned is not None:
            reach &= ~banned[v.slices]
        min_size = max(1, math.ceil(self.min_cluster_m / self.mpp))
        # Targets (reachable cell nearest each centroid) first, then one search for the distances
        # that decide: it stops at the cheapest cluster (exact), the others keep lower bounds.
        clusters = find_clusters(self.planning_map()[v.slices], free, uncertain, np.where(reach, 0.0, np.inf),
                                 min_size=min_size, connectivity=self.frontier_connectivity)
        ok = clusters.reachable
        n_unreach = int((~ok).sum())
        self.stats.unreachable_seen += n_unreach
        target = None
        if ok.any():
            a, b = self.score_terms(clusters)
            idx = np.flatnonzero(ok)
            dist = np.full(clusters.n, np.inf)
            if self.distance == "centroid":
                # C.dis = |centroid - robot| (Eq. 7 as the paper defines it); then the path to the
                # cheapest cluster's waypoint only
                d = np.hypot(clusters.centroid[idx, 0] - start[0], clusters.centroid[idx, 1] - start[1])
                j = idx[int(np.argmin(a[idx] + b * d))]
                _, local = nearest_target(passable, start, clusters.target[[j]], a[[j]], b)
            else:
                d, local = nearest_target(passable, start, clusters.target[idx], a[idx], b)
            dist[idx] = d
            clusters = replace(clusters, dist=dist)
            cost = np.where(ok, a + b * dist, np.inf)
            i = int(np.argmin(cost))
            if math.isfinite(cost[i]) and local.found:
                cell = (int(clusters.target[i, 0]) + v.r0, int(clusters.target[i, 1]) + v.c0)
                path = Path(local.cells + np.array([v.r0, v.c0]), local.length)
                keep = shortcut(passable, local.cells) if self.smooth_paths else None
                target = Target(cell, path, int(clusters.size[i]), float(cost[i]), keep)
        self.last_clusters = clusters.shifted(v.r0, v.c0)
        dt = time.perf_counter() - t0
        self.stats.planning_s += dt
        self.stats.plans += 1
        return PlanOutcome(target, clusters.n, n_unreach, dt)

    def target_valid(self, target: Target, pose: Pose, remaining: np.ndarray) -> bool:
        """A waypoint stays valid while it is still a frontier cell of the planning map (an uncertain
        cell within ``keep_target_m`` of it; not asked with ``commit_to_target``) and the rest of its
        path is still passable (new scans or predictions can close it)."""
        t0 = time.perf_counter()
        v = self.view()
        r, c = target.cell[0] - v.r0, target.cell[1] - v.c0
        free, uncertain, _ = self.classes()
        ok = 0 <= r < free.shape[0] and 0 <= c < free.shape[1] and bool(free[r, c])
        if ok and not self.commit_to_target:
            h = max(1, round(self.keep_target_m / self.mpp))
            r0, r1 = max(r - h, 0), min(r + h + 1, free.shape[0])
            c0, c1 = max(c - h, 0), min(c + h + 1, free.shape[1])
            ok = bool(uncertain[r0:r1, c0:c1].any())
        if ok and len(remaining):
            passable = self.passable(pose)
            rows, cols = remaining[:, 0] - v.r0, remaining[:, 1] - v.c0
            inside = (rows >= 0) & (rows < passable.shape[0]) & (cols >= 0) & (cols < passable.shape[1])
            ok = bool(inside.all()) and bool(passable[rows, cols].all())
        self.stats.planning_s += time.perf_counter() - t0
        return ok
