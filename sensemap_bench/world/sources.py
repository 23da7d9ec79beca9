"""Floor-plan sources: iterables of FloorPlan with ``len``, each instantiable from Hydra (``_target_``).

All iterate in a fixed (sorted) order, so the same config yields the same plans in the same order.
File sources also list ``entries()``: (file, loader) pairs, so a caller can load each map on its own
and report a bad file without losing the others (``task=explore task.split=all``).
"""

from __future__ import annotations

import hashlib
import logging
import tarfile
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

from sensemap_bench.world.floorplan import FloorPlan, FloorPlanError
from sensemap_bench.world.houseexpo import load_houseexpo_bytes
from sensemap_bench.world.kth import parse_kth
from sensemap_bench.world.npymap import load_npy_map
from sensemap_bench.world.outside import check_modes
from sensemap_bench.world.procedural import KINDS, generate, generate_houseexpo
from sensemap_bench.world.rosmap import load_rosmap

log = logging.getLogger(__name__)


class ProceduralSource:
    """``n_plans`` generated floors cycling through ``kinds``; plan ``i`` depends only on (seed, kind, i)."""

    def __init__(self, n_plans: int, seed: int, kinds: Sequence[str] = KINDS):
        bad = [k for k in kinds if k not in KINDS]
        if bad or not kinds:
            raise ValueError(f"ProceduralSource.kinds: expected a non-empty subset of {KINDS}, got {list(kinds)}")
        if n_plans < 0:
            raise ValueError(f"ProceduralSource.n_plans: expected >= 0, got {n_plans}")
        self.n_plans, self.seed, self.kinds = int(n_plans), int(seed), tuple(kinds)

    def __len__(self) -> int:
        return self.n_plans

    def _kind(self, i: int) -> str:
        return self.kinds[i % len(self.kinds)]

    def __iter__(self) -> Iterator[FloorPlan]:
        for i in range(self.n_plans):
            yield generate(self._kind(i), self.seed, i)

    def houseexpo_records(self) -> Iterator[dict]:
        """The source's procedural plans as HouseExpo JSON records, in index order."""
        for i in range(self.n_plans):
            yield generate_houseexpo(self._kind(i), self.seed, i)

    def write_houseexpo(self, out_dir: str | Path) -> list[Path]:
        """Write every plan as ``<out_dir>/<id>.json`` in HouseExpo's format (readable by HouseExpoSource)."""
        import json

        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        paths = []
        for rec in self.houseexpo_records():
            p = out / f"{rec['id']}.json"
            p.write_text(json.dumps(rec, separators=(",", ":")) + "\n")
            paths.append(p)
        return paths


def _read_ids(path: Path) -> list[str]:
    ids = [ln.strip().removesuffix(".json") for ln in path.read_text().splitlines()]
    return [i for i in ids if i]


class HouseExpoSource:
    """HouseExpo plans from a folder of ``<id>.json`` (``root`` or ``root/json``) or from the upstream
    ``json.tar.gz`` (``archive``). ``split`` ("train"/"test") uses the official id lists
    (``map_id_<split>.txt`` in ``root/splits``, ``root`` or ``root/experiments``); ids without a file
    are skipped and counted in ``missing``."""

    def __init__(self, root: str, split: str | None = None, limit: int | None = None, archive: str | None = None,
                 check_crossing: bool = True):
        self.root = Path(root)
        self.split = split
        self.archive = Path(archive) if archive else None
        self.check_crossing = check_crossing
        if split not in (None, "train", "test"):
            raise ValueError(f"HouseExpoSource.split: expected 'train', 'test' or None, got {split!r}")
        if self.archive is not None:
            if not self.archive.is_file():
                raise FileNotFoundError(f"HouseExpoSource.archive: {self.archive} does not exist")
            with tarfile.open(self.archive, "r:*") as tf:
                self._members = {Path(m.name).stem: m.name for m in tf.getmembers()
                                 if m.isfile() and m.name.endswith(".json")}
            available = set(self._members)
        else:
            self.json_dir = self.root / "json" if (self.root / "json").is_dir() else self.root
            if not self.json_dir.is_dir():
                raise FileNotFoundError(f"HouseExpoSource.root: {self.root} has no json/ folder")
            available = {p.stem for p in self.json_dir.glob("*.json")}
        if split is not None:
            lst = self._split_file(split)
            wanted = _read_ids(lst)
            ids = [i for i in wanted if i in available]
            self.missing = len(wanted) - len(ids)
            if self.missing:
                log.info("HouseExpo %s split: %d of %d ids have no file here, skipped", split, self.missing, len(wanted))
            ids = sorted(ids)
        else:
            ids = sorted(available)
            self.missing = 0
        if limit is not None:
            ids = ids[: int(limit)]
        self.ids = ids

    def _split_file(self, split: str) -> Path:
        name = f"map_id_{split}.txt"
        for base in (self.root / "splits", self.root, self.root / "experiments", self.root.parent / "splits"):
            if (base / name).is_file():
                return base / name
        raise FileNotFoundError(f"HouseExpoSource.split: no {name} under {self.root} (splits/, ., experiments/)")

    def __len__(self) -> int:
        return len(self.ids)

    def entries(self) -> list[tuple[str, Callable[[], FloorPlan]]]:
        """(name, loader) per plan, from the archive or the JSON folder; plans are loaded only when called."""
        if self.archive is not None:
            return [(f"{self.archive}:{self._members[i]}", lambda i=i: self._load_member(i)) for i in self.ids]
        return [(str(self.json_dir / f"{i}.json"),
                 lambda p=self.json_dir / f"{i}.json": load_houseexpo_bytes(p.read_bytes(), str(p), self.check_crossing))
                for i in self.ids]

    def _load_member(self, i: str) -> FloorPlan:
        with tarfile.open(self.archive, "r:*") as tf:
            raw = tf.extractfile(self._members[i]).read()  # type: ignore[union-attr]
        return load_houseexpo_bytes(raw, f"{self.archive}:{self._members[i]}", self.check_crossing)

    def __iter__(self) -> Iterator[FloorPlan]:
        if self.archive is not None:
            with tarfile.open(self.archive, "r:*") as tf:
                for i in self.ids:
                    member = self._members[i]
                    raw = tf.extractfile(member).read()  # type: ignore[union-attr]
                    yield load_houseexpo_bytes(raw, f"{self.archive}:{member}", self.check_crossing)
        else:
            for i in self.ids:
                p = self.json_dir / f"{i}.json"
                yield load_houseexpo_bytes(p.read_bytes(), str(p), self.check_crossing)


