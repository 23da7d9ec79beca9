"""SenseMapNet's ViT branch in channel-first form (sensemap_bench/models/vit_channels_first.py): the same
function as the token form, with its linear layers as 1×1 convolutions."""

from __future__ import annotations

import collections
import copy

import onnx
import pytest
import torch
from torch import nn

from sensemap_bench.models.export import export_onnx
from sensemap_bench.models.vit_channels_first import ChannelsLayerNorm, pointwise, to_channels_first_vit
from tests.helpers.models import one_hot_batch, randomise_bn

TOL = 1e-5


def test_layer_norm_and_linear_over_channels_match_the_token_forms():
    torch.manual_seed(0)
    norm, linear = nn.LayerNorm(6), nn.Linear(6, 5)
    with torch.no_grad():
        norm.weight.uniform_(0.5, 1.5)
        norm.bias.normal_()
    maps = torch.randn(2, 6, 3, 4)
    tokens = maps.flatten(2).transpose(1, 2)  # (B, N, D), as SenseMapNet flattens its token grid

    def as_maps(t, channels):
        return t.transpose(1, 2).reshape(2, channels, 3, 4)

    assert torch.allclose(ChannelsLayerNorm(norm)(maps), as_maps(norm(tokens), 6), atol=TOL)
    assert torch.allclose(pointwise(linear)(maps), as_maps(linear(tokens), 5), atol=TOL)


@pytest.mark.parametrize("name", ["sensemapnet", "sensemapnet_large"])
def test_sensemapnet_computes_the_same_channel_first(models, name):
    model = copy.deepcopy(models[name]).eval()
    randomise_bn(model)
    form, layers = to_channels_first_vit(model)
    assert layers == len(model.layers) and form.channels_first_vit and not model.channels_first_vit
    assert not any(isinstance(m, (nn.Linear, nn.LayerNorm)) for m in form.modules())
    x = one_hot_batch(2, 64, 64, seed=3)
    with torch.no_grad():
        assert torch.allclose(form(x), model(x), atol=TOL)
        for got, want in zip(form.transformer_parts(x), model.transformer_parts(x)):
            assert got.shape == want.shape and torch.allclose(got, want, atol=TOL)


def test_models_without_the_branch_are_left_as_they_are(models):
    model = copy.deepcopy(models["unet"]).eval()
    form, layers = to_channels_first_vit(model)
    assert layers == 0 and form is not model
    x = one_hot_batch(1, 32, 32)
    with torch.no_grad():
        assert torch.equal(form(x), model(x))


@pytest.mark.slow
def test_channel_first_export_has_no_linear_matmuls(models, tmp_path):
    form, layers = to_channels_first_vit(models["sensemapnet"])
    ops = collections.Counter(n.op_type for n in onnx.load(str(export_onnx(form, tmp_path / "c.onnx", 32))).graph.node)
    # the four linear layers of each transformer layer are 1x1 convs; only the two attention products stay MatMuls
    assert ops["MatMul"] == 2 * layers and ops["Gemm"] == 0
    assert ops["Conv"] == sum(isinstance(m, nn.Conv2d) for m in form.modules())
