"""The SenseMapDataset layout on disk: encode/decode, write, read and validate it.

A dataset folder holds::

    train/obs/<name>.png   3-channel one-hot PNG (blue = free, green = unknown, red = obstacle, 255)
    train/gt/<name>.png    1-channel PNG, 255 = obstacle (walls, outside the building), 0 = free
    test/obs/...  test/gt/...
    manifest.csv           one row per sample (see ``SampleRecord``); optional for foreign datasets
    config.yaml            the configuration that built it (optional for foreign datasets)

This is the layout of the published SenseMapDataset, so the real data drops in unchanged. The kernels
(``encode_*``/``decode_*``/``check_*``) are pure array functions; the I/O functions around them raise
``LayoutError`` whose message starts with the offending file and says what was expected.
"""

from __future__ import annotations

import csv
import hashlib
import io
from collections.abc import Iterable
from dataclasses import astuple, dataclass, fields
from pathlib import Path

import cv2
import numpy as np

from sensemap_bench.world.types import GRID_OBSTACLE

SPLITS: tuple[str, ...] = ("train", "test")
OBS_DIR = "obs"
GT_DIR = "gt"
MANIFEST = "manifest.csv"
CONFIG = "config.yaml"
PNG_EXT = ".png"
# zlib level 3: a third faster than 6 on these images for ~2.5x the size (one-hot maps stay small).
PNG_PARAMS = [cv2.IMWRITE_PNG_COMPRESSION, 3]
_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_PNG_IEND = b"\x00\x00\x00\x00IEND\xaeB`\x82"


class LayoutError(ValueError):
    """A file or folder that does not follow the layout; the message names it and the fault."""

    def __init__(self, path: str | Path, fault: str):
        self.path = Path(path)
        self.fault = fault
        super().__init__(f"{path}: {fault}")

    def __reduce__(self):  # rebuilt from (path, fault): a worker process's error reaches the parent intact
        return type(self), (self.path, self.fault)


# --------------------------------------------------------------------------------------------------
# Array kernels (no I/O)
# --------------------------------------------------------------------------------------------------


def encode_obs(obs: np.ndarray) -> np.ndarray:
    """Observation map (float, 0 free / 0.5 unknown / 1 obstacle) -> H×W×3 uint8 one-hot BGR image.

    Values are classified by the nearest of the three levels so that a probability-like map (e.g.
    0.49 or 0.51 after resampling) still encodes; every output pixel is one-hot at 255.
    """
    obs = np.asarray(obs)
    if obs.ndim != 2:
        raise ValueError(f"observation map must be H×W, got shape {obs.shape}")
    free = obs < 0.25
    obstacle = obs > 0.75
    unknown = ~(free | obstacle)
    return (np.stack([free, unknown, obstacle], axis=-1).astype(np.uint8) * 255)


def decode_obs(img: np.ndarray) -> np.ndarray:
    """One-hot BGR image -> float32 observation map (0 free, 0.5 unknown, 1 obstacle)."""
    levels = np.array([0.0, 0.5, 1.0], dtype=np.float32)
    return levels[np.argmax(img, axis=-1)]


def encode_gt(grid: np.ndarray) -> np.ndarray:
    """Ground-truth grid (uint8 0 free / 1 obstacle) -> H×W uint8 image, 255 obstacle / 0 free."""
    grid = np.asarray(grid)
    if grid.ndim != 2:
        raise ValueError(f"ground-truth grid must be H×W, got shape {grid.shape}")
    return np.where(grid == GRID_OBSTACLE, 255, 0).astype(np.uint8)


def decode_gt(img: np.ndarray) -> np.ndarray:
    """255/0 ground-truth image -> uint8 grid 1 obstacle / 0 free."""
    return (img >= 128).astype(np.uint8)


def add_frame(obs_img: np.ndarray, width: int) -> np.ndarray:
    """Overwrite a ``width``-pixel border of a one-hot observation image with obstacle (red).

    The published observations appear to carry such a frame (Table 1's minimum obstacle count,
    5,120 = 4 × 640 × 2); it tells a model where the crop ends. Returns a new image.
    """
    out = np.array(obs_img, copy=True)
    if width <= 0:
        return out
    mask = np.zeros(out.shape[:2], dtype=bool)
    mask[:width, :] = mask[-width:, :] = True
    mask[:, :width] = mask[:, -width:] = True
    out[mask] = (0, 0, 255)
    return out


