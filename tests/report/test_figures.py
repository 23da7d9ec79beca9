"""Fig. 7 kernel and plot: known bands, one curve per explorer, a valid PNG; qualitative grid."""

from __future__ import annotations

import numpy as np
import pytest

from sensemap_bench.report import figures, schema
from tests.helpers.report_store import CURVE_TIMES, EXPLORE, curves, write_curves_csv

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_band_is_mean_and_std_over_episodes():
    values = curves((0.90, 0.96))
    band = figures.coverage_band(CURVE_TIMES, values)
    np.testing.assert_array_equal(band.time_s, CURVE_TIMES)
    ep0 = np.array([0.0, 0.45, 0.90, 0.90, 0.90])
    ep1 = np.array([0.0, 0.32, 0.64, 0.96, 0.96])
    np.testing.assert_allclose(values, [ep0, ep1], atol=1e-12)
    both = np.stack([ep0, ep1])
    np.testing.assert_allclose(band.mean, both.mean(0), atol=1e-12)
    np.testing.assert_allclose(band.upper, np.clip(both.mean(0) + both.std(0), 0, 1), atol=1e-12)
    np.testing.assert_allclose(band.lower, np.clip(both.mean(0) - both.std(0), 0, 1), atol=1e-12)
    assert band.episodes == 2


def test_band_clips_to_unit_interval():
    band = figures.coverage_band(np.array([0.0]), np.array([[0.0], [1.0]]))
    assert band.lower[0] == 0.0 and band.upper[0] == 1.0 and band.mean[0] == 0.5


def test_read_curve_round_trip(tmp_path):
    values = curves((0.9, 0.96, 0.5))
    time_s, got = figures.read_curve(write_curves_csv(tmp_path / "curves.csv", values))
    np.testing.assert_array_equal(time_s, CURVE_TIMES)
    np.testing.assert_allclose(got, values, atol=1e-6)


def test_one_curve_and_one_band_per_explorer(tmp_path):
    bands = {e: figures.coverage_band(CURVE_TIMES, curves(v[-1])) for e, v in EXPLORE.items()}
    fig = figures.plot_coverage(bands, {"frontier": "Frontier-base"})
    ax = fig.axes[0]
    assert len(ax.lines) == len(EXPLORE) == len(ax.collections)
    assert [line.get_label() for line in ax.lines] == [
        "Frontier-base (n=2)", "sensemap (n=2)", "sensemap_large (n=2)"]
    np.testing.assert_allclose(ax.lines[1].get_ydata(), bands["sensemap"].mean)
    png, svg = figures.save(fig, tmp_path / "fig7")
    assert png.read_bytes()[:8] == PNG_MAGIC
    img = figures.read_png(png)
    assert img.ndim == 3 and img.shape[0] > 300 and img.shape[1] > 600
    assert img[..., :3].std() > 0.05  # not a blank canvas
    assert svg.read_text().lstrip().startswith("<?xml") and "<svg" in svg.read_text()
    again = figures.save(figures.plot_coverage(bands, {"frontier": "Frontier-base"}), tmp_path / "again")
    assert [p.read_bytes() for p in again] == [png.read_bytes(), svg.read_bytes()]  # deterministic


def test_empty_figure_says_so():
    fig = figures.plot_coverage({})
    assert not fig.axes[0].lines and "no coverage curves" in fig.axes[0].texts[0].get_text()


@pytest.mark.parametrize("content,needle", [
    ("time_s,mean,std\n0,0.1,0\n", "episode columns ep0"),
    ("t,ep0\n0,0.1\n", "expected a column 'time_s'"),
    ("time_s,mean,std,ep0\n0,0.1,0,high\n", "non-numeric"),
    ("time_s,mean,std,ep0\n", "no rows"),
    ("time_s,mean,std,ep0\n5,0,0,0\n1,0,0,0\n", "must increase"),
    ("", "not a readable CSV"),
])
def test_bad_curve_file_names_the_fault(tmp_path, content, needle):
    path = tmp_path / "curves.csv"
    path.write_text(content)
    with pytest.raises(ValueError, match="curves.csv") as err:
        figures.read_curve(path)
    assert needle in str(err.value)


def test_curve_artifact_is_the_explore_tasks():
    assert schema.CURVE_ARTIFACT == "explore/curves.csv"


def test_qualitative_grid_one_panel_per_image(tmp_path):
    imgs = [(f"run {i}", np.random.default_rng(i).random((20, 60, 3))) for i in range(3)]
    fig = figures.qualitative_grid(imgs)
    assert len(fig.axes) == 3 and [a.get_title(loc="left") for a in fig.axes] == ["run 0", "run 1", "run 2"]
    centres = [a.get_position().y0 for a in fig.axes]
    assert centres == sorted(centres, reverse=True) and len(set(centres)) == 3  # wide images: stacked
    tall = figures.qualitative_grid([(f"r{i}", np.zeros((80, 30, 3))) for i in range(2)])
    ys = [a.get_position().y0 for a in tall.axes]
    assert ys == pytest.approx([ys[0]] * 2)  # tall images: side by side
    (png,) = figures.save(fig, tmp_path / "grid", ("png",))
    assert png.read_bytes()[:8] == PNG_MAGIC
