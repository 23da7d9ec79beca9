"""Obstacle IoU/F1: hand-counted cases, thresholding convention, the unobserved mask."""

import pytest
import torch

from sensemap_bench.metrics import confusion_counts, obstacle_f1, obstacle_iou, unobserved_mask


def m(rows):
    return torch.tensor(rows, dtype=torch.float32)[None, None]


def test_hand_counted():
    pred = m([[0.9, 0.9], [0.1, 0.6]])
    gt = m([[1, 0], [1, 1]])
    c = confusion_counts(pred, gt)
    assert (c.tp, c.fp, c.fn, c.tn) == (2, 1, 1, 0)
    assert obstacle_iou(pred, gt) == pytest.approx(2 / 4)
    assert obstacle_f1(pred, gt) == pytest.approx(4 / 6)
    assert c.precision == pytest.approx(2 / 3) and c.recall == pytest.approx(2 / 3)


def test_unknown_half_is_not_obstacle():
    assert confusion_counts(m([[0.5]]), m([[1.0]])).fn == 1


def test_identical_give_one_and_shift_noise_worse(maps):
    gt = maps["gt"]
    assert obstacle_iou(gt, gt) == 1.0 and obstacle_f1(gt, gt) == 1.0
    for kind in ("shifted", "noised"):
        assert obstacle_iou(maps[kind], gt) < 0.8
        assert obstacle_f1(maps[kind], gt) < 0.9


def test_empty_maps_agree_perfectly():
    z = torch.zeros(1, 1, 4, 4)
    assert obstacle_iou(z, z) == 1.0 and obstacle_f1(z, z) == 1.0


def test_unobserved_mask_from_input_and_from_map():
    obs_map = m([[0.0, 0.5], [1.0, 0.5]])
    onehot = torch.cat([(obs_map == 0), (obs_map == 0.5), (obs_map == 1)], dim=1).float()
    expect = torch.tensor([[False, True], [False, True]])[None, None]
    assert torch.equal(unobserved_mask(onehot), expect)
    assert torch.equal(unobserved_mask(obs_map), expect)
    with pytest.raises(ValueError, match="B×3×H×W"):
        unobserved_mask(torch.zeros(1, 2, 2, 2))


def test_mask_restricts_counts():
    pred = m([[1.0, 0.0], [1.0, 0.0]])
    gt = m([[1.0, 1.0], [1.0, 1.0]])
    mask = torch.tensor([[True, False], [True, False]])[None, None]  # only the correctly predicted column
    assert obstacle_iou(pred, gt) == pytest.approx(0.5)
    assert obstacle_iou(pred, gt, mask) == 1.0
    assert confusion_counts(pred, gt, mask).total == 2


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_a_non_finite_pixel_is_an_error_not_a_free_cell(bad):
    gt = m([[1.0, 1.0], [0.0, 0.0]])
    pred = m([[0.9, bad], [0.1, 0.1]])  # thresholded, NaN > 0.5 is False: it would have been "free"
    for score in (confusion_counts, obstacle_iou, obstacle_f1):
        with pytest.raises(ValueError, match=r"confusion_counts: pred has 1 non-finite value\(s\) \(NaN/inf\) of 4"):
            score(pred, gt)
    with pytest.raises(ValueError, match=r"confusion_counts: target has 1 non-finite"):
        confusion_counts(gt, pred)
