"""Input validation shared by the map metrics: catching logits or 0..255 maps early beats wrong numbers."""

from __future__ import annotations

import torch

_RANGE_TOL = 1e-4


def check_maps(
    pred: torch.Tensor, target: torch.Tensor, name: str, channels: int | None = 1, batch: int | None = None
) -> None:
    """Raise ``ValueError`` unless ``pred``/``target`` are equal-shape B×C×H×W finite floats within [0, 1].

    NaN compares false with everything, so a min/max range test alone lets it through (and a NaN pixel
    thresholded at 0.5 would silently count as free): non-finite values are rejected first, the message
    naming the metric ``name`` and, for an accumulating metric, the ``batch`` (0-based update index)."""
    where = name if batch is None else f"{name}, batch {batch}"
    for label, t in (("pred", pred), ("target", target)):
        if not isinstance(t, torch.Tensor):
            raise TypeError(f"{name}: {label} must be a torch.Tensor, got {type(t).__name__}")
        if t.ndim != 4 or (channels is not None and t.shape[1] != channels):
            want = f"B×{channels}×H×W" if channels is not None else "B×C×H×W"
            raise ValueError(f"{name}: {label} must be {want}, got shape {tuple(t.shape)}")
        if not t.is_floating_point():
            raise ValueError(f"{name}: {label} must be a float tensor of [0,1] maps, got {t.dtype}")
        if t.numel():
            bad = int((~torch.isfinite(t.detach())).sum())
            if bad:
                raise ValueError(
                    f"{where}: {label} has {bad} non-finite value(s) (NaN/inf) of {t.numel()}; "
                    "maps must be finite probabilities in [0, 1] (a diverged model or a broken input?)"
                )
            lo, hi = float(t.detach().min()), float(t.detach().max())
            if lo < -_RANGE_TOL or hi > 1 + _RANGE_TOL:
                raise ValueError(
                    f"{where}: {label} values must lie in [0, 1] (probabilities, not logits or 0..255), "
                    f"got [{lo:.4g}, {hi:.4g}]"
                )
    if pred.shape != target.shape:
        raise ValueError(f"{name}: pred {tuple(pred.shape)} and target {tuple(target.shape)} differ in shape")
