"""World-simulator benchmark: LiDAR scan + map update speed against a vectorised numpy ray march, and
coverage against the per-cell visibility oracle.

Maps: procedural office/hospital floors (no data needed) rasterised at 16 px/m and placed in a
1280 x 1280 grid; poses from the start region; 720 beams, L = 320 px. Keys:

* ``scan_ms`` (``scan_ms_p90``): median (90th percentile) over poses of the best of 3 scans + map
  updates (``Lidar.update``) per pose; ``scan_median_ms``: the same with each pose's median.
* ``scan_numpy_ref_ms``: the speed peer a user would otherwise write, timed interleaved with ours on
  the same poses under the same repeats and warm-up: a numpy ray march over the same 720 beams and
  range (samples every ``NUMPY_STEP_PX`` along each beam, first occupied sample = hit, cells before
  it free; no gap filling between beams). ``scan_speedup_vs_numpy`` = its time / ours
  (``scan_speedup_vs_numpy_ref_kind`` = ``numpy_ray_march``), ``*_cpu*`` the same on thread CPU
  time (less inflated by other jobs on a shared machine); ``scan_numpy_visible_recall`` /
  ``_precision`` show what it sees against the oracle (ours: ``visible_recall`` / ``_precision``).
* ``oracle_ms``: the exhaustive per-cell line-of-sight oracle of tests/world on evenly spread poses;
  a correctness reference, not a speed peer: ``scan_vs_oracle_ratio`` = oracle / scan (one call each
  per pose, interleaved).
* ``memory_mb.*``: peak RSS of a fresh process that scans every pose (``scan_all_poses``).

Writes reports/bench/world.json (``--quick``: 2 maps × 10 poses).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from timing import in_fresh_process, interleaved, settings

from sensemap_bench.hardware import cpu_summary
from sensemap_bench.world.lidar import Lidar
from sensemap_bench.world.procedural import generate
from sensemap_bench.world.raster import rasterize
from sensemap_bench.world.types import Pose, new_observation_map

NUMPY_STEP_PX = 0.25  # sample spacing of the numpy peer: 4 samples per cell, so it rarely skips one
SCAN_REPEATS, SCAN_WARMUP = 3, 1


def _oracle():
    """The oracle lives with the tests (tests/world/lidar_oracle.py); import it from there."""
    from tests.world.lidar_oracle import visible_cells

    return visible_cells


def maps(n: int, size: int = 1280, seed: int = 0):
    """``n`` seeded procedural maps, each centred in a ``size`` x ``size`` grid, with its start-area mask."""
    out = []
    kinds = ["office", "hospital"]
    for i in range(n):
        w = rasterize(generate(kinds[i % 2], seed, i), 0.0625, 3.2)
        g = np.ones((size, size), np.uint8)
        sm = np.zeros((size, size), bool)
        h, ww = min(size, w.grid.shape[0]), min(size, w.grid.shape[1])
        r0, c0 = (size - h) // 2, (size - ww) // 2
        g[r0 : r0 + h, c0 : c0 + ww] = w.grid[:h, :ww]
        sm[r0 : r0 + h, c0 : c0 + ww] = w.start_mask[:h, :ww]
        out.append((g, sm))
    return out


def cases(n_maps: int, poses_per_map: int) -> list[tuple[np.ndarray, Pose]]:
    """``poses_per_map`` seeded poses in the start area of each of ``n_maps`` maps, as (grid, pose) pairs."""
    rng = np.random.default_rng(0)
    out = []
    for g, sm in maps(n_maps):
        rows, cols = np.nonzero(sm)
        for _ in range(poses_per_map):
            k = rng.integers(len(rows))
            out.append((g, Pose(cols[k] + rng.uniform(0.05, 0.95), rows[k] + rng.uniform(0.05, 0.95),
                                rng.uniform(-np.pi, np.pi))))
    return out


class NumpyRayMarch:
    """The vectorised numpy LiDAR a user would write: all beams × all samples at once, the first
    occupied sample of each beam is its hit (marked 1.0), the samples before it free (0.0 unless
    already 1.0, the same sticky-obstacle rule as ``Lidar.update``)."""

    def __init__(self, beams: int, range_px: float, step_px: float = NUMPY_STEP_PX) -> None:
        self.base = np.arange(beams) * (2.0 * np.pi / beams)  # the same beam angles as Lidar
        self.t = np.arange(0.0, range_px, step_px)
        self.range_px = range_px

    def seen(self, grid: np.ndarray, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        """Flat indices of the free cells and of the hit cells of one scan (with repeats)."""
        h, w = grid.shape
        a = self.base + pose.theta
        x = pose.x + np.cos(a)[:, None] * self.t[None, :]
        y = pose.y + np.sin(a)[:, None] * self.t[None, :]
        ix, iy = np.floor(x).astype(np.intp), np.floor(y).astype(np.intp)
        inside = (ix >= 0) & (ix < w) & (iy >= 0) & (iy < h)
        flat = np.where(inside, iy * w + ix, 0)
        blocked = ~inside | (grid.ravel()[flat] != 0)
        first = np.where(blocked.any(axis=1), blocked.argmax(axis=1), len(self.t))
        free = flat[np.arange(len(self.t))[None, :] < first[:, None]]
        beam = np.flatnonzero(first < len(self.t))
        beam = beam[inside[beam, first[beam]]]
        return free, flat[beam, first[beam]]

    def update(self, obs: np.ndarray, grid: np.ndarray, pose: Pose) -> None:
        """Mark the cells this scan sees in ``obs`` (the numpy peer of ``Lidar.update``)."""
        free, hit = self.seen(grid, pose)
        flat = obs.ravel()
        flat[free] = np.where(flat[free] == 1.0, 1.0, 0.0)  # repeated indices write the same value
        flat[hit] = 1.0


def scan_all_poses(n_maps: int, poses_per_map: int) -> int:
    """One scan + update per pose in this process (the memory figure): how many cells were seen."""
    lidar = Lidar(beams=720, range_px=320)
    seen = 0
    for g, pose in cases(n_maps, poses_per_map):
        obs = new_observation_map(g.shape)
        seen += int(lidar.update(obs, g, pose).seen.sum())
    return seen


def main(argv=None) -> dict:
    """Run the world/LiDAR benchmark from the command line; returns the JSON record written."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default=str(ROOT / "reports" / "bench" / "world.json"))
    a = ap.parse_args(argv)
    n_maps, poses_per_map, oracle_poses = (2, 10, 2) if a.quick else (6, 25, 8)
    lidar = Lidar(beams=720, range_px=320)
    peer = NumpyRayMarch(lidar.beams, lidar.range_px)
    visible_cells = _oracle()
    poses = cases(n_maps, poses_per_map)
    g0, p0 = poses[0]
    lidar.update(new_observation_map(g0.shape), g0, p0)  # compile the numba kernels (not timed)
    visible_cells(g0[:64, :64], 10.5, 10.5, 8)
    obs_ours = {id(g): new_observation_map(g.shape) for g, _ in poses}
    obs_peer = {id(g): new_observation_map(g.shape) for g, _ in poses}
    best: dict[str, list[float]] = {"ours": [], "numpy": []}
    median: dict[str, list[float]] = {"ours": [], "numpy": []}
    cpu: dict[str, list[float]] = {"ours": [], "numpy": []}
    for g, pose in poses:  # per pose: ours and the numpy peer interleaved, same repeats and warm-up
        t = interleaved({"ours": lambda g=g, pose=pose: lidar.update(obs_ours[id(g)], g, pose),
                         "numpy": lambda g=g, pose=pose: peer.update(obs_peer[id(g)], g, pose)},
                        repeats=SCAN_REPEATS, warmup=SCAN_WARMUP)
        for k, ks in best.items():
            ks.append(t[k].best_ms)
            median[k].append(t[k].median_ms)
            cpu[k].append(t[k].cpu_best_ms)
    scan_settings = settings(t)
    # coverage of both against the oracle, and the oracle's time, on evenly spread poses
    idx = np.linspace(0, len(poses) - 1, oracle_poses).astype(int)
    counts = {k: [0, 0, 0] for k in ("ours", "numpy")}  # seen & visible, seen, visible
    o_ms, s_ms = [], []
    for i in idx:
        g, pose = poses[i]
        t = interleaved({"oracle": lambda g=g, pose=pose: visible_cells(g, pose.x, pose.y, lidar.range_px),
                         "scan": lambda g=g, pose=pose: lidar.scan(g, pose).to_full(g.shape) > 0},
                        repeats=1, warmup=0)
        o_ms.append(t["oracle"].best_ms)
        s_ms.append(t["scan"].best_ms)
        vis = t["oracle"].last
        free, hit = peer.seen(g, pose)
        peer_seen = np.zeros(g.size, bool)
        peer_seen[free] = peer_seen[hit] = True
        for k, seen in (("ours", t["scan"].last), ("numpy", peer_seen.reshape(g.shape))):
            counts[k][0] += int((seen & vis).sum())
            counts[k][1] += int(seen.sum())
            counts[k][2] += int(vis.sum())
    oracle_settings = settings(t)
    _, mem = in_fresh_process(scan_all_poses, n_maps, poses_per_map)
    scan_ms, numpy_ms = float(np.median(best["ours"])), float(np.median(best["numpy"]))
    res = {
        "scan_ms": scan_ms,
        "scan_ms_p90": float(np.percentile(best["ours"], 90)),
        "scan_median_ms": float(np.median(median["ours"])),
        "scan_numpy_ref_ms": numpy_ms,
        "scan_numpy_ref_median_ms": float(np.median(median["numpy"])),
        "scan_speedup_vs_numpy": numpy_ms / scan_ms,
        "scan_speedup_vs_numpy_ref_kind": "numpy_ray_march",
        "scan_cpu_ms": float(np.median(cpu["ours"])),
        "scan_numpy_ref_cpu_ms": float(np.median(cpu["numpy"])),
        "scan_speedup_vs_numpy_cpu": float(np.median(cpu["numpy"]) / np.median(cpu["ours"])),
        "scan_numpy_step_px": NUMPY_STEP_PX,
        "scan_numpy_visible_recall": counts["numpy"][0] / counts["numpy"][2],
        "scan_numpy_visible_precision": counts["numpy"][0] / counts["numpy"][1],
        "oracle_ms": float(np.median(o_ms)),
        "scan_vs_oracle_ratio": float(np.median(o_ms) / np.median(s_ms)),
        "scan_vs_oracle_ratio_ref_kind": "per_cell_line_of_sight_oracle (correctness reference)",
        "visible_recall": counts["ours"][0] / counts["ours"][2],
        "visible_precision": counts["ours"][0] / counts["ours"][1],
        "poses": len(poses),
        "oracle_poses": len(idx),
        "grid": 1280,
        "beams": lidar.beams,
        "range_px": lidar.range_px,
        "quick": bool(a.quick),
        "settings": {"scan": scan_settings, "oracle": oracle_settings},
        "memory_mb.scan_all_poses": mem["peak_rss_mb"],
        "memory_mb.scan_all_poses_start": mem["start_rss_mb"],
        "cpu": cpu_summary(),
    }
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=2) + "\n")
    w = max(len(k) for k in res)
    for k, v in res.items():
        print(f"{k:<{w}}  {v:.4f}" if isinstance(v, float) else f"{k:<{w}}  {v}")
    return res


if __name__ == "__main__":
    main()
