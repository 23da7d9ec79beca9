"""``task=explore``: N test maps × K seeded starts with one explorer; one MLflow run per explorer.

Compare explorers with a multirun (``-m explorer=frontier,sensemap``): every run uses the same maps
and the same starts (both depend only on the task's seed and the map ids), so rows pair up by
(map_id, start). Logged: per-episode rows (``episodes.csv``), mean/std metrics, the mean coverage
curve on the fixed time grid (metric ``curve/coverage`` stepped by grid index, and ``curves.csv``),
a coverage plot and the final maps of the first episodes as PNGs (paper Fig. 6 layout).

Test maps are the floor plans the dataset config assigns to its *test* split (disjoint from the
maps the model was trained on), taken in the dataset's own order.
"""

from __future__ import annotations

import csv
import logging
import multiprocessing as mp
import os
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from sensemap_bench.explore.episode import EpisodeResult, EpisodeSettings, run_episode
from sensemap_bench.explore.metrics import SUMMARY_KEYS, aggregate, coverage_on_grid, time_grid
from sensemap_bench.report.schema import PURPOSE_EXPLORER, TAG_PURPOSE
from sensemap_bench.world.types import Pose

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class WorldSettings:
    """The world parameters an episode needs, read from ``cfg.world`` (names per the world config)."""

    meters_per_pixel: float
    robot_radius_px: float
    beams: int
    range_px: float
    noise_std_px: float
    crop_half_px: int

    @staticmethod
    def from_cfg(cfg: DictConfig) -> WorldSettings:
        w = cfg.world
        mpp = float(w.meters_per_pixel)
        lidar = w.get("lidar") or {}
        robot = w.get("robot") or {}
        radius_m = robot.get("radius_m", w.get("robot_radius_m", 0.2))
        range_px = lidar.get("range_px") or (float(lidar.get("range_m", 8.0)) / mpp)
        half = int(w.get("crop_half_px") or round(float(range_px)))
        return WorldSettings(mpp, float(radius_m) / mpp, int(lidar.get("beams", 720)), float(range_px),
                             float(lidar.get("noise_std_px", 0.0)), half)


# --------------------------------------------------------------------------- maps and starts


def test_worlds(cfg: DictConfig, ws: WorldSettings, n_maps: int) -> list:
    """The first ``n_maps`` maps of the dataset's test split, rasterised (WorldMap objects).

    The maps, their order and their split are the dataset builder's (``iter_jobs``, several sources
    interleaved; ``split_of``; the configured fallback when a source folder is missing), so the
    explorers run on maps the predictor was never trained on."""
    from sensemap_bench.data.builder import split_of
    from sensemap_bench.data.identity import resolve_fallback
    from sensemap_bench.data.simulate import iter_jobs
    from sensemap_bench.world.raster import rasterize

    cfg = resolve_fallback(cfg)
    ratio = float(cfg.dataset.get("train_ratio", 0.75))
    worlds = []
    for job in iter_jobs(cfg):
        if split_of(job.source_index, ratio) != "test":
            continue
        world = rasterize(job.plan, ws.meters_per_pixel, ws.robot_radius_px)
        if not world.start_mask.any():
            log.warning("map %s has no valid start for radius %.1f px; skipped", world.map_id, ws.robot_radius_px)
            continue
        worlds.append(world)
        if len(worlds) >= n_maps:
            break
    if not worlds:
        raise ValueError(f"task=explore: dataset {cfg.dataset.get('name', '?')} source gave no test maps")
    return worlds


def episode_seed(seed: int, map_id: str, k: int) -> int:
    """Seed of start ``k`` on map ``map_id``: independent of the explorer and of the map's position."""
    import hashlib

    h = hashlib.sha256(f"{seed}:{map_id}:{k}".encode()).digest()
    return int.from_bytes(h[:8], "little")


def starts_for(world, seed: int, k_starts: int) -> list[tuple[Pose, int]]:
    out = []
    for k in range(k_starts):
        s = episode_seed(seed, world.map_id, k)
        out.append((world.sample_start(np.random.default_rng(s)), s))
    return out


# --------------------------------------------------------------------------- explorers


