"""``robconf report``: one self-contained HTML file over one or more logs (docs/method.md §11).

For each log: its metadata, the provenance of every result group (command, parameters, input
hashes), a stream overview (samples, rate, duration, signals and units, with health warnings)
and every result group with its figures and tables (:mod:`robconf.report.groups`). With
several logs a summary table across them comes first. Figures are embedded PNGs and the
page has no script and no external resource, so it opens offline and prints.

>>> import robconf  # doctest: +SKIP
>>> robconf.write_report(["a-scored.h5", "b-scored.h5"], "report.html", title="Study 1")  # doctest: +SKIP
"""

from __future__ import annotations

import datetime as _dt
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._logging import logger
from .._version import __version__
from ..exceptions import DataError, UsageError
from ..log import Log, read_log
from .groups import render_group
from .html import anchor, esc, fmt, page, table

__all__ = ["build_report", "write_report", "Report"]


@dataclass
class Report:
    """A built report: its HTML, the logs it covers and the inputs it could not read."""

    html: str
    logs: list[str] = field(default_factory=list)
    skipped: dict[str, str] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    def summary(self) -> dict[str, Any]:
        """What the command prints."""
        return {"logs": self.logs, "skipped": self.skipped, "notes": self.notes, "bytes": len(self.html.encode())}


def _stream_rows(desc: dict[str, Any]) -> tuple[list[list[Any]], list[str]]:
    rows, warnings = [], []
    for name, s in desc["streams"].items():
        sigs = ", ".join(f"{sig} [{info['unit']}]" if info["unit"] else sig for sig, info in s["signals"].items())
        rows.append([name, s["samples"], s["rate_hz"], s["duration_s"], sigs])
        no_unit = [sig for sig, info in s["signals"].items() if not info["unit"] and sig != "time"]
        if s["samples"] < 2:
            warnings.append(f"stream {name} has {s['samples']} sample(s)")
        if no_unit:
            warnings.append(f"stream {name}: no unit on {', '.join(no_unit)} (read as SI / dimensionless)")
    return rows, warnings


def _health(log: Log) -> list[str]:
    """Gaps and non-finite values in the streams (the first few per stream)."""
    out = []
    r = log.reader
    for name in r.streams:
        t = r.stream_time(name)
        if len(t) > 2:
            dt = np.diff(t)
            med = float(np.median(dt))
            gaps = int(np.sum(dt > 3 * med))
            if gaps:
                out.append(f"stream {name}: {gaps} gap(s) longer than 3 sample periods (longest {dt.max():.3g} s)")
        for sig in r.list_signals(name):
            info = r.signal_info(f"{name}/{sig}")
            if info.dtype.kind != "f" or np.prod(info.shape) > 5_000_000:
                continue
            _, values = r.read_signal(f"{name}/{sig}")
            bad = int(np.sum(~np.isfinite(values)))
            if bad:
                out.append(f"{name}/{sig}: {bad} non-finite value(s) of {values.size}")
    return out


def _provenance_html(described: dict[str, Any], top: str) -> str:
    info = described.get(f"/{top}", {}).get("provenance")
    if not info:
        return '<p class="muted">No provenance recorded.</p>'
    cmd = info.get("command")
    command = " ".join(str(c) for c in cmd) if isinstance(cmd, list) else fmt(cmd)
    params = info.get("parameters") if isinstance(info.get("parameters"), dict) else {}
    inputs = info.get("inputs") if isinstance(info.get("inputs"), list) else []
    rows = [["command", command], ["robconf", info.get("robconf_version")], ["created", info.get("created")]]
    out = "<h4>Provenance</h4>" + table(["recorded", "value"], rows)
    if params:
        out += "<details><summary>Parameters</summary>" + table(
            ["parameter", "value"], [[k, v if not isinstance(v, (dict, list)) else str(v)] for k, v in params.items()]
        ) + "</details>"
    if inputs:
        cols = sorted({k for rec in inputs if isinstance(rec, dict) for k in rec})
        out += "<details><summary>Inputs (hashes)</summary>" + table(
            cols, [[str(rec.get(c, "")) for c in cols] for rec in inputs if isinstance(rec, dict)]) + "</details>"
    return out


def _log_section(log: Log, ident: str) -> tuple[str, list[tuple[str, str]], dict[str, Any], list[str]]:
    desc = log.describe()
    children: list[tuple[str, str]] = []
    parts = [f'<section id="{ident}"><h2>{esc(Path(log.name).name)}</h2>',
             f'<p class="muted">{esc(log.name)} · format {esc(desc.get("format"))} '
             f'v{esc(desc.get("format_version"))}</p>']
    meta_rows = [[k, v if not isinstance(v, (dict, list)) else str(v)] for k, v in desc["meta"].items()]
    parts.append(f'<h3 id="{ident}-meta">Metadata</h3>' + (table(["key", "value"], meta_rows) if meta_rows
                                                              else '<p class="muted">No metadata.</p>'))
    children.append((f"{ident}-meta", "Metadata"))
    rows, warnings = _stream_rows(desc)
    warnings += _health(log)
    parts.append(f'<h3 id="{ident}-streams">Streams</h3>'
                 + table(["stream", "samples", "rate (Hz)", "duration (s)", "signals [unit]"], rows))
    parts += [f'<p class="warn">⚠ {esc(w)}</p>' for w in warnings]
    children.append((f"{ident}-streams", "Streams"))
    summary: dict[str, Any] = {"log": Path(log.name).name, "duration (s)": max(
        [s["duration_s"] for s in desc["streams"].values()] or [np.nan])}
    notes: list[str] = []
    groups = [g for g in log.results]
    if not groups:
        parts.append('<p class="note">This log has no result groups yet: run a step (score, roles, '
                     'detect-reactions, predict-orientation, calibrate apply) to add them.</p>')
        notes.append(f"{log.name}: no result groups")
    for name in groups:
        gid = anchor(ident, name)
        rendered = render_group(log, name, desc["groups"])
        parts.append(f'<h3 id="{gid}">/{esc(name)}</h3>' + _provenance_html(desc["groups"], name) + rendered.html)
        children.append((gid, f"/{name}"))
        summary.update(rendered.summary)
        notes += [f"{log.name}: {n}" for n in rendered.notes]
    parts.append("</section>")
    return "".join(parts), children, summary, notes


