"""Datasets that cannot serve a task: a build whose splits cannot train or test fails at build time
naming the counts; a manifest that no longer matches the files fails every load, in both splits."""

from __future__ import annotations

import pytest

from sensemap_bench.data import builder, layout
from sensemap_bench.data.datamodule import SenseMapDataModule
from tests.faults.faults_helpers import APP_TIMEOUT, failed_with, statuses
from tests.helpers.app import run_app
from tests.helpers.data import make_tiny_dataset

TINY = [
    "dataset.crop_size=32", "dataset.sample_every_k=3", "dataset.samples_per_episode=3",
    "dataset.source.n_plans=12", "dataset.source.kinds=[apartment]", "world.meters_per_pixel=0.125",
    "world.lidar.range_px=16", "world.lidar.beams=180", "dataset.workers=1",
]  # fmt: skip


def drop_manifest_row(root, split: str) -> str:
    manifest = root / layout.MANIFEST
    lines = manifest.read_text().splitlines(keepends=True)
    i = next(i for i, ln in enumerate(lines) if f",{split}," in ln)
    manifest.write_text("".join(lines[:i] + lines[i + 1 :]))
    return lines[i].split(",", 1)[0]


def test_split_fault_names_the_counts():
    assert builder.split_fault(40, 0, 2, 0) == (
        "train 40 samples (2 maps), test 0 samples (0 maps): training needs >= 2 train maps "
        "(validation is carved by map) and testing >= 2 test samples"
    )
    assert builder.split_fault(20, 1, 1, 1, val_fraction=0.0) is not None
    assert builder.split_fault(20, 5, 2, 1) is None
    assert builder.split_fault(20, 5, 1, 1, val_fraction=0.0) is None


@pytest.mark.slow
def test_build_refuses_a_split_that_cannot_serve(tmp_path, compose):
    cfg = compose(*TINY, "dataset.samples=4", f"paths.datasets={tmp_path}")
    with pytest.raises(
        ValueError,
        match=r"cannot serve training and testing: train 4 samples \(1 maps\), "
        r"test 0 samples \(0 maps\).*dataset.samples \(now 4\)",
    ):
        builder.build_dataset(cfg, progress=False, require_splits=True)
    assert not [p for p in tmp_path.iterdir() if not p.name.startswith(".")]  # nothing assembled


@pytest.mark.parametrize("split", ["train", "test"])
def test_manifest_row_deleted_fails_every_load(tmp_path, split):
    root = make_tiny_dataset(tmp_path / "ds", n_train=6, n_test=3)
    name = drop_manifest_row(root, split)
    n = {"train": 6, "test": 3}[split]
    expect = (
        f"{root / layout.MANIFEST}: {split}: lists {n - 1} samples, {n} on disk; first difference: "
        f"{layout.obs_path(root, split, name)}"
    )
    with pytest.raises(layout.LayoutError) as err:
        layout.load_index(root)
    assert str(err.value) == expect
    with pytest.raises(layout.LayoutError, match="lists"):
        SenseMapDataModule(root, batch_size=2).setup("fit")


def test_full_verification_on_request(tmp_path):
    root = make_tiny_dataset(tmp_path / "ds", n_train=4, n_test=2)
    bad = layout.gt_path(root, "test", "test0001.png")
    img = layout.read_gt(bad)
    img[0, 0] = 255 - img[0, 0]
    bad.write_bytes(layout.png_bytes(img))  # a valid PNG whose digest no longer matches
    layout.load_index(root)  # the cheap checks cannot see it
    with pytest.raises(layout.LayoutError, match="SHA-256 differs"):
        layout.load_index(root, verify=True)


@pytest.mark.slow
def test_small_build_through_the_app(store):
    out = run_app(
        ["task=build_dataset", "task.progress=false", *TINY, "dataset.samples=12"],
        store.env,
        store.root,
        timeout=APP_TIMEOUT,
    )
    failed_with(out, "cannot serve training and testing: train 12 samples (1 maps), test 0 samples")
    assert statuses(store.uri, "build_dataset") == ["FAILED"]


@pytest.mark.slow
@pytest.mark.parametrize("task", ["stats", "train"])
def test_manifest_row_deleted_through_the_app(store, tmp_path, task):
    root = make_tiny_dataset(tmp_path / "ds", n_train=6, n_test=3)
    drop_manifest_row(root, "test")
    args = [
        f"task={task}",
        f"++dataset.root={root}",
        "++pretrained=false",
        "task.progress=false" if task == "stats" else "datamodule.batch_size=2",
        "dataset.workers=1",
    ]
    out = run_app(args, {**store.env, "OMP_NUM_THREADS": "1"}, store.root, timeout=APP_TIMEOUT)
    failed_with(out, f"{root / layout.MANIFEST}: test: lists 2 samples, 3 on disk")
    assert statuses(store.uri, task) == ["FAILED"]
