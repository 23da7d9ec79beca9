"""Reading a dataset in the layout for training: a torch ``Dataset`` and a Lightning ``DataModule``.

Each item is ``(obs, gt)``: ``obs`` float32 3×H×W with channels (free, unknown, obstacle) in {0, 1}
(the PNG's BGR planes divided by 255, i.e. the models' input order), ``gt`` float32 1×H×W in {0, 1}
(1 = obstacle). Every file is validated as it is loaded, so a bad file fails with its name.

Resize (``resize=S``, for CPU-scale experiments on a 640 dataset): observations use nearest
neighbour, which keeps every pixel one-hot (averaging would invent mixed classes); ground truth uses
area averaging of the obstacle indicator followed by ``>= gt_threshold`` (default 0.5: a target pixel
is obstacle when at least half of the source pixels it covers are), which avoids the aliasing of
nearest sampling on the label. Walls thinner than ``gt_threshold`` of a target pixel disappear from
the label; lower the threshold to keep them.
"""

from __future__ import annotations

import logging
import random
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset

from sensemap_bench.data import layout

log = logging.getLogger(__name__)

try:  # Lightning is a dependency; the bare Dataset works without it.
    from lightning.pytorch import LightningDataModule
except ImportError:  # pragma: no cover
    LightningDataModule = object  # type: ignore[misc,assignment]


def resize_obs(img: np.ndarray, size: int) -> np.ndarray:
    """Nearest-neighbour resize of a one-hot observation image (stays one-hot)."""
    return cv2.resize(img, (size, size), interpolation=cv2.INTER_NEAREST)


def resize_gt(img: np.ndarray, size: int, threshold: float = 0.5) -> np.ndarray:
    """Area-average the obstacle indicator of a 0/255 label and threshold it back to 0/255."""
    frac = cv2.resize((img >= 128).astype(np.float32), (size, size), interpolation=cv2.INTER_AREA)
    return np.where(frac >= threshold - 1e-6, 255, 0).astype(np.uint8)


def to_tensors(obs_img: np.ndarray, gt_img: np.ndarray) -> tuple[torch.Tensor, torch.Tensor]:
    """One-hot BGR image and 0/255 label -> (3×H×W, 1×H×W) float32 tensors in {0, 1}."""
    obs = torch.from_numpy(np.ascontiguousarray(obs_img.transpose(2, 0, 1))).float().div_(255.0)
    gt = torch.from_numpy(np.ascontiguousarray(gt_img[None])).float().div_(255.0)
    return obs, gt


class SenseMapDataset(Dataset):
    """One split of a dataset folder. ``names`` restricts it to a subset (e.g. a validation carve-out)."""

    def __init__(
        self,
        root: str | Path,
        split: str,
        names: Sequence[str] | None = None,
        resize: int | None = None,
        gt_threshold: float = 0.5,
        size: tuple[int, int] | None = None,
        cache: bool = False,
    ):
        if split not in layout.SPLITS:
            raise ValueError(f"split must be one of {layout.SPLITS}, got {split!r}")
        self.root = Path(root)
        self.split = split
        self.names = list(names) if names is not None else layout.list_split(self.root, split)
        self.resize = int(resize) if resize else None
        self.gt_threshold = float(gt_threshold)
        self.size = size
        # decoded samples by index (``cache``: each PNG pair is read once; per loader worker process)
        self._cache: dict[int, tuple[torch.Tensor, torch.Tensor]] | None = {} if cache else None

    def __len__(self) -> int:
        return len(self.names)

    def __getitem__(self, i: int) -> tuple[torch.Tensor, torch.Tensor]:
        if self._cache is not None:
            if i not in self._cache:
                self._cache[i] = self._load(i)
            obs, gt = self._cache[i]
            return obs.clone(), gt.clone()  # a consumer may write into its batch
        return self._load(i)

    def _load(self, i: int) -> tuple[torch.Tensor, torch.Tensor]:
        name = self.names[i]
        obs_img = layout.read_obs(layout.obs_path(self.root, self.split, name), self.size)
        gt_img = layout.read_gt(layout.gt_path(self.root, self.split, name), obs_img.shape[:2])
        if self.resize and obs_img.shape[0] != self.resize:
            obs_img = resize_obs(obs_img, self.resize)
            gt_img = resize_gt(gt_img, self.resize, self.gt_threshold)
        return to_tensors(obs_img, gt_img)


def seed_worker(worker_id: int) -> None:
    """Seed numpy and ``random`` in a DataLoader worker from the seed torch gave it (deterministic)."""
    seed = torch.initial_seed() % 2**32
    np.random.seed(seed)
    random.seed(seed)


def map_key_of(root: Path, split: str, names: Sequence[str]) -> dict[str, str]:
    """Map identity per sample name: from the manifest when there is one, else the name itself
    (a foreign dataset without a manifest can only be carved by sample)."""
    manifest = root / layout.MANIFEST
    if manifest.is_file():
        keys = {r.name: f"{r.source}/{r.map_id}" for r in layout.read_manifest(manifest) if r.split == split}
        missing = [n for n in names if n not in keys]
        if missing:
            raise layout.LayoutError(layout.obs_path(root, split, missing[0]), f"not listed in {manifest}")
        return {n: keys[n] for n in names}
    return {n: n for n in names}


