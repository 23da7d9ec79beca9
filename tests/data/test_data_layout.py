"""The on-disk layout: round trip, validation faults named with their file, manifest."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from sensemap_bench.data import layout
from sensemap_bench.world.types import UNKNOWN


def test_encode_decode_round_trip():
    rng = np.random.default_rng(1)
    obs = rng.choice(np.array([0.0, 0.5, 1.0], np.float32), size=(20, 24))
    gt = rng.integers(0, 2, size=(20, 24)).astype(np.uint8)
    img = layout.encode_obs(obs)
    assert img.shape == (20, 24, 3) and img.dtype == np.uint8
    assert set(np.unique(img)) <= {0, 255}
    assert np.all((img == 255).sum(-1) == 1)
    # channel order: blue (0) = free, green (1) = unknown, red (2) = obstacle
    assert np.array_equal(img[..., 0] == 255, obs == 0.0)
    assert np.array_equal(img[..., 1] == 255, obs == UNKNOWN)
    assert np.array_equal(img[..., 2] == 255, obs == 1.0)
    assert np.array_equal(layout.decode_obs(img), obs)
    g = layout.encode_gt(gt)
    assert set(np.unique(g)) <= {0, 255} and np.array_equal(g == 255, gt == 1)
    assert np.array_equal(layout.decode_gt(g), gt)


def test_files_round_trip(tmp_path):
    rng = np.random.default_rng(2)
    obs = rng.choice(np.array([0.0, 0.5, 1.0], np.float32), size=(16, 16))
    gt = rng.integers(0, 2, size=(16, 16)).astype(np.uint8)
    h_obs, h_gt = layout.write_pair(tmp_path, "train", "a.png", layout.encode_obs(obs), layout.encode_gt(gt))
    o = layout.read_obs(layout.obs_path(tmp_path, "train", "a.png"), (16, 16))
    g = layout.read_gt(layout.gt_path(tmp_path, "train", "a.png"), (16, 16))
    assert np.array_equal(layout.decode_obs(o), obs) and np.array_equal(layout.decode_gt(g), gt)
    # a viewer shows red for obstacle: RGB order of the file is the reverse of OpenCV's BGR
    raw = cv2.imread(str(layout.obs_path(tmp_path, "train", "a.png")), cv2.IMREAD_COLOR)
    r, c = np.argwhere(obs == 1.0)[0]
    assert tuple(raw[r, c]) == (0, 0, 255)
    assert h_obs == layout.sha256_bytes(layout.obs_path(tmp_path, "train", "a.png").read_bytes())
    assert h_gt == layout.sha256_bytes(layout.gt_path(tmp_path, "train", "a.png").read_bytes())


def test_dataset_round_trip_with_manifest(tiny_dataset):
    index = layout.validate_dataset(tiny_dataset)
    assert len(index["train"]) == 15 and len(index["test"]) == 6
    records = layout.read_manifest(tiny_dataset / layout.MANIFEST)
    assert [(r.split, r.name) for r in records] == [(s, n) for s in layout.SPLITS for n in index[s]]
    assert layout.manifest_text(records) == (tiny_dataset / layout.MANIFEST).read_text()


def test_frame_is_idempotent_and_one_hot():
    img = layout.encode_obs(np.zeros((10, 10), np.float32))
    framed = layout.add_frame(img, 2)
    assert layout.check_obs_image(framed) is None
    assert (framed[..., 2] == 255).sum() == 100 - 36
    assert np.array_equal(layout.add_frame(framed, 2), framed)


def _first(root, split="train", sub=layout.OBS_DIR):
    return sorted((root / split / sub).iterdir())[0]


def test_truncated_png_is_named(tiny_dataset):
    path = _first(tiny_dataset)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(layout.LayoutError, match=r"truncated PNG") as err:
        layout.validate_dataset(tiny_dataset)
    assert err.value.path == path and str(path) in str(err.value)


def test_wrong_size_is_named(tiny_dataset):
    path = _first(tiny_dataset, "test", layout.GT_DIR)
    path.write_bytes(layout.png_bytes(np.zeros((30, 32), np.uint8)))
    with pytest.raises(layout.LayoutError, match=r"wrong size 32×30, expected 32×32") as err:
        layout.validate_dataset(tiny_dataset, check_hashes=False)
    assert err.value.path == path


def test_grey_values_are_named(tiny_dataset):
    path = _first(tiny_dataset, "train", layout.GT_DIR)
    img = layout.read_gt(path)
    img[3, 4] = 128
    path.write_bytes(layout.png_bytes(img))
    with pytest.raises(layout.LayoutError, match=r"grey values: 1 pixels .*row 3, col 4") as err:
        layout.validate_dataset(tiny_dataset)
    assert err.value.path == path
    obs_path = _first(tiny_dataset)
    obs = layout.read_obs(obs_path)
    obs[0, 0] = (200, 0, 0)
    obs_path.write_bytes(layout.png_bytes(obs))
    with pytest.raises(layout.LayoutError, match=r"grey values"):
        layout.read_obs(obs_path)


def test_two_hot_pixels_are_named(tiny_dataset):
    path = _first(tiny_dataset)
    img = layout.read_obs(path)
    img[5, 6] = (255, 255, 0)
    path.write_bytes(layout.png_bytes(img))
    with pytest.raises(layout.LayoutError, match=r"not one-hot: 1 pixels with two .*row 5, col 6") as err:
        layout.validate_dataset(tiny_dataset)
    assert err.value.path == path


def test_missing_pair_is_named(tiny_dataset):
    path = _first(tiny_dataset, "test", layout.GT_DIR)
    path.unlink()
    with pytest.raises(layout.LayoutError, match=r"missing pair: no ground truth") as err:
        layout.scan_layout(tiny_dataset)
    assert err.value.path == tiny_dataset / "test" / layout.OBS_DIR / path.name


def test_wrong_channels_and_hash_mismatch(tiny_dataset):
    path = _first(tiny_dataset)
    path.write_bytes(layout.png_bytes(np.zeros((32, 32), np.uint8)))
    with pytest.raises(layout.LayoutError, match=r"expected a 3-channel colour image, got 1"):
        layout.read_obs(path)
    # a valid but different image: caught by the manifest's digest
    path.write_bytes(layout.png_bytes(layout.encode_obs(np.full((32, 32), 0.5, np.float32))))
    with pytest.raises(layout.LayoutError, match=r"SHA-256 differs") as err:
        layout.validate_dataset(tiny_dataset)
    assert err.value.path == path


def test_manifest_catches_map_leak(tiny_dataset):
    records = layout.read_manifest(tiny_dataset / layout.MANIFEST)
    leaked = [r if r.split == "train" else layout.SampleRecord(**{**r.__dict__, "map_id": "m0"}) for r in records]
    layout.write_manifest(tiny_dataset / layout.MANIFEST, leaked)
    with pytest.raises(layout.LayoutError, match=r"map\(s\) in both train and test: \['tiny/m0'\]"):
        layout.validate_dataset(tiny_dataset, check_hashes=False)
