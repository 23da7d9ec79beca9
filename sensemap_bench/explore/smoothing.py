"""Any-angle shortcuts of a grid path: keep only the vertices a straight drive cannot skip.

A shortest path on the 8-connected grid towards a direction that is not a multiple of 45° is a
staircase of straight and diagonal moves. The motion model rotates in place before every heading
change (``world.robot.MotionModel``), so a robot following the cell centres spends a large share
of its time turning 45° back and forth (measured: about half of the simulated time on the test
office, ``turn_share``) and covers nothing while doing so. A robot would drive the straight line.

``shortcut`` keeps, from each kept vertex, the farthest later vertex that is in line of sight over
the passable cells (the segment sampled every ``step`` px, each sample's cell passable), greedily.
Every sample of the result lies in a passable cell, whose centre is farther than robot radius +
margin from any obstacle, and a point of the cell is at most √2/2 px from its centre, so the
planning margin (≥ 1 px) still keeps the disk off obstacle cell centres; the episode checks every
drive on the true map as before.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def _visible(passable, r0, c0, r1, c1, step):
    # cell centres at +0.5: sample the segment between the two centres
    dr, dc = r1 - r0, c1 - c0
    n = int(np.ceil(np.sqrt(dr * dr + dc * dc) / step)) + 1
    H, W = passable.shape
    for k in range(n + 1):
        t = k / n
        y = r0 + 0.5 + t * dr
        x = c0 + 0.5 + t * dc
        r, c = int(np.floor(y)), int(np.floor(x))
        if r < 0 or c < 0 or r >= H or c >= W or not passable[r, c]:
            return False
    return True


@njit(cache=True)
def _shortcut(passable, cells, step, max_skip):
    n = cells.shape[0]
    keep = np.empty(n, np.int64)
    m = 0
    i = 0
    keep[m] = 0
    m += 1
    while i < n - 1:
        j = i + 1
        # extend while the straight line stays visible (the next vertex always is: grid neighbours)
        while j + 1 < n and j + 1 - i <= max_skip and _visible(passable, cells[i, 0], cells[i, 1],
                                                                cells[j + 1, 0], cells[j + 1, 1], step):
            j += 1
        keep[m] = j
        m += 1
        i = j
    return keep[:m]


def shortcut(passable: np.ndarray, cells: np.ndarray, step: float = 0.25, max_skip: int = 400) -> np.ndarray:
    """Indices into ``cells`` (N×2 row/col, start first) of the vertices to drive through: first and
    last always kept. ``max_skip`` bounds one straight segment (cost is linear in it)."""
    cells = np.ascontiguousarray(cells, dtype=np.int64)
    if len(cells) <= 2:
        return np.arange(len(cells))
    return _shortcut(np.ascontiguousarray(passable, dtype=np.bool_), cells, float(step), int(max_skip))


def polyline_cells(points_xy: np.ndarray, step: float = 0.5) -> np.ndarray:
    """The (row, col) cells a polyline of (x, y) points passes through, sampled every ``step`` px,
    in order, consecutive repeats dropped."""
    p = np.asarray(points_xy, dtype=np.float64).reshape(-1, 2)
    if len(p) == 1:
        return np.floor(p[:, ::-1]).astype(np.int64)
    seg = np.diff(p, axis=0)
    length = np.hypot(seg[:, 0], seg[:, 1])
    n = np.maximum(1, np.ceil(length / step).astype(np.int64))
    which = np.repeat(np.arange(len(seg)), n)
    first = np.repeat(np.cumsum(n) - n, n)
    t = (np.arange(int(n.sum())) - first) / np.repeat(n, n)
    pts = np.vstack([p[:-1][which] + t[:, None] * seg[which], p[-1:]])
    cells = np.floor(pts[:, ::-1]).astype(np.int64)
    change = np.ones(len(cells), bool)
    change[1:] = np.any(cells[1:] != cells[:-1], axis=1)
    return cells[change]
