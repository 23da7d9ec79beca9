"""Map-native scores that need no ImageNet network: obstacle IoU and F1 after thresholding.

A pixel is predicted obstacle when its probability is **strictly above** the threshold (0.5), so an
unknown 0.5 counts as *not* obstacle; the ground truth (0/1) is thresholded the same way. Scores are
*pooled* (micro-averaged): confusion counts are summed over every pixel of every map before the ratio
is taken, so maps with few obstacles do not get undue weight and no per-map 0/0 arises. When there is
no obstacle in either prediction or truth the score is 1 (perfect agreement on "nothing there").

The *unobserved* variants restrict the counts to pixels that are unknown in the robot's observation,
i.e. the part the network actually has to predict; observed pixels are mostly copied through and
would otherwise inflate the score.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from sensemap_bench.metrics._checks import check_maps

THRESHOLD: float = 0.5
UNKNOWN_CHANNEL: int = 1  # model input channels are (free, unknown, obstacle)


@dataclass(frozen=True)
class ConfusionCounts:
    """Pixel counts of obstacle (positive) vs not-obstacle; add them to pool over batches."""

    tp: int = 0
    fp: int = 0
    fn: int = 0
    tn: int = 0

    def __add__(self, other: ConfusionCounts) -> ConfusionCounts:
        return ConfusionCounts(self.tp + other.tp, self.fp + other.fp, self.fn + other.fn, self.tn + other.tn)

    @property
    def total(self) -> int:
        """Number of cells counted."""
        return self.tp + self.fp + self.fn + self.tn

    @property
    def iou(self) -> float:
        """Intersection over union, tp / (tp + fp + fn); 1.0 when the denominator is 0 (nothing to get
        wrong)."""
        den = self.tp + self.fp + self.fn
        return self.tp / den if den else 1.0

    @property
    def f1(self) -> float:
        """F1 score, 2tp / (2tp + fp + fn); 1.0 when the denominator is 0 (nothing to get wrong)."""
        den = 2 * self.tp + self.fp + self.fn
        return 2 * self.tp / den if den else 1.0

    @property
    def precision(self) -> float:
        """Precision, tp / (tp + fp); 1.0 when the denominator is 0 (nothing to get wrong)."""
        den = self.tp + self.fp
        return self.tp / den if den else 1.0

    @property
    def recall(self) -> float:
        """Recall, tp / (tp + fn); 1.0 when the denominator is 0 (nothing to get wrong)."""
        den = self.tp + self.fn
        return self.tp / den if den else 1.0


def unobserved_mask(observation: torch.Tensor) -> torch.Tensor:
    """Boolean B×1×H×W mask of the pixels unknown to the robot.

    Accepts the model input (B×3×H×W one-hot, channels free/unknown/obstacle: the unknown channel is
    read) or an observation map (B×1×H×W on the 0/0.5/1 scale: pixels equal to 0.5).
    """
    if observation.ndim != 4 or observation.shape[1] not in (1, 3):
        raise ValueError(
            "unobserved_mask: observation must be B×3×H×W (free, unknown, obstacle) or a B×1×H×W "
            f"0/0.5/1 map, got shape {tuple(observation.shape)}"
        )
    if observation.shape[1] == 3:
        return observation[:, UNKNOWN_CHANNEL : UNKNOWN_CHANNEL + 1] > 0.5
    return (observation - 0.5).abs() < 1e-3


def confusion_counts(
    pred: torch.Tensor, target: torch.Tensor, mask: torch.Tensor | None = None, threshold: float = THRESHOLD
) -> ConfusionCounts:
    """Obstacle confusion counts of B×1×H×W [0,1] maps, optionally only where ``mask`` is true."""
    check_maps(pred, target, "confusion_counts")
    p = pred > threshold
    t = target > threshold
    if mask is not None:
        if mask.shape != pred.shape:
            raise ValueError(
                f"confusion_counts: mask {tuple(mask.shape)} must match maps {tuple(pred.shape)}"
            )
        mask = mask.to(device=pred.device, dtype=torch.bool)
    else:
        mask = torch.ones_like(p)
    tp = int((p & t & mask).sum())
    fp = int((p & ~t & mask).sum())
    fn = int((~p & t & mask).sum())
    tn = int(mask.sum()) - tp - fp - fn
    return ConfusionCounts(tp, fp, fn, tn)


def obstacle_iou(
    pred: torch.Tensor, target: torch.Tensor, mask: torch.Tensor | None = None, threshold: float = THRESHOLD
) -> float:
    """Pooled obstacle IoU over the batch (1.0 when neither map has an obstacle in the mask)."""
    return confusion_counts(pred, target, mask, threshold).iou


def obstacle_f1(
    pred: torch.Tensor, target: torch.Tensor, mask: torch.Tensor | None = None, threshold: float = THRESHOLD
) -> float:
    """Pooled obstacle F1 (Dice) over the batch (1.0 when neither map has an obstacle in the mask)."""
    return confusion_counts(pred, target, mask, threshold).f1
