"""The slow, obviously-correct visibility reference: every cell is tested by its own line of sight.

A cell is visible from the sensor when its centre is within range and the straight segment from the
sensor to that centre meets no obstacle cell other than the target itself (the target may be an
obstacle: a wall is seen). The segment is sampled at most ``step_px`` apart; when two consecutive
samples lie in diagonally adjacent cells, the cell the segment passed through in between is worked
out from where it crosses the two grid lines (both side cells when it goes exactly through the
corner), so a segment cannot slip between two diagonally touching obstacle cells.
Plain loops (compiled with numba only so that it finishes in seconds). Imported as
``tests.world.lidar_oracle`` (the tests and benchmarks/world.py).
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True)
def _blocked(grid, c, r, col, row):
    return (c != col or r != row) and grid[r, c] != 0


@nb.njit(cache=True)
def _visible(grid, x, y, range_px, step_px, out):
    h, w = grid.shape
    rad = int(np.ceil(range_px)) + 1
    cx = int(np.floor(x))
    cy = int(np.floor(y))
    for row in range(max(cy - rad, 0), min(cy + rad + 1, h)):
        for col in range(max(cx - rad, 0), min(cx + rad + 1, w)):
            tx = col + 0.5 - x
            ty = row + 0.5 - y
            d = np.sqrt(tx * tx + ty * ty)
            if d > range_px:
                continue
            n = int(np.ceil(d / step_px)) + 1
            ok = True
            pc, pr = cx, cy
            px0, py0 = x, y
            for k in range(1, n + 1):
                s = k / n
                sx = x + s * tx
                sy = y + s * ty
                c = int(np.floor(sx))
                r = int(np.floor(sy))
                if _blocked(grid, c, r, col, row):
                    ok = False
                    break
                if c != pc and r != pr:  # moved diagonally between samples
                    bx = max(c, pc)
                    by = max(r, pr)
                    ux = (bx - px0) / (sx - px0)
                    uy = (by - py0) / (sy - py0)
                    if abs(ux - uy) < 1e-9:
                        if _blocked(grid, c, pr, col, row) or _blocked(grid, pc, r, col, row):
                            ok = False
                            break
                    elif ux < uy:
                        if _blocked(grid, c, pr, col, row):
                            ok = False
                            break
                    else:
                        if _blocked(grid, pc, r, col, row):
                            ok = False
                            break
                pc, pr = c, r
                px0, py0 = sx, sy
            out[row, col] = ok


def visible_cells(grid: np.ndarray, x: float, y: float, range_px: float, step_px: float = 0.125) -> np.ndarray:
    out = np.zeros(grid.shape, dtype=np.bool_)
    _visible(np.ascontiguousarray(grid), float(x), float(y), float(range_px), float(step_px), out)
    return out
