"""``task=explore``: N test maps × K seeded starts with one explorer; one MLflow run per explorer.

Compare explorers with a multirun (``-m explorer=frontier,sensemap``): every run uses the same maps
and the same starts (both depend only on the task's seed and the map ids), so rows pair up by
(map_id, start). Logged: per-episode rows (``episodes.csv``), mean/std metrics, the mean coverage
curve on the fixed time grid (metric ``curve/coverage`` stepped by grid index, and ``curves.csv``),
a coverage plot and the final maps of the first episodes as PNGs (paper Fig. 6 layout).

Test maps are the floor plans the dataset config assigns to its *test* split (disjoint from the
maps the model was trained on), taken in the dataset's own order. ``task.split=all`` takes every map
of the source instead (users' own folders) and ``task.starts_file`` reads the starts from a CSV
(``explore.map_inputs``); a bad map or start row is logged, listed in ``input_errors.csv`` and the
rest still run. Beside the paper's means, each run logs time to ρ 0.5/0.8/0.9/0.95 on the simulated
and the compute-inclusive clock with the number of episodes each mean runs over
(``explore.coverage_times``), the coverage AUC and the efficiency figures (``explore.efficiency``).
"""

from __future__ import annotations

import csv
import logging
import multiprocessing as mp
import os
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from sensemap_bench.explore.coverage_times import aggregate_times, time_keys
from sensemap_bench.explore.efficiency import EFFICIENCY_KEYS
from sensemap_bench.explore.episode import EpisodeResult, EpisodeSettings, run_episode
from sensemap_bench.explore.episode_metrics import SUMMARY_KEYS, aggregate, coverage_on_grid, time_grid
from sensemap_bench.explore.map_inputs import Start, all_worlds, read_starts
from sensemap_bench.explore.predictor_choice import resolve_predictor_source
from sensemap_bench.workers import portable_errors
from sensemap_bench.world.config import WorldSettings
from sensemap_bench.world.types import Pose

log = logging.getLogger(__name__)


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

    if n_maps < 1:
        raise ValueError(f"task.maps={n_maps}: expected an integer >= 1")
    cfg = resolve_fallback(cfg)
    ratio = float(cfg.dataset.get("train_ratio", 0.75))
    worlds = []
    for job in iter_jobs(cfg):
        if split_of(job.source_index, ratio) != "test":
            continue
        world = rasterize(job.plan, ws.meters_per_pixel, ws.robot_radius_px, ws.pad_px)
        if not world.start_mask.any():
            log.warning("map %s%s has no valid start for radius %.1f px; skipped", world.map_id,
                        f" ({world.meta['file']})" if (world.meta or {}).get("file") else "", ws.robot_radius_px)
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
    """``k_starts`` seeded start poses on ``world``, each with the episode seed that drew it."""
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
            raise ValueError("explorer.predictor: no predictor loaded (set predictor.run_id or .checkpoint, or predictor.oracle=true)")
        cfg["predictor"] = predictor
        if cfg.get("crop_px") is None:
            cfg["crop_px"] = 2 * ws.crop_half_px
    return instantiate(cfg, _convert_="all")


#: explorer options that depart from the paper (issue 13), tagged so the report says which was used
OPTION_TAGS = ("observed_override", "distance")


def explorer_tags(explorer_cfg: dict) -> dict[str, str]:
    """Tags naming the map M of ρ (Eq. 11) and of RA (Eq. 12) for this explorer (explore/episode_metrics.py),
    and its ``OPTION_TAGS`` where it has them."""
    from hydra.utils import get_class

    cls = get_class(explorer_cfg["_target_"])
    options = {f"explorer_{k}": str(explorer_cfg[k]) for k in OPTION_TAGS if k in explorer_cfg}
    return {"rho_map": cls.rho_map, "ra_map": cls.ra_map, **options}


# --------------------------------------------------------------------------- workers

_STATE: dict[str, Any] = {}


def _init_worker(explorer_cfg: dict, ws: WorldSettings, settings: EpisodeSettings, pred_src: dict | None,
                 tracking_uri: str | None, deploy=None) -> None:
    import torch

    torch.set_num_threads(1)
    _STATE.update(explorer_cfg=explorer_cfg, ws=ws, settings=settings, predictor=None, init_error=None)
    if pred_src and not pred_src.get("oracle"):
        from sensemap_bench.explore.predictor import load_predictor

        try:
            _STATE["predictor"] = load_predictor(tracking_uri=tracking_uri, deploy=deploy, **pred_src)
        except Exception as exc:
            if mp.parent_process() is None:
                raise
            # a pool respawns a worker whose initializer raised, for ever: report it from the first task
            _STATE["init_error"] = exc


@portable_errors
def _run_one(job: tuple) -> EpisodeResult:
    if _STATE.get("init_error") is not None:
        raise _STATE["init_error"]
    return _episode(job)


def _episode(job: tuple) -> EpisodeResult:
    world, start, seed, keep_maps = job
    ws: WorldSettings = _STATE["ws"]
    explorer = build_explorer(_STATE["explorer_cfg"], ws, _STATE["predictor"], world.grid)
    return run_episode(world, explorer, ws.lidar_for(seed), start, _STATE["settings"], keep_maps=keep_maps)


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

#: stop reasons of an episode cut short by a cap (episode.run_episode) rather than ended by exploring
LIMIT_REASONS = ("time_limit", "step_limit")


def limit_counts(results: list[EpisodeResult]) -> dict[str, float]:
    """How many episodes a cap ended (any, and per cap): printed beside Table 6."""
    out = {f"episodes_{r}": float(sum(e.stop_reason == r for e in results)) for r in LIMIT_REASONS}
    out["episodes_hit_limit"] = float(sum(e.stop_reason in LIMIT_REASONS for e in results))
    return out


