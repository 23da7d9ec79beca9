"""FID: exact small-sample Fréchet distance, ≈0 for identical sets, larger for damaged ones."""

import numpy as np
import pytest
import torch
from pytorch_fid.fid_score import calculate_frechet_distance

from sensemap_bench.metrics import FIDMetric, frechet_distance, frechet_distance_from_features


def features(n, d, seed, shift=0.0):
    rng = np.random.default_rng(seed)
    mix = rng.normal(size=(d, d)) / np.sqrt(d)
    return rng.normal(size=(n, d)) @ mix + shift


def test_matches_pytorch_fid_when_well_conditioned():
    a, b = features(600, 32, 0), features(500, 32, 1, shift=0.3)
    ref = calculate_frechet_distance(a.mean(0), np.cov(a, rowvar=False), b.mean(0), np.cov(b, rowvar=False))
    assert frechet_distance_from_features(a, b) == pytest.approx(ref, rel=1e-6)
    assert frechet_distance(
        a.mean(0), np.cov(a, rowvar=False), b.mean(0), np.cov(b, rowvar=False)
    ) == pytest.approx(ref, rel=1e-6)


def test_small_sample_route_is_exact():
    """Fewer samples than dimensions (singular covariances): the Gram/SVD route equals the eigh route."""
    a, b = features(12, 96, 2), features(9, 96, 3, shift=0.1)
    via_cov = frechet_distance(a.mean(0), np.cov(a, rowvar=False), b.mean(0), np.cov(b, rowvar=False))
    assert frechet_distance_from_features(a, b) == pytest.approx(via_cov, rel=1e-6)
    assert frechet_distance_from_features(a, a) == pytest.approx(0.0, abs=1e-9)


def test_needs_two_samples():
    with pytest.raises(ValueError, match="at least 2 samples"):
        frechet_distance_from_features(np.zeros((1, 4)), np.zeros((5, 4)))


@pytest.fixture(scope="module")
def fid():
    return FIDMetric(pretrained=False, seed=0)


@pytest.mark.slow
def test_identical_near_zero_damaged_worse(fid, maps):
    gt = maps["gt"][:3]  # few maps: each is resized to Inception's 299 px
    fid.reset()
    fid.update(gt[:1], gt[:1])
    fid.update(gt[1:], gt[1:])
    assert fid.num_samples == 3
    same = fid.compute()
    assert same == pytest.approx(0.0, abs=1e-3)
    real = fid.features(gt).numpy()
    for kind in ("shifted", "noised"):
        other = fid.features(maps[kind][:3]).numpy()
        assert frechet_distance_from_features(other, real) > same + 0.5


def test_features_are_pool3_and_seeded(fid, maps):
    f = fid.features(maps["gt"][:1])
    assert f.shape == (1, 2048) and f.dtype == torch.float32
    again = FIDMetric(pretrained=False, seed=0).features(maps["gt"][:1])
    torch.testing.assert_close(f, again)
    assert fid.weights_tag == "random"
