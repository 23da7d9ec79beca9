from __future__ import annotations

import pytest
import torch
from omegaconf import OmegaConf

from sensemap_bench.models import build_model
from sensemap_bench.models.base import MapPredictor
from tests.helpers.models import MODEL_NAMES, PAPER_PARAMS_M, model_cfg, one_hot_batch


@pytest.mark.parametrize("name", MODEL_NAMES)
@pytest.mark.parametrize("size", [64, 128])
def test_output_shape_and_range(models, name, size):
    model = models[name].eval()
    x = one_hot_batch(2, size, size)
    with torch.no_grad():
        logits = model(x)
    assert logits.shape == (2, 1, size, size)
    assert logits.dtype == torch.float32 and torch.isfinite(logits).all()
    proba = model.predict_proba(x)
    assert proba.shape == (2, 1, size, size)
    assert (proba >= 0).all() and (proba <= 1).all()
    torch.testing.assert_close(proba, torch.sigmoid(logits))
    # Not a constant map: the prediction depends on where things are.
    assert logits.std() > 0


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_gradients_reach_every_parameter(models, name):
    model = models[name].train()
    model.zero_grad(set_to_none=True)
    # 32×32 (the largest multiple) keeps the big baselines' backward passes cheap.
    x = one_hot_batch(2, 32, 32, seed=1)
    target = torch.rand(2, 1, 32, 32, generator=torch.Generator().manual_seed(2))
    torch.nn.functional.binary_cross_entropy_with_logits(model(x), target).backward()
    missing = [n for n, p in model.named_parameters() if p.grad is None or not p.grad.abs().sum() > 0]
    assert not missing, f"{name}: no gradient for {missing}"
    model.zero_grad(set_to_none=True)
    model.eval()


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_param_count_at_640_within_3_percent_of_paper(name):
    with torch.device("meta"):  # shapes only: no weights, no activations
        model = build_model(model_cfg(name))
    count_m = model.count_parameters_at(640, 640) / 1e6
    paper = PAPER_PARAMS_M[name]
    assert abs(count_m - paper) / paper <= 0.03, f"{name}: {count_m:.2f} M vs paper {paper} M"


@pytest.mark.parametrize("name,multiple", [("sensemapnet", 32), ("sensemapnet_large", 32), ("unet", 16),
                                           ("lama_fourier", 8)])
def test_wrong_size_names_the_multiple(models, name, multiple):
    model = models[name]
    assert model.size_multiple == multiple
    bad = multiple * 2 + multiple // 2
    with pytest.raises(ValueError, match=f"multiples of {multiple}"):
        model(one_hot_batch(1, bad, multiple * 2))
    with pytest.raises(ValueError, match="B×3×H×W"):
        model(torch.zeros(1, 4, multiple * 2, multiple * 2))


def test_build_model_ignores_name_and_checks_type():
    cfg = model_cfg("unet")
    assert "name" in cfg
    torch.manual_seed(0)
    a = build_model(cfg)
    torch.manual_seed(0)
    b = build_model(OmegaConf.to_container(cfg))
    assert isinstance(a, MapPredictor)
    for (na, pa), (nb, pb) in zip(a.named_parameters(), b.named_parameters()):
        assert na == nb and torch.equal(pa, pb)  # same seed -> same weights
    with pytest.raises(TypeError, match="MapPredictor"):
        build_model({"_target_": "torch.nn.Identity", "name": "x"})
    with pytest.raises(ValueError, match="_target_"):
        build_model({"name": "x", "base": 4})
