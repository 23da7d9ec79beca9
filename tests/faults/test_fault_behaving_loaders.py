"""Bad floor-plan files and dataset folders met by a real job (the app's ``main``, run in-process):
exit 1, the whole error on one line naming the file, the field and what was expected, the run FAILED.

Each loader is reached the way a user reaches it: HouseExpo and KTH plans through ``task=world_stats``,
ROS and ``.npy`` maps through ``task=build_dataset`` (a ROS map also through ``task=explore
task.split=all``), dataset folders through ``task=stats``. Behaving cases tested elsewhere: a plan that
is not JSON, a missing dataset folder and a torn PNG (tests/scale/test_scale_bad_inputs.py).
"""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np
import pytest

from sensemap_bench.data import layout
from sensemap_bench.world.floorplan import FloorPlanError
from sensemap_bench.world.houseexpo import parse_houseexpo
from sensemap_bench.world.rosmap import load_rosmap
from tests.faults.faults_helpers import (
    APP_TIMEOUT,
    app_in_process,
    failed_with,
    job_failed,
    run_status,
    statuses,
)
from tests.helpers.app import run_app
from tests.helpers.data import make_tiny_dataset

SQUARE = [[0, 0], [4, 0], [4, 3], [0, 3]]
WORLD_STATS = ["task=world_stats", "~task.sources.kth", "~task.sources.procedural"]
BUILD = ["task=build_dataset", "task.progress=false", "dataset.workers=1"]
ROS_YAML = "image: map.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\n"


def houseexpo(tmp: Path, text: str) -> tuple[list[str], Path]:
    (tmp / "he").mkdir()
    (tmp / "he" / "p.json").write_text(text)
    args = [*WORLD_STATS, f"task.sources.houseexpo.root={tmp / 'he'}", "task.sources.houseexpo.split=null"]
    return args, tmp / "he" / "p.json"


def kth(tmp: Path, xml: str) -> tuple[list[str], Path]:
    (tmp / "kth").mkdir()
    (tmp / "kth" / "f.xml").write_text(f"<floor>{xml}</floor>")
    args = ["task=world_stats", "~task.sources.houseexpo", "~task.sources.procedural",
            f"task.sources.kth.root={tmp / 'kth'}"]
    return args, tmp / "kth" / "f.xml"


def rosmap(tmp: Path, yaml_text: str, image: bool = True) -> Path:
    folder = tmp / "ros"
    folder.mkdir()
    if image:
        img = np.full((40, 60), 254, np.uint8)
        img[:2], img[-2:], img[:, :2], img[:, -2:] = 0, 0, 0, 0
        cv2.imwrite(str(folder / "map.pgm"), img)
    (folder / "map.yaml").write_text(yaml_text)
    return folder / "map.yaml"


def ros_build(tmp: Path, yaml_text: str) -> tuple[list[str], Path]:
    path = rosmap(tmp, yaml_text)
    return [*BUILD, "dataset=rosmap", f"dataset.source.root={path.parent}"], path


def npy(tmp: Path, arr: np.ndarray, *extra: str) -> tuple[list[str], Path]:
    (tmp / "npy").mkdir()
    np.save(tmp / "npy" / "m.npy", arr)
    return [*BUILD, "dataset=npymap", f"dataset.source.root={tmp / 'npy'}", *extra], tmp / "npy" / "m.npy"


def tiny(tmp: Path, damage: Callable[[Path], Path]) -> tuple[list[str], Path]:
    root = make_tiny_dataset(tmp / "ds", n_train=3, n_test=2)
    named = damage(root)
    return ["task=stats", "task.progress=false", "dataset.workers=1", f"++dataset.root={root}"], named


def no_gt_folder(root: Path) -> Path:
    shutil.rmtree(root / "test" / "gt")
    return root / "test" / "gt"


def foreign_manifest(root: Path) -> Path:
    (root / layout.MANIFEST).write_text("id,file\n1,a.png\n")
    return root / layout.MANIFEST


def _he(text, message):
    return lambda tmp: (*houseexpo(tmp, text), "FloorPlanError", message)


