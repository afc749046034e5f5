"""The HTML of a report: page skeleton, print-friendly CSS, tables and embedded figures.

Everything the page needs is inside it: figures are PNG data URIs, the style sheet is inline
and there is no script, so the file opens the same offline, in a mail attachment or printed.
"""

from __future__ import annotations

import base64
import html
import io
import itertools
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

__all__ = ["TABLE_ROWS", "esc", "table", "figure", "page", "anchor", "fmt", "cell", "text_of", "header", "HEADERS"]

#: one naming table for the columns robconf writes: the header a reader sees, with its unit
#: (the terminal's tables use it too, through :func:`header`)
HEADERS = {
    "time": "time (s)", "onset": "onset (s)", "peak_time": "peak at (s)", "end": "end (s)", "start": "start (s)",
    "baseline": "baseline", "peak": "peak", "increase": "increase", "increase_pct": "increase (%)",
    "latency": "latency (s)", "kind": "kind", "rise_time": "rise time (s)", "direction": "direction",
    "robot_event": "robot event (s)", "human_event": "human event (s)", "human_latency": "human latency (s)",
    "threshold": "threshold", "count": "count", "increase_mean": "mean increase", "increase_sd": "sd of increase",
    "increase_pct_mean": "mean increase (%)", "increase_pct_sd": "sd of increase (%)",
    "latency_mean": "mean latency (s)", "latency_sd": "sd of latency (s)",
    "human_latency_mean": "mean human latency (s)", "human_latency_sd": "sd of human latency (s)",
    "to": "to", "omega": "Ω", "dominant": "dominant ω term", "component": "component (largest loss)",
    "frames": "frames", "level": "level", "active": "active cells", "position": "position",
    "tolerance_s": "tolerance (s)", "onset_error_mean_s": "mean onset error (s)",
    "onset_error_abs_mean_s": "mean |onset error| (s)", "onset_error_abs_max_s": "max |onset error| (s)",
    "kind_accuracy": "kind accuracy", "duration_s": "duration (s)", "robot_time_s": "robot control (s)",
    "mean_C": "mean C", "min_C": "min C", "t_min_C": "min C at (s)", "final_C": "final C",
    "rate_hz": "rate (Hz)", "stale_s": "stale (s)",
}


def header(name: str) -> str:
    """The human header of a column (its unit in brackets); an unknown name with spaces for ``_``."""
    return HEADERS.get(name, str(name).replace("_", " "))


def text_of(value: Any) -> str:
    """Lists and dicts as text (``a, b``; ``key: value; ...``), never as a Python repr."""
    if isinstance(value, dict):
        return "; ".join(f"{k}: {text_of(v)}" for k, v in value.items()) or "–"
    if isinstance(value, str) and value[:1] in "[{":
        import json

        try:
            return text_of(json.loads(value))
        except ValueError:
            return value
    return fmt(value)


def cell(value: Any) -> str:
    """One ``<td>``: numbers right-aligned."""
    return f'<td class="num">{esc(fmt(value))}</td>' if _is_num(value) else f"<td>{esc(text_of(value))}</td>"

CSS = """
:root { --fg: #1d1d1f; --muted: #5b5b66; --rule: #d7d7de; --band: #f4f4f7; --link: #0b57d0; }
* { box-sizing: border-box; }
body { font: 15px/1.45 system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; color: var(--fg);
       margin: 0; display: grid; grid-template-columns: 17rem minmax(0, 1fr); }
nav { position: sticky; top: 0; height: 100vh; overflow-y: auto; padding: 1rem; border-right: 1px solid var(--rule);
      background: var(--band); font-size: 13.5px; }
nav ol { padding-left: 1.1rem; margin: .3rem 0; }
nav a { color: var(--link); text-decoration: none; }
nav a:focus, nav a:hover { text-decoration: underline; outline: 2px solid var(--link); outline-offset: 1px; }
main { padding: 1rem 2rem 3rem; max-width: 75rem; }
h1 { font-size: 1.6rem; margin: .4rem 0 .2rem; }
h2 { font-size: 1.3rem; margin-top: 2.2rem; padding-top: .6rem; border-top: 2px solid var(--rule); }
h3 { font-size: 1.08rem; margin-top: 1.4rem; }
h4 { font-size: .98rem; margin: 1rem 0 .3rem; color: var(--muted); }
.muted, figcaption { color: var(--muted); font-size: 13px; }
.scroll { overflow-x: auto; max-width: 100%; }
table { border-collapse: collapse; margin: .4rem 0 .8rem; font-size: 13px; }
th, td { border: 1px solid var(--rule); padding: .2rem .45rem; text-align: left; vertical-align: top;
         overflow-wrap: anywhere; max-width: 28rem; }
th { background: var(--band); }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
figure { margin: .6rem 0 1.2rem; }
figure img { max-width: 100%; height: auto; border: 1px solid var(--rule); }
pre { background: var(--band); padding: .5rem; overflow-x: auto; font-size: 12px; white-space: pre-wrap;
      overflow-wrap: anywhere; }
.warn { color: #9a3412; }
.finding { margin: .35rem 0 .6rem; max-width: 60rem; }
h5 { font-size: .9rem; margin: .6rem 0 .2rem; }
th { overflow-wrap: normal; word-break: keep-all; }
details.appendix { margin: .8rem 0; }
.note { border-left: 4px solid #e0a100; padding: .3rem .7rem; background: #fff8e1; }
details summary { cursor: pointer; color: var(--link); }
@media (max-width: 900px) { body { display: block; } nav { position: static; height: auto; } }
@media print {
  body { display: block; font-size: 11pt; }
  nav { position: static; height: auto; border: none; background: none; page-break-after: always; }
  main { max-width: none; padding: 0; }
  h2 { page-break-before: always; border: none; }
  figure, table { page-break-inside: avoid; }
  figure img { max-height: 23cm; border: none; }
  details { display: block; } details > * { display: block; }
  a { color: inherit; text-decoration: none; }
}
"""


