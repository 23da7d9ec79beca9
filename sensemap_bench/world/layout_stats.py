"""Per-plan layout statistics (rooms per plan, room area, corridor share, free share) and their
summary per source, to compare the procedural generator with HouseExpo and KTH."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import asdict, dataclass

import numpy as np

from sensemap_bench.world.floorplan import FloorPlan
from sensemap_bench.world.raster import plan_to_grid


@dataclass(frozen=True)
class PlanStats:
    """Layout figures of one floor plan, to compare the procedural plans with the real datasets."""
    source: str
    map_id: str
    rooms: int
    median_room_m2: float
    corridor_share: float  # corridor room area / all room area
    free_share: float  # free cells / cells of the plan's bounding box
    width_m: float
    height_m: float


def plan_stats(plan: FloorPlan, meters_per_pixel: float = 0.0625) -> PlanStats:
    """Layout figures of ``plan``; the free share is measured on its raster at ``meters_per_pixel``."""
    areas = np.array([r.area_m2 for r in plan.rooms], dtype=np.float64)
    corr = np.array([r.is_corridor for r in plan.rooms], dtype=bool)
    total = float(areas.sum())
    grid, _ = plan_to_grid(plan, meters_per_pixel, pad_px=0)
    return PlanStats(plan.source, plan.id, len(plan.rooms), float(np.median(areas)) if len(areas) else 0.0,
                     float(areas[corr].sum() / total) if total > 0 else 0.0, float((grid == 0).mean()),
                     plan.width_m, plan.height_m)


def summarise(stats: Iterable[PlanStats]) -> dict[str, float]:
    """Median and mean of each figure over ``stats``, plus the plan count; empty for no plans."""
    rows = list(stats)
    if not rows:
        return {}
    arr = {k: np.array([getattr(r, k) for r in rows], dtype=np.float64)
           for k in ("rooms", "median_room_m2", "corridor_share", "free_share", "width_m", "height_m")}
    out = {"plans": float(len(rows))}
    for k, v in arr.items():
        out[f"{k}_median"] = float(np.median(v))
        out[f"{k}_mean"] = float(v.mean())
    return out


def as_dict(s: PlanStats) -> dict:
    """``s`` as a plain dict, for CSV and JSON."""
    return asdict(s)
