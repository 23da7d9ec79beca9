"""Exploration benchmark: planner and frontier kernels against strong references, steps, episodes.

    .venv/bin/python benchmarks/explore.py [--quick] [--out reports/bench/explore.json]

Every comparison is timed with ``timing.interleaved`` (ours and the references alternate, the same
repeats and warm-up, recorded under ``settings``); ``*_ms`` is the best, ``*_median_ms`` the median,
``*_cpu_ms`` the best thread CPU time of the same calls; ``cpu`` describes the machine and its load.

* ``astar_640_ms``: A* corner to corner (passable cells nearest the top-left and bottom-right
  corners) on a 640×640 office map (a procedural office scaled to fit, obstacles inflated by the
  robot radius). References: ``astar_640_ref_ms`` a heapq A* (``_ref_kind`` ``python_heapq_astar``)
  and ``astar_640_compiled_ref_ms`` libtcod's compiled A* on the same graph (``astar_compiled_ref_kind``
  ``tcod_pathfinder_astar``, see ``tcod_astar``); all optimal, path lengths checked equal;
  ``*_speedup_vs_ref`` / ``*_speedup_vs_compiled_ref`` = their time / ours. ``astar_640_lattice_*``:
  the same on a harder 8×8 room lattice (doors force a staircase). ``astar_compiled_ref_not_used``
  says why other compiled A* packages are not comparable peers.
* ``frontier_1000_ms``: frontier cells + 8-connected clusters + per-cluster size, centre, target,
  uncertainty and distance, and the Eq. 7 choice of a target, on a 1000×1000 map (a hospital explored
  part-way), given the distance field. Reference ``frontier_1000_ref_ms``: the same with
  scipy.ndimage (``frontier_1000_ref_kind`` ``scipy_ndimage``), full outputs checked equal
  (``frontier_1000_checked``); full runs also time the per-cell Python loops
  (``frontier_1000_python_ref_ms``).
* ``step_ms_640``: one episode step on a 640×640 map with the SenseMap explorer (2L = 640 crop):
  scan + fusion + frontiers + planning + validity checks, the model's own time excluded.
* ``episodes_per_min_demo``: demo-setting episodes (L = 64 px, 128 crop) per minute with a
  SenseMapNet at 128 px in the loop (weights: the latest finished demo training run if the store
  has one, else untrained — the same compute; ``demo_model`` says which), one core.
* ``memory_mb.episode_demo_largest``: peak RSS of a fresh process running one SenseMap episode on the
  largest demo test map (``demo_episode``; ``--quick`` caps it at 100 steps); ``_start`` its RSS
  after imports.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from explore_setup import (
    MPP,
    RADIUS_PX,
    SensedOnly,
    corner_cells,
    fit_square,
    lattice_office,
    partial_observation,
)
from timing import in_fresh_process, interleaved, print_figures, ratio, settings, write_json

from baselines.frontier import FrontierExplorer
from sensemap_bench.explore.astar import astar, distance_field, inflate
from sensemap_bench.explore.episode import EpisodeSettings, run_episode
from sensemap_bench.explore.frontiers import find_clusters
from sensemap_bench.explore.sensemap_explorer import GroundTruthPredictor, SenseMapExplorer, eq7_terms
from sensemap_bench.hardware import cpu_summary
from sensemap_bench.world.lidar import Lidar
from sensemap_bench.world.procedural import generate
from sensemap_bench.world.raster import rasterize
from tests.explore.reference import astar_ref, cluster_summary_ref, find_clusters_scipy, same_clusters

#: libtcod's integer edge costs: straight TCOD_K, diagonal round(TCOD_K·√2). Its paths are then optimal
#: for a diagonal of √2 + 3e-7; the benchmark checks that their float64 length equals ours.
#: the SenseMap explorer's Eq. 7 weights (conf/explorer/sensemap.yaml), for the frontier choice
W_PROB, W_DIS = 10.0, 1.0
TCOD_K = 1 << 20
TCOD_D = round(TCOD_K * math.sqrt(2.0))
#: Compiled A* packages on PyPI that were tried and do not solve the same problem (measured on the
#: 640-px office map, whose optimum is 784.31 px):
NOT_COMPARABLE = {
    "pyastar2d": "diagonal moves cost the same as straight ones and may cut corners (its path: 970.36 px)",
    "tcod.path.AStar": "libtcod's legacy A* lets a diagonal move cut past an obstacle corner (783.14 px)",
}


def tcod_astar(passable: np.ndarray, start: tuple[int, int], goal: tuple[int, int]) -> np.ndarray:
    """libtcod's compiled A* (``tcod.path.Pathfinder`` on a ``CustomGraph``) on our graph: 8 moves,
    diagonals only where both orthogonal cells are passable (edge conditions), straight moves cost
    ``TCOD_K`` and diagonals ``round(TCOD_K·√2)`` (libtcod costs are integers; a uniform scale keeps
    the order of path lengths), octile heuristic at the same scale. The graph is built inside the
    call: an explorer's map changes every step. Returns the path's cells, start first."""
    import tcod.path

    h, w = passable.shape
    p = passable.copy()
    p[start] = True
    cost = p.astype(np.int32)
    graph = tcod.path.CustomGraph((h, w))
    for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1)):
        graph.add_edge((dr, dc), TCOD_K, cost=cost)
    pad = np.pad(p, 1)
    for dr in (-1, 1):
        for dc in (-1, 1):
            both = pad[1 + dr : 1 + dr + h, 1 : 1 + w] & pad[1 : 1 + h, 1 + dc : 1 + dc + w]
            graph.add_edge((dr, dc), TCOD_D, cost=cost, condition=both.view(np.int8))
    graph.set_heuristic(cardinal=TCOD_K, diagonal=TCOD_D)
    pf = tcod.path.Pathfinder(graph)
    pf.add_root(start)
    return pf.path_to(goal)


def path_length(cells: np.ndarray) -> float:
    """Length in pixels of an 8-connected cell path (straight 1, diagonal √2), in float64."""
    steps = np.abs(np.diff(np.asarray(cells, np.int64), axis=0)).sum(axis=1)
    if len(cells) == 0 or (steps > 2).any() or (steps == 0).any():
        return math.inf
    return float((steps == 1).sum() + math.sqrt(2.0) * (steps == 2).sum())


def _tcod_version() -> str | None:
    try:
        import tcod

        return str(tcod.__version__)
    except ImportError:
        return None


def bench_astar(res: dict, repeats: int, warmup: int) -> None:
    """Time our A* against the heapq and (if installed) tcod peers on a 640 px map; writes the timings and
    ratios into ``res``."""
    world = fit_square("office", 0, 0, 640)
    passable = ~inflate(world.grid == 1, world.robot_radius_px)
    s, g = corner_cells(passable)
    lat = ~inflate(lattice_office() == 1, 3.0)
    s2, g2 = corner_cells(lat)
    have_tcod = _tcod_version() is not None
    res["astar_compiled_ref_kind"] = "tcod_pathfinder_astar" if have_tcod else None
    res["astar_compiled_ref_version"] = _tcod_version()
    if not have_tcod:
        res["astar_compiled_ref_missing"] = "tcod is not installed (pip install tcod, a dev dependency)"
    res["astar_compiled_ref_not_used"] = NOT_COMPARABLE
    for key, grid, a, b, with_heapq in (("astar_640", passable, s, g, True),
                                        ("astar_640_lattice", lat, s2, g2, False)):
        fns = {"ours": lambda grid=grid, a=a, b=b: astar(grid, a, b)}
        if with_heapq:
            fns["heapq"] = lambda grid=grid, a=a, b=b: astar_ref(grid, a, b)
        if have_tcod:
            fns["tcod"] = lambda grid=grid, a=a, b=b: tcod_astar(grid, a, b)
        t = interleaved(fns, repeats, warmup)
        length = t["ours"].last.length
        lengths = {"heapq": t["heapq"].last if with_heapq else None,
                   "tcod": path_length(t["tcod"].last) if have_tcod else None}
        for name, other in lengths.items():  # every side optimal: the same path length
            if other is not None and not math.isclose(length, other, rel_tol=0, abs_tol=1e-6):
                raise AssertionError(f"{key}: A* length {length} != {name} {other}")
        res[f"{key}_ms"] = t["ours"].best_ms
        res[f"{key}_median_ms"] = t["ours"].median_ms
        res[f"{key}_cpu_ms"] = t["ours"].cpu_best_ms
        res[f"{key}_path_px"] = length
        if with_heapq:
            res[f"{key}_ref_ms"] = t["heapq"].best_ms
            res[f"{key}_ref_median_ms"] = t["heapq"].median_ms
            res[f"{key}_speedup_vs_ref"] = ratio(t, "heapq", "ours")
            res[f"{key}_ref_kind"] = "python_heapq_astar"
        if have_tcod:
            res[f"{key}_compiled_ref_ms"] = t["tcod"].best_ms
            res[f"{key}_compiled_ref_median_ms"] = t["tcod"].median_ms
            res[f"{key}_compiled_ref_cpu_ms"] = t["tcod"].cpu_best_ms
            res[f"{key}_speedup_vs_compiled_ref"] = ratio(t, "tcod", "ours")
            res[f"{key}_speedup_vs_compiled_ref_cpu"] = ratio(t, "tcod", "ours", "cpu_best_ms")
        res["settings"][key] = settings(t)
    t = interleaved({"ours": lambda: distance_field(passable, s)}, repeats, warmup)
    res["dijkstra_640_ms"] = t["ours"].best_ms
    res["settings"]["dijkstra_640"] = settings(t)


def frontier_inputs():
    """A 1000×1000 hospital explored part-way: (prob, free, unknown, dist). ``prob`` is the
    observation map with its unknown cells given seeded probabilities in (0.1, 0.5), as a fused
    predicted map has, so Eq. 7's uncertainty term is not all zero."""
    world = fit_square("hospital", 0, 1, 1000)
    obs, pose = partial_observation(world, 60)
    free, unknown = obs == 0.0, obs == 0.5
    prob = np.where(unknown, np.random.default_rng(0).uniform(0.1, 0.5, obs.shape), obs).astype(np.float32)
    passable = free & ~inflate(obs == 1.0, world.robot_radius_px + 1)
    return prob, free, unknown, distance_field(passable, pose.cell).dist


