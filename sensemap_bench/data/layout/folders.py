"""The folders of a dataset in the layout: split and file names, where each sample lives, the
pairing of obs/ and gt/, and the error every layout check raises."""

from __future__ import annotations

from pathlib import Path

SPLITS: tuple[str, ...] = ("train", "test")
OBS_DIR = "obs"
GT_DIR = "gt"
MANIFEST = "manifest.csv"
CONFIG = "config.yaml"
PNG_EXT = ".png"


class LayoutError(ValueError):
    """A file or folder that does not follow the layout; the message names it and the fault."""

    def __init__(self, path: str | Path, fault: str):
        self.path = Path(path)
        self.fault = fault
        super().__init__(f"{path}: {fault}")

    def __reduce__(self):  # rebuilt from (path, fault): a worker process's error reaches the parent intact
        return type(self), (self.path, self.fault)


def obs_path(root: Path, split: str, name: str) -> Path:
    """Path of observation ``name`` in ``split`` under the dataset ``root``."""
    return Path(root) / split / OBS_DIR / name


def gt_path(root: Path, split: str, name: str) -> Path:
    """Path of ground-truth map ``name`` in ``split`` under the dataset ``root``."""
    return Path(root) / split / GT_DIR / name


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
