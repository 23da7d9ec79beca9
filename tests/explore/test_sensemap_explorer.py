import numpy as np
import pytest

from sensemap_bench.explore.crop import window
from sensemap_bench.explore.frontiers import find_clusters
from sensemap_bench.explore.sensemap_explorer import GroundTruthPredictor, SenseMapExplorer
from sensemap_bench.world.observation import local_crop
from sensemap_bench.world.types import Pose


class Constant:
    def __init__(self, value):
        self.value = value
        self.calls = 0

    def __call__(self, onehot):
        assert onehot.dtype == np.float32 and onehot.shape[0] == 3
        np.testing.assert_array_equal(onehot.sum(axis=0), 1.0)
        self.calls += 1
        return np.full(onehot.shape[1:], self.value, np.float32)


@pytest.mark.parametrize("pose", [Pose(20.5, 20.5), Pose(2.2, 37.9), Pose(39.5, 0.5)])
def test_window_matches_local_crop(pose):
    grid = np.arange(40 * 40, dtype=np.float32).reshape(40, 40)
    win = window(grid.shape, pose, 16)
    crop = local_crop(grid, pose, 8, -1.0)
    np.testing.assert_array_equal(crop[win.crop_sl], grid[win.map_sl])
    assert (np.delete(crop.ravel(), np.ravel_multi_index(np.indices(crop.shape)[:, win.crop_sl[0], win.crop_sl[1]].reshape(2, -1), crop.shape)) == -1).all()


def test_fusion_eq6_and_seen_cells_kept():
    pred = Constant(0.8)
    ex = SenseMapExplorer(pred, crop_px=10, alpha=0.25)
    ex.reset((30, 30), 0.05, 1.0)
    obs = np.full((30, 30), 0.5, np.float32)
    obs[15, 15] = 0.0
    obs[15, 16] = 1.0
    pose = Pose(15.5, 15.5)
    ex.observe(obs, pose, 0)
    inside = 0.25 * 0.8 + 0.75 * 0.5
    assert ex.prob[12, 12] == pytest.approx(inside)
    assert ex.prob[0, 0] == 0.5 and ex.prob[9, 15] == 0.5 and ex.prob[15, 20] == 0.5  # crop: rows/cols 10..19
    assert ex.prob[10, 10] == pytest.approx(inside) and ex.prob[19, 19] == pytest.approx(inside)
    assert ex.prob[15, 15] == 0.0 and ex.prob[15, 16] == 1.0
    ex.observe(obs, pose, 1)
    assert ex.prob[12, 12] == pytest.approx(0.25 * 0.8 + 0.75 * inside)
    assert ex.stats.predictions == pred.calls == 2
    free, unc, obst = ex.class_maps()
    assert free[15, 15] and obst[15, 16] and obst[12, 12] and unc[0, 0]


def test_without_observed_override_m_prob_is_eq6_alone():
    """Alg. 2 as written: the cells the LiDAR saw keep the fused value, not the observation."""
    pred = Constant(0.8)
    ex = SenseMapExplorer(pred, crop_px=10, alpha=0.25, observed_override=False)
    ex.reset((30, 30), 0.05, 1.0)
    obs = np.full((30, 30), 0.5, np.float32)
    obs[15, 15] = 0.0
    obs[15, 16] = 1.0
    pose = Pose(15.5, 15.5)
    inside = 0.25 * 0.8 + 0.75 * 0.5
    ex.observe(obs, pose, 0)
    assert ex.prob[15, 15] == pytest.approx(inside) and ex.prob[15, 16] == pytest.approx(inside)
    ex.observe(obs, pose, 1)
    assert ex.prob[15, 15] == pytest.approx(0.25 * 0.8 + 0.75 * inside)
    # a "free" prediction needs six fusions from 0.5 before a cell falls below tau = 0.1
    ex = SenseMapExplorer(Constant(0.0), crop_px=10, observed_override=False)
    ex.reset((30, 30), 0.05, 1.0)
    for step in range(6):
        assert not ex.class_maps()[0][15, 15]
        ex.observe(obs, pose, step)
    assert ex.class_maps()[0][15, 15]


