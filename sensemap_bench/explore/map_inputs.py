"""Users' own maps and starts for ``task=explore``: every map of a folder, start poses from a CSV.

``task.split=all`` takes every map the dataset's source lists (ROS map_server YAMLs, KTH XML,
HouseExpo JSON, ``.npy`` grids), each loaded and rasterised on its own at the world's resolution.
A map that cannot be read, has no cell where the robot fits, or is smaller than the predictor's
crop in both directions is an :class:`InputError` naming its file; the other maps still run.

``task.starts_file`` is a CSV with a header naming the unit: ``map_id,x_m,y_m`` (metres in the
map's own frame: the plan frame for KTH/HouseExpo/.npy, x right / y down from the plan origin;
the ROS map frame, y up, for ROS maps) or ``map_id,x_px,y_px`` (cells of the rasterised world
grid, as ``episodes.csv`` reports ``start_x``/``start_y``), optionally ``theta_rad`` or
``theta_deg``. A row naming an unknown map, off the map, or where the robot would collide is an
error naming the file and line; the good rows still run.
"""

from __future__ import annotations

import csv
import logging
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sensemap_bench.world.floorplan import FloorPlanError
from sensemap_bench.world.robot import Robot
from sensemap_bench.world.types import Pose

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class InputError:
    """A map or start that could not be used: where it came from and why (one line)."""

    file: str
    line: int | None
    message: str

    def __str__(self) -> str:
        return f"{self.file}{'' if self.line is None else f', line {self.line}'}: {self.message}"


@dataclass(frozen=True)
class Start:
    """One episode's start on one world; ``label`` is its index (sampled) or CSV line (file)."""

    world: object
    pose: Pose
    seed: int
    label: int


def _entries(source) -> list[tuple[str, object]]:
    if hasattr(source, "entries"):
        return source.entries()
    return [(f"{type(source).__name__}[{i}]", (lambda p=p: p)) for i, p in enumerate(source)]


def check_world(world, crop_px: int) -> None:
    """Raise ValueError (the caller names the file) if the map cannot host an episode."""
    h, w = world.grid.shape
    if h < crop_px and w < crop_px:
        raise ValueError(f"map is {w}×{h} px at {world.meters_per_pixel} m/px, smaller than the {crop_px}-px crop "
                         "in both directions")
    if not world.start_mask.any():
        raise ValueError(f"no free cell where the robot (radius {world.robot_radius_px:.1f} px) fits")


def all_worlds(cfg, meters_per_pixel: float, robot_radius_px: float, crop_px: int,
               pad_px: int = 8) -> tuple[list, list[InputError]]:
    """Every map of every configured source, rasterised at ``meters_per_pixel``; bad ones as errors."""
    from sensemap_bench.data.identity import resolve_fallback
    from sensemap_bench.data.simulate import _sources
    from sensemap_bench.world.raster import rasterize

    worlds, errors, seen = [], [], {}
    for source in _sources(resolve_fallback(cfg)):
        for name, load in _entries(source):
            try:
                plan = load()
                world = rasterize(plan, meters_per_pixel, robot_radius_px, pad_px)
                check_world(world, crop_px)
            except (FloorPlanError, ValueError, OSError) as exc:
                msg = str(exc)
                errors.append(InputError(name, None, msg.removeprefix(f"{name}: ")))
                continue
            if world.map_id in seen:
                errors.append(InputError(name, None, f"map id {world.map_id!r} already used by {seen[world.map_id]}; "
                                                     "rename one (starts files name maps by id)"))
                continue
            seen[world.map_id] = name
            world.meta.setdefault("file", name)
            worlds.append(world)
    return worlds, errors


def _pixel_xy(world, x: float, y: float, unit: str) -> tuple[float, float]:
    if unit == "px":
        return x, y
    if world.meta.get("y_up"):  # ROS map frame: plan y = -y (world.rosmap)
        y = -y
    px = world.to_pixels(np.array([x, y]))
    return float(px[0]), float(px[1])


def read_starts(path: str | Path, worlds: list, seed: int, failed_files: set[str] = frozenset()
                ) -> tuple[list[Start], list[InputError]]:
    """Starts from a CSV (module docstring); ``failed_files``: maps that did not load (their rows
    are errors that say so, not "unknown map")."""
    from sensemap_bench.tasks.explore import episode_seed

    path = Path(path)
    name = str(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ValueError(f"task.starts_file: {name}: cannot read ({exc.strerror})") from None
    rows = list(csv.reader(text.splitlines()))
    if not rows:
        raise ValueError(f"task.starts_file: {name}: empty, expected a header map_id,x_m,y_m or map_id,x_px,y_px")
    header = [h.strip() for h in rows[0]]
    units = [u for u in ("m", "px") if f"x_{u}" in header and f"y_{u}" in header]
    if "map_id" not in header or len(units) != 1:
        raise ValueError(f"task.starts_file: {name}, line 1: header {header}: expected map_id and one of "
                         "x_m,y_m (metres) or x_px,y_px (pixels), optionally theta_rad or theta_deg")
    unit = units[0]
    col = {h: i for i, h in enumerate(header)}
    theta_col, theta_scale = (("theta_rad", 1.0) if "theta_rad" in col else
                              ("theta_deg", math.pi / 180.0) if "theta_deg" in col else (None, 0.0))
    by_id = {w.map_id: w for w in worlds}
    failed_ids = {Path(f).stem for f in failed_files}
    starts, errors = [], []
    for line, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue

        def bad(msg: str, line=line) -> None:
            errors.append(InputError(name, line, msg))

        if len(row) < len(header):
            bad(f"{len(row)} fields, expected {len(header)} ({','.join(header)})")
            continue
        map_id = row[col["map_id"]].strip()
        world = by_id.get(map_id)
        if world is None:
            bad(f"map {map_id!r} did not load (see its error)" if map_id in failed_ids else
                f"unknown map {map_id!r}; maps: {', '.join(sorted(by_id)) or 'none'}")
            continue
        try:
            x, y = float(row[col[f'x_{unit}']]), float(row[col[f'y_{unit}']])
            theta = float(row[col[theta_col]]) * theta_scale if theta_col else 0.0
        except ValueError:
            bad(f"x/y/theta: expected numbers, got {row}")
            continue
        if not all(map(math.isfinite, (x, y, theta))):
            bad("x/y/theta: NaN or infinite")
            continue
        px, py = _pixel_xy(world, x, y, unit)
        h, w = world.grid.shape
        if not (0 <= px < w and 0 <= py < h):
            bad(f"start ({x}, {y}) {unit} is off map {map_id} ({w}×{h} px at {world.meters_per_pixel} m/px)")
            continue
        robot = Robot(world.robot_radius_px)
        robot.use_clearance(world.grid, world.clearance)
        if not robot.is_free(world.grid, px, py):
            bad(f"start ({x}, {y}) {unit} on map {map_id} is in or too near an obstacle "
                f"(robot radius {world.robot_radius_px * world.meters_per_pixel:.2f} m)")
            continue
        starts.append(Start(world, Pose(px, py, theta), episode_seed(seed, map_id, line), line))
    return starts, errors
