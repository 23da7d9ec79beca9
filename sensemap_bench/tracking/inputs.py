"""The dataset a run used, logged as an MLflow dataset input (the runs table's Dataset column).

Only metadata is logged (name, content digest, local path, per-split sample counts), never the data:
a SenseMapDataset folder is identified by its name (``<source>-<config hash>``) and the digest of its
manifest, which lists every sample with the sha256 of its two PNGs.
"""

from __future__ import annotations

import collections
import csv
import hashlib
import json
import logging
from pathlib import Path

from sensemap_bench.tracking.store import with_retry

log = logging.getLogger(__name__)

MANIFEST = "manifest.csv"  # sensemap_bench.data.layout.MANIFEST (not imported: that pulls in cv2)


def dataset_entity(root: str | Path, context: str):
    """The ``DatasetInput`` for the dataset folder ``root``, used as ``context`` (train, eval, build)."""
    from mlflow.data.dataset_source_registry import get_registered_sources
    from mlflow.entities import Dataset, DatasetInput, InputTag
    from mlflow.utils.mlflow_tags import MLFLOW_DATASET_CONTEXT

    root = Path(root).resolve()
    manifest = root / MANIFEST
    data = manifest.read_bytes() if manifest.is_file() else b""
    splits = collections.Counter(row.get("split", "?") for row in csv.DictReader(data.decode().splitlines()))
    # MLflow's own source for a local folder (its class is generated at import, not importable by name)
    local = next(cls for cls in get_registered_sources() if cls._get_source_type() == "local")
    source = local(root.as_uri())
    dataset = Dataset(
        name=root.name,
        digest=hashlib.sha256(data).hexdigest()[:12],
        source_type=source._get_source_type(),
        source=source.to_json(),
        profile=json.dumps(
            {"samples": sum(splits.values()), **{f"samples_{k}": v for k, v in sorted(splits.items())}}
        ),
    )
    return DatasetInput(dataset, tags=[InputTag(MLFLOW_DATASET_CONTEXT, context)])


def log_dataset(run, root: str | Path, context: str) -> None:
    """Log ``root`` as a dataset input of ``run`` (a no-op on a non-zero rank, which logs nothing)."""
    if getattr(run, "client", None) is None:
        return
    with_retry(run.client.log_inputs)(run.run_id, datasets=[dataset_entity(root, context)])
