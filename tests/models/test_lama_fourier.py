from __future__ import annotations

import pytest
import torch

from baselines.lama_fourier import FFCResBlock, FourierUnit, LamaFourier, PatchDiscriminator
from tests.helpers.models import one_hot_batch


def test_ffc_resnet_075_structure(configured):
    model: LamaFourier = configured["lama_fourier"]
    assert len(model.blocks) == 9 and len(model.downs) == 3
    ffc = model.blocks[0].conv1
    assert (ffc.in_g, ffc.out_g) == (384, 384)  # 75 % of 512 channels global
    assert ffc.l2l.in_channels == 128 and ffc.g2g is not None
    assert model.stem_conv.l2l.kernel_size == (7, 7)
    assert model.count_parameters() == 27_039_425


def test_fourier_unit_has_an_image_wide_receptive_field():
    torch.manual_seed(0)
    fu = FourierUnit(4).eval()
    x = torch.rand(1, 4, 16, 16)
    y = x.clone()
    y[..., 0, 0] += 1.0  # poke one corner
    with torch.no_grad():
        d = (fu(x) - fu(y)).abs()
    assert d[..., 15, 15].max() > 1e-4  # the opposite corner feels it
    # A 3×3 conv block would not: sanity-check the contrast with the local path.
    conv = torch.nn.Conv2d(4, 4, 3, padding=1)
    with torch.no_grad():
        assert torch.equal(conv(x)[..., 15, 15], conv(y)[..., 15, 15])


def test_res_block_keeps_the_split():
    block = FFCResBlock(64, 0.75)
    x_l, x_g = torch.rand(2, 16, 8, 8), torch.rand(2, 48, 8, 8)
    y_l, y_g = block((x_l, x_g))
    assert y_l.shape == x_l.shape and y_g.shape == x_g.shape


@pytest.mark.parametrize("in_channels", [1, 4])
def test_patch_discriminator_logits_and_features(in_channels):
    torch.manual_seed(0)
    disc = PatchDiscriminator(in_channels=in_channels)
    x = torch.rand(2, in_channels, 64, 64, requires_grad=True)
    logits, feats = disc(x)
    assert logits.ndim == 4 and logits.shape[:2] == (2, 1) and logits.shape[-1] > 1  # a map of patches
    assert [f.shape[1] for f in feats] == [64, 128, 256, 512, 512]
    (logits.mean() + sum(f.mean() for f in feats)).backward()
    assert x.grad is not None and x.grad.abs().sum() > 0
    assert all(p.grad is not None for p in disc.parameters())
    with pytest.raises(ValueError, match=f"B×{in_channels}×H×W"):
        disc(torch.rand(1, in_channels + 1, 64, 64))


def test_lama_bf16_autocast_runs(models):
    model = models["lama_fourier"].eval()
    with torch.inference_mode(), torch.autocast("cpu", dtype=torch.bfloat16):
        out = model(one_hot_batch(1, 64, 64))
    assert out.shape == (1, 1, 64, 64) and torch.isfinite(out.float()).all()
