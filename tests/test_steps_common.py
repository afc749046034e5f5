"""Checks every step of :data:`robconf.base.STEPS` passes (scikit-learn's ``check_estimator`` idea).

For each step: the constructor only stores; get_params/set_params round-trip; every parameter
is constrained; for each constraint an invalid value raises a ParameterError naming the
parameter, and on the command line an error naming the flag (exit 2, no output written);
the library's result equals the command's output dataset by dataset on a small simulated log.
"""

from __future__ import annotations

import inspect
import math
import numbers
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import robconf
from robconf._params import Interval, Length, Options, _satisfied
from robconf.base import STEPS, Step, run_step, step_class
from robconf.exceptions import ParameterError

#: a short grasp-orientation recording (as tests/test_library_steps.py)
SMALL = {"duration": 20.0, "hold": 1.0}

#: the command of each step
COMMANDS = {"calibrate-fit": ["calibrate", "fit"], "calibrate-apply": ["calibrate", "apply"]}
#: a valid value of each parameter a step requires (the others keep their defaults); files
#: named are never opened by ``check``
REQUIRED: dict[str, dict[str, Any]] = {"calibrate-apply": {"calibration": "cal.h5"},
                                       "predict-orientation": {"model": "model.h5"}}
#: the command-line arguments besides the flag under test (inputs that need not exist: the
#: parameters are checked before any file is opened)
CLI_ARGS: dict[str, list[str]] = {
    "calibrate-fit": ["--zero", "zero.h5"],
    "calibrate-apply": ["in.h5", "--calibration", "cal.h5"],
    "predict-orientation": ["in.h5", "--model", "model.h5"],
}


class _Odd:
    """A value no constraint accepts (stable repr: test ids must agree between xdist workers)."""

    def __repr__(self) -> str:
        return "<odd>"


def _names() -> list[str]:
    return list(STEPS)


def _candidates(constraint: Any) -> list[Any]:
    """Values that may violate ``constraint`` (filtered against the whole list by the caller)."""
    if isinstance(constraint, Interval):
        out: list[Any] = [math.nan, "text"]
        if constraint.left is not None:
            out += [constraint.left - 1.0, constraint.left]
        if constraint.right is not None:
            out += [constraint.right + 1.0, constraint.right]
        if constraint.type in (int, numbers.Integral):
            out.append(1.5)
        return out
    if isinstance(constraint, Options):
        return ["no-such-value", 12345]
    if isinstance(constraint, Length):
        return [[0.0] * (constraint.n + 1), [math.nan] * constraint.n]
    if constraint == "finite_list":
        return [[], [math.nan], "1,2"]
    return [_Odd(), 3, "text", [], True]


def _invalid(allowed: list[Any]) -> list[Any]:
    """One invalid value per constraint of a parameter (satisfying none of its constraints)."""
    found = []
    for constraint in allowed:
        bad = [v for v in _candidates(constraint) if not any(_satisfied(c, v) for c in allowed)]
        if bad:
            found.append(bad[0])
    if not found:
        found.append(_Odd())
    assert found and not any(_satisfied(c, found[0]) for c in allowed)
    return found


def _cases() -> list[tuple[str, str, Any]]:
    cases = []
    for name in _names():
        cls = step_class(name)
        for param, allowed in cls._parameter_constraints.items():
            if param in cls._param_names():
                cases += [(name, param, bad) for bad in _invalid(list(allowed))]
    return cases


def _valid(name: str) -> Step:
    return step_class(name)(**REQUIRED.get(name, {}))


@pytest.mark.parametrize("name", _names())
def test_constructor_only_stores(name):
    cls = step_class(name)
    sig = inspect.signature(cls.__init__)
    assert not any(p.kind in (p.VAR_KEYWORD, p.VAR_POSITIONAL) for p in sig.parameters.values())
    step = cls()
    for param in cls._param_names():
        assert getattr(step, param) is sig.parameters[param].default  # stored as given, nothing derived
    bad = {param: _Odd() for param in cls._param_names()}
    stored = cls(**bad)  # invalid values are accepted by the constructor: check() is the boundary
    assert all(getattr(stored, k) is v for k, v in bad.items())
    assert not any(k.endswith("_") and not k.startswith("_") for k in vars(stored))  # no fitted state yet