def carve_validation(
    names: Sequence[str], map_of: dict[str, str], val_fraction: float, seed: int
) -> tuple[list[str], list[str]]:
    """Split training names into (train, val) by map: a seeded choice of ``val_fraction`` of the maps."""
    if not 0.0 <= val_fraction < 1.0:
        raise ValueError(f"val_fraction must be in [0, 1), got {val_fraction}")
    maps = sorted({map_of[n] for n in names})
    n_val = round(val_fraction * len(maps))
    if val_fraction > 0 and n_val == 0 and len(maps) > 1:
        n_val = 1
    rng = np.random.default_rng(seed)
    val_maps = set(rng.permutation(maps)[:n_val].tolist()) if n_val else set()
    train = [n for n in names if map_of[n] not in val_maps]
    val = [n for n in names if map_of[n] in val_maps]
    return train, val


class SenseMapDataModule(LightningDataModule):
    """Train / val / test loaders over a dataset folder in the layout.

    The validation set is carved from ``train/`` by map (no map in both), the test set is ``test/``.
    Shuffling uses a generator seeded with ``seed`` (the same order every run, a new one each epoch),
    and workers are seeded from it.
    """

    def __init__(
        self,
        root: str | Path,
        batch_size: int = 8,
        num_workers: int = 0,
        resize: int | None = None,
        seed: int = 0,
        val_fraction: float = 0.1,
        gt_threshold: float = 0.5,
        validate: bool = False,
        pin_memory: bool = False,
        drop_last: bool = False,
        cache: bool = False,
    ):
        super().__init__()
        self.cache = bool(cache)
        self.root = Path(root)
        self.batch_size = int(batch_size)
        self.num_workers = int(num_workers)
        self.resize = int(resize) if resize else None
        self.seed = int(seed)
        self.val_fraction = float(val_fraction)
        self.gt_threshold = float(gt_threshold)
        self.validate = bool(validate)
        self.pin_memory = bool(pin_memory)
        self.drop_last = bool(drop_last)
        self.train_set: SenseMapDataset | None = None
        self.val_set: SenseMapDataset | None = None
        self.test_set: SenseMapDataset | None = None

    def setup(self, stage: str | None = None) -> None:
        """Open the splits once (val carved out of train by map, seeded); later calls are no-ops."""
        if self.train_set is not None:
            return
        index = layout.load_index(self.root, verify=self.validate)
        size = self._sample_size(index)
        train_names = index["train"]
        train, val = carve_validation(
            train_names, map_key_of(self.root, "train", train_names), self.val_fraction, self.seed
        )
        kw = {"resize": self.resize, "gt_threshold": self.gt_threshold, "size": size}
        self.train_set = SenseMapDataset(self.root, "train", train, cache=self.cache, **kw)
        self.val_set = SenseMapDataset(self.root, "train", val, cache=self.cache, **kw)
        self.test_set = SenseMapDataset(self.root, "test", index["test"], **kw)
        log.info("dataset %s: train %d, val %d, test %d samples (size %s, resize %s)",
                 self.root, len(train), len(val), len(index["test"]), size, self.resize)

    def _sample_size(self, index: dict[str, list[str]]) -> tuple[int, int]:
        """Every file must have the size of the first one (checked on load)."""
        split = "train" if index["train"] else "test"
        first = layout.obs_path(self.root, split, index[split][0])
        return layout.read_obs(first).shape[:2]

    @property
    def image_size(self) -> int:
        """Side of the tensors the loaders yield (after resize)."""
        self.setup()
        assert self.train_set is not None and self.train_set.size is not None
        return self.resize or int(self.train_set.size[0])

    def _loader(self, dataset: SenseMapDataset, shuffle: bool, salt: int) -> DataLoader:
        generator = torch.Generator().manual_seed(self.seed * 1000 + salt)
        return DataLoader(
            dataset,
            batch_size=self.batch_size,
            shuffle=shuffle,
            num_workers=self.num_workers,
            worker_init_fn=seed_worker,
            generator=generator,
            pin_memory=self.pin_memory,
            drop_last=self.drop_last and shuffle,
            persistent_workers=self.num_workers > 0,
        )

    def train_dataloader(self) -> DataLoader:
        """Shuffled, seeded loader over the train split."""
        self.setup()
        return self._loader(self.train_set, shuffle=True, salt=1)

    def val_dataloader(self) -> DataLoader:
        """Unshuffled loader over the val split."""
        self.setup()
        return self._loader(self.val_set, shuffle=False, salt=2)

    def test_dataloader(self) -> DataLoader:
        """Unshuffled loader over the test split."""
        self.setup()
        return self._loader(self.test_set, shuffle=False, salt=3)


#: Where a config written before the ``datamodule`` node (issue 16) kept each of its settings: the
#: stored config of an older training run, which ``task=evaluate`` reads the test split with.
LEGACY_KEYS = {"batch_size": "trainer.batch_size", "num_workers": "trainer.num_workers",
               "drop_last": "trainer.drop_last", "cache": "trainer.cache_decoded",
               "resize": "dataset.loader.resize", "val_fraction": "dataset.loader.val_fraction",
               "gt_threshold": "dataset.loader.gt_threshold", "validate": "dataset.loader.verify"}


def datamodule_node(cfg):
    """``cfg.datamodule`` (``conf/datamodule``), or for an older run's stored config the same
    settings read from where that config kept them (``LEGACY_KEYS``)."""
    from omegaconf import OmegaConf

    node = cfg.get("datamodule")
    if node is not None:
        return node
    out = {"_target_": f"{__name__}.SenseMapDataModule", "seed": int(cfg.seed), "drop_last": True}
    for key, old in LEGACY_KEYS.items():
        value = OmegaConf.select(cfg, old, default=None)
        if value is not None:
            out[key] = value
    return OmegaConf.create(out)
