import numpy as np
import pytest
import torch
from torch import nn

from sensemap_bench.explore.predictor import ModelPredictor, load_predictor
from sensemap_bench.models.base import MapPredictor


class Tiny(MapPredictor):
    """logit = 4·(obstacle − free) channel difference through a 1×1 conv (known answer)."""

    def __init__(self, img_size: int = 16):
        super().__init__()
        self.conv = nn.Conv2d(3, 1, 1)
        self.img_size = img_size

    def forward(self, x):
        return self.conv(x)


def tiny_state():
    m = Tiny()
    with torch.no_grad():
        m.conv.weight[:] = torch.tensor([-4.0, 0.0, 4.0]).reshape(1, 3, 1, 1)
        m.conv.bias.zero_()
    return {f"model.{k}": v for k, v in m.state_dict().items()}


CFG = {"name": "tiny", "_target_": "tests.explore.test_predictor.Tiny", "img_size": 16}


def test_load_from_checkpoint_resizes_and_predicts(tmp_path):
    path = tmp_path / "best.ckpt"
    torch.save({"state_dict": tiny_state(), "hyper_parameters": {"model_cfg": CFG}}, path)
    pred = load_predictor(checkpoint=path)
    assert isinstance(pred, ModelPredictor) and pred.input_px == 16
    x = np.zeros((3, 32, 32), np.float32)
    x[0, :, :16] = 1  # free on the left
    x[2, :, 16:] = 1  # obstacle on the right
    p = pred(x)
    assert p.shape == (32, 32) and p.dtype == np.float32
    assert (p[:, :14] < 0.05).all() and (p[:, 18:] > 0.95).all()


def test_load_errors_name_the_problem(tmp_path):
    with pytest.raises(ValueError, match="exactly one"):
        load_predictor()
    with pytest.raises(FileNotFoundError, match="does not exist"):
        load_predictor(checkpoint=tmp_path / "nope.ckpt")
    torch.save({"weights": {}}, tmp_path / "bad.ckpt")
    with pytest.raises(ValueError, match="not a Lightning checkpoint"):
        load_predictor(checkpoint=tmp_path / "bad.ckpt")
    torch.save({"state_dict": tiny_state(), "hyper_parameters": {}}, tmp_path / "nocfg.ckpt")
    with pytest.raises(ValueError, match="no model config"):
        load_predictor(checkpoint=tmp_path / "nocfg.ckpt")
    assert load_predictor(checkpoint=tmp_path / "nocfg.ckpt", model_cfg=CFG).input_px == 16


class Wider(Tiny):
    def __init__(self, img_size: int = 16):
        super().__init__(img_size)
        self.conv = nn.Conv2d(3, 2, 1)


class Other(MapPredictor):
    def __init__(self, img_size: int = 16):
        super().__init__()
        self.head = nn.Conv2d(3, 1, 3, padding=1)
        self.img_size = img_size

    def forward(self, x):
        return self.head(x)


@pytest.mark.parametrize("target, needle", [
    ("tests.explore.test_predictor.Wider", r"does not fit model 'other'.*size mismatch for conv\.weight"),
    ("tests.explore.test_predictor.Other", r"does not fit model 'other': missing \['head\.weight'.*unexpected \['conv"),
])
def test_checkpoint_of_another_model_is_named(tmp_path, target, needle):
    path = tmp_path / "best.ckpt"
    torch.save({"state_dict": tiny_state(), "hyper_parameters": {"model_cfg": CFG}}, path)
    with pytest.raises(ValueError, match=needle):
        load_predictor(checkpoint=path, model_cfg={"name": "other", "_target_": target, "img_size": 16})
