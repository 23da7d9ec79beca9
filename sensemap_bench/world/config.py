"""The typed world config: the schema of ``conf/world/`` and the one reader of ``cfg.world``.

``WorldConfig`` is registered with Hydra's ConfigStore as ``world/schema`` (the first entry of every
world option's defaults list), so a key of the wrong type fails when the config is composed and no
task needs a fallback for a key that is not there. ``WorldSettings.from_cfg`` reads the composed node
once for the tasks that simulate, and ``make_lidar`` instantiates ``world.lidar`` for every scan
source: the dataset's crops (paper Tables 1-3) and the exploration episodes (Table 6) use the same
sensor, ``_target_`` and ``fill_spacing_px`` included.

The fields are exactly the keys of ``conf/world/default.yaml``: the dataset identity hashes the
``robot`` and ``lidar`` nodes (``data/identity.py``), so a field added here with a default would
change every dataset's id.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from omegaconf import MISSING, DictConfig, OmegaConf

SCHEMA = "schema"


@dataclass
class RobotConfig:
    """Schema of ``world.robot``: the robot's radius and speeds."""
    radius_m: float = MISSING
    linear_speed_mps: float = MISSING
    angular_speed_rps: float = MISSING


@dataclass
class LidarConfig:
    """Keyword arguments of the sensor class ``_target_`` (``sensemap_bench.world.lidar.Lidar``); a
    custom sensor's extra arguments are added with ``+world.lidar.<name>=<value>``."""

    _target_: str = MISSING
    beams: int = MISSING
    range_px: int = MISSING
    noise_std_px: float = MISSING
    seed: int = MISSING
    fill_spacing_px: float = MISSING


@dataclass
class WorldConfig:
    """Schema of the ``world`` group: resolution, padding, robot, LiDAR and crop size, checked when the
    config is composed."""
    meters_per_pixel: float = MISSING
    pad_px: int = MISSING
    robot: RobotConfig = field(default_factory=RobotConfig)
    lidar: LidarConfig = field(default_factory=LidarConfig)
    #: half the side of the local crop, L (paper Eq. 2: the crop is 2L x 2L)
    crop_half_px: int = MISSING


def register_schema() -> None:
    """Store ``WorldConfig`` as ``world/schema`` (idempotent: ConfigStore replaces the entry)."""
    from hydra.core.config_store import ConfigStore

    ConfigStore.instance().store(group="world", name=SCHEMA, node=WorldConfig)


def make_lidar(lidar: Mapping[str, Any], seed: int):
    """The sensor ``world.lidar`` configures (its ``_target_`` with its keywords), seeded with ``seed``."""
    from hydra.utils import instantiate

    node = OmegaConf.to_container(lidar, resolve=True) if OmegaConf.is_config(lidar) else dict(lidar)
    return instantiate({**node, "seed": int(seed)})


@dataclass(frozen=True)
class WorldSettings:
    """What an episode needs of ``cfg.world``, as plain data (it is pickled to the workers)."""

    meters_per_pixel: float
    robot_radius_px: float
    crop_half_px: int
    pad_px: int = 8
    #: the resolved ``world.lidar`` node; ``lidar_for`` instantiates it
    lidar: Mapping[str, Any] = field(default_factory=dict)

    @staticmethod
    def from_cfg(cfg: DictConfig) -> WorldSettings:
        """The settings from the composed ``cfg.world`` (robot radius in pixels)."""
        w = cfg.world
        mpp = float(w.meters_per_pixel)
        return WorldSettings(mpp, float(w.robot.radius_m) / mpp, int(w.crop_half_px), int(w.pad_px),
                             OmegaConf.to_container(w.lidar, resolve=True))

    def lidar_for(self, seed: int):
        """The configured sensor for one episode (seeds above 32 bits are folded: numpy takes any
        int, but a custom sensor may not)."""
        return make_lidar(self.lidar, seed % (2**32))