def choose(prob, free, unknown, dist) -> tuple:
    """Ours: the clusters and the Eq. 7 choice of the SenseMap explorer (conf/explorer/sensemap.yaml)."""
    cl = find_clusters(prob, free, unknown, dist, min_size=1)
    a, b = eq7_terms(cl.uncertainty, W_PROB, W_DIS, MPP)
    return cl, cl.target[int(np.argmin(a + b * cl.dist))]


def bench_frontier(res: dict, repeats: int, warmup: int, python_ref: bool) -> None:
    """Time frontier clustering and target choice against the scipy.ndimage reference (and the per-cell
    Python loops when ``python_ref``), checking both agree; writes into ``res``."""
    prob, free, unknown, dist = frontier_inputs()
    fns = {"ours": lambda: choose(prob, free, unknown, dist),
           "scipy": lambda: find_clusters_scipy(prob, free, unknown, dist, W_PROB, W_DIS, MPP)}
    t = interleaved(fns, repeats, warmup)
    cl, chosen = t["ours"].last
    ref = t["scipy"].last
    differ = same_clusters(cl, ref)
    if differ or not np.array_equal(chosen, ref["chosen"]):
        raise AssertionError(f"frontier clusters differ from the scipy.ndimage reference: {differ or 'chosen target'}")
    res["frontier_1000_ms"] = t["ours"].best_ms
    res["frontier_1000_median_ms"] = t["ours"].median_ms
    res["frontier_1000_cpu_ms"] = t["ours"].cpu_best_ms
    res["frontier_1000_ref_ms"] = t["scipy"].best_ms
    res["frontier_1000_ref_median_ms"] = t["scipy"].median_ms
    res["frontier_1000_ref_cpu_ms"] = t["scipy"].cpu_best_ms
    res["frontier_1000_speedup_vs_ref"] = ratio(t, "scipy", "ours")
    res["frontier_1000_speedup_vs_ref_cpu"] = ratio(t, "scipy", "ours", "cpu_best_ms")
    res["frontier_1000_ref_kind"] = "scipy_ndimage"
    res["frontier_1000_checked"] = "frontier cells, cluster cells, sizes, centres, targets, distances, uncertainty, chosen target"
    res["frontier_1000_cells"] = int(cl.size.sum())
    res["frontier_1000_clusters"] = cl.n
    res["settings"]["frontier_1000"] = settings(t)
    if python_ref:  # the per-cell loops, as a second named figure (seconds per call: fewer repeats)
        t = interleaved({"ours": lambda: choose(prob, free, unknown, dist),
                         "python": lambda: cluster_summary_ref(prob, free, unknown, dist)}, 2, 1)
        loop = t["python"].last
        if sorted(v[0] for v in loop.values()) != sorted(cl.size.tolist()):
            raise AssertionError("frontier cluster sizes differ from the per-cell loop reference")
        res["frontier_1000_python_ref_ms"] = t["python"].best_ms
        res["frontier_1000_speedup_vs_python_ref"] = ratio(t, "python", "ours")
        res["frontier_1000_python_ref_kind"] = "python_per_cell_loops"
        res["settings"]["frontier_1000_python"] = settings(t)


