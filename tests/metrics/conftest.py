"""Map pairs with known relations (identical, shifted, noised) and a fake torch hub for the metric tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from sensemap_bench.metrics import backbones
from tests.helpers.maps import floorplan


@pytest.fixture(scope="session")
def maps() -> dict[str, torch.Tensor]:
    """B×1×H×W float maps: ``gt``, ``shifted`` (rolled 3 px), ``noised`` (10 % of pixels flipped)."""
    rng = np.random.default_rng(0)
    gt = np.stack([floorplan(rng) for _ in range(8)])[:, None]
    shifted = np.roll(gt, 3, axis=-1)
    flip = rng.random(gt.shape) < 0.10
    noised = np.where(flip, 1 - gt, gt).astype(np.float32)
    return {k: torch.from_numpy(np.ascontiguousarray(v)) for k, v in
            {"gt": gt, "shifted": shifted, "noised": noised}.items()}  # fmt: skip


@pytest.fixture(scope="session")
def fake_hub(tmp_path_factory) -> Path:
    """A TORCH_HOME whose hub/checkpoints hold seeded (seed 123) random state dicts under the real names.

    The state dicts have the key layout of the real files: ``features.*`` for VGG16/AlexNet (their
    classifiers are never used, so they are left out to keep the files small), the full
    pytorch-fid Inception for FID.
    """
    home = tmp_path_factory.mktemp("torch_home")
    ckpt = home / "hub" / "checkpoints"
    ckpt.mkdir(parents=True)
    vgg = backbones.vgg16_features(False, seed=123)
    alex = backbones.alexnet_features(False, seed=123)
    inc = backbones.fid_inception_trunk(False, seed=123)
    torch.save({f"features.{k}": v for k, v in vgg.state_dict().items()}, ckpt / "vgg16-397923af.pth")
    torch.save({f"features.{k}": v for k, v in alex.state_dict().items()}, ckpt / "alexnet-owt-7be5be79.pth")
    torch.save(inc.state_dict(), ckpt / "pt_inception-2015-12-05-6726825d.pth")
    return home


@pytest.fixture
def no_download(monkeypatch):
    """Make every download entry point torchvision/lpips/pytorch-fid could use fail loudly."""

    def boom(*args, **kwargs):
        raise AssertionError(f"a download was attempted: {args[:1]}")

    import pytorch_fid.inception as pfi
    import torch.hub

    monkeypatch.setattr(torch.hub, "load_state_dict_from_url", boom)
    monkeypatch.setattr(torch.hub, "download_url_to_file", boom)
    monkeypatch.setattr(pfi, "load_state_dict_from_url", boom)


@pytest.fixture
def use_fake_hub(fake_hub, monkeypatch, no_download) -> Path:
    monkeypatch.setenv("TORCH_HOME", str(fake_hub))
    return fake_hub / "hub" / "checkpoints"


@pytest.fixture
def empty_hub(tmp_path, monkeypatch) -> Path:
    monkeypatch.setenv("TORCH_HOME", str(tmp_path))
    return tmp_path / "hub" / "checkpoints"
