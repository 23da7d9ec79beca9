"""What the exploration benchmarks (``explore.py``, ``onboard.py``) plan on: procedural plans fitted
to a square, a door lattice, part-explored observation maps, corner cells, and a slowed oracle."""

from __future__ import annotations

import numpy as np

from baselines.frontier import FrontierExplorer
from sensemap_bench.explore.episode import EpisodeSettings, run_episode
from sensemap_bench.world.lidar import Lidar
from sensemap_bench.world.procedural import generate
from sensemap_bench.world.raster import WorldMap, rasterize, start_region
from sensemap_bench.world.types import Pose

MPP = 0.0625
RADIUS_PX = 0.2 / MPP


def fit_square(kind: str, seed: int, index: int, side: int) -> WorldMap:
    """A procedural plan rasterised so its long side fills ``side`` px, padded to side×side."""
    plan = generate(kind, seed, index)
    probe = rasterize(plan, MPP, RADIUS_PX)
    mpp = MPP * max(probe.grid.shape) / (side - 4)
    w = rasterize(plan, mpp, 0.2 / mpp, pad_px=2)
    g = np.ones((side, side), np.uint8)
    h, wd = min(side, w.grid.shape[0]), min(side, w.grid.shape[1])
    g[:h, :wd] = w.grid[:h, :wd]
    return WorldMap(g, mpp, plan.id, "procedural", start_region(g, 0.2 / mpp), 0.2 / mpp)


def corner_cells(passable: np.ndarray) -> tuple[tuple[int, int], tuple[int, int]]:
    """Passable cells nearest the top-left and the bottom-right corner, in the largest component."""
    import cv2

    _, lab, stats, _ = cv2.connectedComponentsWithStats(passable.astype(np.uint8), connectivity=8)
    big = lab == 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    rr, cc = np.nonzero(big)
    H, W = passable.shape
    a = int(np.argmin(rr + cc))
    b = int(np.argmin((H - 1 - rr) + (W - 1 - cc)))
    return (int(rr[a]), int(cc[a])), (int(rr[b]), int(cc[b]))


def lattice_office(n: int = 640) -> np.ndarray:
    """An ``n`` x ``n`` grid of 80 px rooms with two doors in every wall: a regular lattice with many
    equal-cost paths, a hard case for A*."""
    g = np.zeros((n, n), np.uint8)
    g[0, :] = g[-1, :] = g[:, 0] = g[:, -1] = 1
    for k in range(40, n, 80):
        g[k, :] = 1
        g[:, k] = 1
    for k in range(40, n, 80):
        for j in range(0, n - 40, 80):
            g[k, j + 50 : j + 62] = 0
            g[j + 50 : j + 62, k] = 0
            g[k, j + 10 : j + 22] = 0
            g[j + 10 : j + 22, k] = 0
    return g


def partial_observation(world: WorldMap, steps: int) -> tuple[np.ndarray, Pose]:
    """The observation map after ``steps`` steps of frontier exploration, and the last pose."""
    seen = {}

    def hook(state):
        if state.step == steps:
            seen["obs"], seen["pose"] = state.obs_map.copy(), state.pose

    run_episode(world, FrontierExplorer(), Lidar(beams=720, range_px=160), world.sample_start(np.random.default_rng(0)),
                EpisodeSettings(max_steps=steps), on_step=hook)
    return seen["obs"], seen["pose"]


class SensedOnly:
    """The oracle, but predicting only the crop's sensed part as free (so the episode lasts)."""

    def __init__(self, inner):
        self.inner = inner

    def set_origin(self, r0, c0):
        """Forward the crop origin to the wrapped predictor."""
        self.inner.set_origin(r0, c0)

    def __call__(self, onehot):
        """The wrapped prediction, with 0.5 (no information) wherever channel 1 of the one-hot crop is set."""
        p = self.inner(onehot)
        return np.where(onehot[1] > 0, 0.5, p).astype(np.float32)
