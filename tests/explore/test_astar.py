import itertools
import math

import numpy as np
import pytest

from sensemap_bench.explore.astar import NO_PATH, astar, distance_field, inflate, path_is_clear, path_length
from tests.explore.reference import astar_ref, dijkstra


def random_grid(rng, shape=(24, 31), p=0.3):
    return rng.random(shape) > p


def check_path(passable, path, start, goal):
    cells = path.cells
    assert tuple(cells[0]) == start and tuple(cells[-1]) == goal
    step = np.abs(np.diff(cells, axis=0))
    assert (step.max(axis=1) == 1).all()
    mask = passable.copy()
    mask[start] = True
    assert mask[cells[:, 0], cells[:, 1]].all()
    for (r0, c0), (r1, c1) in itertools.pairwise(cells):
        if r0 != r1 and c0 != c1:  # diagonal: both squeezed cells passable (no corner cutting)
            assert mask[r0, c1] and mask[r1, c0]
    assert path.length == pytest.approx(path_length(cells), abs=1e-9)


@pytest.mark.parametrize("seed", range(12))
def test_astar_optimal_vs_dijkstra(seed):
    rng = np.random.default_rng(seed)
    passable = random_grid(rng)
    start = (int(rng.integers(0, 24)), int(rng.integers(0, 31)))
    ref = dijkstra(passable, start)
    for _ in range(15):
        goal = (int(rng.integers(0, 24)), int(rng.integers(0, 31)))
        path = astar(passable, start, goal)
        if goal == start:
            assert path.length == 0.0
        elif math.isinf(ref[goal]):
            assert path is NO_PATH or not path.found
        else:
            assert path.length == pytest.approx(ref[goal], abs=1e-6)
            check_path(passable, path, start, goal)


@pytest.mark.parametrize("seed", range(6))
def test_distance_field_matches_dijkstra(seed):
    rng = np.random.default_rng(100 + seed)
    passable = random_grid(rng, (30, 26), 0.35)
    start = (3, 4)
    field = distance_field(passable, start)
    ref = dijkstra(passable, start)
    np.testing.assert_allclose(field.dist, ref, atol=1e-9)
    reach = np.argwhere(np.isfinite(ref))
    for goal in map(tuple, reach[rng.choice(len(reach), size=min(10, len(reach)), replace=False)]):
        path = field.path_to(goal)
        assert path.length == pytest.approx(ref[goal], abs=1e-9)
        check_path(passable, path, start, goal)


def test_open_diagonal_and_straight_lengths():
    passable = np.ones((11, 21), bool)
    assert astar(passable, (0, 0), (10, 10)).length == pytest.approx(10 * math.sqrt(2))
    assert astar(passable, (0, 0), (0, 20)).length == pytest.approx(20)
    assert astar(passable, (0, 0), (10, 20)).length == pytest.approx(10 * math.sqrt(2) + 10)


def test_no_corner_cutting_through_diagonal_gap():
    # two obstacle cells touching at a corner: the diagonal between them is closed
    passable = np.ones((2, 2), bool)
    passable[0, 1] = passable[1, 0] = False
    assert not astar(passable, (0, 0), (1, 1)).found
    passable[0, 1] = True
    assert astar(passable, (0, 0), (1, 1)).length == pytest.approx(2.0)


def test_wall_detour_and_unreachable():
    passable = np.ones((9, 9), bool)
    passable[:, 4] = False
    assert not astar(passable, (4, 0), (4, 8)).found
    assert not astar(passable, (4, 0), (4, 4)).found  # impassable goal
    passable[8, 4] = True
    path = astar(passable, (4, 0), (4, 8))
    assert path.length == pytest.approx(dijkstra(passable, (4, 0))[4, 8])
    assert path_is_clear(passable, path.cells)
    passable[8, 4] = False
    assert not path_is_clear(passable, path.cells)


def test_start_inside_obstacle_counts_as_passable():
    passable = np.ones((5, 5), bool)
    passable[2, 2] = False
    assert astar(passable, (2, 2), (2, 4)).length == pytest.approx(2.0)


def test_bad_cells_raise():
    with pytest.raises(ValueError, match="outside"):
        astar(np.ones((3, 3), bool), (0, 0), (5, 0))
    with pytest.raises(ValueError, match="2-D"):
        astar(np.ones(3, bool), (0, 0), (1, 1))


def test_heap_growth_large_open_grid():
    passable = np.ones((300, 300), bool)
    field = distance_field(passable, (150, 150))
    assert field.dist[0, 0] == pytest.approx(150 * math.sqrt(2))
    assert np.isfinite(field.dist).all()


@pytest.mark.parametrize("radius", [0.5, 1.0, 1.5, 2.3, 4.0])
def test_inflate_matches_brute_force(radius):
    rng = np.random.default_rng(int(radius * 10))
    obstacle = rng.random((25, 30)) < 0.05
    got = inflate(obstacle, radius)
    obs = np.argwhere(obstacle)
    rr, cc = np.mgrid[0:25, 0:30]
    d2 = ((rr[..., None] - obs[:, 0]) ** 2 + (cc[..., None] - obs[:, 1]) ** 2).min(axis=-1)
    np.testing.assert_array_equal(got, d2 <= radius * radius + 1e-9)


def test_astar_reference_agrees():
    rng = np.random.default_rng(7)
    passable = random_grid(rng)
    ref = dijkstra(passable, (0, 0))
    for goal in [(23, 30), (10, 10), (5, 20)]:
        assert astar_ref(passable, (0, 0), goal) == pytest.approx(ref[goal]) or math.isinf(ref[goal])
