"""MLflow side of training: one callback logging into the app's ``TrackedRun``.

Per epoch (``step = epoch``): the learning rate(s) at its start, and at its end every ``train/*`` and
``val/*`` value the module logged (Lightning's epoch-reduced ``callback_metrics``). Logging them from a
callback rather than through a Lightning ``Logger`` is deliberate: Lightning hands epoch metrics to
its loggers only *after* the checkpoint callbacks of the epoch ran, so a SIGKILL between the two
would lose an epoch whose checkpoint exists; here the metrics are written first (non-monitoring
callbacks run before checkpoint callbacks), then ``RunCheckpoint`` saves. The TrackedRun uses the
app's explicit tracking URI with sqlite-lock retries, and the hyperparameters are already logged by
the app from the resolved config (Lightning's ``MLFlowLogger`` would log them again).

Every ``grid_every`` epochs (and the last), a PNG grid (ground truth | observation | prediction) of
fixed validation samples — the first ``grid_samples`` of the unshuffled validation loader — goes to
``images/``; at the end of fitting the best and last checkpoints go to ``checkpoints/``.
"""

from __future__ import annotations

import logging
import tempfile
from collections.abc import Mapping
from pathlib import Path

import cv2
import lightning as L
import numpy as np
import torch

from sensemap_bench.tracking.run import TrackedRun
from sensemap_bench.train.checkpoints import PREV_SUFFIX, export_weights

log = logging.getLogger(__name__)

GRID_DIR = "images"
CHECKPOINT_DIR = "checkpoints"
SEPARATOR_PX = 2


# -- PNG grid (pure array kernels) ------------------------------------------------------------------
def obs_to_gray(x: np.ndarray) -> np.ndarray:
    """3×H×W one-hot (free, unknown, obstacle) → H×W uint8: free 255, unknown 128, obstacle 0."""
    levels = np.array([255, 128, 0], dtype=np.uint8)
    return levels[np.argmax(x, axis=0)]


def prob_to_gray(p: np.ndarray) -> np.ndarray:
    """H×W obstacle probability (or 0/1 ground truth) → uint8, white free … black obstacle."""
    return np.clip(np.rint((1.0 - p) * 255.0), 0, 255).astype(np.uint8)


def render_grid(gt: np.ndarray, obs: np.ndarray, prob: np.ndarray) -> np.ndarray:
    """One row per sample, columns ground truth | observation | prediction; H'×W' uint8 BGR image.

    ``gt``, ``prob``: N×H×W in [0, 1]; ``obs``: N×3×H×W one-hot. Red separators; the observation's
    unknown pixels are grey so what the network had to invent stands out.
    """
    n, h, w = gt.shape
    s = SEPARATOR_PX
    out = np.zeros((n * h + (n + 1) * s, 3 * w + 4 * s, 3), dtype=np.uint8)
    out[..., 2] = 200  # separator colour (red in BGR)
    for i in range(n):
        r0 = s + i * (h + s)
        for j, tile in enumerate((prob_to_gray(gt[i]), obs_to_gray(obs[i]), prob_to_gray(prob[i]))):
            c0 = s + j * (w + s)
            out[r0 : r0 + h, c0 : c0 + w] = tile[..., None]
    return out


EPOCH_PREFIXES = ("train/", "val/")


