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


# -- a checkpoint of a real fit (the train task's module and Trainer), through the explorer's config ----


@pytest.fixture(scope="module")
def fitted(tmp_path_factory, compose):
    """(config, best.ckpt, module) of a real one-epoch ``trainer.fit`` of a small SenseMapNet on 32-px crops."""
    import os

    from sensemap_bench.tasks.train import build_datamodule, build_module, build_trainer, check_split_sizes
    from sensemap_bench.tracking.run import SecondaryRankRun
    from tests.helpers.data import make_tiny_dataset
    from tests.helpers.models import SMALL_MODELS

    root = tmp_path_factory.mktemp("fit")
    data = make_tiny_dataset(root / "ds", n_train=8, n_test=2, size=32)
    old = os.environ.get("SENSEMAP_ROOT")
    os.environ["SENSEMAP_ROOT"] = str(root)
    try:
        cfg = compose("model=sensemapnet", "loss=mse", *SMALL_MODELS["sensemapnet"], f"++dataset.root={data}",
                      "pretrained=false", "trainer.max_epochs=1", "datamodule.batch_size=4",
                      "callbacks.tracking.grid_samples=0", "explorer=sensemap")
    finally:
        os.environ.pop("SENSEMAP_ROOT") if old is None else os.environ.__setitem__("SENSEMAP_ROOT", old)
    datamodule = build_datamodule(cfg)
    check_split_sizes(datamodule, cfg)
    module, _ = build_module(cfg, "supervised", input_px=datamodule.image_size, loss="mse")
    trainer = build_trainer(cfg, SecondaryRankRun(None, "", "", ""), root / "ck", "supervised")
    trainer.fit(module, datamodule=datamodule)
    return cfg, root / "ck" / "best.ckpt", module


@pytest.mark.slow
def test_checkpoint_of_a_real_fit_describes_itself_and_loads_through_the_explorer(fitted, tmp_path):
    from omegaconf import OmegaConf

    from sensemap_bench.explore.predictor_choice import resolve_predictor_source
    from sensemap_bench.tasks.explore import WorldSettings, build_explorer
    from sensemap_bench.train.checkpoints import export_weights

    cfg, best, module = fitted
    hp = torch.load(best, map_location="cpu", weights_only=False)["hyper_parameters"]
    assert hp["input_px"] == 32 and hp["loss"] == "mse"
    assert hp["model_cfg"]["_target_"] == "sensemap_bench.models.sensemapnet.SenseMapNet"
    assert hp["model_cfg"]["base"] == 4 and hp["model_cfg"]["embed_dim"] == 24
    slim = export_weights(best, tmp_path / "published.ckpt")  # what the run publishes to MLflow
    x = np.zeros((3, 32, 32), np.float32)
    x[1] = 1.0
    x[:, 10:22, 10:22] = 0.0
    x[0, 10:22, 10:22] = 1.0  # a seen free square in the unknown
    x[2, 10:22, 21], x[0, 10:22, 21] = 1.0, 0.0  # with a wall
    module.model.eval()
    with torch.no_grad():
        want = torch.sigmoid(module.model(torch.from_numpy(x)[None]))[0, 0].numpy()
    for path in (best, slim):
        explorer = OmegaConf.merge(cfg.explorer, {"predictor": {"checkpoint": str(path), "loss": "mse"}})
        choice = resolve_predictor_source(explorer, "unused://", scale="custom", input_px=32)
        assert choice.source == {"checkpoint": str(path)}
        assert (choice.tags["predictor_loss"], choice.tags["predictor_input_px"]) == ("mse", "32")
        pred = load_predictor(**choice.source)
        assert pred.input_px == 32
        np.testing.assert_allclose(pred(x), want, atol=1e-4)
        sensemap = build_explorer(explorer, WorldSettings(0.05, 2.0, crop_half_px=16), predictor=pred)
        assert sensemap.predictor is pred and sensemap.crop_px == 32


def test_a_checkpoint_of_another_input_size_or_loss_is_refused_by_name(fitted):
    from omegaconf import OmegaConf

    from sensemap_bench.explore.predictor_choice import resolve_predictor_source

    cfg, best, _ = fitted
    explorer = OmegaConf.merge(cfg.explorer, {"predictor": {"checkpoint": str(best), "loss": "mse"}})
    with pytest.raises(ValueError, match=rf"checkpoint={best} .*input_px 32, expected 64"):
        resolve_predictor_source(explorer, "unused://", scale="paper", input_px=64)
    explorer.predictor.loss = "mix"  # the default: Table 6's models are the hybrid-loss ones
    with pytest.raises(ValueError, match=r"loss mse, expected mix"):
        resolve_predictor_source(explorer, "unused://", scale="custom", input_px=32)
