"""What counts as *outside* the building on a raster map: the rule every raster source shares.

Many drawings and peer worlds paint the outside of the building free (white background). The start
region is the largest free component, which on such maps is the outside, so the robot would
explore the car park. Two remedies, per source (``outside``, ``mask``):

* ``outside: border``: free cells 4-connected to the map border become obstacle (a building's
  inside does not touch the image edge; a map cropped right at an open doorway would lose that room,
  which is why this is an option, not the default);
* a mask file beside the map (``<stem>.mask.png`` or ``<stem>.mask.npy``, the map's size, nonzero =
  inside): every cell outside it becomes obstacle. ``mask: auto`` uses it when it is there.

Vector sources (KTH XML, HouseExpo JSON) need neither: their rasterisation starts all obstacle and
fills the rooms, so the outside is obstacle by construction.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from sensemap_bench.world.floorplan import FloorPlanError

OUTSIDE_MODES = ("none", "border")
MASK_MODES = ("auto", "none")
MASK_SUFFIXES = (".mask.png", ".mask.npy")


def check_modes(owner: str, outside: str, mask: str) -> None:
    """Raise one line naming ``owner`` if ``outside`` or ``mask`` is not a known mode."""
    if outside not in OUTSIDE_MODES:
        raise ValueError(f"{owner}.outside: expected one of {OUTSIDE_MODES}, got {outside!r}")
    if mask not in MASK_MODES:
        raise ValueError(f"{owner}.mask: expected one of {MASK_MODES}, got {mask!r}")


def border_outside(occ: np.ndarray) -> np.ndarray:
    """``occ`` (uint8 0 free / 1 obstacle) with the free cells 4-connected to the border made obstacle."""
    free = (occ == 0).astype(np.uint8)
    _, labels = cv2.connectedComponents(free, connectivity=4)
    edge = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
    edge = edge[edge > 0]
    out = occ.copy()
    out[np.isin(labels, edge)] = 1
    return out


def mask_file(map_path: Path) -> Path | None:
    """The mask beside ``map_path`` (``<stem>.mask.png`` / ``.mask.npy``), if there is one."""
    for suffix in MASK_SUFFIXES:
        p = map_path.with_name(map_path.stem + suffix)
        if p.is_file():
            return p
    return None


def read_mask(path: Path, shape: tuple[int, int]) -> np.ndarray:
    """bool inside-mask from ``path``; a wrong shape or an unreadable file names the file."""
    if path.suffix == ".npy":
        try:
            m = np.load(path, allow_pickle=False)
        except (OSError, ValueError) as exc:
            raise FloorPlanError(f"{path}: not a readable .npy mask ({exc})") from None
    else:
        m = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        if m is None:
            raise FloorPlanError(f"{path}: not a readable mask image")
    if m.ndim != 2 or m.shape != tuple(shape):
        raise FloorPlanError(f"{path}: mask shape {m.shape}, expected the map's {tuple(shape)} (rows, cols)")
    return m != 0


def apply_outside(occ: np.ndarray, map_path: Path, outside: str, mask: str) -> tuple[np.ndarray, dict]:
    """``occ`` with the outside made obstacle per the source's options; and what was applied (meta)."""
    meta: dict = {"outside": outside}
    if mask == "auto":
        mp = mask_file(map_path)
        if mp is not None:
            inside = read_mask(mp, occ.shape)
            occ = np.where(inside, occ, 1).astype(np.uint8)
            meta["mask"] = str(mp)
    if outside == "border":
        occ = border_outside(occ)
    return occ, meta
