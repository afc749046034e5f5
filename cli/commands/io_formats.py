"""``robconf import`` (CSV, MATLAB .mat, XDF, .npz, ROS bags -> log) and ``robconf export`` (group -> CSV/JSON)."""

from __future__ import annotations

import sys
from typing import Annotated

import typer

from ..options import JsonOpt, LogArg, QuietOpt, RequiredOutputOpt
from ..output import emit, parse_key_values, progress


def _floats(items: dict[str, str], field: str) -> dict[str, float]:
    from robconf.importers.errors import OptionError

    out = {}
    for key, value in items.items():
        try:
            out[key] = float(value)
        except ValueError:
            raise OptionError(field, f"{{{field}}} {key}={value}: the factor must be a number",
                              hint="e.g. Fz=-1") from None
    return out


def _option(flag: str, metavar: str, text: str) -> typer.models.OptionInfo:
    return typer.Option(flag, metavar=metavar, help=text)


Sources = Annotated[list[str], typer.Argument(
    help="CSV, MATLAB .mat, XDF, .npz/.npy files, ROS 1 .bag files, ROS 2 bag folders (sqlite3 or MCAP).",
    metavar="SRC...")]
OutputOpt = Annotated[str | None, typer.Option(
    "--output", "-o", metavar="OUT",
    help="Output log; '-' writes it to stdout; 'name_{record}.h5' writes one log per MATLAB record.")]
ListOpt = Annotated[bool, typer.Option(
    "--list", help="Show what the sources hold (variables, records, fields, shapes; streams; topics) and stop.")]
StreamOpt = Annotated[list[str] | None, _option(
    "--stream", "NAME|NAME=FIELD[a:b]",
    "Stream name of each source, in order (repeat once per source; default: the file name). "
    "NAME=FIELD[a:b] instead cuts stream NAME from elements a..b-1 of signal FIELD (0-based, b excluded; "
    "repeat: one file gives several streams, e.g. --stream active=X[0:13] --stream passive=X[13:26]).")]
TimeColumnOpt = Annotated[str | None, _option(
    "--time-column", "COLUMN",
    "CSV column / MATLAB or .npz variable holding time in seconds (default: one named time, t, timestamp).")]
RateOpt = Annotated[float | None, _option(
    "--rate", "HZ", "Samples per second, for sources without a time base (time from 0 s).")]
RecordOpt = Annotated[int | None, _option(
    "--record", "I", "Element of a MATLAB struct or cell array of records, 0-based (MATLAB s(1) is 0).")]
TimeAxisOpt = Annotated[str, _option(
    "--time-axis", "rows|columns|auto", "MATLAB matrices: samples along 'rows', 'columns' (k x T), or 'auto'.")]
TimeFieldOpt = Annotated[str | None, _option(
    "--time-field", "FIELD", "MATLAB: field or variable holding each record's time vector in seconds (e.g. t).")]
DtFieldOpt = Annotated[str | None, _option(
    "--dt-field", "FIELD", "MATLAB: field or variable holding each record's sample time in seconds (e.g. dt).")]
RowsOpt = Annotated[list[str] | None, _option(
    "--rows", "FIELD:NAMES",
    "Name the rows of a matrix: FIELD:pos=0:3,F=7:10 (0-based ranges, end excluded, one vector signal each; "
    "name=i one row; x,y,z one signal per row, in order). Repeat once per matrix. Without FIELD: the one "
    "matrix of a MATLAB file.")]
RenameOpt = Annotated[list[str] | None, _option(
    "--rename", "OLD=NEW", "Rename a signal, OLD=NEW or STREAM/OLD=NEW (after --stream and --rows; repeatable).")]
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
    "--format", "FORMAT",
    "Format of every source: csv, mat, bag, xdf, npz or npy (default: by extension and content).")]
SyncOpt = Annotated[bool, typer.Option(
    "--synchronize-clocks/--no-synchronize-clocks",
    help="XDF: apply the recorded clock offsets, so every stream is on the recording computer's clock.")]
DejitterOpt = Annotated[bool, typer.Option(
    "--dejitter-timestamps/--no-dejitter-timestamps",
    help="XDF: smooth the time stamps of regularly sampled streams (a linear fit per segment).")]
GroupOpt = Annotated[str, typer.Option(
    "--group", "-g", metavar="GROUP",
    help="Group to export: confidence, reactions, roles, roles/changes, a stream name or streams/NAME.")]
ExportFormatOpt = Annotated[str | None, _option(
    "--format", "csv|json", "csv or json (default: by the extension of -o, else csv).")]