def _kth(xml, message):
    return lambda tmp: (*kth(tmp, xml), "FloorPlanError", message)


def _ros(yaml_text, message):
    return lambda tmp: (*ros_build(tmp, yaml_text), "FloorPlanError", message)


def _ros_explore(tmp):
    path = rosmap(tmp, ROS_YAML, image=False)
    args = ["task=explore", "dataset=rosmap", f"dataset.source.root={path.parent}", "task.split=all",
            "task.workers=1", "task.progress=false"]
    message = f"task=explore: no usable map and start: {{file}}: image: file {path.parent / 'map.pgm'} does not exist"
    return args, path, "ValueError", message


SCALE = "<Scale PixelDistance='1' RealDistance='1'/>"
WALL = "<space name='a'><contour><linesegment x1='0' y1='0' x2='1' y2='0' type='Wall'/></contour></space>"

#: id -> build(tmp) = (app args, the file named, exception type, message; ``{file}``: the file's path)
CASES: dict[str, Callable] = {
    "houseexpo-verts-missing": _he('{"id": "p"}', "{file}: verts: missing key"),
    "houseexpo-room-box-malformed": _he(
        f'{{"verts": {SQUARE}, "room_category": {{"Bedroom": [[0, 0, 1]]}}}}',
        "{file}: room_category.Bedroom: expected a list of [x1, y1, x2, y2] boxes, got [[0, 0, 1]]",
    ),
    "houseexpo-split-list-missing": lambda tmp: (
        [*BUILD, "dataset=houseexpo", f"dataset.source.root={tmp}", "dataset.source.split=train"], tmp,
        "FileNotFoundError",
        "HouseExpoSource.split: no map_id_train.txt under {file} (splits/, ., experiments/) (building dataset.source)",
    ),
    "kth-scale-missing": _kth(WALL, "{file}: Scale: missing element (pixels per metre)"),
    "kth-scale-not-a-number": _kth(
        "<Scale PixelDistance='abc' RealDistance='1'/>" + WALL,
        "{file}: Scale.PixelDistance: expected a number, got 'abc'",
    ),
    "kth-segment-attribute-missing": _kth(
        SCALE + "<space name='a'><contour><linesegment x1='0' y1='0' x2='1' type='Wall'/></contour></space>",
        "{file}: space[a].linesegment[0].y2: missing attribute",
    ),
    "ros-image-key-missing": _ros("resolution: 0.05\n", "{file}: image: missing key"),
    "ros-resolution-negative": _ros(
        "image: map.pgm\nresolution: -0.05\n", "{file}: resolution: expected a positive number, got -0.05"
    ),
    "ros-mode-unknown": _ros(ROS_YAML + "mode: fancy\n", "{file}: mode: expected trinary, scale or raw, got 'fancy'"),
    "ros-origin-not-numbers": _ros(
        "image: map.pgm\nresolution: 0.05\norigin: [a, b, 0]\n", "{file}: origin: expected a number, got 'a'"
    ),
    "ros-image-file-missing": _ros_explore,
    "ros-root-missing": lambda tmp: (
        [*BUILD, "dataset=rosmap", f"dataset.source.root={tmp / 'nowhere'}"], tmp / "nowhere",
        "FileNotFoundError", "RosMapSource.root: {file} does not exist (building dataset.source)",
    ),
    "npy-3d-array": lambda tmp: (
        *npy(tmp, np.zeros((4, 4, 4))), "FloorPlanError", "{file}: expected a 2-D occupancy grid, got shape (4, 4, 4)"
    ),
    "npy-strings": lambda tmp: (
        *npy(tmp, np.array([["a", "b"], ["c", "d"]])), "FloorPlanError", "{file}: expected numbers, got dtype <U1"
    ),
    "npy-resolution-zero": lambda tmp: (
        *npy(tmp, np.zeros((8, 8)), "dataset.source.resolution=0"), "ValueError",
        "NpyMapSource.resolution: expected metres per cell > 0, got 0 (building dataset.source)",
    ),
    "png-gt-folder-missing": lambda tmp: (*tiny(tmp, no_gt_folder), "LayoutError", "{file}: folder is missing"),
    "png-manifest-foreign-header": lambda tmp: (
        *tiny(tmp, foreign_manifest), "LayoutError", "{file}: manifest header ['id', 'file'] does not match the expected"
    ),
}


