"""LPIPS (Zhang et al. 2018, ``lpips`` package, AlexNet trunk, v0.1 linear heads) on [0, 1] maps.

``lpips.LPIPS.forward`` expects images in [−1, 1]; handing it [0, 1] maps runs without complaint and
silently returns different (smaller, not comparable) distances, because its ImageNet scaling layer then
sees a washed-out grey image. We therefore take [0, 1] maps, check the range, scale with ``2x − 1`` and
replicate the single channel to RGB. The trunk is loaded via :mod:`sensemap_bench.metrics.backbones`
(never downloaded); ``pretrained=False`` gives a seeded random AlexNet (tag the run ``weights=random``).
AlexNet's five pooling stages need maps of at least 32×32.
"""

from __future__ import annotations

import torch
from torch import nn

from sensemap_bench.metrics import backbones
from sensemap_bench.metrics._checks import check_maps

MIN_SIZE: int = 32


def to_lpips_input(maps: torch.Tensor) -> torch.Tensor:
    """B×1×H×W [0, 1] → B×3×H×W [−1, 1], the range ``lpips.LPIPS`` is calibrated for."""
    return (2.0 * maps - 1.0).expand(-1, 3, -1, -1)


class LPIPSMetric(nn.Module):
    """LPIPS distance (0 = identical, larger = more different); call for per-image values, or accumulate.

    ``metric(pred, target)`` → shape B; ``update`` / ``compute`` / ``reset`` give the mean over batches.
    """

    def __init__(self, pretrained: bool, seed: int = 0):
        super().__init__()
        self.pretrained = bool(pretrained)
        self.net = backbones.lpips_alex(self.pretrained, seed)
        self._sum = 0.0
        self._count = 0
        self._batches = 0

    @property
    def weights_tag(self) -> str:
        """Which backbone weights this LPIPS uses (pretrained or seeded random), for run tags."""
        return backbones.weights_tag(self.pretrained)

    def train(self, mode: bool = True) -> LPIPSMetric:  # a metric never leaves eval mode (dropout in lins)
        """Keep the metric in eval mode whatever ``mode`` says; returns self."""
        return super().train(False)

    @torch.no_grad()
    def forward(self, pred: torch.Tensor, target: torch.Tensor, batch: int | None = None) -> torch.Tensor:
        """Per-sample LPIPS distance between ``pred`` and ``target`` maps in [0, 1]; ``batch`` names the
        batch in error messages."""
        check_maps(pred, target, "lpips", batch=batch)
        if min(pred.shape[-2:]) < MIN_SIZE:
            raise ValueError(
                f"lpips: AlexNet needs maps of at least {MIN_SIZE}×{MIN_SIZE}, got {tuple(pred.shape[-2:])}"
            )
        dev = next(self.net.parameters()).device
        x = to_lpips_input(pred.float().to(dev))
        y = to_lpips_input(target.float().to(dev))
        return self.net(x, y, normalize=False).flatten()

    def update(self, pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        """Accumulate a batch's distances; returns them."""
        d = self(pred, target, batch=self._batches)
        self._sum += float(d.double().sum())
        self._count += d.numel()
        self._batches += 1
        return d

    def compute(self) -> float:
        """Mean LPIPS over the accumulated samples."""
        if self._count == 0:
            raise ValueError("lpips: compute() called before any update()")
        return self._sum / self._count

    def reset(self) -> None:
        """Clear the running sum and counts."""
        self._sum, self._count, self._batches = 0.0, 0, 0
