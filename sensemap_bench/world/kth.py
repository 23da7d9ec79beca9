"""KTH Campus floor plans (Aydemir et al. 2012): spaces with line-segment contours in drawing pixels.

Rasterisation: each space's contour is filled free; Wall and Window segments are drawn as obstacles;
Portal segments stay open. Because thick walls are drawn as two contours with a gap between them,
every portal is also bridged: the convex hull of a portal and its counterpart in the target space
(the matching Portal segment of that space pointing back, nearest one) is filled free, so doors
through thick walls stay passable.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from sensemap_bench.world.floorplan import FloorPlan, FloorPlanError, Room


def _float(el: ET.Element, attr: str, name: str, what: str) -> float:
    val = el.get(attr)
    if val is None:
        raise FloorPlanError(f"{name}: {what}.{attr}: missing attribute")
    try:
        out = float(val)
    except ValueError:
        raise FloorPlanError(f"{name}: {what}.{attr}: expected a number, got {val!r}") from None
    if not np.isfinite(out):
        raise FloorPlanError(f"{name}: {what}.{attr}: NaN or infinite")
    return out


def parse_kth(raw: bytes, name: str) -> FloorPlan:
    """Build a FloorPlan (metres, y down) from the bytes of one KTH XML file."""
    try:
        root = ET.fromstring(raw)
    except ET.ParseError as exc:
        raise FloorPlanError(f"{name}: <xml>: not well-formed ({exc})") from None
    if root.tag != "floor":
        raise FloorPlanError(f"{name}: <root>: expected <floor>, got <{root.tag}>")
    scale = root.find("Scale")
    if scale is None:
        raise FloorPlanError(f"{name}: Scale: missing element (pixels per metre)")
    pix = _float(scale, "PixelDistance", name, "Scale")
    real = _float(scale, "RealDistance", name, "Scale")
    if pix <= 0 or real <= 0:
        raise FloorPlanError(f"{name}: Scale: PixelDistance and RealDistance must be > 0")
    m_per_px = real / pix

    polys: list[np.ndarray] = []
    walls: list[tuple[float, float, float, float]] = []
    rooms: list[Room] = []
    portals: dict[str, list[tuple[str, np.ndarray]]] = {}
    for si, space in enumerate(root.iter("space")):
        sname = space.get("name") or f"space{si}"
        stype = (space.get("type") or "").strip()
        segs = []
        for li, seg in enumerate(space.iter("linesegment")):
            what = f"space[{sname}].linesegment[{li}]"
            coords = np.array([_float(seg, a, name, what) for a in ("x1", "y1", "x2", "y2")]) * m_per_px
            kind = seg.get("type", "Wall")
            segs.append(coords)
            if kind in ("Wall", "Window"):
                walls.append(tuple(coords))
            elif kind == "Portal":
                portals.setdefault(sname, []).append((seg.get("target", ""), coords.reshape(2, 2)))
            else:
                raise FloorPlanError(f"{name}: {what}.type: expected Wall, Window or Portal, got {kind!r}")
        if len(segs) < 3:
            continue
        # Contour vertices in drawing order: the start point of every segment.
        poly = np.array([s[:2] for s in segs])
        polys.append(poly)
        bb = (float(poly[:, 0].min()), float(poly[:, 1].min()), float(poly[:, 0].max()), float(poly[:, 1].max()))
        rooms.append(Room(stype or "UNLABELLED", bb, poly))
    if not walls:
        raise FloorPlanError(f"{name}: linesegment: no Wall or Window segments (nothing to rasterise)")
    # Bridge portals across thick walls: project the shorter of two facing portals onto the other's line.
    bridges: list[np.ndarray] = []
    for sname, plist in portals.items():
        for target, seg in plist:
            for t_back, other in portals.get(target, []):
                if t_back != sname or target <= sname:  # each unordered pair once
                    continue
                quad = _bridge(seg, other, max_gap_m=0.6)
                if quad is not None:
                    bridges.append(quad)
    wall_arr = np.asarray(walls, dtype=np.float64).reshape(-1, 4)
    allpts = np.concatenate([p for p in polys] + [wall_arr.reshape(-1, 2)], axis=0)
    bbox = (float(allpts[:, 0].min()), float(allpts[:, 1].min()), float(allpts[:, 0].max()), float(allpts[:, 1].max()))
    return FloorPlan(
        id=f"{root.get('BuildingName', '')}/{root.get('FloorName', Path(name).stem)}",
        source="kth",
        bbox=bbox,
        free_polygons=tuple(polys) + tuple(bridges),
        walls=wall_arr,
        rooms=tuple(rooms),
        meta={"file": name, "pixels_per_meter": 1.0 / m_per_px, "n_bridges": len(bridges)},
    )


def _bridge(a: np.ndarray, b: np.ndarray, max_gap_m: float) -> np.ndarray | None:
    """The quad joining portal ``a`` to portal ``b`` across a wall, or None if they are not one door."""
    if np.linalg.norm(a[1] - a[0]) > np.linalg.norm(b[1] - b[0]):
        a, b = b, a
    d = b[1] - b[0]
    dd = float(d @ d)
    if dd < 1e-12:
        return None
    t = ((a - b[0]) @ d) / dd
    if np.any(t < -0.1) or np.any(t > 1.1):
        return None
    proj = b[0] + np.clip(t, 0.0, 1.0)[:, None] * d
    if float(np.max(np.linalg.norm(proj - a, axis=1))) > max_gap_m:
        return None
    return np.array([a[0], a[1], proj[1], proj[0]])


def _cross2(u: np.ndarray, v: np.ndarray) -> float:
    return float(u[0] * v[1] - u[1] * v[0])


def _convex_hull(pts: np.ndarray) -> np.ndarray:
    """Monotone-chain hull of a handful of points (a portal bridge quad)."""
    p = np.unique(pts, axis=0)
    if len(p) < 3:
        return p
    p = p[np.lexsort((p[:, 1], p[:, 0]))]

    def half(points):
        out: list[np.ndarray] = []
        for q in points:
            while len(out) >= 2 and _cross2(out[-1] - out[-2], q - out[-2]) <= 0:
                out.pop()
            out.append(q)
        return out

    lower, upper = half(p), half(p[::-1])
    return np.array(lower[:-1] + upper[:-1])


def load_kth(path: str | Path) -> FloorPlan:
    """Read and parse the KTH floor plan file at ``path``."""
    path = Path(path)
    return parse_kth(path.read_bytes(), str(path))
