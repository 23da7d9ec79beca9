"""Compile the package's numba kernels once, into numba's on-disk cache, before the xdist workers start.

Every kernel is ``@njit(cache=True)``: the first process to call it compiles it (about 22 s of CPU for
all of them on a 2-core machine) and writes the cache beside the source; later processes load it in
milliseconds. On a fresh clone there is no cache yet, and both workers and the app processes they start
reach the same kernels at about the same time, so each compiled them again (measured: a fresh-clone
suite took 525 s where a second run took 402 s). ``python -m tests.helpers.numba_cache`` calls each
kernel once on a tiny map, with the argument types the package uses.
"""

from __future__ import annotations

import numpy as np


def compile_kernels() -> None:
    """Call every numba kernel of the package once (LiDAR, A*, path smoothing, polygon checks), and the
    suite's own (the LiDAR test oracle)."""
    from sensemap_bench.explore.astar import astar, distance_field, nearest_target
    from sensemap_bench.explore.smoothing import shortcut
    from sensemap_bench.world.floorplan import segments_self_cross
    from sensemap_bench.world.lidar import Lidar
    from sensemap_bench.world.types import Pose, new_observation_map
    from tests.world.lidar_oracle import visible_cells

    grid = np.ones((24, 24), np.uint8)
    grid[2:-2, 2:-2] = 0
    lidar = Lidar(beams=16, range_px=10)
    lidar.scan(grid, Pose(8.5, 8.5, 0.0))
    lidar.update(new_observation_map(grid.shape), grid, Pose(8.5, 8.5, 0.0))
    passable = grid == 0
    path = astar(passable, (3, 3), (20, 20))
    distance_field(passable, (3, 3)).path_to((20, 20))
    nearest_target(passable, (3, 3), np.array([[20, 20]]), np.ones(1), 1.0)
    shortcut(passable, np.asarray(path.cells))
    visible_cells(grid, 8.5, 8.5, 10.0)
    segments_self_cross(np.array([[0, 0], [4, 0], [4, 4], [0, 4], [2, 5]], np.float64))


if __name__ == "__main__":
    compile_kernels()
