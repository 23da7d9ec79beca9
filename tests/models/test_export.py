from __future__ import annotations

import pytest
import torch

from sensemap_bench.models import build_model
from sensemap_bench.models.export import onnx_parity
from tests.helpers.models import MODEL_NAMES, SMALL_MODELS, model_cfg, one_hot_batch, randomise_bn

#: bf16 autocast vs fp32 (see benchmarks/models.py): relative RMS logit error and correlation.
BF16_REL_RMS = 0.10
BF16_MIN_CORR = 0.99


# One model per class, each its small variant: export time follows the size of the graph (levels,
# blocks, transformer layers), not the widths. SenseMapNetLarge is the same class and graph as
# SenseMapNet. benchmarks/models.py checks parity of all four configured models
# (``onnx_max_abs_diff_64.<model>``).
ONNX_CASES = ["sensemapnet", "unet", "lama_fourier"]


@pytest.mark.slow
@pytest.mark.parametrize("name", ONNX_CASES)
def test_onnx_matches_pytorch(name, tmp_path):
    import onnx

    torch.manual_seed(0)
    model = build_model(model_cfg(name, SMALL_MODELS[name]))
    randomise_bn(model, seed=1)
    path = tmp_path / "sub" / f"{name}.onnx"
    # Non-square, so SenseMapNet also exercises position-embedding interpolation in the graph.
    assert onnx_parity(model, (64, 96), keep=path) <= 1e-4
    assert path.stat().st_size > 4 * model.count_parameters()  # the fp32 weights are in the file
    graph = onnx.load(str(path))
    onnx.checker.check_model(graph)
    dims = [d.dim_value for d in graph.graph.input[0].type.tensor_type.shape.dim]
    assert dims == [1, 3, 64, 96]


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_bf16_autocast_agrees_with_fp32(name):
    """The configured widths: bf16's rounding error depends on how many terms each channel sums."""
    torch.manual_seed(0)
    model = build_model(model_cfg(name)).eval()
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
