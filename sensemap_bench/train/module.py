"""Lightning module for the supervised models (``loss=mse`` / ``loss=mix``): SenseMapNet, UNet, ...

Batches are ``(input B×3×H×W one-hot (free, unknown, obstacle), target B×1×H×W ground truth in {0,1})``.
The *unobserved* mask, where prediction matters, is the input's unknown channel.

Frozen networks inside the loss (VGG16 of ``MixLoss``) are rebuilt from the config, not stored: they
are dropped from checkpoints (saves ~59 MB per file) and their absence is tolerated on loading, while
every key of the model itself must still be present.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import lightning as L
import torch
from torch import nn

#: LightningModule attribute names whose entries are rebuilt, never checkpointed.
FROZEN_PREFIXES = ("criterion.", "perceptual.")


def split_batch(batch: Any) -> tuple[torch.Tensor, torch.Tensor]:
    """``(input, target)`` from a dataset batch (a mapping with input/target keys or a 2+-tuple)."""
    if isinstance(batch, Mapping):
        for xk, yk in (("input", "target"), ("obs", "gt"), ("x", "y")):
            if xk in batch and yk in batch:
                x, y = batch[xk], batch[yk]
                break
        else:
            raise KeyError(f"batch mapping needs 'input' and 'target' keys, got {sorted(batch)}")
    elif isinstance(batch, (tuple, list)) and len(batch) >= 2:
        x, y = batch[0], batch[1]
    else:
        raise TypeError(f"batch must be a mapping or an (input, target) tuple, got {type(batch).__name__}")
    if y.ndim == 3:
        y = y.unsqueeze(1)
    return x, y.float()


def unknown_mask(x: torch.Tensor) -> torch.Tensor:
    """B×1×H×W float mask of the unobserved pixels (the unknown channel of the one-hot input)."""
    return (x[:, 1:2] > 0.5).float()


class _Hidden:
    """Holds an object (a metric with its own networks) without registering it as a submodule."""

    def __init__(self, obj: Any) -> None:
        self.obj = obj


class MapPredictionModule(L.LightningModule):
    """Train a ``MapPredictor`` on logits with a criterion ``criterion(logits, target) -> scalar``.

    ``optimizer(parameters, max_epochs) -> (optimizer, epoch-wise scheduler)`` is the instantiated
    ``conf/optimizer`` partial. ``val_metrics`` is an accumulator (``MapMetrics``: ``reset()``,
    ``update(prob, target, input)``, ``compute() -> dict``) evaluated every validation epoch and logged
    as ``val/<name>``; it is a plain object, never part of the module's state.
    """

    def __init__(
        self,
        model: nn.Module,
        criterion: nn.Module | None,
        optimizer: Callable[..., tuple[torch.optim.Optimizer, Any]] | None,
        max_epochs: int,
        val_metrics: Any | None = None,
    ) -> None:
        super().__init__()
        self.model = model
        self.criterion = criterion
        self.optimizer_factory = optimizer
        self.max_epochs = int(max_epochs)
        self._val_metrics = _Hidden(val_metrics) if val_metrics is not None else None
        self.strict_loading = False  # frozen loss networks are absent from checkpoints (checked below)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Logits of the wrapped model for ``x``."""
        return self.model(x)

    # -- training ---------------------------------------------------------------------------------
    def training_step(self, batch, batch_idx):
        """Loss of one batch; each loss term is logged under ``train/``."""
        x, y = split_batch(batch)
        logits = self.model(x)
        terms = (
            self.criterion.terms(logits, y)
            if hasattr(self.criterion, "terms")
            else {"loss": self.criterion(logits, y)}
        )
        loss = terms["loss"]
        if not torch.isfinite(loss):
            raise FloatingPointError(
                f"training loss is {loss.item()} at epoch {self.current_epoch}, batch {batch_idx}"
            )
        self.log("train/loss", loss, on_step=False, on_epoch=True, prog_bar=True, batch_size=x.shape[0])
        parts = {f"train/{k}": v.detach() for k, v in terms.items() if k != "loss"}
        if parts:
            self.log_dict(parts, on_step=False, on_epoch=True, batch_size=x.shape[0])
        return loss

    def configure_optimizers(self):
        """The configured optimiser with its per-epoch schedule."""
        opt, sched = self.optimizer_factory(self.model.parameters(), self.max_epochs)
        return {"optimizer": opt, "lr_scheduler": {"scheduler": sched, "interval": "epoch"}}

    # -- evaluation -------------------------------------------------------------------------------
    def _eval_step(self, stage: str, batch) -> dict[str, torch.Tensor]:
        x, y = split_batch(batch)
        logits = self.model(x)
        loss = self.eval_loss(logits, y, x)
        prob = torch.sigmoid(logits.float())
        self.log(f"{stage}/loss", loss, on_step=False, on_epoch=True, batch_size=x.shape[0])
        if stage == "val" and self._val_metrics is not None and not self.trainer.sanity_checking:
            self._val_metrics.obj.update(prob.detach(), y, x)
        return {"input": x, "target": y, "prob": prob.detach()}

    def eval_loss(self, logits: torch.Tensor, target: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
        """The loss reported as ``val/loss`` / ``test/loss`` (the training objective here)."""
        return self.criterion(logits, target)

    def on_validation_epoch_start(self) -> None:
        """Reset the validation metrics on the module's device."""
        if self._val_metrics is not None:
            self._val_metrics.obj.to(self.device).reset()

    def validation_step(self, batch, batch_idx):
        """Loss and metrics of one validation batch."""
        return self._eval_step("val", batch)

    def on_validation_epoch_end(self) -> None:
        """Log the epoch's validation metrics (not during the sanity check)."""
        if self._val_metrics is None or self.trainer.sanity_checking:
            return
        for name, value in self._val_metrics.obj.compute().items():
            if name in ("n_samples", "unobserved_fraction"):
                continue
            self.log(f"val/{name}", float(value), on_step=False, on_epoch=True)

    def test_step(self, batch, batch_idx):
        """Loss and metrics of one test batch."""
        return self._eval_step("test", batch)

    # -- checkpoints ------------------------------------------------------------------------------
    def describe_model(self, model_cfg: Mapping[str, Any], input_px: int, **extra: Any) -> None:
        """Record what rebuilds the predictor from a checkpoint alone: the model config (with its
        ``_target_``) and the input side it was trained at, as Lightning ``hyper_parameters``."""
        from omegaconf import OmegaConf

        cfg = OmegaConf.to_container(model_cfg, resolve=True) if OmegaConf.is_config(model_cfg) else dict(model_cfg)
        self.save_hyperparameters({"model_cfg": cfg, "input_px": int(input_px), **extra}, logger=False)

    def on_save_checkpoint(self, checkpoint: dict) -> None:
        """Leave the frozen loss networks (``FROZEN_PREFIXES``) out of the checkpoint: they are rebuilt."""
        state = checkpoint["state_dict"]
        for key in [k for k in state if k.startswith(FROZEN_PREFIXES)]:
            del state[key]

    def on_load_checkpoint(self, checkpoint: dict) -> None:
        """Raise one line if the checkpoint's keys do not fit this model."""
        check_state_keys(self, checkpoint["state_dict"])


def check_state_keys(module: nn.Module, state: Mapping[str, torch.Tensor]) -> None:
    """Every non-frozen key of ``module`` must be in ``state`` (loading is non-strict only for frozen nets)."""
    expected = {k for k in module.state_dict() if not k.startswith(FROZEN_PREFIXES)}
    missing = sorted(expected - set(state))
    unexpected = sorted(set(state) - set(module.state_dict()))
    if missing or unexpected:
        raise KeyError(
            f"checkpoint does not match {type(module).__name__}: missing {missing[:5]}"
            f"{'...' if len(missing) > 5 else ''}, unexpected {unexpected[:5]}{'...' if len(unexpected) > 5 else ''}"
        )


def load_weights(module: nn.Module, state: Mapping[str, torch.Tensor]) -> None:
    """Load a checkpoint's ``state_dict`` into ``module``: all model keys required, frozen nets kept."""
    check_state_keys(module, state)
    module.load_state_dict(state, strict=False)
