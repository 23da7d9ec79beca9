"""Shared helpers of the training tests: a tiny dataset in the layout and the small-model overrides.

Imported by name (pytest puts this folder on sys.path).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from sensemap_bench.data import layout

REPO = Path(__file__).resolve().parents[2]

#: Small versions of each model (same architectures, fewer channels) so CPU tests take seconds.
SMALL_MODELS: dict[str, list[str]] = {
    "unet": ["model.base=8", "model.depth=2", "model.encoder_convs=1", "model.decoder_convs=1"],
    "sensemapnet": [
        "model.base=4",
        "model.embed_dim=24",
        "model.depth=4",
        "model.num_heads=2",
        "model.mlp_dim=48",
        "model.img_size=32",
    ],
    "sensemapnet_large": [
        "model.base=4",
        "model.embed_dim=24",
        "model.depth=4",
        "model.num_heads=2",
        "model.mlp_dim=48",
        "model.img_size=32",
    ],
    "lama_fourier": ["model.ngf=8", "model.n_blocks=1", "model.max_features=64"],
}
LAMA_SMALL = ["lama.discriminator.ndf=8", "lama.discriminator.n_layers=2"]


def room_sample(size: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(ground-truth grid uint8, observation float32) of a random walled room seen from its centre.

    Outside a random rectangle is obstacle; one interior wall with a door; the robot sees a disk of
    random radius around the centre (the rest is unknown, 0.5).
    """
    gt = np.ones((size, size), np.uint8)
    m = size // 8
    r0, c0 = rng.integers(1, m + 1, 2)
    r1, c1 = size - rng.integers(1, m + 1, 2)
    gt[r0:r1, c0:c1] = 0
    wall = int(rng.integers(r0 + 3, r1 - 3))
    gt[wall, c0:c1] = 1
    door = int(rng.integers(c0 + 1, max(c0 + 2, c1 - 4)))
    gt[wall, door : door + 3] = 0
    yy, xx = np.mgrid[:size, :size]
    radius = rng.uniform(0.2, 0.4) * size
    seen = (yy - size / 2) ** 2 + (xx - size / 2) ** 2 <= radius**2
    obs = np.where(seen, gt.astype(np.float32), np.float32(0.5))
    return gt, obs.astype(np.float32)


def make_tiny_dataset(root: Path, n_train: int = 16, n_test: int = 6, size: int = 32, seed: int = 0) -> Path:
    """A dataset folder in the SenseMapDataset layout with its manifest (each sample its own map)."""
    rng = np.random.default_rng(seed)
    records = []
    for split, n in (("train", n_train), ("test", n_test)):
        for i in range(n):
            gt, obs = room_sample(size, rng)
            name = f"{split}{i:04d}.png"
            h_obs, h_gt = layout.write_pair(root, split, name, layout.encode_obs(obs), layout.encode_gt(gt))
            records.append(
                layout.SampleRecord(
                    name,
                    split,
                    "tiny",
                    f"room{split}{i}",
                    0,
                    0,
                    size / 2,
                    size / 2,
                    0.0,
                    float((obs != 0.5).mean()),
                    h_obs,
                    h_gt,
                )
            )
    layout.write_manifest(root / layout.MANIFEST, records)
    return root


def base_overrides(
    root: Path, dataset: Path, epochs: int = 2, experiment: str = "sensemap-bench"
) -> list[str]:
    """Hydra overrides for a quick CPU training into a temporary project root."""
    return [
        f"tracking.uri=sqlite:///{root}/mlflow.db",
        f"tracking.experiment={experiment}",
        f"++dataset.root={dataset}",
        "++pretrained=false",
        f"trainer.max_epochs={epochs}",
        "datamodule.batch_size=4",
        "evaluation.test.latency_reps=2",
        "callbacks.tracking.grid_samples=2",
    ]


def app_env(root: Path) -> dict[str, str]:
    env = dict(os.environ)
    env.update(
        SENSEMAP_ROOT=str(root),
        MLFLOW_DISABLE_TELEMETRY="true",
        PYTHONPATH=str(REPO) + os.pathsep + env.get("PYTHONPATH", ""),
        TORCH_HOME=str(root / "torch_home"),
        OMP_NUM_THREADS="1",  # tiny models: threads only contend on 2 shared cores
    )
    env.pop("MLFLOW_TRACKING_URI", None)
    return env


def run_app(root: Path, args: list[str], timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "sensemap_bench", *args],
        check=False,
        cwd=REPO,
        env=app_env(root),
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def small_conf(dest: Path) -> Path:
    """A copy of ``conf/`` whose model configs are the small variants (same classes, fewer channels).

    Passed as ``-cp`` (the primary config path), so ``model=unet,sensemapnet`` keeps its choice names
    and every other group is the real one.
    """
    import shutil

    import yaml
    from omegaconf import OmegaConf

    shutil.copytree(REPO / "conf", dest)
    for name, overrides in SMALL_MODELS.items():
        path = dest / "model" / f"{name}.yaml"
        cfg = OmegaConf.load(path)
        for item in overrides:
            key, value = item.split("=", 1)
            OmegaConf.update(cfg, key.removeprefix("model."), yaml.safe_load(value))
        OmegaConf.save(cfg, path)
    return dest