@pytest.mark.parametrize("name", _names())
def test_every_parameter_constrained_and_round_trip(name):
    cls = step_class(name)
    assert set(cls._param_names()) <= set(cls._parameter_constraints)
    step = _valid(name)
    step.check()
    params = step.get_params()
    again = cls(**params)
    assert again.get_params() == params
    first = cls._param_names()[0]
    assert step.set_params(**{first: params[first]}) is step and step.get_params() == params
    with pytest.raises(robconf.UsageError, match="no parameter"):
        step.set_params(no_such_parameter=1)


def test_unconstrained_parameter_is_an_error_at_class_definition():
    with pytest.raises(TypeError, match="have no constraints"):
        class Loose(Step):  # noqa: F841 - defining it is the test
            name = "loose"
            _parameter_constraints: dict[str, list[Any]] = {}

            def __init__(self, *, alpha: float = 1.0):
                self.alpha = alpha

            def _compute(self, log):
                raise NotImplementedError
    with pytest.raises(TypeError, match="names every parameter"):
        class Open(Step):  # noqa: F841
            name = "open"

            def __init__(self, **params: Any):
                self.params = params

            def _compute(self, log):
                raise NotImplementedError


@pytest.mark.parametrize(("name", "param", "bad"), _cases(), ids=lambda v: repr(v)[:30])
def test_invalid_value_raises_parameter_error_naming_it(name, param, bad):
    step = _valid(name).set_params(**{param: bad})
    with pytest.raises(ParameterError) as err:
        step.check()
    assert err.value.param == param
    assert param in str(err.value)


def _flag_of(name: str, param: str) -> tuple[list[str], str | None]:
    """The command words and the flag of a step's parameter (None: no such flag)."""
    import typer.main

    from robconf_cli.main import app

    command = typer.main.get_command(app)
    words = COMMANDS.get(name, [name])
    for word in words:
        command = command.commands[word]  # type: ignore[attr-defined]
    for option in command.params:
        if option.name == param and getattr(option, "opts", None):
            flags = [o for o in option.opts if o.startswith("--")]
            if flags and not getattr(option, "is_flag", False):
                return words, flags[0]
    return words, None


def _cli_cases() -> list[tuple[str, str, Any]]:
    out = []
    for name, param, bad in _cases():
        if isinstance(bad, float) and _flag_of(name, param)[1] is not None:
            out.append((name, param, bad))
    return out


@pytest.mark.parametrize(("name", "param", "bad"), _cli_cases(), ids=lambda v: repr(v)[:30])
def test_cli_error_names_the_flag(cli, tmp_path, name, param, bad):
    words, flag = _flag_of(name, param)
    out = tmp_path / "out.h5"
    args = CLI_ARGS.get(name, ["in.h5"])
    res = cli(*words, *args, flag, repr(bad) if not math.isnan(bad) else "nan", "-o", out)
    assert res.exit_code == 2, (res.exit_code, res.output)
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and flag in lines[0], res.stderr
    assert not out.exists()


def test_every_parameter_with_a_float_flag_is_checked_on_the_command_line():
    """The CLI cases above are not empty for a step whose parameters have numeric flags."""
    checked = {name for name, _, _ in _cli_cases()}
    assert {"calibrate-fit", "calibrate-apply", "detect-reactions", "roles"} <= checked


# --------------------------------------------------------------------------- library == CLI
def _datasets(reader: Any, group: str) -> dict[str, np.ndarray]:
    """Every dataset below ``group`` of an open log, by path (tables by column)."""
    out: dict[str, np.ndarray] = {}
    data = reader.read_group(group)
    for key, value in data.datasets.items():
        out[f"{group}/{key}"] = np.asarray(value)
    return out


def _result_datasets(result: Any) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    for path, group in result.groups().items():
        for key, value in group.datasets.items():
            if hasattr(value, "columns"):
                continue  # a table: compared through its own group below
            out[f"/{path}/{key}"] = np.asarray(value)
    return out


def _same(lib: dict[str, np.ndarray], cli_out: dict[str, np.ndarray]) -> None:
    assert lib, "nothing compared"
    for key, value in lib.items():
        assert key in cli_out, key
        other = cli_out[key]
        if value.dtype.kind in "fc":
            np.testing.assert_array_equal(value, other.astype(value.dtype), err_msg=key)
        else:
            np.testing.assert_array_equal(value.astype(str) if value.dtype.kind in "OSU" else value,
                                          other.astype(str) if other.dtype.kind in "OSU" else other, err_msg=key)


