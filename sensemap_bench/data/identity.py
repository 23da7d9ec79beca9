"""Which dataset a configuration builds: a hash of exactly the settings that change its bytes.

Worker counts, progress bars and loader settings (batch size, resize for training) do not change what
is written, so they are left out: building with 1 or 2 workers finds the same folder.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

log = logging.getLogger(__name__)

# Keys of the ``dataset`` node that never change the files written (``parts``: the named source nodes
# a list ``source`` is made of, conf/dataset/kth_houseexpo.yaml).
NON_CONTENT_KEYS = frozenset({"name", "workers", "loader", "progress", "root", "fallback", "parts"})
# The parts of the ``world`` node the builder uses (its source nodes and crop default are elsewhere).
WORLD_KEYS = ("meters_per_pixel", "pad_px", "robot", "lidar")
# Path prefixes replaced by their config names, so the id does not depend on where the checkout is.
PATH_KEYS = ("shared_data", "datasets", "data", "root")
HASH_LEN = 12


def _plain(node: Any) -> Any:
    if OmegaConf.is_config(node):
        return OmegaConf.to_container(node, resolve=True)
    return node


def _portable(node: Any, prefixes: list[tuple[str, str]]) -> Any:
    if isinstance(node, dict):
        return {k: _portable(v, prefixes) for k, v in node.items()}
    if isinstance(node, list):
        return [_portable(v, prefixes) for v in node]
    if isinstance(node, str) and os.path.isabs(node):
        norm = os.path.normpath(node)
        for prefix, name in prefixes:
            if norm == prefix or norm.startswith(prefix.rstrip("/") + "/"):
                return "${paths." + name + "}" + norm[len(prefix.rstrip("/")):]
    return node


def missing_inputs(source: Any) -> list[str]:
    """The ``root``/``archive`` paths of a source node (or list of nodes) that do not exist."""
    nodes = source if isinstance(source, list) else [source]
    out = []
    for node in nodes:
        if isinstance(node, dict):
            for key in ("root", "archive"):
                if node.get(key) and not Path(str(node[key])).exists():
                    out.append(str(node[key]))
    return out


def resolve_fallback(cfg: DictConfig) -> DictConfig:
    """``cfg`` with ``dataset`` switched to ``dataset.fallback`` (its name and source) when an input
    folder of the configured source is missing, e.g. the paper's real plans on a fresh clone.

    The identity then names what is really built, so a fallback dataset never masquerades as the
    real one."""
    fallback = cfg.dataset.get("fallback")
    if not fallback:
        return cfg
    missing = missing_inputs(_plain(cfg.dataset.source))
    out = cfg.copy()
    OmegaConf.set_struct(out, False)
    if missing:
        log.warning("dataset %s: %s missing; building the fallback %s instead",
                    cfg.dataset.name, ", ".join(missing), fallback.get("name"))
        out.dataset.name = fallback.name
        out.dataset.source = fallback.source
    out.dataset.fallback = None
    return out


#: Run tags naming the data a run really used (``dataset`` stays the requested config choice).
TAG_DATASET_ID = "dataset_id"
TAG_DATASET_NAME = "dataset_name"
TAG_DATASET_FALLBACK = "dataset_fallback"


def dataset_tags(cfg: DictConfig) -> dict[str, str]:
    """``dataset_id`` (the folder ``<name>-<hash>``, or an existing ``dataset.root``'s folder name),
    ``dataset_name`` (the resolved name: the fallback's when a real source is missing) and
    ``dataset_fallback`` ("true" when the fallback replaced the configured source)."""
    if cfg.dataset.get("root"):
        return {TAG_DATASET_ID: Path(str(cfg.dataset.root)).name, TAG_DATASET_NAME: str(cfg.dataset.name),
                TAG_DATASET_FALLBACK: "false"}
    resolved = resolve_fallback(cfg)
    name = str(resolved.dataset.name)
    return {TAG_DATASET_ID: dataset_id(resolved), TAG_DATASET_NAME: name,
            TAG_DATASET_FALLBACK: str(name != str(cfg.dataset.name)).lower()}


def build_spec(cfg: DictConfig | Mapping[str, Any]) -> dict[str, Any]:
    """The content-defining part of a config: the dataset build settings and the world they ran in
    (crop size resolved, machine-specific path prefixes replaced by ``${paths.<name>}``)."""
    dataset = dict(_plain(cfg["dataset"]))
    for key in NON_CONTENT_KEYS:
        dataset.pop(key, None)
    world = _plain(cfg.get("world")) or {}
    dataset["crop_size"] = crop_size_of(dataset, world)
    if isinstance(dataset.get("episode"), dict):
        dataset["episode"] = episode_spec(dataset["episode"])
    paths = _plain(cfg.get("paths")) or {}
    prefixes = sorted(((os.path.normpath(str(paths[k])), k) for k in PATH_KEYS if paths.get(k)),
                      key=lambda p: -len(p[0]))
    spec = {"dataset": dataset, "world": {k: world[k] for k in WORLD_KEYS if k in world}}
    return _portable(spec, prefixes)


def episode_spec(episode: Mapping[str, Any]) -> dict[str, Any]:
    """``dataset.episode`` without the fields at ``EpisodeSettings``' defaults: they write the same
    bytes spelled out or not, so the id does not change when the episode group spells them out."""
    from dataclasses import MISSING, fields

    from sensemap_bench.explore.episode import EpisodeSettings

    defaults = {f.name: f.default for f in fields(EpisodeSettings) if f.default is not MISSING}
    return {k: v for k, v in episode.items() if k not in defaults or v != defaults[k]}


def crop_size_of(dataset: Mapping[str, Any], world: Mapping[str, Any]) -> int:
    """``dataset.crop_size``, or by default 2L = ``2 * world.crop_half_px`` (paper Eq. 2)."""
    size = dataset.get("crop_size")
    if size is None:
        half = world.get("crop_half_px")
        if half is None:
            raise ValueError("dataset.crop_size is null and world.crop_half_px is not set: give a crop size")
        size = 2 * int(half)
    return int(size)


def input_px_of(cfg: DictConfig | Mapping[str, Any]) -> int:
    """Side of the crops a model trained on ``cfg``'s dataset sees: the DataModule's ``resize``, else
    the stored crop side (an existing ``dataset.root``: its first sample; else ``crop_size_of``). The
    explorer's predictor must have been trained at this size."""
    dataset = _plain(cfg["dataset"])
    resize = (_plain(cfg.get("datamodule")) or {}).get("resize")
    if resize:
        return int(resize)
    if dataset.get("root"):
        from sensemap_bench.data import layout

        root = Path(str(dataset["root"]))
        index = layout.scan_layout(root)
        split = "train" if index["train"] else "test"
        return int(layout.read_obs(layout.obs_path(root, split, index[split][0])).shape[0])
    return crop_size_of(dataset, _plain(cfg.get("world")) or {})


def spec_hash(spec: Mapping[str, Any]) -> str:
    """Short hex SHA-256 (``HASH_LEN`` characters) of a dataset spec as canonical JSON: equal specs hash
    equally whatever their key order."""
    text = json.dumps(spec, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:HASH_LEN]


def dataset_id(cfg: DictConfig) -> str:
    """``<name>-<hash>``: the folder name of the dataset this config builds."""
    cfg = resolve_fallback(cfg)
    return f"{cfg['dataset']['name']}-{spec_hash(build_spec(cfg))}"


def dataset_dir(cfg: DictConfig | Mapping[str, Any]) -> Path:
    """Where the dataset of ``cfg`` lives: ``dataset.root`` for an existing folder, else
    ``${paths.datasets}/<name>-<hash>``."""
    root = cfg["dataset"].get("root")
    if root:
        return Path(str(root))
    return Path(str(cfg["paths"]["datasets"])) / dataset_id(cfg)
