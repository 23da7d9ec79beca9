"""Onboard benchmark: SenseMapNet as a robot runs it (backend × precision), its quality cost, and the
price of the prediction rate in exploration.

    .venv/bin/python benchmarks/onboard.py [--quick] [--models sensemapnet sensemapnet_large]
        [--skip-explore] [--out reports/bench/onboard.json]

Per model, at 640² and at the demo input size (64², the ``experiment=demo`` crops read at 64), on
``--threads`` intra-op threads (default 1: the most stable figure on a shared machine):

* ``latency_ms[_demo].<model>.<backend>.<precision>``: median wall time of one batch-1 prediction,
  all variants timed by ``timing.interleaved`` (equal warm-up and repeats, round-robin);
  ``cpu_ms[_demo]...`` the best thread CPU time of the same calls (onnxruntime runs on the calling
  thread at one thread). Variants: ``torch.fp32_eager`` (the plain model in eval mode: the
  reference), ``torch.fp32`` (deployed: BN folded, conv+ReLU fused, channels_last), ``torch.bf16``
  (only where ``hardware.fast_bf16()``; elsewhere it is emulated, listed in ``skipped``),
  ``onnxruntime.fp32`` and ``onnxruntime.int8`` (static QDQ, calibrated on training crops),
  ``openvino.fp32``, ``openvino.bf16`` (where fast) and ``openvino.int8`` (NNCF, same crops), each with
  ``predictor.upsampling=auto`` and ``predictor.vit_layout=auto`` (``graph_form[_demo|_robot]`` says which
  forms those chose per variant, as ``upsampling+vit_layout``).
* ``form_ablation[_demo|_robot].<model>``: openvino int8 in all four graph forms (``transposed|subpixel`` ×
  ``tokens|channels``: latency, CPU time, speedup, SSIM delta; the three that ``auto`` did not choose are
  timed in the same interleaved rounds as the rest, outside the tables), and ``auto``'s choice.
* ``speedup[_demo].<model>.<backend>.<precision>`` = fp32_eager latency / variant latency (same run),
  ``cpu_speedup...`` on thread CPU time.
* ``ssim_delta[_demo]`` / ``iou_delta[_demo]``: SSIM and obstacle IoU on the unobserved pixels of the
  variant's prediction against the test split's ground truth, minus torch fp32's. Weights: a
  SenseMapNet trained at demo scale (the store's latest finished demo run, else ``--train-steps``
  quick steps on a freshly built demo dataset; ``weights`` says which). At 640 the same weights run on
  the demo test crops (read at 64) upscaled 10× (nearest), so the 640 deltas measure each backend's numeric
  fidelity on real inputs, not a 640-trained model's quality.
* ``peak_rss_mb[_demo]...``: this process's peak RSS over one call (``VmHWM`` reset first; all loaded).
* ``table6_paper_hours.<backend>``: projected CPU hours of Table 6 at the paper preset (10 maps × 50
  starts, ``--paper-steps`` steps an episode, one prediction a step at 640²) with the backend's fastest
  precision whose SSIM stays within 0.01: episodes × steps × (latency + non-model step time, measured
  here on a 640² map: scan, fusion, planning) / 3600 s; ``table6_paper_cpu_hours`` the same with
  the thread CPU time of a prediction (less inflated by other processes on a shared machine).
* ``predict_every``: demo-scale SenseMap exploration (128-px crop), deployed predictor at
  ``predict_every`` 1, 2, 4, 8 (input 64) and input 128 (1, 4): mean simulated time (Table 6), time
  with compute, ρ, RA, predictions, model ms per prediction, wall s; same maps and starts.
* ``latency_ms_robot`` / ``speedup_robot`` / ``ssim_delta_robot`` ... (and ``cpu_ms_robot``, process CPU time):
  the large size again on ``--robot-threads`` threads (default: every usable core): one predictor on
  the whole computer, as a robot runs it, eager and every variant on the same threads.
  ``target_3x_met`` / ``target_3x_met_robot``: issue 20's target (a form >= 3x faster than eager at the
  large size, SSIM within 0.01) at ``--threads`` and at the robot's threads.
Records ``hardware.cpu_summary()``, ``timing.settings``, the load average at start and end, and
``steal_s[_demo|_robot]``: CPU seconds the hypervisor took from this machine while each size was timed.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from onboard_study import predict_every_study, upscale
from timing import interleaved, peak_rss_mb, reset_peak_rss, settings, steal_s, vm_hwm_mb, write_json

from sensemap_bench.hardware import cpu_summary, fast_bf16
from sensemap_bench.models import build_model
from sensemap_bench.models.deploy import DeploySettings, deploy, usable_cores

DEMO_PX = 64  # experiment=demo: 128-px crops read at 64 (conf/experiment/demo.yaml)
BIG_PX = 640  # the paper's 2L crop
SSIM_TOL = 0.01  # issue 20: a faster form counts only with SSIM within 0.01 of torch fp32
PAPER_EPISODES = 10 * 50  # paper Table 6: 10 test maps × 50 starts (conf/task/explore.yaml)
log = logging.getLogger("onboard")


# --------------------------------------------------------------------------- weights and data


def compose(overrides: list[str]):
    """Compose the project config with ``overrides`` (Hydra, no working-directory change)."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    from sensemap_bench.config import conf_dir

    with initialize_config_dir(str(conf_dir()), version_base="1.3"):
        return hydra_compose("config", overrides=overrides)


