"""The image codec of the layout: observation and ground-truth maps to one-hot / binary PNGs and
back. The kernels (``encode_*``/``decode_*``/``check_*``) are pure array functions; the readers and
``write_pair`` around them raise ``LayoutError`` naming the file and what was expected."""

from __future__ import annotations

import hashlib
from pathlib import Path

import cv2
import numpy as np

from sensemap_bench.data.layout.folders import PNG_EXT, LayoutError, gt_path, obs_path
from sensemap_bench.world.types import GRID_OBSTACLE

# zlib level 3: a third faster than 6 on these images for ~2.5x the size (one-hot maps stay small).
PNG_PARAMS = [cv2.IMWRITE_PNG_COMPRESSION, 3]
_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_PNG_IEND = b"\x00\x00\x00\x00IEND\xaeB`\x82"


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
    """Hex SHA-256 of ``data``."""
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


def read_bytes(path: Path) -> bytes:
    """Read a sample file; a missing one raises ``LayoutError`` naming it."""
    try:
        return path.read_bytes()
    except FileNotFoundError:
        raise LayoutError(path, "file is missing") from None


def _read_checked(path: str | Path, check, size: tuple[int, int] | None) -> np.ndarray:
    path = Path(path)
    img = decode_png(path, read_bytes(path))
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


def write_pair(root: Path, split: str, name: str, obs_img: np.ndarray, gt_img: np.ndarray) -> tuple[str, str]:
    """Write one obs/gt pair (already encoded images); returns their SHA-256 digests."""
    hashes = []
    for path, img in ((obs_path(root, split, name), obs_img), (gt_path(root, split, name), gt_img)):
        data = png_bytes(img)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)
        hashes.append(sha256_bytes(data))
    return hashes[0], hashes[1]
