"""Seeded fake samples and the one writer of fake datasets in the dataset layout (with a manifest)."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np

from sensemap_bench.data import layout

Sample = Callable[[int, np.random.Generator], tuple[np.ndarray, np.ndarray]]


def room_sample(size: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(ground-truth grid uint8, observation float32) of a random walled room seen from its centre.

    Outside a random rectangle is obstacle; one interior wall with a door; the robot sees a disk of
    random radius around the centre (the rest is unknown, 0.5).
    """
    gt = np.ones((size, size), np.uint8)
    m = size // 8
    r0, c0 = rng.integers(1, m + 1, 2)
    r1, c1 = size - rng.integers(1, m + 1, 2)
    gt[r0:r1, c0:c1] = 0
    wall = int(rng.integers(r0 + 3, r1 - 3))
    gt[wall, c0:c1] = 1
    door = int(rng.integers(c0 + 1, max(c0 + 2, c1 - 4)))
    gt[wall, door : door + 3] = 0
    yy, xx = np.mgrid[:size, :size]
    radius = rng.uniform(0.2, 0.4) * size
    seen = (yy - size / 2) ** 2 + (xx - size / 2) ** 2 <= radius**2
    obs = np.where(seen, gt.astype(np.float32), np.float32(0.5))
    return gt, obs.astype(np.float32)


def write_dataset(
    root: Path,
    maps: Mapping[str, Sequence[str]],
    per_map: int = 1,
    size: int = 32,
    seed: int = 0,
    sample: Sample = room_sample,
) -> Path:
    """A dataset folder with ``per_map`` samples of each map id listed under its split, and its manifest.

    A map's samples are ``<map_id>_<k>.png`` (``<map_id>.png`` when there is one per map); the robot
    sits at the crop centre and the coverage is the observed share of the crop.
    """
    rng = np.random.default_rng(seed)
    records = []
    for split, map_ids in maps.items():
        for map_id in map_ids:
            for k in range(per_map):
                gt, obs = sample(size, rng)
                name = f"{map_id}.png" if per_map == 1 else f"{map_id}_{k:03d}.png"
                h_obs, h_gt = layout.write_pair(root, split, name, layout.encode_obs(obs),
                                                layout.encode_gt(gt))
                records.append(layout.SampleRecord(name, split, "tiny", map_id, 0, k, size / 2, size / 2, 0.0,
                                                   float((obs != 0.5).mean()), h_obs, h_gt))
    layout.write_manifest(root / layout.MANIFEST, records)
    return root


def make_tiny_dataset(root: Path, n_train: int = 16, n_test: int = 6, size: int = 32, seed: int = 0) -> Path:
    """Each sample its own map: ``train0000.png``… and ``test0000.png``…"""
    counts = {"train": n_train, "test": n_test}
    maps = {split: [f"{split}{i:04d}" for i in range(n)] for split, n in counts.items()}
    return write_dataset(root, maps, size=size, seed=seed)
