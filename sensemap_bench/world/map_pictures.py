"""PNG pictures of plans, grids, observation maps, trajectories and crops (OpenCV, BGR on disk).

Colours follow the model-input convention: free = blue, unknown = green, obstacle = red for
observations; ground-truth grids are drawn white (free) on black (obstacle).
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from sensemap_bench.world.floorplan import FloorPlan
from sensemap_bench.world.raster import WorldMap, rasterize
from sensemap_bench.world.types import Pose

_ROOM_COLOURS = [(180, 119, 31), (14, 127, 255), (44, 160, 44), (40, 39, 214), (189, 103, 148),
                 (75, 86, 140), (194, 119, 227), (127, 127, 127), (34, 189, 188), (207, 190, 23)]


def _write(path: str | Path, img: np.ndarray, scale: int = 1) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if scale > 1:
        img = cv2.resize(img, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)
    if not cv2.imwrite(str(path), img):
        raise OSError(f"could not write {path}")
    return path


def grid_image(grid: np.ndarray, start_mask: np.ndarray | None = None) -> np.ndarray:
    """RGB image of ``grid``: free white, occupied black, ``start_mask`` cells light green."""
    img = np.where(grid[..., None] == 0, 255, 0).astype(np.uint8).repeat(3, axis=2)
    if start_mask is not None:
        img[start_mask] = (210, 245, 210)
    return img


def obs_image(obs: np.ndarray) -> np.ndarray:
    """BGR: free blue, unknown green, obstacle red (model channel order = OpenCV order)."""
    img = np.zeros(obs.shape + (3,), dtype=np.uint8)
    img[obs < 0.25] = (255, 0, 0)
    img[(obs >= 0.25) & (obs <= 0.75)] = (0, 255, 0)
    img[obs > 0.75] = (0, 0, 255)
    return img


def render_grid(world: WorldMap | np.ndarray, path: str | Path, scale: int = 1, show_start: bool = True) -> Path:
    """Save a map (with its start area when ``show_start``) as a PNG scaled by ``scale``; returns the path."""
    if isinstance(world, WorldMap):
        return _write(path, grid_image(world.grid, world.start_mask if show_start else None), scale)
    return _write(path, grid_image(world), scale)


def render_plan(plan: FloorPlan, path: str | Path, meters_per_pixel: float = 0.0625, robot_radius_px: float = 3.2,
                scale: int = 1, label_rooms: bool = True) -> Path:
    """The rasterised plan with the start region tinted and room boxes outlined and labelled."""
    world = rasterize(plan, meters_per_pixel, robot_radius_px)
    img = grid_image(world.grid, world.start_mask)
    if scale > 1:
        img = cv2.resize(img, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)
    if label_rooms:
        cats = sorted({r.category for r in plan.rooms})
        for room in plan.rooms:
            colour = _ROOM_COLOURS[cats.index(room.category) % len(_ROOM_COLOURS)]
            p0 = world.to_pixels(np.array(room.bbox[:2])) * scale
            p1 = world.to_pixels(np.array(room.bbox[2:])) * scale
            cv2.rectangle(img, tuple(int(v) for v in p0), tuple(int(v) for v in p1), colour, 1)
            if scale >= 2:
                cv2.putText(img, room.category[:10], (int(p0[0]) + 2, int(p0[1]) + 10), cv2.FONT_HERSHEY_PLAIN,
                            0.7, colour, 1)
    cv2.putText(img, f"{plan.source}:{plan.id}"[:60], (4, img.shape[0] - 4), cv2.FONT_HERSHEY_PLAIN, 0.8,
                (0, 0, 255), 1)
    return _write(path, img)


def render_observation(obs: np.ndarray, path: str | Path, pose: Pose | None = None, scale: int = 1) -> Path:
    """Save an observation map (with the robot's ``pose`` drawn, if given) as a PNG scaled by ``scale``;
    returns the path."""
    img = obs_image(obs)
    if scale > 1:
        img = cv2.resize(img, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)
    if pose is not None:
        c = (int(pose.x * scale), int(pose.y * scale))
        cv2.circle(img, c, max(2, scale * 2), (255, 255, 255), -1)
        tip = (int(c[0] + 8 * scale * np.cos(pose.theta)), int(c[1] + 8 * scale * np.sin(pose.theta)))
        cv2.line(img, c, tip, (255, 255, 255), 1)
    return _write(path, img)


def render_trajectory(grid: np.ndarray, poses: list[Pose] | np.ndarray, path: str | Path,
                      obs: np.ndarray | None = None, scale: int = 1) -> Path:
    """The trajectory (yellow polyline, start dot) over the observation map if given, else the grid."""
    img = obs_image(obs) if obs is not None else grid_image(grid)
    if obs is not None:
        img[(grid == 1) & (obs > 0.25) & (obs < 0.75)] = (0, 90, 0)  # unseen walls, darker
    if scale > 1:
        img = cv2.resize(img, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)
    pts = np.array([[p.x, p.y] for p in poses] if len(poses) and isinstance(poses[0], Pose) else poses,
                   dtype=np.float64).reshape(-1, 2)
    if len(pts):
        q = np.round(pts * scale).astype(np.int32)
        cv2.polylines(img, [q], False, (0, 255, 255), 1)
        cv2.circle(img, tuple(int(v) for v in q[0]), max(3, 2 * scale), (255, 0, 255), -1)
    return _write(path, img)


def render_crop(obs_crop: np.ndarray, path: str | Path, gt_crop: np.ndarray | None = None, scale: int = 1) -> Path:
    """An observation crop, side by side with its ground-truth crop when given."""
    img = obs_image(obs_crop)
    if gt_crop is not None:
        sep = np.full((img.shape[0], 4, 3), 128, np.uint8)
        img = np.concatenate([img, sep, grid_image(gt_crop.astype(np.uint8))], axis=1)
    return _write(path, img, scale)
