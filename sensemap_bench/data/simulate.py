"""One map's worth of samples: rasterise, seeded starts, frontier exploration, crops every k steps.

This is the only module of the data package that talks to the world simulator and the explorer:
the floor-plan sources (``sensemap_bench.world.sources``), ``rasterize``, the LiDAR, the episode runner
(``sensemap_bench.explore.episode.run_episode`` and its per-step hook) and the driving policy
(``dataset.policy``, the classic frontier explorer by default).

A sample is taken after the scan of steps ``offset, offset + k, offset + 2k, ...`` of an episode
(``sample_offset``, ``sample_every_k``), at most ``samples_per_episode`` per start; the episode is cut
right after its last sample. The crop is the robot-centred ``crop_size``² window of the accumulated
observation map (unknown beyond the map edge) and of the ground truth (obstacle beyond the edge).
Every random draw (start cell, heading, LiDAR noise) comes from ``SeedSequence([seed, crc32(map),
start])``, so a map's samples do not depend on its position, the worker or the other maps.
"""

from __future__ import annotations

import hashlib
import logging
import re
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from hydra.utils import instantiate
from omegaconf import DictConfig, ListConfig, OmegaConf

from sensemap_bench.data import layout
from sensemap_bench.data.identity import crop_size_of
from sensemap_bench.world.config import make_lidar
from sensemap_bench.world.types import UNKNOWN

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SimSettings:
    """Everything a worker needs to simulate a map (plain data: it is pickled to the workers)."""

    crop_size: int
    sample_every_k: int
    samples_per_episode: int
    starts_per_map: int
    seed: int
    meters_per_pixel: float
    robot_radius_m: float
    lidar: dict
    policy: dict
    episode: dict = field(default_factory=dict)
    sample_offset: int = 0
    frame_px: int = 0
    pad_px: int = 8

    def __post_init__(self):
        if self.crop_size <= 0 or self.crop_size % 2:
            raise ValueError(f"dataset.crop_size must be a positive even number (2L), got {self.crop_size}")
        if self.sample_every_k <= 0 or self.samples_per_episode <= 0 or self.starts_per_map <= 0:
            raise ValueError("dataset.sample_every_k, samples_per_episode and starts_per_map must be > 0, got "
                             f"{self.sample_every_k}, {self.samples_per_episode}, {self.starts_per_map}")
        if not 0 <= self.frame_px < self.crop_size // 2:
            raise ValueError(f"dataset.frame_px must be in [0, crop_size/2), got {self.frame_px}")

    @property
    def robot_radius_px(self) -> float:
        """Robot radius in pixels of the simulation grid."""
        return self.robot_radius_m / self.meters_per_pixel

    @property
    def max_steps(self) -> int:
        """The step of the last sample: the episode ends there (nothing after it is saved)."""
        return self.sample_offset + (self.samples_per_episode - 1) * self.sample_every_k

    @classmethod
    def from_cfg(cls, cfg: DictConfig) -> SimSettings:
        """Settings from the composed config's ``dataset`` and ``world`` groups."""
        d, w = cfg.dataset, cfg.world
        plain = lambda node: OmegaConf.to_container(node, resolve=True) if node is not None else {}
        return cls(
            crop_size=crop_size_of(plain(d), plain(w)),
            sample_every_k=int(d.sample_every_k),
            samples_per_episode=int(d.samples_per_episode),
            starts_per_map=int(d.starts_per_map),
            seed=int(d.seed),
            sample_offset=int(d.get("sample_offset", 0)),
            frame_px=int(d.get("frame_px", 0) or 0),
            meters_per_pixel=float(w.meters_per_pixel),
            robot_radius_m=float(w.robot.radius_m),
            lidar=plain(w.lidar),
            policy=plain(d.policy),
            episode=plain(d.get("episode")),
            pad_px=int(w.pad_px),
        )


@dataclass(frozen=True)
class MapJob:
    """One floor plan to simulate, with its place in the build order and its split."""

    index: int
    source: str
    map_id: str
    plan: Any = None  # the FloorPlan (None once the job is only bookkeeping)
    split: str = "train"
    #: position among the maps of its own source: the split is decided on it, so each source keeps
    #: the ratio (interleaved 1:1, a global position would put every test map in one source)
    source_index: int = 0

    @property
    def key(self) -> str:
        """A file-name-safe, unique label of the map (prefix of its sample names)."""
        safe = re.sub(r"[^A-Za-z0-9_.-]+", "_", f"{self.source}-{self.map_id}").strip("_")
        digest = hashlib.sha1(f"{self.source}/{self.map_id}".encode()).hexdigest()[:6]
        return f"{safe[:60]}-{digest}"

    def bookkeeping(self) -> MapJob:
        """This job without its floor plan: small enough to log and send between processes."""
        return replace(self, plan=None)


@dataclass(frozen=True)
class ShardSample:
    """One encoded crop pair and where it was taken."""

    name: str
    start: int
    step: int
    x: float
    y: float
    theta: float
    coverage: float
    obs_img: np.ndarray
    gt_img: np.ndarray


