"""``manifest.csv``: one row per sample (``SampleRecord``: where it came from, the digests of its two
files), written and read with the file and line named on any fault."""

from __future__ import annotations

import csv
import io
from collections.abc import Iterable
from dataclasses import astuple, dataclass, fields
from pathlib import Path

from sensemap_bench.data.layout.folders import SPLITS, LayoutError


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
        """This record as a manifest CSV row, in column order."""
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
    """Write ``records`` as the manifest CSV at ``path``."""
    Path(path).write_text(manifest_text(records))


def read_manifest(path: str | Path) -> list[SampleRecord]:
    """Read and validate the manifest at ``path``; a bad row raises one line naming the file, row and field."""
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


def maps_by_split(records: Iterable[SampleRecord]) -> dict[str, set[str]]:
    """The map ids in each split, to check that no map appears in two splits."""
    out: dict[str, set[str]] = {s: set() for s in SPLITS}
    for r in records:
        out[r.split].add(f"{r.source}/{r.map_id}")
    return out
