"""Grid path planning: obstacle inflation, A* and a Dijkstra distance field on the 8-connected grid.

Moves are the 8 neighbours; straight moves cost 1 pixel, diagonal moves √2, and a diagonal move is only
allowed when both orthogonal cells it squeezes between are passable (no corner cutting), so a path
never slips through the gap between two diagonally touching obstacle cells.

The kernels are compiled with numba (a Python heapq A* takes ~1 s corner to corner on a 640×640 map;
this one a few milliseconds, see ``benchmarks/explore.py``). The heap is an array binary heap with
lazy deletion; A* uses the octile heuristic, which is consistent, so the first time the goal is popped
its cost is optimal. Ties on f are broken towards the larger g (smaller h), which keeps the number of
expanded cells small in open rooms without giving up optimality.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numba import njit

SQRT2 = math.sqrt(2.0)


@dataclass(frozen=True)
class Path:
    """A planned path: ``cells`` (N×2 int, row/col, start first, goal last) and its length in pixels."""

    cells: np.ndarray
    length: float

    @property
    def found(self) -> bool:
        """Whether a path to the goal exists."""
        return len(self.cells) > 0


NO_PATH = Path(np.zeros((0, 2), dtype=np.int64), math.inf)


def disk_kernel(radius_px: float) -> np.ndarray:
    """uint8 structuring element of the cells whose centre lies within ``radius_px`` of the centre cell."""
    r = math.floor(max(radius_px, 0.0))
    yy, xx = np.mgrid[-r : r + 1, -r : r + 1]
    return ((yy * yy + xx * xx) <= radius_px * radius_px + 1e-9).astype(np.uint8)


def inflate(obstacle: np.ndarray, radius_px: float) -> np.ndarray:
    """Cells whose centre is within ``radius_px`` of an obstacle cell's centre (bool H×W).

    A disk robot of that radius centred on any other cell touches no obstacle cell centre.
    """
    if obstacle.ndim != 2:
        raise ValueError(f"inflate: obstacle must be a 2-D mask, got shape {obstacle.shape}")
    mask = np.ascontiguousarray(obstacle, dtype=np.uint8)
    if radius_px < 1.0:
        return mask.astype(bool)
    return cv2.dilate(mask, disk_kernel(radius_px), borderType=cv2.BORDER_CONSTANT, borderValue=0).astype(bool)


# --------------------------------------------------------------------------- compiled kernels


# Tie-break weight: the key is g + (1 + _EPS)·h, i.e. f with ties broken towards the larger g. The
# returned length exceeds the optimum by at most _EPS·h (< 1e-6 px on a 1000-px map), far below the
# smallest gap between two distinct lengths a + b·√2 on such maps, so the path is an optimal one.
_EPS = 1e-9


@njit(cache=True)
def _search(passable, sr, sc, gr, gc, targets, t_a, t_b):
    """A* from (sr, sc) to (gr, gc) on ``passable``; with gr < 0 a Dijkstra.

    The Dijkstra runs over the whole reachable region unless ``targets`` (padded flat indices) are
    given with ``t_b > 0``: each target i then costs ``t_a[i] + t_b·g``, and the search stops as soon
    as the cell it settles is so far that no unsettled target can beat the cheapest settled one
    (``min(t_a) + t_b·g > best``). Settled targets have exact g; the rest lie at least that far.

    Works on a copy padded with one impassable cell on every side, so neighbours need no bounds
    checks; flat indices. The open list is an indexed 4-ary heap with decrease-key (each cell is in
    it at most once: half the pops of a lazy-deletion heap), written inline (numba passes arrays
    between functions with reference counting, which cost 3× here). Returns (g, parent) flat over
    the *padded* grid.
    """
    H, W = passable.shape
    Wp = W + 2
    n = (H + 2) * Wp
    free = np.zeros(n, np.bool_)
    for r in range(H):
        base = (r + 1) * Wp + 1
        for c in range(W):
            free[base + c] = passable[r, c]
    g = np.full(n, np.inf)
    parent = np.full(n, -1, np.int64)
    pos = np.full(n, -1, np.int32)  # heap slot, -1 never opened, -2 closed
    off = np.array([-Wp, Wp, -1, 1, -Wp - 1, -Wp + 1, Wp - 1, Wp + 1], np.int64)
    # for diagonal k (4..7) the two orthogonal cells it squeezes between
    o1 = np.array([0, 0, 0, 0, -Wp, -Wp, Wp, Wp], np.int64)
    o2 = np.array([0, 0, 0, 0, -1, 1, -1, 1], np.int64)
    dr = np.array([-1, 1, 0, 0, -1, -1, 1, 1], np.int64)
    dc = np.array([0, 0, -1, 1, -1, 1, -1, 1], np.int64)
    tr = gr + 1
    tc = gc + 1
    early = t_b > 0.0 and targets.shape[0] > 0
    tslot = np.full(n if early else 1, -1, np.int32)
    a_min = np.inf
    if early:
        for i in range(targets.shape[0]):
            tslot[targets[i]] = i
            a_min = min(a_min, t_a[i])
    best = np.inf
    slack = 1e-9
    cap = 4096
    hk = np.empty(cap, np.float64)
    hn = np.empty(cap, np.int64)
    sqrt2 = math.sqrt(2.0)
    w = 1.0 + _EPS
    s = (sr + 1) * Wp + sc + 1
    goal = (gr + 1) * Wp + gc + 1 if gr >= 0 else -1
    g[s] = 0.0
    hk[0] = 0.0
    hn[0] = s
    pos[s] = 0
    size = 1
    while size > 0:
        u = hn[0]
        if early:
            if a_min + t_b * g[u] > best + slack * (1.0 + abs(best)):
                break
            i = tslot[u]
            if i >= 0:
                best = min(best, t_a[i] + t_b * g[u])
        pos[u] = -2
        size -= 1
        if size > 0:
            lk = hk[size]
            ln = hn[size]
            i = 0
            while True:
                m = 4 * i + 1
                if m >= size:
                    break
                end = min(m + 4, size)
                b = m
                bk = hk[m]
                for q in range(m + 1, end):
                    if hk[q] < bk:
                        bk = hk[q]
                        b = q
                if bk < lk:
                    hk[i] = bk
                    hn[i] = hn[b]
                    pos[hn[b]] = i
                    i = b
                else:
                    break
            hk[i] = lk
            hn[i] = ln
            pos[ln] = i
        if u == goal:
            break
        gu = g[u]
        ur = u // Wp
        uc = u - ur * Wp
        for k in range(8):
            v = u + off[k]
            if not free[v] or pos[v] == -2:
                continue
            if k >= 4:
                if not free[u + o1[k]] or not free[u + o2[k]]:
                    continue
                nv = gu + sqrt2
            else:
                nv = gu + 1.0
            if nv < g[v]:
                g[v] = nv
                parent[v] = u
                key = nv
                if goal >= 0:
                    ar = abs(ur + dr[k] - tr)
                    ac = abs(uc + dc[k] - tc)
                    key += w * ((ar + ac) + (sqrt2 - 2.0) * min(ar, ac))
                j = pos[v]
                if j < 0:  # not in the heap yet: append
                    if size == hk.shape[0]:
                        nk = np.empty(2 * size, np.float64)
                        nn = np.empty(2 * size, np.int64)
                        nk[:size] = hk
                        nn[:size] = hn
                        hk = nk
                        hn = nn
                    j = size
                    size += 1
                while j > 0:  # sift up (a decrease-key starts from the cell's slot)
                    p = (j - 1) >> 2
                    if key < hk[p]:
                        hk[j] = hk[p]
                        hn[j] = hn[p]
                        pos[hn[p]] = j
                        j = p
                    else:
                        break
                hk[j] = key
                hn[j] = v
                pos[v] = j
    return g, parent, pos


@njit(cache=True)
def _trace(parent, goal, Wp):
    """Cells (row, col, unpadded) from the start to ``goal`` (a padded flat index)."""
    count = 0
    v = goal
    while v >= 0:
        count += 1
        v = parent[v]
    out = np.empty((count, 2), np.int64)
    v = goal
    i = count - 1
    while v >= 0:
        out[i, 0] = v // Wp - 1
        out[i, 1] = v % Wp - 1
        i -= 1
        v = parent[v]
    return out


# --------------------------------------------------------------------------- public API


def _check(passable: np.ndarray, cell: tuple[int, int], what: str) -> tuple[int, int]:
    if passable.ndim != 2:
        raise ValueError(f"planner: passable must be a 2-D mask, got shape {passable.shape}")
    r, c = int(cell[0]), int(cell[1])
    if not (0 <= r < passable.shape[0] and 0 <= c < passable.shape[1]):
        raise ValueError(f"planner: {what} cell {(r, c)} lies outside the {passable.shape} grid")
    return r, c


def astar(passable: np.ndarray, start: tuple[int, int], goal: tuple[int, int]) -> Path:
    """Shortest 8-connected path (√2 diagonals, no corner cutting) from ``start`` to ``goal`` (row, col).

    ``passable`` is a bool mask (True = the robot centre may be there, i.e. free and not inflated).
    The start cell counts as passable even when it is not (the robot is there). Returns ``NO_PATH``
    when the goal is unreachable or impassable.
    """
    sr, sc = _check(passable, start, "start")
    gr, gc = _check(passable, goal, "goal")
    mask = np.ascontiguousarray(passable, dtype=np.bool_).copy()
    mask[sr, sc] = True
    if not mask[gr, gc]:
        return NO_PATH
    g, parent, _ = _search(mask, sr, sc, gr, gc, _NO_TARGETS, _NO_COSTS, 0.0)
    wp = mask.shape[1] + 2
    goal_idx = (gr + 1) * wp + gc + 1
    if not np.isfinite(g[goal_idx]):
        return NO_PATH
    return Path(_trace(parent, goal_idx, wp), float(g[goal_idx]))


@dataclass(frozen=True)
class DistanceField:
    """Path lengths (pixels, inf = unreachable) from one start cell to every cell, with back-pointers."""

    dist: np.ndarray  # float64 H×W
    parent: np.ndarray  # int64 flat over the grid padded by one cell, -1 at the start / unreached
    start: tuple[int, int]

    def path_to(self, goal: tuple[int, int]) -> Path:
        """Path from the field's source to ``goal`` (row, col) by following parents; empty if ``goal`` is
        unreachable."""
        r, c = int(goal[0]), int(goal[1])
        d = float(self.dist[r, c])
        if not math.isfinite(d):
            return NO_PATH
        wp = self.dist.shape[1] + 2
        return Path(_trace(self.parent, (r + 1) * wp + c + 1, wp), d)


_NO_TARGETS = np.zeros(0, np.int64)
_NO_COSTS = np.zeros(0, np.float64)


def distance_field(passable: np.ndarray, start: tuple[int, int]) -> DistanceField:
    """Dijkstra from ``start`` over the whole passable region (same moves and costs as :func:`astar`).

    The explorers need path lengths to every frontier cluster at once: one Dijkstra gives them all, and
    the path to the chosen one, for the price of a single search.
    """
    sr, sc = _check(passable, start, "start")
    mask = np.ascontiguousarray(passable, dtype=np.bool_).copy()
    mask[sr, sc] = True
    g, parent, _ = _search(mask, sr, sc, -1, -1, _NO_TARGETS, _NO_COSTS, 0.0)
    H, W = mask.shape
    dist = g.reshape(H + 2, W + 2)[1:-1, 1:-1].copy()
    return DistanceField(dist, parent, (sr, sc))


def reachable_region(passable: np.ndarray, start: tuple[int, int]) -> np.ndarray:
    """The cells a path from ``start`` can reach (bool H×W; ``start`` counts as passable).

    A diagonal move needs both orthogonal cells it squeezes between, so it can always be replaced by
    two straight ones: the reachable cells are the 4-connected component of the start (one OpenCV
    labelling, far cheaper than the Dijkstra that would say the same).
    """
    sr, sc = _check(passable, start, "start")
    mask = np.ascontiguousarray(passable, dtype=np.uint8).copy()
    mask[sr, sc] = 1
    _, labels = cv2.connectedComponents(mask, connectivity=4, ltype=cv2.CV_32S)
    return labels == labels[sr, sc]


def nearest_target(passable: np.ndarray, start: tuple[int, int], targets: np.ndarray, a: np.ndarray,
                   b: float) -> tuple[np.ndarray, Path]:
    """Path lengths to ``targets`` (N×2 cells, all reachable) for choosing the one of least ``a + b·d``.

    Dijkstra from ``start`` that stops once no unreached target can be cheaper than the best one
    reached (``b > 0``), instead of covering the whole region: the nearest frontier is usually close.
    Returns (d, path to the cheapest): ``d[i]`` is exact for every target reached, which includes all
    those of least cost; for the others it is a lower bound that already makes them costlier.
    """
    sr, sc = _check(passable, start, "start")
    if b <= 0:
        raise ValueError(f"nearest_target: b must be > 0, got {b}")
    targets = np.asarray(targets, dtype=np.int64).reshape(-1, 2)
    a = np.asarray(a, dtype=np.float64).reshape(-1)
    if len(a) != len(targets):
        raise ValueError(f"nearest_target: {len(targets)} targets but {len(a)} costs")
    mask = np.ascontiguousarray(passable, dtype=np.bool_).copy()
    mask[sr, sc] = True
    W = mask.shape[1]
    flat = (targets[:, 0] + 1) * (W + 2) + targets[:, 1] + 1
    g, parent, pos = _search(mask, sr, sc, -1, -1, flat, a, float(b))
    settled = pos[flat] == -2
    # where the search stopped (the least g still open): every unsettled cell lies at least that far
    open_ = pos >= 0
    frontier_g = float(g[open_].min()) if open_.any() else math.inf
    d = np.where(settled, g[flat], frontier_g)
    if not settled.any():
        return d, NO_PATH
    cost = np.where(settled, a + b * d, math.inf)
    best = int(np.argmin(cost))
    return d, Path(_trace(parent, int(flat[best]), W + 2), float(d[best]))


def path_length(cells: np.ndarray) -> float:
    """Length of a cell path in pixels (1 per straight step, √2 per diagonal step)."""
    if len(cells) < 2:
        return 0.0
    d = np.abs(np.diff(cells, axis=0))
    diag = (d[:, 0] == 1) & (d[:, 1] == 1)
    return float(np.count_nonzero(~diag) + SQRT2 * np.count_nonzero(diag))


def path_is_clear(passable: np.ndarray, cells: np.ndarray) -> bool:
    """True when every cell of ``cells`` is still passable (used to invalidate a path after new scans)."""
    if len(cells) == 0:
        return False
    return bool(passable[cells[:, 0], cells[:, 1]].all())