def _sources(cfg: DictConfig) -> list[Any]:
    node = cfg.dataset.source
    nodes = list(node) if isinstance(node, (ListConfig, list)) else [node]
    return [instantiate(n) for n in nodes]


def iter_jobs(cfg: DictConfig) -> Iterator[MapJob]:
    """Floor plans in build order: each source in its own fixed order, several sources interleaved
    round-robin (so a capped build draws from all of them). Lazy: plans are loaded as needed."""
    iters = list(enumerate(iter(s) for s in _sources(cfg)))
    counts = [0] * len(iters)
    index = 0
    while iters:
        alive = []
        for k, it in iters:
            plan = next(it, None)
            if plan is None:
                continue
            alive.append((k, it))
            yield MapJob(index, str(plan.source), str(plan.id), plan, source_index=counts[k])
            counts[k] += 1
            index += 1
        iters = alive


# --------------------------------------------------------------------------------------------------
# The simulation of one map (runs in a worker)
# --------------------------------------------------------------------------------------------------


def crop_pair(obs_map: np.ndarray, grid: np.ndarray, pose, settings: SimSettings) -> tuple[np.ndarray, np.ndarray]:
    """Encoded (obs, gt) images of the robot-centred window (frame drawn when configured)."""
    from sensemap_bench.world.observation import local_crop

    half = settings.crop_size // 2
    obs_img = layout.encode_obs(local_crop(obs_map, pose, half, UNKNOWN))
    gt_img = layout.encode_gt(local_crop(grid, pose, half, 1))
    if settings.frame_px:
        obs_img = layout.add_frame(obs_img, settings.frame_px)
    return obs_img, gt_img


def coverage_of(obs_img: np.ndarray, gt_img: np.ndarray) -> float:
    """Observed free pixels / ground-truth free pixels of one crop (paper Table 3)."""
    free_gt = int(np.count_nonzero(gt_img == 0))
    return float(np.count_nonzero(obs_img[..., 0])) / free_gt if free_gt else 0.0


def map_seed(settings: SimSettings, job: MapJob, start: int) -> np.random.SeedSequence:
    """Seed for one start on one map, from the dataset seed and the map's source/id: independent of job order
    and worker count."""
    return np.random.SeedSequence([settings.seed, zlib.crc32(f"{job.source}/{job.map_id}".encode()), start])


def simulate_map(job: MapJob, settings: SimSettings) -> tuple[list[ShardSample], dict]:
    """All samples of one map and a little metadata (grid digest, episode outcomes)."""
    from sensemap_bench.explore.episode import EpisodeSettings, run_episode
    from sensemap_bench.world.raster import rasterize

    world = rasterize(job.plan, settings.meters_per_pixel, settings.robot_radius_px, pad_px=settings.pad_px)
    grid_sha = hashlib.sha256(np.ascontiguousarray(world.grid).tobytes()
                              + str(world.grid.shape).encode()).hexdigest()
    meta: dict[str, Any] = {"map_id": job.map_id, "source": job.source, "grid_sha256": grid_sha,
                            "shape": list(world.grid.shape), "episodes": []}
    samples: list[ShardSample] = []
    if not world.start_mask.any():
        # the file, when the plan has one: ROS maps are all ``map.yaml``, so the id alone is ambiguous
        where = (job.plan.meta or {}).get("file") if job.plan is not None else None
        log.warning("%s/%s%s: no valid start cell (grid %s, robot radius %.1f px); map skipped", job.source,
                    job.map_id, f" ({where})" if where else "", "×".join(map(str, world.grid.shape)),
                    settings.robot_radius_px)
        meta["skipped"] = "no start cell"
        return samples, meta
    episode = EpisodeSettings(**{**settings.episode, "max_steps": max(1, settings.max_steps)})
    k, offset, cap = settings.sample_every_k, settings.sample_offset, settings.samples_per_episode
    for start in range(settings.starts_per_map):
        rng = np.random.default_rng(map_seed(settings, job, start))
        pose0 = world.sample_start(rng)
        lidar = make_lidar(settings.lidar, seed=int(rng.integers(2**31 - 1)))
        explorer = instantiate(settings.policy)
        taken: list[ShardSample] = []

        def on_step(state, start=start, taken=taken) -> None:
            s = state.step
            if s < offset or (s - offset) % k or len(taken) >= cap:
                return
            obs_img, gt_img = crop_pair(state.obs_map, world.grid, state.pose, settings)
            taken.append(ShardSample(
                f"{job.key}-s{start:02d}-t{s:05d}{layout.PNG_EXT}", start, s,
                float(state.pose.x), float(state.pose.y), float(state.pose.theta),
                coverage_of(obs_img, gt_img), obs_img, gt_img))

        result = run_episode(world, explorer, lidar, pose0, episode, on_step=on_step, keep_maps=False)
        meta["episodes"].append({"start": start, "stop": result.stop_reason, "steps": result.steps,
                                 "samples": len(taken)})
        samples.extend(taken)
    return samples, meta
