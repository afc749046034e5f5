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
from ..io.files import TEXT_ERRORS
from ..log import Log, read_log
from .groups import render_group
from .html import anchor, cell, esc, fmt, page, table, text_of

__all__ = ["build_report", "write_report", "Report"]


@dataclass
class Report:
    """A built report: its HTML, the logs it covers and the inputs it could not read."""

    html: str
    logs: list[str] = field(default_factory=list)
    skipped: dict[str, str] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    #: log -> its findings paragraph (the text the report opens with)
    findings: dict[str, str] = field(default_factory=dict)

    def summary(self) -> dict[str, Any]:
        """What the command prints."""
        return {"logs": self.logs, "skipped": self.skipped, "notes": self.notes,
                "bytes": len(self.html.encode("utf-8", TEXT_ERRORS))}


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
    """The provenance of a group: recorded on the group itself or on its first subgroup that has one
    (``calibrate apply`` records it on ``/calibrated/grip``)."""
    paths = [p for p in described if p == f"/{top}" or p.startswith(f"/{top}/")]
    info = next((described[p]["provenance"] for p in sorted(paths, key=len) if described[p].get("provenance")), None)
    if not info:
        return '<p class="muted">No provenance recorded.</p>'
    cmd = info.get("command")
    command = " ".join(str(c) for c in cmd) if isinstance(cmd, list) else fmt(cmd)
    params = info.get("parameters") if isinstance(info.get("parameters"), dict) else {}
    inputs = info.get("inputs") if isinstance(info.get("inputs"), list) else []
    rows = [["command", command], ["robconf", info.get("robconf_version")], ["created", info.get("created")]]
    out = table(["recorded", "value"], rows)
    if params:
        out += "<h5>Parameters</h5>" + table(["parameter", "value"], [[k, text_of(v)] for k, v in params.items()])
    if inputs:
        cols = [c for c in ("file", "size", "mtime", "sha256") if any(c in r for r in inputs if isinstance(r, dict))]
        out += "<h5>Inputs</h5>" + table(cols, [[text_of(rec.get(c, "")) for c in cols]
                                                for rec in inputs if isinstance(rec, dict)])
    return out


@dataclass
class _Section:
    """One log's part of the report."""

    ident: str
    name: str
    html: str
    children: list[tuple[str, str]]
    sentences: list[str]
    rows: dict[str, dict[str, Any]]
    notes: list[str]


def _once(html: str, seen: dict[str, str], where: str) -> str:
    """A figure already in the report (the spec of a task two logs share) is linked, not embedded again."""
    import re

    def keep(m: re.Match[str]) -> str:
        first = seen.setdefault(m.group(0), where)
        if first == where:
            return m.group(0)
        return f'<p class="muted">The same figure as under <a href="#{esc(first)}">{esc(first)}</a>.</p>'

    return re.sub(r"<figure>.*?</figure>", keep, html, flags=re.S)


def _log_section(log: Log, ident: str, seen: dict[str, str] | None = None) -> _Section:
    from . import findings

    seen = {} if seen is None else seen

    desc = log.describe()
    name = Path(log.name).name
    children: list[tuple[str, str]] = []
    parts = [f'<section id="{ident}"><h2>{esc(name)}</h2>']
    appendix = [f'<p class="muted">{esc(log.name)} · format {esc(desc.get("format"))} '
                f'v{esc(desc.get("format_version"))}</p>']
    meta_rows = [[k, text_of(v)] for k, v in desc["meta"].items()]
    appendix.append("<h4>Metadata</h4>" + (table(["key", "value"], meta_rows) if meta_rows
                                          else '<p class="muted">No metadata.</p>'))
    rows, warnings = _stream_rows(desc)
    warnings += _health(log)
    appendix.append("<h4>Streams</h4>"
                    + table(["stream", "samples", "rate (Hz)", "duration (s)", "signals [unit]"], rows))
    durations = [s["duration_s"] for s in desc["streams"].values()]
    duration = max(durations) if durations else None
    simulated = log.has("/truth")
    sentences = [findings.log_sentence(name, dict(desc["meta"]), duration, simulated)]
    kind_rows: dict[str, dict[str, Any]] = {}
    notes: list[str] = []
    groups = [g for g in log.results]
    if not groups:
        parts.append('<p class="note">This log has no result groups yet: run a step (score, roles, '
                     'detect-reactions, predict-orientation, calibrate apply) to add them.</p>')
        notes.append(f"{log.name}: no result groups")
        sentences.append("No result yet.")
    for group in groups:
        gid = anchor(ident, group)
        rendered = render_group(log, group, desc["groups"])
        rendered.html, rendered.more = _once(rendered.html, seen, gid), _once(rendered.more, seen, gid)
        more = (f"<details><summary>More figures and tables of /{esc(group)}</summary>{rendered.more}</details>"
                if rendered.more else "")
        parts.append(f'<h3 id="{gid}">/{esc(group)}</h3>' + rendered.html + more)
        appendix.append(f"<h4>Provenance of /{esc(group)}</h4>" + _provenance_html(desc["groups"], group))
        children.append((gid, f"/{group}"))
        sentences += rendered.sentences
        for kind, row in rendered.rows.items():
            kind_rows[kind] = {"duration (s)": None if duration is None else round(duration, 1), **row}
        notes += [f"{log.name}: {n}" for n in rendered.notes]
    parts += [f'<p class="warn">⚠ {esc(w)}</p>' for w in warnings]
    parts.append("<details class=\"appendix\"><summary>Provenance, parameters, hashes, metadata and streams"
                 f"</summary>{''.join(appendix)}</details></section>")
    return _Section(ident, name, "".join(parts), children, sentences, kind_rows, notes)


