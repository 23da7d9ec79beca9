"""A seeded generator of indoor floors, so that a fresh clone without any data can run the study.

Kinds: ``office`` and ``hospital`` (wings of double-loaded corridors with rows of repeated rooms, an
optional perpendicular second wing; hospital wards have en-suite bathrooms), ``apartment``
(recursive splits of a rectangle into rooms, each split wall getting a door).

Layouts are drawn on a 5 cm lattice; every room reaches the rest through doors only, and walls are all
connected to the outside, so free space is one simply connected region. Its outline is traced and
emitted as HouseExpo JSON (``to_houseexpo_json``), and the FloorPlan is built by parsing that JSON,
so the procedural plans go through exactly the HouseExpo code path.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from sensemap_bench.world.floorplan import FloorPlan
from sensemap_bench.world.houseexpo import parse_houseexpo, to_houseexpo_json

UNIT = 0.05  # metres per lattice cell
KINDS = ("office", "hospital", "apartment")


def u(metres: float) -> int:
    """``metres`` in the generator's lattice cells (``UNIT`` m each), rounded."""
    return int(round(metres / UNIT))  # noqa: RUF046 - numpy<2 scalars round to float


@dataclass
class _Canvas:
    free: np.ndarray
    rooms: list[tuple[str, tuple[int, int, int, int]]]  # category, (x0, y0, x1, y1) lattice, exclusive

    def carve(self, x0: int, y0: int, x1: int, y1: int) -> None:
        self.free[y0:y1, x0:x1] = True

    def clear(self, x0: int, y0: int, x1: int, y1: int, margin: int) -> bool:
        h, w = self.free.shape
        a, b = max(0, y0 - margin), min(h, y1 + margin)
        c, d = max(0, x0 - margin), min(w, x1 + margin)
        if x0 - margin < 0 or y0 - margin < 0 or x1 + margin > w or y1 + margin > h:
            return False
        return not self.free[a:b, c:d].any()


def _wing(cv: _Canvas, rng: np.random.Generator, x0: int, y0: int, length: int, horizontal: bool,
          hospital: bool, wall: int) -> tuple[int, int, int, int]:
    """A corridor of ``length`` from (x0, y0) with rooms tiled along both sides; returns the corridor."""
    cw = u(rng.uniform(2.4, 3.0) if hospital else rng.uniform(1.6, 2.4))
    module = u(rng.uniform(3.4, 4.2) if hospital else rng.uniform(2.6, 3.6))
    depth = [u(rng.uniform(5.0, 6.5) if hospital else rng.uniform(3.5, 5.5)) for _ in range(2)]
    door = u(1.2 if hospital else 0.9)
    if horizontal:
        corr = (x0, y0, x0 + length, y0 + cw)
    else:
        corr = (x0, y0, x0 + cw, y0 + length)
    cv.carve(*corr)
    cv.rooms.append(("corridor", corr))
    for side in (0, 1):
        pos = wall
        while pos + module <= length - wall:
            span = module * int(rng.choice([1, 1, 1, 2])) if not hospital else module
            if pos + span > length - wall:
                span = module
            d = depth[side]
            a, b = pos, pos + span - wall  # along the corridor, room interior
            if horizontal:
                rx0, rx1 = x0 + a, x0 + b
                ry0, ry1 = (corr[1] - wall - d, corr[1] - wall) if side == 0 else (corr[3] + wall, corr[3] + wall + d)
            else:
                ry0, ry1 = y0 + a, y0 + b
                rx0, rx1 = (corr[0] - wall - d, corr[0] - wall) if side == 0 else (corr[2] + wall, corr[2] + wall + d)
            pos += span
            if not cv.clear(rx0, ry0, rx1, ry1, wall):
                continue
            cat = "ward" if hospital else ("meeting_room" if span > module else "office")
            cv.carve(rx0, ry0, rx1, ry1)
            cv.rooms.append((cat, (rx0, ry0, rx1, ry1)))
            # Door through the corridor-side wall.
            along = (b - a)
            off = int(rng.integers(wall, max(wall + 1, along - door - wall)))
            if horizontal:
                dx0 = rx0 + off
                dy0, dy1 = (ry1, corr[1]) if side == 0 else (corr[3], ry0)
                cv.carve(dx0, dy0, dx0 + door, dy1)
            else:
                dy0 = ry0 + off
                dx0, dx1 = (rx1, corr[0]) if side == 0 else (corr[2], rx0)
                cv.carve(dx0, dy0, dx1, dy0 + door)
            if hospital and along > u(3.0):
                _ensuite(cv, rng, (rx0, ry0, rx1, ry1), horizontal, side, off, door, wall)
    return corr


