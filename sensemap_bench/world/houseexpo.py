"""HouseExpo JSON (Li et al. 2019): one free-space outline ``verts`` in metres, walls being slits in it.

Rasterised like HouseExpo's own ``jsonReader``: fill the outline, then draw its edges as one-cell walls
(the draw step is what keeps the slits, i.e. the interior walls, once they are narrower than a cell).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from sensemap_bench.world.floorplan import FloorPlan, FloorPlanError, Room, segments_self_cross


def _fail(name: str, fieldname: str, problem: str) -> FloorPlanError:
    return FloorPlanError(f"{name}: {fieldname}: {problem}")


def _points(name: str, fieldname: str, value: Any, min_points: int) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise _fail(name, fieldname, f"expected a list of [x, y] numbers ({exc})") from None
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise _fail(name, fieldname, f"expected shape (N, 2), got {arr.shape}")
    if len(arr) < min_points:
        raise _fail(name, fieldname, f"expected at least {min_points} vertices, got {len(arr)}")
    if not np.all(np.isfinite(arr)):
        raise _fail(name, fieldname, "contains NaN or infinite coordinates")
    return arr


def parse_houseexpo(data: Any, name: str, check_crossing: bool = True) -> FloorPlan:
    """Build a FloorPlan from a decoded HouseExpo record; ``name`` (the file) is used in errors."""
    if not isinstance(data, dict):
        raise _fail(name, "<root>", f"expected a JSON object, got {type(data).__name__}")
    for key in ("verts",):
        if key not in data:
            raise _fail(name, key, "missing key")
    verts = _points(name, "verts", data["verts"], 3)
    # Drop a repeated closing vertex; duplicates would make zero-length edges.
    if np.allclose(verts[0], verts[-1]):
        verts = verts[:-1]
    if check_crossing and segments_self_cross(verts):
        raise _fail(name, "verts", "outline crosses itself")
    if len(verts) < 3 or abs(_signed_area(verts)) < 1e-9:
        raise _fail(name, "verts", "outline is empty (zero area)")
    map_id = str(data.get("id") or Path(name).stem)
    rooms: list[Room] = []
    cats = data.get("room_category", {}) or {}
    if not isinstance(cats, dict):
        raise _fail(name, "room_category", "expected an object {category: [[x1, y1, x2, y2], ...]}")
    for cat, boxes in cats.items():
        try:
            arr = np.asarray(boxes, dtype=np.float64)
        except (TypeError, ValueError):
            arr = None
        if arr is None or arr.size % 4 or arr.ndim > 2 or (arr.ndim == 2 and arr.shape[1] != 4):
            raise _fail(name, f"room_category.{cat}", f"expected a list of [x1, y1, x2, y2] boxes, got {boxes!r:.80}")
        arr = arr.reshape(-1, 4)
        if not np.all(np.isfinite(arr)):
            raise _fail(name, f"room_category.{cat}", "contains NaN or infinite coordinates")
        for x0, y0, x1, y1 in arr:
            rooms.append(Room(str(cat), (min(x0, x1), min(y0, y1), max(x0, x1), max(y0, y1))))
    xmin, ymin = verts.min(axis=0)
    xmax, ymax = verts.max(axis=0)
    walls = np.concatenate([verts, np.roll(verts, -1, axis=0)], axis=1)
    return FloorPlan(
        id=map_id,
        source="houseexpo",
        bbox=(float(xmin), float(ymin), float(xmax), float(ymax)),
        free_polygons=(verts,),
        walls=walls,
        rooms=tuple(rooms),
        meta={"room_num": data.get("room_num", len(rooms)), "file": name},
    )


def _signed_area(p: np.ndarray) -> float:
    return float(np.dot(p[:, 0], np.roll(p[:, 1], -1)) - np.dot(p[:, 1], np.roll(p[:, 0], -1))) / 2.0


def load_houseexpo_bytes(raw: bytes, name: str, check_crossing: bool = True) -> FloorPlan:
    """Parse a HouseExpo JSON document ``raw``; ``name`` appears in errors. ``check_crossing`` rejects self-
    crossing outlines."""
    try:
        data = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise _fail(name, "<json>", f"not valid JSON ({exc})") from None
    return parse_houseexpo(data, name, check_crossing)


def load_houseexpo(path: str | Path, check_crossing: bool = True) -> FloorPlan:
    """Read and parse the HouseExpo JSON file at ``path``."""
    path = Path(path)
    return load_houseexpo_bytes(path.read_bytes(), str(path), check_crossing)


def to_houseexpo_json(plan: FloorPlan) -> dict:
    """A HouseExpo record (``verts, id, room_category, room_num, bbox``) for a single-outline plan."""
    if len(plan.free_polygons) != 1:
        raise ValueError(f"{plan.id}: to_houseexpo_json needs exactly one outline, has {len(plan.free_polygons)}")
    cats: dict[str, list[list[float]]] = {}
    for r in plan.rooms:
        cats.setdefault(r.category, []).append([round(v, 4) for v in r.bbox])
    verts = plan.free_polygons[0]
    return {
        "verts": [[round(float(x), 4), round(float(y), 4)] for x, y in verts],
        "id": plan.id,
        "room_category": cats,
        "room_num": len(plan.rooms),
        "bbox": {"min": [round(plan.bbox[0], 4), round(plan.bbox[1], 4)],
                 "max": [round(plan.bbox[2], 4), round(plan.bbox[3], 4)]},
    }


def finite(x: float) -> bool:
    """Whether ``x`` is a finite number."""
    return math.isfinite(x)
