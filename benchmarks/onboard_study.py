"""The ``predict_every`` part of the onboard benchmark (benchmarks/onboard.py): demo-scale SenseMap
exploration with a deployed predictor that predicts every k-th step, at two input sizes, on the same
seeded maps and starts: how the prediction rate trades exploration time for compute."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from timing import write_json

from sensemap_bench.models.deploy import DeploySettings


def upscale(a: np.ndarray, size: int) -> np.ndarray:
    """Nearest-neighbour upscale of a square map ``a`` to ``size`` (an integer multiple of its side)."""
    k = size // a.shape[-1]
    return np.repeat(np.repeat(a, k, axis=-2), k, axis=-1)


GRID = [(64, 1), (64, 4), (128, 1), (64, 2), (64, 8), (128, 4)]  # most telling first (saved as it goes)


def predict_every_study(model, res: dict, settings_: DeploySettings, calib: np.ndarray, episodes: int,
                        max_time_s: float, out: Path, grid: list[tuple[int, int]] = GRID) -> None:
    """Exploration episodes with ``model`` predicting every k steps, for each (input px, k) in ``grid``:
    how prediction frequency trades time for coverage; writes into ``res`` (and saves to ``out``)."""
    from sensemap_bench.explore.episode import EpisodeSettings, run_episode
    from sensemap_bench.explore.predictor import ModelPredictor
    from sensemap_bench.explore.sensemap_explorer import SenseMapExplorer
    from sensemap_bench.world.lidar import Lidar
    from sensemap_bench.world.procedural import generate
    from sensemap_bench.world.raster import rasterize

    mpp, radius = 0.0625, 0.2 / 0.0625  # experiment=demo world (conf/world/default.yaml)
    kinds = ["office", "apartment", "hospital", "apartment"]
    worlds = [rasterize(generate(kinds[i % 4], 7, i), mpp, radius) for i in range(episodes)]
    preds = {px: ModelPredictor(model, px, deploy=settings_, calibration=upscale(calib, px))
             for px in sorted({g[0] for g in grid})}
    table = res["predict_every"] = {}
    res["predict_every_settings"] = {"backend": settings_.backend, "precision": settings_.precision,
                                     "threads": settings_.threads, "max_time_s": max_time_s,
                                     "maps": [w.map_id for w in worlds], "crop_px": 128, "w_prob": 10.0}
    for px, k in grid:
        rows = []
        for i, w in enumerate(worlds):
            ex = SenseMapExplorer(preds[px], crop_px=128, predict_every=k, w_prob=10.0)
            r = run_episode(w, ex, Lidar(beams=720, range_px=64, seed=i), w.sample_start(np.random.default_rng(i)),
                            EpisodeSettings(max_time_s=max_time_s), keep_maps=False)
            rows.append(r)
        key = f"input{px}_every{k}"
        pred_s = sum(r.timings["prediction_s"] for r in rows)
        n_pred = sum(r.predictions for r in rows)
        table[key] = {
            "input_px": px, "predict_every": k, "episodes": len(rows),
            "exploration_time_s": round(float(np.mean([r.sim_time_s for r in rows])), 1),
            "time_with_compute_s": round(float(np.mean([r.time_with_compute_s for r in rows])), 1),
            "coverage": round(float(np.mean([r.coverage for r in rows])), 4),
            "ra": round(float(np.mean([r.ra for r in rows])), 4),
            "steps": round(float(np.mean([r.steps for r in rows])), 1),
            "predictions": round(n_pred / len(rows), 1),
            "prediction_ms": round(1e3 * pred_s / max(n_pred, 1), 2),
            "model_s_per_episode": round(pred_s / len(rows), 2),
            "wall_s_per_episode": round(float(np.mean([r.wall_s for r in rows])), 2),
        }
        print(f"  predict_every {key}: {table[key]}", flush=True)
        write_json(out, res)