def _ensuite(cv, rng, room, horizontal, side, door_off, door, wall):
    """Split a bathroom off the corridor-side corner of a ward, away from the ward's door."""
    rx0, ry0, rx1, ry1 = room
    bw, bd = u(rng.uniform(1.6, 2.0)), u(rng.uniform(1.8, 2.2))
    sd = u(0.8)
    along = (rx1 - rx0) if horizontal else (ry1 - ry0)
    far = door_off < along / 2  # put the bathroom at the end away from the door
    if horizontal:
        bx0 = rx1 - bw if far else rx0
        by0, by1 = (ry1 - bd, ry1) if side == 0 else (ry0, ry0 + bd)
        bx1 = bx0 + bw
        # wall around the bathroom (inside the ward), then its door towards the ward's interior
        wx0, wx1 = (bx0 - wall, bx1) if far else (bx0, bx1 + wall)
        wy0, wy1 = (by0 - wall, by1) if side == 0 else (by0, by1 + wall)
        cv.free[wy0:wy1, wx0:wx1] = False
        cv.free[by0:by1, bx0:bx1] = True
        ddx = bx0 + (bw - sd) // 2
        if side == 0:
            cv.free[wy0:by0, ddx : ddx + sd] = True
        else:
            cv.free[by1:wy1, ddx : ddx + sd] = True
        cv.rooms.append(("bathroom", (bx0, by0, bx1, by1)))
    else:
        by0 = ry1 - bw if far else ry0
        bx0, bx1 = (rx1 - bd, rx1) if side == 0 else (rx0, rx0 + bd)
        by1 = by0 + bw
        wy0, wy1 = (by0 - wall, by1) if far else (by0, by1 + wall)
        wx0, wx1 = (bx0 - wall, bx1) if side == 0 else (bx0, bx1 + wall)
        cv.free[wy0:wy1, wx0:wx1] = False
        cv.free[by0:by1, bx0:bx1] = True
        ddy = by0 + (bw - sd) // 2
        if side == 0:
            cv.free[ddy : ddy + sd, wx0:bx0] = True
        else:
            cv.free[ddy : ddy + sd, bx1:wx1] = True
        cv.rooms.append(("bathroom", (bx0, by0, bx1, by1)))


def _building(rng: np.random.Generator, hospital: bool) -> _Canvas:
    wall = u(rng.choice([0.1, 0.15, 0.2]))
    length = u(rng.uniform(30, 60) if hospital else rng.uniform(22, 50))
    size = length + u(40)
    cv = _Canvas(np.zeros((size, size + u(10)), dtype=bool), [])
    margin = u(8)
    y0 = margin + u(20)
    corr = _wing(cv, rng, margin, y0, length, True, hospital, wall)
    if rng.random() < 0.6:  # a perpendicular wing from one end of the corridor
        cw = corr[3] - corr[1]
        at_end = bool(rng.random() < 0.5)
        length2 = u(rng.uniform(12, 28))
        up = bool(rng.random() < 0.5)
        x2 = corr[2] if at_end else corr[0] - cw
        # join the two corridors through a square "hall"
        cv.carve(x2, corr[1], x2 + cw, corr[3])
        cv.rooms.append(("hall", (x2, corr[1], x2 + cw, corr[3])))
        if up:
            c2 = (x2, corr[1] - length2, x2 + cw, corr[1])
        else:
            c2 = (x2, corr[3], x2 + cw, corr[3] + length2)
        probe = (c2[0], c2[1], c2[2], c2[3] - wall) if up else (c2[0], c2[1] + wall, c2[2], c2[3])
        if cv.clear(*probe, wall):
            _wing(cv, rng, c2[0], c2[1], c2[3] - c2[1], False, hospital, wall)
    return cv


