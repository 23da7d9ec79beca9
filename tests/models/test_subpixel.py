"""The sub-pixel form of 2×2 stride-2 transposed convolutions (sensemap_bench/models/subpixel.py): the
same function as the model it comes from, in a graph without transposed convolutions."""

from __future__ import annotations

import collections
import copy

import onnx
import pytest
import torch
from torch import nn

from sensemap_bench.models.export import export_onnx
from sensemap_bench.models.subpixel import SubpixelUp, convertible, to_subpixel, transposed_conv_loads
from tests.helpers.models import one_hot_batch, randomise_bn

TOL = 1e-5  # float rounding only: the two forms sum the same products in another order


@pytest.mark.parametrize("bias, relu", [(False, True), (True, False)])
def test_subpixel_up_is_the_transposed_conv(bias, relu):
    torch.manual_seed(0)
    deconv = nn.ConvTranspose2d(6, 5, 2, stride=2, bias=bias)
    x = torch.randn(2, 6, 7, 9)
    want = deconv(x)
    want = torch.relu(want) if relu else want
    got = SubpixelUp(deconv, relu=relu)(x)
    assert got.shape == (2, 5, 14, 18)
    assert torch.allclose(got, want, atol=TOL)


@pytest.mark.parametrize("layer", [nn.ConvTranspose2d(4, 4, 3, stride=2, padding=1, output_padding=1),
                                   nn.ConvTranspose2d(4, 4, 2, stride=2, groups=2),
                                   nn.ConvTranspose2d(4, 4, 2, stride=1), nn.Conv2d(4, 4, 2, stride=2)])
def test_layers_it_cannot_reproduce_are_refused(layer):
    assert not convertible(layer)
    if isinstance(layer, nn.ConvTranspose2d):
        with pytest.raises(ValueError, match="not a 2×2 stride-2 transposed conv"):
            SubpixelUp(layer, relu=False)


@pytest.mark.parametrize("name", ["sensemapnet", "unet"])
def test_models_compute_the_same_in_subpixel_form(models, name):
    model = copy.deepcopy(models[name]).eval()
    randomise_bn(model)  # batch norms with real statistics to fold
    n_deconv = sum(isinstance(m, nn.ConvTranspose2d) for m in model.modules())
    before = {k: v.clone() for k, v in model.state_dict().items()}
    form, converted = to_subpixel(model)
    assert converted == n_deconv > 0
    assert not any(isinstance(m, (nn.ConvTranspose2d, nn.BatchNorm2d)) for m in form.modules())
    # inside SenseMapNet's Sequentials the ReLU after each up-conv moved into it; UNet's have none after
    relus = [m.relu for m in form.modules() if isinstance(m, SubpixelUp)]
    assert all(relus) if name == "sensemapnet" else not any(relus)
    x = one_hot_batch(2, 64, 64)
    with torch.no_grad():
        assert torch.allclose(form(x), model(x), atol=TOL)
    assert all(torch.equal(before[k], v) for k, v in model.state_dict().items())  # original untouched


def test_lama_fourier_keeps_its_padded_transposed_convs(models):
    model = copy.deepcopy(models["lama_fourier"]).eval()
    form, converted = to_subpixel(model)
    assert converted == 0
    x = one_hot_batch(1, 64, 64)
    with torch.no_grad():
        assert torch.allclose(form(x), model(x), atol=TOL)


@pytest.mark.slow
def test_subpixel_export_has_depth_to_space_and_no_transposed_convs(models, tmp_path):
    form, _ = to_subpixel(models["sensemapnet"])
    ops = collections.Counter(n.op_type for n in onnx.load(str(export_onnx(form, tmp_path / "m.onnx", 32))).graph.node)
    assert ops["ConvTranspose"] == 0 and ops["Conv"] > 0
    import openvino as ov

    # OpenVINO folds the view/permute/reshape of each shuffle into one DepthToSpace in DCR order
    model = ov.Core().compile_model(str(tmp_path / "m.onnx"), "CPU").get_runtime_model()
    kinds = collections.Counter(op.get_rt_info()["layerType"].astype(str) for op in model.get_ordered_ops())
    assert kinds["DepthToSpace"] == sum(isinstance(m, nn.ConvTranspose2d) for m in models["sensemapnet"].modules())


def test_loads_are_found_without_running_the_model(models):
    model = models["sensemapnet"]  # widths 4..64, four transformer parts: 11 up-convs
    loads = transposed_conv_loads(model, (64, 64))
    ups = [m for m in model.modules() if isinstance(m, nn.ConvTranspose2d)]
    assert len(loads) == len(ups)
    # the decoder's last up-conv: C_in = 2·base channels into the full 64×64 map
    assert (2 * 4) ** 2 * 64 * 64 in loads
    assert transposed_conv_loads(model, (128, 128)) == [4 * v for v in loads]  # 4× the pixels