def esc(value: Any) -> str:
    """Text escaped for HTML."""
    return html.escape(str(value), quote=True)


def anchor(*parts: str) -> str:
    """A stable id from its parts: letters, digits and dashes."""
    raw = "-".join(parts)
    return "".join(c if c.isalnum() else "-" for c in raw).strip("-").lower() or "section"


def fmt(value: Any) -> str:
    """A cell value in a few significant digits (numbers), lists joined, NaN as ``–``."""
    if isinstance(value, (bool, np.bool_)):
        return str(bool(value))
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return "–" if not np.isfinite(v) else f"{v:.4g}"
    if isinstance(value, (list, tuple, np.ndarray)):
        return ", ".join(fmt(v) for v in value) or "–"
    if isinstance(value, dict):
        return text_of(value)
    if isinstance(value, bytes):
        return value.decode("utf-8", "replace")
    return "–" if value is None else str(value)


def _is_num(value: Any) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))


#: rows of a table a report shows (the rest are counted)
TABLE_ROWS = 200


def table(columns: Sequence[str], rows: Iterable[Sequence[Any]], *, caption: str | None = None,
          max_rows: int = TABLE_ROWS, total: int | None = None) -> str:
    """An HTML table (numbers right-aligned); rows past ``max_rows`` are counted, not shown.

    ``total``: the table's length when ``rows`` holds only its first rows (none past
    ``max_rows`` is turned into Python objects either way).
    """
    shown = list(itertools.islice(rows, max_rows))
    if total is None:
        total = len(shown) + sum(1 for _ in rows) if not isinstance(rows, Sequence) else len(rows)
    body = []
    for row in shown:
        cells = "".join(cell(v) for v in row)
        body.append(f"<tr>{cells}</tr>")
    more = (f'<p class="muted">{total - len(shown)} more rows not shown (export the group for all).</p>'
            if total > len(shown) else "")
    cap = f"<caption>{esc(caption)}</caption>" if caption else ""
    head = "".join(f"<th>{esc(header(h))}</th>" for h in columns)
    return (f'<div class="scroll"><table>{cap}<thead><tr>{head}</tr></thead>'
            f'<tbody>{"".join(body)}</tbody></table></div>{more}')


def figure(fig: Any, caption: str, *, dpi: int = 72) -> str:
    """A matplotlib figure as an embedded PNG (data URI) with its caption; the figure is closed."""
    import matplotlib.pyplot as plt
    from PIL import Image  # lazy: pillow comes with matplotlib

    buf = io.BytesIO()
    try:
        fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    finally:
        plt.close(fig)
    # a line plot has few colours: a 256-colour palette keeps it exact to the eye at a third of the bytes
    buf.seek(0)
    small = io.BytesIO()
    Image.open(buf).convert("RGB").quantize(256).save(small, format="PNG", optimize=True)
    data = base64.b64encode(small.getvalue()).decode("ascii")
    return (f'<figure><img src="data:image/png;base64,{data}" alt="{esc(caption)}">'
            f"<figcaption>{esc(caption)}</figcaption></figure>")


def page(title: str, toc: Sequence[tuple[str, str, Sequence[tuple[str, str]]]], body: str, generated: str) -> str:
    """The whole document: a table of contents (``(id, text, [(id, text), ...])``) and the body."""
    items = []
    for ident, text, children in toc:
        sub = "".join(f'<li><a href="#{esc(c)}">{esc(t)}</a></li>' for c, t in children)
        items.append(f'<li><a href="#{esc(ident)}">{esc(text)}</a>' + (f"<ol>{sub}</ol>" if sub else "") + "</li>")
    nav = f'<nav aria-label="Contents"><strong>Contents</strong><ol>{"".join(items)}</ol></nav>'
    return (
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
        "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
        "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; img-src data:; "
        "style-src 'unsafe-inline'\">"
        f"<title>{esc(title)}</title><style>{CSS}</style></head><body>{nav}"
        f'<main id="top"><h1>{esc(title)}</h1><p class="muted">{esc(generated)}</p>{body}</main></body></html>\n'
    )
