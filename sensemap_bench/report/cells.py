"""The report's cells as text, shared by every format: ours beside the paper's, the run, its
dataset, scale and ``weights`` tag; the ``Report`` a build produces; and its CSV export.

All formats show the same cells: ours beside the paper's, the run (linked to the MLflow UI), its
dataset, scale and ``weights`` tag. ``—`` = no usable run (the report lists the command that makes
it); ``n/a`` = the paper's value is not available to us; ``not reported`` = the paper prints "–" in
that cell; ``‡`` = a footnote on the paper's value, printed under the table; ``†`` = computed with
seeded random backbones (``weights=random``), hence not comparable with the paper (uncalibrated).
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass, field
from pathlib import Path

from sensemap_bench.report.schema import Column
from sensemap_bench.report.tables import Cell, TableResult

MISSING = "—"
PAPER_NA = "n/a"
DAGGER = "†"
UNCALIBRATED_NOTE = (f"{DAGGER} uncalibrated: LPIPS/FID computed with seeded random backbones "
                     "(`weights=random`, no ImageNet checkpoints); not comparable with the paper.")


@dataclass
class Figure:
    """A picture in the report: its PNG, caption and any extra files (e.g. an SVG) shipped beside it."""
    name: str
    title: str
    png: Path
    caption: str = ""
    extra: tuple[Path, ...] = ()


@dataclass
class Report:
    """Everything one report shows: the filled tables, figures and judged claims of one study."""
    study: str
    generated: str
    tracking_uri: str
    paper_source: str
    tables: tuple[TableResult, ...]
    figures: list[Figure] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    claims: list = field(default_factory=list)  # report.claims.Claim, judged from the tables
    samples_seen: list[tuple[str, str, float | None]] = field(default_factory=list)  # (row, run id, n)

    def table(self, table_id: str) -> TableResult:
        """The filled table with id ``table_id``; KeyError if the report has none."""
        for t in self.tables:
            if t.spec.id == table_id:
                return t
        raise KeyError(table_id)

    @property
    def missing_commands(self) -> list[tuple[str, str, str]]:
        """(table id, row label, command) for every row without a run."""
        return [(t.spec.id, r.row.label, r.command) for t in self.tables for r in t.missing if r.command]

    @property
    def commands(self) -> list[tuple[str, list[str]]]:
        """Each command that would fill empty rows, once, with the ``table / row`` cells it fills."""
        out: dict[str, list[str]] = {}
        for t in self.tables:
            by_cmd: dict[str, list[str]] = {}
            for r in t.missing:
                if r.command:
                    by_cmd.setdefault(r.command, []).append(r.row.label)
            for cmd, labels in by_cmd.items():
                cells = ([f"{t.spec.id} (all rows)"] if len(labels) == len(t.rows) > 1
                         else [f"{t.spec.id} / {label}" for label in labels])
                out.setdefault(cmd, []).extend(cells)
        return list(out.items())


def number(value: float, spec: str) -> str:
    """``format(value, spec)``; ``spec == "auto"`` picks digits by magnitude (pixel counts and ratios
    share a column in Tables 1-2): thousands separated, no decimals from 1000, 2 from 10, else 3."""
    if spec != "auto":
        return format(value, spec)
    size = abs(value)
    return f"{value:,.0f}" if size >= 1000 else f"{value:.2f}" if size >= 10 else f"{value:.3f}"


def fmt(value: float | None, col: Column) -> str:
    """``value`` in column ``col``'s number format, or the missing mark."""
    return MISSING if value is None else number(value, col.fmt)


def ours_text(cell: Cell, col: Column) -> str:
    """Our value of ``cell`` formatted for ``col``, with the dagger when it comes from uncalibrated weights."""
    text = fmt(cell.ours, col)
    return text + DAGGER if cell.ours is not None and cell.uncalibrated else text


