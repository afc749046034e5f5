"""``robconf train-orientation`` and ``robconf predict-orientation`` (docs/method.md §3)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, cast

import typer

from robconf._docs import cli_help

from ..options import CalibrationOpt, JsonOpt, LogArg, PlotOpt, QuietOpt, RequiredOutputOpt, given
from ..output import emit, progress, table

MethodOpt = Annotated[str | None, typer.Option("--method", help=cli_help("method"))]
PcaOpt = Annotated[str | None, typer.Option("--pca", help=cli_help("pca"))]
ActiveThresholdOpt = Annotated[float | None, typer.Option("--active-threshold", help=cli_help("active_threshold"))]
MinActiveOpt = Annotated[int | None, typer.Option("--min-active", help=cli_help("min_active"))]
LevelTolOpt = Annotated[float | None, typer.Option("--level-tol", help=cli_help("level_tol"))]
MaxRateOpt = Annotated[float | None, typer.Option("--max-rate", help=cli_help("grasp:max_rate"))]
MinDurationOpt = Annotated[float | None, typer.Option("--min-duration", help=cli_help("min_duration_s"))]


def train_orientation(
    files: Annotated[list[str], typer.Argument(help="Labeled training logs (one subject and recording each).",
                                               metavar="FILES...")],
    output: RequiredOutputOpt,
    method: MethodOpt = None,
    pca: PcaOpt = None,
    evaluate: Annotated[str, typer.Option("--evaluate", help="all (every method x PCA on/off and the plain "
                                                             "scikit-learn baseline), method (the one trained) or "
                                                             "none; needs two or more subjects.")] = "method",
    label: Annotated[str, typer.Option(
        "--label", help="Label signal (int per frame, -1 unlabeled).")] = "grip/orientation",
    stride: Annotated[int, typer.Option(
        "--stride", help="Use every N-th established-grasp frame (5 per second of grasp at 100 Hz).")] = 20,
    jobs: Annotated[int, typer.Option("--jobs", "-j", help="Parallel fits during evaluation.")] = 1,
    plot: Annotated[Path | None, typer.Option("--plot", help="Write the PCA components kept per training-set size "
                                              "(thesis Fig 3.8); PNG, SVG or PDF by the extension.")] = None,
    calibration: CalibrationOpt = None,
    active_threshold: ActiveThresholdOpt = None,
    min_active: MinActiveOpt = None,
    level_tol: LevelTolOpt = None,
    max_rate: MaxRateOpt = None,
    min_duration_s: MinDurationOpt = None,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
) -> None:
    """Train a hand-orientation model on labeled grasp logs and evaluate it like the thesis.

    Scenario 1: same subject, train on one recording, test on the other (both ways).
    Scenario 2: train on subject Y, test on X (every pair), and leave-one-subject-out.
    With three or more subjects, svm's C and gamma and bayes's covariance shrinkage are
    chosen by grouped cross-validation over the subjects (printed and stored in the model).

    Example: robconf train-orientation S*-L?.h5 -o orientation.h5 --evaluate all
    """
    from robconf.base import run_step
    from robconf.orientation import OrientationTraining, TrainOrientation, parse_pca

    with progress("reading training logs", quiet=quiet or json_out) as tick:
        step = TrainOrientation(evaluate=evaluate, label=label, stride=stride, jobs=jobs, calibration=calibration,
                                pca=parse_pca(pca), progress=tick,
                                **given(method=method, active_threshold=active_threshold, min_active=min_active,
                                        level_tol=level_tol, max_rate=max_rate, min_duration_s=min_duration_s))
        result = cast(OrientationTraining, run_step(step, {"logs": list(files)}, output, plot=plot))
    model = result.model
    summary = {"model": output, **result.summary()}
    emit(summary, lambda c: _render_training(c, model), json_out=json_out, quiet=quiet, output=output)


def _pct(x, digits: int = 1) -> str:
    return "nan" if x != x else f"{100 * x:.{digits}f}"


def _deg(x) -> str:
    return "nan" if x != x else f"{x:.1f}"


def _render_training(console, model) -> None:
    console.print(f"trained {model.name} on {model.info['training_frames']} frames of "
                  f"{len(model.training_subjects)} subjects ({', '.join(model.training_subjects)}); "
                  f"{len(model.classes)} positions {', '.join(model.classes)}")
    tuning = model.info["tuning"]
    if tuning["params"]:
        chosen = ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in tuning["params"].items())
        how = (f"grouped {tuning['folds']}-fold cross-validation over {tuning['subjects']} subjects, "
               f"{tuning['frames']} frames, CV accuracy {_pct(tuning['best_cv_accuracy'])} %"
               if tuning["tuned"] else f"defaults: {tuning['subjects']} subjects, 3 needed to tune")
        console.print(f"hyper-parameters: {chosen} ({how})")
    det = model.detection
    console.print("established grasp: active cell > {active_threshold:g} counts, >= {min_active} active cells, "
                  "total within {level_tol:g} of plateau, |rate| <= {max_rate:g}/s, "
                  ">= {min_duration_s:g} s".format(**det))
    keys = ("file", "subject", "recording", "frames", "labeled", "established", "grasps", "used")
    rows = [[f[key] for key in keys] for f in model.info["training_files"]]
    console.print(table("training files", ["file", "subject", "recording", "frames", "labeled", "established",
                                           "grasps", "used"], rows))
    ev = model.evaluation
    if not ev:
        return
    subjects = ev["subjects"]
    k = len(model.classes)
    for name, res in ev["configs"].items():
        s1 = res["scenario1"]
        if s1["subject"]:
            console.print(table(f"{name} - Scenario 1 (same subject: train on the other recording)",
                                ["subject", "test rec", "frames", "acc %", "err (pos)", "err (deg)"],
                                [[s, r, n, _pct(a), f"{e:.3f}", _deg(d)] for s, r, n, a, e, d in zip(
                                    s1["subject"], s1["test_recording"], s1["frames"], s1["accuracy"],
                                    s1["error_positions"], s1["error_deg"])]))
        pairs = res["pairs_accuracy"]
        loso = res["loso"]
        if loso["subject"]:
            cols = ["X"] + list(subjects) + ["Y->X", "LOSO", "err°"]
            rows = []
            for xi, x in enumerate(subjects):
                rows.append([x] + [_pct(pairs[yi][xi], 0) if yi != xi else "-" for yi in range(len(subjects))]
                            + [_pct(res["pairs_test_mean"][xi]), _pct(loso["accuracy"][xi]),
                               _deg(loso["error_deg"][xi])])
            console.print(table(f"{name} - Scenario 2: accuracy % testing subject X (rows) trained on subject Y "
                                "(columns), their mean, and leave-one-subject-out (LOSO) with its mean circular "
                                "error in degrees", cols, rows))
    trained = ev["configs"].get(model.name) or next(iter(ev["configs"].values()))
    for key, title in (("confusion_scenario1", "Scenario 1"), ("confusion_loso", "leave-one-subject-out")):
        conf = trained[key]
        if conf.sum():
            console.print(table(f"{model.name} - confusion matrix, {title} (rows true, columns predicted)",
                                ["true"] + list(model.classes),
                                [[model.classes[i]] + [int(v) for v in conf[i]] for i in range(k)]))
    curve = ev["pca_components"]
    console.print(table(f"PCA components keeping {_pct(curve['variance'], 0)} % of the variance of the standardised "
                        "features, per training-set size (thesis Fig 3.8)", ["frames", "components"],
                        [[n, c] for n, c in zip(curve["frames"], curve["components"])]))
    s = ev["summary"]
    rows = []
    for i, c in enumerate(s["config"]):
        rows.append([c, f"{_pct(s['scenario1_mean'][i])} ± {_pct(s['scenario1_sd'][i])}",
                     f"{_pct(s['pairs_mean'][i])} ± {_pct(s['pairs_sd'][i])}",
                     f"{_pct(s['loso_mean'][i])} ± {_pct(s['loso_sd'][i])}",
                     _deg(s["scenario1_error_deg"][i]), _deg(s["loso_error_deg"][i]), f"{s['seconds'][i]:.1f}"])
    console.print(table("combined results: accuracy %, mean ± SD over subjects (thesis Tables 3.3, 3.6); "
                        "mean circular position error in degrees",
                        ["method", "Scen. 1", "Scen. 2 Y->X", "Scen. 2 LOSO", "S1 err°", "LOSO err°", "s"], rows))


def predict_orientation(
    log: LogArg,
    model: Annotated[Path, typer.Option("--model", "-m", help="Model file from robconf train-orientation.")],
    output: RequiredOutputOpt,
    calibration: CalibrationOpt = None,
    chunk: Annotated[int | None, typer.Option("--chunk", help=cli_help("predict:chunk"))] = None,
    plot: PlotOpt = None,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
) -> None:
    """Identify the hand's orientation in every frame of established grasp; writes /orientation.

    /orientation holds time, position (class index; NaN outside an established grasp),
    probability (T, K; NaN outside), established, grasp; attr classes. --plot FIG draws the
    position and probability, FIG-posterior.EXT the posterior per position over time (thesis
    Fig 3.10) and FIG-grip.EXT total pressure and active cells with the grasps (Fig 3.7).

    Example: robconf predict-orientation S9-LR.h5 --model orientation.h5 -o S9-oriented.h5
    """
    from robconf.base import run_step
    from robconf.orientation import OrientationResult, PredictOrientation

    with progress("predicting", quiet=quiet or json_out) as tick:
        step = PredictOrientation(model, progress=tick, **given(calibration=calibration, chunk=chunk))
        result = cast(OrientationResult, run_step(step, log, output, plot=plot))
    summary = {"input": log, "output": output, "model": str(model), "method": result.method, **result.summary()}

    def render(console):
        console.print(f"wrote {output}: /orientation with {result.method} on {summary['frames']} frames, "
                      f"{summary['established_frames']} in {summary['grasps']} established grasps")
        console.print(table("frames per position", list(result.classes),
                            [[summary["frames_per_position"][c] for c in result.classes]]))

    emit(summary, render, json_out=json_out, quiet=quiet, output=output)


def register(app: typer.Typer) -> None:
    app.command("train-orientation")(train_orientation)
    app.command("predict-orientation")(predict_orientation)
