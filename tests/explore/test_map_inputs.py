"""Users' own maps for ``task=explore``: a folder of maps at several resolutions, bad files and start
rows named while the rest still run, outside-as-obstacle options, ``.npy`` grids."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from omegaconf import OmegaConf

from baselines.frontier import FrontierExplorer
from sensemap_bench.explore.episode import EpisodeSettings, run_episode
from sensemap_bench.explore.map_inputs import all_worlds, read_starts
from sensemap_bench.world.lidar import Lidar
from sensemap_bench.world.raster import rasterize
from sensemap_bench.world.sources import NpyMapSource, RosMapSource

MPP = 0.0625


def building(res: float, w_m: float = 8.0, h_m: float = 5.0, outside_free: bool = False) -> np.ndarray:
    """Grey image (254 free, 0 wall, 205 unknown) of a w×h m building with a dividing wall and a door."""
    W, H = round(w_m / res), round(h_m / res)
    m = round(0.5 / res)  # 0.5 m of outside around the building
    img = np.full((H + 2 * m, W + 2 * m), 254 if outside_free else 205, np.uint8)
    wall = max(1, round(0.1 / res))
    img[m : m + H, m : m + W] = 0
    img[m + wall : m + H - wall, m + wall : m + W - wall] = 254
    c = m + W // 2
    img[m : m + H, c : c + wall] = 0
    img[m + H // 3 : m + H // 3 + round(1.0 / res), c : c + wall] = 254  # a 1 m door
    return img


def write_ros(folder: Path, name: str, res: float, img: np.ndarray, origin=(0.0, 0.0)) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(folder / f"{name}.png"), img)
    (folder / f"{name}.yaml").write_text(f"image: {name}.png\nresolution: {res}\norigin: [{origin[0]}, {origin[1]}, 0.0]\n"
                                         "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    return folder / f"{name}.yaml"


def cfg_for(source: dict):
    return OmegaConf.create({"dataset": {"name": "user", "source": source}})


def ros_folder(tmp_path: Path) -> Path:
    root = tmp_path / "maps"
    write_ros(root, "fine", 0.05, building(0.05))
    write_ros(root, "coarse", 0.1, building(0.1, 9.0, 6.0))
    return root


def test_a_ros_folder_with_two_resolutions_rasterises_each_at_the_world_resolution_and_explores(tmp_path):
    root = ros_folder(tmp_path)
    worlds, errors = all_worlds(cfg_for({"_target_": "sensemap_bench.world.sources.RosMapSource", "root": str(root)}),
                                MPP, 0.2 / MPP, crop_px=96)
    assert errors == [] and sorted(w.map_id for w in worlds) == ["coarse", "fine"]
    for w in worlds:
        assert w.meters_per_pixel == MPP
        width_m = (w.grid.shape[1] - 16) * MPP  # minus the 8-px pad each side
        assert width_m == pytest.approx({"fine": 9.0, "coarse": 10.0}[w.map_id], abs=0.15)
        start = w.sample_start(np.random.default_rng(0))
        r = run_episode(w, FrontierExplorer(smooth_paths=True), Lidar(beams=240, range_px=48, seed=0), start,
                        EpisodeSettings(max_time_s=900), keep_maps=False)
        assert r.coverage > 0.95, (w.map_id, r.coverage, r.stop_reason)


def test_a_bad_map_is_named_and_the_others_still_load(tmp_path):
    root = ros_folder(tmp_path)
    (root / "broken.yaml").write_text("image: nothing.png\nresolution: 0.05\n")
    write_ros(root, "tiny", 0.05, building(0.05, 2.0, 1.5))  # smaller than the 96-px crop both ways
    worlds, errors = all_worlds(cfg_for({"_target_": "sensemap_bench.world.sources.RosMapSource", "root": str(root)}),
                                MPP, 0.2 / MPP, crop_px=96)
    assert sorted(w.map_id for w in worlds) == ["coarse", "fine"]
    by_file = {Path(e.file).name: e.message for e in errors}
    assert set(by_file) == {"broken.yaml", "tiny.yaml"}
    assert "nothing.png does not exist" in by_file["broken.yaml"] and "smaller than the 96-px crop" in by_file["tiny.yaml"]


def test_starts_csv_with_one_bad_row_keeps_the_good_rows_and_names_the_bad_one(tmp_path):
    root = ros_folder(tmp_path)
    worlds, _ = all_worlds(cfg_for({"_target_": "sensemap_bench.world.sources.RosMapSource", "root": str(root)}),
                           MPP, 0.2 / MPP, crop_px=96)
    csv_path = tmp_path / "starts.csv"
    # ROS map frame (y up, origin 0,0 at the image's bottom-left): (2, 2.5) m is inside the first room;
    # (0.2, 0.2) m is outside the building (unknown = obstacle)
    csv_path.write_text("map_id,x_m,y_m,theta_deg\nfine,2.0,2.5,90\nfine,0.2,0.2,0\ncoarse,6.5,3.0,0\nnope,1,1,0\n")
    starts, errors = read_starts(csv_path, worlds, seed=0)
    assert [(s.world.map_id, s.label) for s in starts] == [("fine", 2), ("coarse", 4)]
    assert starts[0].pose.theta == pytest.approx(np.pi / 2)
    assert [(e.line, e.file) for e in errors] == [(3, str(csv_path)), (5, str(csv_path))]
    assert "obstacle" in errors[0].message and "unknown map 'nope'" in errors[1].message
    assert str(errors[0]).startswith(f"{csv_path}, line 3: ")
    fine = next(w for w in worlds if w.map_id == "fine")
    # metres -> pixels: x from the grid origin, y flipped (image row 0 is the top)
    assert starts[0].pose.x == pytest.approx((2.0 - fine.origin_m[0]) / MPP)
    assert starts[0].pose.y == pytest.approx((-2.5 - fine.origin_m[1]) / MPP)


def test_starts_csv_in_pixels_and_a_bad_header(tmp_path):
    root = ros_folder(tmp_path)
    worlds, _ = all_worlds(cfg_for({"_target_": "sensemap_bench.world.sources.RosMapSource", "root": str(root)}),
                           MPP, 0.2 / MPP, crop_px=96)
    fine = next(w for w in worlds if w.map_id == "fine")
    r, c = np.argwhere(fine.start_mask)[0]
    good = tmp_path / "px.csv"
    good.write_text(f"map_id,x_px,y_px\nfine,{c + 0.5},{r + 0.5}\nfine,-3,4\n")
    starts, errors = read_starts(good, worlds, seed=0)
    assert len(starts) == 1 and starts[0].pose.x == c + 0.5 and "off map fine" in errors[0].message
    bad = tmp_path / "bad.csv"
    bad.write_text("map,x,y\nfine,1,1\n")
    with pytest.raises(ValueError, match=r"bad.csv, line 1: header .*x_m,y_m"):
        read_starts(bad, worlds, seed=0)


def test_free_outside_is_the_largest_region_unless_the_border_option_or_a_mask_says_outside(tmp_path):
    img = building(0.05, 6.0, 4.0, outside_free=True)
    img = cv2.copyMakeBorder(img, 60, 60, 60, 60, cv2.BORDER_CONSTANT, value=254)  # a big free car park
    root = tmp_path / "drawn"
    write_ros(root, "plan", 0.05, img)

    def start_inside(source) -> float:
        w = rasterize(next(iter(source)), MPP, 0.2 / MPP)
        inside = np.zeros_like(w.grid, bool)
        pad = 8 + round((60 + 10) * 0.05 / MPP)
        inside[pad:-pad, pad:-pad] = True
        return float((w.start_mask & inside).sum()) / max(int(w.start_mask.sum()), 1)

    assert start_inside(RosMapSource(str(root))) < 0.5  # the default: the outside is the start region
    assert start_inside(RosMapSource(str(root), outside="border")) == 1.0
    mask = np.zeros(img.shape, np.uint8)
    mask[60 + 10 : -60 - 10, 60 + 10 : -60 - 10] = 255
    cv2.imwrite(str(root / "plan.mask.png"), mask)
    assert start_inside(RosMapSource(str(root))) == 1.0  # mask: auto picks the file up
    assert start_inside(RosMapSource(str(root), mask="none")) < 0.5
    cv2.imwrite(str(root / "plan.mask.png"), mask[:-3])
    with pytest.raises(ValueError, match=r"plan.mask.png: mask shape"):
        next(iter(RosMapSource(str(root))))


def test_npy_grids_with_their_value_meaning(tmp_path):
    g = np.full((80, 120), 100, np.int16)  # 100 = wall
    g[5:-5, 5:-5] = 0  # 0 = free
    g[30:40, 60:70] = -1  # -1 = unknown: obstacle
    np.save(tmp_path / "peer.npy", g)
    np.save(tmp_path / "peer.mask.npy", np.ones_like(g, bool))  # a mask, not a map
    src = NpyMapSource(str(tmp_path), resolution=0.05)
    assert len(src) == 1
    plan = next(iter(src))
    assert plan.occupancy[35, 65] == 1 and plan.occupancy[20, 20] == 0 and plan.occupancy[0, 0] == 1
    assert plan.width_m == pytest.approx(6.0)
    prob = np.where(g == 0, 0.1, 0.9).astype(np.float32)
    np.save(tmp_path / "peer.npy", prob)
    assert next(iter(NpyMapSource(str(tmp_path), 0.05, free_below=0.5))).occupancy[20, 20] == 0
    with pytest.raises(ValueError, match="no free cell"):
        next(iter(NpyMapSource(str(tmp_path), 0.05, free_values=[7])))
    with pytest.raises(ValueError, match="resolution"):
        NpyMapSource(str(tmp_path), resolution=0)


@pytest.mark.slow
def test_explore_task_on_a_ros_folder_logs_the_new_metrics_and_names_the_bad_row(tmp_path, monkeypatch, compose):
    import csv

    from mlflow.tracking import MlflowClient

    from sensemap_bench.app import run_task

    root = ros_folder(tmp_path)
    starts = tmp_path / "starts.csv"
    starts.write_text("map_id,x_m,y_m\nfine,2.0,2.5\nfine,0.2,0.2\ncoarse,6.5,3.0\n")
    monkeypatch.setenv("SENSEMAP_ROOT", str(tmp_path))
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    cfg = compose(
        "task=explore", "dataset=rosmap", f"dataset.source.root={root}", "task.split=all",
        f"task.starts_file={starts}", "explorer=sensemap_safe", "explorer.predictor.oracle=true",
        "task.workers=1", "task.pngs=0", "task.progress=false", "task.episode.max_time_s=900",
        "world.lidar.range_px=48", "world.lidar.beams=240", f"tracking.uri={uri}",
        f"tracking.artifact_root={tmp_path}/art")
    summary = run_task(cfg)
    client = MlflowClient(tracking_uri=uri)
    exp = client.get_experiment_by_name(cfg.tracking.experiment)
    run_ = client.search_runs([exp.experiment_id], max_results=1)[0]
    m = run_.data.metrics
    assert run_.info.status == "FINISHED" and m["episodes"] == 2 and m["input_errors"] == 1
    for key in ("time_to_rho50_s_mean", "time_to_rho50_s_std", "time_to_rho50_s_n", "time_to_rho90_compute_s_mean",
                "coverage_auc_mean", "path_per_covered_m2_mean", "replans_per_min_mean", "turn_share_mean",
                "targets_abandoned_mean"):
        assert key in m, key
    assert m["time_to_rho90_s_n"] == 2 and m["time_to_rho90_compute_s_mean"] > m["time_to_rho90_s_mean"]
    assert summary["coverage_mean"] > 0.95
    local = client.download_artifacts(run_.info.run_id, "explore", str(tmp_path / "dl"))
    with open(f"{local}/episodes.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [(r["map_id"], r["start_index"]) for r in rows] == [("fine", "2"), ("coarse", "4")]
    assert all(float(r["time_to_rho80_s"]) > 0 for r in rows)
    with open(f"{local}/input_errors.csv") as fh:
        errs = list(csv.DictReader(fh))
    assert len(errs) == 1 and errs[0]["line"] == "3" and errs[0]["file"] == str(starts)
