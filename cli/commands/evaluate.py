"""``robconf evaluate LOG...``: role changes against the truth (docs/method.md §13)."""

from __future__ import annotations

from typing import Annotated

import typer

from ..options import JsonOpt, QuietOpt

LogsArg = Annotated[list[str], typer.Argument(help="Logs written by robconf roles (with /roles).", metavar="LOG...")]


def evaluate(
    logs: LogsArg,
    truth: Annotated[str | None, typer.Option(
        "--truth", help="Labels CSV (log,start,end,kind) instead of each log's /truth episodes.")] = None,
    within: Annotated[float | None, typer.Option(
        "--within", help="An episode is caught when the robot leads within S seconds of its start (default 5).",
        metavar="S")] = None,
    output: Annotated[str | None, typer.Option(
        "--output", "-o", help="Write the per-log table as CSV.", metavar="TABLE.csv")] = None,
    episodes_out: Annotated[str | None, typer.Option(
        "--episodes", help="Write the per-episode table as CSV.", metavar="EPISODES.csv")] = None,
    plot: Annotated[str | None, typer.Option(
        "--plot", help="Figure (PNG, SVG or PDF by extension): a timeline per log.", metavar="FIG")] = None,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
) -> None:
    """Count false take-overs, caught and missed episodes, latencies, hand-back delays and
    robot-control time in and outside the episodes, per log and overall.

    Episodes come from /truth (misbehaviour, stray, faults of simulated logs) or from --truth.

    Example: robconf evaluate logs/*-roles.h5 --within 5 -o eval.csv --plot eval.png
    """
    from robconf.evaluation import evaluate as run
    from robconf.io import check_output_path
    from robconf.plotting import check_figure_path

    from ..output import emit, fmt, table

    for path in (output, episodes_out):
        if path is not None:
            check_output_path(path, logs)
    if plot is not None:
        check_figure_path(plot)
    result = run(logs, truth=truth, **({} if within is None else {"within": within}))
    if output is not None:
        result.to_csv(output)
    if episodes_out is not None:
        result.to_csv(episodes_out, per="episode")
    if plot is not None:
        result.plot(plot)
    summary = {**result.summary(), "output": output, "episodes_output": episodes_out, "plot": plot}

    def render(console) -> None:
        columns = ["log", "episodes", "caught", "missed", "false_takeovers", "latency_mean", "latency_max",
                   "handback_delay_mean", "robot_time_in", "robot_time_out"]
        console.print(table(f"role changes against episodes (caught within {result.within:g} s)", columns,
                            [[fmt(row[c]) for c in columns] for row in result.logs]))
        o = result.overall
        console.print(f"overall: {o['caught']}/{o['episodes']} episodes caught, {o['missed']} missed, "
                      f"{o['false_takeovers']} false take-overs in {o['logs_with_false_takeovers']} of "
                      f"{o['logs']} logs; latency mean {fmt(o['latency_mean'])} s, max {fmt(o['latency_max'])} s")
        for path in (output, episodes_out, plot):
            if path is not None:
                console.print(f"wrote {path}")

    emit(summary, render, json_out=json_out, quiet=quiet)


def register(app: typer.Typer) -> None:
    app.command("evaluate")(evaluate)
