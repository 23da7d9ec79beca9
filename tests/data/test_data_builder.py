"""The builder: split by map, byte-identical rebuilds, resume after a crash, dataset identity."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sensemap_bench.data import builder, identity, layout
from tests.helpers.config import compose_config
from tests.helpers.maps import SHARED_DATA

NO_SOURCE = [
    "dataset.samples=24", "dataset.crop_size=32", "dataset.sample_every_k=3", "dataset.samples_per_episode=3",
    "dataset.starts_per_map=2", "world.meters_per_pixel=0.125", "world.lidar.range_px=16", "world.lidar.beams=180",
]
TINY = [*NO_SOURCE, "dataset.source.n_plans=12", "dataset.source.kinds=[apartment]"]


def tiny_cfg(tmp_path: Path, *extra: str, base: list[str] = TINY):
    return compose_config(*base, f"paths.datasets={tmp_path}", *extra)


def tree_bytes(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def test_split_of_keeps_ratio_in_every_prefix():
    splits = [builder.split_of(i, 0.75) for i in range(400)]
    for n in (4, 40, 400):
        assert splits[:n].count("test") == n // 4
    assert {builder.split_of(i, 1.0) for i in range(10)} == {"train"}


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("datasets")
    cfg = tiny_cfg(tmp, "dataset.workers=2")
    return cfg, builder.build_dataset(cfg, progress=False)


@pytest.mark.slow
def test_build_layout_and_no_map_leak(built):
    cfg, report = built
    assert report.built and report.samples == 24 and report.path == identity.dataset_dir(cfg)
    index = layout.validate_dataset(report.path)  # every file, digests, and no map in both splits
    assert len(index["train"]) == report.train and len(index["test"]) == report.test
    records = layout.read_manifest(report.path / layout.MANIFEST)
    maps = layout.maps_by_split(records)
    assert maps["train"] and maps["test"] and not (maps["train"] & maps["test"])
    assert all(0.0 < r.coverage <= 1.0 for r in records)
    obs = layout.read_obs(layout.obs_path(report.path, records[0].split, records[0].name))
    assert obs.shape == (32, 32, 3)
    # the robot's cell is the crop centre and it is observed free
    assert obs[16, 16, 0] == 255
    assert not list(report.path.parent.glob(".*.partial"))


@pytest.mark.slow
def test_rebuild_is_byte_identical_with_other_worker_count(built, tmp_path):
    _cfg, report = built
    again = builder.build_dataset(tiny_cfg(tmp_path, "dataset.workers=1"), progress=False)
    assert again.dataset_id == report.dataset_id
    assert tree_bytes(again.path) == tree_bytes(report.path)


def test_existing_dataset_is_found_not_rebuilt(built):
    cfg, report = built
    again = builder.build_dataset(cfg, progress=False)
    assert not again.built and again.path == report.path and again.samples == report.samples
    assert builder.ensure_dataset(cfg, progress=False) == report.path


def test_resume_after_crash(built, tmp_path, monkeypatch):
    _, clean = built
    cfg = tiny_cfg(tmp_path, "dataset.workers=1")
    real = builder.simulate_map
    calls: list[str] = []

    def crashing(job, settings):
        calls.append(job.map_id)
        if len(calls) == 3:
            raise KeyboardInterrupt("simulated crash")
        return real(job, settings)

    monkeypatch.setattr(builder, "simulate_map", crashing)
    with pytest.raises(KeyboardInterrupt):
        builder.build_dataset(cfg, progress=False)
    dest = identity.dataset_dir(cfg)
    partial = dest.parent / f".{dest.name}.partial"
    assert not dest.exists() and partial.is_dir()
    shards = sorted(p for p in (partial / builder.SHARDS).iterdir())
    assert len(shards) == 2
    # a crash inside a shard write leaves a temp folder with a truncated file: it must not survive
    junk = partial / builder.SHARDS / f"{builder.TMP_PREFIX}000002-x-1" / "train" / "obs"
    junk.mkdir(parents=True)
    (junk / "cut.png").write_bytes(b"\x89PNG\r\n\x1a\n\x00")
    # and a finished shard whose file went bad (e.g. a power cut) is redone, not reused
    bad = next(shards[0].rglob("*.png"))
    bad.write_bytes(bad.read_bytes()[:10])

    calls.clear()
    monkeypatch.setattr(builder, "simulate_map", lambda job, s: (calls.append(job.map_id), real(job, s))[1])
    report = builder.build_dataset(cfg, progress=False)
    # shard 0 was damaged, shard 1 is reused, the rest is simulated in order
    assert report.shards_reused == 1 and calls[:2] == ["apartment-0-0", "apartment-0-2"]
    assert tree_bytes(report.path) == tree_bytes(clean.path)
    assert not partial.exists()


@pytest.mark.slow
def test_identity_ignores_workers_and_loader_and_is_portable(tmp_path):
    base = identity.dataset_id(tiny_cfg(tmp_path))
    assert identity.dataset_id(tiny_cfg(tmp_path, "dataset.workers=1", "datamodule.resize=16")) == base
    assert identity.dataset_id(tiny_cfg(tmp_path / "elsewhere")) == base
    assert identity.dataset_id(tiny_cfg(tmp_path, "dataset.crop_size=48")) != base
    assert identity.dataset_id(tiny_cfg(tmp_path, "world.meters_per_pixel=0.1")) != base
    assert identity.dataset_id(tiny_cfg(tmp_path, "dataset.frame_px=2")) != base


def test_frame_option_draws_the_obstacle_frame(tmp_path):
    cfg = tiny_cfg(tmp_path, "dataset.frame_px=2", "dataset.samples=4", "dataset.workers=1")
    report = builder.build_dataset(cfg, progress=False)
    for split, names in layout.scan_layout(report.path).items():
        for name in names:
            obs = layout.read_obs(layout.obs_path(report.path, split, name))
            border = np.ones((32, 32), bool)
            border[2:-2, 2:-2] = False
            assert (obs[border][:, 2] == 255).all()


@pytest.mark.slow
def test_fallback_when_real_plans_are_absent(tmp_path):
    base = NO_SOURCE
    cfg = tiny_cfg(tmp_path, "dataset=kth_houseexpo", f"paths.shared_data={tmp_path / 'absent'}",
                   "dataset.samples=4", "dataset.workers=1", "dataset.fallback.source.kinds=[apartment]",
                   "dataset.fallback.source.n_plans=4", base=base)
    report = builder.build_dataset(cfg, progress=False)
    assert report.dataset_id.startswith("procedural-")
    assert {r.source for r in layout.read_manifest(report.path / layout.MANIFEST)} == {"procedural"}
    real = tiny_cfg(tmp_path, "dataset=kth_houseexpo", f"paths.shared_data={tmp_path}", base=base)
    (tmp_path / "kth_floorplans" / "xml").mkdir(parents=True)
    (tmp_path / "houseexpo").mkdir()
    assert identity.dataset_id(real).startswith("kth_houseexpo-")


def test_existing_folder_dataset(tiny_dataset, tmp_path):
    cfg = tiny_cfg(tmp_path, "dataset=sensemap_png", f"dataset.root={tiny_dataset}", base=NO_SOURCE)
    report = builder.build_dataset(cfg, progress=False)
    assert report.path == tiny_dataset and not report.built and report.samples == 21
    (tiny_dataset / layout.MANIFEST).unlink()  # a foreign dataset need not have one
    assert builder.ensure_dataset(cfg, progress=False) == tiny_dataset
    missing = tiny_cfg(tmp_path, "dataset=sensemap_png", f"dataset.root={tmp_path / 'x'}", base=NO_SOURCE)
    with pytest.raises(layout.LayoutError, match="dataset folder does not exist"):
        builder.build_dataset(missing, progress=False)


@pytest.mark.slow
@pytest.mark.realdata
def test_real_kth_and_houseexpo_plans(tmp_path):
    cfg = tiny_cfg(tmp_path, "dataset=kth_houseexpo", f"paths.shared_data={SHARED_DATA}", "dataset.samples=8",
                   "dataset.samples_per_episode=2", "dataset.workers=2", "dataset.crop_size=64",
                   "world.lidar.range_px=32", base=NO_SOURCE)
    report = builder.build_dataset(cfg, progress=False)
    assert report.dataset_id.startswith("kth_houseexpo-") and report.samples == 8
    records = layout.read_manifest(report.path / layout.MANIFEST)
    assert {r.source for r in records} == {"kth", "houseexpo"}
    layout.validate_dataset(report.path)


def test_interleaved_sources_each_keep_the_split_ratio(tmp_path):
    """KTH + HouseExpo are interleaved 1:1; a split on the global position would send every test map
    to one source (test positions 3, 7, 11, ... are all odd). Each source keeps its own 75/25."""
    from collections import Counter

    from omegaconf import OmegaConf

    from sensemap_bench.data.simulate import iter_jobs

    cfg = tiny_cfg(tmp_path)
    OmegaConf.set_struct(cfg, False)
    cfg.dataset.source = [{"_target_": "sensemap_bench.world.sources.ProceduralSource", "n_plans": 8, "seed": s,
                           "kinds": [kind]} for s, kind in ((0, "office"), (1, "apartment"))]
    jobs = list(iter_jobs(cfg))
    assert [j.map_id.split("-")[0] for j in jobs[:4]] == ["office", "apartment", "office", "apartment"]
    tests = Counter(j.map_id.split("-")[0] for j in jobs if builder.split_of(j.source_index, 0.75) == "test")
    assert tests == {"office": 2, "apartment": 2}

    from sensemap_bench.tasks.explore import WorldSettings, test_worlds

    worlds = test_worlds(cfg, WorldSettings.from_cfg(cfg), 4)
    assert sorted(w.map_id.split("-")[0] for w in worlds) == ["apartment", "apartment", "office", "office"]


@pytest.mark.slow
def test_runs_are_tagged_with_the_dataset_they_resolve_to(tmp_path, tiny_dataset):
    absent = tiny_cfg(tmp_path, "dataset=kth_houseexpo", f"paths.shared_data={tmp_path / 'absent'}", base=NO_SOURCE)
    tags = identity.dataset_tags(absent)
    assert tags == {"dataset_id": identity.dataset_id(absent), "dataset_name": "procedural",
                    "dataset_fallback": "true"}
    assert tags["dataset_id"].startswith("procedural-")
    (tmp_path / "kth_floorplans" / "xml").mkdir(parents=True)
    (tmp_path / "houseexpo").mkdir()
    real = tiny_cfg(tmp_path, "dataset=kth_houseexpo", f"paths.shared_data={tmp_path}", base=NO_SOURCE)
    assert identity.dataset_tags(real) == {"dataset_id": identity.dataset_id(real), "dataset_name": "kth_houseexpo",
                                           "dataset_fallback": "false"}
    folder = tiny_cfg(tmp_path, "dataset=sensemap_png", f"dataset.root={tiny_dataset}", base=NO_SOURCE)
    assert identity.dataset_tags(folder) == {"dataset_id": tiny_dataset.name, "dataset_name": "sensemap_png",
                                             "dataset_fallback": "false"}


@pytest.mark.slow
def test_input_side_is_the_loaders_resize_else_the_crop(tmp_path, tiny_dataset):
    assert identity.input_px_of(tiny_cfg(tmp_path)) == 32
    assert identity.input_px_of(tiny_cfg(tmp_path, "datamodule.resize=16")) == 16
    assert identity.input_px_of(tiny_cfg(tmp_path, "dataset.crop_size=null", "world.crop_half_px=40")) == 80
    assert identity.input_px_of(tiny_cfg(tmp_path, "dataset=sensemap_png", f"dataset.root={tiny_dataset}",
                                         base=NO_SOURCE)) == 32


def test_paper_preset_composes_a_kth_only_dataset(tmp_path):
    """Sec. 3 (source line 135): SenseMapDataset was simulated on the KTH floors only."""
    cfg = tiny_cfg(tmp_path, "experiment=paper", base=[])
    assert cfg.dataset.name == "kth" and cfg.dataset.source._target_.endswith("KTHSource")
    assert int(cfg.dataset.samples) == 23049  # paper line 254
    # enough crops from KTH's 162 floors for the paper's sample count
    assert 162 * int(cfg.dataset.starts_per_map) * int(cfg.dataset.samples_per_episode) >= 23049
    assert identity.dataset_id(tiny_cfg(tmp_path, "experiment=paper", f"paths.shared_data={tmp_path}",
                                        base=[])).startswith("procedural-")  # no plans here: the fallback


@pytest.mark.slow
@pytest.mark.realdata
def test_paper_preset_explores_kth_test_maps(compose):
    """Table 6's maps come from KTH's test split under experiment=paper."""
    from itertools import islice

    from sensemap_bench.data.builder import split_of
    from sensemap_bench.data.simulate import iter_jobs
    from sensemap_bench.tasks.explore import WorldSettings, test_worlds

    cfg = compose("task=explore", "experiment=paper", f"paths.shared_data={SHARED_DATA}", "task.maps=2")
    worlds = test_worlds(cfg, WorldSettings.from_cfg(cfg), int(cfg.task.maps))
    assert len(worlds) == 2 and {w.source for w in worlds} == {"kth"}
    tests = (j.map_id for j in iter_jobs(cfg) if split_of(j.source_index, 0.75) == "test")
    test_ids = list(islice(tests, 2))
    assert [w.map_id for w in worlds] == test_ids