def stored_demo_run(model: str):
    """(state_dict, run id) of the latest finished demo training run of ``model``, else None."""
    try:
        from mlflow.tracking import MlflowClient

        from sensemap_bench.config import project_root
        from sensemap_bench.tracking.store import resolve_tracking_uri
        from sensemap_bench.train.checkpoints import load_model_weights

        # the project's store, where make demo writes ($SENSEMAP_ROOT when set, as for every task)
        client = MlflowClient(tracking_uri=resolve_tracking_uri(None, project_root()))
        exps = [e.experiment_id for e in client.search_experiments()]
        runs = client.search_runs(exps, f"tags.task = 'train' and tags.model = '{model}' and tags.scale = 'demo' "
                                  "and attributes.status = 'FINISHED'", order_by=["attributes.start_time DESC"],
                                  max_results=1)
        if not runs:
            return None
        with tempfile.TemporaryDirectory() as tmp:
            path = client.download_artifacts(runs[0].info.run_id, "checkpoints/best.ckpt", tmp)
            state = load_model_weights(Path(path))
        return {k[len("model."):]: v for k, v in state.items() if k.startswith("model.")}, runs[0].info.run_id
    except Exception as exc:  # noqa: BLE001 - no store or no run: train quickly instead
        log.warning("no stored demo run of %s usable (%s)", model, exc)
        return None


