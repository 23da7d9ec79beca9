"""A disk robot on the true map, and the kinematic time model used to time explorer paths."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from sensemap_bench.world.types import GRID_FREE, Pose


def clearance_map(grid: np.ndarray) -> np.ndarray:
    """float32 distance (px) from each cell centre to the nearest obstacle cell centre (0 on obstacles)."""
    return cv2.distanceTransform((grid == GRID_FREE).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)


class Robot:
    """A disk of ``radius_px``. A position is free when no obstacle cell centre lies within the radius
    (and the position is on the map); a segment is free when every point along it is. Without
    ``exact`` the test is a bound that can call a position up to 0.71 px clear of the radius blocked."""

    def __init__(self, radius_px: float, exact: bool = False):
        if radius_px < 0:
            raise ValueError(f"Robot.radius_px: expected >= 0, got {radius_px}")
        self.radius_px = float(radius_px)
        #: False: a point is free when its cell centre's clearance minus its offset from that centre
        #: exceeds the radius (a bound, up to 0.71 px too strict); True: where that bound fails, the
        #: distance to the obstacle cell centres around it decides, as the class docstring says
        self.exact = bool(exact)
        self._cache_key: int | None = None
        self._clearance: np.ndarray | None = None

    def clearance(self, grid: np.ndarray) -> np.ndarray:
        """Distance (px) from each cell centre to the nearest obstacle cell centre (cached per grid)."""
        if self._cache_key != id(grid) or self._clearance is None or self._clearance.shape != grid.shape:
            self.use_clearance(grid, clearance_map(grid))
        return self._clearance

    def use_clearance(self, grid: np.ndarray, clearance: np.ndarray) -> None:
        """Take ``grid``'s clearance map as already computed (``WorldMap.clearance``: once per map)."""
        self._cache_key, self._clearance = id(grid), clearance

    def is_free(self, grid: np.ndarray, x: float, y: float) -> bool:
        """Whether the robot's disc at (``x``, ``y``) px fits in the free space of ``grid``."""
        ok = self.free_points(grid, np.array([[x, y]], dtype=np.float64))
        return bool(ok[0])

    def free_points(self, grid: np.ndarray, xy: np.ndarray) -> np.ndarray:
        """Vectorised ``is_free`` for (N, 2) pixel positions (x = column, y = row)."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        h, w = grid.shape
        c = np.floor(xy[:, 0]).astype(np.int64)
        r = np.floor(xy[:, 1]).astype(np.int64)
        inside = (c >= 0) & (r >= 0) & (c < w) & (r < h)
        out = np.zeros(len(xy), dtype=bool)
        clear = self.clearance(grid)
        # Cell-centre clearance minus the offset of the point from its cell centre bounds the true one.
        off = np.hypot(xy[inside, 0] - (c[inside] + 0.5), xy[inside, 1] - (r[inside] + 0.5))
        ri, ci = r[inside], c[inside]
        free, room = grid[ri, ci] == GRID_FREE, clear[ri, ci]
        ok = free & (room - off > self.radius_px)
        if self.exact:
            # clearance + offset bounds the true distance from above: only the points between the
            # bounds need the obstacle cells around them
            maybe = np.flatnonzero(free & ~ok & (room + off > self.radius_px))
            if len(maybe):
                ok[maybe] = self._exact_free(grid, xy[inside][maybe], ri[maybe], ci[maybe])
        out[inside] = ok
        return out

    def _exact_free(self, grid: np.ndarray, xy: np.ndarray, r: np.ndarray, c: np.ndarray) -> np.ndarray:
        """Whether no obstacle cell centre lies within the radius of each point (the cells around it)."""
        k = int(np.ceil(self.radius_px)) + 1
        d = np.arange(-k, k + 1)
        rr = np.clip(r[:, None, None] + d[None, :, None], 0, grid.shape[0] - 1)
        cc = np.clip(c[:, None, None] + d[None, None, :], 0, grid.shape[1] - 1)
        dist2 = (rr + 0.5 - xy[:, 1, None, None]) ** 2 + (cc + 0.5 - xy[:, 0, None, None]) ** 2
        hit = (grid[rr, cc] != GRID_FREE) & (dist2 <= self.radius_px ** 2)
        return ~hit.reshape(len(xy), -1).any(axis=1)

    def segment_free(self, grid: np.ndarray, p0: tuple[float, float] | Pose, p1: tuple[float, float] | Pose,
                     step_px: float = 0.5) -> bool:
        """Whether the disk can slide from ``p0`` to ``p1`` (sampled every ``step_px``)."""
        a = np.array([p0.x, p0.y] if isinstance(p0, Pose) else p0, dtype=np.float64)
        b = np.array([p1.x, p1.y] if isinstance(p1, Pose) else p1, dtype=np.float64)
        return self.polyline_free(grid, np.stack([a, b]), step_px)

    def polyline_free(self, grid: np.ndarray, points: np.ndarray, step_px: float = 0.5) -> bool:
        """Whether the disk can slide along the polyline ``points`` (N×2, x/y), every segment sampled
        as ``segment_free`` samples it, all in one vectorised check."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        seg = np.diff(pts, axis=0)
        length = np.hypot(seg[:, 0], seg[:, 1])
        n = np.maximum(2, np.ceil(length / step_px).astype(np.int64) + 1)
        which = np.repeat(np.arange(len(seg)), n)
        # position of each sample along its own segment, 0 .. 1 inclusive
        first = np.repeat(np.cumsum(n) - n, n)
        t = (np.arange(int(n.sum())) - first) / np.repeat(n - 1, n)
        samples = pts[:-1][which] + t[:, None] * seg[which]
        return bool(np.all(self.free_points(grid, samples)))


@dataclass(frozen=True)
class MotionModel:
    """Differential-drive timing: rotate in place at ``angular_speed_rps`` to face each segment, then
    drive it at ``linear_speed_mps``. ``path_time`` is what exploration-time metrics integrate."""

    linear_speed_mps: float = 0.5
    angular_speed_rps: float = 1.0

    def __post_init__(self):
        if self.linear_speed_mps <= 0 or self.angular_speed_rps <= 0:
            raise ValueError("MotionModel: speeds must be > 0")

    def path_time(self, path_px: np.ndarray, meters_per_pixel: float, start_theta: float | None = None) -> float:
        """Seconds to follow an (N, 2) pixel polyline (x, y), starting with heading ``start_theta``."""
        return sum(self.path_times(path_px, meters_per_pixel, start_theta))

    def path_times(self, path_px: np.ndarray, meters_per_pixel: float,
                   start_theta: float | None = None) -> tuple[float, float]:
        """(driving, turning) seconds of ``path_time`` (the share spent turning is an efficiency figure)."""
        p = np.asarray(path_px, dtype=np.float64).reshape(-1, 2)
        if len(p) < 2:
            return 0.0, 0.0
        d = np.diff(p, axis=0)
        length = np.hypot(d[:, 0], d[:, 1])
        keep = length > 1e-9
        d, length = d[keep], length[keep]
        if len(d) == 0:
            return 0.0, 0.0
        heading = np.arctan2(d[:, 1], d[:, 0])
        prev = np.concatenate([[heading[0] if start_theta is None else start_theta], heading[:-1]])
        turn = np.abs(np.angle(np.exp(1j * (heading - prev))))
        return float(length.sum() * meters_per_pixel / self.linear_speed_mps), float(turn.sum() / self.angular_speed_rps)