def paper_text(cell: Cell, col: Column) -> str:
    """The paper's value with at least the digits it was published with (2335.56 stays 2335.56)."""
    if cell.paper is None:
        if not col.paper:  # our extension: the paper has no such column, so nothing to print beside
            return ""
        return (cell.paper_note or PAPER_NA) + cell.paper_mark
    text = number(cell.paper, col.fmt)
    published = repr(cell.paper)
    decimals = len(published.split(".")[1]) if "." in published and "e" not in published else 0
    if float(text.replace(",", "")) != cell.paper and decimals:
        text = f"{cell.paper:,.{decimals}f}" if "," in text else f"{cell.paper:.{decimals}f}"
    return text + cell.paper_mark


def scale_text(run) -> str:
    """The run's study; when its ``scale`` tag disagrees (e.g. ``custom``), the tag is shown too."""
    return run.scale if run.scale_tag == run.scale else f"{run.scale} (tag {run.scale_tag or 'none'})"


def header(col: Column) -> str:
    """Column label with an arrow saying whether higher or lower is better."""
    arrow = {"higher": " ↑", "lower": " ↓"}.get(col.better, "")
    return f"{col.label}{arrow}"


def weights_text(run) -> str:
    """The run's ``weights`` tag; an explore run shows its predictor's (and says so)."""
    text = f"{run.weights} (uncalibrated)" if run.uncalibrated else run.weights
    return f"{text}, predictor {run.weights_from[:8]}" if run.weights_from else text


def cell_notes(t: TableResult) -> list[str]:
    """The table's derived notes, then each reason a run left a cell empty, with the rows it hit."""
    hits: dict[str, list[str]] = {}
    for r in t.rows:
        for c in t.spec.columns:
            note = r.cells[c.id].note
            if note and r.run is not None:
                label = f"{r.row.label} ({r.run.short_id})"
                if label not in hits.setdefault(note, []):
                    hits[note].append(label)
    return list(t.notes) + [f"{note}: {', '.join(rows)}" for note, rows in hits.items()]


HOLDS_TEXT = {True: "yes", False: "no", None: "not judged"}


def samples_text(report: Report) -> str:
    """The training budget per model: samples seen by each Table 4/5 run."""
    parts = [f"{label} {MISSING if n is None else f'{n:,.0f}'}" for label, _, n in report.samples_seen]
    return "Training samples seen per model: " + ("; ".join(parts) if parts else "no training runs") + "."


def claim_cells(c) -> list[str]:
    """The table cells of claim ``c``: statement, paper, ours, rule, verdict, and why (with its sample
    count)."""
    why = c.reason + (f" [{c.n}]" if c.n and c.n not in c.reason else "")
    return [c.statement, c.paper, c.ours, c.rule, HOLDS_TEXT[c.holds], why]


CLAIM_HEAD = ["Claim", "Paper", "Ours", "Rule", "Holds", "Why"]


CSV_FIELDS = ("table", "row", "row_label", "column", "metric", "ours", "paper", "uncalibrated", "run_id",
              "run_url", "dataset", "scale", "weights", "command")


def csv_rows(t: TableResult) -> list[dict[str, object]]:
    """One CSV record per (row, column) cell of table ``t``, with both values and the run behind them."""
    out = []
    for r in t.rows:
        for c in t.spec.columns:
            cell = r.cells[c.id]
            out.append({
                "table": t.spec.id, "row": r.row.id, "row_label": r.row.label, "column": c.id,
                "metric": c.metric, "ours": "" if cell.ours is None else repr(cell.ours),
                "paper": "" if cell.paper is None else repr(cell.paper),
                "uncalibrated": str(cell.uncalibrated).lower(),
                "run_id": r.run.run_id if r.run else "", "run_url": r.run.url if r.run else "",
                "dataset": r.run.dataset if r.run else "", "scale": r.run.scale if r.run else "",
                "weights": r.run.weights if r.run else "", "command": r.command or "",
            })
    return out


def to_csv(tables) -> str:
    """Long format (one line per cell): easy to diff between studies and to load with pandas."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=CSV_FIELDS, lineterminator="\n")
    writer.writeheader()
    for t in tables:
        writer.writerows(csv_rows(t))
    return buf.getvalue()