def bench_step(res: dict, max_steps: int) -> None:
    """Mean time per step (scan, fusion, planning; prediction left out) of a frontier and an oracle SenseMap
    episode of up to ``max_steps`` steps on a 640 px map; writes into ``res``."""
    world = fit_square("office", 0, 3, 640)
    ex = SenseMapExplorer(GroundTruthPredictor(world.grid), crop_px=640)
    start = world.sample_start(np.random.default_rng(2))
    lidar = Lidar(beams=720, range_px=320)
    run_episode(world, SenseMapExplorer(GroundTruthPredictor(world.grid), crop_px=640), lidar, start,
                EpisodeSettings(max_steps=3), keep_maps=False)  # warm-up (numba)
    ex = FrontierExplorer()
    r = run_episode(world, ex, Lidar(beams=720, range_px=320), start, EpisodeSettings(max_steps=max_steps),
                    keep_maps=False)
    res["step_ms_640_frontier"] = 1e3 * r.wall_s / max(r.steps, 1)
    ex = SenseMapExplorer(SensedOnly(GroundTruthPredictor(world.grid)), crop_px=640)
    r = run_episode(world, ex, Lidar(beams=720, range_px=320), start, EpisodeSettings(max_steps=max_steps),
                    keep_maps=False)
    res["step_ms_640"] = 1e3 * (r.wall_s - r.timings["prediction_s"]) / max(r.steps, 1)
    res["step_ms_640_steps"] = r.steps
    for k in ("scan_s", "fusion_s", "planning_s"):
        res[f"step_ms_640_{k[:-2]}"] = 1e3 * r.timings[k] / max(r.steps, 1)


