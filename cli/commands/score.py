"""``robconf score``: the robot's confidence in its human co-worker from a task spec (docs/method.md §4)."""

from __future__ import annotations

from typing import Annotated

import typer

from robconf._docs import cli_help

from ..options import InPlaceOpt, JsonOpt, OutputOpt, PlotOpt, QuietOpt, TaskOpt
from ..output import emit, fmt, output_of, table


def _thresholds(text: str | None) -> list[float] | None:
    """``--below 0.3,0.5`` as numbers (their range is the step's to check)."""
    from robconf.exceptions import ParameterError

    if text is None:
        return None
    try:
        return [float(p) for p in text.split(",") if p.strip()]
    except ValueError:
        raise ParameterError("thresholds", "comma-separated confidence values, e.g. 0.3,0.5", text, "score") from None


def score(
    log: Annotated[str | None, typer.Argument(help="Input robconf log (HDF5); '-' reads it from stdin.",
                                                 metavar="LOG", show_default=False)] = None,
    output: OutputOpt = None,
    task: TaskOpt = None,
    plot: PlotOpt = None,
    thresholds: Annotated[str | None, typer.Option(
        "--below",
        help="Report the time with C below each of these (comma-separated). Default: 0.3, 0.5 and c_thresh.")] = None,
    drop_below: Annotated[float | None, typer.Option(
        "--drop-below",
        help="A marked drop is a run of steps with C below this. Default: roles.c_thresh of the spec.")] = None,
    max_steps: Annotated[int | None, typer.Option(
        "--max-steps", help=cli_help("max_steps"))] = None,
    in_place: InPlaceOpt = False,
    stream: Annotated[bool, typer.Option(
        "--stream", help="Online: read samples as JSON lines on stdin, print one JSON line per update step "
                         "(needs --task; no LOG or -o).")] = False,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
) -> None:
    """Score the robot's confidence in its human co-worker: φ per task component, C and loss.

    The task spec is --task, else the one the log carries (/meta task_spec), else the bundled
    configs/<scenario>.yaml named by /meta scenario. Writes /confidence (time, C, phi,
    critical, loss, enabled, observations, quality) with the spec text in its provenance, and
    prints mean and minimum confidence, time below thresholds and, for each marked drop, the
    component most responsible.

    Example: robconf score run.h5 --task configs/anbot-blasting.yaml -o scored.h5 --plot conf.png
    """
    from robconf.exceptions import UsageError

    if stream:  # the online scorer (robconf.scoring.online), wired in cli/score_stream.py
        from ..score_stream import score_stream

        return score_stream(task, quiet=quiet, LOG=log, **{"-o": output, "--plot": plot, "--below": thresholds,
                                                          "--drop-below": drop_below, "--in-place": in_place,
                                                          "--json": json_out})
    if log is None:
        raise UsageError("missing LOG", "robconf score", "give the log to score (or --stream)")
    output = output_of(log, output, in_place, "robconf score")
    if plot is not None and str(plot) == "-":
        raise UsageError("--plot cannot go to stdout", "--plot")
    from robconf.base import run_step
    from robconf.scoring.confidence import ConfidenceResult, Score

    step = Score(task=task, thresholds=_thresholds(thresholds), drop_below=drop_below, max_steps=max_steps)
    result = run_step(step, log, output, in_place=in_place, plot=plot)
    assert isinstance(result, ConfidenceResult)
    spec = result.spec
    summary = {"input": log, "output": output, **result.summary()}
    if plot is not None:
        summary["figure"] = str(plot)
    drop = summary["drop_below"]

    def render(console) -> None:
        console.print(f"{log} scored with {spec.source} (task {spec.task}): {summary['steps']} steps of "
                      f"{spec.t_step:g} s -> {output}")
        console.print(f"confidence: mean {summary['mean_C']:.3f}, minimum {summary['min_C']:.3f} at "
                      f"{summary['t_min_C']:.1f} s, final {summary['final_C']:.3f}")
        console.print("time with C below " + "; ".join(
            f"{thr}: {v['seconds']:.1f} s ({100 * v['fraction']:.1f} %)" for thr, v in summary["below"].items()))
        rows = [(n, "yes" if c["critical"] else "no", c["mean_phi"], c["min_phi"], c["mean_loss"])
                for n, c in summary["components"].items()]
        console.print(table("components", ["component", "critical", "mean φ", "min φ", "mean loss"], rows))
        if summary["drops"]:
            columns = ["start s", "end s", "min C", "at s", "most responsible", "loss"]
            console.print(table(f"drops below {drop:g}", columns,
                                [(d["start"], d["end"], d["min_C"], d["t_min"], d["component"], d["loss"])
                                 for d in summary["drops"]]))
        else:
            console.print(f"no drop below {fmt(drop)}")
        dropped = {k: v for k, v in summary["quality"].items() if v}
        if dropped:
            console.print("dropouts (steps with NaN observations): "
                          + ", ".join(f"{k} {v}" for k, v in dropped.items()))
        if "figure" in summary:
            console.print(f"figure: {summary['figure']}")

    emit(summary, render, json_out=json_out, quiet=quiet, output=output)


def register(app: typer.Typer) -> None:
    app.command("score")(score)
