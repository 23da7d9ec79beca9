"""``MapMetrics``: every evaluation score of a map predictor over a test loader, as one flat dict.

It is a plain object, not an ``nn.Module``, on purpose: assigned to a LightningModule it does not
become a submodule, so the ~130 MB of frozen AlexNet/Inception weights never end up in checkpoints and
Lightning's ``.train()`` never touches their BatchNorms.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from typing import Any

import torch
from torch import nn

from sensemap_bench.metrics import backbones
from sensemap_bench.metrics._checks import check_maps
from sensemap_bench.metrics.fid import FIDMetric
from sensemap_bench.metrics.lpips_metric import LPIPSMetric
from sensemap_bench.metrics.map_scores import THRESHOLD, ConfusionCounts, confusion_counts, unobserved_mask
from sensemap_bench.metrics.ssim import ssim

Batch = Any
Unpack = Callable[[Batch], tuple[torch.Tensor, torch.Tensor]]


def default_unpack(batch: Batch) -> tuple[torch.Tensor, torch.Tensor]:
    """(model input B×3×H×W, ground truth B×1×H×W) from a ``(x, y, ...)`` sequence or an ``{input, target}`` dict."""
    if isinstance(batch, Mapping):
        if "input" in batch and "target" in batch:
            return batch["input"], batch["target"]
        raise KeyError(
            f"MapMetrics: batch dict needs keys 'input' and 'target', got {sorted(batch)}; pass unpack="
        )
    if isinstance(batch, (tuple, list)) and len(batch) >= 2:
        return batch[0], batch[1]
    raise TypeError(f"MapMetrics: cannot unpack a batch of type {type(batch).__name__}; pass unpack=")


class MapMetrics:
    """Accumulates SSIM, LPIPS, FID, MSE and pooled obstacle IoU/F1 (whole crop and unobserved pixels).

    ``update(pred, target, observation)`` takes probabilities (sigmoid of the logits) B×1×H×W in [0,1],
    the ground truth B×1×H×W (0/1, any dtype) and the model input B×3×H×W (whose unknown channel
    selects the unobserved pixels). ``compute()`` returns::

        ssim, lpips, fid, mse, iou, f1, precision, recall, iou_unobserved, f1_unobserved,
        precision_unobserved, recall_unobserved, unobserved_fraction, n_samples

    (``lpips``/``fid`` only when enabled). SSIM, LPIPS and MSE are means of per-map values; IoU/F1 are
    pooled over all pixels (see :mod:`sensemap_bench.metrics.map_scores`); FID is over the whole set.
    """

    def __init__(
        self,
        pretrained: bool,
        seed: int = 0,
        *,
        lpips: bool = True,
        fid: bool = True,
        threshold: float = THRESHOLD,
        device: str | torch.device = "cpu",
    ):
        self.pretrained = bool(pretrained)
        self.threshold = float(threshold)
        self.device = torch.device(device)
        self.lpips = LPIPSMetric(pretrained, seed).to(self.device) if lpips else None
        self.fid = FIDMetric(pretrained, seed).to(self.device) if fid else None
        self.reset()

    @property
    def names(self) -> tuple[str, ...]:
        """The scores this accumulator computes (error messages name them)."""
        return ("ssim", "mse", "iou/f1", *(("lpips",) if self.lpips is not None else ()),
                *(("fid",) if self.fid is not None else ()))

    @property
    def weights_tag(self) -> str:
        """``"imagenet"`` or ``"random"``: log it as the run tag ``weights``."""
        return backbones.weights_tag(self.pretrained)

    def to(self, device: str | torch.device) -> MapMetrics:
        """Move the metric networks to ``device``; returns self."""
        self.device = torch.device(device)
        for m in (self.lpips, self.fid):
            if m is not None:
                m.to(self.device)
        return self

    def reset(self) -> None:
        """Clear the accumulated counts and scores."""
        self._n = 0
        self._batches = 0
        self._ssim_sum = 0.0
        self._ssim_sq = 0.0  # for ssim_std: the report's claims give a 95% interval of the mean
        self._mse_sum = 0.0
        self._all = ConfusionCounts()
        self._unobs = ConfusionCounts()
        for m in (self.lpips, self.fid):
            if m is not None:
                m.reset()

    @torch.no_grad()
    def update(self, pred: torch.Tensor, target: torch.Tensor, observation: torch.Tensor) -> None:
        """Accumulate the scores of a batch of predictions ``pred`` against ``target``; ``observation`` marks
        what was already seen."""
        pred = pred.detach().float().to(self.device)
        target = target.detach().to(self.device).float()
        # one check naming the batch before any score: a NaN map fails, it never averages in
        check_maps(pred, target, f"MapMetrics ({', '.join(self.names)})", batch=self._batches)
        self._batches += 1
        mask = unobserved_mask(observation.detach().to(self.device))
        if mask.shape != pred.shape:
            raise ValueError(
                f"MapMetrics: observation {tuple(observation.shape)} does not match prediction {tuple(pred.shape)}"
            )
        per_sample = ssim(pred, target, reduction="none").double()
        self._ssim_sum += float(per_sample.sum())
        self._ssim_sq += float((per_sample**2).sum())
        self._mse_sum += float(((pred - target) ** 2).mean(dim=(1, 2, 3)).double().sum())
        self._all = self._all + confusion_counts(pred, target, None, self.threshold)
        self._unobs = self._unobs + confusion_counts(pred, target, mask, self.threshold)
        if self.lpips is not None:
            self.lpips.update(pred, target)
        if self.fid is not None:
            self.fid.update(pred, target)
        self._n += pred.shape[0]

    def compute(self) -> dict[str, float]:
        """The accumulated metrics by name; raises if nothing was accumulated."""
        if self._n == 0:
            raise ValueError("MapMetrics: compute() called before any update()")
        out: dict[str, float] = {
            "ssim": self._ssim_sum / self._n,
            "mse": self._mse_sum / self._n,
        }
        if self._n > 1:  # sample standard deviation of the per-map SSIM
            var = (self._ssim_sq - self._n * out["ssim"] ** 2) / (self._n - 1)
            out["ssim_std"] = max(var, 0.0) ** 0.5
        if self.lpips is not None:
            out["lpips"] = self.lpips.compute()
        if self.fid is not None:
            out["fid"] = self.fid.compute()
        for suffix, c in (("", self._all), ("_unobserved", self._unobs)):
            out[f"iou{suffix}"] = c.iou
            out[f"f1{suffix}"] = c.f1
            out[f"precision{suffix}"] = c.precision
            out[f"recall{suffix}"] = c.recall
        out["unobserved_fraction"] = self._unobs.total / self._all.total if self._all.total else 0.0
        out["n_samples"] = float(self._n)
        return out

    @torch.no_grad()
    def evaluate(
        self,
        model: nn.Module,
        loader: Iterable[Batch],
        *,
        unpack: Unpack = default_unpack,
        model_device: str | torch.device | None = None,
        max_batches: int | None = None,
    ) -> dict[str, float]:
        """Reset, run ``model`` (logits out) over ``loader``, return :meth:`compute` plus ``params``.

        The model is evaluated in eval mode and put back into its previous mode afterwards.
        """
        if model_device is None:
            p = next(model.parameters(), None)
            model_device = p.device if p is not None else torch.device("cpu")
        was_training = model.training
        model.eval()
        self.reset()
        try:
            for i, batch in enumerate(loader):
                if max_batches is not None and i >= max_batches:
                    break
                x, y = unpack(batch)
                x = x.to(model_device)
                prob = torch.sigmoid(model(x).float())
                self.update(prob, y, x)
        finally:
            model.train(was_training)
        out = self.compute()
        out["params"] = float(sum(p.numel() for p in model.parameters()))
        return out
