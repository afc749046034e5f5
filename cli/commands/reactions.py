"""``robconf detect-reactions``: the human's reactions in the grasp force (docs/method.md §6)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, cast

import typer

from robconf._docs import cli_help

from ..options import (
    CalibrationOpt,
    InPlaceOpt,
    JsonOpt,
    LogArg,
    PlotOpt,
    QuietOpt,
    RequiredOutputOpt,
    VerboseOpt,
    given,
)
from ..output import emit, fmt, table


def _window(text: str | None) -> tuple[float, float] | None:
    """``T0:T1`` -> ``(t0, t1)``; the step checks that t0 < t1."""
    from robconf.exceptions import UsageError

    if text is None:
        return None
    try:
        a, b = (float(p) for p in text.split(":"))
    except ValueError:
        raise UsageError(f"--plot-window expects T0:T1, got {text!r}", "--plot-window",
                         "e.g. --plot-window 14:18") from None
    return a, b


def detect_reactions(
    log: LogArg,
    output: RequiredOutputOpt,
    signal: Annotated[str | None, typer.Option(
        "--signal",
        help=cli_help("signal"),
    )] = None,
    human_force: Annotated[str | None, typer.Option(
        "--human-force",
        help=cli_help("human_force"),
    )] = None,
    robot_force: Annotated[str | None, typer.Option(
        "--robot-force",
        help=cli_help("robot_force"),
    )] = None,
    invert: Annotated[bool, typer.Option(
        "--invert", help=cli_help("invert"))] = False,
    causal: Annotated[bool, typer.Option(
        "--causal", help=cli_help("causal"))] = False,
    releases: Annotated[bool, typer.Option(
        "--releases", help=cli_help("releases"))] = False,
    release_pct: Annotated[float | None, typer.Option(
        "--release-pct", help=cli_help("release_pct"))] = None,
    k: Annotated[float | None, typer.Option(
        "--k", help=cli_help("k"))] = None,
    noise: Annotated[float | None, typer.Option(
        "--noise", help=cli_help("noise"))] = None,
    threshold: Annotated[float | None, typer.Option(
        "--threshold", help=cli_help("threshold"))] = None,
    min_snr: Annotated[float | None, typer.Option(
        "--min-snr", help=cli_help("min_snr"),
    )] = None,
    min_increase: Annotated[float | None, typer.Option(
        "--min-increase", help=cli_help("min_increase"))] = None,
    min_increase_pct: Annotated[float | None, typer.Option(
        "--min-increase-pct", help=cli_help("min_increase_pct"))] = None,
    max_latency: Annotated[float | None, typer.Option(
        "--max-latency",
        help=cli_help("max_latency"),
    )] = None,
    baseline_window: Annotated[float | None, typer.Option(
        "--baseline-window", help=cli_help("baseline_window"))] = None,
    cutoff: Annotated[float | None, typer.Option("--cutoff", help=cli_help("cutoff"))] = None,
    min_duration: Annotated[float | None, typer.Option(
        "--min-duration", help=cli_help("min_duration"))] = None,
    calibration: CalibrationOpt = None,
    score: Annotated[bool, typer.Option(
        "--score", help=cli_help("score"))] = False,
    truth: Annotated[str | None, typer.Option(
        "--truth", help=cli_help("truth"))] = None,
    tolerance: Annotated[float | None, typer.Option(
        "--tolerance", help=cli_help("tolerance"))] = None,
    plot: PlotOpt = None,
    plot_window: Annotated[str | None, typer.Option(
        "--plot-window", help="Magnify T0:T1 seconds in the figure (like Fig 3.14b).")] = None,
    in_place: InPlaceOpt = False,
    verbose: VerboseOpt = False,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
) -> None:
    """Find the human's reactions in the grasp force and say what caused them.

    Filters F_G, tracks a moving baseline, marks onsets where F_G rises above it by the
    threshold (k x noise SD, or --threshold) and by at least the minimum increase (from rest:
    10 % of the record's robust force range; from a held force: --min-increase-pct of it),
    puts each onset where the force leaves its pre-event level (the trough when it dips
    first), ends an event when the force has fallen by --release-pct of its increase, and
    classifies it: within --max-latency before the onset the first change
    decides, 'unexpected' for the robot signal, 'human_initiated' for F_H, else 'unknown'.
    Writes the /reactions table and prints a summary per kind like thesis Table 3.7.
    The noise is estimated from the first differences (slow task force is not noise) or set
    with --noise; --verbose prints every threshold. --truth scores against your own labels.

    Example: robconf simulate grasp-reaction -o gr.h5 --seed 1 --duration 60 &&
    robconf detect-reactions gr.h5 -o out.h5 --score --plot reactions.png
    """
    from robconf.base import run_step
    from robconf.reactions import DetectReactions, Reactions

    step = DetectReactions(
        invert=invert, causal=causal, releases=releases, score=score,
        **given(signal=signal, human_force=human_force, robot_force=robot_force, release_pct=release_pct, k=k,
                noise=noise, threshold=threshold, min_snr=min_snr, truth=truth,
                min_increase=min_increase, min_increase_pct=min_increase_pct, max_latency=max_latency,
                baseline_window=baseline_window, cutoff=cutoff, min_duration=min_duration, calibration=calibration,
                tolerance=tolerance, plot_window=_window(plot_window)),
    )
    result = cast(Reactions, run_step(step, log, output, in_place=in_place, plot=plot))
    from robconf.plotting import sibling_figure

    relation = sibling_figure(plot, "fg-fh") if plot is not None else None
    sources, figures = result.sources, [str(p) for p in (plot, relation) if p is not None and Path(p).exists()]
    summary = {"input": log, "output": output, **result.summary(), "figures": figures}
    events, scores = summary["events"], summary["score"]

    def render(console) -> None:
        th = summary["thresholds"]
        u = f" {result.unit}" if result.unit else ""
        console.print(f"{log}: {sources['signal']} ({sources['signal_source']}), {th['samples']} samples at "
                      f"{th['rate_hz']:.4g} Hz, noise SD {th['noise_sd']:.3g}{u}")
        console.print(f"  F_H: {sources['human_force'] or '-'} ({sources['human_force_source']}); "
                      f"F_R: {sources['robot_force'] or '-'} ({sources['robot_force_source']})")
        if verbose:
            console.print(table("parameters and thresholds used", ["name", "value"],
                                [(key, _text(value)) for key, value in th.items()]))
        for note in summary["notes"]:
            if note != "no reaction found":  # said once, below
                console.print(f"note: {note}")
        if not events:
            from robconf.reactions import nothing_found

            console.print(nothing_found(th, lambda name: "--" + name.replace("_", "-")))
        else:
            cols = ["onset (s)", "kind", "dir", "base", "peak", "incr.", "%", "latency (s)", "rise (s)", "end (s)"]
            show = events if verbose or len(events) <= 30 else events[:30]
            rows = [(e["onset"], e["kind"], e["direction"], e["baseline"], e["peak"], e["increase"], e["increase_pct"],
                     e["latency"], e["rise_time"], e["end"]) for e in show]
            console.print(table(f"reactions ({len(events)})"
                                + ("" if len(show) == len(events) else ", first 30; --verbose for all"), cols, rows))
            srows = [(s["kind"], s["count"], _pm(s["increase_mean"], s["increase_sd"]),
                      _pm(s["increase_pct_mean"], s["increase_pct_sd"]), _pm(s["latency_mean"], s["latency_sd"]),
                      _pm(s["human_latency_mean"], s["human_latency_sd"]),
                      _pm(s["rise_time_mean"], s["rise_time_sd"])) for s in summary["summary"]]
            console.print(table("summary (thesis Table 3.7; mean ± SD)",
                                ["kind", "n", f"increase{u}", "increase %", "after F_R (s)", "after F_H (s)",
                                 "rise (s)"], srows))
        if scores is not None:
            console.print(
                f"score vs {truth or '/truth'} (±{scores['tolerance_s'] * 1000:.0f} ms): "
                f"precision {fmt(scores['precision'])}, "
                f"recall {fmt(scores['recall'])}, onset error {fmt(scores['onset_error_abs_mean_s'])} s mean |.|, "
                f"max {fmt(scores['onset_error_abs_max_s'])} s, kind accuracy {fmt(scores['kind_accuracy'])}")
            for name, pk in scores["per_kind"].items():
                console.print(f"  {name}: {pk['true']} true, {pk['detected']} detected, "
                              f"precision {fmt(pk['precision'])}, recall {fmt(pk['recall'])}")
        console.print(f"wrote {output}: /reactions ({len(events)} rows)")
        for f in figures:
            console.print(f"wrote {f}")

    emit(summary, render, json_out=json_out, quiet=quiet, output=output)


def _pm(mean: float, sd: float) -> str:
    if mean != mean:
        return "-"
    return f"{mean:.3g}" + (f" ± {sd:.2g}" if sd == sd else "")


def _text(value) -> str:
    if isinstance(value, dict):
        return ", ".join(f"{k}={_text(v)}" for k, v in value.items())
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_text(v) for v in value) + "]"
    return fmt(value) if not isinstance(value, bool) else str(value)


def register(app: typer.Typer) -> None:
    app.command("detect-reactions")(detect_reactions)
