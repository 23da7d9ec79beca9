"""Each model, through the real module and config path, overfits four maps: the loss falls well below its start."""

from __future__ import annotations

import lightning as L
import pytest
import torch
from torch.utils.data import DataLoader

from sensemap_bench.data.datamodule import SenseMapDataset
from sensemap_bench.tasks.train import build_module
from tests.helpers.data import make_tiny_dataset
from tests.helpers.models import LAMA_SMALL, SMALL_MODELS

# trains real models to a measured loss drop: end to end (make test, CI), not the fast tier
pytestmark = pytest.mark.slow

#: (model, loss, extra overrides, epochs, metric that must fall, required final/initial ratio)
#: 10 steps per epoch (4 maps repeated 10 times, batch 4). LaMa keeps its own learning rates.
CASES = [
    ("unet", "mse", ["optimizer.lr=1e-2"], 5, "train/loss", 0.3),
    ("sensemapnet", "mse", ["optimizer.lr=1e-2"], 5, "train/loss", 0.3),
    ("sensemapnet_large", "mse", ["optimizer.lr=1e-2"], 5, "train/loss", 0.3),
    ("lama_fourier", "mse", LAMA_SMALL, 5, "train/recon", 0.3),
]


@pytest.fixture(scope="module")
def four_maps(tmp_path_factory):
    root = make_tiny_dataset(tmp_path_factory.mktemp("tiny"), n_train=4, n_test=2)
    return SenseMapDataset(root, "train", names=[f"train{i:04d}.png" for i in range(4)] * 10)


@pytest.fixture
def one_thread():
    """Tiny convs run faster single-threaded on 2 shared cores."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


class History(L.Callback):
    def __init__(self):
        self.epochs = []

    def on_train_epoch_end(self, trainer, pl_module):
        self.epochs.append({k: float(v) for k, v in trainer.callback_metrics.items()})


@pytest.mark.parametrize("model,loss,extra,epochs,metric,ratio", CASES, ids=[c[0] for c in CASES])
def test_tiny_set_overfit(
    model, loss, extra, epochs, metric, ratio, four_maps, one_thread, monkeypatch, tmp_path, compose
):
    monkeypatch.setenv("SENSEMAP_ROOT", str(tmp_path))
    overrides = [
        f"model={model}",
        f"loss={loss}",
        "++pretrained=false",
        "optimizer.switch_fraction=1.0",
    ]
    cfg = compose(*overrides, *SMALL_MODELS[model], *extra)
    L.seed_everything(0, verbose=False)
    module, tags = build_module(cfg)
    assert tags["protocol"] == ("lama" if model == "lama_fourier" else "supervised")
    history = History()
    trainer = L.Trainer(
        max_epochs=epochs,
        logger=False,
        enable_checkpointing=False,
        enable_progress_bar=False,
        enable_model_summary=False,
        callbacks=[history],
        limit_val_batches=0,
    )
    loader = DataLoader(four_maps, batch_size=4)
    trainer.fit(module, loader, loader)  # validation off (limit_val_batches=0), not missing
    first, last = history.epochs[0][metric], history.epochs[-1][metric]
    assert last < ratio * first, f"{model}: {metric} {first:.4f} -> {last:.4f}"
    if model == "lama_fourier":
        assert "train/loss_d" in history.epochs[-1] and "train/adversarial" in history.epochs[-1]
