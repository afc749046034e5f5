"""``robconf import`` (CSV, MATLAB .mat, ROS bags -> log) and ``robconf export`` (group -> CSV/JSON)."""

from __future__ import annotations

import sys
from typing import Annotated

import typer

from ..options import JsonOpt, LogArg, QuietOpt, RequiredOutputOpt
from ..output import emit, parse_key_values, progress


def _floats(items: dict[str, str], option: str) -> dict[str, float]:
    from robconf.exceptions import UsageError

    out = {}
    for key, value in items.items():
        try:
            out[key] = float(value)
        except ValueError:
            raise UsageError(f"{option} {key}={value}: the factor must be a number", option,
                             "e.g. --scale Fz=-1") from None
    return out


def _option(flag: str, metavar: str, text: str) -> typer.models.OptionInfo:
    return typer.Option(flag, metavar=metavar, help=text)


Sources = Annotated[list[str], typer.Argument(
    help="CSV files, MATLAB .mat files, ROS 1 .bag files, ROS 2 bag folders.", metavar="SRC...")]
StreamOpt = Annotated[list[str] | None, _option(
    "--stream", "NAME", "Stream name of each source, in order (repeat once per source). Default: the file name.")]
TimeColumnOpt = Annotated[str | None, _option(
    "--time-column", "COLUMN",
    "CSV column / MATLAB variable holding time in seconds (default: one named time, t, timestamp).")]
RateOpt = Annotated[float | None, _option(
    "--rate", "HZ", "Samples per second, for sources without a time column (time from 0 s).")]
RecordOpt = Annotated[int | None, _option(
    "--record", "I", "Element of a MATLAB struct array to import, 0-based (MATLAB s(1) is 0).")]
TimeAxisOpt = Annotated[str, _option(
    "--time-axis", "rows|columns|auto", "MATLAB matrices: samples along 'rows', 'columns' (k x T), or 'auto'.")]
TopicOpt = Annotated[list[str] | None, _option(
    "--topic", "TOPIC[=STREAM]",
    "ROS topic to import, TOPIC or TOPIC=STREAM (repeatable; default: every numeric topic).")]
UnitOpt = Annotated[list[str] | None, _option(
    "--unit", "SIG=UNIT", "Unit of a signal, SIG=UNIT or STREAM/SIG=UNIT; time=ms converts a time recorded in ms.")]
ScaleOpt = Annotated[list[str] | None, _option(
    "--scale", "SIG=FACTOR",
    "Multiply a signal, SIG=FACTOR, STREAM/SIG=FACTOR or SIG[i]=FACTOR (e.g. Fz=-1 for grip force).")]
MetaOpt = Annotated[list[str] | None, _option(
    "--meta", "KEY=VALUE", "Recording metadata for /meta, KEY=VALUE (subject, session, ...; repeatable).")]
ImportFormatOpt = Annotated[str | None, _option(
    "--format", "csv|mat|bag", "Format of every source: csv, mat or bag (default: by extension and content).")]
GroupOpt = Annotated[str, typer.Option(
    "--group", "-g", metavar="GROUP",
    help="Group to export: confidence, reactions, roles, roles/changes, a stream name or streams/NAME.")]
ExportFormatOpt = Annotated[str | None, _option(
    "--format", "csv|json", "csv or json (default: by the extension of -o, else csv).")]


def import_(
    sources: Sources,
    output: RequiredOutputOpt,
    stream: StreamOpt = None,
    time_column: TimeColumnOpt = None,
    rate: RateOpt = None,
    record: RecordOpt = None,
    time_axis: TimeAxisOpt = "auto",
    topic: TopicOpt = None,
    unit: UnitOpt = None,
    scale: ScaleOpt = None,
    meta: MetaOpt = None,
    fmt: ImportFormatOpt = None,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
) -> None:
    """Import lab recordings (CSV, MATLAB .mat, ROS 1/2 bags) into one robconf log, one stream per source.

    An output name with {record} (-o 'demo_{record}.h5') writes one log per record of a
    MATLAB struct array.

    Example: robconf import Wrench_giver_saved.csv Wrench_taker_saved.csv --stream giver
    --stream taker --rate 120 --scale Fz=-1 --unit Fz=N -o handover.h5
    """
    from robconf.importers import ImportOptions, import_sources

    options = ImportOptions(
        streams=list(stream or []),
        time_column=time_column,
        rate=rate,
        record=record,
        time_axis=time_axis,
        topics=list(topic or []),
        units=parse_key_values(unit or [], "--unit"),
        scale=_floats(parse_key_values(scale or [], "--scale"), "--scale"),
        meta=parse_key_values(meta or [], "--meta"),
        format=fmt,
    )
    with progress("importing", quiet=quiet) as report:
        summary = import_sources(sources, output, options, command=["robconf", *sys.argv[1:]], progress=report)
    emit(summary, lambda c: _render_import(c, summary), json_out=json_out, quiet=quiet, output=output)


def _render_import(console, summary) -> None:
    if "logs" in summary:  # one log per record
        for log in summary["logs"]:
            _render_import(console, log)
        return
    from rich.markup import escape

    print_ = lambda text: console.print(escape(text))  # noqa: E731  (units such as [m] are not markup)
    print_(f"wrote {summary['output']}: {len(summary['streams'])} stream(s)")
    for name, s in summary["streams"].items():
        rate = f"{s['rate_hz']:.6g} Hz" if s["rate_hz"] else "1 sample"
        print_(f"  {name} <- {s['source']}: {s['samples']} samples, {rate}, {s['duration_s']:.6g} s")
        for sig, info in s["signals"].items():
            unit = f" [{info['unit']}]" if info["unit"] else ""
            print_(f"    {sig}: {tuple(info['shape'])}{unit}")
        for note in s["notes"]:
            print_(f"    note: {note}")
        for item in s["skipped"]:
            print_(f"    skipped {item['what']}: {item['why']}")


def export(
    log: LogArg,
    group: GroupOpt,
    output: RequiredOutputOpt,
    fmt: ExportFormatOpt = None,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
) -> None:
    """Export one group of a log as CSV or JSON for spreadsheets and statistics packages.

    Time series become columns (a vector dataset as name[0], name[1], ...), tables become
    rows; provenance goes in '#' header lines (CSV) or a "provenance" field (JSON).

    Example: robconf export scored.h5 --group confidence --format csv -o confidence.csv
    """
    from robconf.export import export_group

    summary = export_group(log, group, output, fmt=fmt)
    emit(
        summary,
        lambda c: c.print(
            f"wrote {summary['output']}: {summary['kind']} {summary['group']}, {summary['rows']} rows, "
            f"{len(summary['columns'])} columns ({summary['format']})"
            + ("".join(f"\n  not in the CSV: {n}" for n in summary.get("left_out", [])))
        ),
        json_out=json_out,
        quiet=quiet,
        output=output,
    )


def register(app: typer.Typer) -> None:
    app.command("import")(import_)
    app.command("export")(export)
