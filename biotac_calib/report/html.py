"""``report.html``: the report as one self-contained page.

Every figure is inlined as a PNG data URI, the style sheet is inline and nothing is fetched,
so the file can be mailed or archived alone and opens without a network. The page fits a
laptop screen (figures scale to the column) and prints (one figure per block, no page break
inside a figure or a table).
"""

from __future__ import annotations

import base64
import html

from biotac_calib.report.document import STATUS_TEXT, Document, Table, verdict_value

_CSS = """
:root{--ok:#1a7f37;--warn:#b35900;--none:#57606a;--line:#d0d7de}
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;max-width:1100px;
margin:0 auto;padding:1.2em;color:#1f2328;line-height:1.45}
h1{margin-bottom:.1em}h2{border-bottom:1px solid var(--line);padding-bottom:.2em;margin-top:1.8em}
.subtitle{color:#57606a;margin-top:0}
table{border-collapse:collapse;margin:.6em 0 1.2em;font-size:.9em}
caption{text-align:left;font-weight:600;padding:.3em 0}
th,td{border:1px solid var(--line);padding:.25em .55em;text-align:left;vertical-align:top}
th{background:#f6f8fa}td.num{text-align:right;font-variant-numeric:tabular-nums}
.wide{display:block;overflow-x:auto;max-width:100%}
.badge{display:inline-block;padding:.05em .6em;border-radius:1em;color:#fff;font-weight:600;
white-space:nowrap}
.pass{background:var(--ok)}.attention{background:var(--warn)}.not-calibrated{background:var(--none)}
.built-in-sensor{background:var(--none)}.not-scored{background:var(--none)}
figure{margin:1em 0;break-inside:avoid}figure img{max-width:100%;height:auto;
border:1px solid var(--line)}figcaption{font-size:.9em;color:#444}
.note{background:#fff8c5;border-left:4px solid #d4a72c;padding:.4em .8em;margin:.6em 0}
ul.missing li{margin:.2em 0}
@media print{body{max-width:none;padding:0}h2{break-after:avoid}table,figure{break-inside:avoid}}
"""


def _cell(text: str) -> str:
    t = html.escape(text)
    numeric = text.replace(",", "").replace(".", "", 1).replace("-", "", 1).strip().isdigit()
    return f'<td class="num">{t}</td>' if numeric else f"<td>{t}</td>"


def table_html(t: Table, *, table_id: str | None = None) -> str:
    ident = f' id="{table_id}"' if table_id else ""
    wide = ' class="wide"' if len(t.header) > 9 else ""
    head = "".join(f"<th>{html.escape(h)}</th>" for h in t.header)
    body = "".join("<tr>" + "".join(_cell(c) for c in row) + "</tr>" for row in t.rows)
    return (f"<table{ident}{wide}><caption>{html.escape(t.caption)}</caption>"
            f"<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>")


def _badge(status: str) -> str:
    css = status.replace(" ", "-")
    return f'<span class="badge {css}">{html.escape(STATUS_TEXT[status])}</span>'


def render_html(doc: Document) -> str:
    """The page of ``doc``."""
    out = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
           '<meta name="viewport" content="width=device-width, initial-scale=1">',
           f"<title>{html.escape(doc.title)}</title><style>{_CSS}</style></head><body>",
           f"<h1>{html.escape(doc.title)}</h1>",
           f'<p class="subtitle">{html.escape(doc.subtitle)}</p>']
    rows = "".join(
        f"<tr><td>{html.escape(v.title)}</td><td>{html.escape(v.figure)}</td>"
        f'<td class="num">{html.escape(verdict_value(v))}</td><td>{html.escape(v.target)}</td>'
        f"<td>{_badge(v.status)}</td><td>{html.escape(v.advice or '-')}</td></tr>"
        for v in doc.verdicts)
    out.append('<table id="verdicts"><caption>Verdict per part</caption><thead><tr>'
               "<th>part</th><th>deciding figure</th><th>value</th><th>target</th>"
               "<th>verdict</th><th>what to do</th></tr></thead>"
               f"<tbody>{rows}</tbody></table>")
    if doc.inputs:
        out.append("<p><b>Inputs:</b> " + "; ".join(html.escape(i) for i in doc.inputs) + "</p>")
    for sec in doc.sections:
        out.append(f'<section id="{sec.key}"><h2>{html.escape(sec.title)}'
                   + (f" {_badge(sec.verdict.status)}" if sec.verdict else "") + "</h2>")
        if sec.intro:
            out.append(f"<p>{html.escape(sec.intro)}</p>")
        for note in sec.notes:
            out.append(f'<p class="note">{html.escape(note)}</p>')
        for t in sec.tables:
            out.append(table_html(t))
        for i, f in enumerate(sec.figures, 1):
            data = base64.b64encode(f.png.read_bytes()).decode("ascii")
            out.append(f'<figure id="fig-{f.key}"><img src="data:image/png;base64,{data}" '
                       f'alt="{html.escape(f.caption)}"><figcaption><b>{html.escape(sec.title)}'
                       f" {i}.</b> {html.escape(f.caption)}</figcaption></figure>")
        out.append("</section>")
    if doc.missing_figures:
        out.append('<section id="missing"><h2>Figures not drawn for these inputs</h2>'
                   '<ul class="missing">')
        out += [f"<li><b>{html.escape(k)}</b>: {html.escape(why)}</li>"
                for k, why in doc.missing_figures]
        out.append("</ul></section>")
    out.append(f'<section id="steps"><h2>Run</h2>{table_html(doc.steps)}')
    if doc.files:
        out.append("<p><b>Files of the run folder:</b> "
                   + ", ".join(html.escape(f) for f in doc.files) + "</p>")
    out.append("</section></body></html>")
    return "\n".join(out) + "\n"
