"""``robconf demo``: the whole pipeline on the bundled sample logs.

The demo runs the same command lines a user would type (each printed before it runs), so it
doubles as a worked example: calibrate the grip sensor, train and apply the hand-orientation
model, detect reactions, score the three case studies and suggest role changes. Results and
figures go into one output folder; a summary table closes the run.

It lives in the command-line package because it *is* a sequence of command lines: each runs
in this process through the Typer app (no interpreter start-up per step), so the library
never depends on the command line's flags.
"""

from __future__ import annotations

import contextlib
import io
import shlex
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from robconf.exceptions import DataError, UsageError

__all__ = ["DemoStep", "demo_steps", "run_demo", "find_samples"]


@dataclass
class DemoStep:
    """One command line of the demo and what it produces."""

    title: str
    argv: list[str]
    outputs: list[str] = field(default_factory=list)
    #: small input files the step needs, written into the output folder first (name -> text)
    inputs: dict[str, str] = field(default_factory=dict)


def find_samples(samples: Path | None = None) -> Path:
    """The sample-log folder: the given one, or ``sample_logs/`` of the source checkout."""
    folder = Path(samples) if samples else REPO / "sample_logs"
    if not folder.is_dir() or not any(folder.glob("*.h5")):
        raise UsageError(
            "sample logs not found",
            str(folder),
            "run `make samples` or pass --samples DIR",
        )
    return folder


#: the source checkout this package was installed from (editable install)
REPO = Path(__file__).resolve().parents[1]

CASE_STUDIES = ("anbot-blasting", "smart-hoist", "teleop", "role-change")


def demo_steps(samples: Path, out: Path) -> list[DemoStep]:
    """The demo's command lines, in order (all paths absolute)."""
    from importlib.resources import files
    s = lambda name: str(samples / name)  # noqa: E731 - short path helpers keep the table readable
    o = lambda name: str(out / name)  # noqa: E731
    steps = [
        DemoStep(
            "Calibrate the grip sensor (zero, equilibration, known loads)",
            ["calibrate", "fit", "--zero", s("sensor-zero.h5"), "--equilibration", s("sensor-equilibration.h5"),
             "--load", s("sensor-load.h5"), "--load-signal", "robot/F_H", "-o", o("calibration.h5")],
            ["calibration.h5"],
        ),
        DemoStep(
            "Apply the calibration to a grasp recording",
            ["calibrate", "apply", s("grasp-S1-LF.h5"), "--calibration", o("calibration.h5"),
             "-o", o("grasp-S1-LF-calibrated.h5")],
            ["grasp-S1-LF-calibrated.h5"],
        ),
    ]
    grasp_files = sorted(str(p) for p in samples.glob("grasp-S*-L[FR].h5"))
    steps += [
        DemoStep(
            "Train the hand-orientation model and evaluate it (Scenario 1 and 2, every method)",
            ["train-orientation", *grasp_files, "--evaluate", "all", "-o", o("orientation-model.h5")],
            ["orientation-model.h5"],
        ),
        DemoStep(
            "Predict the hand orientation of a grasp recording",
            ["predict-orientation", s("grasp-S1-LR.h5"), "--model", o("orientation-model.h5"),
             "-o", o("grasp-S1-LR-orientation.h5")],
            ["grasp-S1-LR-orientation.h5"],
        ),
        DemoStep(
            "Detect the human's reactions to unexpected robot behaviour",
            ["detect-reactions", s("grasp-reaction.h5"), "--score", "--plot", o("reactions.png"),
             "-o", o("grasp-reaction-detected.h5")],
            ["grasp-reaction-detected.h5", "reactions.png"],
        ),
    ]
    configs = files("robconf.configs")
    steps += [
        DemoStep(
            "Check a task spec against a log",
            ["spec", "check", str(configs / "anbot-blasting.yaml"), "--log", s("anbot-blasting-normal.h5")],
        ),
        DemoStep(
            "Fit a task spec's expected values from a log of normal behaviour",
            ["spec", "fit", str(configs / "smart-hoist.yaml"), s("smart-hoist-normal.h5"),
             "-o", o("smart-hoist-fitted.yaml")],
            ["smart-hoist-fitted.yaml"],
        ),
    ]
    for study in CASE_STUDIES:
        for operator in ("normal", "poor"):
            name = f"{study}-{operator}"
            steps.append(DemoStep(
                f"Score confidence: {study}, {operator} operator",
                ["score", s(f"{name}.h5"), "--plot", o(f"confidence-{name}.png"), "-o", o(f"{name}-scored.h5")],
                [f"{name}-scored.h5", f"confidence-{name}.png"],
            ))
            steps.append(DemoStep(
                f"Suggest role changes: {study}, {operator} operator",
                ["roles", o(f"{name}-scored.h5"), "--plot", o(f"roles-{name}.png"), "-o", o(f"{name}-roles.h5")],
                [f"{name}-roles.h5", f"roles-{name}.png"],
            ))
    steps.append(DemoStep(
        "Tune before deployment: role changes for a range of confidence thresholds",
        ["roles", o("role-change-poor-scored.h5"), "--sweep", "c_thresh=0.2:0.8:0.1"],
    ))
    steps.append(DemoStep(
        "Export confidence for a spreadsheet",
        ["export", o("anbot-blasting-poor-scored.h5"), "--group", "confidence", "--format", "csv",
         "-o", o("confidence-anbot-blasting-poor.csv")],
        ["confidence-anbot-blasting-poor.csv"],
    ))
    steps.append(DemoStep(
        "Run one pipeline over many logs, in parallel, with a summary across logs",
        ["batch", o("pipeline.yaml"), s("*-normal.h5"), s("*-poor.h5"), "-o", o("batch"), "--jobs", "2"],
        ["batch/summary.csv"],
        inputs={"pipeline.yaml": "steps:\n  - score\n  - roles\n", "batch/.keep": ""},
    ))
    # The real recordings: those beside the given sample logs, else the ones shipped in the checkout.
    external = samples / "external" if (samples / "external").is_dir() else REPO / "sample_logs" / "external"
    steps += real_data_steps(out, external)
    return steps + [report_step(steps, out)]