def import_(
    sources: Sources,
    output: OutputOpt = None,
    list_contents: ListOpt = False,
    streams: StreamOpt = None,
    time_column: TimeColumnOpt = None,
    rate: RateOpt = None,
    record: RecordOpt = None,
    time_axis: TimeAxisOpt = "auto",
    time_field: TimeFieldOpt = None,
    dt_field: DtFieldOpt = None,
    rows: RowsOpt = None,
    rename: RenameOpt = None,
    topics: TopicOpt = None,
    units: UnitOpt = None,
    scale: ScaleOpt = None,
    meta: MetaOpt = None,
    format: ImportFormatOpt = None,  # noqa: A002 - the ImportOptions field of that name
    synchronize_clocks: SyncOpt = True,
    dejitter_timestamps: DejitterOpt = True,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
) -> None:
    """Import lab recordings (CSV, MATLAB .mat, XDF, .npz, ROS 1/2 bags) into one robconf log.

    Each source becomes a stream (a bag one per topic, an XDF file one per LSL stream, its
    marker streams the table /events). An output name with {record} (-o 'demo_{record}.h5')
    writes one log per record of a MATLAB struct or cell array. --list shows what a file holds.

    Example: robconf import demos.mat --rows 'pos=0:3,F=6:9' --dt-field dt -o 'demo_{record}.h5'

    Example: robconf import rim.mat --stream robot --rows X:pos=0:3,F=7:10 --rows X_dot:vel=0:3 -o 'rim_{record}.h5'
    """
    from robconf.exceptions import UsageError
    from robconf.importers import ImportOptions, import_sources
    from robconf.importers.errors import OptionError, SourceError
    from robconf.importers.listing import describe_sources

    try:
        options = ImportOptions(
            streams=list(streams or []), time_column=time_column, rate=rate, record=record, time_axis=time_axis,
            time_field=time_field, dt_field=dt_field, rows=list(rows or []), topics=list(topics or []),
            rename=parse_key_values(rename or [], "--rename"),
            units=parse_key_values(units or [], "--unit"),
            scale=_floats(parse_key_values(scale or [], "--scale"), "scale"),
            meta=parse_key_values(meta or [], "--meta"), format=format,
            synchronize_clocks=synchronize_clocks, dejitter_timestamps=dejitter_timestamps,
        )
        if list_contents:
            listing = describe_sources(sources, options)
            emit(listing, lambda c: _render_listing(c, listing), json_out=json_out, quiet=quiet)
            return
        if output is None:
            raise UsageError("missing output file", "robconf import",
                             "give -o LOG.h5, or --list to see what a file holds")
        with progress("importing", quiet=quiet) as report:
            summary = import_sources(sources, output, options, command=["robconf", *sys.argv[1:]], progress=report)
    except (OptionError, SourceError) as exc:
        raise exc.with_names(_flags(import_)) from None
    emit(summary, lambda c: _render_import(c, summary), json_out=json_out, quiet=quiet, output=output)


def _flags(command) -> dict[str, str]:
    """Python name -> first flag of every option of a command (the names errors use)."""
    import typing

    out = {}
    for name, hint in typing.get_type_hints(command, include_extras=True).items():
        for info in getattr(hint, "__metadata__", ()):
            decls = [getattr(info, "default", None), *(getattr(info, "param_decls", None) or ())]
            flag = next((d for d in decls if isinstance(d, str) and d.startswith("--")), None)
            if flag:
                out[name] = flag.split("/")[0]
    return out


def _render_listing(console, listing) -> None:
    from rich.markup import escape

    for source in listing["sources"]:
        console.print(escape(f"{source['source']} ({source['format']})"))
        for item in source["items"]:
            console.print(escape("  " * (1 + item.get("depth", 0)) + f"{item['name']}: {item['kind']}"))


def _render_import(console, summary) -> None:
    if "logs" in summary:  # one log per record
        for log in summary["logs"]:
            _render_import(console, log)
        durations = [", ".join(f"{s['duration_s']:.4g} s" for s in log["streams"].values()) for log in summary["logs"]]
        console.print(f"{len(durations)} logs, one per record; durations: "
                      + "; ".join(f"record {i}: {d}" for i, d in zip(summary["records"], durations)))
        return
    from rich.markup import escape

    print_ = lambda text: console.print(escape(text))  # noqa: E731  (units such as [m] are not markup)
    tables = summary.get("tables", {})
    print_(f"wrote {summary['output']}: {len(summary['streams'])} stream(s)"
           + "".join(f", table /{name} ({t['rows']} rows)" for name, t in tables.items()))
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
