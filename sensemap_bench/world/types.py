"""Conventions every module shares (the contract between world, data, models and explorers).

* Ground-truth occupancy grids are ``uint8`` H×W arrays: ``0`` free, ``1`` obstacle (walls and
  everything outside the building).
* Observation and probability maps are ``float32`` H×W arrays on the paper's scale: ``0.0`` free,
  ``1.0`` obstacle, ``0.5`` unknown (paper Eq. 1).
* Poses are in pixel coordinates of the map they live on: ``x`` is the column, ``y`` the row, both
  floats, ``theta`` in radians (0 along +x, counter-clockwise towards -y is *not* assumed: angles are
  measured in the array frame, +x = column axis, +y = row axis).
* Model input channel order is (free, unknown, obstacle); on disk (PNG, RGB as a viewer shows it)
  that is blue = free, green = unknown, red = obstacle, i.e. OpenCV's BGR order equals channel order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FREE: float = 0.0
OBSTACLE: float = 1.0
UNKNOWN: float = 0.5

GRID_FREE: int = 0
GRID_OBSTACLE: int = 1


@dataclass(frozen=True)
class Pose:
    """Robot pose in pixel coordinates (``x`` column, ``y`` row) with heading ``theta`` in radians."""
    x: float
    y: float
    theta: float = 0.0

    @property
    def cell(self) -> tuple[int, int]:
        """(row, col) of the cell the pose lies in."""
        return int(np.floor(self.y)), int(np.floor(self.x))


def new_observation_map(shape: tuple[int, int]) -> np.ndarray:
    """An all-unknown observation map."""
    return np.full(shape, UNKNOWN, dtype=np.float32)