def _maps_and_starts(cfg: DictConfig, ws: WorldSettings) -> tuple[list, list[Start], list]:
    """The worlds (``task.split``), their starts (``task.starts_file`` or seeded samples) and the
    maps/rows that could not be used (each logged in one line naming the file)."""
    t = cfg.task
    split = str(t.get("split", "test"))
    if split == "test":
        worlds, errors = test_worlds(cfg, ws, int(t.maps)), []
    elif split == "all":
        worlds, errors = all_worlds(cfg, ws.meters_per_pixel, ws.robot_radius_px, 2 * ws.crop_half_px, ws.pad_px)
    else:
        raise ValueError(f"task.split: expected 'test' (the dataset's test maps) or 'all' (every map), got {split!r}")
    if t.get("starts_file"):
        starts, bad = read_starts(t.starts_file, worlds, int(t.seed), {e.file for e in errors if e.line is None})
        errors = errors + bad
    else:
        starts = [Start(w, pose, seed, k) for w in worlds
                  for k, (pose, seed) in enumerate(starts_for(w, int(t.seed), int(t.starts)))]
    for e in errors:
        log.error("task=explore: %s (skipped)", e)
    if not starts:
        more = f" (and {len(errors) - 1} more, logged above)" if len(errors) > 1 else ""
        raise ValueError("task=explore: no usable map and start" + (f": {errors[0]}{more}" if errors else ""))
    return worlds, starts, errors


def run(cfg: DictConfig, tracked) -> dict[str, float]:
    """Run the configured explorer's episodes on every map; logs per-episode and mean metrics and pictures,
    and returns the means."""
    from sensemap_bench.config import project_root
    from sensemap_bench.data.identity import dataset_tags, input_px_of
    from sensemap_bench.explore.episode_pictures import coverage_curves_image, save_final_maps
    from sensemap_bench.tracking.store import resolve_tracking_uri

    t = cfg.task
    ws = WorldSettings.from_cfg(cfg)
    settings = EpisodeSettings(**OmegaConf.to_container(t.episode, resolve=True))
    worlds, starts, input_errors = _maps_and_starts(cfg, ws)
    jobs = [(s.world, s.pose, s.seed, i < int(t.pngs)) for i, s in enumerate(starts)]
    name = str(cfg.explorer.name)
    pred_src, pred_tags = None, {}
    uri = resolve_tracking_uri(cfg.tracking.get("uri"), project_root())
    if cfg.explorer.get("predictor") is not None:
        choice = resolve_predictor_source(cfg.explorer, uri, scale=str(cfg.get("scale", "custom")),
                                          input_px=input_px_of(cfg))
        pred_src, pred_tags = choice.source, choice.tags
    explorer_cfg = OmegaConf.to_container(cfg.explorer, resolve=True)
    deploy = None
    if pred_src and not pred_src.get("oracle"):
        from sensemap_bench.models.deploy import DeploySettings, choose_precision, choose_threads

        deploy = DeploySettings.from_cfg(cfg.get("predictor"), workers=int(t.workers))
        deploy_tags = {"backend": deploy.backend, "precision": choose_precision(deploy),
                       "threads": choose_threads(deploy)}
    tracked.set_tags({"explorer": name, "maps": len(worlds), "starts": int(t.starts),
                      "split": str(t.get("split", "test")), "input_errors": len(input_errors),
                      **dataset_tags(cfg), **explorer_tags(explorer_cfg), **pred_tags,
                      **({f"predictor_{k}": v for k, v in deploy_tags.items()} if deploy else {})})
    t0 = time.perf_counter()
    results = run_episodes(jobs, explorer_cfg, ws, settings, pred_src, uri, int(t.workers),
                           progress=bool(t.get("progress", True)), desc=f"explore {name}", deploy=deploy)
    wall = time.perf_counter() - t0

    rows = [dict(r.row(), start_index=s.label) for s, r in zip(starts, results)]
    summary = aggregate(rows, SUMMARY_KEYS)
    summary.update(aggregate_times(rows, time_keys()))
    summary.update(aggregate(rows, ("coverage_auc", "coverage_auc_compute", "region_m2", *EFFICIENCY_KEYS)))
    summary["stopped_with_observed_frontiers_share"] = float(np.mean([r.observed_frontiers_left for r in results]))
    summary["input_errors"] = float(len(input_errors))
    summary["episodes"] = float(len(rows))
    summary["episodes_per_min"] = 60.0 * len(rows) / max(wall, 1e-9)
    summary["stopped_no_frontier_share"] = float(np.mean([r.stop_reason.startswith("no_") for r in results]))
    summary.update(limit_counts(results))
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
        if input_errors:
            with open(tmp / "input_errors.csv", "w", newline="") as fh:
                wr = csv.writer(fh)
                wr.writerow(["file", "line", "message"])
                wr.writerows([e.file, "" if e.line is None else e.line, e.message] for e in input_errors)
        for i, r in enumerate(results):
            if r.maps is not None:
                save_final_maps(tmp / "maps" / f"{i:03d}_{r.map_id}.png", r.maps, r.trajectory)
        tracked.log_artifacts(tmp, "explore")
    log.info("explorer=%s episodes=%d time=%.1f±%.1f s coverage=%.3f RA=%.3f hit a limit %d (%.1f episodes/min)",
             name, len(rows), summary["exploration_time_s_mean"], summary["exploration_time_s_std"],
             summary["coverage_mean"], summary["ra_mean"], summary["episodes_hit_limit"], summary["episodes_per_min"])
    return summary
