"""``robconf roles``: suggest role-change points from confidence (docs/method.md §5)."""

from __future__ import annotations

from typing import Annotated

import typer

from ..options import InPlaceOpt, JsonOpt, OutputOpt, PlotOpt, QuietOpt, TaskOpt
from ..output import emit, output_of, table

LogsArg = Annotated[list[str], typer.Argument(
    help="Input robconf log (HDF5) with /confidence; '-' reads it from stdin. Several logs with --sweep.",
    metavar="LOG...")]


def _omega_max(text: str | None) -> list[float] | None:
    """``--omega-max 100,100,100`` as numbers (how many and their range are the step's to check)."""
    from robconf.exceptions import ParameterError

    if text is None:
        return None
    try:
        return [float(p) for p in text.split(",")]
    except ValueError:
        raise ParameterError("omega_max", "three numbers a,b,c (ω1,ω2,ω3), e.g. 100,100,100", text, "roles") from None


def roles(
    logs: LogsArg,
    output: OutputOpt = None,
    plot: PlotOpt = None,
    task: TaskOpt = None,
    t_horizon: Annotated[float | None, typer.Option("--t-horizon", help="Window t_H, s (≥ 3·t_step).")] = None,
    c_thresh: Annotated[float | None, typer.Option("--c-thresh", help="C̄_thresh in (0, 1).")] = None,
    risk: Annotated[str | None, typer.Option(
        "--risk", help="c_thresh preset: low 0.2, moderate 0.4, high 0.6, severe 0.8.")] = None,
    omega_max: Annotated[str | None, typer.Option("--omega-max", help="ω1,ω2,ω3 maxima, e.g. 100,100,100.")] = None,
    sensitivity_rate: Annotated[float | None, typer.Option(
        "--sensitivity-rate", help="λ_Ċ, 1/s (ω2 at half maximum).")] = None,
    sensitivity_accel: Annotated[float | None, typer.Option(
        "--sensitivity-accel", help="λ_C̈, 1/s² (ω1 at half maximum).")] = None,
    hysteresis: Annotated[float | None, typer.Option(
        "--hysteresis", help="h ≥ 0: switch when Ω < −h / Ω > +h.")] = None,
    min_dwell: Annotated[float | None, typer.Option("--min-dwell", help="s ≥ 0 between switches.")] = None,
    sweep: Annotated[list[str] | None, typer.Option(
        "--sweep", help="PARAM=START:STOP:STEP: changes and robot time per value; repeated, a grid of every "
                        "combination; over several logs, summed.")] = None,
    in_place: InPlaceOpt = False,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
) -> None:
    """Suggest when the robot should take control from its human co-worker, or give it back.

    Reads /confidence (run robconf score first) and the roles: section of the task spec
    score recorded (or --task); each parameter can be overridden. Writes /roles (windows,
    ω terms, Ω, leader, table changes) and prints the change points. --plot draws Ω, C̄
    with ω1/ω2/ω3 and φ per component (and, for a 2-D path, FIG-path.EXT). --sweep
    tabulates how many changes and how much robot time each value gives (-o optional); several
    --sweep give a grid of every combination, and several logs their sums per grid point.

    Example: robconf roles scored.h5 -o roles.h5 --plot roles.png --risk high
    Example: robconf roles scored/*.h5 --sweep c_thresh=0.5:0.8:0.1 --sweep min_dwell=0:2:1
    """
    from robconf.base import run_step
    from robconf.exceptions import UsageError
    from robconf.role_change import Roles
    from robconf.role_change.results import RolesResult

    step = Roles(task=task, t_horizon=t_horizon, c_thresh=c_thresh, risk=risk, omega_max=_omega_max(omega_max),
                 sensitivity_rate=sensitivity_rate, sensitivity_accel=sensitivity_accel, hysteresis=hysteresis,
                 min_dwell=min_dwell, sweep=sweep or None)
    step.check()  # the options first: a bad value is reported before a missing output
    if len(logs) > 1:
        if not sweep:
            raise UsageError("several logs need --sweep", "LOG...", "run robconf roles once per log, or use batch")
        if output is not None or plot is not None or in_place:
            raise UsageError("a sweep over several logs writes no log or figure", "-o/--plot",
                             "drop -o and --plot, or sweep one log")
        return _sweep_many(step, logs, json_out, quiet)
    log = logs[0]
    output = output_of(log, output, in_place, "robconf roles", optional=bool(sweep))
    if plot is not None and str(plot) == "-":
        raise UsageError("--plot cannot go to stdout", "--plot")
    result = run_step(step, log, output, in_place=in_place, plot=plot)
    assert isinstance(result, RolesResult)
    summary = {"input": log, "output": output, **result.summary()}
    rows = summary.pop("sweep", [])
    summary["figures"] = result.figure_paths(plot) if plot is not None else []
    if rows:
        summary["sweep"] = rows  # last, as before the library step
    p, changes = result.params, result.changes.columns

    dwell = (f"{p.min_dwell:g} s" if p.min_dwell_takeover is None
             else f"take-over {p.min_dwell_takeover:g} s, hand-back {p.min_dwell_handback:g} s")

    def render(console) -> None:
        console.print(
            f"{log}: {summary['steps']} steps, n_C {p.n_c} ({p.t_horizon:g} s), C̄_thresh {p.c_thresh:g}, "
            f"ω_max {','.join(f'{w:g}' for w in p.omega_max)}, λ_Ċ {p.sensitivity_rate:g} /s (β {p.beta:.3f}), "
            f"λ_C̈ {p.sensitivity_accel:g} /s² (α {p.alpha:.3f}), h {p.hysteresis:g}, dwell {dwell}"
        )
        console.print(f"parameters from {summary['spec']}")
        if len(changes["time"]):
            console.print(table("role changes", ["time (s)", "to", "Ω", "dominant term", "component (largest loss)"],
                                [(c["time"], c["to"], c["omega"], c["dominant"], c["component"] or "-")
                                 for c in summary["changes"]]))
        else:
            console.print("no role change: the human leads throughout")
        console.print(f"robot in control {summary['robot_time_s']:.1f} s of {summary['steps'] * p.t_step:.1f} s")
        if rows:
            names = list(rows[0]["values"])
            cols = [*names, "changes", "to robot", "to human", "robot time (s)", "robot share", "first change (s)"]
            console.print(table(f"sweep of {rows[0]['parameter']}", cols, [
                (*r["values"].values(), r["changes"], r["to_robot"], r["to_human"], r["robot_time_s"],
                 f"{100 * r['robot_fraction']:.1f} %", "-" if r["first_change_s"] is None else r["first_change_s"])
                for r in rows]))
        if output is not None:
            console.print(f"wrote {output}: /roles")
        for f in summary["figures"]:
            console.print(f"wrote {f}")

    emit(summary, render, json_out=json_out, quiet=quiet, output=output)


