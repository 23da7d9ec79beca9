"""FloorPlan -> occupancy grid (0 free / 1 obstacle, outside = obstacle) and the valid start region."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import cv2
import numpy as np

from sensemap_bench.world.floorplan import FloorPlan
from sensemap_bench.world.robot import clearance_map
from sensemap_bench.world.types import GRID_FREE, GRID_OBSTACLE, Pose

_SHIFT = 4  # cv2 sub-pixel bits: vertices are placed to 1/16 px
_ONE = 1 << _SHIFT


@dataclass(eq=False)
class WorldMap:
    """A rasterised floor plan. ``origin_m`` is the plan coordinate of the grid's top-left corner."""

    grid: np.ndarray
    meters_per_pixel: float
    map_id: str
    source: str
    start_mask: np.ndarray
    robot_radius_px: float = 0.0
    origin_m: tuple[float, float] = (0.0, 0.0)
    meta: dict = field(default_factory=dict)
    #: distance (px) from each cell centre to the nearest obstacle cell centre: computed once per map,
    #: the start region and the collision checks of every episode on the map share it
    clearance: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self):
        if self.clearance is None:
            self.clearance = clearance_map(self.grid)

    @property
    def free_mask(self) -> np.ndarray:
        """Mask of the free cells."""
        return self.grid == GRID_FREE

    @property
    def shape(self) -> tuple[int, int]:
        """Grid shape (rows, cols)."""
        return self.grid.shape  # type: ignore[return-value]

    @cached_property
    def start_cells(self) -> np.ndarray:
        """Flat indices of ``start_mask``'s cells, in row-major order (computed once per map)."""
        return np.flatnonzero(self.start_mask)

    def sample_start(self, rng: np.random.Generator) -> Pose:
        """A uniformly random start cell centre (from ``start_mask``) and heading."""
        cells = self.start_cells
        if len(cells) == 0:
            raise ValueError(f"{self.source}:{self.map_id}: no valid start cell (robot radius {self.robot_radius_px} px)")
        r, c = divmod(int(cells[int(rng.integers(len(cells)))]), self.grid.shape[1])
        return Pose(float(c) + 0.5, float(r) + 0.5, float(rng.uniform(-np.pi, np.pi)))

    def to_pixels(self, xy_m: np.ndarray) -> np.ndarray:
        """Plan metres -> continuous pixel coordinates (x = column, y = row, cell centres at .5)."""
        return (np.asarray(xy_m, dtype=np.float64) - np.asarray(self.origin_m)) / self.meters_per_pixel


def _cv_points(pts_m: np.ndarray, origin: np.ndarray, mpp: float) -> np.ndarray:
    # cv2 puts pixel centres on integers; our continuous frame puts them at .5.
    px = (pts_m - origin) / mpp - 0.5
    return np.round(px * _ONE).astype(np.int32)


def plan_to_grid(plan: FloorPlan, meters_per_pixel: float, pad_px: int) -> tuple[np.ndarray, tuple[float, float]]:
    """The occupancy grid of a plan and the plan coordinate of its top-left corner."""
    if meters_per_pixel <= 0:
        raise ValueError(f"meters_per_pixel must be > 0, got {meters_per_pixel}")
    x0, y0, x1, y1 = plan.bbox
    w = int(np.ceil((x1 - x0) / meters_per_pixel)) + 2 * pad_px + 1
    h = int(np.ceil((y1 - y0) / meters_per_pixel)) + 2 * pad_px + 1
    origin = np.array([x0 - pad_px * meters_per_pixel, y0 - pad_px * meters_per_pixel])
    if plan.is_raster:
        occ = plan.occupancy
        res = float(plan.occupancy_resolution)
        scale = res / meters_per_pixel
        tw, th = max(1, int(round(occ.shape[1] * scale))), max(1, int(round(occ.shape[0] * scale)))  # noqa: RUF046 - numpy<2
        if scale < 1:  # downsampling: a cell is free only if everything it covers is free
            frac = cv2.resize(occ.astype(np.float32), (tw, th), interpolation=cv2.INTER_AREA)
            body = (frac > 1e-6).astype(np.uint8)
        else:
            body = cv2.resize(occ, (tw, th), interpolation=cv2.INTER_NEAREST)
        grid = np.ones((th + 2 * pad_px, tw + 2 * pad_px), dtype=np.uint8)
        grid[pad_px : pad_px + th, pad_px : pad_px + tw] = body
        return grid, (float(origin[0]), float(origin[1]))
    grid = np.full((h, w), GRID_OBSTACLE, dtype=np.uint8)
    polys = [_cv_points(p, origin, meters_per_pixel) for p in plan.free_polygons if len(p) >= 3]
    for poly in polys:  # one call each: cv2.fillPoly applies even-odd across the polygons of one call
        cv2.fillPoly(grid, [poly], GRID_FREE, lineType=cv2.LINE_8, shift=_SHIFT)
    if len(plan.walls):
        segs = _cv_points(plan.walls.reshape(-1, 2), origin, meters_per_pixel).reshape(-1, 2, 2)
        cv2.polylines(grid, list(segs), False, GRID_OBSTACLE, thickness=1, lineType=cv2.LINE_8, shift=_SHIFT)
    return grid, (float(origin[0]), float(origin[1]))


def start_region(grid: np.ndarray, robot_radius_px: float, clearance: np.ndarray | None = None) -> np.ndarray:
    """Free cells whose centre is farther than the robot radius from every obstacle cell, restricted to
    the largest connected piece of that region (where a robot of that radius can actually drive)."""
    clearance = clearance_map(grid) if clearance is None else clearance
    ok = (clearance > robot_radius_px).astype(np.uint8)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(ok, connectivity=4)
    if n <= 1:
        return np.zeros_like(ok, dtype=bool)
    biggest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    return labels == biggest


def rasterize(plan: FloorPlan, meters_per_pixel: float, robot_radius_px: float, pad_px: int = 8) -> WorldMap:
    """Rasterise a plan at ``meters_per_pixel`` with ``pad_px`` obstacle cells around its bounding box."""
    grid, origin = plan_to_grid(plan, meters_per_pixel, pad_px)
    clearance = clearance_map(grid)
    return WorldMap(
        grid=grid,
        meters_per_pixel=float(meters_per_pixel),
        map_id=plan.id,
        source=plan.source,
        start_mask=start_region(grid, robot_radius_px, clearance),
        robot_radius_px=float(robot_radius_px),
        origin_m=origin,
        meta=dict(plan.meta),
        clearance=clearance,
    )