def task_of(args: list[str]) -> str:
    return next(a.split("=", 1)[1] for a in args if a.startswith("task="))


@pytest.mark.slow
@pytest.mark.parametrize("case", list(CASES))
def test_bad_input_through_the_app(case, store, tmp_path, monkeypatch, capsys):
    args, named, kind, message = CASES[case](tmp_path)
    message = message.format(file=named)
    res = app_in_process(args, store, monkeypatch, capsys)
    run_id = job_failed(res, kind, message)
    assert run_status(store.uri, run_id) == "FAILED"
    assert statuses(store.uri, task_of(args)) == ["FAILED"]


@pytest.mark.parametrize(
    ("yaml_text", "message"),
    [
        (ROS_YAML + "occupied_thresh: high\n", "occupied_thresh: expected a number, got 'high'"),
        (ROS_YAML + "free_thresh: [0.1]\n", "free_thresh: expected a number, got [0.1]"),
        (ROS_YAML + "negate: maybe\n", "negate: expected 0 or 1, got 'maybe'"),
        ("image: map.pgm\nresolution: true\n", "resolution: expected a number, got True"),
    ],
    ids=["occupied-thresh", "free-thresh", "negate", "resolution-bool"],
)
def test_ros_yaml_values_that_are_not_numbers(tmp_path, yaml_text, message):
    path = rosmap(tmp_path, yaml_text)
    with pytest.raises(FloorPlanError) as err:
        load_rosmap(path)
    assert str(err.value) == f"{path}: {message}"


def test_ros_yaml_negate_as_map_server_writes_it(tmp_path):
    plain = load_rosmap(rosmap(tmp_path, ROS_YAML + "negate: 0\n")).occupancy
    for i, value in enumerate(("false", "'0'", "1")):
        (tmp_path / "ros" / "map.yaml").write_text(ROS_YAML + f"negate: {value}\n")
        occ = load_rosmap(tmp_path / "ros" / "map.yaml").occupancy
        assert np.array_equal(occ, plain) == (i < 2), value


@pytest.mark.parametrize("boxes", [5, "abc", [[0, 0, 1, 1], [1, 2]], [[1, 2, 3, 4, 5, 6, 7, 8]]])
def test_houseexpo_room_boxes_malformed(boxes):
    with pytest.raises(FloorPlanError, match=r"^f\.json: room_category\.Bed: expected a list of \[x1, y1, x2, y2\]"):
        parse_houseexpo({"verts": SQUARE, "room_category": {"Bed": boxes}}, "f.json")


def test_houseexpo_room_boxes_still_read():
    for boxes, n in (([], 0), ([[0, 0, 1, 1]], 1), ([0, 0, 1, 1], 1), ([[0, 0, 1, 1], [1, 1, 2, 2]], 2)):
        assert len(parse_houseexpo({"verts": SQUARE, "room_category": {"Bed": boxes}}, "f.json").rooms) == n


@pytest.mark.slow
def test_in_process_run_is_what_the_command_prints(store, tmp_path, monkeypatch, capsys):
    """The in-process runner above shows what ``python -m sensemap_bench`` shows (one case, both ways)."""
    args, named, kind, message = CASES["ros-origin-not-numbers"](tmp_path)
    message = message.format(file=named)
    out = run_app(args, store.env, store.root, timeout=APP_TIMEOUT)
    line = failed_with(out, message)
    res = app_in_process(args, store, monkeypatch, capsys)
    run_id = job_failed(res, kind, message)
    assert line.split(" (traceback:")[0] == f"{kind}: {message}"
    assert statuses(store.uri, "build_dataset") == ["FAILED", "FAILED"] and run_status(store.uri, run_id) == "FAILED"
