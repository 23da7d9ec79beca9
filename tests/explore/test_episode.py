import numpy as np
import pytest

from baselines.frontier import FrontierExplorer
from sensemap_bench.explore.episode import EpisodeSettings, run_episode
from sensemap_bench.explore.episode_metrics import coverage_on_grid
from sensemap_bench.explore.episode_pictures import final_maps_image
from sensemap_bench.explore.sensemap_explorer import GroundTruthPredictor, SenseMapExplorer
from sensemap_bench.world.lidar import Lidar
from sensemap_bench.world.types import Pose
from tests.helpers.maps import make_world


def room_grid(h=70, w=110):
    g = np.ones((h + 10, w + 10), np.uint8)
    g[5:-5, 5:-5] = 0
    return g


def test_single_room_explored_and_stops():
    world = make_world(room_grid())
    steps = []
    res = run_episode(world, FrontierExplorer(), Lidar(beams=360, range_px=40), Pose(12.5, 12.5, 0.0),
                      EpisodeSettings(step_m=0.2), on_step=lambda s: steps.append(s.step))
    assert res.coverage >= 0.99
    assert res.stop_reason in ("no_frontier", "no_reachable_frontier")
    assert res.steps < 500 and res.collisions == 0
    assert steps == list(range(res.steps + 1))  # the hook sees every scan, the initial one included
    assert res.sim_time_s > 0 and res.path_length_m > 0
    assert np.all(np.diff(res.curve_time_s) > 0) and np.all(np.diff(res.curve_coverage) >= 0)
    # the classic explorer's final map is what it saw: every cell it calls free is free (RA, Eq. 12),
    # and it recovers as much of the free space as it covered (ra_recall = ρ)
    assert res.ra == 1.0 and res.ra_recall == pytest.approx(res.coverage)


@pytest.mark.slow
def test_perfect_predictor_beats_frontier_with_full_ra(office_world):
    start = Pose(20.5, 110.5, 0.0)
    settings = EpisodeSettings(step_m=0.2)
    base = run_episode(office_world, FrontierExplorer(), Lidar(beams=360, range_px=60), start, settings)
    sm = SenseMapExplorer(GroundTruthPredictor(office_world.grid), crop_px=128)
    res = run_episode(office_world, sm, Lidar(beams=360, range_px=60), start, settings)
    assert base.coverage >= 0.99
    assert res.ra == 1.0 and res.ra_recall == 1.0
    assert res.sim_time_s < 0.8 * base.sim_time_s
    assert res.predictions == res.steps + 1


def test_unreachable_frontier_is_dropped_not_looped():
    g = room_grid(60, 120)
    g[5:-5, 62:64] = 1
    g[33:36, 62:64] = 0  # a 3-px slit: the LiDAR sees through it, a radius-3 robot cannot pass
    world = make_world(g)
    res = run_episode(world, FrontierExplorer(), Lidar(beams=360, range_px=80), Pose(20.5, 35.5, 0.0),
                      EpisodeSettings(step_m=0.2, max_steps=3000))
    assert res.stop_reason == "no_reachable_frontier"
    assert res.unreachable_clusters > 0 and res.steps < 3000
    assert 0.3 < res.coverage < 0.99


def test_time_limit_and_determinism(office_world):
    settings = EpisodeSettings(step_m=0.2, max_time_s=20.0)
    runs = [run_episode(office_world, FrontierExplorer(), Lidar(beams=360, range_px=60, noise_std_px=0.5, seed=3),
                        Pose(20.5, 110.5, 0.0), settings) for _ in range(2)]
    assert runs[0].stop_reason == "time_limit"
    assert 20.0 <= runs[0].sim_time_s < 22.0
    np.testing.assert_array_equal(runs[0].trajectory, runs[1].trajectory)
    np.testing.assert_array_equal(runs[0].maps["observation"], runs[1].maps["observation"])


def test_start_in_wall_raises(office_world):
    with pytest.raises(ValueError, match="collides"):
        run_episode(office_world, FrontierExplorer(), Lidar(beams=90, range_px=30), Pose(2.5, 2.5, 0.0))


def test_coverage_on_grid_step_function():
    got = coverage_on_grid(np.array([0.0, 1.0, 2.5]), np.array([0.1, 0.4, 0.9]), np.array([0.0, 0.5, 1.0, 2.0, 3.0, 9.0]))
    np.testing.assert_allclose(got, [0.1, 0.1, 0.4, 0.4, 0.9, 0.9])


def test_final_maps_image_has_five_panels(office_world):
    sm = SenseMapExplorer(GroundTruthPredictor(office_world.grid), crop_px=64)
    res = run_episode(office_world, sm, Lidar(beams=180, range_px=30), Pose(20.5, 110.5, 0.0),
                      EpisodeSettings(step_m=0.2, max_time_s=15.0))
    img = final_maps_image(res.maps, res.trajectory)
    assert img.shape == (200 + 22, 5 * 200 + 4 * 4, 3)
    assert (img[22:, 200 * 3 + 12 : 200 * 4 + 12] != 128).any()  # prediction panel is not the placeholder