def demo_predictor():
    """A SenseMapNet at 128 px: the latest finished demo training run's weights, else untrained."""
    import torch
    from omegaconf import OmegaConf

    from sensemap_bench.explore.predictor import ModelPredictor, load_predictor
    from sensemap_bench.models import build_model

    try:
        from mlflow.tracking import MlflowClient

        from sensemap_bench.tracking.store import resolve_tracking_uri

        uri = resolve_tracking_uri(None, ROOT)
        client = MlflowClient(tracking_uri=uri)
        exps = [e.experiment_id for e in client.search_experiments()]
        runs = client.search_runs(exps, "tags.task = 'train' and tags.model = 'sensemapnet' and tags.scale = 'demo' "
                                  "and attributes.status = 'FINISHED'", order_by=["attributes.start_time DESC"],
                                  max_results=1)
        if runs:
            return load_predictor(run_id=runs[0].info.run_id, tracking_uri=uri), f"run {runs[0].info.run_id}"
    except Exception as exc:  # noqa: BLE001 - no store / no run: time an untrained model
        print(f"(no demo training run usable: {exc})", file=sys.stderr)
    cfg = OmegaConf.to_container(OmegaConf.load(ROOT / "conf" / "model" / "sensemapnet.yaml"))
    cfg["img_size"] = 128
    torch.manual_seed(0)
    return ModelPredictor(build_model(cfg), 128), "untrained"


