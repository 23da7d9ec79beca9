"""Whole-dataset checks: every file decoded and checked against its pair and the manifest
(``validate_dataset``), or the cheap counts-names-sizes check every load runs (``load_index``)."""

from __future__ import annotations

from pathlib import Path

from sensemap_bench.data.layout.codec import (
    check_gt_image,
    check_obs_image,
    decode_png,
    read_bytes,
    read_obs,
    sha256_bytes,
)
from sensemap_bench.data.layout.folders import MANIFEST, SPLITS, LayoutError, gt_path, obs_path, scan_layout
from sensemap_bench.data.layout.manifest import SampleRecord, maps_by_split, read_manifest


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
            obs_data, gt_data = read_bytes(o), read_bytes(g)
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
