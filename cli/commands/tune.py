"""``robconf tune SPEC LOG... --vary PLACE=RANGE``: search a spec's numbers against the logs' episodes
(docs/method.md §13)."""

from __future__ import annotations

from typing import Annotated, Any

import typer

from ..options import JsonOpt, QuietOpt

#: rows shown on the terminal (all of them are in candidates.csv and --json)
SHOWN = 20


def tune(
    spec: Annotated[str, typer.Argument(help="Task spec (YAML) to tune.", metavar="SPEC")],
    logs: Annotated[list[str], typer.Argument(
        help="Logs of normal and poor operators (with /truth, or named in --truth).", metavar="LOG...")],
    vary: Annotated[list[str], typer.Option(
        "--vary", metavar="PLACE=RANGE",
        help="A spec number and its range, repeatable: c_thresh=0.5:0.9:0.05 (grid), c_min=0,0.3 (list), "
             "tau=0.01:0.05 (span, with --samples). PLACE as a spec error names it "
             "(components.path.penalties[0].zero, confidence.c_min, roles.min_dwell) or a roles "
             "option's name (c_thresh, t_horizon, min_dwell, omega1_max ...).")],
    output: Annotated[str | None, typer.Option(
        "--output", "-o", metavar="DIR",
        help="Folder for candidates.csv, logs.csv, front.png and SPEC-tuned.yaml (created; its parent must "
             "exist).")] = None,
    objective: Annotated[str | None, typer.Option(
        "--objective", metavar="COL,COL,...",
        help="Columns minimised in order, -COL maximises (default false_takeovers,missed,latency_mean).")] = None,
    samples: Annotated[int | None, typer.Option(
        "--samples", metavar="N", help="A sampled search of N random candidates instead of the whole grid.")] = None,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the sampled search.")] = 0,
    within: Annotated[float | None, typer.Option(
        "--within", metavar="S", help="An episode is caught when the robot takes control within S s (default 5).")
    ] = None,
    truth: Annotated[str | None, typer.Option(
        "--truth", help="Labels CSV (log,start,end,kind) instead of each log's /truth episodes.")] = None,
    jobs: Annotated[int, typer.Option("--jobs", "-j", help="Worker processes; -1 uses every core.")] = 1,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
) -> None:
    """Evaluate candidate values of a spec's numbers over many logs and write the best into a copy of the spec.

    Every combination of the --vary ranges (or --samples random ones; candidate 0 is the spec as
    given) is scored and evaluated on every log as robconf evaluate does: false take-overs,
    episodes caught and missed, latency. A candidate that changes only roles: numbers re-uses the
    scored logs. The chosen candidate is the best by --objective; -o writes every row, the chosen
    one per log, the front of false take-overs against misses and latency, and the spec with the
    chosen values (its comments kept).

    Example: robconf tune configs/anbot-blasting.yaml logs/*.h5 --vary c_thresh=0.6:0.8:0.02 -o tune/ -j 2
    """
    from pathlib import Path

    from robconf.exceptions import UsageError
    from robconf.tuning import tune as run

    from ..output import emit, fmt, progress, table

    if output is not None:
        out = Path(output)
        if out.exists() and not out.is_dir():
            raise UsageError("output is a file, not a folder", output, "give a folder for the tuning results")
        if not out.resolve().parent.is_dir():
            raise UsageError("the output folder's parent does not exist", output, "create it first")
    options: dict[str, Any] = {k: v for k, v in {"objective": objective, "within": within}.items() if v is not None}
    with progress("tune", quiet=quiet or json_out) as update:
        result = run(spec, logs, vary=vary, samples=samples, seed=seed, truth=truth, jobs=jobs, progress=update,
                     **options)
    files = result.write(output) if output is not None else {}
    summary = {**result.summary(), "spec": spec, "output": output, "files": files}

    def render(console) -> None:
        places = [v.path.name for v in result.vary]
        columns = ["rank", "candidate", *places, "caught", "missed", "false_takeovers", "latency_mean"]
        labels = {"candidate": "#", "false_takeovers": "false", "latency_mean": "latency s"}
        best = sorted(result.rows, key=lambda r: r["rank"])
        shown = best[:SHOWN]
        title = f"{len(result.rows)} candidates on {len(result.logs)} logs (objective {', '.join(result.objective)})"
        console.print(table(title, [c.split(".")[-1] if c in places else labels.get(c, c) for c in columns] + ["front"],
                            [[fmt(r[c]) for c in columns] + ["*" if r["front"] else ""] for r in shown]))
        if len(best) > SHOWN:
            console.print(f"({len(best) - SHOWN} more rows in candidates.csv or --json)")
        row = result.rows[result.chosen]
        values = ", ".join(f"{k} {fmt(v)}" for k, v in result.chosen_values.items())
        console.print(f"chosen: candidate {result.chosen} ({values}): {row['caught']}/{row['episodes']} episodes "
                      f"caught within {result.within:g} s, {row['false_takeovers']} false take-overs, "
                      f"mean latency {fmt(row['latency_mean'])} s")
        for kind in ("spec", "candidates", "logs", "figure"):
            if kind in files:
                console.print(f"wrote {files[kind]}")
        if output is None:
            console.print("(no -o: nothing written)")

    emit(summary, render, json_out=json_out, quiet=quiet)


def register(app: typer.Typer) -> None:
    app.command("tune")(tune)