def bench_episodes(res: dict, n: int, max_steps: int = 20000) -> None:
    """Episodes per minute and prediction time of ``n`` demo episodes (at most ``max_steps`` steps each)
    with the demo predictor; writes into ``res``."""
    pred, which = demo_predictor()
    res["demo_model"] = which
    plans = [generate(k, 0, i) for i, k in enumerate(["office", "apartment", "hospital", "apartment"])][:n]
    t = time.perf_counter()
    stats = []
    for i, plan in enumerate(plans):
        w = rasterize(plan, MPP, RADIUS_PX)
        ex = SenseMapExplorer(pred, crop_px=128)
        r = run_episode(w, ex, Lidar(beams=720, range_px=64), w.sample_start(np.random.default_rng(i)),
                        EpisodeSettings(max_time_s=1800.0, max_steps=max_steps), keep_maps=False)
        stats.append(r)
    wall = time.perf_counter() - t
    res["episodes_per_min_demo"] = 60.0 * len(plans) / wall
    res["demo_prediction_ms"] = 1e3 * sum(r.timings["prediction_s"] for r in stats) / max(sum(r.predictions for r in stats), 1)
    res["demo_episode_steps_mean"] = float(np.mean([r.steps for r in stats]))
    res["demo_episode_max_steps"] = max_steps


def demo_episode(max_steps: int | None = None) -> dict:
    """One SenseMap-explorer episode on the largest of the demo study's test maps (``experiment=demo
    task=explore``: its maps, episode settings, LiDAR and explorer config), with the demo predictor
    in the loop, one thread: what one exploration worker of ``make demo`` holds. Run it in a fresh
    process for its peak RSS. ``max_steps`` caps the episode (``--quick``)."""
    import torch
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from sensemap_bench.config import conf_dir
    from sensemap_bench.tasks.explore import WorldSettings, build_explorer, starts_for, test_worlds

    torch.set_num_threads(1)
    with initialize_config_dir(str(conf_dir()), version_base="1.3"):
        cfg = compose("config", overrides=["experiment=demo", "task=explore", "explorer=sensemap"])
    ws = WorldSettings.from_cfg(cfg)
    world = max(test_worlds(cfg, ws, int(cfg.task.maps)), key=lambda w: w.grid.size)
    pred, which = demo_predictor()
    explorer = build_explorer(cfg.explorer, ws, predictor=pred, grid=world.grid)
    pose, seed = starts_for(world, int(cfg.task.seed), 1)[0]
    lidar = ws.lidar_for(seed)
    episode = OmegaConf.to_container(cfg.task.episode, resolve=True)
    if max_steps is not None:
        episode["max_steps"] = min(int(episode["max_steps"]), max_steps)
    r = run_episode(world, explorer, lidar, pose, EpisodeSettings(**episode), keep_maps=False)
    return {"map": world.map_id, "shape": list(world.grid.shape), "steps": r.steps, "model": which,
            "wall_s": r.wall_s}


def bench_memory(res: dict, max_steps: int | None) -> None:
    """Peak memory of one demo episode, measured in a fresh process; writes into ``res``."""
    info, mem = in_fresh_process(demo_episode, max_steps)
    res["memory_mb.episode_demo_largest"] = mem["peak_rss_mb"]
    res["memory_mb.episode_demo_largest_start"] = mem["start_rss_mb"]
    res["memory_episode_map"] = f"{info['map']} {info['shape'][0]}x{info['shape'][1]} px, {info['steps']} steps"
    res["memory_episode_model"] = info["model"]


def main(argv: list[str] | None = None) -> dict:
    """Run the exploration benchmark from the command line; returns the JSON record written."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats, 30-step step run, 1 demo episode of at most 150 steps, memory episode capped at 100 steps")
    ap.add_argument("--out", type=Path, default=ROOT / "reports" / "bench" / "explore.json")
    args = ap.parse_args(argv)
    import torch

    torch.set_num_threads(1)
    res: dict = {"quick": bool(args.quick), "cpu": cpu_summary(), "settings": {}}
    q = args.quick
    bench_astar(res, repeats=2 if q else 5, warmup=1)
    bench_frontier(res, repeats=5 if q else 20, warmup=2, python_ref=not q)
    bench_step(res, max_steps=30 if q else 300)
    bench_episodes(res, n=1 if q else 4, max_steps=150 if q else 20000)
    bench_memory(res, max_steps=100 if q else None)
    res["loadavg_1m_end"] = round(os.getloadavg()[0], 2)
    write_json(args.out, res)
    print_figures(res)
    return res


if __name__ == "__main__":
    main()
