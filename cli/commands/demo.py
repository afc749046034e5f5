"""``robconf demo``: the whole pipeline on the bundled sample logs."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..options import JsonOpt, QuietOpt
from ..output import emit, table

OutDirOpt = Annotated[Path, typer.Option("--out", help="Folder for the results and figures (created).")]
SamplesOpt = Annotated[Path | None, typer.Option("--samples", help="Sample-log folder (default: sample_logs/).")]


def demo(
    out: OutDirOpt = Path("demo_out"),
    samples: SamplesOpt = None,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
) -> None:
    """Run every pipeline step on the sample logs, printing each command line, then a summary.

    Example: robconf demo --out demo_out
    """
    from ..demo import run_demo

    result = run_demo(out, samples, echo=(lambda s: None) if (quiet or json_out) else typer.echo,
                      quiet=quiet or json_out)

    def render(console):
        rows = [
            [name, r["mean_C"], r["min_C"], r["role_changes"], r["robot_control_s"]]
            for name, r in result["summary"]["confidence_and_roles"].items()
        ]
        console.print()
        console.print(table("Summary: confidence and role changes",
                            ["log", "mean C", "min C", "role changes", "robot in control (s)"], rows))
        if "reactions" in result["summary"]:
            counts = result["summary"]["reactions"]
            console.print("reactions detected: " + ", ".join(f"{k} {v}" for k, v in counts.items()))
        console.print(f"results and figures in {out}/ ({len(result['steps'])} steps, "
                      f"{sum(s['seconds'] for s in result['steps']):.0f} s)")

    emit(result, render, json_out=json_out, quiet=quiet)


def register(app: typer.Typer) -> None:
    app.command("demo")(demo)