def build_report(inputs: Sequence[str | os.PathLike | Log], *, title: str | None = None,
                 study: str | os.PathLike | None = None) -> Report:
    """The report of some logs.

    Parameters
    ----------
    inputs : sequence of path-like or Log
        A path that is not a robconf log is skipped with a note (a warning), unless none is one.
    title : str, optional
        The page title (default: "robconf report" and the log name when there is one).
    study : path-like, optional
        A folder written by ``robconf study``: its page comes before the per-log sections.

    Raises
    ------
    UsageError
        No inputs.
    DataError
        No input is a readable robconf log (a log whose streams cannot be read is noted and
        skipped like a file that is not a log).
    """
    if not inputs:
        raise UsageError("no logs to report on", "report", "give one or more LOG files")
    sections, toc, summaries = [], [], []
    report = Report("")
    used: set[str] = set()
    for item in inputs:
        try:
            log = item if isinstance(item, Log) else read_log(item)
        except (DataError, UsageError) as exc:
            report.skipped[str(item)] = str(exc)
            continue
        try:
            ident = anchor("log", Path(log.name).stem)
            while ident in used:
                ident += "-2"
            html, children, summary, notes = _log_section(log, ident)
        except DataError as exc:  # opened, but a stream cannot be read (corrupt, a bomb): noted like a non-log
            report.skipped[str(item)] = str(exc)
            continue
        finally:
            if not isinstance(item, Log):
                log.close()
        used.add(ident)
        sections.append(html)
        toc.append((ident, Path(log.name).name, children))
        summaries.append((ident, summary))
        report.logs.append(log.name)
        report.notes += notes
    if not sections:
        first = next(iter(report.skipped.items()))
        raise DataError("no input is a readable robconf log", first[0], first[1])
    for item, why in report.skipped.items():
        logger.warning(f"skipped {item}: {why}")
    body = []
    if report.skipped:
        body.append('<section id="skipped"><h2>Inputs not read</h2>' + table(
            ["input", "why"], report.skipped.items()) + "</section>")
    if len(summaries) > 1:
        cols = list(dict.fromkeys(k for _, s in summaries for k in s))
        rows = "".join("<tr>" + f'<td><a href="#{esc(i)}">{esc(s["log"])}</a></td>' + "".join(
            f'<td class="num">{esc(fmt(s.get(c)))}</td>' for c in cols[1:]) + "</tr>" for i, s in summaries)
        head = "".join(f"<th>{esc(c)}</th>" for c in cols)
        body.insert(0, '<section id="summary"><h2>Summary across logs</h2><div class="scroll"><table><thead><tr>'
                    f"{head}</tr></thead><tbody>{rows}</tbody></table></div></section>")
        toc.insert(0, ("summary", "Summary across logs", []))
    if report.skipped:
        toc.append(("skipped", "Inputs not read", []))
    if study is not None:  # the study page first (robconf/report/study.py)
        from .study import study_section

        html, entry = study_section(study)
        body.insert(0, html)
        toc.insert(0, entry)
    if title is None:
        title = "robconf report" + (f": {Path(report.logs[0]).name}" if len(report.logs) == 1 else "")
    created = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
    report.html = page(title, toc, "".join(body) + "".join(sections),
                       f"robconf {__version__} · {created} · {len(report.logs)} log(s)")
    return report


def write_report(inputs: Sequence[str | os.PathLike | Log], output: str | os.PathLike, *,
                 title: str | None = None, study: str | os.PathLike | None = None) -> Report:
    """Build the report and write it atomically to ``output`` (checked before anything is read).

    Raises
    ------
    UsageError
        ``output`` cannot be written (folder missing or not writable, a folder, an input).
    """
    from ..io import check_output_path
    from ..scoring.spec_fit import write_text_atomic

    if str(output) == "-":
        raise UsageError("a report cannot go to stdout", "-o -", "give a file name such as report.html")
    check_output_path(output, [str(i) for i in inputs if not isinstance(i, Log)])
    report = build_report(inputs, title=title, study=study)
    try:
        write_text_atomic(output, report.html)
    except OSError as exc:
        raise UsageError(f"cannot write the report: {exc.strerror or exc}", str(output)) from exc
    return report
