import json
import tarfile

import cv2
import numpy as np
import pytest

from sensemap_bench.world.floorplan import FloorPlanError
from sensemap_bench.world.houseexpo import load_houseexpo
from sensemap_bench.world.kth import load_kth
from sensemap_bench.world.procedural import generate_houseexpo
from sensemap_bench.world.raster import rasterize
from sensemap_bench.world.rosmap import load_rosmap
from sensemap_bench.world.sources import (
    HouseExpoSource,
    KTHSource,
    NpyMapSource,
    ProceduralSource,
    RosMapSource,
)
from tests.helpers.maps import HOUSEEXPO, KTH

SQUARE = {"verts": [[0, 0], [4, 0], [4, 3], [0, 3]], "id": "sq", "room_category": {"Bedroom": [[0, 0, 4, 3]]},
          "room_num": 1, "bbox": {"min": [0, 0], "max": [4, 3]}}


def _write(tmp_path, name, obj):
    p = tmp_path / name
    p.write_text(json.dumps(obj) if not isinstance(obj, str) else obj)
    return p


def test_houseexpo_fixture_rasterises(tmp_path):
    plan = load_houseexpo(_write(tmp_path, "sq.json", SQUARE))
    w = rasterize(plan, 0.1, 2.0, pad_px=3)
    assert w.grid.dtype == np.uint8 and set(np.unique(w.grid)) == {0, 1}
    assert (w.grid == 0).sum() == pytest.approx(40 * 30, rel=0.1)  # 4 m x 3 m at 0.1 m/px
    assert w.grid[0].all() and w.grid[:, 0].all()  # outside is obstacle
    assert w.start_mask.any() and not (w.start_mask & (w.grid == 1)).any()
    pose = w.sample_start(np.random.default_rng(0))
    assert w.start_mask[pose.cell]


@pytest.mark.parametrize("obj, fault", [
    ({"id": "x"}, "verts: missing key"),
    ({"verts": []}, "verts"),
    ({"verts": [[0, 0], [1, 0], [float("nan"), 1]]}, "NaN"),
    ({"verts": [[0, 0], [1, 1], [1, 0], [0, 1]]}, "crosses itself"),
    ({"verts": [[0, 0], [1, 0], [2, 0]]}, "empty"),
    ("{not json", "not valid JSON"),
])
def test_houseexpo_malformed(tmp_path, obj, fault):
    p = _write(tmp_path, "bad.json", obj)
    with pytest.raises(FloorPlanError, match=fault) as e:
        load_houseexpo(p)
    assert "bad.json" in str(e.value)


def test_houseexpo_folder_split_and_archive(tmp_path):
    d = tmp_path / "he"
    (d / "json").mkdir(parents=True)
    (d / "splits").mkdir()
    for i in ("a", "b", "c"):
        _write(d / "json", f"{i}.json", SQUARE | {"id": i})
    (d / "splits" / "map_id_train.txt").write_text("a\nb\nzzz\n")
    src = HouseExpoSource(str(d), split="train")
    assert len(src) == 2 and src.missing == 1 and [p.id for p in src] == ["a", "b"]
    assert len(HouseExpoSource(str(d), limit=2)) == 2
    arc = tmp_path / "json.tar.gz"
    with tarfile.open(arc, "w:gz") as tf:
        tf.add(d / "json", arcname="HouseExpo/json")
    src = HouseExpoSource(str(d), split="train", archive=str(arc))
    assert [p.id for p in src] == ["a", "b"]


KTH_XML = """<?xml version="1.0" encoding="UTF-8"?>
<floor BuildingName="B" FloorName="F"><Domain name="KTH"/><Scale PixelDistance="100" RealDistance="1"/>
<space name="r1" type="KONTOR"><contour><centroid x="150" y="150"/>
<linesegment x1="0" y1="0" x2="300" y2="0" type="Wall" target=""/>
<linesegment x1="300" y1="0" x2="300" y2="100" type="Wall" target=""/>
<linesegment x1="300" y1="100" x2="300" y2="200" type="Portal" target="r2"/>
<linesegment x1="300" y1="200" x2="300" y2="300" type="Wall" target=""/>
<linesegment x1="300" y1="300" x2="0" y2="300" type="Window" target=""/>
<linesegment x1="0" y1="300" x2="0" y2="0" type="Wall" target=""/></contour></space>
<space name="r2" type="KORRIDOR"><contour><centroid x="450" y="150"/>
<linesegment x1="320" y1="0" x2="600" y2="0" type="Wall" target=""/>
<linesegment x1="600" y1="0" x2="600" y2="300" type="Wall" target=""/>
<linesegment x1="600" y1="300" x2="320" y2="300" type="Wall" target=""/>
<linesegment x1="320" y1="300" x2="320" y2="200" type="Wall" target=""/>
<linesegment x1="320" y1="200" x2="320" y2="100" type="Portal" target="r1"/>
<linesegment x1="320" y1="100" x2="320" y2="0" type="Wall" target=""/></contour></space>
</floor>"""


def test_kth_fixture_portal_bridges_thick_wall(tmp_path):
    p = tmp_path / "f.xml"
    p.write_text(KTH_XML)
    plan = load_kth(p)
    assert plan.width_m == pytest.approx(6.0) and len(plan.rooms) == 2
    w = rasterize(plan, 0.05, 3.0)
    # both rooms are one connected start region: the 0.2 m wall has a 1 m door bridged through it
    n, _ = cv2.connectedComponents(w.start_mask.astype(np.uint8), connectivity=4)
    assert n == 2
    assert w.start_mask[w.to_pixels(np.array([1.5, 1.5])).astype(int)[::-1][0],
                        w.to_pixels(np.array([1.5, 1.5])).astype(int)[0]]
    assert w.start_mask[int(w.to_pixels(np.array([4.5, 1.5]))[1]), int(w.to_pixels(np.array([4.5, 1.5]))[0])]