#: the summary tables, in the order of the pipeline
KINDS = {"calibration": "Calibration", "orientation": "Hand orientation", "reactions": "Reactions",
         "confidence": "Confidence", "roles": "Role changes"}


def _summary_tables(sections: list[_Section]) -> str:
    out = []
    for kind, title in KINDS.items():
        have = [(s, s.rows[kind]) for s in sections if kind in s.rows]
        if not have:
            continue
        cols = list(dict.fromkeys(k for _, row in have for k in row))
        body = "".join("<tr>" + f'<td><a href="#{esc(s.ident)}">{esc(s.name)}</a></td>' + "".join(
            cell(row.get(c, "")) for c in cols) + "</tr>" for s, row in have)
        head = "".join(f"<th>{esc(c)}</th>" for c in ["log", *cols])
        out.append(f'<h3 id="summary-{kind}">{esc(title)}</h3><div class="scroll"><table><thead><tr>{head}'
                   f"</tr></thead><tbody>{body}</tbody></table></div>")
    return "".join(out)


def _findings_html(sections: list[_Section]) -> str:
    return "".join(f'<p class="finding" data-log="{esc(s.name)}"><a href="#{esc(s.ident)}"><strong>{esc(s.name)}'
                   f"</strong></a>: {esc(' '.join(s.sentences))}</p>" for s in sections)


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
    sections: list[_Section] = []
    report = Report("")
    used: set[str] = set()
    seen: dict[str, str] = {}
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
            section = _log_section(log, ident, seen)
        except DataError as exc:  # opened, but a stream cannot be read (corrupt, a bomb): noted like a non-log
            report.skipped[str(item)] = str(exc)
            continue
        finally:
            if not isinstance(item, Log):
                log.close()
        used.add(ident)
        sections.append(section)
        report.logs.append(log.name)
        report.notes += section.notes
        report.findings[log.name] = " ".join(section.sentences)
    if not sections:
        first = next(iter(report.skipped.items()))
        raise DataError("no input is a readable robconf log", first[0], first[1])
    for item, why in report.skipped.items():
        logger.warning(f"skipped {item}: {why}")
    body = ['<section id="findings"><h2>Findings</h2>' + _findings_html(sections) + "</section>",
            '<section id="summary"><h2>Summary tables</h2>' + _summary_tables(sections) + "</section>"]
    toc: list[tuple[str, str, list[tuple[str, str]]]] = [
        ("findings", "Findings", []),
        ("summary", "Summary tables", [(f"summary-{k}", t) for k, t in KINDS.items()
                                       if any(k in s.rows for s in sections)])]
    toc += [(s.ident, s.name, s.children) for s in sections]
    if report.skipped:
        body.append('<section id="skipped"><h2>Inputs not read</h2>' + table(
            ["input", "why"], report.skipped.items()) + "</section>")
        toc.append(("skipped", "Inputs not read", []))
    if study is not None:  # the study page first (robconf/report/study.py)
        from .study import study_section

        html, entry = study_section(study)
        body.insert(0, html)
        toc.insert(0, entry)
    if title is None:
        title = "robconf report" + (f": {Path(report.logs[0]).name}" if len(report.logs) == 1 else "")
    created = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
    report.html = page(title, toc, "".join(body) + "".join(s.html for s in sections),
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
