"""The training benchmark's FLOP count covers a whole step of each protocol, LaMa's R1 term included."""

from __future__ import annotations

import pytest
import torch

from sensemap_bench.tasks.train import build_module
from tests.helpers.app import REPO
from tests.helpers.models import LAMA_SMALL, SMALL_MODELS, one_hot_batch


def _flops(monkeypatch, compose, model: str, extra: list[str]) -> float:
    monkeypatch.syspath_prepend(str(REPO / "benchmarks"))  # the benchmarks import their siblings by name
    from train_measures import step_flops

    cfg = compose("experiment=demo", f"model={model}", "pretrained=false", *SMALL_MODELS[model], *extra)
    module, _ = build_module(cfg)
    x = one_hot_batch(2, 32, 32)
    y = (torch.rand(2, 1, 32, 32, generator=torch.Generator().manual_seed(0)) > 0.5).float()
    return step_flops(module, (x, y))


@pytest.mark.slow
def test_lama_step_with_r1_is_counted(monkeypatch, compose):
    # autograd.grad of a leaf under FlopCounterMode raised here; the R1 double backward must count
    assert _flops(monkeypatch, compose, "lama_fourier", LAMA_SMALL) > 0


@pytest.mark.slow
def test_supervised_step_counts_more_with_the_feature_loss(monkeypatch, compose):
    mse = _flops(monkeypatch, compose, "unet", ["loss=mse"])
    mix = _flops(monkeypatch, compose, "unet", ["loss=mix"])
    assert mix > mse > 0  # the VGG16 forward and backward are part of a hybrid step