def report_step(steps: list[DemoStep], out: Path) -> DemoStep:
    """The last step: one HTML report over every final result of the steps before (docs/method.md §11).

    A log is final when no later step reads it (a scored log that ``roles`` went on from is
    inside the roles log; the calibration and the orientation model are not logs).
    """
    finals = []
    for i, step in enumerate(steps):
        later = {arg for s in steps[i + 1:] for arg in s.argv}
        finals += [str(out / name) for name in step.outputs if name.endswith(".h5") and str(out / name) not in later]
    return DemoStep("One HTML report over every result, to send to a colleague",
                    ["report", *finals, "-o", str(out / "report.html"), "--title", "robconf demo: every result"],
                    ["report.html"])


def real_data_steps(out: Path, external: Path) -> list[DemoStep]:
    """Import and analyse the real recordings shipped in ``sample_logs/external``."""
    from importlib.resources import files

    panda = external / "panda-comanipulation" / "symbol_data_17.mat"
    kth = external / "kth-handover"
    spec = str(files("robconf.configs") / "guided-motion.yaml")
    csvs = [str(kth / f"Wrench_{who}_saved.csv") for who in ("giver", "taker", "interaction")]
    return [
        DemoStep("List what a real MATLAB file holds before importing it", ["import", "--list", str(panda)]),
        DemoStep(
            "Import a real recording: Panda co-manipulation, record 0 (1 kHz)",
            ["import", str(panda), "--record", "0", "--rate", "1000", "--time-axis", "columns", "--stream", "robot",
             "--unit", "pos=m", "--unit", "vel=m/s", "--unit", "F=N", "-o", str(out / "panda_0.h5")],
            ["panda_0.h5"],
        ),
        DemoStep(
            "Score the real guided motion (operator force, speed, pauses)",
            ["score", str(out / "panda_0.h5"), "--task", spec, "--plot", str(out / "confidence-panda_0.png"),
             "-o", str(out / "panda_0-scored.h5")],
            ["panda_0-scored.h5", "confidence-panda_0.png"],
        ),
        DemoStep(
            "Import a real recording: KTH human-to-human handover (120 Hz)",
            ["import", *csvs, "--stream", "giver", "--stream", "taker", "--stream", "interaction", "--rate", "120",
             "--scale", "giver/Fz=-1", "--scale", "taker/Fz=-1", "--unit", "Fz=N", "-o", str(out / "handover.h5")],
            ["handover.h5"],
        ),
        DemoStep(
            "Detect the taker's grasp in the real handover",
            ["detect-reactions", str(out / "handover.h5"), "--signal", "taker/Fz", "--robot-force", "giver/Fz",
             "--human-force", "none", "--plot", str(out / "reactions-handover.png"),
             "-o", str(out / "handover-reactions.h5")],
            ["handover-reactions.h5", "reactions-handover.png"],
        ),
    ]