def build_explorer(explorer_cfg: DictConfig | dict, ws: WorldSettings, predictor=None, grid: np.ndarray | None = None):
    """Instantiate the configured explorer; the SenseMap one gets ``predictor`` (or the ground-truth
    oracle when ``explorer.predictor.oracle`` is true) and ``crop_px`` (default 2·world.crop_half_px = 2L)."""
    from hydra.utils import instantiate

    cfg = OmegaConf.to_container(explorer_cfg, resolve=True) if isinstance(explorer_cfg, DictConfig) else dict(explorer_cfg)
    cfg.pop("name", None)
    pred_cfg = cfg.pop("predictor", None)
    if pred_cfg is not None:
        if pred_cfg.get("oracle"):
            from sensemap_bench.explore.sensemap_explorer import GroundTruthPredictor

            predictor = GroundTruthPredictor(grid)
        if predictor is None:
            raise ValueError("explorer.predictor: no predictor loaded (set explorer.predictor.run_id or .checkpoint)")
        cfg["predictor"] = predictor
        if cfg.get("crop_px") is None:
            cfg["crop_px"] = 2 * ws.crop_half_px
    return instantiate(cfg, _convert_="all")


def resolve_predictor_source(explorer_cfg: DictConfig, tracking_uri: str) -> dict:
    """run_id/checkpoint given, or else the latest finished training run of ``model_name`` at this scale,
    preferring runs tagged ``purpose=explorer`` (trained for exploration, e.g. by ``make demo``)."""
    p = explorer_cfg.predictor
    if p.get("oracle"):
        return {"oracle": True}
    if p.get("checkpoint"):
        return {"checkpoint": str(p.checkpoint)}
    if p.get("run_id"):
        return {"run_id": str(p.run_id)}
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=tracking_uri)
    exps = [e.experiment_id for e in client.search_experiments()]
    flt = f"tags.task = 'train' and tags.model = '{p.model_name}' and attributes.status = 'FINISHED'"
    if p.get("scale"):
        flt += f" and tags.scale = '{p.scale}'"
    # a model trained for the explorer (tag purpose=explorer) first, else any
    runs = []
    for extra in (f" and tags.{TAG_PURPOSE} = '{PURPOSE_EXPLORER}'", ""):
        runs = client.search_runs(exps, filter_string=flt + extra, order_by=["attributes.start_time DESC"],
                                  max_results=1)
        if runs:
            break
    if not runs:
        raise ValueError(f"explorer.predictor: no finished train run of model {p.model_name!r} in {tracking_uri}; "
                         "train one or set explorer.predictor.run_id / .checkpoint")
    return {"run_id": runs[0].info.run_id}


# --------------------------------------------------------------------------- workers

_STATE: dict[str, Any] = {}


def _init_worker(explorer_cfg: dict, ws: WorldSettings, settings: EpisodeSettings, pred_src: dict | None,
                 tracking_uri: str | None, deploy=None) -> None:
    import torch

    torch.set_num_threads(1)
    _STATE.update(explorer_cfg=explorer_cfg, ws=ws, settings=settings, predictor=None)
    if pred_src and not pred_src.get("oracle"):
        from sensemap_bench.explore.predictor import load_predictor

        _STATE["predictor"] = load_predictor(tracking_uri=tracking_uri, deploy=deploy, **pred_src)


def _run_one(job: tuple) -> EpisodeResult:
    from sensemap_bench.world.lidar import Lidar

    world, start, seed, keep_maps = job
    ws: WorldSettings = _STATE["ws"]
    explorer = build_explorer(_STATE["explorer_cfg"], ws, _STATE["predictor"], world.grid)
    lidar = Lidar(beams=ws.beams, range_px=ws.range_px, noise_std_px=ws.noise_std_px, seed=seed % (2**32))
    return run_episode(world, explorer, lidar, start, _STATE["settings"], keep_maps=keep_maps)


def run_episodes(jobs: list[tuple], explorer_cfg: dict, ws: WorldSettings, settings: EpisodeSettings,
                 pred_src: dict | None, tracking_uri: str | None, workers: int, progress: bool = True,
                 desc: str = "explore", deploy=None) -> list[EpisodeResult]:
    """All episodes, in job order, over ``workers`` processes, with a progress bar. An exported
    predictor (``deploy.backend`` other than torch) is exported once here, before the workers start."""
    from tqdm import tqdm

    init = (explorer_cfg, ws, settings, pred_src, tracking_uri, deploy)
    if workers > 1 and deploy is not None and deploy.backend != "torch" and pred_src and not pred_src.get("oracle"):
        _init_worker(*init)  # fills the on-disk export cache the workers read
    bar = tqdm(total=len(jobs), desc=desc, disable=not progress, dynamic_ncols=True)
    results = []
    if workers <= 1:
        _init_worker(*init)
        for j in jobs:
            results.append(_run_one(j))
            bar.update()
    else:
        ctx = mp.get_context("spawn" if os.environ.get("SENSEMAP_SPAWN") else "fork")
        with ctx.Pool(workers, initializer=_init_worker, initargs=init) as pool:
            for r in pool.imap(_run_one, jobs):
                results.append(r)
                bar.update()
    bar.close()
    return results