def _sweep_many(step, logs: list[str], json_out: bool, quiet: bool) -> None:
    """The sweep of each log, summed per grid point (nothing written)."""
    from robconf.base import run_step
    from robconf.exceptions import UsageError
    from robconf.role_change.results import RolesResult
    from robconf.role_change.sweep import combine_logs

    if "-" in logs:
        raise UsageError("stdin ('-') cannot be one of several logs", "LOG...", "give the logs as files")
    per_log, durations = [], []
    for log in logs:
        result = run_step(step, log, None)
        assert isinstance(result, RolesResult)
        info = result.summary()
        per_log.append(info["sweep"])
        durations.append(info["steps"] * result.params.t_step)
    rows = combine_logs(per_log, durations)
    summary = {"inputs": logs, "parameter": per_log[0][0]["parameter"], "sweep": rows}

    def render(console) -> None:
        names = list(rows[0]["values"])
        cols = [*names, "changes", "to robot", "to human", "robot time (s)", "robot share", "logs with changes"]
        console.print(table(f"sweep of {summary['parameter']} over {len(logs)} logs (summed)", cols, [
            (*r["values"].values(), r["changes"], r["to_robot"], r["to_human"], r["robot_time_s"],
             f"{100 * r['robot_fraction']:.1f} %", r["logs_with_changes"]) for r in rows]))

    emit(summary, render, json_out=json_out, quiet=quiet)


def register(app: typer.Typer) -> None:
    app.command("roles")(roles)