class MlflowTracking(L.Callback):
    """Epoch metrics and learning rates, fixed-sample PNG grids, best/last checkpoints as artifacts."""

    def __init__(
        self,
        run: TrackedRun,
        grid_every: int = 1,
        grid_samples: int = 4,
        checkpoint_dir: Path | None = None,
        upscale_to: int = 128,
    ) -> None:
        if grid_every < 1:
            raise ValueError(f"callbacks.tracking.grid_every must be >= 1, got {grid_every}")
        self.run = run
        self.grid_every = int(grid_every)
        self.grid_samples = int(grid_samples)
        self.checkpoint_dir = checkpoint_dir
        self.upscale_to = int(upscale_to)
        self._collected: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self._validated = False

    # epoch metrics: before the checkpoint callbacks of the same hook (see module docstring)
    def on_validation_end(self, trainer, pl_module) -> None:
        """Note that this epoch was validated, so its val metrics get logged."""
        if not trainer.sanity_checking:
            self._validated = True

    def on_train_epoch_end(self, trainer, pl_module) -> None:
        """Log the epoch's train metrics (and val metrics when it was validated) at the epoch step."""
        prefixes = EPOCH_PREFIXES if self._validated else EPOCH_PREFIXES[:1]
        metrics = {k: float(v) for k, v in trainer.callback_metrics.items() if k.startswith(prefixes)}
        self._validated = False
        if metrics:
            self.run.log_metrics(metrics, step=int(trainer.current_epoch))

    # learning rates: what the epoch about to run uses
    def on_train_epoch_start(self, trainer, pl_module) -> None:
        """Log each optimiser's learning rate for the epoch."""
        names = getattr(pl_module, "lr_names", ("lr",))
        rates = {}
        for i, opt in enumerate(trainer.optimizers):
            key = names[i] if i < len(names) else f"lr_{i}"
            rates[key] = float(opt.param_groups[0]["lr"])
        self.run.log_metrics(rates, step=int(trainer.current_epoch))

    # grids
    def _wants_grid(self, trainer) -> bool:
        if trainer.sanity_checking or self.grid_samples <= 0:
            return False
        epoch = int(trainer.current_epoch)
        return epoch % self.grid_every == 0 or epoch == trainer.max_epochs - 1

    def on_validation_epoch_start(self, trainer, pl_module) -> None:
        """Start collecting samples for the prediction grid."""
        self._collected = []

    def on_validation_batch_end(
        self, trainer, pl_module, outputs, batch, batch_idx, dataloader_idx=0
    ) -> None:
        """Keep samples from the batch until the grid has ``grid_samples``."""
        if not self._wants_grid(trainer) or not isinstance(outputs, Mapping):
            return
        have = sum(len(c[0]) for c in self._collected)
        need = self.grid_samples - have
        if need <= 0:
            return
        gt = outputs["target"][:need, 0].float().cpu().numpy()
        obs = outputs["input"][:need].float().cpu().numpy()
        prob = outputs["prob"][:need, 0].float().cpu().numpy()
        self._collected.append((gt, obs, prob))

    def on_validation_epoch_end(self, trainer, pl_module) -> None:
        """Log the collected samples as a ground truth / observation / prediction grid image."""
        if not self._collected or not self._wants_grid(trainer):
            return
        gt, obs, prob = (np.concatenate(parts) for parts in zip(*self._collected))
        self._collected = []
        factor = max(1, self.upscale_to // gt.shape[-1])
        if factor > 1:  # nearest upscaling so 32-px demo maps are visible
            gt, prob = (a.repeat(factor, -2).repeat(factor, -1) for a in (gt, prob))
            obs = obs.repeat(factor, -2).repeat(factor, -1)
        image = render_grid(gt, obs, prob)
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / f"val_epoch{int(trainer.current_epoch):04d}.png"
            if not cv2.imwrite(str(path), image):
                raise OSError(f"could not write PNG grid {path}")
            self.run.log_artifact(path, GRID_DIR)

    # checkpoints
    def on_fit_end(self, trainer, pl_module) -> None:
        """Log weights-only copies of the best and last checkpoints as artifacts."""
        if self.checkpoint_dir is None:
            return
        # MLflow gets weights-only copies (a third of the size); resuming uses the full local files
        with tempfile.TemporaryDirectory() as tmp:
            for name in ("best.ckpt", "last.ckpt"):
                path = self.checkpoint_dir / name
                if path.is_file():
                    self.run.log_artifact(export_weights(path, Path(tmp) / name), CHECKPOINT_DIR)
        # the kept predecessors guard an unfinished fit against a torn write; a finished fit needs
        # none, and they double the disk a run holds (a UNet checkpoint with Adam state is ~0.5 GB)
        for stale in self.checkpoint_dir.glob("*" + PREV_SUFFIX):
            stale.unlink(missing_ok=True)


def count_parameters(module: torch.nn.Module) -> dict[str, int]:
    """Total and trainable parameter counts of ``module``, as metric names."""
    total = sum(p.numel() for p in module.parameters())
    trainable = sum(p.numel() for p in module.parameters() if p.requires_grad)
    return {"params/total": total, "params/trainable": trainable}