def demo_data(samples: int, folder: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(train x, train y, test x, test y) at 64 px from a demo-preset dataset of ``samples`` crops."""
    from sensemap_bench.data.builder import build_dataset
    from sensemap_bench.data.datamodule import SenseMapDataset

    cfg = compose(["experiment=demo", "dataset=procedural", f"dataset.samples={samples}",
                   f"paths.datasets={folder}", "dataset.workers=1"])
    root = build_dataset(cfg, progress=False).path

    def load(split):
        ds = SenseMapDataset(root, split, resize=DEMO_PX)
        if len(ds) == 0:
            raise SystemExit(f"onboard: the demo dataset of {samples} samples has no {split} crops; raise --samples")
        pairs = [ds[i] for i in range(len(ds))]
        return np.stack([p[0].numpy() for p in pairs]), np.stack([p[1].numpy() for p in pairs])

    return (*load("train"), *load("test"))


def quick_train(model: torch.nn.Module, x: np.ndarray, y: np.ndarray, steps: int, seed: int = 0) -> None:
    """``steps`` Adam steps (batch 8, lr 1e-3) of the paper's Eq. 3 MSE on sigmoid(logits)."""
    g = np.random.default_rng(seed)
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    model.train()
    for _ in range(steps):
        idx = g.choice(len(x), size=min(8, len(x)), replace=False)
        xb, yb = torch.from_numpy(x[idx]), torch.from_numpy(y[idx])
        loss = torch.mean((torch.sigmoid(model(xb)) - yb) ** 2)
        opt.zero_grad()
        loss.backward()
        opt.step()
    model.eval()


# --------------------------------------------------------------------------- variants


#: every backend × precision timed against torch.fp32_eager (bf16 only where hardware.fast_bf16())
VARIANTS = (("torch", "fp32"), ("torch", "bf16"), ("onnxruntime", "fp32"), ("onnxruntime", "int8"),
            ("openvino", "fp32"), ("openvino", "bf16"), ("openvino", "int8"))


def variants(model: torch.nn.Module, size: int, calib: np.ndarray, threads: int, skipped: list[str]) -> dict:
    """name -> batch-1 callable (numpy in, logits out) for every backend × precision worth timing."""
    torch.set_num_threads(threads)
    eager = model.eval()

    def eager_fn(x: np.ndarray) -> np.ndarray:
        with torch.inference_mode():
            return eager(torch.from_numpy(x)).numpy()

    out = {"torch.fp32_eager": eager_fn}
    for backend, precision in VARIANTS:
        if precision == "bf16" and not fast_bf16():
            skipped.append(f"{backend}.bf16 at {size}: hardware.fast_bf16() is false here (bf16 emulated)")
            continue
        t0 = time.perf_counter()
        out[f"{backend}.{precision}"] = deploy(model, size, DeploySettings(backend=backend, precision=precision,
                                                                           threads=threads, calibration_crops=len(calib)),
                                               calibration=calib)
        log.info("  %s.%s at %d ready in %.0f s", backend, precision, size, time.perf_counter() - t0)
    chosen = out.get("openvino.int8")
    if chosen is not None:  # the graph forms upsampling/vit_layout=auto did not choose: what those rules are worth
        for up, vit in FORMS:
            if (up, vit) != (chosen.upsampling, chosen.vit_layout):
                out[f"openvino.int8{ABLATION}{up}+{vit}"] = deploy(model, size, DeploySettings(
                    backend="openvino", precision="int8", threads=threads, calibration_crops=len(calib),
                    upsampling=up, vit_layout=vit), calibration=calib)
    return out


#: every (upsampling, vit_layout) pair, timed for openvino int8 (``form_ablation``)
FORMS = tuple((up, vit) for up in ("transposed", "subpixel") for vit in ("tokens", "channels"))
#: marks a variant timed only for the graph-form ablation (``openvino.int8@transposed+tokens``), kept out of
#: the tables
ABLATION = "@"


def quality(fn, x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """(SSIM, obstacle IoU on unobserved pixels) of ``fn``'s predictions over a test set."""
    from sensemap_bench.metrics.map_scores import confusion_counts, unobserved_mask
    from sensemap_bench.metrics.ssim import ssim

    probs = torch.from_numpy(np.concatenate([1.0 / (1.0 + np.exp(-fn(x[i:i + 1]).astype(np.float64)))
                                             for i in range(len(x))])).float()
    xt, yt = torch.from_numpy(x), torch.from_numpy(y)
    return float(ssim(probs, yt)), confusion_counts(probs, yt, unobserved_mask(xt)).iou


def form_of(fn) -> str:
    """``upsampling+vit_layout`` of a deployed runtime (the plain eager model: as trained)."""
    return f"{getattr(fn, 'upsampling', 'transposed')}+{getattr(fn, 'vit_layout', 'tokens')}"


def bench_size(res: dict, name: str, model, size: int, calib, xq, yq, threads: int, repeats: int,
               warmup: int, suffix: str, skipped: list[str]) -> None:
    """Time every deployment variant of ``model`` at one input ``size`` and check its accuracy on
    ``xq``/``yq``; writes into ``res`` (keys end in ``suffix``), variants that cannot run go to
    ``skipped``."""
    fns = variants(model, size, calib, threads, skipped)
    probe = np.ascontiguousarray(xq[:1])
    for v, fn in fns.items():
        reset_peak_rss()
        fn(probe)
        res.setdefault(f"peak_rss_mb{suffix}", {}).setdefault(name, {})[v] = round(vm_hwm_mb(), 1)
    clock = time.thread_time if threads == 1 else time.process_time  # one thread: its own CPU time
    stolen = steal_s()
    t = interleaved({v: (lambda fn=fn: fn(probe)) for v, fn in fns.items()}, repeats=repeats, warmup=warmup,
                    cpu_clock=clock)
    if stolen is not None:  # how much the host took from this VM while these were timed
        res.setdefault(f"steal_s{suffix}", {})[name] = round(steal_s() - stolen, 2)
    ref = t["torch.fp32_eager"]
    q_ref = quality(fns["torch.fp32"], xq, yq)
    qualities: dict[str, tuple[float, float]] = {}
    for v, tv in t.items():
        if ABLATION in v:
            continue
        res.setdefault(f"graph_form{suffix}", {}).setdefault(name, {})[v] = form_of(fns[v])
        backend, precision = v.split(".", 1)
        for key, val in ((f"latency_ms{suffix}", tv.median_ms), (f"cpu_ms{suffix}", tv.cpu_best_ms),
                         (f"speedup{suffix}", ref.median_ms / tv.median_ms),
                         (f"cpu_speedup{suffix}", ref.cpu_best_ms / tv.cpu_best_ms)):
            res.setdefault(key, {}).setdefault(name, {}).setdefault(backend, {})[precision] = round(val, 3)
        q = qualities[v] = q_ref if v == "torch.fp32" else quality(fns[v], xq, yq)
        for key, val in ((f"ssim_delta{suffix}", q[0] - q_ref[0]), (f"iou_delta{suffix}", q[1] - q_ref[1])):
            res.setdefault(key, {}).setdefault(name, {}).setdefault(backend, {})[precision] = round(val, 5)
        res.setdefault(f"max_abs_logit_diff{suffix}", {}).setdefault(name, {})[v] = round(
            float(np.abs(tv.last - ref.last).max()), 6)
    forms = {form_of(fns[v]): v for v in t if v == "openvino.int8" or ABLATION in v}
    if len(forms) > 1:  # openvino int8 in every graph form, timed in the same interleaved rounds
        res.setdefault(f"form_ablation{suffix}", {})[name] = {
            form: {"latency_ms": round(t[v].median_ms, 3), "cpu_ms": round(t[v].cpu_best_ms, 3),
                   "speedup": round(ref.median_ms / t[v].median_ms, 3),
                   "ssim_delta": round((qualities.get(v) or quality(fns[v], xq, yq))[0] - q_ref[0], 5)}
            for form, v in sorted(forms.items())} | {"auto": form_of(fns["openvino.int8"])}
    res.setdefault(f"quality_fp32{suffix}", {})[name] = {"ssim": round(q_ref[0], 5), "iou_unobserved": round(q_ref[1], 5),
                                                         "test_crops": len(xq)}
    res.setdefault("timing", {})[f"{name}{suffix or '_640'}"] = settings(t)
    res.setdefault(f"speedup{suffix}_ref_kind", {})[name] = "torch.fp32_eager"  # every speedup's denominator
    print(f"  {name} {size}px: " + ", ".join(f"{v} {tv.median_ms:.0f} ms (cpu {tv.cpu_best_ms:.0f})"
                                             for v, tv in t.items()), flush=True)


# --------------------------------------------------------------------------- Table 6


def step_ms_640(steps: int, side: int = BIG_PX) -> float:
    """Non-model time of one SenseMap-explorer step on a 640² map (scan, fusion, planning), ms."""
    from explore_setup import SensedOnly, fit_square

    from sensemap_bench.explore.episode import EpisodeSettings, run_episode
    from sensemap_bench.explore.sensemap_explorer import GroundTruthPredictor, SenseMapExplorer
    from sensemap_bench.world.lidar import Lidar

    world = fit_square("office", 0, 3, side)
    start = world.sample_start(np.random.default_rng(2))
    run_episode(world, SenseMapExplorer(GroundTruthPredictor(world.grid), crop_px=side), Lidar(beams=720, range_px=180),
                start, EpisodeSettings(max_steps=3), keep_maps=False)  # warm-up (numba)
    ex = SenseMapExplorer(SensedOnly(GroundTruthPredictor(world.grid)), crop_px=side)
    r = run_episode(world, ex, Lidar(beams=720, range_px=180), start, EpisodeSettings(max_steps=steps), keep_maps=False)
    return 1e3 * (r.wall_s - r.timings["prediction_s"]) / max(r.steps, 1)


def table6_hours(res: dict, model: str, step_ms: float, paper_steps: int) -> None:
    """Hours the paper's Table 6 episodes would take here: for each backend the fastest precision within the
    SSIM tolerance, plus the explorer's own ``step_ms``, times ``paper_steps`` per episode; writes into ``res``."""
    lat, ssim_d = res["latency_ms"][model], res["ssim_delta"][model]
    out, chosen = {}, {}
    for backend, by_prec in lat.items():
        ok = {p: ms for p, ms in by_prec.items() if p != "fp32_eager" and abs(ssim_d[backend][p]) <= SSIM_TOL}
        if backend == "torch":
            ok["fp32_eager"] = by_prec["fp32_eager"]
        p = min(ok, key=ok.get)
        out[backend] = round(PAPER_EPISODES * paper_steps * (ok[p] + step_ms) / 3.6e6, 1)
        chosen[backend] = p
    res["table6_paper_hours"], res["table6_precision"] = out, chosen
    # the same on thread CPU time: what an otherwise idle core would take (wall medians carry the load)
    cpu = res["cpu_ms"][model]
    res["table6_paper_cpu_hours"] = {b: round(PAPER_EPISODES * paper_steps * (cpu[b][p] + step_ms) / 3.6e6, 1)
                                     for b, p in chosen.items()}
    res["table6_paper_hours_torch_fp32_eager"] = round(PAPER_EPISODES * paper_steps * (lat["torch"]["fp32_eager"] + step_ms) / 3.6e6, 1)


def target_met(res: dict, model: str, suffix: str) -> bool:
    """Issue 20's target at the large size: some deployed form >= 3x faster than torch fp32 eager (wall
    medians, same run) with SSIM within :data:`SSIM_TOL` of torch fp32."""
    sp, ssim_d = res[f"speedup{suffix}"][model], res[f"ssim_delta{suffix}"][model]
    return any(p != "fp32_eager" and v >= 3.0 and abs(ssim_d[b][p]) <= SSIM_TOL
               for b, by in sp.items() for p, v in by.items())


# --------------------------------------------------------------------------- main


def main(argv: list[str] | None = None) -> dict:
    """Run the on-board deployment benchmark from the command line; returns the JSON record written."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="few repeats, few test crops, 1 explore episode")
    ap.add_argument("--models", nargs="+", default=["sensemapnet"], choices=["sensemapnet", "sensemapnet_large"])
    ap.add_argument("--threads", type=int, default=1, help="threads of the main figures (1: one episode per core)")
    ap.add_argument("--robot-threads", type=int, default=None,
                    help="threads of the *_robot figures at the large size: one predictor on all the computer's "
                         "cores, as a robot runs it (default: the usable cores; 0 or --threads: skip)")
    ap.add_argument("--samples", type=int, default=240, help="demo dataset size when no stored run is used")
    ap.add_argument("--train-steps", type=int, default=150)
    ap.add_argument("--paper-steps", type=int, default=2000, help="steps per paper-preset episode (issue 20 estimate)")
    ap.add_argument("--skip-explore", action="store_true")
    ap.add_argument("--episodes", type=int, default=2, help="maps (one start each) per predict_every setting")
    ap.add_argument("--study-grid", default=None,
                    help="only the predict_every study, for these input:every pairs (e.g. 64:1,64:8), on the "
                         "same seeded data and weights: shards of the study that can run side by side")
    ap.add_argument("--study-backend", default="openvino", choices=["torch", "onnxruntime", "openvino"],
                    help="--study-grid's deployed form (default: the fastest measured here, openvino int8)")
    ap.add_argument("--study-precision", default="int8", choices=["fp32", "bf16", "int8"])
    ap.add_argument("--big", type=int, default=BIG_PX, help="the large input size (640: the paper's 2L)")
    ap.add_argument("--out", type=Path, default=ROOT / "reports" / "bench" / "onboard.json")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    for noisy in ("sensemap_bench", "hydra", "numba"):
        logging.getLogger(noisy).setLevel(logging.WARNING)
    torch.set_num_threads(args.threads)
    robot_threads = usable_cores() if args.robot_threads is None else args.robot_threads
    t_start = time.perf_counter()
    res: dict = {"quick": args.quick, "threads": args.threads, "robot_threads": robot_threads, "cpu": cpu_summary(),
                 "loadavg_1m_start": round(os.getloadavg()[0], 2), "ssim_tol": SSIM_TOL, "skipped": []}
    n_test, n_calib = (4, 8) if args.quick else (16, 32)
    n_test_640, n_calib_640 = (2, 4) if args.quick else (4, 8)
    repeats, warmup = 5, 1
    repeats_big = 3 if args.quick else 7  # at 640², where one round of every variant takes ~7 s
    with tempfile.TemporaryDirectory(prefix="bench-onboard-") as tmp:
        xtr, ytr, xte, yte = demo_data(args.samples, Path(tmp))
    res["demo_data"] = {"train": len(xtr), "test": len(xte), "samples": args.samples}
    g = np.random.default_rng(0)
    calib = xtr[g.permutation(len(xtr))[:n_calib]]
    xq, yq = xte[:n_test], yte[:n_test]
    trained = {}
    for name in args.models:
        # the model exactly as the demo trains it (its position embedding sized for img_size 640, read at
        # 64 px), so the store's demo run loads into it
        cfg = dict(compose(["experiment=demo", f"model={name}"]).model)
        torch.manual_seed(0)
        model = build_model(cfg)
        stored = stored_demo_run(name)
        if stored is not None:
            model.load_state_dict(stored[0])
            res.setdefault("weights", {})[name] = f"run {stored[1]}"
        else:
            t0 = time.perf_counter()
            quick_train(model, xtr, ytr, args.train_steps)
            res.setdefault("weights", {})[name] = f"quick-trained {args.train_steps} steps on {len(xtr)} demo crops"
            res.setdefault("train_seconds", {})[name] = round(time.perf_counter() - t0, 1)
        model.eval()
        trained[name] = model
        print(f"{name}: {res['weights'][name]}", flush=True)
        if args.study_grid:
            grid = [tuple(int(v) for v in pair.split(":")) for pair in args.study_grid.split(",")]
            study = DeploySettings(backend=args.study_backend, precision=args.study_precision, threads=args.threads,
                                   calibration_crops=len(calib))
            predict_every_study(model, res, study, calib, args.episodes, 300.0 if args.quick else 600.0, args.out, grid)
            return res
        bench_size(res, name, model, DEMO_PX, calib, xq, yq, args.threads, 2 * repeats, warmup, "_demo", res["skipped"])
        write_json(args.out, res)
        big = (upscale(calib[:n_calib_640], args.big), upscale(xq[:n_test_640], args.big), upscale(yq[:n_test_640], args.big))
        bench_size(res, name, model, args.big, *big, args.threads, repeats_big, warmup, "", res["skipped"])
        write_json(args.out, res)
        if robot_threads not in (0, args.threads):
            bench_size(res, name, model, args.big, *big, robot_threads, repeats_big, warmup, "_robot", res["skipped"])
            write_json(args.out, res)
        torch.set_num_threads(args.threads)
    res["big_px"] = args.big
    res["step_ms_640_non_model"] = round(step_ms_640(20 if args.quick else 60, args.big), 2)
    res["paper_steps_per_episode"] = args.paper_steps
    res["paper_episodes"] = PAPER_EPISODES
    table6_hours(res, "sensemapnet" if "sensemapnet" in trained else args.models[0], res["step_ms_640_non_model"],
                 args.paper_steps)
    first = "sensemapnet" if "sensemapnet" in trained else args.models[0]
    res["target_3x_met"] = target_met(res, first, "")
    if "speedup_robot" in res:
        res["target_3x_met_robot"] = target_met(res, first, "_robot")
    write_json(args.out, res)
    if not args.skip_explore:
        best_backend = min(res["table6_paper_hours"], key=res["table6_paper_hours"].get)
        study = DeploySettings(backend=best_backend, precision=res["table6_precision"][best_backend].replace("_eager", ""),
                               threads=args.threads)
        predict_every_study(trained[first], res, study, calib, episodes=args.episodes,
                            max_time_s=300.0 if args.quick else 600.0, out=args.out)
    res["peak_rss_mb_process"] = round(peak_rss_mb(), 1)
    res["loadavg_1m_end"] = round(os.getloadavg()[0], 2)
    res["bench_seconds"] = round(time.perf_counter() - t_start, 1)
    res["complete"] = True
    write_json(args.out, res)
    print(json.dumps({k: res[k] for k in ("latency_ms", "cpu_speedup", "ssim_delta", "iou_delta", "table6_paper_hours",
                                          "target_3x_met", "latency_ms_robot", "speedup_robot", "target_3x_met_robot")
                      if k in res}, indent=1))
    print(f"wrote {args.out} ({res['bench_seconds']} s)")
    return res


if __name__ == "__main__":
    main()
