"""The trainer's speed switches: how they resolve per machine, and that the tuned path trains like the
plain one (fused vs foreach Adam, threads) while bf16 stays within its looser tolerance of fp32."""

from __future__ import annotations

import pytest
import torch

from sensemap_bench.tasks.train import build_module
from sensemap_bench.train import speed

SMALL = ["model.base=4", "model.depth=4", "model.embed_dim=24", "model.num_heads=2", "model.mlp_dim=48",
         "model.img_size=64"]
#: relative loss difference allowed after STEPS steps, tuned vs plain. Only float rounding differs, but
#: Adam's first steps are nearly sign updates (m/√v), which amplify it: measured 1.4e-3 after 6 steps.
TUNED_RTOL = 1e-2
#: bf16 autocast vs fp32, same steps: bf16 keeps 8 mantissa bits (~0.4 % per rounding)
BF16_RTOL = 0.03
STEPS = 6


@pytest.fixture
def cfg(compose):
    return lambda *extra: compose("experiment=demo", "model=sensemapnet", "pretrained=false", *SMALL, *extra)


def batches(n=STEPS, b=4, size=64):
    g = torch.Generator().manual_seed(1)
    out = []
    for _ in range(n):
        y = (torch.rand(b, 1, size, size, generator=g) > 0.6).float()
        seen = torch.rand(b, 1, size, size, generator=g) > 0.5
        x = torch.cat([(~y.bool() & seen).float(), (~seen).float(), (y.bool() & seen).float()], 1)
        out.append((x, y))
    return out


def train_losses(c, threads: int | None = None, bf16: bool = False) -> list[float]:
    """``STEPS`` steps of the real module's loss and optimiser (from the config) on fixed batches."""
    old = torch.get_num_threads()
    if threads:
        torch.set_num_threads(threads)
    try:
        torch.manual_seed(0)
        module, _ = build_module(c)
        opt = module.configure_optimizers()["optimizer"]
        losses = []
        for x, y in batches():
            opt.zero_grad(set_to_none=True)
            with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
                logits = module.model(x)
            loss = module.criterion(logits.float(), y)
            loss.backward()
            opt.step()
            losses.append(float(loss.detach()))
        return losses
    finally:
        torch.set_num_threads(old)


def test_free_cores_follow_the_load():
    assert speed.free_cores(load=0.1, cores=2) == 2
    assert speed.free_cores(load=1.2, cores=2) == 1
    assert speed.free_cores(load=30.0, cores=2) == 1
    assert speed.free_cores(load=2.0, cores=8) == 6


def test_switches_resolve(monkeypatch):
    import sensemap_bench.hardware as hw

    assert speed.resolve_threads(None) is None and speed.resolve_threads(3) == 3
    with pytest.raises(ValueError, match="task.threads"):
        speed.resolve_threads(0)
    monkeypatch.setattr(hw, "fast_bf16", lambda: True)
    assert speed.resolve_precision("auto") == "bf16-mixed"
    monkeypatch.setattr(hw, "fast_bf16", lambda: False)
    assert speed.resolve_precision("auto") == "32-true"
    assert speed.resolve_precision("16-mixed") == "16-mixed"
    assert speed.resolve_channels_last("auto", "bf16-mixed") and not speed.resolve_channels_last("auto", "32-true")
    assert speed.resolve_channels_last(True, "32-true")


def test_config_switches_reach_the_optimiser(cfg):
    fused = build_module(cfg("loss=mse"))[0].configure_optimizers()["optimizer"]
    plain = build_module(cfg("loss=mse", "optimizer.fused=false"))[0].configure_optimizers()["optimizer"]
    assert fused.defaults["fused"] is True and not plain.defaults.get("fused")


@pytest.mark.slow
@pytest.mark.parametrize("loss", ["mse", "mix"])
def test_tuned_and_plain_reach_the_same_losses(cfg, loss):
    """Same seed, same batches: fused Adam on one thread vs foreach Adam on torch's default threads."""
    tuned = train_losses(cfg(f"loss={loss}"), threads=1)
    plain = train_losses(cfg(f"loss={loss}", "optimizer.fused=false"), threads=None)
    assert tuned[-1] < tuned[0]  # it trains
    assert tuned == pytest.approx(plain, rel=TUNED_RTOL)


@pytest.mark.slow
def test_bf16_autocast_matches_fp32_within_tolerance(cfg):
    c = cfg("loss=mse", "optimizer.fused=false")
    fp32 = train_losses(c)
    bf16 = train_losses(c, bf16=True)
    assert bf16 == pytest.approx(fp32, rel=BF16_RTOL)
    # and the forward itself: probabilities within 2 bf16 ulps-ish of fp32
    torch.manual_seed(0)
    model = build_module(c)[0].model.eval()
    x, _ = batches(1)[0]
    with torch.no_grad():
        p32 = torch.sigmoid(model(x))
        with torch.autocast("cpu", dtype=torch.bfloat16):
            p16 = torch.sigmoid(model(x).float())
    assert (p32 - p16).abs().max() < 0.03 and (p32 - p16).abs().mean() < 0.005
