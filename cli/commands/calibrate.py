"""``robconf calibrate fit`` and ``robconf calibrate apply`` (docs/method.md §2)."""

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
    OutputOpt,
    PlotOpt,
    QuietOpt,
    RequiredOutputOpt,
    VerboseOpt,
    given,
)
from ..output import emit, output_of, progress, table

calibrate_app = typer.Typer(
    name="calibrate",
    help="Calibrate the grip sensor: fit a calibration from recordings, apply it to a log.",
    no_args_is_help=True,
    rich_markup_mode=None,
)

SignalOpt = Annotated[str, typer.Option("--signal", help="Raw grip signal (integer counts).")]
NoiseKOpt = Annotated[float, typer.Option("--noise-k", help="Noise floor k: p = max(0, raw - offset - k*noise)*gain.")]
ActiveOpt = Annotated[float, typer.Option("--active-threshold", help=cli_help("active_threshold"))]


@calibrate_app.command("fit")
def fit(
    zero: Annotated[Path, typer.Option("--zero", help="Zero recording: nothing on the bar.")],
    output: RequiredOutputOpt,
    equilibration: Annotated[Path | None, typer.Option(
        "--equilibration",
        help="Equilibration recording: uniform load over every cell.",
    )] = None,
    load: Annotated[list[Path] | None, typer.Option("--load", help="Known-load recording (repeatable).")] = None,
    load_signal: Annotated[str | None, typer.Option(
        "--load-signal",
        help="Known-load signal in each load recording, e.g. robot/F_H (N; a vector gives its magnitude).",
    )] = None,
    load_value: Annotated[list[str] | None, typer.Option(
        "--load-value",
        help="Known constant load, e.g. 50N: once for all --load, or once per --load in order.",
    )] = None,
    model: Annotated[str, typer.Option(
        "--model",
        help="Force model of the total S: power (F = a*S^b) or linear (F = a*S); or cell-power (F = a*sum(p_i^b), "
             "independent of the contact area).",
    )] = "power",
    gain_min: Annotated[float, typer.Option("--gain-min", help="Lower gain bound.")] = 0.2,
    gain_max: Annotated[float, typer.Option("--gain-max", help="Upper gain bound.")] = 5.0,
    noise_k: NoiseKOpt = 2.0,
    active_threshold: ActiveOpt = 25.0,
    min_load_fraction: Annotated[float, typer.Option(
        "--min-load-fraction",
        help="Leave out frames whose known load is below this fraction of the recording's peak.",
    )] = 0.05,
    signal: SignalOpt = "grip/pressure",
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
    verbose: VerboseOpt = False,
) -> None:
    """Fit a sensor calibration from a zero, an equilibration and known-load recordings.

    Example: robconf calibrate fit --zero z.h5 --equilibration e.h5 --load l.h5 --load-signal robot/F_H -o cal.h5
    """
    from robconf.base import run_step
    from robconf.calibration import CalibrationFit, FitCalibration, parse_force

    values = [parse_force(v, "--load-value") for v in load_value] if load_value else None
    recordings = {"zero": str(zero), "equilibration": str(equilibration) if equilibration else None,
                  "loads": [str(p) for p in (load or [])]}
    with progress("fitting calibration", quiet=quiet) as tick:
        step = FitCalibration(model=model, signal=signal, noise_k=noise_k, active_threshold=active_threshold,
                              gain_bounds=(gain_min, gain_max), min_load_fraction=min_load_fraction,
                              load_signal=load_signal, load_value=values, progress=tick)
        result = cast(CalibrationFit, run_step(step, recordings, output))
    summary = {"output": output, **result.summary()}
    if verbose:
        summary["parameters"] = result.parameters
    emit(summary, lambda c: _render_fit(c, summary, verbose), json_out=json_out, quiet=quiet, output=output)


