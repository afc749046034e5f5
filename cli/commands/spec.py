"""``robconf spec check|fit|plot``: validate a task spec; fit its expected values from normal data; draw
the shape of its arcs and its role-change terms."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from ..options import JsonOpt, OutputOpt, QuietOpt
from ..output import emit, fmt, table

app = typer.Typer(help="Task specs: validate one (check) or fit its expected values from a normal log (fit).",
                  no_args_is_help=True)

TaskArg = Annotated[Path, typer.Argument(help="Task spec (YAML).", metavar="TASK")]
CheckLogOpt = Annotated[list[str] | None, typer.Option(
    "--log", help="Also check that every signal the spec names exists in this log with a usable shape, and warn "
                  "about thresholds outside what the logs show (repeatable).")]
NormalLogArg = Annotated[list[str], typer.Argument(
    help="Logs of normal behaviour, pooled ('-' reads one from stdin).", metavar="NORMAL_LOG...")]
PercentilesOpt = Annotated[str | None, typer.Option(
    "--percentiles", metavar="LOW,HIGH", help="Expected range as LOW,HIGH percentiles (default 1,99).")]


@app.command("check")
def check(
    task: TaskArg,
    log: CheckLogOpt = None,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
) -> None:
    """Validate a task spec (exit 2 naming the place of the first problem), and warn where it
    cannot do what it promises: a component that alone at its floor cannot bring C below
    c_thresh, a critical signal with no health watch (docs/method.md §13).

    With --log, also check that every signal it names exists with a shape its op can use
    (exit 3 if not), and warn about arcs whose thresholds lie outside what the logs show.

    Example: robconf spec check configs/anbot-blasting.yaml --log normal.h5 --log poor.h5
    """
    from contextlib import ExitStack

    from robconf.scoring.spec import read_spec
    from robconf.scoring.spec_check import check_spec

    spec = read_spec(task)
    summary: dict[str, Any] = {
        "task_spec": str(task),
        "task": spec.task,
        "valid": True,
        "t_step": spec.t_step,
        "tau": spec.tau,
        "observations": {n: {"signal": o.signal, "op": o.op} for n, o in spec.observations.items()},
        "components": {
            n: {"critical": c.critical, "weight": c.weight, "initial": c.initial, "penalties": len(c.penalties),
                "rewards": len(c.rewards), "enabled_when": c.enabled_when}
            for n, c in spec.components.items()
        },
        "roles": spec.roles.model_dump(),
    }
    logs = log or []
    with ExitStack() as stack:
        readers = []
        if logs:
            from robconf.io import open_log
            from robconf.scoring.observations import check_signals

            for path in logs:
                readers.append(stack.enter_context(open_log(path)))
                shapes = check_signals(spec, readers[-1])
            summary["logs"] = logs
            for name, shape in shapes.items():
                summary["observations"][name]["sample_shape"] = list(shape)
        warnings = check_spec(spec, readers)
    summary["warnings"] = [{"kind": w.kind, "where": w.where, "message": w.message} for w in warnings]

    def render(console) -> None:
        crit = [n for n, c in spec.components.items() if c.critical]
        console.print(f"{task}: valid task spec {spec.task!r}: {len(spec.observations)} observations, "
                      f"{len(spec.components)} components (critical: {', '.join(crit) or 'none'}), "
                      f"t_step {spec.t_step:g} s, τ {spec.tau:g}")
        if logs:
            shapes = [f"{n} <- {o['signal']} {tuple(o['sample_shape']) or 'scalar'}"
                      for n, o in summary["observations"].items()]
            where = logs[0] if len(logs) == 1 else f"each of {len(logs)} logs"
            console.print(f"every signal exists in {where} with a usable shape: " + ", ".join(shapes))

    emit(summary, render, json_out=json_out, quiet=quiet)
    if not quiet:
        for w in warnings:  # on stderr, as every warning of the command line
            typer.echo(f"warning: {w}", err=True)


def _percentiles(text: str) -> tuple[float, float]:
    from robconf.exceptions import UsageError

    try:
        lo, hi = (float(p) for p in text.split(","))
    except ValueError:
        raise UsageError(f"--percentiles expects LOW,HIGH, e.g. 1,99, got {text!r}", "--percentiles") from None
    return lo, hi  # their range is checked by fit_spec


@app.command("fit")
def fit(
    task: TaskArg,
    normal_logs: NormalLogArg,
    output: OutputOpt = None,
    percentiles: PercentilesOpt = None,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
) -> None:
    """Fit the expected values of the robot's observations (thesis ch. 4.4.3) from normal data.

    Computes each observation on the update grid of every NORMAL_LOG, takes its expected range
    (percentiles of the steps of all logs pooled, where each arc applies) and places every
    reward and penalty around it, keeping shapes, directions and maxima. Prints what it chose;
    -o writes the fitted spec (the original's comments kept).

    Example: robconf spec fit configs/smart-hoist.yaml logs/normal-*.h5 -o smart-hoist-fitted.yaml
    """
    from robconf.exceptions import UsageError
    from robconf.io import check_output_path

    pct = {} if percentiles is None else {"percentiles": _percentiles(percentiles)}
    if normal_logs.count("-") > 1:
        raise UsageError("stdin ('-') can be read once", "NORMAL_LOG", "give the other logs as files")
    if output is not None:
        check_output_path(output, normal_logs)
        if Path(output).exists() and Path(output).resolve() == Path(task).resolve():
            raise UsageError("output is the task spec being fitted", output, "write the fitted spec to another file")

    from contextlib import ExitStack

    from robconf.io import open_log
    from robconf.scoring.spec import read_spec
    from robconf.scoring.spec_fit import fit_spec, write_text_atomic

    spec = read_spec(task)
    with ExitStack() as stack:
        readers = [stack.enter_context(open_log(log)) for log in normal_logs]
        result = fit_spec(spec, readers, **pct)
    if output == "-":
        import sys

        sys.stdout.write(result.text)
        sys.stdout.flush()
    elif output is not None:
        write_text_atomic(output, result.text)
    summary = {"task_spec": str(task), "normal_logs": normal_logs, "output": output,
               "percentiles": list(result.percentiles), "observations": result.observations, "arcs": result.arcs}

    def render(console) -> None:
        low, high = result.percentiles
        logs = normal_logs[0] if len(normal_logs) == 1 else f"{len(normal_logs)} logs pooled"
        console.print(f"expected ranges from {logs} (percentiles {low:g}-{high:g}):")
        console.print(table("observations", ["observation", "signal", "steps", "low", "median", "high"],
                            [(n, o["signal"], o["n"], o.get("p_low", float("nan")), o.get("median", float("nan")),
                              o.get("p_high", float("nan"))) for n, o in result.observations.items()]))
        rows = []
        for a in result.arcs:
            old = ", ".join(f"{k} {fmt(v)}" for k, v in a["old"].items() if k in a["new"]) or "-"
            new = ", ".join(f"{k} {fmt(v)}" for k, v in a["new"].items()) or a["note"] or "-"
            rows.append((a["where"].removeprefix("components."), a["observe"], a["shape"], a["n"], old, new))
        console.print(table("arcs", ["arc", "observes", "shape", "steps", "was", "fitted"], rows))
        if output not in (None, "-"):
            console.print(f"wrote {output}")
        elif output is None:
            console.print("(no -o: nothing written)")

    emit(summary, render, json_out=json_out, quiet=quiet, output=output)


FigureOutOpt = Annotated[Path, typer.Option("--output", "-o", metavar="FIG",
                                           help="The figure; PNG, SVG or PDF by the file's extension.")]


@app.command("plot")
def plot(task: TaskArg, output: FigureOutOpt, quiet: QuietOpt = False) -> None:
    """Draw the reward/penalty shape of every arc (thesis Fig 4.3, 4.7, 4.9) into FIG, and the
    ω curves of the spec's roles parameters (thesis Fig 5.1-5.3) into FIG-omega.EXT.

    Example: robconf spec plot configs/anbot-blasting.yaml -o shapes.png
    """
    from robconf.plotting import check_figure_path, save_figure
    from robconf.plotting.spec import plot_omega_curves, plot_spec_shapes
    from robconf.role_change import RoleParams, omega_terms
    from robconf.scoring.spec import read_spec

    check_figure_path(output)
    spec = read_spec(task)
    omega = output.with_name(f"{output.stem}-omega{output.suffix}")
    save_figure(plot_spec_shapes(spec)[0], output)
    save_figure(plot_omega_curves(RoleParams.from_section(spec.roles, spec.t_step), omega_terms,
                                  title=f"Task {spec.task}: role-change terms (thesis Fig 5.1-5.3)")[0], omega)
    if not quiet:
        print(f"wrote {output} and {omega}")


def register(root: typer.Typer) -> None:
    root.add_typer(app, name="spec")
