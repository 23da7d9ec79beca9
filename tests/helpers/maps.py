"""Occupancy grids for the tests (1 = obstacle): seeded random ones, hand-made ones with a known
layout, and where the real floor plans are (tests reading them are marked ``realdata``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sensemap_bench.world.raster import WorldMap, start_region

SHARED_DATA = Path(__file__).resolve().parents[3] / "shared" / "data"
HOUSEEXPO = SHARED_DATA / "houseexpo"
KTH = SHARED_DATA / "kth_floorplans"


def random_grid(rng: np.random.Generator, n: int = 160, walls: int = 14, pillars: int = 15) -> np.ndarray:
    """Rooms-like random map: border, random one-cell straight and diagonal walls with gaps, pillars."""
    import cv2

    g = np.zeros((n, n), np.uint8)
    g[0, :] = g[-1, :] = g[:, 0] = g[:, -1] = 1
    for _ in range(walls):
        x0, y0 = rng.integers(5, n - 5, 2)
        ang = rng.choice([0, np.pi / 2, np.pi / 4, -np.pi / 4, rng.uniform(0, np.pi)])
        ln = rng.integers(20, n // 2)
        x1, y1 = int(x0 + ln * np.cos(ang)), int(y0 + ln * np.sin(ang))
        cv2.line(g, (int(x0), int(y0)), (x1, y1), 1, 1, lineType=cv2.LINE_8)
    ys, xs = rng.integers(2, n - 2, (2, pillars))
    g[ys, xs] = 1
    return g


def floorplan(rng: np.random.Generator, size: int = 64) -> np.ndarray:
    """A float32 0/1 map with outer walls and a few random interior walls with door gaps."""
    g = np.zeros((size, size), np.float32)
    g[:2], g[-2:], g[:, :2], g[:, -2:] = 1, 1, 1, 1
    for _ in range(3):
        if rng.random() < 0.5:
            r = rng.integers(8, size - 8)
            g[r : r + 2, :] = 1
            d = rng.integers(4, size - 12)
            g[r : r + 2, d : d + 8] = 0
        else:
            c = rng.integers(8, size - 8)
            g[:, c : c + 2] = 1
            d = rng.integers(4, size - 12)
            g[d : d + 8, c : c + 2] = 0
    k = rng.integers(8, size - 16)
    g[k : k + 6, k : k + 6] = 1  # a piece of furniture
    return g


def office_grid(n: int = 200) -> np.ndarray:
    """A corridor with five rooms on each side, one door each (known layout)."""
    g = np.ones((n, n), np.uint8)
    g[5:-5, 5:-5] = 0
    g[95:100, 5:-5] = 1
    g[120:125, 5:-5] = 1
    for c in range(40, n - 5, 40):
        g[5:95, c : c + 2] = 1
        g[125:-5, c : c + 2] = 1
    for c in range(10, n - 20, 40):
        g[95:100, c + 10 : c + 22] = 0
        g[120:125, c + 10 : c + 22] = 0
    return g


def make_world(grid: np.ndarray, radius_px: float = 3.0, map_id: str = "test") -> WorldMap:
    """A hand-made world at 5 cm per pixel, its start region for a robot of ``radius_px``."""
    grid = grid.astype(np.uint8)
    return WorldMap(grid, 0.05, map_id, "handmade", start_region(grid, radius_px), radius_px)
