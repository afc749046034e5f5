"""``robconf study``: tables, tests and figures across many logs (docs/method.md §12)."""

from __future__ import annotations

from typing import Annotated, Any

import typer

from ..options import JsonOpt, QuietOpt
from ..output import emit, parse_key_values, table


def study(
    logs: Annotated[list[str], typer.Argument(help="The study's logs (HDF5).", metavar="LOG...")],
    output: Annotated[str | None, typer.Option("--output", "-o", help="Study folder to write.")] = None,
    design: Annotated[str | None, typer.Option(
        "--design", help="CSV: file,subject,condition,... one row per log (default: each log's /meta).")] = None,
    by: Annotated[str | None, typer.Option(
        "--by", help="Grouping columns, the last compared: condition, scenario,condition ...")] = None,
    paired: Annotated[bool | None, typer.Option(
        "--paired/--independent", help="Force paired or independent tests (default: paired when both groups "
                                       "hold the same subjects).")] = None,
    jobs: Annotated[int, typer.Option("--jobs", "-j", help="Worker processes for the per-log metrics.")] = 1,
    timeout: Annotated[float | None, typer.Option("--timeout", help="Seconds one log's metrics may take.")] = None,
    no_figures: Annotated[bool, typer.Option("--no-figures", help="Write the tables only.")] = False,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
) -> None:
    """Collect per-log metrics of a study, summarise and compare its groups, draw its figures.

    Writes OUTPUT/metrics.parquet and .csv (one row per log, with path and SHA-256),
    groups.csv (n, mean ± SD, median [IQR] per metric and group), comparisons.csv (Welch t and
    Mann-Whitney U, or paired t and Wilcoxon, with Hedges g, Cliff's delta and Holm-corrected p),
    reactions.csv (Table 3.7 across subjects), curves.csv and figures/*.png.

    Example: robconf study logs/*.h5 --design logs/design.csv --by condition -o study/
    """
    from robconf.exceptions import UsageError
    from robconf.studies import study as run

    if output is None:
        raise UsageError("missing output folder", "robconf study", "give -o FOLDER")
    result = run(logs, design=design, by=by or "condition", paired=paired, jobs=jobs, timeout=timeout)
    files = result.save(output, figures=not no_figures)
    summary = {"output": output, "files": files, **result.summary()}

    def render(console) -> None:
        groups = ", ".join(f"{g} ({n})" for g, n in summary["groups"].items())
        console.print(f"{summary['logs']} logs, {len(summary['metrics'])} metrics, groups by "
                      f"{','.join(summary['by'])}: {groups}")
        hits = summary["significant"]
        if hits:
            console.print(table("differences with Holm-corrected p < 0.05",
                                ["metric", "groups", "test", "n", "p (Holm)", "effect"],
                                [(h["metric"], f"{h['group_a']} vs {h['group_b']}", h["test"],
                                  f"{h['n_a']}/{h['n_b']}", h["p_holm"], f"{h['effect']} {h['effect_size']:.3g}")
                                 for h in hits]))
        elif summary["comparisons"]:
            console.print("no difference with Holm-corrected p < 0.05")
        for note in summary["notes"]:
            console.print(f"note: {note}")
        console.print(f"wrote {output}/: " + ", ".join(files))

    emit(summary, render, json_out=json_out, quiet=quiet)


def simulate_study_command(output: str, seed: int, duration: float | None, subjects: int | None,
                           conditions: str | None, settings: list[str] | None, json_out: bool, quiet: bool) -> None:
    """``robconf simulate study -o FOLDER --subjects N --conditions normal,poor [--set scenario=teleop]
    [--set design=paired]``: a simulated study (:func:`robconf.simulation.study.simulate_study`)."""
    from robconf.exceptions import UsageError
    from robconf.simulation.study import simulate_study

    options: dict[str, Any] = dict(parse_key_values(settings or [], "--set"))
    unknown = sorted(set(options) - {"scenario", "design"})
    if unknown:
        raise UsageError(f"simulate study has no option {unknown[0]!r}", "--set", "scenario=..., design=paired")
    kwargs: dict[str, Any] = {k: v for k, v in (("subjects", subjects), ("duration", duration)) if v is not None}
    if conditions is not None:
        kwargs["conditions"] = [c.strip() for c in conditions.split(",")]
    written = simulate_study(output, seed=seed, **options, **kwargs)
    summary = {"output": output, "logs": [str(p) for p in written[:-1]], "design": str(written[-1])}
    emit(summary, lambda console: console.print(f"wrote {len(written) - 1} logs and {written[-1]}"),
         json_out=json_out, quiet=quiet)


def register(app: typer.Typer) -> None:
    app.command("study")(study)