def _render_fit(console, s: dict, verbose: bool) -> None:
    def cells(lst):
        return ", ".join(f"({r},{c})" for r, c in lst) if lst else "none"

    rows = [
        ("sensor", f"{s['sensor_shape'][0]} x {s['sensor_shape'][1]} cells"),
        ("dead cells", f"{len(s['dead_cells'])}: {cells(s['dead_cells'])}"),
        ("hot cells", f"{len(s['hot_cells'])}: {cells(s['hot_cells'])}"),
        ("offset (median, counts)", s["offset_median"]),
        ("noise SD (median, counts)", s["noise_median"]),
        ("gain range", f"{s['gain_min']:.3g} .. {s['gain_max']:.3g}" if s["gain_min"] is not None else "-"),
        ("gains clipped", f"{s['gains_clipped_low']} low, {s['gains_clipped_high']} high"
         + (f" (bounds {s['gain_bounds'][0]:g}..{s['gain_bounds'][1]:g})" if s.get("gain_bounds") else "")),
        ("force model", f"{s['force_model']} {s['force_formula']}"),
    ]
    if s["force_model"] != "none":
        rows += [
            ("a, b", f"{s['force_a']:.4g}, {s['force_b']:.4g}"),
            ("R²", s["r2"]),
            ("RMSE (N)", s["rmse_n"]),
            ("median |error| / F", s["median_rel_error"]),
            ("fit frames", s["force_points"]),
            ("known loads (N)", f"{s['load_min_n']:.4g} .. {s['load_max_n']:.4g}"),
        ]
    console.print(table(f"calibration -> {s['output']}", ["item", "value"], rows))


@calibrate_app.command("apply")
def apply(
    log: LogArg,
    calibration: CalibrationOpt = None,
    output: OutputOpt = None,
    in_place: InPlaceOpt = False,
    noise_k: Annotated[float | None, typer.Option(
        "--noise-k",
        help="Override the calibration's noise floor k.",
    )] = None,
    active_threshold: Annotated[float | None, typer.Option(
        "--active-threshold",
        help=cli_help("apply:active_threshold"),
    )] = None,
    signal: Annotated[str | None, typer.Option(
        "--signal",
        help="Raw grip signal (integer counts; default grip/pressure).",
    )] = None,
    pressure: Annotated[str | None, typer.Option(
        "--pressure",
        help="Also store the per-cell calibrated cube (T, rows, cols) as float32 (4x the raw size) or float16 (2x); "
             "by default only the per-frame features and the calibration are written (steps recompute the cube).",
    )] = None,
    chunk: Annotated[int | None, typer.Option(
        "--chunk",
        help="Frames per chunk (default: about 8 MB of raw data).",
    )] = None,
    compression: Annotated[str | None, typer.Option(
        "--compression",
        help="HDF5 filter of the stored cube (with --pressure): none (default, fastest), gzip (deflate level 1, "
             "any HDF5 tool reads it) or lzf (h5py's own). Same values, 2-3x smaller, several times slower to write.",
    )] = None,
    plot: PlotOpt = None,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
) -> None:
    """Apply a calibration to a log, writing /calibrated/grip: per-frame features and the calibration (streamed).

    --plot FIG draws the per-frame features, FIG-map.EXT the pressure unrolled around the bar
    at each grasp's peak (thesis Fig 3.6) and FIG-grip.EXT total pressure and active cells with
    the established grasps (Fig 3.7).

    Example: robconf calibrate apply grasp.h5 --calibration cal.h5 -o grasp_cal.h5 [--pressure float16]
    """
    from robconf.base import run_step
    from robconf.calibration import ApplyCalibration

    output = output_of(log, output, in_place, "robconf calibrate apply")
    with progress("calibrating", quiet=quiet or output == "-") as tick:
        step = ApplyCalibration(calibration, progress=tick,
                                **given(pressure=pressure, noise_k=noise_k, active_threshold=active_threshold,
                                        signal=signal, chunk=chunk, compression=compression))
        result = run_step(step, log, output, in_place=in_place, plot=plot)
    stats = {**result.summary(), "output": output, "calibration": str(calibration)}

    def render(console):
        rows = [
            ("frames", stats["frames"]),
            ("sensor", "x".join(map(str, stats["sensor_shape"]))),
            ("frames with saturated cells", stats["saturated_frames"]),
            ("most saturated cells in a frame", stats["max_saturated"]),
            ("empty frames", stats["empty_frames"]),
            ("peak total", stats["total_max"]),
            ("peak force (N)", stats["force_max"]),
            ("pressure cube", stats["pressure"] or "not stored"),
        ]
        console.print(table(f"/calibrated/grip -> {output}", ["item", "value"], rows))

    emit(stats, render, json_out=json_out, quiet=quiet, output=output)


def register(app: typer.Typer) -> None:
    app.add_typer(calibrate_app, name="calibrate")
