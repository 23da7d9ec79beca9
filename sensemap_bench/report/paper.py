"""The paper's values (``reports/paper_values.yaml``): loading and a strict lookup.

The file is data shared with the dataset task (its ``dataset:`` key); the report reads only the
sections named by its table specs and checks them against the schema, so a typo in a row or column
key is an error naming the file and the key rather than a silently empty paper column.

A cell is a number, ``null`` (a value not available to us) or the string ``not reported`` (the paper
prints "–" there, e.g. Table 6's frontier RA). ``footnotes:`` lists notes the report prints under the
tables whose paper cells they name (``<table>.<row>.<column>``), with a mark on those cells.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from sensemap_bench.config import PACKAGE_DIR, project_root
from sensemap_bench.report import schema

FILE_NAME = "paper_values.yaml"
#: A cell the paper prints as "–": it publishes no value there (not the same as a value we lack).
NOT_REPORTED = "not reported"
FOOTNOTE_MARK = "‡"


def default_path() -> Path:
    """``reports/paper_values.yaml`` of the checkout, else the copy packaged into the wheel."""
    for candidate in (project_root() / "reports" / FILE_NAME, PACKAGE_DIR.parent / "reports" / FILE_NAME,
                      PACKAGE_DIR / FILE_NAME):
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(f"{FILE_NAME} not found under {project_root() / 'reports'} or {PACKAGE_DIR}")


@dataclass(frozen=True)
class Footnote:
    """A note on some of the paper's values, with the (table, row, column) cells it marks."""
    id: str
    cells: tuple[tuple[str, str, str], ...]  # (table, row, column)
    text: str


@dataclass(frozen=True)
class PaperValues:
    """The paper's published values by table, row and column, as read from ``paper_values.yaml``."""
    path: str
    data: Mapping[str, Any] = field(default_factory=dict)

    def raw(self, table: str, row: str, column: str) -> Any:
        """The value as written in the file (a number, the not-reported mark, or None when absent)."""
        section = self.data.get(table) or {}
        return (section.get(row) or {}).get(column)

    def value(self, table: str, row: str, column: str) -> float | None:
        """The paper's value as a float; None when absent or not reported."""
        cell = self.raw(table, row, column)
        return None if cell is None or cell == NOT_REPORTED else float(cell)

    def not_reported(self, table: str, row: str, column: str) -> bool:
        """The paper prints "–" in this cell (a published absence, not a value we lack)."""
        return self.raw(table, row, column) == NOT_REPORTED

    @property
    def footnotes(self) -> tuple[Footnote, ...]:
        """The file's footnotes, cells split into (table, row, column)."""
        out = []
        for note in self.data.get("footnotes") or ():
            cells = tuple(tuple(str(c).split(".", 2)) for c in note.get("cells") or ())
            out.append(Footnote(str(note.get("id", "")), cells, " ".join(str(note.get("text", "")).split())))
        return tuple(out)

    def marks(self) -> dict[tuple[str, str, str], str]:
        """(table, row, column) -> the mark of the footnote citing that paper cell."""
        notes = self.footnotes
        out: dict[tuple[str, str, str], str] = {}
        for i, note in enumerate(notes):
            for cell in note.cells:
                out[cell] = footnote_mark(i, len(notes))
        return out

    def table_footnotes(self, table: str) -> tuple[str, ...]:
        """The footnotes naming a cell of ``table``, each led by its mark."""
        notes = self.footnotes
        return tuple(f"{footnote_mark(i, len(notes))} {n.text}" for i, n in enumerate(notes)
                     if any(c[0] == table for c in n.cells))

    @property
    def source(self) -> str:
        """Where the values were taken from (the paper's citation), for the report header."""
        return str(self.data.get("source", ""))


def footnote_mark(index: int, count: int) -> str:
    """The mark of footnote ``index`` among ``count``: numbered only when there are several."""
    return FOOTNOTE_MARK if count == 1 else f"{FOOTNOTE_MARK}{index + 1}"


def load(path: str | Path | None = None, tables: tuple[schema.TableSpec, ...] = schema.TABLES) -> PaperValues:
    """Read and check the paper values at ``path`` (the packaged file by default) against the report
    ``tables``; a bad file raises one line naming it and the field."""
    path = Path(path) if path is not None else default_path()
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a mapping of table ids at the top level")  # noqa: TRY004 - bad file content: build.py catches ValueError
    for spec in tables:
        if not spec.has_paper or spec.id not in data:
            continue
        check_section(path, spec, data[spec.id])
    check_footnotes(path, data.get("footnotes"), tables)
    return PaperValues(str(path), data)


def check_footnotes(path: Path, notes: Any, tables: tuple[schema.TableSpec, ...]) -> None:
    """Raise if ``notes`` is not a list of footnotes whose cells name real report cells."""
    if notes is None:
        return
    if not isinstance(notes, list):
        raise ValueError(f"{path}: footnotes: expected a list of {{id, cells, text}}, got {type(notes).__name__}")  # noqa: TRY004 - bad file content: build.py catches ValueError
    specs = {t.id: t for t in tables}
    for i, note in enumerate(notes):
        where = f"{path}: footnotes[{i}]"
        if not isinstance(note, dict) or not isinstance(note.get("text"), str) or not note.get("cells"):
            raise ValueError(f"{where}: expected a mapping with a text and a non-empty list of cells")
        for ref in note["cells"]:
            parts = str(ref).split(".", 2)
            spec = specs.get(parts[0]) if len(parts) == 3 else None
            ok = spec is not None and parts[1] in {r.id for r in spec.rows} and parts[2] in {c.id for c in spec.columns}
            if not ok:
                raise ValueError(f"{where}: cell {ref!r}: expected <table>.<row>.<column> of a report table")


def check_section(path: Path, spec: schema.TableSpec, section: Any) -> None:
    """Raise if one table's ``section`` has unknown rows or columns or non-numeric values."""
    if not isinstance(section, dict):
        raise ValueError(f"{path}: {spec.id}: expected a mapping of row ids, got {type(section).__name__}")  # noqa: TRY004 - bad file content: build.py catches ValueError
    rows = {r.id for r in spec.rows}
    cols = {c.id for c in spec.columns}
    for row_id, cells in section.items():
        if row_id not in rows:
            raise ValueError(f"{path}: {spec.id}.{row_id}: unknown row; expected one of {sorted(rows)}")
        if not isinstance(cells, dict):
            raise ValueError(f"{path}: {spec.id}.{row_id}: expected a mapping of column ids")  # noqa: TRY004 - bad file content: build.py catches ValueError
        for col_id, value in cells.items():
            if col_id not in cols:
                raise ValueError(f"{path}: {spec.id}.{row_id}.{col_id}: unknown column; expected one of "
                                 f"{sorted(cols)}")
            if value is not None and value != NOT_REPORTED and not isinstance(value, (int, float)):
                raise ValueError(f"{path}: {spec.id}.{row_id}.{col_id}: expected a number, null or "
                                 f"{NOT_REPORTED!r}, got {value!r}")
