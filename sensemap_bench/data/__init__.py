"""SenseMapDataset: the PNG layout, the builder, the DataModule and the statistics (paper Tables 1–3).

``ensure_dataset(cfg) -> Path`` is what other tasks call: it returns the dataset folder of ``cfg``,
building it first when it is missing.
"""

from __future__ import annotations

from pathlib import Path


def ensure_dataset(cfg, progress: bool = True, require_splits: bool = False) -> Path:
    """Return the dataset folder for ``cfg``, built first if needed (the builder is imported here, so
    importing ``sensemap_bench.data`` stays light)."""
    from sensemap_bench.data.builder import ensure_dataset as _ensure

    return _ensure(cfg, progress=progress, require_splits=require_splits)


__all__ = ["ensure_dataset"]
