"""What every map-prediction model exposes (SenseMapNet, UNet, LaMa-Fourier, users' own).

Input: B×3×H×W float one-hot local observation, channels (free, unknown, obstacle).
Output of ``forward``: B×1×H×W obstacle *logits*; ``predict_proba`` gives probabilities, the boundary
the explorer uses.
"""

from __future__ import annotations

import torch
from torch import nn


class MapPredictor(nn.Module):
    """Base class: input-size checking, probability boundary and parameter count."""

    #: H and W must be multiples of this (e.g. 32 for five stride-2 levels).
    size_multiple: int = 1
    in_channels: int = 3

    def check_input(self, x: torch.Tensor) -> None:
        """Raise one line if ``x`` is not ``(B, in_channels, H, W)`` with H and W multiples of
        ``size_multiple``."""
        if x.ndim != 4 or x.shape[1] != self.in_channels:
            raise ValueError(
                f"{type(self).__name__} expects input B×{self.in_channels}×H×W, got {tuple(x.shape)}"
            )
        h, w = x.shape[-2:]
        m = self.size_multiple
        if h % m or w % m:
            raise ValueError(
                f"{type(self).__name__} needs H and W to be multiples of {m}, got {h}×{w}"
            )

    @torch.no_grad()
    def predict_proba(self, x: torch.Tensor) -> torch.Tensor:
        """Occupancy probabilities (sigmoid of the logits) for ``x``."""
        return torch.sigmoid(self(x))

    def count_parameters(self, trainable_only: bool = False) -> int:
        """Number of parameters (only those that train when ``trainable_only``), as in Table 5's size column."""
        return sum(p.numel() for p in self.parameters() if p.requires_grad or not trainable_only)

    def count_parameters_at(self, h: int, w: int) -> int:
        """Parameters of this architecture built for an H×W input (the paper reports them at 640×640).

        Equal to ``count_parameters()`` unless some parameters depend on the input size (SenseMapNet's
        position-embedding grid overrides this); computed from shapes, never by running the model.
        """
        return self.count_parameters()