def check_obs_image(img: np.ndarray, size: tuple[int, int] | None = None) -> str | None:
    """Why ``img`` is not a valid observation image (None when it is)."""
    if img.dtype != np.uint8:
        return f"expected 8-bit pixels, got {img.dtype}"
    if img.ndim != 3 or img.shape[2] != 3:
        channels = 1 if img.ndim == 2 else img.shape[2]
        return f"expected a 3-channel colour image, got {channels} channel(s)"
    if size is not None and img.shape[:2] != tuple(size):
        return f"wrong size {img.shape[1]}×{img.shape[0]}, expected {size[1]}×{size[0]}"
    grey = (img != 0) & (img != 255)
    if grey.any():
        r, c, _ = np.argwhere(grey)[0]
        return (f"grey values: {int(grey.any(axis=-1).sum())} pixels not in {{0, 255}} "
                f"(first at row {r}, col {c}: BGR={tuple(int(v) for v in img[r, c])})")
    hot = (img == 255).sum(axis=-1)
    bad = hot != 1
    if bad.any():
        r, c = np.argwhere(bad)[0]
        two = int((hot > 1).sum())
        zero = int((hot == 0).sum())
        return (f"not one-hot: {two} pixels with two or more channels at 255 and {zero} with none "
                f"(first at row {r}, col {c}: BGR={tuple(int(v) for v in img[r, c])})")
    return None


def check_gt_image(img: np.ndarray, size: tuple[int, int] | None = None) -> str | None:
    """Why ``img`` is not a valid ground-truth image (None when it is)."""
    if img.dtype != np.uint8:
        return f"expected 8-bit pixels, got {img.dtype}"
    if img.ndim != 2:
        return f"expected a 1-channel image, got {img.shape[2]} channels"
    if size is not None and img.shape != tuple(size):
        return f"wrong size {img.shape[1]}×{img.shape[0]}, expected {size[1]}×{size[0]}"
    grey = (img != 0) & (img != 255)
    if grey.any():
        r, c = np.argwhere(grey)[0]
        return (f"grey values: {int(grey.sum())} pixels not in {{0, 255}} "
                f"(first at row {r}, col {c}: value {int(img[r, c])})")
    return None


def png_bytes(img: np.ndarray) -> bytes:
    """PNG encoding with fixed parameters, so the same pixels always give the same bytes."""
    ok, buf = cv2.imencode(PNG_EXT, img, PNG_PARAMS)
    if not ok:
        raise RuntimeError(f"PNG encoding failed for an image of shape {img.shape}")
    return buf.tobytes()


def sha256_bytes(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


# --------------------------------------------------------------------------------------------------
# Files
# --------------------------------------------------------------------------------------------------


def decode_png(path: Path, data: bytes) -> np.ndarray:
    """Decode PNG bytes, refusing truncated or foreign files (OpenCV may decode a cut file partly)."""
    if not data.startswith(_PNG_SIGNATURE):
        raise LayoutError(path, "not a PNG file (bad signature)")
    if not data.endswith(_PNG_IEND):
        raise LayoutError(path, f"truncated PNG ({len(data)} bytes, no IEND chunk at the end)")
    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise LayoutError(path, "corrupt PNG (the decoder rejected it)")
    return img


def _read_bytes(path: Path) -> bytes:
    try:
        return path.read_bytes()
    except FileNotFoundError:
        raise LayoutError(path, "file is missing") from None


def _read_checked(path: str | Path, check, size: tuple[int, int] | None) -> np.ndarray:
    path = Path(path)
    img = decode_png(path, _read_bytes(path))
    fault = check(img, size)
    if fault:
        raise LayoutError(path, fault)
    return img


def read_obs(path: str | Path, size: tuple[int, int] | None = None) -> np.ndarray:
    """A validated observation image (H×W×3 uint8, BGR one-hot)."""
    return _read_checked(path, check_obs_image, size)


def read_gt(path: str | Path, size: tuple[int, int] | None = None) -> np.ndarray:
    """A validated ground-truth image (H×W uint8, 0/255)."""
    return _read_checked(path, check_gt_image, size)


def obs_path(root: Path, split: str, name: str) -> Path:
    return Path(root) / split / OBS_DIR / name


def gt_path(root: Path, split: str, name: str) -> Path:
    return Path(root) / split / GT_DIR / name


def write_pair(root: Path, split: str, name: str, obs_img: np.ndarray, gt_img: np.ndarray) -> tuple[str, str]:
    """Write one obs/gt pair (already encoded images); returns their SHA-256 digests."""
    hashes = []
    for path, img in ((obs_path(root, split, name), obs_img), (gt_path(root, split, name), gt_img)):
        data = png_bytes(img)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)
        hashes.append(sha256_bytes(data))
    return hashes[0], hashes[1]


