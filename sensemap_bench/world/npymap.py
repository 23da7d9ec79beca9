"""Numpy occupancy grids (``.npy``), the form in which several peer benchmarks publish their worlds.

The file holds a 2-D array; what its values mean and the metres per cell come from the config
(``NpyMapSource``): cells whose value is in ``free_values`` (or, with ``free_below`` set, below
it) are free, everything else (walls, unknown) is obstacle. Row 0 is the top of the map, as in an
image; the plan frame is metres from the top-left corner, ``y`` down.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sensemap_bench.world.floorplan import FloorPlan, FloorPlanError
from sensemap_bench.world.outside import apply_outside


def load_npy_map(path: str | Path, resolution: float, free_values: tuple[float, ...] = (0,),
                 free_below: float | None = None, outside: str = "none", mask: str = "auto") -> FloorPlan:
    """Load a 2-D ``.npy`` occupancy grid at ``resolution`` m/px: cells equal to a ``free_values`` entry (or
    below ``free_below``) are free; ``outside``/``mask`` say how cells outside the building are treated."""
    path = Path(path)
    try:
        arr = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError) as exc:
        raise FloorPlanError(f"{path}: not a readable .npy array ({exc})") from None
    if arr.ndim != 2 or min(arr.shape) < 2:
        raise FloorPlanError(f"{path}: expected a 2-D occupancy grid, got shape {arr.shape}")
    if not (np.issubdtype(arr.dtype, np.number) or arr.dtype == bool):
        raise FloorPlanError(f"{path}: expected numbers, got dtype {arr.dtype}")
    v = arr.astype(np.float64)
    free = v < free_below if free_below is not None else np.isin(v, np.asarray(free_values, dtype=np.float64))
    if not free.any():
        raise FloorPlanError(f"{path}: no free cell (free_values {list(free_values)}, free_below {free_below}); "
                             "check dataset.source's value meaning")
    occ = (~free).astype(np.uint8)
    occ, meta = apply_outside(occ, path, outside, mask)
    h, w = occ.shape
    return FloorPlan(id=path.stem, source="npy", bbox=(0.0, 0.0, w * resolution, h * resolution), occupancy=occ,
                     occupancy_resolution=float(resolution), meta={"file": str(path), **meta})
