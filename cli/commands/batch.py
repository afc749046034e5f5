"""``robconf batch``: a pipeline of steps over many logs, in parallel, resumable."""

from __future__ import annotations

from typing import Annotated

import typer

from ..options import JsonOpt, QuietOpt
from ..output import emit, fmt, progress, table


def batch(
    pipeline: Annotated[str, typer.Argument(help="Pipeline file (YAML): the steps and their options.",
                                            metavar="PIPELINE")],
    logs: Annotated[list[str], typer.Argument(help="Logs: files, folders or quoted patterns ('logs/**/*.h5').",
                                              metavar="LOGS...")],
    output: Annotated[str, typer.Option("--output", "-o", metavar="DIR",
                                        help="Results folder (must exist): OUT/<relative path>.h5, OUT/summary.csv.")],
    jobs: Annotated[int, typer.Option("--jobs", "-j", help="Local worker processes; -1 uses every core.")] = 1,
    scheduler: Annotated[str | None, typer.Option("--scheduler",
                                                  help="Run on a Dask distributed cluster, tcp://HOST:PORT.")] = None,
    force: Annotated[bool, typer.Option("--force", help="Re-run logs whose results are already complete.")] = False,
    report: Annotated[bool, typer.Option("--report", help="Also write OUT/report.html over the results.")] = False,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
) -> None:
    """Run a pipeline of robconf steps over many logs, in parallel; resumable.

    The pipeline's step options are the library steps' parameters (robconf.pipeline). Each
    log's result is OUT/<path of the log relative to the pattern's folder>; logs whose
    results are complete and newer than their inputs are skipped; a failing log is reported in
    the summary and does not stop the others (the exit code is then 3).

    Example: robconf batch pipeline.yaml 'logs/**/*.h5' -o results/ --jobs 2
    """
    from robconf.batch import load_pipeline, run_batch
    from robconf.exceptions import DataError

    pipe = load_pipeline(pipeline)  # every step parameter is checked here, before anything runs
    with progress("batch", quiet=quiet or json_out) as update:
        result = run_batch(pipe, logs, output, jobs=jobs, scheduler=scheduler, force=force, progress=update)
    report_path = None
    if report and result.outputs:
        from pathlib import Path

        from robconf.report import write_report

        report_path = str(Path(output) / "report.html")
        write_report(result.outputs, report_path, title=f"robconf batch: {pipeline}")
    columns = ["result", "subject", "session", "status", "C_mean", "C_min", "role_changes", "robot_time_s",
               "reactions_unexpected", "reactions_human_initiated", "reactions_unknown"]
    summary = {
        "pipeline": pipeline,
        "output": output,
        "summary_csv": result.summary_path,
        "report": report_path,
        "workers": result.workers,
        "seconds": result.seconds,
        "counts": result.counts,
        "logs": result.rows,
    }

    def render(console) -> None:
        shown = [c for c in columns if any(r.get(c) not in (None, "") for r in result.rows)]
        rows = [[r.get(c, "") for c in shown] for r in result.rows]
        labels = {"C_mean": "mean C", "C_min": "min C", "role_changes": "changes", "robot_time_s": "robot s",
                  "reactions_unexpected": "unexpected", "reactions_human_initiated": "human-init.",
                  "reactions_unknown": "unknown"}
        console.print(table(f"robconf batch: {len(result.rows)} logs", [labels.get(c, c) for c in shown], rows))
        for r in result.failed:
            console.print(f"failed {r['result']}: {r.get('error', '')}")
        c = result.counts
        console.print(
            f"{c['ok']} run, {c['skipped']} skipped (up to date), {c['failed']} failed in {fmt(result.seconds)} s "
            f"on {_workers_text(result.workers)}; "
            f"summary: {result.summary_path}" + (f"; report: {report_path}" if report_path else "")
        )

    emit(summary, render, json_out=json_out, quiet=quiet)
    if result.failed:
        first = result.failed[0]
        raise DataError(
            f"{len(result.failed)} of {len(result.rows)} logs failed",
            first["log"],
            f"first: {first.get('error', '')}; see {result.summary_path}",
        )


def _workers_text(workers: int | str) -> str:
    if isinstance(workers, str):
        return workers
    return f"{workers} worker" + ("" if workers == 1 else "s")


def register(app: typer.Typer) -> None:
    app.command("batch")(batch)
