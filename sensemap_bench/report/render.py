"""Render a built report as Markdown, a self-contained HTML page, LaTeX (booktabs) and CSV.

All formats show the same cells: ours beside the paper's, the run (linked to the MLflow UI), its
dataset, scale and ``weights`` tag. ``—`` = no usable run (the report lists the command that makes
it); ``n/a`` = the paper's value is not available to us; ``not reported`` = the paper prints "–" in
that cell; ``‡`` = a footnote on the paper's value, printed under the table; ``†`` = computed with
seeded random backbones (``weights=random``), hence not comparable with the paper (uncalibrated).
"""

from __future__ import annotations

import base64
import csv
import html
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
    name: str
    title: str
    png: Path
    caption: str = ""
    extra: tuple[Path, ...] = ()


@dataclass
class Report:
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
    return MISSING if value is None else number(value, col.fmt)


def ours_text(cell: Cell, col: Column) -> str:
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


# ---- Markdown ---------------------------------------------------------------------------------------
def md_escape(text: str) -> str:
    return text.replace("|", "\\|")


def markdown_table(t: TableResult) -> str:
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


HOLDS_TEXT = {True: "yes", False: "no", None: "not judged"}


def samples_text(report: Report) -> str:
    """The training budget per model: samples seen by each Table 4/5 run."""
    parts = [f"{label} {MISSING if n is None else f'{n:,.0f}'}" for label, _, n in report.samples_seen]
    return "Training samples seen per model: " + ("; ".join(parts) if parts else "no training runs") + "."


def claim_cells(c) -> list[str]:
    why = c.reason + (f" [{c.n}]" if c.n and c.n not in c.reason else "")
    return [c.statement, c.paper, c.ours, c.rule, HOLDS_TEXT[c.holds], why]


CLAIM_HEAD = ["Claim", "Paper", "Ours", "Rule", "Holds", "Why"]


def markdown_claims(report: Report) -> list[str]:
    lines = ["## Claims", ""]
    if not report.claims:
        return lines + ["No claims judged.", ""]
    lines += ["| " + " | ".join(CLAIM_HEAD) + " |", "|" + "---|" * len(CLAIM_HEAD)]
    lines += ["| " + " | ".join(md_escape(x) for x in claim_cells(c)) + " |" for c in report.claims]
    held = sum(c.holds is True for c in report.claims)
    failed = sum(c.holds is False for c in report.claims)
    return lines + ["", f"*{held} hold, {failed} fail, {len(report.claims) - held - failed} not judged "
                        "(claims.json has every figure, count and 95% interval).*", ""]


def to_markdown(report: Report, image_dir: str = "figures") -> str:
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


