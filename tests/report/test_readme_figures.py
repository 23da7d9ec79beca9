"""The README's pictures are written from a report's figures, small, and a missing figure is named."""

import numpy as np
import pytest
from PIL import Image

from sensemap_bench.report import readme_figures


def _figure(path, w, h, seed):
    rng = np.random.default_rng(seed)
    arr = np.full((h, w, 3), 255, np.uint8)
    arr[h // 4 : h // 2, :, :] = rng.integers(0, 255, (h // 2 - h // 4, w, 3), dtype=np.uint8)
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(arr).save(path)


def test_pictures_are_downsized_copies_of_the_report_figures(tmp_path):
    report = tmp_path / "reports" / "demo"
    _figure(report / "figures" / "fig7_coverage.png", 1800, 900, 0)
    _figure(report / "figures" / "qualitative_prediction.png", 600, 400, 1)
    paths = readme_figures.write_readme_figures(report, tmp_path / "docs", max_width=900)
    assert [p.name for p in paths] == ["demo_coverage.png", "demo_predictions.png"]
    with Image.open(paths[0]) as a, Image.open(paths[1]) as b:
        assert a.size == (900, 450)  # wide figure shrunk, aspect kept
        assert b.size == (600, 400)  # narrow one kept as it is
        assert a.mode == "P" and len(a.getpalette()) // 3 <= 128
        # same picture: the white margins stay white, the band keeps its colours' mean
        small = np.asarray(b.convert("RGB"), float)
        with Image.open(report / "figures" / "qualitative_prediction.png") as src:
            big = np.asarray(src.convert("RGB"), float)
        assert np.abs(small.mean((0, 1)) - big.mean((0, 1))).max() < 8
    assert not list((tmp_path / "docs").glob("*.tmp.png"))


def test_a_missing_figure_is_named(tmp_path):
    report = tmp_path / "r"
    _figure(report / "figures" / "fig7_coverage.png", 100, 50, 0)
    with pytest.raises(FileNotFoundError, match=r"qualitative_prediction\.png.*build the report first"):
        readme_figures.write_readme_figures(report, tmp_path / "docs")
    assert readme_figures.main(["--report", str(report), "--out", str(tmp_path / "docs")]) == 1
