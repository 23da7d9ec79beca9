"""Resuming a fit from ``last.ckpt`` at the Lightning level, for both protocols (no MLflow, in-process)."""

from __future__ import annotations

import lightning as L
import pytest
import torch
from torch.utils.data import DataLoader

from sensemap_bench.data.datamodule import SenseMapDataset
from sensemap_bench.tasks.train import build_module
from sensemap_bench.train import checkpoints as ck
from tests.helpers.data import make_tiny_dataset
from tests.helpers.models import LAMA_SMALL, SMALL_MODELS

# fits, kills and resumes real models: end to end (make test, CI), not the fast tier
pytestmark = pytest.mark.slow


@pytest.fixture
def one_thread():
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="module")
def loader(tmp_path_factory):
    root = make_tiny_dataset(tmp_path_factory.mktemp("tiny"), n_train=8, n_test=2)
    return DataLoader(SenseMapDataset(root, "train"), batch_size=4)


def fit(compose, model: str, epochs: int, directory, loader, monkeypatch, resume=None):
    monkeypatch.setenv("SENSEMAP_ROOT", str(directory))
    extra = LAMA_SMALL if model == "lama_fourier" else []
    cfg = compose(f"model={model}", "pretrained=false", f"trainer.max_epochs={epochs}", *SMALL_MODELS[model], *extra)
    L.seed_everything(0, verbose=False)
    module, _ = build_module(cfg)
    module._val_metrics = None
    trainer = L.Trainer(
        max_epochs=epochs, logger=False, enable_progress_bar=False, enable_model_summary=False,
        callbacks=[ck.RunCheckpoint(directory, monitor="val/loss")], plugins=[ck.AtomicCheckpointIO()],
        limit_val_batches=1, num_sanity_val_steps=0,
    )  # fmt: skip
    trainer.fit(module, loader, loader, ckpt_path=resume)
    return trainer, module


@pytest.mark.parametrize("model", ["unet", "lama_fourier"])
def test_fit_resumed_from_last_checkpoint_continues_its_epochs_and_state(
    compose, model, loader, tmp_path, monkeypatch, one_thread
):
    fit(compose, model, 2, tmp_path, loader, monkeypatch)
    first = ck.read_checkpoint(tmp_path / ck.LAST)
    assert first["epoch"] == 1
    n_opt = len(first["optimizer_states"])
    assert n_opt == (2 if model == "lama_fourier" else 1)

    trainer, _ = fit(compose, model, 3, tmp_path, loader, monkeypatch, resume=str(tmp_path / ck.LAST))
    second = ck.read_checkpoint(tmp_path / ck.LAST)
    assert second["epoch"] == 2 and trainer.current_epoch == 3
    # one more epoch of steps, not a restart: global_step counts on (LaMa steps twice per batch)
    per_epoch = first["global_step"] // 2
    assert second["global_step"] == first["global_step"] + per_epoch
    assert second["callbacks"]["RunCheckpoint[val/loss]"]["best_epoch"] is not None
    if model == "lama_fourier":
        assert any(k.startswith("discriminator.") for k in second["state_dict"])
        assert not any(k.startswith("perceptual.") for k in second["state_dict"]), "frozen net not stored"