# ---- HTML -------------------------------------------------------------------------------------------
CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:2em auto;max-width:1300px;
color:#222;padding:0 1em}
h1{font-size:1.6em}h2{font-size:1.2em;margin-top:1.8em;border-bottom:1px solid #ddd;padding-bottom:.2em}
table{border-collapse:collapse;margin:.6em 0;font-size:.92em}
th,td{border-top:1px solid #ccc;border-bottom:1px solid #ccc;padding:.3em .5em;text-align:right;
white-space:nowrap}div.scroll{overflow-x:auto}
th{background:#f4f4f4}td.lbl,th.lbl{text-align:left}
td.paper{color:#555;background:#fafafa}td.missing{color:#999;text-align:center}
td.uncal{background:#fff3cd}span.badge{background:#ffc107;border-radius:3px;padding:0 .3em;font-size:.85em}
code{background:#f4f4f4;padding:.1em .3em;border-radius:3px}p.caption{color:#555;font-style:italic}
img{max-width:100%;border:1px solid #eee}ul.warn li{color:#8a5300}
"""


def e(text: object) -> str:
    return html.escape(str(text))


def html_table(t: TableResult) -> str:
    cols = t.spec.columns
    parts = ["<table>", "<tr><th class='lbl' rowspan='2'>Row</th>"]
    for c in cols:
        span = 2 if t.spec.has_paper else 1
        parts.append(f"<th colspan='{span}'>{e(header(c))}</th>")
    parts.append("<th rowspan='2'>Run</th><th rowspan='2'>Dataset</th><th rowspan='2'>Scale</th>"
                 "<th rowspan='2'>Weights</th></tr><tr>")
    for _ in cols:
        parts.append("<th>ours</th><th>paper</th>" if t.spec.has_paper else "<th>ours</th>")
    parts.append("</tr>")
    for r in t.rows:
        parts.append(f"<tr><td class='lbl'>{e(r.row.label)}</td>")
        for c in cols:
            cell = r.cells[c.id]
            cls = "missing" if cell.ours is None else ("uncal" if cell.uncalibrated else "")
            tip = " title='uncalibrated: random backbone'" if cell.uncalibrated else (
                f" title='{e(cell.note)}'" if cell.note else "")
            parts.append(f"<td class='{cls}'{tip}>{e(ours_text(cell, c))}</td>")
            if t.spec.has_paper:
                parts.append(f"<td class='paper'>{e(paper_text(cell, c))}</td>")
        if r.run is None:
            parts.append("<td class='missing' colspan='4'>— no run —</td>")
        else:
            w = e(r.run.weights) + (" <span class='badge'>uncalibrated</span>" if r.run.uncalibrated else "")
            if r.run.weights_from:
                w += f" <small>(predictor {e(r.run.weights_from[:8])})</small>"
            parts.append(f"<td class='lbl'><a href='{e(r.run.url)}' title='{e(r.run.name)}'>"
                         f"<code>{e(r.run.short_id)}</code></a></td><td class='lbl'>{e(r.run.dataset)}</td>"
                         f"<td class='lbl'>{e(scale_text(r.run))}</td><td class='lbl'>{w}</td>")
        parts.append("</tr>")
    parts.append("</table>")
    return "".join(parts)


def data_uri(path: Path) -> str:
    mime = "image/svg+xml" if path.suffix == ".svg" else "image/png"
    return f"data:{mime};base64,{base64.b64encode(path.read_bytes()).decode('ascii')}"


def to_html(report: Report) -> str:
    """One HTML file with every image embedded as a data URI: it opens offline, mailed or archived."""
    body = [f"<h1>SenseMap benchmark report: study <code>{e(report.study)}</code></h1>",
            (f"<p>Generated {e(report.generated)} from <code>{e(report.tracking_uri)}</code>. "
             f"Paper: {e(report.paper_source)}.</p>"),
            ("<p>Legend: <b>—</b> no usable run (see <i>Missing runs</i>); <b>n/a</b> paper value not "
             "available to us; <b>not reported</b> the paper prints “–” there; <b>‡</b> footnote on the "
             f"paper's value (under the table); <span class='badge'>{DAGGER}</span> uncalibrated (random "
             "backbones).</p>")]
    body.insert(2, f"<p>{e(samples_text(report))}</p>")
    body.append("<h2 id='claims'>Claims</h2>")
    if report.claims:
        rows = "".join("<tr>" + "".join(f"<td class='lbl'>{e(x)}</td>" for x in claim_cells(c)) + "</tr>"
                       for c in report.claims)
        body.append("<div class='scroll'><table><tr>" + "".join(f"<th class='lbl'>{h}</th>" for h in CLAIM_HEAD)
                    + f"</tr>{rows}</table></div>")
    else:
        body.append("<p>No claims judged.</p>")
    for t in report.tables:
        body.append(f"<h2 id='{e(t.spec.id)}'>{e(t.spec.title)}</h2>")
        body.append(f"<div class='scroll'>{html_table(t)}</div>")
        if t.spec.caption:
            body.append(f"<p class='caption'>{e(t.spec.caption)}</p>")
        notes = cell_notes(t)
        if notes:
            body.append("<ul>" + "".join(f"<li>{e(n)}</li>" for n in notes) + "</ul>")
        if any(c.uncalibrated for r in t.rows for c in r.cells.values()):
            body.append(f"<p class='caption'>{e(UNCALIBRATED_NOTE)}</p>")
    for f in report.figures:
        body.append(f"<h2 id='{e(f.name)}'>{e(f.title)}</h2>")
        body.append(f"<img alt='{e(f.title)}' src='{data_uri(f.png)}'>")
        if f.caption:
            body.append(f"<p class='caption'>{e(f.caption)}</p>")
    body.append("<h2 id='missing'>Missing runs</h2>")
    commands = report.commands
    body.append("<p>Each command below makes the run(s) that fill the rows named after it.</p><ul>"
                + "".join(f"<li><code>{e(cmd)}</code> <small>({e('; '.join(cells))})</small></li>"
                          for cmd, cells in commands) + "</ul>" if commands
                else "<p>Every table row has a run.</p>")
    body.append("<h2 id='warnings'>Skipped runs and warnings</h2>")
    body.append("<ul class='warn'>" + "".join(f"<li>{e(w)}</li>" for w in report.warnings) + "</ul>"
                if report.warnings else "<p>None.</p>")
    return ("<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
            f"<title>SenseMap report: {e(report.study)}</title><style>{CSS}</style></head><body>"
            + "\n".join(body) + "</body></html>\n")


# ---- LaTeX ------------------------------------------------------------------------------------------
LATEX_SPECIAL = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_",
                 "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}",
                 "ρ": r"$\rho$", "↑": r"$\uparrow$", "↓": r"$\downarrow$", "—": "---", "†": r"$^\dagger$",
                 "‡": r"$^\ddagger$", "–": "--"}


def tex(text: object) -> str:
    return "".join(LATEX_SPECIAL.get(ch, ch) for ch in str(text))


def latex_table(t: TableResult) -> str:
    """A booktabs table (needs ``booktabs`` and ``hyperref``); ours and paper side by side."""
    cols = t.spec.columns
    per = 2 if t.spec.has_paper else 1
    spec = "l" + "r" * (per * len(cols)) + "llll"
    lines = [f"% {t.spec.title} -- generated by sensemap_bench.report; do not edit",
             "\\begin{table}[t]", "\\centering", f"\\caption{{{tex(t.spec.title)}}}",
             f"\\label{{tab:{t.spec.id}}}", f"\\begin{{tabular}}{{{spec}}}", "\\toprule"]
    if t.spec.has_paper:
        top = ["Row"] + [f"\\multicolumn{{2}}{{c}}{{{tex(header(c))}}}" for c in cols] + [
            "Run", "Dataset", "Scale", "Weights"]
        lines.append(" & ".join(top) + r" \\")
        rules = [f"\\cmidrule(lr){{{2 + i * 2}-{3 + i * 2}}}" for i in range(len(cols))]
        lines.append("".join(rules))
        lines.append(" & ".join([""] + ["ours & paper"] * len(cols) + ["", "", "", ""]) + r" \\")
    else:
        lines.append(" & ".join(["Row"] + [tex(header(c)) for c in cols] + ["Run", "Dataset", "Scale",
                                                                           "Weights"]) + r" \\")
    lines.append("\\midrule")
    for r in t.rows:
        cells = [tex(r.row.label)]
        for c in cols:
            cell = r.cells[c.id]
            cells.append(tex(ours_text(cell, c)))
            if t.spec.has_paper:
                cells.append(tex(paper_text(cell, c)))
        if r.run is None:
            cells += ["---"] * 4
        else:
            url = r.run.url.replace("%", "\\%").replace("#", "\\#")  # safe even inside macro arguments
            cells += [f"\\href{{{url}}}{{\\texttt{{{tex(r.run.short_id)}}}}}", tex(r.run.dataset),
                      tex(scale_text(r.run)), tex(weights_text(r.run))]
        lines.append(" & ".join(cells) + r" \\")
    lines += ["\\bottomrule", "\\end{tabular}"]
    if any(c.uncalibrated for r in t.rows for c in r.cells.values()):
        lines.append(f"\\par\\smallskip{{\\footnotesize {tex(UNCALIBRATED_NOTE.replace('`', ''))}}}")
    for note in t.notes:
        lines.append(f"\\par\\smallskip{{\\footnotesize {tex(note)}}}")
    lines.append("\\end{table}")
    return "\n".join(lines) + "\n"


# ---- CSV --------------------------------------------------------------------------------------------
CSV_FIELDS = ("table", "row", "row_label", "column", "metric", "ours", "paper", "uncalibrated", "run_id",
              "run_url", "dataset", "scale", "weights", "command")


def csv_rows(t: TableResult) -> list[dict[str, object]]:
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
