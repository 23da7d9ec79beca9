from __future__ import annotations

import onnx
import pytest
import torch
from omegaconf import OmegaConf

from sensemap_bench.models import build_model
from sensemap_bench.models.export import export_onnx, onnx_parity
from tests.helpers.models import MODEL_NAMES, model_cfg, one_hot_batch, randomise_bn

#: bf16 autocast vs fp32 (see benchmarks/models.py): relative RMS logit error and correlation.
BF16_REL_RMS = 0.10
BF16_MIN_CORR = 0.99


# One configured model per class; LaMa with 2 of its 9 identical blocks and SenseMapNetLarge (the
# same class and graph as SenseMapNet) keep the exports fast. benchmarks/models.py checks parity of
# all four configured models (``onnx_max_abs_diff_64.<model>``).
ONNX_CASES = [("sensemapnet", {}), ("unet", {}), ("lama_fourier", {"n_blocks": 2})]


@pytest.mark.parametrize("name,overrides", ONNX_CASES, ids=[c[0] for c in ONNX_CASES])
def test_onnx_matches_pytorch(models, name, overrides, tmp_path):
    if overrides:
        torch.manual_seed(0)
        model = build_model(OmegaConf.merge(model_cfg(name), overrides))
    else:
        model = models[name]
    randomise_bn(model, seed=1)
    path = tmp_path / "sub" / f"{name}.onnx"
    # Non-square, so SenseMapNet also exercises position-embedding interpolation in the graph.
    assert onnx_parity(model, (64, 96), keep=path) <= 1e-4
    graph = onnx.load(str(path))
    onnx.checker.check_model(graph)
    dims = [d.dim_value for d in graph.graph.input[0].type.tensor_type.shape.dim]
    assert dims == [1, 3, 64, 96]


def test_export_onnx_returns_the_path(models, tmp_path):
    model = models["unet"]
    path = export_onnx(model, tmp_path / "a" / "u.onnx", 32)
    assert path.is_file() and path.stat().st_size > 4 * model.count_parameters()


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_bf16_autocast_agrees_with_fp32(models, name):
    model = models[name].eval()
    randomise_bn(model, seed=2)
    x = one_hot_batch(1, 64, 64, seed=4)
    with torch.inference_mode():
        ref = model(x)
        with torch.autocast("cpu", dtype=torch.bfloat16):
            low = model(x).float()
    centred = ref - ref.mean()
    rel_rms = ((low - ref).norm() / centred.norm()).item()
    corr = torch.corrcoef(torch.stack([ref.flatten(), low.flatten()]))[0, 1].item()
    assert rel_rms <= BF16_REL_RMS and corr >= BF16_MIN_CORR, (rel_rms, corr)
