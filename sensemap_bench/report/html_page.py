"""The report as one self-contained HTML page (``report.html``: styles inline, figures as data URIs).
Cell text comes from ``report.cells``."""

from __future__ import annotations

import base64
import html
from pathlib import Path

from sensemap_bench.report import cells
from sensemap_bench.report.tables import TableResult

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
    """``text`` escaped for HTML."""
    return html.escape(str(text))


def html_table(t: TableResult) -> str:
    """Table ``t`` as an HTML table: ours beside the paper's value per column, then the run's provenance."""
    cols = t.spec.columns
    parts = ["<table>", "<tr><th class='lbl' rowspan='2'>Row</th>"]
    for c in cols:
        span = 2 if t.spec.has_paper else 1
        parts.append(f"<th colspan='{span}'>{e(cells.header(c))}</th>")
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
            parts.append(f"<td class='{cls}'{tip}>{e(cells.ours_text(cell, c))}</td>")
            if t.spec.has_paper:
                parts.append(f"<td class='paper'>{e(cells.paper_text(cell, c))}</td>")
        if r.run is None:
            parts.append("<td class='missing' colspan='4'>— no run —</td>")
        else:
            w = e(r.run.weights) + (" <span class='badge'>uncalibrated</span>" if r.run.uncalibrated else "")
            if r.run.weights_from:
                w += f" <small>(predictor {e(r.run.weights_from[:8])})</small>"
            parts.append(f"<td class='lbl'><a href='{e(r.run.url)}' title='{e(r.run.name)}'>"
                         f"<code>{e(r.run.short_id)}</code></a></td><td class='lbl'>{e(r.run.dataset)}</td>"
                         f"<td class='lbl'>{e(cells.scale_text(r.run))}</td><td class='lbl'>{w}</td>")
        parts.append("</tr>")
    parts.append("</table>")
    return "".join(parts)


def data_uri(path: Path) -> str:
    """The PNG or SVG at ``path`` as a data URI, so the HTML page is one self-contained file."""
    mime = "image/svg+xml" if path.suffix == ".svg" else "image/png"
    return f"data:{mime};base64,{base64.b64encode(path.read_bytes()).decode('ascii')}"


def to_html(report: cells.Report) -> str:
    """One HTML file with every image embedded as a data URI: it opens offline, mailed or archived."""
    body = [f"<h1>SenseMap benchmark report: study <code>{e(report.study)}</code></h1>",
            (f"<p>Generated {e(report.generated)} from <code>{e(report.tracking_uri)}</code>. "
             f"Paper: {e(report.paper_source)}.</p>"),
            ("<p>Legend: <b>—</b> no usable run (see <i>Missing runs</i>); <b>n/a</b> paper value not "
             "available to us; <b>not reported</b> the paper prints “–” there; <b>‡</b> footnote on the "
             f"paper's value (under the table); <span class='badge'>{cells.DAGGER}</span> uncalibrated (random "
             "backbones).</p>")]
    body.insert(2, f"<p>{e(cells.samples_text(report))}</p>")
    body.append("<h2 id='claims'>Claims</h2>")
    if report.claims:
        rows = "".join("<tr>" + "".join(f"<td class='lbl'>{e(x)}</td>" for x in cells.claim_cells(c)) + "</tr>"
                       for c in report.claims)
        body.append("<div class='scroll'><table><tr>" + "".join(f"<th class='lbl'>{h}</th>" for h in cells.CLAIM_HEAD)
                    + f"</tr>{rows}</table></div>")
    else:
        body.append("<p>No claims judged.</p>")
    for t in report.tables:
        body.append(f"<h2 id='{e(t.spec.id)}'>{e(t.spec.title)}</h2>")
        body.append(f"<div class='scroll'>{html_table(t)}</div>")
        if t.spec.caption:
            body.append(f"<p class='caption'>{e(t.spec.caption)}</p>")
        notes = cells.cell_notes(t)
        if notes:
            body.append("<ul>" + "".join(f"<li>{e(n)}</li>" for n in notes) + "</ul>")
        if any(c.uncalibrated for r in t.rows for c in r.cells.values()):
            body.append(f"<p class='caption'>{e(cells.UNCALIBRATED_NOTE)}</p>")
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
