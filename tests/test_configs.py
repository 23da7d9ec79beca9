"""Every option of every config group composes and builds what it configures.

The options are the YAML files of each group folder under ``conf/`` (``_``-prefixed files are shared
parts, not choices), so an option added tomorrow is tested the day it exists, and a new group folder
fails ``test_every_group_has_a_check`` until ``CHECKS`` says how to build it. Models are built on the
meta device (no memory, no compute); losses and metric networks with ``pretrained=false``; file
sources read one small map of their format written here.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable
from functools import partial
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
import yaml
from hydra.utils import get_class, instantiate
from omegaconf import DictConfig, OmegaConf

from sensemap_bench.config import conf_dir
from tests.helpers.config import compose_config

CONF = conf_dir()
#: groups the root config selects (``group=option``); any other group is added (``+group=option``)
ROOT_GROUPS = {next(iter(d)) for d in yaml.safe_load((CONF / "config.yaml").read_text())["defaults"]
               if isinstance(d, dict)}
HYDRA_GROUPS = ("hydra/launcher",)


def groups() -> list[str]:
    """Every folder of ``conf/`` that holds option files, as a group path (``hydra/launcher``)."""
    return sorted({str(p.parent.relative_to(CONF)) for p in CONF.rglob("*.yaml") if p.parent != CONF})


def options(group: str) -> list[str]:
    return sorted(p.stem for p in (CONF / group).glob("*.yaml") if not p.stem.startswith("_"))


def composed(group: str, option: str, *extra: str) -> DictConfig:
    choice = f"{group}={option}" if group in ROOT_GROUPS or group in HYDRA_GROUPS else f"+{group}={option}"
    return compose_config(choice, "pretrained=false", *extra, hydra=group in HYDRA_GROUPS)


# --------------------------------------------------------------------------- small maps of each format

KTH_XML = """<?xml version="1.0" encoding="UTF-8"?>
<floor BuildingName="B" FloorName="F"><Scale PixelDistance="100" RealDistance="1"/>
<space name="r1" type="KONTOR"><contour><centroid x="200" y="150"/>
<linesegment x1="0" y1="0" x2="400" y2="0" type="Wall" target=""/>
<linesegment x1="400" y1="0" x2="400" y2="300" type="Wall" target=""/>
<linesegment x1="400" y1="300" x2="0" y2="300" type="Wall" target=""/>
<linesegment x1="0" y1="300" x2="0" y2="0" type="Wall" target=""/></contour></space></floor>"""


def grid_of_a_plan() -> np.ndarray:
    """A rasterised procedural apartment: 0 free, 1 obstacle."""
    from sensemap_bench.world.procedural import generate
    from sensemap_bench.world.raster import rasterize

    return rasterize(generate("apartment", 0, 0), 0.1, 2.0).grid


@pytest.fixture(scope="module")
def map_folders(tmp_path_factory) -> dict[str, Path]:
    """One map per file format, keyed by its source class: where a source node's ``root`` points."""
    from sensemap_bench.world.sources import ProceduralSource

    base = tmp_path_factory.mktemp("maps")
    grid = grid_of_a_plan()
    folders = {name: base / name for name in ("HouseExpoSource", "KTHSource", "RosMapSource", "NpyMapSource")}
    for folder in folders.values():
        folder.mkdir()
    ProceduralSource(1, 0, ["office"]).write_houseexpo(folders["HouseExpoSource"] / "json")
    (folders["KTHSource"] / "floor.xml").write_text(KTH_XML)
    cv2.imwrite(str(folders["RosMapSource"] / "map.png"), np.where(grid == 1, 0, 254).astype(np.uint8))
    (folders["RosMapSource"] / "map.yaml").write_text("image: map.png\nresolution: 0.1\norigin: [0.0, 0.0, 0.0]\n"
                                                      "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    np.save(folders["NpyMapSource"] / "map.npy", grid.astype(np.uint8))
    return folders


def sources_of(node, folders: dict[str, Path]) -> list:
    """The floor-plan sources a ``source`` node (or list of them) configures, each file source
    pointed at the map of its format; the first plan of each is loaded."""
    plain = OmegaConf.to_container(node, resolve=True)
    built = []
    for spec in plain if isinstance(plain, list) else [plain]:
        name = spec["_target_"].rsplit(".", 1)[1]
        if "root" in spec:
            spec = {**spec, "root": str(folders[name]), **({"split": None} if "split" in spec else {})}
        if "n_plans" in spec:
            spec = {**spec, "n_plans": 1}
        source = instantiate(spec)
        assert type(source).__name__ == name and len(source) >= 1
        plan = next(iter(source))
        assert plan.width_m > 0 and plan.height_m > 0, (name, plan.id)
        built.append(source)
    return built


# --------------------------------------------------------------------------- one check per group


def check_callbacks(cfg, option, tmp_path, folders):
    import lightning as L

    checkpoint = instantiate(cfg.callbacks.checkpoint, _partial_=True)(directory=tmp_path)
    tracking = instantiate(cfg.callbacks.tracking, _partial_=True)(run=None, checkpoint_dir=tmp_path)
    assert isinstance(checkpoint, L.Callback) and checkpoint.monitor == cfg.callbacks.checkpoint.monitor
    assert isinstance(tracking, L.Callback) and tracking.grid_every == cfg.callbacks.tracking.grid_every


def check_datamodule(cfg, option, tmp_path, folders):
    from sensemap_bench.data.datamodule import SenseMapDataModule

    dm = instantiate(cfg.datamodule, root=str(tmp_path), pin_memory=False)
    assert isinstance(dm, SenseMapDataModule)
    assert (dm.batch_size, dm.drop_last, dm.root) == (cfg.datamodule.batch_size, cfg.datamodule.drop_last, tmp_path)


def check_dataset(cfg, option, tmp_path, folders):
    from sensemap_bench.data.identity import dataset_dir, dataset_id
    from sensemap_bench.data.simulate import SimSettings

    if cfg.dataset.source is None:  # an existing folder in the layout: nothing is built
        assert dataset_dir(cfg) == Path(cfg.dataset.root)
        return
    sources_of(cfg.dataset.source, folders)
    if cfg.dataset.get("fallback"):
        sources_of(cfg.dataset.fallback.source, folders)
    assert SimSettings.from_cfg(cfg).crop_size == 2 * cfg.world.crop_half_px
    assert dataset_id(cfg).split("-")[-1].isalnum()


def check_episode(cfg, option, tmp_path, folders):
    from sensemap_bench.explore.episode import EpisodeSettings

    settings = EpisodeSettings(**OmegaConf.to_container(cfg.episode, resolve=True))
    assert settings.linear_speed_mps == cfg.world.robot.linear_speed_mps


def check_evaluation(cfg, option, tmp_path, folders):
    from sensemap_bench.metrics import MapMetrics
    from sensemap_bench.train.evaluation import EvalSettings

    test = instantiate(cfg.evaluation.test, device="cpu")
    assert isinstance(test, EvalSettings) and not test.pretrained
    val = instantiate(cfg.evaluation.val)
    assert isinstance(val, MapMetrics) and (val.lpips is not None) == cfg.evaluation.val.lpips


def check_experiment(cfg, option, tmp_path, folders):
    from sensemap_bench.config_checks import faults

    assert faults(cfg) == []
    check_model(cfg, option, tmp_path, folders)
    check_world(cfg, option, tmp_path, folders)


def check_explorer(cfg, option, tmp_path, folders):
    from sensemap_bench.explore.frontier_explorer import FrontierExplorerBase
    from sensemap_bench.tasks.explore import build_explorer, explorer_tags
    from sensemap_bench.world.config import WorldSettings

    node = OmegaConf.to_container(cfg.explorer, resolve=True)
    if node.get("predictor") is not None:
        node["predictor"]["oracle"] = True  # the ground truth stands in for a trained model
    explorer = build_explorer(node, WorldSettings.from_cfg(cfg), grid=np.ones((8, 8), np.uint8))
    assert isinstance(explorer, FrontierExplorerBase)
    assert explorer_tags(node)["rho_map"] == type(explorer).rho_map


def check_launcher(cfg, option, tmp_path, folders):
    from hydra.plugins.launcher import Launcher

    assert isinstance(instantiate(cfg.hydra.launcher), Launcher)


def check_lama(cfg, option, tmp_path, folders):
    from sensemap_bench.train.lama import LamaWeights

    weights = LamaWeights.from_cfg(cfg.lama)
    disc = instantiate(cfg.lama.discriminator)
    perceptual = instantiate(cfg.lama.perceptual_network)
    x = torch.rand(1, 1, 64, 64)
    assert weights.lr_g > 0 and disc(x)[0].ndim == 4 and math.isfinite(float(perceptual(x, x)))


def check_loss(cfg, option, tmp_path, folders):
    loss = instantiate(cfg.loss)
    logits, target = torch.randn(2, 1, 32, 32), (torch.rand(2, 1, 32, 32) > 0.5).float()
    value = loss(logits, target)
    assert value.ndim == 0 and math.isfinite(float(value)) and float(value) > 0


def check_model(cfg, option, tmp_path, folders):
    from sensemap_bench.models import build_model

    size = int(cfg.model.get("img_size") or 640)
    with torch.device("meta"):
        model = build_model(cfg.model)
        out = model(torch.zeros(1, int(cfg.model.in_channels), size, size))
    assert sum(p.numel() for p in model.parameters()) > 0
    assert tuple(out.shape) == (1, int(cfg.model.out_channels), size, size)


def check_optimizer(cfg, option, tmp_path, folders):
    from sensemap_bench.train.schedule import switch_epoch

    make = instantiate(cfg.optimizer)
    assert isinstance(make, partial)
    opt, sched = make([torch.nn.Parameter(torch.zeros(1))], 4)
    rates = []
    for _ in range(4):
        rates.append(opt.param_groups[0]["lr"])
        opt.step()
        sched.step()
    late = switch_epoch(4, cfg.optimizer.switch_fraction)
    assert rates[0] == pytest.approx(cfg.optimizer.lr) and rates[-1] == pytest.approx(cfg.optimizer.lr_late)
    assert rates[late] == pytest.approx(cfg.optimizer.lr_late) and rates[late - 1] == pytest.approx(cfg.optimizer.lr)


def check_paths(cfg, option, tmp_path, folders):
    assert all(Path(str(v)).is_absolute() for v in OmegaConf.to_container(cfg.paths, resolve=True).values())


def check_predictor(cfg, option, tmp_path, folders):
    from sensemap_bench.models.deploy import DeploySettings

    settings = DeploySettings.from_cfg(cfg.predictor)
    assert (settings.backend, settings.precision) == (cfg.predictor.backend, cfg.predictor.precision)


def check_source(cfg, option, tmp_path, folders):
    sources_of(cfg.source, folders)


def check_task(cfg, option, tmp_path, folders):
    run = instantiate(cfg.task.run)
    assert callable(run) and len(inspect.signature(run).parameters) == 2  # run(cfg, tracked run)
    assert cfg.task.name == option


def check_tracking(cfg, option, tmp_path, folders):
    from sensemap_bench.tracking.run import tracking_settings

    uri, experiment, _ = tracking_settings(cfg)
    assert uri and experiment == cfg.tracking.experiment


def check_trainer(cfg, option, tmp_path, folders):
    """Every key is a Trainer argument; a CPU trainer is built as task=train builds it."""
    from sensemap_bench.train import speed

    cls = get_class(cfg.trainer._target_)
    accepted = set(inspect.signature(cls.__init__).parameters)
    assert set(cfg.trainer) - {"_target_"} <= accepted, set(cfg.trainer) - accepted
    if cfg.trainer.accelerator == "cpu" and cfg.trainer.strategy == "auto":
        trainer = instantiate(cfg.trainer, _partial_=True)(
            precision=speed.resolve_precision(cfg.trainer.precision, "cpu"), logger=False,
            enable_checkpointing=False, default_root_dir=str(tmp_path))
        assert trainer.max_epochs == cfg.trainer.max_epochs


def check_world(cfg, option, tmp_path, folders):
    from sensemap_bench.world.config import WorldSettings, make_lidar
    from sensemap_bench.world.types import Pose

    ws = WorldSettings.from_cfg(cfg)
    lidar = make_lidar(cfg.world.lidar, seed=0)
    grid = np.ones((81, 81), np.uint8)
    grid[1:-1, 1:-1] = 0
    scan = lidar.scan(grid, Pose(40.0, 40.0, 0.0))
    assert len(scan.ranges) == cfg.world.lidar.beams
    # the episodes' sensor is the dataset's: same class, range and gap fill
    episode_lidar = ws.lidar_for(2**40 + 7)
    assert type(episode_lidar) is type(lidar)
    assert (episode_lidar.range_px, episode_lidar.fill_spacing_px) == (lidar.range_px, lidar.fill_spacing_px)
    assert (ws.crop_half_px, ws.pad_px) == (cfg.world.crop_half_px, cfg.world.pad_px)


CHECKS: dict[str, Callable] = {
    "callbacks": check_callbacks,
    "datamodule": check_datamodule,
    "dataset": check_dataset,
    "episode": check_episode,
    "evaluation": check_evaluation,
    "experiment": check_experiment,
    "explorer": check_explorer,
    "hydra/launcher": check_launcher,
    "lama": check_lama,
    "loss": check_loss,
    "model": check_model,
    "optimizer": check_optimizer,
    "paths": check_paths,
    "predictor": check_predictor,
    "source": check_source,
    "task": check_task,
    "tracking": check_tracking,
    "trainer": check_trainer,
    "world": check_world,
}
CASES = [(g, o) for g in groups() for o in options(g)]


def test_every_group_has_a_check():
    assert set(groups()) == set(CHECKS), "a config group without a check in CHECKS (or a check of none)"
    assert all(options(g) for g in groups())


@pytest.mark.parametrize(("group", "option"), CASES, ids=[f"{g}={o}" for g, o in CASES])
def test_every_option_builds(group, option, tmp_path, map_folders):
    extra = ["run_id=none"] if (group, option) == ("task", "evaluate") else []
    CHECKS[group](composed(group, option, *extra), option, tmp_path, map_folders)


def test_the_suites_yaml_parse_cache_composes_what_hydra_does_and_sees_edits(tmp_path, compose):
    """tests/helpers/yaml_cache.py (installed for every test): the same configs as OmegaConf's own loader,
    and a file written again is parsed again."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from omegaconf import OmegaConf

    assert OmegaConf.load.cached
    overrides = ("task=explore", "experiment=demo", "explorer=sensemap_safe", "predictor=openvino")
    cached = OmegaConf.to_yaml(compose(*overrides))
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(OmegaConf, "load", staticmethod(OmegaConf.load.uncached))
        assert OmegaConf.to_yaml(compose(*overrides)) == cached
    (tmp_path / "config.yaml").write_text("a: 1\n")
    with initialize_config_dir(str(tmp_path), version_base="1.3"):
        assert hydra_compose("config").a == 1
        (tmp_path / "config.yaml").write_text("a: 22\nb: x\n")
        assert OmegaConf.to_container(hydra_compose("config")) == {"a": 22, "b": "x"}