def two_frontiers_map() -> tuple[np.ndarray, Pose]:
    """Robot at (row 30, col 20). Frontier A behind a wall: 12 px in a straight line, ~60 px to drive
    (through a door at the bottom). Frontier B in the open: ~25 px either way."""
    obs = np.zeros((60, 60), np.float32)
    obs[:3, :] = obs[-3:, :] = obs[:, :3] = obs[:, -3:] = 1.0
    obs[3:45, 26:28] = 1.0  # the wall; door rows 45..56
    obs[28:33, 30:35] = 0.5  # A: unknown pocket right of the wall
    obs[3:7, 8:13] = 0.5  # B: unknown pocket at the top left
    return obs, Pose(20.5, 30.5)


@pytest.mark.parametrize("distance,side", [("path", "B"), ("centroid", "A")])
def test_cluster_distance_path_or_centroid(distance, side):
    from baselines.frontier import FrontierExplorer

    obs, pose = two_frontiers_map()
    ex = FrontierExplorer(distance=distance)
    ex.reset(obs.shape, 0.05, 1.0)
    ex.observe(obs, pose, 0)
    out = ex.plan(pose)
    r, c = out.target.cell
    assert (c > 27) if side == "A" else (r < 10 and c < 20), out.target.cell
    assert out.target.path.found and tuple(out.target.path.cells[-1]) == out.target.cell
    with pytest.raises(ValueError, match="explorer.distance"):
        FrontierExplorer(distance="euclid")


def test_predict_every_skips_predictions():
    pred = Constant(0.2)
    ex = SenseMapExplorer(pred, crop_px=8, predict_every=3)
    ex.reset((20, 20), 0.05, 1.0)
    obs = np.full((20, 20), 0.5, np.float32)
    for step in range(7):
        ex.observe(obs, Pose(10.5, 10.5), step)
    assert pred.calls == 3  # steps 0, 3, 6


def test_cost_prefers_uncertain_cluster_at_equal_distance():
    prob = np.full((21, 41), 0.5, np.float32)
    prob[:, 18:23] = 0.0  # free strip in the middle, frontiers on both sides
    prob[:, :18] = 0.45  # left side: confidently-leaning obstacle, |0.5 - M| = 0.05
    prob[:, 23:] = 0.2   # right side: leaning free, |0.5 - M| = 0.3
    free, unc = prob < 0.1, (prob >= 0.1) & (prob <= 0.5)
    cl = find_clusters(prob, free, unc, np.where(free, 1.0, np.inf))
    ex = SenseMapExplorer(Constant(0.5), crop_px=8, w_prob=1.0, w_dis=1.0)
    ex.reset(prob.shape, 0.05, 1.0)
    cost = ex.score(cl)
    left = int(np.argmin(cl.centroid[:, 1]))
    assert cl.n == 2 and cost[left] < cost[1 - left]
    np.testing.assert_allclose(sorted(cl.uncertainty), [0.05, 0.3], atol=1e-6)
    np.testing.assert_allclose(cost - cl.uncertainty, 0.05)  # distance 1 px at 0.05 m/px, w_dis = 1


def test_ground_truth_predictor_pads_with_obstacle():
    grid = np.zeros((10, 10), np.uint8)
    grid[0, :] = 1
    gt = GroundTruthPredictor(grid)
    gt.set_origin(-2, -2)
    out = gt(np.zeros((3, 6, 6), np.float32))
    assert out.shape == (6, 6)
    assert (out[:2] == 1).all() and (out[:, :2] == 1).all() and (out[2, 2:] == 1).all() and (out[3:, 2:] == 0).all()


def test_bad_parameters_raise():
    with pytest.raises(ValueError, match="alpha"):
        SenseMapExplorer(Constant(0.5), crop_px=8, alpha=0.0)
    with pytest.raises(ValueError, match="tau/nu"):
        SenseMapExplorer(Constant(0.5), crop_px=8, tau=0.6, nu=0.5)
    with pytest.raises(ValueError, match="even"):
        SenseMapExplorer(Constant(0.5), crop_px=7)
