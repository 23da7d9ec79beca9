"""FID (Heusel et al. 2017) with pytorch-fid's Inception-v3 pool3 features (2048-d) over predicted vs GT maps.

Features come from pytorch-fid's ``InceptionV3`` (input [0, 1], bilinear resize to 299, scaled to
[−1, 1] inside), the 1-channel maps replicated to RGB; weights via
:mod:`sensemap_bench.metrics.backbones` (never downloaded).

Small sample counts. pytorch-fid takes ``scipy.linalg.sqrtm`` of the 2048×2048 product of covariances;
with fewer than 2048 samples both covariances are singular and sqrtm is ill-conditioned (complex parts,
its ``eps`` retry), which is exactly the regime of a CPU demo. :func:`frechet_distance_from_features`
therefore uses exact identities instead: with centred feature matrices A₁ (n₁×d), A₂ (n₂×d),

* tr Σᵢ = ‖Aᵢ‖²_F / (nᵢ − 1)
* tr (Σ₁Σ₂)^½ = ‖A₁A₂ᵀ‖_* / √((n₁−1)(n₂−1))  (nuclear norm: the non-zero eigenvalues of Σ₁Σ₂ are the
  squared singular values of A₁A₂ᵀ, scaled)

which needs only an n₁×n₂ SVD and is exact for any n ≥ 2. For more samples than dimensions it uses
tr (Σ₁^½ Σ₂ Σ₁^½)^½ with symmetric eigendecompositions (no non-symmetric sqrtm either). Both agree with
pytorch-fid's ``calculate_frechet_distance`` where that one is well conditioned (tested).

The *estimator* remains biased upward at small n (Chong & Forsyth 2020): FIDs are only comparable
between runs evaluated on the same number of samples; demo-scale FIDs are not comparable with the
paper's. At least 2 samples per side are required.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from sensemap_bench.metrics import backbones
from sensemap_bench.metrics._checks import check_maps

FEATURE_DIM: int = 2048


def frechet_distance(mu1: np.ndarray, sigma1: np.ndarray, mu2: np.ndarray, sigma2: np.ndarray) -> float:
    """‖μ₁−μ₂‖² + tr Σ₁ + tr Σ₂ − 2 tr (Σ₁^½ Σ₂ Σ₁^½)^½ via symmetric eigendecompositions (float64)."""
    mu1, mu2 = np.asarray(mu1, np.float64), np.asarray(mu2, np.float64)
    s1, s2 = np.asarray(sigma1, np.float64), np.asarray(sigma2, np.float64)
    if mu1.shape != mu2.shape or s1.shape != s2.shape or s1.shape != (mu1.size, mu1.size):
        raise ValueError(
            f"frechet_distance: inconsistent shapes mu {mu1.shape}/{mu2.shape}, sigma {s1.shape}/{s2.shape}"
        )
    w, v = np.linalg.eigh((s1 + s1.T) / 2)
    root1 = (v * np.sqrt(np.clip(w, 0, None))) @ v.T
    m = root1 @ s2 @ root1
    tr_covmean = np.sqrt(np.clip(np.linalg.eigvalsh((m + m.T) / 2), 0, None)).sum()
    diff = mu1 - mu2
    return float(max(diff @ diff + np.trace(s1) + np.trace(s2) - 2 * tr_covmean, 0.0))


def frechet_distance_from_features(feats1: np.ndarray, feats2: np.ndarray) -> float:
    """FID between two feature sets (n₁×d, n₂×d), exact for small n (see module docstring)."""
    a = np.asarray(feats1, np.float64)
    b = np.asarray(feats2, np.float64)
    if a.ndim != 2 or b.ndim != 2 or a.shape[1] != b.shape[1]:
        raise ValueError(f"fid: feature sets must be n×d with the same d, got {a.shape} and {b.shape}")
    n1, n2 = len(a), len(b)
    if n1 < 2 or n2 < 2:
        raise ValueError(f"fid: needs at least 2 samples per side for a covariance, got {n1} and {n2}")
    mu1, mu2 = a.mean(0), b.mean(0)
    if max(n1, n2) > a.shape[1]:
        return frechet_distance(mu1, np.cov(a, rowvar=False), mu2, np.cov(b, rowvar=False))
    a = a - mu1
    b = b - mu2
    tr1 = np.einsum("ij,ij->", a, a) / (n1 - 1)
    tr2 = np.einsum("ij,ij->", b, b) / (n2 - 1)
    tr_covmean = np.linalg.svd(a @ b.T, compute_uv=False).sum() / np.sqrt((n1 - 1) * (n2 - 1))
    diff = mu1 - mu2
    return float(max(diff @ diff + tr1 + tr2 - 2 * tr_covmean, 0.0))


class FIDMetric(nn.Module):
    """Accumulating FID: ``update(pred, target)`` per batch, ``compute()`` over everything seen.

    ``pred`` features form the "generated" set, ``target`` features the "real" one. Features are kept
    (float32, 8 KiB per map) so the exact small-n formula can be used; ``chunk`` bounds the Inception
    batch (each 299×299 activation stack is large on CPU).
    """

    def __init__(self, pretrained: bool, seed: int = 0, chunk: int = 32):
        super().__init__()
        self.pretrained = bool(pretrained)
        self.net = backbones.fid_inception(self.pretrained, seed)
        self.chunk = int(chunk)
        self._pred: list[torch.Tensor] = []
        self._target: list[torch.Tensor] = []

    @property
    def weights_tag(self) -> str:
        """Which Inception weights this FID uses (pretrained or seeded random), for run tags."""
        return backbones.weights_tag(self.pretrained)

    def train(self, mode: bool = True) -> FIDMetric:  # Inception's BatchNorms must stay in eval mode
        """Keep the metric in eval mode whatever ``mode`` says; returns self."""
        return super().train(False)

    @torch.no_grad()
    def features(self, maps: torch.Tensor) -> torch.Tensor:
        """Pool3 features (N×2048, float32, CPU) of B×1×H×W maps in [0, 1]."""
        dev = next(self.net.parameters()).device
        out = []
        for part in maps.split(self.chunk):
            x = part.float().to(dev).expand(-1, 3, -1, -1)
            out.append(self.net(x)[0].flatten(1).float().cpu())
        return torch.cat(out) if out else torch.empty(0, FEATURE_DIM)

    def update(self, pred: torch.Tensor, target: torch.Tensor) -> None:
        """Add the Inception features of a batch of predicted and target maps."""
        check_maps(pred, target, "fid", batch=len(self._pred))
        self._pred.append(self.features(pred))
        self._target.append(self.features(target))

    @property
    def num_samples(self) -> int:
        """Number of predicted maps accumulated so far."""
        return sum(len(f) for f in self._pred)

    def compute(self) -> float:
        """FID between the accumulated predicted and target features."""
        if not self._pred:
            raise ValueError("fid: compute() called before any update()")
        return frechet_distance_from_features(torch.cat(self._pred).numpy(), torch.cat(self._target).numpy())

    def reset(self) -> None:
        """Drop the accumulated features."""
        self._pred.clear()
        self._target.clear()
