"""MapMetrics over a loader: the flat dict, perfect scores for a perfect predictor, worse for a bad one."""

import pytest
import torch
from torch import nn

from sensemap_bench.metrics import MapMetrics, default_unpack

KEYS = {"ssim", "ssim_std", "lpips", "fid", "mse", "iou", "f1", "precision", "recall", "iou_unobserved", "f1_unobserved",
        "precision_unobserved", "recall_unobserved", "unobserved_fraction", "n_samples", "params"}  # fmt: skip


def observation_of(gt: torch.Tensor, seen_cols: int) -> torch.Tensor:
    """One-hot input (free, unknown, obstacle): the left ``seen_cols`` columns observed, the rest unknown."""
    seen = torch.zeros_like(gt, dtype=torch.bool)
    seen[..., :seen_cols] = True
    return torch.cat([seen & (gt == 0), ~seen, seen & (gt == 1)], dim=1).float()


class Oracle(nn.Module):
    """Returns the ground truth as confident logits (it peeks at a stored target)."""

    def __init__(self, gt):
        super().__init__()
        self.scale = nn.Parameter(torch.tensor(20.0))
        self.gt = gt

    def forward(self, x):
        return self.scale * (self.gt[: len(x)] - 0.5)


class CopyObservation(nn.Module):
    """Predicts the observation as is: obstacle where seen, free elsewhere (no prediction at all)."""

    def __init__(self):
        super().__init__()
        self.scale = nn.Parameter(torch.tensor(20.0))

    def forward(self, x):
        return self.scale * (x[:, 2:3] - 0.5)


@pytest.fixture(scope="module")
def metrics():
    return MapMetrics(pretrained=False, seed=0)


def test_perfect_prediction(metrics, maps):
    gt = maps["gt"][:2]
    loader = [(observation_of(gt, 32), gt)]
    model = Oracle(gt).train()
    out = metrics.evaluate(model, loader)
    assert set(out) == KEYS and model.training  # mode restored
    assert out["ssim"] == pytest.approx(1.0, abs=1e-4) and out["lpips"] == pytest.approx(0.0, abs=1e-4)
    assert out["fid"] == pytest.approx(0.0, abs=1e-3) and out["mse"] < 1e-6
    assert out["iou"] == out["f1"] == out["iou_unobserved"] == out["f1_unobserved"] == 1.0
    assert out["unobserved_fraction"] == pytest.approx(0.5) and out["n_samples"] == 2 and out["params"] == 1


def test_copying_the_observation_fails_on_unobserved_pixels(metrics, maps):
    gt = maps["gt"][:2]
    loader = [{"input": observation_of(gt[:1], 32), "target": gt[:1]},
              {"input": observation_of(gt[1:], 32), "target": gt[1:]}]  # fmt: skip
    out = metrics.evaluate(CopyObservation(), loader)
    assert out["n_samples"] == 2
    assert out["iou_unobserved"] == 0.0 and out["recall_unobserved"] == 0.0  # predicts nothing there
    assert out["iou"] > 0.3 and out["precision"] == 1.0
    assert out["ssim"] < 0.9 and out["lpips"] > 0.01 and out["fid"] > 1e-3


def test_update_compute_and_errors(maps):
    mm = MapMetrics(pretrained=False, lpips=False, fid=False)
    with pytest.raises(ValueError, match="before any update"):
        mm.compute()
    gt = maps["gt"]
    mm.update(maps["noised"], gt.to(torch.uint8), observation_of(gt, 64))
    out = mm.compute()
    assert "lpips" not in out and "fid" not in out and out["unobserved_fraction"] == 0.0
    assert 0 < out["iou"] < 1
    with pytest.raises(ValueError, match="logits"):
        mm.update(torch.randn_like(gt) * 4, gt, observation_of(gt, 64))
    with pytest.raises(KeyError, match="'input' and 'target'"):
        default_unpack({"x": 1})


def test_a_nan_prediction_fails_every_metric_naming_it_and_the_batch(maps):
    from sensemap_bench.metrics import FIDMetric, LPIPSMetric, ssim

    gt = maps["gt"][:2]
    obs = observation_of(gt, 32)
    nan = gt.clone()
    nan[1, 0, 5, 7] = float("nan")
    mm = MapMetrics(pretrained=False, seed=0)
    mm.update(gt, gt, obs)  # batch 0 is fine
    with pytest.raises(ValueError, match=r"MapMetrics \(ssim, mse, iou/f1, lpips, fid\), batch 1: pred has 1 "
                                         r"non-finite value\(s\) \(NaN/inf\)"):
        mm.update(nan, gt, obs)
    assert mm.compute()["n_samples"] == 2, "the failed batch added nothing"
    with pytest.raises(ValueError, match=r"^ssim: pred has 1 non-finite"):
        ssim(nan, gt)
    lp, fid = LPIPSMetric(False, 0), FIDMetric(False, 0)
    lp.update(gt, gt)
    with pytest.raises(ValueError, match=r"^lpips, batch 1: pred has 1 non-finite"):
        lp.update(nan, gt)
    with pytest.raises(ValueError, match=r"^fid, batch 0: target has 1 non-finite"):
        fid.update(gt, nan)


def test_evaluation_of_a_nan_model_fails_naming_the_batch(maps):
    gt = maps["gt"][:2]

    class NaNAfterFirst(nn.Module):
        def __init__(self):
            super().__init__()
            self.calls = nn.Parameter(torch.tensor(0.0), requires_grad=False)

        def forward(self, x):
            self.calls += 1
            out = 20.0 * (gt[: len(x)] - 0.5)
            return out * float("nan") if self.calls > 1 else out

    loader = [(observation_of(gt, 32), gt), (observation_of(gt, 32), gt)]
    with pytest.raises(ValueError, match=r"MapMetrics \(ssim, mse, iou/f1\), batch 1: pred has 8192 non-finite"):
        MapMetrics(pretrained=False, lpips=False, fid=False).evaluate(NaNAfterFirst(), loader)