@pytest.fixture(scope="module")
def logs(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("common")
    out = {}
    for key, scenario, kw in (("role", "role-change", {"duration": 20}), ("reaction", "grasp-reaction",
                                                                           {"duration": 20}),
                              ("zero", "sensor-zero", {"duration": 3.0}), ("equil", "sensor-equilibration",
                                                                            {"duration": 8.0}),
                              ("load", "sensor-load", {"duration": 12.0})):
        out[key] = d / f"{key}.h5"
        robconf.simulate(scenario, seed=1, **kw).save(out[key])
    out["scored"] = d / "scored.h5"
    run_step(step_class("score")(), out["role"], out["scored"])
    out["cal"] = d / "cal.h5"
    run_step(step_class("calibrate-fit")(load_signal="robot/F_H"),
             {"zero": out["zero"], "equilibration": out["equil"], "loads": [out["load"]]}, out["cal"])
    return out


#: per step: the library call and the command line of the same computation, on the logs above
RECIPES: dict[str, tuple[Any, Any]] = {
    "score": (lambda L: (step_class("score")(), L["role"]), lambda L: ["score", L["role"]]),
    "roles": (lambda L: (step_class("roles")(), L["scored"]), lambda L: ["roles", L["scored"]]),
    "detect-reactions": (lambda L: (step_class("detect-reactions")(), L["reaction"]),
                         lambda L: ["detect-reactions", L["reaction"]]),
    "calibrate-apply": (lambda L: (step_class("calibrate-apply")(L["cal"]), L["load"]),
                        lambda L: ["calibrate", "apply", L["load"], "--calibration", L["cal"]]),
}


@pytest.mark.parametrize("name", sorted(RECIPES))
def test_library_equals_cli_dataset_by_dataset(cli, logs, tmp_path, name):
    from robconf.io import open_log

    make_step, command = RECIPES[name]
    step, source = make_step(logs)
    result = step.compute(source)
    out = tmp_path / "cli.h5"
    res = cli(*command(logs), "-o", out, "-q")
    assert res.exit_code == 0, res.output
    with open_log(out) as reader:
        cli_out: dict[str, np.ndarray] = {}
        for path in result.groups():
            cli_out.update(_datasets(reader, "/" + path))
    _same(_result_datasets(result), cli_out)


def test_calibrate_fit_library_equals_cli(cli, logs, tmp_path):
    from robconf.calibration import Calibration, CalibrationFit

    step = step_class("calibrate-fit")(load_signal="robot/F_H")
    result = step.compute({"zero": logs["zero"], "equilibration": logs["equil"], "loads": [logs["load"]]})
    out = tmp_path / "cal.h5"
    res = cli("calibrate", "fit", "--zero", logs["zero"], "--equilibration", logs["equil"], "--load", logs["load"],
              "--load-signal", "robot/F_H", "-o", out, "-q")
    assert res.exit_code == 0, res.output
    ours, theirs = result.calibration.to_tree(), Calibration.load(out).to_tree()
    for key, value in ours.items():
        if isinstance(value, np.ndarray):
            np.testing.assert_array_equal(value, theirs[key], err_msg=key)
    assert CalibrationFit.from_log(out).summary() == result.summary()


def test_train_orientation_library_equals_cli(cli, tmp_path):
    from robconf.orientation import OrientationTraining

    files = []
    for subject in (1, 2):
        path = tmp_path / f"S{subject}-LF.h5"
        robconf.simulate("grasp-orientation", seed=10 * subject, subject=subject, recording="LF", **SMALL).save(path)
        files.append(path)
    step = step_class("train-orientation")(evaluate="none")
    result = step.compute({"logs": files})
    out = tmp_path / "model.h5"
    res = cli("train-orientation", *files, "--evaluate", "none", "-o", out, "-q")
    assert res.exit_code == 0, res.output
    theirs = OrientationTraining.from_log(out)
    assert theirs.model.classes == result.model.classes
    assert theirs.model.info["training_frames"] == result.model.info["training_frames"]
    probe = result.data.X[:50]
    np.testing.assert_array_equal(theirs.model.pipeline.predict_proba(probe),
                                  result.model.pipeline.predict_proba(probe))


def test_import_library_equals_cli(cli, tmp_path):
    from robconf.io import open_log

    src = tmp_path / "lab.csv"
    t = np.arange(50) * 0.01
    src.write_text("time,F [N],x\n" + "".join(f"{a:.2f},{np.sin(a):.6f},{a * a:.6f}\n" for a in t))
    result = step_class("import")(time_column="time", streams=["robot"]).compute(src)
    out = tmp_path / "cli.h5"
    res = cli("import", src, "--time-column", "time", "--stream", "robot", "-o", out, "-q")
    assert res.exit_code == 0, res.output
    with open_log(out) as theirs:
        for name in ("F", "x"):
            ours = result.log.signal(f"robot/{name}")
            np.testing.assert_array_equal(ours.values, theirs.read_signal(f"robot/{name}")[1])
            np.testing.assert_array_equal(ours.time, theirs.read_signal(f"robot/{name}")[0])


def test_steps_without_a_recipe_are_named():
    """Every step has a library == CLI check, except the ones listed here with the reason."""
    without = {"predict-orientation": "needs a trained model (tests/test_orientation_cli.py compares it)",
               "calibrate-fit": "its output is a calibration file: test_calibrate_fit_library_equals_cli",
               "train-orientation": "its output is a model file: test_train_orientation_library_equals_cli",
               "import": "its input is a lab file, not a log: test_import_library_equals_cli"}
    assert set(STEPS) == set(RECIPES) | set(without)


# --------------------------------------------------------------------------- files closed
def test_compute_on_a_path_closes_the_file(logs):
    step = step_class("detect-reactions")()
    result = step.compute(logs["reaction"])
    assert not result._reader._file.id.valid  # the file compute opened is closed
    fig, _ = result.plot()  # what the figure reads was taken into memory before the close
    assert fig is not None
    apply = step_class("calibrate-apply")(logs["cal"]).compute(logs["load"])
    assert not apply.reader._file.id.valid
    assert apply.summary()["frames"] == len(apply.to_frame())


def test_compute_on_an_open_log_leaves_it_open(logs):
    log = robconf.read_log(logs["reaction"])
    try:
        step_class("detect-reactions")().compute(log)
        assert log.reader._file.id.valid
    finally:
        log.close()


# --------------------------------------------------------------------------- parameter docs, live timing
def test_parameter_docs_written_once_fill_docstrings_and_help():
    from robconf._docs import DOCS, cli_help
    from robconf.reactions import DetectReactions
    from robconf.reactions.detector import ReactionDetector

    doc = DetectReactions.__doc__ or ""
    assert "%(" not in doc
    assert f"k : float\n        {DOCS['k'][1]} Default 4.0." in doc  # the default from ReactionDetector's signature
    assert inspect.signature(DetectReactions).parameters["k"].default == \
        inspect.signature(ReactionDetector).parameters["k"].default
    assert cli_help("min_increase") == ("Smallest increase, in F_G's unit; by default the larger of --min-snr x "
                                        "noise SD and, from rest, 10 % of the robust force range or, from a held "
                                        "force, --min-increase-pct of it.")
    assert "default" not in cli_help("cutoff").lower()  # --help never restates a step default


def test_cli_help_comes_from_the_docs(cli):
    from robconf._docs import cli_help

    res = cli("detect-reactions", "--help")
    assert res.exit_code == 0
    flat = " ".join(res.stdout.split())
    assert " ".join(cli_help("baseline_window").split()) in flat


@pytest.mark.parametrize("param", ["scorer_delay", "inlet_timeout"])
@pytest.mark.parametrize("bad", [-1.0, 0.0, math.nan, math.inf])
def test_live_timing_validated_in_the_library(param, bad):
    from robconf.live import LiveSession
    from robconf.scoring.spec import read_spec

    spec = read_spec(Path(__file__).parent.parent / "configs" / "role-change.yaml")
    with pytest.raises(ParameterError) as err:  # before any LSL outlet is created
        LiveSession(spec, "robconf-test", **{param: bad})
    assert err.value.param == param


@pytest.mark.parametrize("flag", ["--scorer-delay", "--inlet-timeout"])
def test_live_timing_error_names_the_flag(cli, flag):
    spec = Path(__file__).parent.parent / "configs" / "role-change.yaml"
    res = cli("live", "--task", spec, flag, "-1", "--timeout", "0.1")
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"error: {flag} must be")
