"""Checkpoints that survive SIGKILL: atomic writes, one kept predecessor, validated before resuming.

Layout of a run's folder (``checkpoint_dir``: ``<root>/outputs/checkpoints/<run_key>/``, the run key
being the hash of the resolved config, so the same command finds the same folder):

``last.ckpt``       end of the latest finished epoch (written every epoch)
``last.prev.ckpt``  the one before it: the fallback when ``last.ckpt`` turns out unreadable
``best.ckpt``       the epoch with the best monitored validation score (``best.prev.ckpt`` likewise)

A checkpoint is written to a temporary file in the same folder, flushed to disk and renamed over the
old one (``os.replace`` is atomic on POSIX), so a kill at any instant leaves either the old or the new
file complete, never a torn one. Before the rename the previous file becomes ``*.prev.ckpt``.
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import shutil
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from lightning.fabric.plugins.io.checkpoint_io import CheckpointIO
from lightning.pytorch.callbacks import Checkpoint

log = logging.getLogger(__name__)

LAST = "last.ckpt"
BEST = "best.ckpt"
PREV_SUFFIX = ".prev.ckpt"
#: keys Lightning writes into every full training checkpoint; a file without them cannot resume a fit.
REQUIRED_KEYS = ("state_dict", "epoch", "global_step", "loops", "optimizer_states")


class CheckpointError(RuntimeError):
    """No usable checkpoint: the message names the files tried and why each failed."""


def checkpoint_dir(root: str | Path, key: str) -> Path:
    """The run-specific checkpoint folder for run key ``key`` under project root ``root``."""
    return Path(root) / "outputs" / "checkpoints" / key


def previous_path(path: Path) -> Path:
    """``last.ckpt`` → ``last.prev.ckpt``."""
    return (
        path.with_name(path.name[: -len(".ckpt")] + PREV_SUFFIX)
        if path.name.endswith(".ckpt")
        else (path.with_name(path.name + PREV_SUFFIX))
    )


def atomic_torch_save(obj: Any, path: str | Path, keep_previous: bool = True) -> None:
    """``torch.save`` to ``path`` via temp file + fsync + rename; the old file becomes ``*.prev.ckpt``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; checkpoints are ordinary files
        with os.fdopen(fd, "wb") as fh:
            torch.save(obj, fh)
            fh.flush()
            os.fsync(fh.fileno())
        if keep_previous and path.exists():
            os.replace(path, previous_path(path))
        os.replace(tmp, path)
        _fsync_dir(path.parent)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _fsync_dir(directory: Path) -> None:
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        # some filesystems cannot fsync a directory; the rename is still atomic there
        with contextlib.suppress(OSError):
            os.fsync(fd)
    finally:
        os.close(fd)


class AtomicCheckpointIO(CheckpointIO):
    """Lightning ``CheckpointIO`` plugin: every ``trainer.save_checkpoint`` goes through ``atomic_torch_save``."""

    def save_checkpoint(self, checkpoint: dict[str, Any], path, storage_options: Any | None = None) -> None:
        """Write ``checkpoint`` to ``path`` atomically (temp file, then rename), so a crash never leaves half
        a file."""
        atomic_torch_save(checkpoint, path)

    def load_checkpoint(self, path, map_location: Callable | None = None, weights_only: bool | None = None):
        """Read the checkpoint at ``path`` on CPU; an incomplete one raises ``CheckpointError`` naming it."""
        return read_checkpoint(Path(path))

    def remove_checkpoint(self, path) -> None:
        """Delete the checkpoint at ``path`` if it exists."""
        Path(path).unlink(missing_ok=True)


def _load(path: Path) -> Any:
    """``torch.load`` on CPU; ``CheckpointError`` naming the file when it cannot be read."""
    try:
        # Our own files (optimizer states, loop state): not an untrusted download.
        return torch.load(path, map_location="cpu", weights_only=False)
    except Exception as exc:  # noqa: BLE001 - truncated zip, bad pickle, ...: one line naming the file
        raise CheckpointError(
            f"{path}: unreadable checkpoint ({type(exc).__name__}: {_first_line(exc)})"
        ) from None


def read_checkpoint(path: Path) -> dict[str, Any]:
    """Load a Lightning checkpoint on CPU; ``CheckpointError`` naming the file if it is not a complete one."""
    ckpt = _load(path)
    if not isinstance(ckpt, dict):
        raise CheckpointError(f"{path}: expected a checkpoint dict, got {type(ckpt).__name__}")
    missing = [k for k in REQUIRED_KEYS if k not in ckpt]
    if missing:
        raise CheckpointError(f"{path}: not a full training checkpoint (missing {', '.join(missing)})")
    return ckpt


@dataclass(frozen=True)
class ResumePoint:
    """The checkpoint a fit resumes from and the epoch it finished."""

    path: Path
    epoch: int
    global_step: int


