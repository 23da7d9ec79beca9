"""Model benchmark: parameters, FLOPs and single-thread CPU latency of every configured model.

    .venv/bin/python benchmarks/models.py [--quick] [--out reports/bench/models.json]

Writes a flat JSON: ``params_m.<model>`` (at 640×640), ``gflops_640.<model>`` (torch.utils.flop_counter
on the meta device: convs, matmuls, attention; LaMa's FFTs are not counted), ``latency_ms_<S>.<model>``
at batch 1 on one thread (best of fp32 and bf16 autocast, ``precision_<S>.<model>`` says which; both
are also recorded as ``latency_ms_<S>_<prec>.<model>``), bf16-vs-fp32 agreement
(``bf16_rel_rms_<S>.<model>``: ‖Δlogit‖/‖logit − mean‖, ``bf16_corr_<S>.<model>``,
``bf16_max_dprob_<S>.<model>``), ONNX-vs-PyTorch parity at 64×64 (``onnx_max_abs_diff_64.<model>``,
full runs only), ``speedup_vs_unet`` / ``speedup_vs_lama`` of SenseMapNet at 640 and an
ablation of what makes SenseMapNet fast (``ablation_ms_640.<variant>``).

Fair timing: at each size every model × precision is timed by ``timing.interleaved`` in one round
robin (A B C D … A B C D …), so all get the same repeats and warm-up (``repeats.<model>``,
``warmup.<model>``) and a burst of load from other jobs hits them alike; ``latency_ms_*`` is the best,
``latency_median_ms_*`` the median, ``cpu_ms_*`` the best thread CPU time of the same calls, and
``speedup_vs_unet`` / ``speedup_vs_lama`` (``*_ref_kind``) divide figures measured in that one run.
Every model runs in the same deployed form (``prepare_for_inference``: eval, every batch norm folded
into its convs — LaMa's FFC and Fourier-unit ones through their ``fold_batchnorm_`` — conv + ReLU
fused into one oneDNN kernel where the conv has zero padding, channels_last) under
``torch.inference_mode``, each call entering its own autocast context: the fused convs keep their
bf16 weights cached between calls (re-cast only when the parameters change), the other layers are
cast by autocast inside each call. ``cpu`` records the machine and its load (wall times on a loaded
2-core machine are inflated; the CPU times less so). bf16 passes when ``bf16_rel_rms ≤ 0.10`` and
``bf16_corr ≥ 0.99`` (``bf16_ok_<S>.<model>``).

Memory: ``memory_mb.infer_640_<prec>.<model>`` is the peak RSS of a fresh process that builds and
prepares the model and runs two 640×640 inference calls; ``memory_mb.infer_baseline`` the same process
without a model (interpreter + torch), to subtract. (torch keeps no allocator statistics for CPU
tensors; on CUDA ``torch.cuda.max_memory_allocated`` would add them.)

``--quick``: 256×256 timing only (2 repeats, 1 warm-up), fp32 memory only, no ablation or ONNX.
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import sys
import time
from contextlib import nullcontext
from dataclasses import dataclass
from pathlib import Path

import torch
from omegaconf import OmegaConf
from torch.utils.flop_counter import FlopCounterMode

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from timing import in_fresh_process, interleaved, ratio, settings

from sensemap_bench.hardware import cpu_summary
from sensemap_bench.models import build_model
from sensemap_bench.models.export import onnx_parity
from sensemap_bench.models.inference import fold_batchnorm, prepare_for_inference
from sensemap_bench.models.sensemapnet import Attention

MODELS = ("sensemapnet", "sensemapnet_large", "unet", "lama_fourier")
#: bf16 autocast must agree with fp32 this well (relative RMS logit error, correlation).
BF16_REL_RMS_TOL = 0.10
BF16_MIN_CORR = 0.99


def observation(size: int, seed: int = 0) -> torch.Tensor:
    """A ``(1, 3, size, size)`` one-hot observation of seeded random labels."""
    g = torch.Generator().manual_seed(seed)
    labels = torch.randint(0, 3, (1, size, size), generator=g)
    return torch.nn.functional.one_hot(labels, 3).permute(0, 3, 1, 2).float()


def gflops(name: str, size: int) -> float:
    """Forward-pass GFLOPs of model ``name`` at ``size`` x ``size``, counted on the meta device (no weights
    allocated)."""
    with torch.device("meta"):
        model = build_model(OmegaConf.load(ROOT / "conf" / "model" / f"{name}.yaml")).eval()
        x = torch.zeros(1, 3, size, size)
    with FlopCounterMode(display=False) as counter, torch.no_grad():
        model(x)
    return counter.get_total_flops() / 1e9


@dataclass(frozen=True)
class Variant:
    """One way of running a model: precision, memory layout, grad mode, attention kernel."""

    model: torch.nn.Module
    bf16: bool
    channels_last: bool = True
    inference_mode: bool = True
    fused_attention: bool = True


def _call(v: Variant, x: torch.Tensor) -> torch.Tensor:
    """One inference call as a deployment would make it: grad mode and autocast entered per call."""
    Attention.fused = v.fused_attention
    try:
        with (torch.inference_mode() if v.inference_mode else torch.no_grad()), (
                torch.autocast("cpu", dtype=torch.bfloat16) if v.bf16 else nullcontext()):
            return v.model(x)
    finally:
        Attention.fused = True


def time_variants(variants: dict[str, Variant], x: torch.Tensor, repeats: int, warmup: int):
    """Every variant on ``x`` (in its memory layout) through ``timing.interleaved``: the same repeats
    and warm-up for all, round-robin. The ``last`` of each timing is its fp32 logits."""
    fns = {}
    for name, v in variants.items():
        fmt = torch.channels_last if v.channels_last else torch.contiguous_format
        v.model.to(memory_format=fmt)
        xi = x.contiguous(memory_format=fmt)
        fns[name] = (lambda v=v, xi=xi: _call(v, xi).float().contiguous())
    return interleaved(fns, repeats, warmup)


def inference_memory(name: str | None, size: int, bf16: bool) -> dict:
    """In a fresh process (``in_fresh_process``): build ``name``, prepare it as the benchmark does,
    run two inference calls at ``size``; ``name=None`` only imports (the baseline)."""
    torch.set_num_threads(1)
    if name is None:
        return {}
    torch.manual_seed(0)
    model = prepare_for_inference(build_model(OmegaConf.load(ROOT / "conf" / "model" / f"{name}.yaml")).eval())
    x = observation(size).contiguous(memory_format=torch.channels_last)
    v = Variant(model, bf16=bf16)
    for _ in range(2):
        out = _call(v, x)
    return {"out_shape": list(out.shape)}


def agreement(ref: torch.Tensor, low: torch.Tensor) -> dict[str, float]:
    """How close the low-precision logits ``low`` are to the fp32 reference ``ref``: RMS error relative
    to the reference's spread, correlation, and the largest probability difference."""
    centred = ref - ref.mean()
    return {
        "rel_rms": float((low - ref).norm() / centred.norm()),
        "corr": float(torch.corrcoef(torch.stack([ref.flatten(), low.flatten()]))[0, 1]),
        "max_dprob": float((torch.sigmoid(low) - torch.sigmoid(ref)).abs().max()),
    }


