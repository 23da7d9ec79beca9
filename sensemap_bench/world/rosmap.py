"""ROS ``map_server`` maps: an image (``.pgm``/``.png``) plus a YAML with resolution, origin, negate,
occupied/free thresholds and mode (trinary / scale / raw), i.e. the maps real robots produce.

Interpretation follows map_server: ``p = (255 - v) / 255`` (or ``v / 255`` with ``negate: 1``);
``p > occupied_thresh`` is occupied, ``p < free_thresh`` free, anything else unknown. Unknown becomes
obstacle here (the benchmark's "outside the building"). The raster keeps the image's row order (row 0
at the top), so plan ``y`` points down like every other source; ``origin`` only shifts ``x``/``y``
(plan ``(x, y)`` is map-frame ``(x, -y)``, ``meta["y_up"]``). A map drawn with a free (white) outside
needs ``outside="border"`` or a mask file beside it (``world.outside``).
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import yaml

from sensemap_bench.world.floorplan import FloorPlan, FloorPlanError
from sensemap_bench.world.outside import apply_outside


def occupancy_from_image(img: np.ndarray, negate: bool, occupied_thresh: float, free_thresh: float,
                         mode: str = "trinary") -> np.ndarray:
    """uint8 0 free / 1 obstacle (unknown counted as obstacle) from a grey image, map_server rules."""
    if img.ndim == 3:
        alpha = img[..., 3] if img.shape[2] == 4 else None
        img = img[..., :3].mean(axis=2)
    else:
        alpha = None
    v = img.astype(np.float64)
    vmax = 65535.0 if img.dtype == np.uint16 else 255.0
    p = v / vmax if negate else (vmax - v) / vmax
    if mode == "raw":
        # raw: pixel value is the occupancy value directly (0..100, -1/255 unknown)
        free = v == 0
        occ = ~free
    else:
        free = p < free_thresh
        occ = ~free  # occupied and unknown both block
    if alpha is not None:
        occ |= alpha == 0
    return occ.astype(np.uint8)


def _number(name: str, key: str, value) -> float:
    """``value`` of the YAML's ``key`` as a float, or an error naming the file and the key."""
    try:
        if isinstance(value, bool):  # YAML's yes/true: float() would take it as 1.0
            raise TypeError
        return float(value)
    except (TypeError, ValueError):
        raise FloorPlanError(f"{name}: {key}: expected a number, got {value!r}") from None


def load_rosmap(yaml_path: str | Path, outside: str = "none", mask: str = "auto") -> FloorPlan:
    """Load a ROS map (YAML + image) as a floor plan; ``outside``/``mask`` say how cells outside the building
    are treated."""
    yaml_path = Path(yaml_path)
    name = str(yaml_path)
    try:
        meta = yaml.safe_load(yaml_path.read_text())
    except yaml.YAMLError as exc:
        raise FloorPlanError(f"{name}: <yaml>: not valid YAML ({exc})") from None
    if not isinstance(meta, dict):
        raise FloorPlanError(f"{name}: <root>: expected a mapping")
    for key in ("image", "resolution"):
        if key not in meta:
            raise FloorPlanError(f"{name}: {key}: missing key")
    res = _number(name, "resolution", meta["resolution"])
    if not np.isfinite(res) or res <= 0:
        raise FloorPlanError(f"{name}: resolution: expected a positive number, got {res}")
    origin = meta.get("origin", [0.0, 0.0, 0.0])
    if not isinstance(origin, (list, tuple)) or len(origin) < 2:
        raise FloorPlanError(f"{name}: origin: expected [x, y, yaw]")
    ox, oy = (_number(name, "origin", v) for v in origin[:2])
    if not (np.isfinite(ox) and np.isfinite(oy)):
        raise FloorPlanError(f"{name}: origin: NaN or infinite")
    mode = str(meta.get("mode", "trinary"))
    if mode not in ("trinary", "scale", "raw"):
        raise FloorPlanError(f"{name}: mode: expected trinary, scale or raw, got {mode!r}")
    occ_t = _number(name, "occupied_thresh", meta.get("occupied_thresh", 0.65))
    free_t = _number(name, "free_thresh", meta.get("free_thresh", 0.196))
    if not (0.0 <= free_t <= occ_t <= 1.0):
        raise FloorPlanError(f"{name}: free_thresh/occupied_thresh: expected 0 <= free <= occupied <= 1")
    img_path = Path(meta["image"])
    if not img_path.is_absolute():
        img_path = yaml_path.parent / img_path
    if not img_path.is_file():
        raise FloorPlanError(f"{name}: image: file {img_path} does not exist")
    img = cv2.imread(str(img_path), cv2.IMREAD_UNCHANGED)
    if img is None or img.size == 0:
        raise FloorPlanError(f"{name}: image: {img_path} is not a readable image")
    negate = str(meta.get("negate", 0)).strip().lower()
    if negate not in ("0", "1", "false", "true"):
        raise FloorPlanError(f"{name}: negate: expected 0 or 1, got {meta['negate']!r}")
    occ = occupancy_from_image(img, negate in ("1", "true"), occ_t, free_t, mode)
    occ, applied = apply_outside(occ, img_path, outside, mask)
    h, w = occ.shape
    # World y of the top image row is oy + h*res; in the y-down plan frame the top row is at 0 + shift.
    top = -(oy + h * res)
    return FloorPlan(
        id=yaml_path.stem,
        source="rosmap",
        bbox=(ox, top, ox + w * res, top + h * res),
        occupancy=occ,
        occupancy_resolution=res,
        meta={"file": name, "image": str(img_path), "origin": [ox, oy], "mode": mode, "y_up": True, **applied},
    )
