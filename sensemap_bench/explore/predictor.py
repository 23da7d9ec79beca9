"""Trained map predictors as explorer callables: one-hot crop (3, S, S) → obstacle probability (S, S).

``load_predictor`` finds a model by MLflow run id (the training run's ``best_checkpoint`` tag, else
its ``checkpoints/best.ckpt`` artifact) or by checkpoint path. Every checkpoint the project writes
describes itself (``hyper_parameters``: ``model_cfg``, ``input_px``, ``loss``; see
``MapPredictionModule.describe_model``); older ones fall back to the run's ``config/config.yaml``.
The input side is the one the model was trained at; the explore task's lookup only accepts a model
trained at the side its own config trains at (``data.identity.input_px_of``), so the resize here is
the one training applied to the same crops (demo: 2L = 128-px crops read at 64 px): the crop is
resized to it (nearest, so it stays one-hot) and the prediction back (bilinear).
"""

from __future__ import annotations

import logging
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from scipy.special import expit

log = logging.getLogger(__name__)


class ModelPredictor:
    """Wraps a ``MapPredictor``: numpy in, numpy out, one crop at a time, in its deployed form
    (``models.deploy``: backend, precision, threads; the torch default is BN-folded, channels_last)."""

    def __init__(self, model, input_px: int, device: str = "cpu", threads: int | None = 1,
                 deploy=None, calibration=None):
        from sensemap_bench.models.deploy import DeploySettings
        from sensemap_bench.models.deploy import deploy as deployed

        self.runtime = deployed(model.eval(), int(input_px), deploy or DeploySettings(threads=threads),
                                calibration, device=device)
        self.input_px = int(input_px)
        self.device = device

    def __call__(self, onehot: np.ndarray) -> np.ndarray:
        """Predict the occupancy probability of a ``(3, H, W)`` one-hot crop; returns ``(H, W)`` floats in
        [0, 1]."""
        if onehot.ndim != 3 or onehot.shape[0] != 3:
            raise ValueError(f"ModelPredictor: expected a (3, H, W) one-hot crop, got {onehot.shape}")
        side = onehot.shape[1:]
        x = onehot
        if side != (self.input_px, self.input_px):
            x = cv2.resize(np.ascontiguousarray(onehot.transpose(1, 2, 0)), (self.input_px, self.input_px),
                           interpolation=cv2.INTER_NEAREST).transpose(2, 0, 1)
        logits = self.runtime(np.ascontiguousarray(x, dtype=np.float32)[None])[0, 0]
        p = expit(logits)
        if p.shape != side:
            p = cv2.resize(p, (side[1], side[0]), interpolation=cv2.INTER_LINEAR)
        return p.astype(np.float32)


def _find_model_cfg(node: Any) -> Mapping | None:
    """The first mapping with a ``_target_`` under a ``model`` key (or the node itself)."""
    if isinstance(node, Mapping):
        for key in ("model_cfg", "model_config", "model"):
            sub = node.get(key)
            if isinstance(sub, Mapping) and "_target_" in sub:
                return sub
        if "_target_" in node and "models" in str(node["_target_"]):
            return node
        for sub in node.values():
            found = _find_model_cfg(sub) if isinstance(sub, Mapping) else None
            if found is not None:
                return found
    return None


def _input_px(full_cfg: Mapping | None, model_cfg: Mapping, hparams: Mapping) -> int:
    for src, key in ((hparams, "input_px"), (hparams, "input_size")):
        if src.get(key):
            return int(src[key])
    if full_cfg is not None:
        ds = full_cfg.get("dataset") or {}
        loader = full_cfg.get("datamodule") or ds.get("loader") or {}  # ds.loader: configs before issue 16
        # what the model was trained on: the loader's resize, else the stored crop side (null = 2L)
        for v in (loader.get("resize"), ds.get("input_px"), ds.get("resize"), ds.get("crop_size")):
            if isinstance(v, (int, float)) and v:
                return int(v)
        world = full_cfg.get("world") or {}
        for half in (world.get("crop_half_px"), (world.get("lidar") or {}).get("range_px")):
            if isinstance(half, (int, float)) and half:
                return 2 * int(half)
    if model_cfg.get("img_size"):
        return int(model_cfg["img_size"])
    raise ValueError("load_predictor: cannot tell the model's input size (no input_px / dataset size / model.img_size)")


