import numpy as np
import pytest

from sensemap_bench.world.lidar import Lidar
from sensemap_bench.world.types import OBSTACLE, UNKNOWN, Pose, new_observation_map
from tests.helpers.maps import random_grid
from tests.world.lidar_oracle import visible_cells


def _free_pose(g, rng):
    rows, cols = np.nonzero(g == 0)
    k = rng.integers(len(rows))
    return Pose(cols[k] + rng.uniform(0.05, 0.95), rows[k] + rng.uniform(0.05, 0.95), rng.uniform(-np.pi, np.pi))


def test_matches_line_of_sight_oracle_on_random_maps(rng):
    lidar = Lidar(beams=720, range_px=70)
    inter = seen_total = vis_total = 0
    for _ in range(12):
        g = random_grid(rng)
        pose = _free_pose(g, rng)
        seen = lidar.scan(g, pose).to_full(g.shape) > 0
        vis = visible_cells(g, pose.x, pose.y, 70)
        inter += int((seen & vis).sum())
        seen_total += int(seen.sum())
        vis_total += int(vis.sum())
    recall, false_seen = inter / vis_total, 1 - inter / seen_total
    assert recall >= 0.99, recall
    assert false_seen <= 0.005, false_seen


def test_long_range_is_gap_free_in_open_space():
    g = np.zeros((700, 700), np.uint8)
    g[0], g[-1], g[:, 0], g[:, -1] = 1, 1, 1, 1
    pose = Pose(350.5, 350.5, 0.3)
    seen = Lidar(720, 320).scan(g, pose).to_full(g.shape) > 0
    rr, cc = np.mgrid[:700, :700]
    inside = np.hypot(cc + 0.5 - pose.x, rr + 0.5 - pose.y) <= 320
    assert seen[inside].mean() == 1.0
    assert not seen[~inside].any()
    # beams alone (no fill) leave a large share unseen: the fill is what closes it
    sparse = Lidar(720, 320, fill_spacing_px=1.0).scan(g, pose).to_full(g.shape) > 0
    assert sparse[inside].mean() > 0.999


@pytest.mark.parametrize("kind", ["horizontal", "vertical", "diagonal", "antidiagonal", "shallow"])
def test_never_sees_behind_a_one_cell_wall(kind):
    n = 200
    g = np.zeros((n, n), np.uint8)
    g[0], g[-1], g[:, 0], g[:, -1] = 1, 1, 1, 1
    rr, cc = np.mgrid[:n, :n]
    if kind == "horizontal":
        wall = rr == 120
        behind = rr > 120
    elif kind == "vertical":
        wall = cc == 120
        behind = cc > 120
    elif kind == "diagonal":  # 8-connected staircase: cells only touch at corners
        wall = rr == cc
        behind = rr > cc
    elif kind == "antidiagonal":
        wall = rr + cc == 230
        behind = rr + cc > 230
    else:  # a Bresenham line of slope 1/3, 8-connected
        import cv2

        m = np.zeros_like(g)
        cv2.line(m, (-10, 200), (210, 126), 1, 1, lineType=cv2.LINE_8)
        wall = m.astype(bool)
        # cells below the digital line in every column
        first = np.argmax(wall, axis=0)
        behind = rr > first[None, :]
    g[wall] = 1
    lidar = Lidar(720, 300)
    rng = np.random.default_rng(0)
    for _ in range(20):
        while True:
            p = Pose(rng.uniform(2, n - 2), rng.uniform(2, n - 2), rng.uniform(-3, 3))
            r, c = p.cell
            if not behind[r, c] and not wall[r, c] and g[r, c] == 0:
                break
        # also exact 45-degree rays through cell corners: poses at cell centres
        for pose in (p, Pose(np.floor(p.x) + 0.5, np.floor(p.y) + 0.5, 0.0)):
            seen = lidar.scan(g, pose).to_full(g.shape) > 0
            assert not (seen & behind).any(), (kind, pose)


def test_update_marks_free_and_obstacle_and_keeps_unknown(rng):
    g = random_grid(rng)
    pose = _free_pose(g, rng)
    obs = new_observation_map(g.shape)
    s = Lidar(360, 60).update(obs, g, pose)
    full = s.to_full(g.shape)
    assert set(np.unique(obs)) <= {0.0, 0.5, 1.0}
    assert np.all(obs[full == 1] == 0.0)
    assert np.all(obs[full >= 2] == OBSTACLE)
    assert np.all(obs[full == 0] == UNKNOWN)
    assert np.all(g[obs == 1.0] == 1) and np.all(g[obs == 0.0] == 0)
    assert s.ranges.shape == (360,) and np.all(s.ranges <= 60)


def test_obstacles_are_sticky_under_noise(rng):
    g = random_grid(rng)
    pose = _free_pose(g, rng)
    obs = new_observation_map(g.shape)
    Lidar(720, 60).update(obs, g, pose)
    walls = obs == 1.0
    noisy = Lidar(720, 60, noise_std_px=2.0, seed=3)
    for _ in range(5):
        noisy.update(obs, g, pose)
    assert np.all(obs[walls] == 1.0)
    # noise only shortens returns (never through a wall): nothing free beyond the exact view
    exact = Lidar(720, 60).scan(g, pose).to_full(g.shape) > 0
    assert not ((obs == 0.0) & ~exact).any()


def test_noise_is_seeded(rng):
    g = random_grid(rng)
    pose = _free_pose(g, rng)
    a = Lidar(360, 60, noise_std_px=1.0, seed=7).scan(g, pose)
    b = Lidar(360, 60, noise_std_px=1.0, seed=7).scan(g, pose)
    assert np.array_equal(a.ranges, b.ranges) and np.array_equal(a.labels, b.labels)


def test_map_edge_is_handled():
    g = np.zeros((50, 50), np.uint8)
    s = Lidar(180, 100).scan(g, Pose(1.5, 1.5))
    full = s.to_full(g.shape)
    assert (full > 0).all()


def test_bad_inputs():
    with pytest.raises(ValueError, match="beams"):
        Lidar(beams=1)
    with pytest.raises(ValueError, match="obs_map"):
        Lidar(90, 10).update(np.zeros((5, 5)), np.zeros((5, 5), np.uint8), Pose(2, 2))