def _apartment(rng: np.random.Generator) -> _Canvas:
    wall = u(rng.choice([0.1, 0.15]))
    W, H = u(rng.uniform(8, 15)), u(rng.uniform(6, 11))
    pad = u(1)
    cv = _Canvas(np.zeros((H + 2 * pad, W + 2 * pad), dtype=bool), [])
    leaves: list[tuple[int, int, int, int]] = []
    splits: list[tuple[bool, int, int, int]] = []  # vertical?, wall start, wall thickness range a..b
    min_room = u(2.2)

    def split(x0, y0, x1, y1, depth):
        w, h = x1 - x0, y1 - y0
        vertical = w >= h
        extent = w if vertical else h
        if extent < 2 * min_room + wall or (depth >= 2 and rng.random() < 0.3) or depth > 4:
            leaves.append((x0, y0, x1, y1))
            return
        lo, hi = min_room, extent - min_room - wall
        at = int(rng.integers(lo, hi + 1))
        if vertical:
            splits.append((True, x0 + at, y0, y1))
            split(x0, y0, x0 + at, y1, depth + 1)
            split(x0 + at + wall, y0, x1, y1, depth + 1)
        else:
            splits.append((False, y0 + at, x0, x1))
            split(x0, y0, x1, y0 + at, depth + 1)
            split(x0, y0 + at + wall, x1, y1, depth + 1)

    split(pad, pad, pad + W, pad + H, 0)
    for leaf in leaves:
        cv.carve(*leaf)
    door = u(0.8)
    for vertical, at, a, b in splits:
        # a door where both sides of the wall are inside rooms for the whole door width
        if vertical:
            ok = cv.free[a:b, at - 1] & cv.free[a:b, at + wall]
        else:
            ok = cv.free[at - 1, a:b] & cv.free[at + wall, a:b]
        runs = np.convolve(ok.astype(np.int32), np.ones(door, dtype=np.int32), mode="valid") == door
        cand = np.flatnonzero(runs)
        if len(cand) == 0:
            continue
        s = a + int(rng.choice(cand))
        if vertical:
            cv.carve(at, s, at + wall, s + door)
        else:
            cv.carve(s, at, s + door, at + wall)
    areas = [(x1 - x0) * (y1 - y0) for x0, y0, x1, y1 in leaves]
    order = np.argsort(areas)[::-1]
    names = ["living_room", "kitchen"] + ["bedroom"] * len(leaves)
    cats = [""] * len(leaves)
    for rank, k in enumerate(order):
        cats[k] = names[rank] if rank < len(leaves) - 1 or len(leaves) == 1 else "bathroom"
    for cat, leaf in zip(cats, leaves):
        cv.rooms.append((cat, leaf))
    return cv


def _outline(free: np.ndarray) -> np.ndarray:
    """The traced outline (lattice coordinates of boundary cell centres) of the largest free region."""
    n, lab = cv2.connectedComponents(free.astype(np.uint8), connectivity=4)
    if n > 2:
        sizes = np.bincount(lab.ravel())[1:]
        free = lab == 1 + int(np.argmax(sizes))
    contours, _ = cv2.findContours(free.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    c = max(contours, key=cv2.contourArea)
    return c.reshape(-1, 2).astype(np.float64)


def generate_houseexpo(kind: str, seed: int, index: int = 0) -> dict:
    """One procedural floor as a HouseExpo JSON record; same (kind, seed, index) -> same record."""
    if kind not in KINDS:
        raise ValueError(f"procedural kind: expected one of {KINDS}, got {kind!r}")
    rng = np.random.default_rng([seed, KINDS.index(kind), index])
    cv = _apartment(rng) if kind == "apartment" else _building(rng, hospital=kind == "hospital")
    pts = _outline(cv.free)
    # Boundary cell centres -> metres. The traced outline runs through the centres of the free
    # cells next to walls, so each free region shrinks by half a lattice cell (2.5 cm).
    verts = (pts + 0.5) * UNIT
    rooms = []
    for cat, (x0, y0, x1, y1) in cv.rooms:
        rooms.append((cat, [x0 * UNIT, y0 * UNIT, x1 * UNIT, y1 * UNIT]))
    plan = FloorPlan(
        id=f"{kind}-{seed}-{index}",
        source="procedural",
        bbox=(float(verts[:, 0].min()), float(verts[:, 1].min()), float(verts[:, 0].max()), float(verts[:, 1].max())),
        free_polygons=(verts,),
        rooms=(),
    )
    rec = to_houseexpo_json(plan)
    cats: dict[str, list] = {}
    for cat, box in rooms:
        cats.setdefault(cat, []).append([round(v, 4) for v in box])
    rec["room_category"] = cats
    rec["room_num"] = len(rooms)
    return rec


def generate(kind: str, seed: int, index: int = 0) -> FloorPlan:
    """Procedural floor plan number ``index`` of ``kind`` for ``seed``: the same arguments give the same
    plan."""
    rec = generate_houseexpo(kind, seed, index)
    plan = parse_houseexpo(rec, f"procedural:{rec['id']}", check_crossing=False)
    return FloorPlan(id=plan.id, source="procedural", bbox=plan.bbox, free_polygons=plan.free_polygons,
                     walls=plan.walls, rooms=plan.rooms, meta={"kind": kind, "seed": seed, "index": index})
