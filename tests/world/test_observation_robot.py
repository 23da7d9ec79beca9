import numpy as np
import pytest

from sensemap_bench.world.lidar import Lidar
from sensemap_bench.world.map_pictures import (
    render_crop,
    render_grid,
    render_observation,
    render_plan,
    render_trajectory,
)
from sensemap_bench.world.observation import from_onehot, local_crop, to_onehot
from sensemap_bench.world.procedural import generate
from sensemap_bench.world.raster import rasterize
from sensemap_bench.world.robot import MotionModel, Robot
from sensemap_bench.world.types import UNKNOWN, Pose, new_observation_map


def test_crop_centre_and_padding_at_edges():
    a = np.arange(100, dtype=np.float32).reshape(10, 10)
    c = local_crop(a, Pose(0.5, 0.5), 3, UNKNOWN)
    assert c.shape == (6, 6) and c[3, 3] == a[0, 0]
    assert np.all(c[:3] == UNKNOWN) and np.all(c[:, :3] == UNKNOWN)
    assert np.array_equal(c[3:, 3:], a[:3, :3])
    g = np.zeros((10, 10), np.uint8)
    gc = local_crop(g, (9.9, 9.1), 4, 1)
    assert gc.dtype == np.uint8 and gc[4, 4] == 0 and np.all(gc[5:, :] == 1) and np.all(gc[:, 5:] == 1)
    # interior crop is a plain window
    assert np.array_equal(local_crop(a, (5.2, 4.7), 2, -1), a[2:6, 3:7])


def test_onehot_channels():
    obs = np.array([[0.0, 0.5, 1.0]], np.float32)
    oh = to_onehot(obs)
    assert oh.dtype == np.uint8 and oh.shape == (3, 1, 3)
    assert oh[:, 0, 0].tolist() == [1, 0, 0] and oh[:, 0, 1].tolist() == [0, 1, 0] and oh[:, 0, 2].tolist() == [0, 0, 1]
    assert np.array_equal(from_onehot(oh), obs)


def test_robot_collision_and_motion_time():
    g = np.zeros((40, 40), np.uint8)
    g[:, 20] = 1
    r = Robot(3.0)
    assert r.is_free(g, 10.5, 10.5) and not r.is_free(g, 18.5, 10.5) and not r.is_free(g, -1, 5)
    assert r.segment_free(g, (5.5, 5.5), (10.5, 30.5))
    assert not r.segment_free(g, (10.5, 10.5), (30.5, 10.5))
    m = MotionModel(linear_speed_mps=0.5, angular_speed_rps=1.0)
    path = np.array([[0, 0], [20, 0], [20, 20]], float)  # 40 px = 2 m at 0.05, one 90° turn
    assert m.path_time(path, 0.05, start_theta=0.0) == pytest.approx(2 / 0.5 + np.pi / 2)
    assert m.path_time(path[:1], 0.05) == 0.0


def test_renders_write_pngs(tmp_path):
    plan = generate("office", 0, 0)
    w = rasterize(plan, 0.0625, 3.2)
    pose = w.sample_start(np.random.default_rng(0))
    obs = new_observation_map(w.grid.shape)
    Lidar(360, 120).update(obs, w.grid, pose)
    files = [render_plan(plan, tmp_path / "plan.png"), render_grid(w, tmp_path / "grid.png"),
             render_observation(obs, tmp_path / "obs.png", pose),
             render_trajectory(w.grid, [pose, Pose(pose.x + 5, pose.y, 0)], tmp_path / "traj.png", obs=obs),
             render_crop(local_crop(obs, pose, 64, UNKNOWN), tmp_path / "crop.png", local_crop(w.grid, pose, 64, 1))]
    import cv2

    for f in files:
        img = cv2.imread(str(f))
        assert img is not None and img.size > 0
    crop = cv2.imread(str(files[-1]))
    assert crop.shape[:2] == (128, 128 + 4 + 128)


def test_exact_robot_test_frees_a_disk_that_fits_where_the_bound_does_not():
    rng = np.random.default_rng(0)
    grid = (rng.random((40, 40)) < 0.08).astype(np.uint8)
    xy = rng.uniform(4, 36, (4000, 2))
    ys, xs = np.nonzero(grid)
    dist = np.sqrt((xy[:, 0, None] - xs - 0.5) ** 2 + (xy[:, 1, None] - ys - 0.5) ** 2).min(axis=1)
    truth = (grid[xy[:, 1].astype(int), xy[:, 0].astype(int)] == 0) & (dist > 3.2)
    exact = Robot(3.2, exact=True).free_points(grid, xy)
    bound = Robot(3.2).free_points(grid, xy)
    np.testing.assert_array_equal(exact, truth)  # no obstacle cell centre within the radius, exactly
    assert not (bound & ~truth).any()  # the bound never frees a colliding disk ...
    assert (truth & ~bound).sum() > 50  # ... but blocks many that fit