def _read_checkpoint(path: Path, mmap: bool = False) -> Any:
    """``torch.load`` of a checkpoint; an unreadable file (truncated, random bytes) is one ValueError
    that names it, since torch's unpickling errors do not."""
    import torch

    try:
        try:
            return torch.load(path, map_location="cpu", weights_only=False, mmap=mmap)
        except RuntimeError:
            if not mmap:
                raise
            return torch.load(path, map_location="cpu", weights_only=False)  # legacy files cannot be mapped
    except Exception as exc:  # noqa: BLE001 - any reader error becomes the one named message
        first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise ValueError(f"load_predictor: {path} is not a readable checkpoint (truncated or not a torch "
                         f"file: {type(exc).__name__}: {first})") from None


def checkpoint_description(path: str | Path) -> dict[str, Any]:
    """The ``hyper_parameters`` a checkpoint records (model config, input side, loss), without its
    weights being read into memory; ``{}`` for a file that records none."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"checkpoint {path} does not exist")
    ckpt = _read_checkpoint(path, mmap=True)
    if not isinstance(ckpt, Mapping) or "state_dict" not in ckpt:
        raise ValueError(f"{path} is not a Lightning checkpoint (no 'state_dict')")
    hparams = dict(ckpt.get("hyper_parameters") or {})
    model_cfg = _find_model_cfg(hparams)
    return {**hparams, **({"model_cfg": dict(model_cfg)} if model_cfg is not None else {})}


def _strip_state(state: Mapping[str, Any]) -> dict:
    """Lightning saves the wrapped model's weights as ``model.<name>``; frozen loss nets are skipped."""
    if any(k.startswith("model.") for k in state):
        return {k[len("model."):]: v for k, v in state.items() if k.startswith("model.")}
    return dict(state)


def load_predictor(run_id: str | None = None, checkpoint: str | Path | None = None,
                   tracking_uri: str | None = None, model_cfg: Mapping | None = None,
                   device: str = "cpu", deploy=None) -> ModelPredictor:
    """A ``ModelPredictor`` from an MLflow training run or a Lightning checkpoint (module docstring)."""
    import yaml

    from sensemap_bench.models import build_model

    if (run_id is None) == (checkpoint is None):
        raise ValueError("load_predictor: give exactly one of run_id or checkpoint")
    full_cfg = None
    if run_id is not None:
        from mlflow.tracking import MlflowClient

        client = MlflowClient(tracking_uri=tracking_uri)
        run = client.get_run(run_id)
        tmp = Path(tempfile.mkdtemp(prefix="sensemap-predictor-"))
        cfg_path = client.download_artifacts(run_id, "config/config.yaml", str(tmp))
        full_cfg = yaml.safe_load(Path(cfg_path).read_text())
        tagged = run.data.tags.get("best_checkpoint")
        if tagged and Path(tagged).is_file():
            checkpoint = Path(tagged)
        else:
            checkpoint = Path(client.download_artifacts(run_id, "checkpoints/best.ckpt", str(tmp)))
    path = Path(checkpoint)
    if not path.is_file():
        raise FileNotFoundError(f"load_predictor: checkpoint {path} does not exist")
    ckpt = _read_checkpoint(path)
    if not isinstance(ckpt, Mapping) or "state_dict" not in ckpt:
        raise ValueError(f"load_predictor: {path} is not a Lightning checkpoint (no 'state_dict')")
    hparams = ckpt.get("hyper_parameters") or {}
    mcfg = model_cfg or _find_model_cfg(hparams) or (_find_model_cfg(full_cfg) if full_cfg else None)
    if mcfg is None:
        raise ValueError(f"load_predictor: no model config in {path} hyper_parameters nor in its run; pass model_cfg")
    model = build_model(dict(mcfg))
    name = mcfg.get("name", mcfg["_target_"])
    try:
        missing, unexpected = model.load_state_dict(_strip_state(ckpt["state_dict"]), strict=False)
    except RuntimeError as exc:  # same names, other shapes: one line naming the first one
        first = next((ln.strip() for ln in str(exc).splitlines() if "size mismatch" in ln), str(exc).splitlines()[0])
        raise ValueError(f"load_predictor: {path} does not fit model {name!r} ({first}); "
                         "a checkpoint of another model or size?") from None
    if missing or unexpected:
        raise ValueError(f"load_predictor: {path} does not fit model {name!r}: missing {list(missing[:3])}, "
                         f"unexpected {list(unexpected[:3])} (a checkpoint of another model?)")
    size = _input_px(full_cfg, mcfg, hparams)
    log.info("predictor %s from %s, input %d px", mcfg.get("name", mcfg["_target_"]), path, size)
    from sensemap_bench.models.deploy import run_calibration

    return ModelPredictor(model, size, device=device, deploy=deploy, calibration=run_calibration(full_cfg, size, deploy))
