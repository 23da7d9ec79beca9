"""Windows on the global map: where a robot-centred crop lies, so predictions can be fused back
(Eq. 6), and the box of known cells an explorer plans in.

``sensemap_bench.world.observation.local_crop`` cuts the crop (rows ``cy-half .. cy+half-1``, padded
beyond the map edge); this gives the same window's placement: the part of it on the map (``map_sl``)
and where that part sits inside the crop (``crop_sl``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sensemap_bench.world.types import Pose


@dataclass(frozen=True)
class Window:
    """A side×side window whose top-left map cell is (r0, c0)."""

    r0: int
    c0: int
    side: int
    map_sl: tuple[slice, slice]
    crop_sl: tuple[slice, slice]


def window(shape: tuple[int, int], pose: Pose, side: int) -> Window:
    """The side×side window centred on the robot's cell (the robot sits at index side // 2)."""
    if side <= 0 or side % 2:
        raise ValueError(f"crop side must be even and > 0, got {side}")
    r, c = pose.cell
    r0, c0 = r - side // 2, c - side // 2
    H, W = shape
    mr0, mr1 = max(r0, 0), min(r0 + side, H)
    mc0, mc1 = max(c0, 0), min(c0 + side, W)
    if mr0 >= mr1 or mc0 >= mc1:
        return Window(r0, c0, side, (slice(0, 0), slice(0, 0)), (slice(0, 0), slice(0, 0)))
    return Window(r0, c0, side, (slice(mr0, mr1), slice(mc0, mc1)),
                  (slice(mr0 - r0, mr1 - r0), slice(mc0 - c0, mc1 - c0)))


@dataclass(frozen=True)
class Bounds:
    """A half-open box of map cells, rows ``r0:r1`` and columns ``c0:c1``.

    Explorers plan inside the box of cells their planning map knows (plus a margin) instead of over
    the whole map: everything outside is unknown, so no frontier, obstacle or passable cell lies
    there, and the results are the same at a cost that follows the explored part, not the map.
    """

    r0: int
    r1: int
    c0: int
    c1: int

    @property
    def slices(self) -> tuple[slice, slice]:
        """Row and column slices of this box, to index a grid."""
        return slice(self.r0, self.r1), slice(self.c0, self.c1)

    @property
    def empty(self) -> bool:
        """Whether the box covers no cell."""
        return self.r0 >= self.r1 or self.c0 >= self.c1

    def union(self, other: Bounds | None) -> Bounds:
        """Smallest box covering this one and ``other`` (an empty or missing box adds nothing)."""
        if other is None or other.empty:
            return self
        if self.empty:
            return other
        return Bounds(min(self.r0, other.r0), max(self.r1, other.r1), min(self.c0, other.c0), max(self.c1, other.c1))

    def padded(self, pad: int, shape: tuple[int, int]) -> Bounds:
        """Grown by ``pad`` cells on every side and clipped to a map of ``shape``."""
        return Bounds(max(self.r0 - pad, 0), min(self.r1 + pad, shape[0]),
                      max(self.c0 - pad, 0), min(self.c1 + pad, shape[1]))

    @classmethod
    def of_cell(cls, cell: tuple[int, int]) -> Bounds:
        """The one-cell box at ``cell`` (row, col)."""
        return cls(cell[0], cell[0] + 1, cell[1], cell[1] + 1)

    @classmethod
    def of_slices(cls, sl: tuple[slice, slice]) -> Bounds:
        """The box of a (rows, cols) pair of slices."""
        return cls(sl[0].start, sl[0].stop, sl[1].start, sl[1].stop)

    @classmethod
    def of_mask(cls, mask: np.ndarray) -> Bounds:
        """The tight box of the True cells of a 2-D mask (empty when there are none)."""
        rows = np.flatnonzero(mask.any(axis=1))
        if len(rows) == 0:
            return cls(0, 0, 0, 0)
        cols = np.flatnonzero(mask.any(axis=0))
        return cls(int(rows[0]), int(rows[-1]) + 1, int(cols[0]), int(cols[-1]) + 1)

    @classmethod
    def of_scan(cls, scan) -> Bounds | None:
        """The cells a LiDAR scan may have written (its label patch), or None when it does not say."""
        offset, labels = getattr(scan, "offset", None), getattr(scan, "labels", None)
        if offset is None or labels is None:
            return None
        return cls(int(offset[0]), int(offset[0]) + labels.shape[0], int(offset[1]), int(offset[1]) + labels.shape[1])
