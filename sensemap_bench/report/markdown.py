"""The report as Markdown (``report.md``): the claims, every table with its notes, the figures, the
missing runs and the warnings. Cell text comes from ``report.cells``."""

from __future__ import annotations

from sensemap_bench.report.cells import (
    CLAIM_HEAD,
    DAGGER,
    MISSING,
    UNCALIBRATED_NOTE,
    Report,
    cell_notes,
    claim_cells,
    header,
    ours_text,
    paper_text,
    samples_text,
    scale_text,
    weights_text,
)
from sensemap_bench.report.tables import TableResult


def md_escape(text: str) -> str:
    """``text`` safe inside a Markdown table cell."""
    return text.replace("|", "\\|")


def markdown_table(t: TableResult) -> str:
    """Table ``t`` as a Markdown table: ours beside the paper's value per column, then the run's provenance."""
    cols = t.spec.columns
    head = ["Row"]
    for c in cols:
        head += [f"{header(c)} ours", f"{c.label} paper"] if t.spec.has_paper else [f"{header(c)}"]
    head += ["Run", "Dataset", "Scale", "Weights"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in t.rows:
        cells = [md_escape(r.row.label)]
        for c in cols:
            cell = r.cells[c.id]
            cells.append(ours_text(cell, c))
            if t.spec.has_paper:
                cells.append(paper_text(cell, c))
        if r.run is None:
            cells += [MISSING] * 4
        else:
            cells += [f"[{r.run.short_id}]({r.run.url})", md_escape(r.run.dataset), scale_text(r.run),
                      weights_text(r.run)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def markdown_claims(report: Report) -> list[str]:
    """The claims section as Markdown lines, with the hold/fail counts."""
    lines = ["## Claims", ""]
    if not report.claims:
        return lines + ["No claims judged.", ""]
    lines += ["| " + " | ".join(CLAIM_HEAD) + " |", "|" + "---|" * len(CLAIM_HEAD)]
    lines += ["| " + " | ".join(md_escape(x) for x in claim_cells(c)) + " |" for c in report.claims]
    held = sum(c.holds is True for c in report.claims)
    failed = sum(c.holds is False for c in report.claims)
    return lines + ["", (f"*{held} hold, {failed} fail, {len(report.claims) - held - failed} not judged "
                         "(claims.json has every figure, count and 95% interval).*"), ""]


def to_markdown(report: Report, image_dir: str = "figures") -> str:
    """The whole report as Markdown; figures are linked under ``image_dir``."""
    out = [f"# SenseMap benchmark report: study `{report.study}`", "",
           f"Generated {report.generated} from `{report.tracking_uri}`. Paper: {report.paper_source}.", "",
           samples_text(report), "",
           ("Legend: `—` no usable run (see *Missing runs*), `n/a` paper value not available to us, "
            f"`{DAGGER}` uncalibrated (random backbones)."), ""]
    out += markdown_claims(report)
    for t in report.tables:
        out += [f"## {t.spec.title}", "", markdown_table(t), ""]
        if t.spec.caption:
            out += [f"*{t.spec.caption}*", ""]
        notes = [f"- {n}" for n in cell_notes(t)]
        if notes:
            out += notes + [""]
        if any(c.uncalibrated for r in t.rows for c in r.cells.values()):
            out += [UNCALIBRATED_NOTE, ""]
    for f in report.figures:
        out += [f"## {f.title}", "", f"![{f.title}]({image_dir}/{f.png.name})", ""]
        if f.caption:
            out += [f"*{f.caption}*", ""]
    out += ["## Missing runs", ""]
    commands = report.commands
    out += ([f"- `{cmd}` ({'; '.join(cells)})" for cmd, cells in commands] if commands
            else ["Every table row has a run."]) + [""]
    out += ["## Skipped runs and warnings", ""]
    out += ([f"- {md_escape(w)}" for w in report.warnings] if report.warnings else ["None."]) + [""]
    return "\n".join(out)
