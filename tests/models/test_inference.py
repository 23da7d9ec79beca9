from __future__ import annotations

import pytest
import torch

from sensemap_bench.models.inference import ConvReLU, fold_batchnorm, prepare_for_inference
from tests.helpers.models import MODEL_NAMES, one_hot_batch, randomise_bn


def _bn_count(model: torch.nn.Module) -> int:
    return sum(isinstance(m, torch.nn.BatchNorm2d) for m in model.modules())


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_folding_batchnorm_keeps_the_outputs(models, name):
    model = models[name].eval()
    randomise_bn(model, seed=5)
    x = one_hot_batch(1, 64, 64, seed=6)
    n_bn = _bn_count(model)
    weights = {k: v.clone() for k, v in model.state_dict().items()}
    with torch.no_grad():
        ref = model(x)
    folded = fold_batchnorm(model)
    assert _bn_count(folded) < n_bn  # something was folded ...
    # ... into a copy: the original keeps its batch norms and every weight
    assert _bn_count(model) == n_bn
    assert all(torch.equal(weights[k], v) for k, v in model.state_dict().items())
    with torch.no_grad():
        torch.testing.assert_close(folded(x), ref, rtol=1e-4, atol=1e-4)  # ... exactly
        prepared = prepare_for_inference(model)
        torch.testing.assert_close(prepared(x.contiguous(memory_format=torch.channels_last)), ref,
                                   rtol=1e-4, atol=1e-4)
    assert not folded.training


def test_every_model_folds_every_batchnorm(models):
    """The same inference preparation for all: LaMa's FFC batch norms (after a sum of paths, outside
    any Sequential) fold too, through FFCBNAct/FourierUnit.fold_batchnorm_."""
    for name in MODEL_NAMES:
        assert _bn_count(fold_batchnorm(models[name])) == 0, name


def test_lama_fold_keeps_outputs_with_trained_like_batchnorm(models):
    """Folding a BN into a sum of convs (FFC local and global parts) is exact, also with random
    running statistics; the fused Fourier-unit conv + ReLU matches in fp32 and bf16."""
    model = models["lama_fourier"].eval()
    randomise_bn(model, seed=11)
    prepared = prepare_for_inference(model)
    assert sum(isinstance(m, ConvReLU) for m in prepared.modules()) >= 18  # 9 blocks × 2 Fourier units
    x = one_hot_batch(1, 64, 64, seed=12)
    with torch.inference_mode():
        ref = model(x)
        torch.testing.assert_close(prepared(x.contiguous(memory_format=torch.channels_last)), ref,
                                   rtol=1e-4, atol=1e-4)
        with torch.autocast("cpu", dtype=torch.bfloat16):
            low = prepared(x.contiguous(memory_format=torch.channels_last)).float()
    assert float((low - ref).norm() / (ref - ref.mean()).norm()) < 0.1


def test_fused_conv_relu_matches_plain_ops_and_falls_back_for_autograd(models):
    model = models["sensemapnet"].eval()
    randomise_bn(model, seed=7)
    # the same memory format as the fused model: where oneDNN has no bf16 (plain AVX2) ConvReLU runs these ops
    plain = fold_batchnorm(model).to(memory_format=torch.channels_last)
    fused = prepare_for_inference(model)
    assert sum(isinstance(m, ConvReLU) for m in fused.modules()) > 20
    x = one_hot_batch(1, 64, 64, seed=8).contiguous(memory_format=torch.channels_last)
    with torch.inference_mode():
        torch.testing.assert_close(fused(x), plain(x), rtol=1e-4, atol=1e-4)
        with torch.autocast("cpu", dtype=torch.bfloat16):
            low_fused, low_plain = fused(x), plain(x)
    assert low_fused.dtype == low_plain.dtype == torch.bfloat16
    torch.testing.assert_close(low_fused.float(), low_plain.float(), rtol=0.02, atol=0.02)
    # With autograd on, the fused module runs the plain ops, so gradients still flow.
    conv_relu = next(m for m in fused.modules() if isinstance(m, ConvReLU))
    conv_relu.requires_grad_(True)
    y = conv_relu(torch.rand(1, conv_relu.conv.in_channels, 8, 8))
    y.sum().backward()
    assert conv_relu.conv.weight.grad is not None
    # Cached low-precision weights follow parameter updates.
    with torch.no_grad():
        z = torch.rand(1, conv_relu.conv.in_channels, 8, 8)
        before = conv_relu(z)
        conv_relu.conv.weight.mul_(2.0)
        torch.testing.assert_close(conv_relu(z), torch.relu(conv_relu.conv(z)))
        assert not torch.equal(before, conv_relu(z))
