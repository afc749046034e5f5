"""``robconf roles``: suggest role-change points from confidence (docs/method.md §5)."""

from __future__ import annotations

from typing import Annotated

import typer

from ..options import InPlaceOpt, JsonOpt, LogArg, OutputOpt, PlotOpt, QuietOpt, TaskOpt
from ..output import emit, output_of, table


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
    log: LogArg,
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
        "--sweep", help="PARAM=START:STOP:STEP: changes and robot time per value (repeatable).")] = None,
    in_place: InPlaceOpt = False,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
) -> None:
    """Suggest when the robot should take control from its human co-worker, or give it back.

    Reads /confidence (run robconf score first) and the roles: section of the task spec
    score recorded (or --task); each parameter can be overridden. Writes /roles (windows,
    ω terms, Ω, leader, table changes) and prints the change points. --plot draws Ω, C̄
    with ω1/ω2/ω3 and φ per component (and, for a 2-D path, FIG-path.EXT). --sweep
    tabulates how many changes and how much robot time each value gives (-o optional).

    Example: robconf roles scored.h5 -o roles.h5 --plot roles.png --risk high
    """
    from robconf.base import run_step
    from robconf.exceptions import UsageError
    from robconf.role_change import Roles
    from robconf.role_change.results import RolesResult

    step = Roles(task=task, t_horizon=t_horizon, c_thresh=c_thresh, risk=risk, omega_max=_omega_max(omega_max),
                 sensitivity_rate=sensitivity_rate, sensitivity_accel=sensitivity_accel, hysteresis=hysteresis,
                 min_dwell=min_dwell, sweep=sweep or None)
    step.check()  # the options first: a bad value is reported before a missing output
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
        cols = ["value", "changes", "to robot", "to human", "robot time (s)", "robot share", "first change (s)"]
        for name in dict.fromkeys(r["parameter"] for r in rows):  # one table per swept parameter (fits 80 columns)
            console.print(table(f"sweep of {name}", cols, [
                (r["value"], r["changes"], r["to_robot"], r["to_human"], r["robot_time_s"],
                 f"{100 * r['robot_fraction']:.1f} %", "-" if r["first_change_s"] is None else r["first_change_s"])
                for r in rows if r["parameter"] == name]))
        if output is not None:
            console.print(f"wrote {output}: /roles")
        for f in summary["figures"]:
            console.print(f"wrote {f}")

    emit(summary, render, json_out=json_out, quiet=quiet, output=output)


def register(app: typer.Typer) -> None:
    app.command("roles")(roles)