@pytest.mark.parametrize("xml, fault", [
    (("<floor><Scale PixelDistance='1' RealDistance='1'/><space name='a'><contour>"
      "<linesegment x1='0' y1='0' x2='1' y2='0' type='Portal'/></contour></space></floor>"), "no Wall"),
    ("<floor><space/></floor>", "Scale"),
    (("<floor><Scale PixelDistance='1' RealDistance='1'/><space name='a'><contour>"
      "<linesegment x1='nan' y1='0' x2='1' y2='0' type='Wall'/></contour></space></floor>"), "NaN"),
    ("<floor", "not well-formed"),
])
def test_kth_malformed(tmp_path, xml, fault):
    p = tmp_path / "bad.xml"
    p.write_text(xml)
    with pytest.raises(FloorPlanError, match=fault) as e:
        load_kth(p)
    assert "bad.xml" in str(e.value)


def test_kth_dedup_by_content(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    (tmp_path / "a" / "f.xml").write_text(KTH_XML)
    (tmp_path / "b" / "g.xml").write_text(KTH_XML)
    src = KTHSource(str(tmp_path))
    assert len(src) == 1 and len(src.duplicates) == 1


def _rosmap(tmp_path, negate=0, image="m.pgm"):
    img = np.full((40, 60), 254, np.uint8)  # free
    img[:2], img[-2:], img[:, :2], img[:, -2:] = 0, 0, 0, 0  # occupied walls
    img[10:20, 30:40] = 205  # unknown
    if negate:
        img = 255 - img
    cv2.imwrite(str(tmp_path / "m.pgm"), img)
    (tmp_path / "m.yaml").write_text(f"image: {image}\nresolution: 0.05\norigin: [-1.0, -2.0, 0.0]\n"
                                     f"negate: {negate}\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    return tmp_path / "m.yaml"


@pytest.mark.parametrize("negate", [0, 1])
def test_rosmap_trinary(tmp_path, negate):
    plan = load_rosmap(_rosmap(tmp_path, negate))
    occ = plan.occupancy
    assert occ[0].all() and occ[15, 35] == 1 and occ[5, 5] == 0  # walls and unknown block, free is free
    w = rasterize(plan, 0.05, 1.0, pad_px=2)
    assert w.grid.shape == (44, 64)
    assert len(RosMapSource(str(tmp_path))) == 1


def test_rosmap_missing_image(tmp_path):
    y = _rosmap(tmp_path, image="nope.png")
    with pytest.raises(FloorPlanError, match="image: file .*nope.png does not exist"):
        load_rosmap(y)


def test_procedural_deterministic_and_houseexpo_roundtrip(tmp_path):
    a = generate_houseexpo("hospital", 3, 1)
    b = generate_houseexpo("hospital", 3, 1)
    assert json.dumps(a) == json.dumps(b)
    assert json.dumps(generate_houseexpo("hospital", 4, 1)) != json.dumps(a)
    src = ProceduralSource(6, seed=2)
    paths = src.write_houseexpo(tmp_path / "json")
    assert len(paths) == 6
    back = list(HouseExpoSource(str(tmp_path)))
    for p, q in zip(sorted(src, key=lambda p: p.id), back):
        g1 = rasterize(p, 0.0625, 3.2).grid
        g2 = rasterize(q, 0.0625, 3.2).grid
        assert np.array_equal(g1, g2)
    for plan in src:
        w = rasterize(plan, 0.0625, 3.2)
        # most free space is reachable by the robot: doors are wide enough
        assert w.start_mask.sum() > 0.6 * (w.grid == 0).sum(), plan.id
        assert any(r.is_corridor for r in plan.rooms) or plan.meta["kind"] == "apartment"


@pytest.mark.realdata
def test_real_houseexpo_split_and_files():
    src = HouseExpoSource(str(HOUSEEXPO), split="test", limit=50)
    assert src.missing > 0  # 300 test maps are withheld in this copy
    for plan in src:
        w = rasterize(plan, 0.0625, 3.2)
        assert w.start_mask.any() and len(plan.rooms) >= 1


@pytest.mark.slow
@pytest.mark.realdata
def test_real_kth_all_floors_parse_and_dedup():
    src = KTHSource(str(KTH / "xml"))
    assert len(src) == 162 and len(src.duplicates) == 9
    reach = []
    for plan in list(src)[::8]:
        w = rasterize(plan, 0.0625, 3.2)
        reach.append(w.start_mask.sum() / max(1, (w.grid == 0).sum()))
    assert np.median(reach) > 0.5  # portals bridged: most free space is one connected region


@pytest.mark.parametrize(("make", "pattern"), [
    (lambda root: KTHSource(str(root)), r"\*\.xml"),
    (lambda root: RosMapSource(str(root)), r"\*\.yaml or \*\.yml"),
    (lambda root: NpyMapSource(str(root), resolution=0.05), r"\*\.npy"),
])
def test_a_folder_without_maps_is_an_error_naming_it(tmp_path, make, pattern):
    (tmp_path / "notes.txt").write_text("no maps here")
    with pytest.raises(FileNotFoundError, match=rf"root: {tmp_path} holds no {pattern} file"):
        make(tmp_path)
    with pytest.raises(FileNotFoundError, match=rf"root: {tmp_path / 'nope'} does not exist"):
        make(tmp_path / "nope")