def run_demo(
    out: Path,
    samples: Path | None = None,
    *,
    echo: Callable[[str], None] = print,
    quiet: bool = False,
) -> dict:
    """Run every demo step; stop at the first failing one.

    Parameters
    ----------
    out : Path
        Output folder (created if missing: the demo owns it).
    samples : Path, optional
        Sample-log folder (default ``sample_logs/`` of the checkout).
    echo : callable
        Where the step headers go.
    quiet : bool
        Pass ``--quiet`` to each step (the summary is still returned).

    Returns
    -------
    dict
        ``{"steps": [...], "summary": {...}}`` with each step's command and seconds.

    Raises
    ------
    DataError
        A step failed; the message names the step and repeats its error line.
    """
    samples = find_samples(samples)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    done = []
    for step in demo_steps(samples, out):
        for name, text in step.inputs.items():
            (out / name).parent.mkdir(parents=True, exist_ok=True)
            (out / name).write_text(text)
        argv = [*step.argv] + (["--quiet"] if quiet else [])
        echo(f"\n== {step.title}\n$ robconf {' '.join(shlex.quote(a) for a in argv)}")
        t0 = time.perf_counter()
        code, errors = _run_command(argv, quiet=quiet)
        if errors:
            sys.stderr.write(errors)
        if code != 0:
            last = (errors.strip().splitlines() or ["no message"])[-1]
            raise DataError(f"demo step failed: {step.title}", f"robconf {argv[0]}", last)
        done.append({"title": step.title, "command": ["robconf", *argv], "seconds": time.perf_counter() - t0,
                     "outputs": [str(out / name) for name in step.outputs]})
    return {"steps": done, "summary": summarize(out)}


def _run_command(argv: list[str], *, quiet: bool) -> tuple[int, str]:
    """Run one robconf command line in this process; its exit code and what it wrote on stderr."""
    from .main import app

    errors = io.StringIO()
    out = io.StringIO() if quiet else None
    saved_argv = sys.argv
    sys.argv = ["robconf", *argv]  # the provenance of each result records its own command line
    try:
        with contextlib.redirect_stderr(errors), (contextlib.redirect_stdout(out) if out else contextlib.nullcontext()):
            try:
                code = app(argv, prog_name="robconf", standalone_mode=False)
            except SystemExit as exc:  # click exits for --help-like paths even without standalone mode
                code = exc.code if isinstance(exc.code, int) else 1
    finally:
        sys.argv = saved_argv
    return int(code or 0), errors.getvalue()


def summarize(out: Path) -> dict:
    """Headline numbers of the demo's results, read back from the files it wrote."""
    import json

    import numpy as np

    from robconf.io import open_log

    rows = {}
    for study in CASE_STUDIES:
        for operator in ("normal", "poor"):
            path = out / f"{study}-{operator}-roles.h5"
            if not path.exists():
                continue
            with open_log(path) as r:
                conf = r.read_group("/confidence").datasets
                roles = r.read_group("/roles").datasets
                changes = r.read_table("/roles/changes")
            leader = np.asarray(roles["leader"])
            t = np.asarray(roles["time"])
            dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
            rows[f"{study} ({operator})"] = {
                "mean_C": float(np.nanmean(conf["C"])),
                "min_C": float(np.nanmin(conf["C"])),
                "role_changes": int(len(changes["time"])),
                "robot_control_s": float(np.sum(leader == 1) * dt),
            }
    extra = {}
    model = out / "orientation-model.h5"
    if model.exists():
        from robconf.io import read_tree_file

        tree = read_tree_file(model, "orientation_model", "orientation model")
        extra["orientation_model"] = {k: v for k, v in tree.items() if isinstance(v, (int, float, str))}
    reactions = out / "grasp-reaction-detected.h5"
    if reactions.exists():
        with open_log(reactions) as r:
            table = r.read_table("/reactions")
        kinds = [str(k) for k in table["kind"]]
        extra["reactions"] = {k: kinds.count(k) for k in sorted(set(kinds))}
    return {"confidence_and_roles": rows, **json.loads(json.dumps(extra, default=str))}