def files_under(root: Path, patterns: Sequence[str], source: str, exclude: str | None = None) -> list[Path]:
    """The files matching ``patterns`` under the folder ``root`` (recursively, sorted), or ``[root]`` when
    it is a file; a missing root or a folder without one such file is an error naming both, before
    any build or episode starts (an empty folder is a wrong path, not an empty study)."""
    if root.is_file():
        return [root]
    if not root.is_dir():
        raise FileNotFoundError(f"{source}.root: {root} does not exist")
    files = sorted({p for pattern in patterns for p in root.rglob(pattern)
                    if exclude is None or not p.name.endswith(exclude)})
    if not files:
        raise FileNotFoundError(f"{source}.root: {root} holds no {' or '.join(patterns)} file")
    return files


class KTHSource:
    """KTH campus XML floors under ``root`` (recursively), deduplicated by sha256 of the file bytes
    (the dataset files some floors twice under two building folders); sorted by path."""

    def __init__(self, root: str, limit: int | None = None):
        self.root = Path(root)
        files = files_under(self.root, ("*.xml",), "KTHSource")
        seen: dict[str, Path] = {}
        self.duplicates: list[tuple[Path, Path]] = []
        for f in files:
            h = hashlib.sha256(f.read_bytes()).hexdigest()
            if h in seen:
                self.duplicates.append((f, seen[h]))
            else:
                seen[h] = f
        self.files = sorted(seen.values())
        self.sha256 = {v: k for k, v in seen.items()}
        if limit is not None:
            self.files = self.files[: int(limit)]

    def __len__(self) -> int:
        return len(self.files)

    def _load(self, f: Path) -> FloorPlan:
        plan = parse_kth(f.read_bytes(), str(f))
        plan.meta["sha256"] = self.sha256[f]
        return plan

    def entries(self) -> list[tuple[str, Callable[[], FloorPlan]]]:
        """(name, loader) per KTH file; plans are loaded only when called."""
        return [(str(f), lambda f=f: self._load(f)) for f in self.files]

    def __iter__(self) -> Iterator[FloorPlan]:
        for f in self.files:
            yield self._load(f)


class RosMapSource:
    """ROS map_server maps: every ``*.yaml`` under ``root`` (or ``root`` itself if it is a YAML file),
    each at its own resolution (``rasterize`` rescales it to the world's). ``outside``/``mask``: see
    ``world.outside`` (defaults: outside as the map says, a ``<stem>.mask.png`` beside the image used)."""

    def __init__(self, root: str, outside: str = "none", mask: str = "auto"):
        check_modes("RosMapSource", outside, mask)
        self.outside, self.mask = outside, mask
        self.root = Path(root)
        self.files = files_under(self.root, ("*.yaml", "*.yml"), "RosMapSource")

    def __len__(self) -> int:
        return len(self.files)

    def entries(self) -> list[tuple[str, Callable[[], FloorPlan]]]:
        """(name, loader) per ROS map YAML; maps are loaded only when called."""
        return [(str(f), lambda f=f: load_rosmap(f, self.outside, self.mask)) for f in self.files]

    def __iter__(self) -> Iterator[FloorPlan]:
        for f in self.files:
            yield load_rosmap(f, self.outside, self.mask)


class NpyMapSource:
    """Numpy occupancy grids: every ``*.npy`` under ``root`` (masks ``*.mask.npy`` excepted), all at
    ``resolution`` m/cell; ``free_values`` / ``free_below`` say which values are free
    (``world.npymap``); ``outside``/``mask`` as for ROS maps."""

    def __init__(self, root: str, resolution: float, free_values: Sequence[float] = (0,),
                 free_below: float | None = None, outside: str = "none", mask: str = "auto"):
        check_modes("NpyMapSource", outside, mask)
        if not resolution or float(resolution) <= 0:
            raise ValueError(f"NpyMapSource.resolution: expected metres per cell > 0, got {resolution}")
        self.root = Path(root)
        self.resolution, self.free_values, self.free_below = float(resolution), tuple(free_values), free_below
        self.outside, self.mask = outside, mask
        self.files = files_under(self.root, ("*.npy",), "NpyMapSource", exclude=".mask.npy")

    def __len__(self) -> int:
        return len(self.files)

    def _load(self, f: Path) -> FloorPlan:
        return load_npy_map(f, self.resolution, self.free_values, self.free_below, self.outside, self.mask)

    def entries(self) -> list[tuple[str, Callable[[], FloorPlan]]]:
        """(name, loader) per ``.npy`` file; maps are loaded only when called."""
        return [(str(f), lambda f=f: self._load(f)) for f in self.files]

    def __iter__(self) -> Iterator[FloorPlan]:
        for f in self.files:
            yield self._load(f)


__all__ = ["FloorPlanError", "HouseExpoSource", "KTHSource", "NpyMapSource", "ProceduralSource", "RosMapSource"]