def main(argv: list[str] | None = None) -> dict[str, float | str | bool]:
    """Run the model speed/size benchmark from the command line; returns the JSON record written."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="256×256 only, 2 repeats, fp32 memory only")
    ap.add_argument("--out", type=Path, default=ROOT / "reports" / "bench" / "models.json")
    ap.add_argument("--models", nargs="+", default=list(MODELS), choices=MODELS)
    args = ap.parse_args(argv)

    torch.set_num_threads(1)
    torch.manual_seed(0)
    sizes = (256,) if args.quick else (256, 640)
    repeats, warmup = (2, 1) if args.quick else (5, 1)
    res: dict = {
        "quick": args.quick, "threads": torch.get_num_threads(), "cpu": cpu_summary(),
        "bf16_rel_rms_tol": BF16_REL_RMS_TOL, "bf16_min_corr": BF16_MIN_CORR, "settings": {},
    }
    t_start = time.perf_counter()
    prepared = {}
    for name in args.models:
        torch.manual_seed(0)
        model = build_model(OmegaConf.load(ROOT / "conf" / "model" / f"{name}.yaml")).eval()
        res[f"params_m.{name}"] = round(model.count_parameters_at(640, 640) / 1e6, 3)
        prepared[name] = prepare_for_inference(model)  # every BN folded, conv+ReLU fused, channels_last
        res[f"gflops_640.{name}"] = round(gflops(name, 640), 2)
        if not args.quick:
            res[f"onnx_max_abs_diff_64.{name}"] = float(f"{onnx_parity(prepared[name], 64):.3g}")
    for size in sizes:
        x = observation(size)
        variants = {f"{name}:{prec}": Variant(prepared[name], bf16=prec == "bf16")
                    for name in args.models for prec in ("fp32", "bf16")}
        t = time_variants(variants, x, repeats, warmup)  # all models × precisions, one round robin
        res["settings"][f"latency_{size}"] = settings(t)
        best_side = {}
        for name in args.models:
            res[f"repeats.{name}"] = t[f"{name}:fp32"].repeats
            res[f"warmup.{name}"] = t[f"{name}:fp32"].warmup
            for prec in ("fp32", "bf16"):
                tp = t[f"{name}:{prec}"]
                res[f"latency_ms_{size}_{prec}.{name}"] = round(tp.best_ms, 2)
                res[f"latency_median_ms_{size}_{prec}.{name}"] = round(tp.median_ms, 2)
                res[f"cpu_ms_{size}_{prec}.{name}"] = round(tp.cpu_best_ms, 2)
            best = "bf16" if t[f"{name}:bf16"].best_ms < t[f"{name}:fp32"].best_ms else "fp32"
            best_side[name] = f"{name}:{best}"
            res[f"latency_ms_{size}.{name}"] = round(t[best_side[name]].best_ms, 2)
            res[f"latency_median_ms_{size}.{name}"] = round(t[best_side[name]].median_ms, 2)
            res[f"precision_{size}.{name}"] = best
            agree = agreement(t[f"{name}:fp32"].last, t[f"{name}:bf16"].last)
            for k, v in agree.items():
                res[f"bf16_{k}_{size}.{name}"] = round(v, 6)
            res[f"bf16_ok_{size}.{name}"] = (agree["rel_rms"] <= BF16_REL_RMS_TOL
                                             and agree["corr"] >= BF16_MIN_CORR)
            print(f"  {name:18s} {size}: fp32 {t[f'{name}:fp32'].best_ms:9.1f} ms  "
                  f"bf16 {t[f'{name}:bf16'].best_ms:9.1f} ms", flush=True)
        if size == max(sizes):
            tag = "" if size == 640 else f"_{size}"
            for base, short in (("unet", "unet"), ("lama_fourier", "lama")):
                if {"sensemapnet", base} <= set(args.models):  # each at its own best precision
                    res[f"speedup_vs_{short}{tag}"] = round(ratio(t, best_side[base], best_side["sensemapnet"]), 2)
                    res[f"speedup_vs_{short}{tag}_median"] = round(
                        ratio(t, best_side[base], best_side["sensemapnet"], "median_ms"), 2)
                    res[f"speedup_vs_{short}_cpu{'_' + str(size)}"] = round(
                        ratio(t, best_side[base], best_side["sensemapnet"], "cpu_best_ms"), 2)
                    res[f"speedup_vs_{short}{tag}_ref_kind"] = (
                        f"{base} prepared for inference like ours, best precision, interleaved")

    if not args.quick and "sensemapnet" in args.models:
        torch.manual_seed(0)
        plain = build_model(OmegaConf.load(ROOT / "conf" / "model" / "sensemapnet.yaml")).eval()
        folded = fold_batchnorm(plain)
        fused = prepare_for_inference(plain)
        x = observation(640)
        # Each step adds one thing to the previous; the last two take one thing away again.
        variants = {
            "fp32_contiguous": Variant(plain, bf16=False, channels_last=False),
            "fp32_channels_last": Variant(copy.deepcopy(plain), bf16=False),
            "bf16_contiguous": Variant(copy.deepcopy(plain), bf16=True, channels_last=False),
            "bf16_channels_last": Variant(copy.deepcopy(plain), bf16=True),
            "bf16_channels_last_bnfold": Variant(folded, bf16=True),
            "bf16_channels_last_bnfold_convrelu": Variant(fused, bf16=True),
            "bf16_channels_last_bnfold_convrelu_no_grad_not_inference_mode": Variant(
                fused, bf16=True, inference_mode=False),
            "bf16_channels_last_bnfold_convrelu_explicit_attention": Variant(
                fused, bf16=True, fused_attention=False),
        }
        t = time_variants(variants, x, repeats, warmup)
        res["settings"]["ablation_640"] = settings(t)
        for variant, tv in t.items():
            res[f"ablation_ms_640.{variant}"] = round(tv.best_ms, 2)
            res[f"ablation_cpu_ms_640.{variant}"] = round(tv.cpu_best_ms, 2)
    res["latency_seconds"] = round(time.perf_counter() - t_start, 1)

    _, mem = in_fresh_process(inference_memory, None, 640, False)
    res["memory_mb.infer_baseline"] = mem["peak_rss_mb"]
    for name in args.models:
        for prec in ("fp32",) if args.quick else ("fp32", "bf16"):
            _, mem = in_fresh_process(inference_memory, name, 640, prec == "bf16")
            res[f"memory_mb.infer_640_{prec}.{name}"] = mem["peak_rss_mb"]
            print(f"  {name:18s} memory 640 {prec}: {mem['peak_rss_mb']:.0f} MB", flush=True)
    res["bench_seconds"] = round(time.perf_counter() - t_start, 1)
    res["loadavg_1m_end"] = round(os.getloadavg()[0], 2)

    print(f"\n{'model':18s} {'params M':>9s} {'GFLOPs640':>10s} " +
          " ".join(f"{'ms' + str(s):>9s} {'prec':>5s} {'bf16 rRMS':>9s}" for s in sizes))
    for name in args.models:
        row = f"{name:18s} {res[f'params_m.{name}']:9.2f} {res[f'gflops_640.{name}']:10.1f} "
        row += " ".join(f"{res[f'latency_ms_{s}.{name}']:9.1f} {res[f'precision_{s}.{name}']:>5s} "
                        f"{res[f'bf16_rel_rms_{s}.{name}']:9.4f}" for s in sizes)
        print(row)
    for k, v in res.items():
        if k.startswith(("speedup", "ablation_ms", "memory_mb")):
            print(f"{k}: {v}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(res, indent=1, sort_keys=True) + "\n")
    print(f"wrote {args.out} ({res['bench_seconds']} s)")
    return res


if __name__ == "__main__":
    main()
