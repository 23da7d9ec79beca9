"""Any-angle shortcuts: fewer vertices, every drive over passable cells, less time turning."""

from __future__ import annotations

import numpy as np

from sensemap_bench.explore.astar import astar
from sensemap_bench.explore.smoothing import polyline_cells, shortcut
from sensemap_bench.world.robot import MotionModel


def test_shortcut_of_a_staircase_is_one_straight_drive_in_the_open():
    passable = np.ones((40, 40), bool)
    path = astar(passable, (2, 2), (30, 14))  # 28 rows, 12 cols: a staircase on the grid
    keep = shortcut(passable, path.cells)
    assert keep[0] == 0 and keep[-1] == len(path.cells) - 1 and len(keep) == 2
    pts = lambda cells: np.stack([cells[:, 1] + 0.5, cells[:, 0] + 0.5], axis=1)
    m = MotionModel(0.5, 1.0)
    _, turn_grid = m.path_times(pts(path.cells), 0.05, start_theta=None)
    _, turn_short = m.path_times(pts(path.cells[keep]), 0.05, start_theta=None)
    assert turn_short == 0.0 and turn_grid > 0.5


def test_shortcut_goes_round_a_wall_and_stays_on_passable_cells():
    passable = np.ones((40, 40), bool)
    passable[5:35, 20] = False  # wall with gaps at both ends
    path = astar(passable, (20, 5), (20, 35))
    keep = shortcut(passable, path.cells)
    assert 2 < len(keep) < len(path.cells)
    verts = path.cells[keep]
    xy = np.stack([verts[:, 1] + 0.5, verts[:, 0] + 0.5], axis=1)
    cells = polyline_cells(xy, step=0.1)
    assert passable[cells[:, 0], cells[:, 1]].all()


def test_polyline_cells_in_order_without_repeats():
    cells = polyline_cells(np.array([[0.5, 0.5], [4.5, 0.5]]))
    assert cells.tolist() == [[0, 0], [0, 1], [0, 2], [0, 3], [0, 4]]