def list_split(root: Path, split: str) -> list[str]:
    """Sorted sample names of one split, checking that obs/ and gt/ hold the same file names."""
    root = Path(root)
    obs_dir, gt_dir = root / split / OBS_DIR, root / split / GT_DIR
    for d in (obs_dir, gt_dir):
        if not d.is_dir():
            raise LayoutError(d, "folder is missing")
    obs = {p.name for p in obs_dir.iterdir() if p.suffix.lower() == PNG_EXT}
    gt = {p.name for p in gt_dir.iterdir() if p.suffix.lower() == PNG_EXT}
    for name in sorted(obs - gt):
        raise LayoutError(obs_dir / name, f"missing pair: no ground truth {gt_dir / name}")
    for name in sorted(gt - obs):
        raise LayoutError(gt_dir / name, f"missing pair: no observation {obs_dir / name}")
    return sorted(obs)


def scan_layout(root: str | Path) -> dict[str, list[str]]:
    """{split: sorted names} for a dataset folder, with the folder structure and pairing checked."""
    root = Path(root)
    if not root.is_dir():
        raise LayoutError(root, "dataset folder does not exist")
    index = {split: list_split(root, split) for split in SPLITS}
    if not any(index.values()):
        raise LayoutError(root, "dataset has no samples in train/ or test/")
    return index


# --------------------------------------------------------------------------------------------------
# Manifest
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SampleRecord:
    """One manifest row: where a sample came from and the digests of its two files."""

    name: str
    split: str
    source: str
    map_id: str
    start: int
    step: int
    x: float
    y: float
    theta: float
    coverage: float
    obs_sha256: str
    gt_sha256: str

    def to_row(self) -> list[str]:
        row = []
        for f, v in zip(fields(self), astuple(self)):
            # Fixed formatting: the manifest must be byte-identical across rebuilds.
            row.append(f"{v:.6f}" if f.type in ("float", float) else str(v))
        return row


MANIFEST_COLUMNS = [f.name for f in fields(SampleRecord)]


