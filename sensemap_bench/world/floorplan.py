"""The source-independent floor plan: vector geometry in metres (or a raster for ROS maps) plus rooms.

Every loader (HouseExpo JSON, KTH XML, ROS map_server maps, the procedural generator) produces a
``FloorPlan``; :func:`sensemap_bench.world.raster.rasterize` is the only place that turns one into a grid,
so all sources share one rasterisation rule.

Coordinates use image axes for every source: ``x`` to the right (grid column), ``y`` *down* (grid row).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numba as nb
import numpy as np

CORRIDOR_PATTERN = re.compile(r"KORR|CORRIDOR|HALLWAY|^HALL$|PASSAGE|ENTRYWAY|LOBBY", re.IGNORECASE)


class FloorPlanError(ValueError):
    """A floor-plan file is malformed; the message names the file, the field and what was expected."""


def is_corridor(category: str) -> bool:
    """Whether a room label (HouseExpo/SUNCG, KTH Swedish codes, procedural) denotes circulation space."""
    return bool(CORRIDOR_PATTERN.search(category.strip()))


def polygon_area(poly: np.ndarray) -> float:
    """Unsigned shoelace area of an (N, 2) polygon."""
    x, y = poly[:, 0], poly[:, 1]
    return float(abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) / 2.0)


@dataclass(frozen=True, eq=False)
class Room:
    """A labelled room: its bounding box ``(x0, y0, x1, y1)`` in metres and, where known, its polygon."""

    category: str
    bbox: tuple[float, float, float, float]
    polygon: np.ndarray | None = None

    @property
    def area_m2(self) -> float:
        """Room area in m²: of its polygon, or of its bounding box when it has none."""
        if self.polygon is not None and len(self.polygon) >= 3:
            return polygon_area(self.polygon)
        x0, y0, x1, y1 = self.bbox
        return max(0.0, x1 - x0) * max(0.0, y1 - y0)

    @property
    def is_corridor(self) -> bool:
        """Whether the room's category is a corridor."""
        return is_corridor(self.category)


@dataclass(frozen=True, eq=False)
class FloorPlan:
    """One floor of one building.

    Rasterisation rule (see ``raster.rasterize``): everything starts as obstacle; ``free_polygons`` are
    filled free; then ``walls`` (segments ``x0, y0, x1, y1``) are drawn as one-cell obstacle lines. A
    raster source instead sets ``occupancy`` (uint8, 0 free / 1 obstacle, row 0 at ``bbox`` top) with
    ``occupancy_resolution`` metres per cell and no polygons.
    """

    id: str
    source: str
    bbox: tuple[float, float, float, float]
    free_polygons: tuple[np.ndarray, ...] = ()
    walls: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    rooms: tuple[Room, ...] = ()
    occupancy: np.ndarray | None = None
    occupancy_resolution: float | None = None
    meta: dict = field(default_factory=dict)

    @property
    def width_m(self) -> float:
        """Plan width in metres (its bounding box)."""
        return self.bbox[2] - self.bbox[0]

    @property
    def height_m(self) -> float:
        """Plan height in metres (its bounding box)."""
        return self.bbox[3] - self.bbox[1]

    @property
    def is_raster(self) -> bool:
        """Whether the plan is an occupancy grid rather than polygons."""
        return self.occupancy is not None


def geometry_bbox(polys: list[np.ndarray] | tuple[np.ndarray, ...], walls: np.ndarray) -> tuple[float, ...]:
    """Tight ``(xmin, ymin, xmax, ymax)`` of polygons and wall segments."""
    pts = [p.reshape(-1, 2) for p in polys]
    if len(walls):
        pts.append(walls.reshape(-1, 2))
    allp = np.concatenate(pts, axis=0)
    return (float(allp[:, 0].min()), float(allp[:, 1].min()), float(allp[:, 0].max()), float(allp[:, 1].max()))


def segments_self_cross(poly: np.ndarray) -> bool:
    """True if a closed polygon has two non-adjacent edges that properly cross. Touching or collinear
    edges, as HouseExpo's wall slits produce, are not crossings. Sweep over edges sorted by x (numba),
    near-linear for floor plans."""
    p = np.ascontiguousarray(poly, dtype=np.float64)
    if len(p) < 4:
        return False
    return bool(_self_cross_kernel(p))


@nb.njit(cache=True)
def _orient(ax, ay, bx, by, cx, cy):
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


@nb.njit(cache=True)
def _self_cross_kernel(p):
    n = p.shape[0]
    x0 = np.empty(n)
    x1 = np.empty(n)
    for i in range(n):
        j = i + 1 if i + 1 < n else 0
        x0[i] = min(p[i, 0], p[j, 0])
        x1[i] = max(p[i, 0], p[j, 0])
    order = np.argsort(x0)
    eps = 1e-12
    for a in range(n):
        i = order[a]
        i2 = i + 1 if i + 1 < n else 0
        ylo = min(p[i, 1], p[i2, 1])
        yhi = max(p[i, 1], p[i2, 1])
        for b in range(a + 1, n):
            j = order[b]
            if x0[j] > x1[i]:
                break
            d = abs(i - j)
            if d <= 1 or d == n - 1:
                continue
            j2 = j + 1 if j + 1 < n else 0
            if max(p[j, 1], p[j2, 1]) < ylo or min(p[j, 1], p[j2, 1]) > yhi:
                continue
            o1 = _orient(p[i, 0], p[i, 1], p[i2, 0], p[i2, 1], p[j, 0], p[j, 1])
            o2 = _orient(p[i, 0], p[i, 1], p[i2, 0], p[i2, 1], p[j2, 0], p[j2, 1])
            o3 = _orient(p[j, 0], p[j, 1], p[j2, 0], p[j2, 1], p[i, 0], p[i, 1])
            o4 = _orient(p[j, 0], p[j, 1], p[j2, 0], p[j2, 1], p[i2, 0], p[i2, 1])
            if o1 * o2 < -eps and o3 * o4 < -eps:
                return True
    return False
