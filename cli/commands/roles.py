"""``robconf roles``: suggest role-change points from confidence (SPEC §5)."""

from __future__ import annotations

from typing import Annotated, Optional

import typer

from ..options import JsonOpt, LogArg, OutputOpt, PlotOpt, QuietOpt, TaskOpt
from ..output import emit, table


def _omega_max(text: Optional[str]) -> Optional[list[float]]:
    from robconf.exceptions import UsageError

    if text is None:
        return None
    parts = [p.strip() for p in text.split(",")]
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if len(values) != 3:
        raise UsageError(f"--omega-max expects three numbers a,b,c (ω1,ω2,ω3), got {text!r}", "--omega-max",
                         "e.g. --omega-max 100,100,100")
    return values


def roles(
    log: LogArg,
    output: OutputOpt = None,
    plot: PlotOpt = None,
    task: TaskOpt = None,
    t_horizon: Annotated[Optional[float], typer.Option("--t-horizon", help="Window t_H, s (≥ 3·t_step).")] = None,
    c_thresh: Annotated[Optional[float], typer.Option("--c-thresh", help="C̄_thresh in (0, 1).")] = None,
    risk: Annotated[Optional[str], typer.Option("--risk", help="c_thresh preset: low 0.2, moderate 0.4, high 0.6, severe 0.8.")] = None,
    omega_max: Annotated[Optional[str], typer.Option("--omega-max", help="ω1,ω2,ω3 maxima, e.g. 100,100,100.")] = None,
    sensitivity_rate: Annotated[Optional[float], typer.Option("--sensitivity-rate", help="λ_Ċ, 1/s (ω2 at half maximum).")] = None,
    sensitivity_accel: Annotated[Optional[float], typer.Option("--sensitivity-accel", help="λ_C̈, 1/s² (ω1 at half maximum).")] = None,
    hysteresis: Annotated[Optional[float], typer.Option("--hysteresis", help="h ≥ 0: switch when Ω < −h / Ω > +h.")] = None,
    min_dwell: Annotated[Optional[float], typer.Option("--min-dwell", help="s ≥ 0 between switches.")] = None,
    sweep_: Annotated[Optional[list[str]], typer.Option("--sweep", help="PARAM=START:STOP:STEP: changes and robot time per value (repeatable).")] = None,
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
    from robconf.exceptions import UsageError
    from robconf.io import Provenance, check_output_path, open_log, write_result
    from robconf.plotting import check_figure_path
    from robconf.role_change import parse_sweep

    # Everything the options alone can tell is checked before the log is opened.
    if risk is not None and risk not in ("low", "moderate", "high", "severe"):
        raise UsageError(f"--risk must be low, moderate, high or severe, got {risk!r}", "--risk")
    omegas = _omega_max(omega_max)
    sweeps = [parse_sweep(s) for s in (sweep_ or [])]
    if output is None and not sweeps:
        raise UsageError("missing output file", "robconf roles", "give -o OUT (optional only with --sweep)")
    if plot is not None:
        check_figure_path(plot)
    if output is not None:
        check_output_path(output, [log])
    if output == "-" and plot is not None and str(plot) == "-":
        raise UsageError("--plot cannot go to stdout", "--plot")
    overrides = {
        "t_horizon": t_horizon, "c_thresh": c_thresh, "risk": risk, "omega_max": omegas,
        "sensitivity_rate": sensitivity_rate, "sensitivity_accel": sensitivity_accel,
        "hysteresis": hysteresis, "min_dwell": min_dwell,
    }

    from robconf import role_change as R
    from robconf.spec import read_spec

    spec, spec_source = None, "defaults (no task spec in the log)"
    if task is not None:  # a given spec and its overrides are checked before the log is opened
        spec, spec_source = read_spec(task), str(task)
        R.role_params(spec.roles, float(spec.t_step), **overrides)
    with open_log(log) as reader:
        conf = R.read_confidence(reader)
        if spec is None and conf.task_spec:
            spec, spec_source = read_spec(conf.task_spec, source=f"{conf.where} attr task_spec"), "the spec score recorded"
        if spec is not None:
            t_step = float(spec.t_step)
            section = spec.roles
        else:
            t_step = R.grid_step(conf.time) or 0.1
            section = None
        params = R.role_params(section, t_step, **overrides)
        sweep_params = []
        for name, values in sweeps:
            sweep_params.append((name, values, [
                R.role_params(section, t_step, **R.sweep_overrides(name, v, overrides, params)) for v in values]))
        if spec is not None:
            R.check_grid(conf, t_step)

        result = R.compute_roles(conf.time, conf.C, params)
        changes = R.changes_table(result, conf)
        sweep_rows = []
        for name, values, plist in sweep_params:
            for v, row in zip(values, R.sweep(conf.time, conf.C, plist)):
                sweep_rows.append({"parameter": name, "value": float(v), **row})

        figures: list[str] = []
        ctx = R.figure_context(reader, spec, conf) if plot is not None else None
        from pathlib import Path

        title = f"{Path(reader.display_name).name}: role change ({'task ' + spec.task if spec is not None else 'default parameters'})"
        parameters = {**params.as_dict(), "spec": spec_source}
        if output is not None:
            from robconf.logdata import Table

            with write_result(reader, output, provenance=Provenance(parameters=parameters,
                                                                    task_spec=spec.text if spec else None),
                              replace=["roles"]) as out:
                out.write_group(
                    "roles",
                    {**result.datasets(), "changes": Table(changes)},
                    attrs={"n_c": params.n_c, "beta": params.beta, "alpha": params.alpha,
                           "c_thresh": params.c_thresh, "hysteresis": params.hysteresis,
                           "min_dwell": params.min_dwell},
                    units={"time": "s", "C_rate": "1/s", "C_accel": "1/s^2"},
                )
                if plot is not None:  # inside: a failing figure leaves no output either
                    figures = R.write_figures(plot, result, conf, ctx, title=title)
        elif plot is not None:
            figures = R.write_figures(plot, result, conf, ctx, title=title)

    rt = R.robot_time(result.time, result.leader, params.t_step)
    summary = {
        "input": log,
        "output": output,
        "spec": spec_source,
        "parameters": params.as_dict(),
        "steps": int(len(result.time)),
        "changes": [
            {"time": float(t), "to": str(to), "omega": float(om), "dominant": str(d), "component": str(c) or None}
            for t, to, om, d, c in zip(changes["time"], changes["to"], changes["omega"], changes["dominant"],
                                       changes["component"])
        ],
        "robot_time_s": rt,
        "figures": figures,
    }
    if sweep_rows:
        summary["sweep"] = sweep_rows

    def render(console) -> None:
        p = params
        console.print(
            f"{log}: {len(result.time)} steps, n_C {p.n_c} ({p.t_horizon:g} s), C̄_thresh {p.c_thresh:g}, "
            f"ω_max {','.join(f'{w:g}' for w in p.omega_max)}, λ_Ċ {p.sensitivity_rate:g} /s (β {p.beta:.3f}), "
            f"λ_C̈ {p.sensitivity_accel:g} /s² (α {p.alpha:.3f}), h {p.hysteresis:g}, dwell {p.min_dwell:g} s"
        )
        console.print(f"parameters from {spec_source}")
        if len(changes["time"]):
            rows = [(float(t), str(to), float(om), str(d), str(c) or "-")
                    for t, to, om, d, c in zip(changes["time"], changes["to"], changes["omega"],
                                               changes["dominant"], changes["component"])]
            console.print(table("role changes", ["time (s)", "to", "Ω", "dominant term", "component (largest loss)"], rows))
        else:
            console.print("no role change: the human leads throughout")
        console.print(f"robot in control {rt:.1f} s of {len(result.time) * params.t_step:.1f} s")
        cols = ["value", "changes", "to robot", "to human", "robot time (s)", "robot share", "first change (s)"]
        for name, _, _ in sweep_params:  # one table per swept parameter (fits 80 columns)
            rows = [(r["value"], r["changes"], r["to_robot"], r["to_human"], r["robot_time_s"],
                     f"{100 * r['robot_fraction']:.1f} %", "-" if r["first_change_s"] is None else r["first_change_s"])
                    for r in sweep_rows if r["parameter"] == name]
            console.print(table(f"sweep of {name}", cols, rows))
        if output is not None:
            console.print(f"wrote {output}: /roles")
        for f in figures:
            console.print(f"wrote {f}")

    emit(summary, render, json_out=json_out, quiet=quiet, output=output)


def register(app: typer.Typer) -> None:
    app.command("roles")(roles)
