"""Test-split evaluation shared by the end of training and ``task=evaluate``.

``evaluate_predictor`` runs a model over a loader with ``MapMetrics`` (SSIM, LPIPS, FID, MSE, IoU/F1
on the whole crop and on the unobserved pixels), adds the parameter count and the single-map latency,
and returns flat keys as logged to MLflow (``test/<metric>``, ``params/total``); ``log_results``
writes them as metrics and as the JSON artifact ``metrics/test.json``.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from sensemap_bench.tracking.run import TrackedRun

TEST_JSON = "metrics/test.json"


@dataclass(frozen=True)
class EvalSettings:
    """How a trained model is evaluated: metric backbones' weights, seed, which perceptual metrics, latency
    repeats and a batch limit."""
    pretrained: bool = True
    seed: int = 0
    lpips: bool = True
    fid: bool = True
    latency_reps: int = 10
    max_batches: int | None = None
    device: str = "cpu"


@torch.no_grad()
def single_map_latency_ms(model: nn.Module, shape: tuple[int, int, int], reps: int, device) -> float | None:
    """Median wall time of one forward pass on one C×H×W map (after 2 warm-up passes), in ms; ``None``
    when ``reps`` is 0 (not measured, so not logged)."""
    if reps <= 0:
        return None
    was_training = model.training
    model.eval()
    x = torch.zeros((1, *shape), device=device)
    x[:, 1] = 1.0  # all unknown: a valid one-hot input
    times = []
    try:
        for i in range(reps + 2):
            if device.type == "cuda":
                torch.cuda.synchronize(device)
            t0 = time.perf_counter()
            model(x)
            if device.type == "cuda":
                torch.cuda.synchronize(device)
            if i >= 2:
                times.append(time.perf_counter() - t0)
    finally:
        model.train(was_training)
    return float(np.median(times) * 1000.0)


@functools.lru_cache(maxsize=2)
def cached_metrics(pretrained: bool, seed: int, lpips: bool, fid: bool, device: str):
    """One ``MapMetrics`` per setting and process: the jobs of a multirun share its AlexNet/Inception
    (building the Inception alone takes seconds on a CPU). ``evaluate`` resets it on every call."""
    from sensemap_bench.metrics import MapMetrics

    return MapMetrics(pretrained, seed, lpips=lpips, fid=fid, device=device)


def evaluate_predictor(model: nn.Module, loader: Iterable, settings: EvalSettings) -> dict[str, float]:
    """All test metrics of ``model`` (logits out) over ``loader``, keyed as logged (``test/...``)."""
    device = torch.device(settings.device)
    model = model.to(device)
    metrics = cached_metrics(settings.pretrained, settings.seed, settings.lpips, settings.fid, str(device))
    scores = metrics.evaluate(model, loader, model_device=device, max_batches=settings.max_batches)
    shape = None
    for batch in loader:
        x = batch["input"] if isinstance(batch, dict) else batch[0]
        shape = tuple(x.shape[1:])
        break
    out = {f"test/{k}": float(v) for k, v in scores.items() if k != "params"}
    out["params/total"] = float(sum(p.numel() for p in model.parameters()))
    latency = single_map_latency_ms(model, shape, settings.latency_reps, device) if shape is not None else None
    if latency is not None:
        out["test/latency_ms"] = latency
    return out


class NonFiniteMetrics(ValueError):
    """An evaluation produced NaN/inf scores: the run is broken, not a result (it ends FAILED)."""


def log_results(run: TrackedRun, results: dict[str, float], step: int = 0, artifact: str = TEST_JSON) -> None:
    """Test metrics as MLflow metrics and as a JSON artifact.

    A non-finite score is never dropped silently: everything is written first (the JSON keeps it, the
    finite ones become metrics, the tag ``nonfinite_metrics`` names the rest), then
    ``NonFiniteMetrics`` names them, so the run ends FAILED instead of FINISHED without them."""
    bad = sorted(k for k, v in results.items() if not np.isfinite(v))
    run.log_metrics({k: v for k, v in results.items() if k not in bad}, step=step)
    run.log_dict(results, artifact)
    if bad:
        run.set_tags({"nonfinite_metrics": ",".join(bad)})
        raise NonFiniteMetrics(
            "evaluation gave non-finite "
            + ", ".join(f"{k}={results[k]}" for k in bad)
            + f" (kept in artifact {artifact}); the other metrics were logged"
        )