def find_resume_checkpoint(directory: Path) -> ResumePoint | None:
    """The newest readable of ``last.ckpt`` / ``last.prev.ckpt``; ``None`` when the folder has neither.

    An unreadable ``last.ckpt`` is reported (error log naming it) and the predecessor used; when every
    candidate is unreadable a ``CheckpointError`` lists them all rather than silently restarting.
    """
    candidates = [p for p in (directory / LAST, previous_path(directory / LAST)) if p.exists()]
    if not candidates:
        return None
    errors = []
    for path in candidates:
        try:
            ckpt = read_checkpoint(path)
        except CheckpointError as exc:
            errors.append(str(exc))
            log.error("%s; falling back to the previous checkpoint", exc)
            continue
        point = ResumePoint(path, int(ckpt["epoch"]), int(ckpt["global_step"]))
        if errors:
            # Make the good file the canonical last.ckpt again so the next save rotates a readable one.
            bad = directory / LAST
            if bad.exists() and path != bad:
                os.replace(bad, directory / "last.corrupt.ckpt")
            if path != bad:
                shutil.copy2(path, bad)
                point = ResumePoint(bad, point.epoch, point.global_step)
        return point
    raise CheckpointError(
        f"no usable checkpoint in {directory}: " + "; ".join(errors) + " (delete the folder to start afresh)"
    )


def clear_checkpoints(directory: Path) -> None:
    """Remove a folder's checkpoints (a fresh MLflow run must not inherit a finished run's epochs)."""
    if directory.is_dir():
        for p in directory.glob("*.ckpt"):
            p.unlink()


#: keys a weights-only export keeps (what evaluation and the explorer's predictor read)
WEIGHTS_KEYS = ("state_dict", "epoch", "global_step", "pytorch-lightning_version", "hyper_parameters")


def export_weights(src: Path, dst: Path) -> Path:
    """Write a weights-only copy of training checkpoint ``src`` to ``dst`` (atomically).

    What a run publishes to MLflow: optimiser moments and loop state are only needed to resume, which
    works from the local full file, and they are two thirds of an Adam checkpoint (UNet: 523 → 175 MB).
    """
    ckpt = read_checkpoint(Path(src))
    slim = {k: ckpt[k] for k in WEIGHTS_KEYS if k in ckpt}
    slim["weights_only"] = True
    atomic_torch_save(slim, dst, keep_previous=False)
    return Path(dst)


def load_model_weights(path: Path) -> dict[str, torch.Tensor]:
    """The LightningModule ``state_dict`` stored in checkpoint ``path``, a full training checkpoint or a
    weights-only export (for evaluation); ``CheckpointError`` naming the file otherwise."""
    ckpt = _load(path)
    if not isinstance(ckpt, dict) or not isinstance(ckpt.get("state_dict"), dict):
        raise CheckpointError(f"{path}: not a checkpoint with model weights (no 'state_dict')")
    return ckpt["state_dict"]


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


class RunCheckpoint(Checkpoint):
    """Writes ``last.ckpt`` every epoch and ``best.ckpt`` on improvement of ``monitor`` (atomic, rotated).

    A monitoring callback, so Lightning calls it after the module's ``on_train_epoch_end``, when the
    epoch's train and validation metrics are final; its best score travels inside the checkpoint so a
    resumed fit keeps comparing against the right value.
    """

    def __init__(self, directory: Path, monitor: str = "val/loss", mode: str = "min") -> None:
        if mode not in ("min", "max"):
            raise ValueError(f"callbacks.checkpoint.mode must be 'min' or 'max', got {mode!r}")
        self.directory = Path(directory)
        self.monitor = monitor
        self.mode = mode
        self.best_score: float | None = None
        self.best_epoch: int | None = None

    @property
    def state_key(self) -> str:
        """Key of this callback's state in a checkpoint, per monitored metric."""
        return f"RunCheckpoint[{self.monitor}]"

    @property
    def last_path(self) -> Path:
        """Path of the latest-epoch checkpoint."""
        return self.directory / LAST

    @property
    def best_path(self) -> Path:
        """Path of the best-score checkpoint."""
        return self.directory / BEST

    def improved(self, score: float) -> bool:
        """Whether ``score`` beats the best so far in the monitored direction (a non-finite score never
        does)."""
        if not math.isfinite(score):
            return False
        if self.best_score is None:
            return True
        return score < self.best_score if self.mode == "min" else score > self.best_score

    def on_train_epoch_end(self, trainer, pl_module) -> None:
        """Save the last checkpoint and, when the monitored metric improved (or without validation), the best
        one."""
        if trainer.sanity_checking:
            return
        epoch = int(trainer.current_epoch)
        value = trainer.callback_metrics.get(self.monitor)
        if value is None:  # no validation (limit_val_batches=0): best = latest
            if epoch == 0:
                log.warning(
                    "checkpoint monitor %r is not logged; best.ckpt follows the last epoch", self.monitor
                )
            self.best_epoch = epoch
            trainer.save_checkpoint(self.best_path, weights_only=False)
        elif self.improved(float(value)):
            self.best_score, self.best_epoch = float(value), epoch
            trainer.save_checkpoint(self.best_path, weights_only=False)
        trainer.save_checkpoint(self.last_path, weights_only=False)

    def state_dict(self) -> dict[str, Any]:
        """Best score and epoch, saved so a resumed run keeps its best."""
        return {"best_score": self.best_score, "best_epoch": self.best_epoch, "monitor": self.monitor}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        """Restore the best score and epoch of a resumed run."""
        self.best_score = state_dict.get("best_score")
        self.best_epoch = state_dict.get("best_epoch")
