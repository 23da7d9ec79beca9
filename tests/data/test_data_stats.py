"""Tables 1–3: counts, summaries, frame variants, paper values, contact sheet."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from sensemap_bench.data import dataset_stats, layout


def _pair():
    obs = np.full((10, 10), 0.5, np.float32)
    obs[2:6, 2:6] = 0.0  # 16 free
    obs[6, 2:6] = 1.0  # 4 obstacle
    gt = np.ones((10, 10), np.uint8)
    gt[1:9, 1:9] = 0  # 64 free, 36 obstacle
    return layout.encode_obs(obs), layout.encode_gt(gt)


def test_count_pair_with_and_without_frame():
    obs, gt = _pair()
    c = dataset_stats.count_pair(obs, gt, frames=(0, 2))
    assert c[0].tolist() == [16, 80, 4, 64, 36]
    # a 2-px frame covers 64 border pixels, none of them free here
    assert c[1].tolist() == [16, 100 - 64 - 16 - 4 + 0, 4 + 64, 64, 36]
    framed = layout.add_frame(obs, 2)
    assert dataset_stats.count_pair(framed, gt)[0].tolist() == c[1].tolist()


def test_tables_from_a_dataset(tiny_dataset):
    counts = dataset_stats.collect_counts(tiny_dataset, frames=(0, 2), workers=2, progress=False)
    assert len(counts) == 2 * 21
    plain = counts[counts.frame == 0]
    assert (plain[list(dataset_stats.COUNT_COLUMNS[:3])].sum(axis=1) == 32 * 32).all()
    result = dataset_stats.compute_tables(counts, dataset_stats.paper_values())
    t = result.table
    cov = t[(t.split == "all") & (t.frame == 0) & (t.row == "coverage")].set_index("statistic")
    expected = (plain.obs_free / plain.gt_free).to_numpy()
    assert cov.loc["mean", "ours"] == pytest.approx(expected.mean())
    assert cov.loc["var", "ours"] == pytest.approx(expected.var())
    assert cov.loc["mean", "paper"] == 0.34
    # frame never lowers the obstacle count and its minimum is at least the frame's area
    obst = t[(t.split == "all") & (t.row == "obstacle") & (t.table == "table1_obs_pixels")]
    assert obst[(obst.frame == 2) & (obst.statistic == "min")].ours.item() >= 32 * 32 - 28 * 28
    md = dataset_stats.markdown(result, "tiny", dataset_stats.paper_values())
    assert "Table 1" in md and "(0.340)" in md and "2-pixel obstacle frame" in md
    metrics = dataset_stats.headline(result)
    assert metrics["samples_all"] == 21 and "frame0/coverage_mean" in metrics


def test_paper_values_are_consistent():
    p = dataset_stats.paper_values()
    area = p["crop_size"] ** 2
    t1 = p["table1_obs_pixels"]
    assert sum(t1[k]["mean"] for k in ("free", "unknown", "obstacle")) == pytest.approx(area, abs=0.1)
    t2 = p["table2_gt_pixels"]
    assert t2["free"]["mean"] + t2["obstacle"]["mean"] == pytest.approx(area)
    assert p["samples"]["train"] + p["samples"]["test"] == p["samples"]["total"]


def test_contact_sheet(tiny_dataset, tmp_path):
    out = dataset_stats.contact_sheet(tiny_dataset, tmp_path / "sheet.png", n=4)
    img = cv2.imread(str(out))
    assert img is not None and img.shape[0] > 100 and img.shape[1] > 100


def test_crops_without_an_obstacle_are_counted_as_excluded_from_the_ratio():
    import pandas as pd

    # four 10×10 crops: two with obstacles (ratio 90/10 = 9 and 80/20 = 4), one all free (no ratio), one all obstacle (ratio 0)
    counts = pd.DataFrame({
        "split": ["train"] * 4, "name": list("abcd"), "frame": 0, "obs_free": [10, 10, 10, 0],
        "obs_unknown": [90, 90, 90, 100], "obs_obstacle": 0, "gt_free": [90, 80, 100, 0],
        "gt_obstacle": [10, 20, 0, 100], "area": 100,
    })  # fmt: skip
    result = dataset_stats.compute_tables(counts)
    t = result.table[(result.table.split == "all")].set_index(["row", "statistic"])
    assert t.loc[("ratio_free_obstacle", "mean"), "ours"] == pytest.approx((9 + 4 + 0) / 3)
    assert t.loc[("ratio_free_obstacle", "mean"), "excluded"] == 1
    assert t.loc[("coverage", "mean"), "excluded"] == 1  # the all-obstacle crop has no free pixel
    assert (t.loc[("free", "mean"), "excluded"] == 0).all()  # Table 1's and Table 2's free rows
    md = dataset_stats.markdown(result, "handmade")
    assert "ratio_free_obstacle: 1 crop(s) excluded from every statistic (no ground-truth obstacle pixel" in md
    assert "coverage: 1 crop(s) excluded" in md
    metrics = dataset_stats.headline(result)
    assert metrics["frame0/ratio_free_obstacle_excluded"] == 1 and metrics["frame0/coverage_excluded"] == 1
