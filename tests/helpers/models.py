"""Model configs for the tests: each configured model, small variants of each (same classes, fewer
channels, so CPU tests take seconds), batches to feed them, and the overrides of a quick CPU fit."""

from __future__ import annotations

from pathlib import Path

import torch
from omegaconf import OmegaConf

REPO = Path(__file__).resolve().parents[2]
CONF = REPO / "conf" / "model"
MODEL_NAMES = ("sensemapnet", "sensemapnet_large", "unet", "lama_fourier")
#: Table 5 of the paper, millions of parameters at 640×640.
PAPER_PARAMS_M = {"sensemapnet": 14.36, "sensemapnet_large": 39.35, "unet": 43.57, "lama_fourier": 27.04}

_SMALL_SENSEMAPNET = ["model.base=4", "model.embed_dim=24", "model.depth=4", "model.num_heads=2",
                      "model.mlp_dim=48", "model.img_size=32"]
#: Small versions of each model as Hydra overrides.
SMALL_MODELS: dict[str, list[str]] = {
    "unet": ["model.base=8", "model.depth=2", "model.encoder_convs=1", "model.decoder_convs=1"],
    "sensemapnet": _SMALL_SENSEMAPNET,
    "sensemapnet_large": _SMALL_SENSEMAPNET,
    "lama_fourier": ["model.ngf=8", "model.n_blocks=1", "model.max_features=64"],
}
#: LaMa's discriminator, small.
LAMA_SMALL = ["lama.discriminator.ndf=8", "lama.discriminator.n_layers=2"]
_NARROW_VIT = ["model.embed_dim=24", "model.num_heads=2", "model.mlp_dim=48"]
#: Each model with its configured levels, blocks and transformer depth but few channels: the same
#: graph as the configured model (size multiple, batch norms to fold, ops to export), built and run
#: in a fraction of the time. SenseMapNetLarge keeps its two deepest conv levels capped.
NARROW_MODELS: dict[str, list[str]] = {
    "unet": ["model.base=8"],
    "sensemapnet": ["model.base=4", *_NARROW_VIT],
    "sensemapnet_large": ["model.base=8", *_NARROW_VIT, "model.max_width=96"],
    "lama_fourier": ["model.ngf=8", "model.max_features=64"],
}


def model_cfg(name: str, overrides: list[str] = ()):
    """``conf/model/<name>.yaml`` as loaded, with ``model.key=value`` overrides (e.g. ``SMALL_MODELS``)."""
    import yaml

    cfg = OmegaConf.load(CONF / f"{name}.yaml")
    for item in overrides:
        key, value = item.split("=", 1)
        OmegaConf.update(cfg, key.removeprefix("model."), yaml.safe_load(value))
    return cfg


def small_conf(dest: Path) -> Path:
    """A copy of ``conf/`` whose model configs are the small variants (same classes, fewer channels).

    Passed as ``-cp`` (the primary config path), so ``model=unet,sensemapnet`` keeps its choice names
    and every other group is the real one.
    """
    import shutil

    shutil.copytree(REPO / "conf", dest)
    for name, overrides in SMALL_MODELS.items():
        OmegaConf.save(model_cfg(name, overrides), dest / "model" / f"{name}.yaml")
    return dest


def base_overrides(
    root: Path, dataset: Path, epochs: int = 2, experiment: str = "sensemap-bench"
) -> list[str]:
    """Hydra overrides for a quick CPU training into a temporary project root."""
    return [
        f"tracking.uri=sqlite:///{root}/mlflow.db",
        f"tracking.experiment={experiment}",
        f"++dataset.root={dataset}",
        "++pretrained=false",
        f"trainer.max_epochs={epochs}",
        "datamodule.batch_size=4",
        "evaluation.test.latency_reps=2",
        "callbacks.tracking.grid_samples=2",
    ]


def one_hot_batch(b: int, h: int, w: int, seed: int = 0) -> torch.Tensor:
    """B×3×H×W one-hot observation maps (free / unknown / obstacle), seeded."""
    g = torch.Generator().manual_seed(seed)
    labels = torch.randint(0, 3, (b, h, w), generator=g)
    return torch.nn.functional.one_hot(labels, 3).permute(0, 3, 1, 2).float()


def randomise_bn(model: torch.nn.Module, seed: int = 0) -> None:
    """Non-trivial BN running statistics and affine terms, so eval-mode checks exercise them."""
    g = torch.Generator().manual_seed(seed)
    for m in model.modules():
        if isinstance(m, torch.nn.modules.batchnorm._BatchNorm):
            m.running_mean.copy_(torch.randn(m.running_mean.shape, generator=g) * 0.1)
            m.running_var.copy_(torch.rand(m.running_var.shape, generator=g) + 0.5)
            m.weight.data.copy_(torch.rand(m.weight.shape, generator=g) + 0.5)
            m.bias.data.copy_(torch.randn(m.bias.shape, generator=g) * 0.1)
