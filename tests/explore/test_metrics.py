"""ρ (Eq. 11) and RA (Eq. 12) on hand-made final maps with known answers, and which map each uses."""

import numpy as np
import pytest

from baselines.frontier import FrontierExplorer
from sensemap_bench.explore.episode import EpisodeSettings, explorable_region, run_episode
from sensemap_bench.explore.episode_metrics import coverage_eq11, ra_eq12, ra_recall
from sensemap_bench.explore.sensemap_explorer import SenseMapExplorer
from sensemap_bench.world.lidar import Lidar
from sensemap_bench.world.raster import WorldMap, start_region
from sensemap_bench.world.types import FREE, Pose
from tests.helpers.maps import make_world


def test_ra_is_the_precision_of_the_claimed_free_cells():
    truth = np.zeros((10, 10), bool)  # True = truly free
    truth[0, :8] = True
    claimed = np.zeros((10, 10), bool)
    claimed[0, :] = True  # 10 cells claimed free, 8 of them truly free
    assert ra_eq12(claimed, truth) == pytest.approx(0.8)
    truth[1:5, :] = True  # more free space nobody claimed: precision is unchanged
    assert ra_eq12(claimed, truth) == pytest.approx(0.8)
    assert ra_eq12(np.zeros_like(claimed), truth) == 0.0  # nothing claimed free


def test_coverage_and_recall_over_the_explorable_region():
    region = np.zeros((10, 10), bool)
    region[:5, :] = True  # 50 explorable free cells
    seen = np.zeros((10, 10), bool)
    seen[:2, :] = True  # 20 of them seen free ...
    seen[8, :3] = True  # ... plus 3 outside the region (a sealed pocket): not counted
    assert coverage_eq11(seen, region) == pytest.approx(20 / 50)
    assert ra_recall(seen, region) == pytest.approx(20 / 50)


class AllFree:
    """A predictor that calls every cell free: RA (Eq. 12) must punish it, ρ must not count it."""

    def __call__(self, onehot):
        return np.zeros(onehot.shape[-2:], np.float32)


def test_episode_metrics_use_the_documented_maps():
    g = np.ones((60, 90), np.uint8)
    g[5:-5, 5:-5] = 0
    g[5:-5, 44:46] = 1  # two rooms, no door: the right one is a sealed pocket
    world = make_world(g)
    start = Pose(15.5, 30.5, 0.0)
    sm = SenseMapExplorer(AllFree(), crop_px=64, predict_every=1)
    res = run_episode(world, sm, Lidar(beams=360, range_px=20), start, EpisodeSettings(step_m=0.2, max_time_s=30.0))
    region = explorable_region(g, start)
    # ρ: the observation map over the explorable region (predictions never count)
    assert res.coverage == pytest.approx(coverage_eq11(res.maps["observation"] == FREE, region))
    # RA: the final binarised map over the whole map; the all-free model claims walls and outside
    recon = res.maps["binarised"]
    want = np.count_nonzero(recon & (g == 0)) / np.count_nonzero(recon)
    assert res.ra == pytest.approx(want) and res.ra < 0.9
    assert res.ra_recall == pytest.approx(np.count_nonzero(recon & region) / region.sum())
    assert (sm.rho_map, FrontierExplorer.rho_map) == ("observation", "observation")
    assert sm.ra_map.startswith("reconstruction") and FrontierExplorer.ra_map.startswith("observation")


def big_hall_grid():
    """A 60 m x 45 m office floor at 0.2 m/px: a long corridor and 2 x 6 large rooms."""
    g = np.ones((235, 310), np.uint8)
    g[5:-5, 5:-5] = 0
    g[105:110, 5:-5] = 1  # corridor walls
    g[125:130, 5:-5] = 1
    for c in range(55, 300, 50):
        g[5:105, c : c + 2] = 1
        g[130:-5, c : c + 2] = 1
    for c in range(5, 300, 50):
        g[105:110, c + 20 : c + 30] = 0  # doors
        g[125:130, c + 20 : c + 30] = 0
    return g


@pytest.mark.slow
def test_baseline_on_a_large_map_finishes_by_exploring_not_by_the_cap(compose):
    """The frontier baseline needs more than the old 1800 s cap here (about 3,800 s with a 4 m LiDAR);
    with the configured cap it ends because nothing is left to explore."""
    from omegaconf import OmegaConf

    cfg = compose("task=explore")
    settings = EpisodeSettings(**OmegaConf.to_container(cfg.task.episode, resolve=True))
    assert settings.max_time_s >= 2 * 2335.56  # paper Table 6, frontier mean (source line 432)
    g = big_hall_grid()
    world = WorldMap(g, 0.2, "hall", "handmade", start_region(g, 1.0), 1.0)  # robot radius 0.2 m
    res = run_episode(world, FrontierExplorer(), Lidar(beams=180, range_px=20), Pose(20.5, 117.5, 0.0), settings,
                      keep_maps=False)
    assert res.sim_time_s > 1800.0
    assert res.stop_reason in ("no_frontier", "no_reachable_frontier"), res.stop_reason
    assert res.coverage > 0.95
