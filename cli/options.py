"""Option types shared by every command, declared once (docs/method.md §8)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

JsonOpt = Annotated[bool, typer.Option("--json", help="Print a machine-readable JSON summary on stdout.")]
QuietOpt = Annotated[bool, typer.Option("--quiet", "-q", help="Print nothing but errors.")]
VerboseOpt = Annotated[bool, typer.Option("--verbose", "-v", help="Print every default and threshold used.")]
InPlaceOpt = Annotated[bool, typer.Option("--in-place", help="Update the input file itself (still atomically).")]
LogArg = Annotated[str, typer.Argument(help="Input robconf log (HDF5); '-' reads it from stdin.", metavar="LOG")]
OutputOpt = Annotated[
    str | None,
    typer.Option("--output", "-o", help="Output file; '-' writes it to stdout.", metavar="OUT"),
]
RequiredOutputOpt = Annotated[
    str,
    typer.Option("--output", "-o", help="Output file; '-' writes it to stdout.", metavar="OUT"),
]
TaskOpt = Annotated[
    Path | None,
    typer.Option("--task", "-t", help="Task spec (YAML). Default: the spec in the log, or configs/<scenario>.yaml."),
]
CalibrationOpt = Annotated[
    Path | None,
    typer.Option("--calibration", help="Sensor calibration file to apply on the fly (robconf calibrate fit)."),
]
PlotOpt = Annotated[
    Path | None,
    typer.Option("--plot", help="Write a figure; PNG, SVG or PDF by the file's extension."),
]
SeedOpt = Annotated[int, typer.Option("--seed", help="Random seed: the same seed gives the same file.")]


def given(**options: Any) -> dict[str, Any]:
    """The options the user gave (not None), for a step's constructor: the step holds the defaults."""
    return {name: value for name, value in options.items() if value is not None}