# --------------------------------------------------------------------------- the task


def run(cfg: DictConfig, tracked) -> dict[str, float]:
    from sensemap_bench.config import project_root
    from sensemap_bench.explore.render import coverage_curves_image, save_final_maps
    from sensemap_bench.tracking.store import resolve_tracking_uri

    t = cfg.task
    ws = WorldSettings.from_cfg(cfg)
    settings = EpisodeSettings(**OmegaConf.to_container(t.episode, resolve=True))
    worlds = test_worlds(cfg, ws, int(t.maps))
    jobs = []
    for w in worlds:
        for k, (pose, seed) in enumerate(starts_for(w, int(t.seed), int(t.starts))):
            jobs.append((w, pose, seed, len(jobs) < int(t.pngs)))
    name = str(cfg.explorer.name)
    pred_src = None
    uri = resolve_tracking_uri(cfg.tracking.get("uri"), project_root())
    if cfg.explorer.get("predictor") is not None:
        pred_src = resolve_predictor_source(cfg.explorer, uri)
    explorer_cfg = OmegaConf.to_container(cfg.explorer, resolve=True)
    deploy = None
    if pred_src and not pred_src.get("oracle"):
        from sensemap_bench.models.deploy import DeploySettings, choose_precision, choose_threads

        deploy = DeploySettings.from_cfg(cfg.get("predictor"), workers=int(t.workers))
        deploy_tags = {"backend": deploy.backend, "precision": choose_precision(deploy),
                         "threads": choose_threads(deploy)}
    tracked.set_tags({"explorer": name, "maps": len(worlds), "starts": int(t.starts),
                      **({f"predictor_{k}": v for k, v in pred_src.items()} if pred_src else {}),
                      **({f"predictor_{k}": v for k, v in deploy_tags.items()} if deploy else {})})
    t0 = time.perf_counter()
    results = run_episodes(jobs, explorer_cfg, ws, settings, pred_src, uri, int(t.workers),
                           progress=bool(t.get("progress", True)), desc=f"explore {name}", deploy=deploy)
    wall = time.perf_counter() - t0

    rows = [dict(r.row(), start_index=i % int(t.starts)) for i, r in enumerate(results)]
    summary = aggregate(rows, SUMMARY_KEYS)
    summary["episodes"] = float(len(rows))
    summary["episodes_per_min"] = 60.0 * len(rows) / max(wall, 1e-9)
    summary["stopped_no_frontier_share"] = float(np.mean([r.stop_reason.startswith("no_") for r in results]))
    # one grid point past the limit: the last step of a time-limited episode overshoots it a little
    grid_s = time_grid(settings.max_time_s + settings.curve_dt_s, settings.curve_dt_s)
    curves = np.stack([coverage_on_grid(r.curve_time_s, r.curve_coverage, grid_s) for r in results])
    tracked.log_metrics(summary)
    mean_curve = curves.mean(axis=0)
    for i in range(len(grid_s)):
        tracked.log_metrics({"curve/coverage": float(mean_curve[i])}, step=i)

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        with open(tmp / "episodes.csv", "w", newline="") as fh:
            wr = csv.DictWriter(fh, fieldnames=list(rows[0]))
            wr.writeheader()
            wr.writerows(rows)
        with open(tmp / "curves.csv", "w", newline="") as fh:
            wr = csv.writer(fh)
            wr.writerow(["time_s", "mean", "std"] + [f"ep{i}" for i in range(len(results))])
            for i, ts in enumerate(grid_s):
                wr.writerow([f"{ts:.3f}", f"{mean_curve[i]:.6f}", f"{curves[:, i].std():.6f}"]
                            + [f"{v:.6f}" for v in curves[:, i]])
        coverage_curves_image(tmp / "coverage_curve.png", grid_s, {name: curves})
        for i, r in enumerate(results):
            if r.maps is not None:
                save_final_maps(tmp / "maps" / f"{i:03d}_{r.map_id}.png", r.maps, r.trajectory)
        tracked.log_artifacts(tmp, "explore")
    log.info("explorer=%s episodes=%d time=%.1f±%.1f s coverage=%.3f RA=%.3f (%.1f episodes/min)", name, len(rows),
             summary["exploration_time_s_mean"], summary["exploration_time_s_std"], summary["coverage_mean"],
             summary["ra_mean"], summary["episodes_per_min"])
    return summary
