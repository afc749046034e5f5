"""``robconf report LOG... -o report.html``: one self-contained HTML file over some logs (docs/method.md §11)."""

from __future__ import annotations

from typing import Annotated

import typer

from ..options import JsonOpt, QuietOpt

LogsArg = Annotated[list[str], typer.Argument(help="robconf logs (HDF5); a file that is not one is noted and skipped.",
                                              metavar="LOG...")]
ReportOutOpt = Annotated[str, typer.Option("--output", "-o", help="The HTML file to write.", metavar="OUT")]
TitleOpt = Annotated[str | None, typer.Option("--title", help="The page title (default: robconf report).")]


def report(
    logs: LogsArg,
    output: ReportOutOpt,
    title: TitleOpt = None,
    study: Annotated[str | None, typer.Option("--study", help="A robconf study folder: its page first.")] = None,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
) -> None:
    """Write one HTML report over the logs: metadata, provenance, streams, every result group
    with its figures and tables, and a summary table across logs when there are several.

    The file embeds its figures and loads nothing from the network: send it, open it offline
    or print it.

    Example: robconf report run1-roles.h5 run2-roles.h5 -o report.html --title "Pilot study"
    """
    from robconf.report import write_report

    from ..output import emit

    result = write_report(logs, output, title=title, study=study)
    summary = {**result.summary(), "output": output}

    def render(console) -> None:
        for note in result.notes:
            console.print(f"note: {note}")
        console.print(f"wrote {output} ({len(result.logs)} log(s), {summary['bytes'] / 1e6:.1f} MB"
                      + (f", {len(result.skipped)} input(s) not a log" if result.skipped else "") + ")")

    emit(summary, render, json_out=json_out, quiet=quiet)


def register(root: typer.Typer) -> None:
    root.command("report")(report)
