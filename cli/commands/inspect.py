"""``robconf inspect`` and ``robconf validate``."""

from __future__ import annotations

import typer

from ..options import JsonOpt, LogArg, QuietOpt
from ..output import emit, printable


def inspect(log: LogArg, json_out: JsonOpt = False, quiet: QuietOpt = False) -> None:
    """Show what is in a log: streams (rate, duration, signals), result groups, provenance;
    frozen and stuck signals are warned about (exit 0).

    Example: robconf inspect sample_logs/anbot-blasting-normal.h5
    """
    from robconf.describe import describe_log
    from robconf.io import open_log

    with open_log(log) as reader:
        desc = describe_log(reader)
    emit(desc, lambda c: _render(c, desc), json_out=json_out, quiet=quiet)


def _render(console, desc) -> None:
    from rich.markup import escape as _escape_markup
    from rich.tree import Tree

    def escape(text):  # neither rich markup nor terminal control characters from the file
        return _escape_markup(printable(text))

    health = {w["signal"]: w["kind"] for w in desc["warnings"]}
    tree = Tree(f"[bold]{escape(desc['file'])}[/] ({desc['format']} v{desc['format_version']})")
    if desc["meta"]:
        meta = tree.add("meta")
        for key, value in desc["meta"].items():
            text = str(value)
            meta.add(escape(f"{key}: {text if len(text) < 70 else text[:67] + '...'}"))
    streams = tree.add("streams")
    for name, s in desc["streams"].items():
        rate = f"{s['rate_hz']:.4g} Hz" if s["rate_hz"] else "1 sample"
        node = streams.add(f"[bold]{escape(name)}[/]: {s['samples']} samples, {rate}, {s['duration_s']:.3f} s")
        for sig, info in s["signals"].items():
            unit = f" [{info['unit']}]" if info["unit"] else ""
            flag = health.get(f"{name}/{sig}")
            node.add(escape(f"{sig}: {tuple(info['shape'])} {info['dtype']}{unit}")
                     + (f"  [bold yellow]{flag}[/]" if flag else ""))
    for path, group in desc["groups"].items():
        label = path
        prov = group.get("provenance")
        if prov:
            label += f"  (robconf {prov.get('robconf_version')}, {prov.get('created')})"
        node = tree.add(escape(label))
        if "table_columns" in group:
            node.add(escape("table: " + ", ".join(group["table_columns"])))
        for name, info in group["datasets"].items():
            if "table_columns" not in group:
                node.add(escape(f"{name}: {tuple(info['shape'])} {info['dtype']}"))
    console.print(tree)


def validate(log: LogArg, json_out: JsonOpt = False, quiet: QuietOpt = False) -> None:
    """Check that a log is a well-formed robconf log; exit 3 naming the first problem if not.

    Frozen signals (every sample the same) and stuck ones (fewer than 20 distinct values over
    more than 1000 samples) are warnings: the log is still valid (exit 0).

    Example: robconf validate run.h5 && echo ok
    """
    from robconf.describe import validate_log
    from robconf.io import open_log

    with open_log(log) as reader:
        report = validate_log(reader)
    emit(
        report,
        lambda c: c.print(
            f"{report['file']}: valid robconf log ({report['streams']} streams, "
            f"{report['result_groups']} result groups, {report['tables']} tables"
            + (f"; {len(report['warnings'])} signal warning(s))" if report["warnings"] else ")")
        ),
        json_out=json_out,
        quiet=quiet,
    )


def register(app: typer.Typer) -> None:
    app.command("inspect")(inspect)
    app.command("validate")(validate)