def manifest_text(records: Iterable[SampleRecord]) -> str:
    """CSV text of the records, sorted by (split, name): the same samples always give the same bytes."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(MANIFEST_COLUMNS)
    for rec in sorted(records, key=lambda r: (SPLITS.index(r.split), r.name)):
        writer.writerow(rec.to_row())
    return buf.getvalue()


def write_manifest(path: str | Path, records: Iterable[SampleRecord]) -> None:
    Path(path).write_text(manifest_text(records))


def read_manifest(path: str | Path) -> list[SampleRecord]:
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise LayoutError(path, "manifest is missing") from None
    reader = csv.reader(io.StringIO(text))
    header = next(reader, None)
    if header != MANIFEST_COLUMNS:
        raise LayoutError(path, f"manifest header {header} does not match the expected {MANIFEST_COLUMNS}")
    types = [f.type for f in fields(SampleRecord)]
    records = []
    for lineno, row in enumerate(reader, start=2):
        if len(row) != len(MANIFEST_COLUMNS):
            raise LayoutError(path, f"line {lineno}: {len(row)} fields, expected {len(MANIFEST_COLUMNS)}")
        try:
            values = [
                float(v) if t in ("float", float) else int(v) if t in ("int", int) else v
                for v, t in zip(row, types)
            ]
        except ValueError as exc:
            raise LayoutError(path, f"line {lineno}: {exc}") from None
        rec = SampleRecord(*values)
        if rec.split not in SPLITS:
            raise LayoutError(path, f"line {lineno}: split {rec.split!r} is not one of {SPLITS}")
        records.append(rec)
    return records


def validate_dataset(root: str | Path, check_hashes: bool = True) -> dict[str, list[str]]:
    """Check every file of a dataset folder; returns {split: names}. Raises ``LayoutError`` on a fault.

    Checks pairing, PNG integrity, channels, size (all samples the size of the first), values in
    {0, 255}, one-hot observations, and, when a manifest is present, that it lists exactly the files
    on disk with matching SHA-256 digests and that no map appears in both splits.
    """
    root = Path(root)
    index = scan_layout(root)
    size = None
    digests: dict[tuple[str, str], tuple[str, str]] = {}
    for split, names in index.items():
        for name in names:
            o, g = obs_path(root, split, name), gt_path(root, split, name)
            obs_data, gt_data = _read_bytes(o), _read_bytes(g)
            obs_img = decode_png(o, obs_data)
            size = size or obs_img.shape[:2]
            fault = check_obs_image(obs_img, size)
            if fault:
                raise LayoutError(o, fault)
            fault = check_gt_image(decode_png(g, gt_data), size)
            if fault:
                raise LayoutError(g, fault)
            if check_hashes:
                digests[(split, name)] = (sha256_bytes(obs_data), sha256_bytes(gt_data))
    manifest = root / MANIFEST
    if manifest.is_file():
        records = read_manifest(manifest)
        listed = _match_manifest(root, index, records)
        if check_hashes:
            for key, rec in listed.items():
                if digests[key] != (rec.obs_sha256, rec.gt_sha256):
                    which = obs_path(root, *key) if digests[key][0] != rec.obs_sha256 else gt_path(root, *key)
                    raise LayoutError(which, f"SHA-256 differs from the one in {manifest}")
        leaks = maps_by_split(records)
        both = sorted(leaks["train"] & leaks["test"])
        if both:
            raise LayoutError(manifest, f"map(s) in both train and test: {both[:5]}")
    return index


def _match_manifest(root: Path, index: dict[str, list[str]], records: list[SampleRecord]
                    ) -> dict[tuple[str, str], SampleRecord]:
    """The manifest's rows by (split, name), checked to list exactly the samples on disk, both splits."""
    manifest = root / MANIFEST
    listed = {(r.split, r.name): r for r in records}
    on_disk = {(s, n) for s, ns in index.items() for n in ns}
    for split in SPLITS:
        n_listed, n_disk = sum(k[0] == split for k in listed), len(index.get(split, []))
        if n_listed != n_disk:
            first = next(iter(sorted({k for k in on_disk ^ set(listed) if k[0] == split})), None)
            where = f"; first difference: {obs_path(root, *first)}" if first else ""
            raise LayoutError(manifest, f"{split}: lists {n_listed} samples, {n_disk} on disk{where}")
    for key in sorted(on_disk - set(listed)):
        raise LayoutError(obs_path(root, *key), f"not listed in {manifest}")
    for split, name in sorted(set(listed) - on_disk):
        raise LayoutError(obs_path(root, split, name), f"listed in {manifest} but missing on disk")
    return listed


def load_index(root: str | Path, verify: bool = False) -> dict[str, list[str]]:
    """{split: names} of a dataset a task is about to read, checked cheaply for both splits on every
    load: pairing, the manifest (when present) listing exactly the files on disk (counts and names),
    and the first sample of each split the size of the first training one. ``verify``: every file
    decoded and hashed against the manifest (``validate_dataset``)."""
    root = Path(root)
    if verify:
        return validate_dataset(root, check_hashes=True)
    index = scan_layout(root)
    if (root / MANIFEST).is_file():
        _match_manifest(root, index, read_manifest(root / MANIFEST))
    size = None
    for split in SPLITS:
        if index[split]:
            img = read_obs(obs_path(root, split, index[split][0]), size)
            size = size or img.shape[:2]
    return index


def maps_by_split(records: Iterable[SampleRecord]) -> dict[str, set[str]]:
    out: dict[str, set[str]] = {s: set() for s in SPLITS}
    for r in records:
        out[r.split].add(f"{r.source}/{r.map_id}")
    return out
