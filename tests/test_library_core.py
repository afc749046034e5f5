"""The library's core: parameter constraints, Log (file and memory), Step/Result/run_step, logging."""

from __future__ import annotations

import json
import logging
import math

import h5py
import numpy as np
import pytest

import robconf
from robconf._params import Interval, Length, Options, validate_params
from robconf.base import Group, Result, Step, run_step
from robconf.exceptions import DataError, ParameterError, UsageError


# --------------------------------------------------------------------------- constraints
@pytest.mark.parametrize("value, ok", [(0.0, False), (1e-9, True), (5, True), (math.inf, False), (math.nan, False),
                                       (True, False), ("1", False)])
def test_interval_open_left(value, ok):
    assert Interval(float, 0, None, closed="neither").is_satisfied_by(value) is ok


def test_interval_integral_and_closed_ends():
    c = Interval(int, 1, 3, closed="both")
    assert [c.is_satisfied_by(v) for v in (0, 1, 3, 4, 2.0)] == [False, True, True, False, False]
    assert str(c) == "an integer in [1, 3]"
    assert str(Interval(float, 0, 1, closed="neither")) == "a number in (0, 1)"


def test_validate_params_names_the_parameter_and_the_owner():
    constraints = {"noise_k": [Interval(float, 0, None, closed="neither")], "mode": [Options("a", "b"), None]}
    validate_params(constraints, {"noise_k": 2.0, "mode": None}, "detect_reactions")
    with pytest.raises(ParameterError, match=r"noise_k must be a number > 0, got -1 \(parameter noise_k of detect_reactions\)"):
        validate_params(constraints, {"noise_k": -1, "mode": "a"}, "detect_reactions")
    with pytest.raises(ParameterError, match=r"mode must be one of 'a', 'b' or None, got 'c'"):
        validate_params(constraints, {"noise_k": 1, "mode": "c"}, "detect_reactions")


def test_parameter_error_renamed_to_a_flag():
    err = ParameterError("noise_k", "a number > 0", -1.0, "detect_reactions").renamed("--k")
    assert str(err) == "--k must be a number > 0, got -1.0 (--k)"
    assert err.exit_code == 2 and err.param == "noise_k"


def test_length_constraint():
    c = Length(3, Interval(float, 0, None, closed="neither"))
    assert c.is_satisfied_by([1, 2, 3]) and not c.is_satisfied_by([1, 2]) and not c.is_satisfied_by([1, 0, 2])
    assert not c.is_satisfied_by("abc")


# --------------------------------------------------------------------------- Log
def _memory_log():
    t = np.arange(5) / 10
    return robconf.Log.from_streams(
        {"robot": {"time": t, "F_H": np.array([1.0, 2.0, 4.0, 8.0, 16.0]), "p": np.arange(10.0).reshape(5, 2)}},
        meta={"subject": "S1", "scenario": "test"}, units={"robot/F_H": "N"})


def test_log_from_streams_reads_like_a_file(tmp_path):
    log = _memory_log()
    assert log.path is None and log.streams == {"robot": ["F_H", "p"]}
    sig = log.signal("robot/F_H")
    assert sig.unit == "N" and sig.values.tolist() == [1, 2, 4, 8, 16]
    assert log.signal("robot/p[1]").values.tolist() == [1, 3, 5, 7, 9]
    frame = log.to_frame("robot")
    assert list(frame.columns) == ["F_H", "p[0]", "p[1]"] and frame.index.name == "time"
    out = log.save(tmp_path / "a.h5")
    back = robconf.read_log(out)
    assert back.meta["subject"] == "S1" and back.streams == log.streams
    assert back.signal("robot/F_H").values.tolist() == sig.values.tolist()
    back.close()


def test_log_from_streams_refuses_ragged_signals():
    with pytest.raises(DataError, match="signal has 2 samples but its time has 3"):
        robconf.Log.from_streams({"r": {"time": [0.0, 1.0, 2.0], "x": [1.0, 2.0]}})
    with pytest.raises(UsageError, match="must be a Stream or a mapping with a 'time' array"):
        robconf.Log.from_streams({"r": [1, 2]})


def test_log_validation_applies_in_memory_too():
    with pytest.raises(DataError, match="strictly increasing"):
        robconf.Log.from_streams({"r": {"time": [0.0, 0.0, 1.0], "x": [1.0, 2.0, 3.0]}})


class _Doubled(Result):
    group = "doubled"

    def __init__(self, time, values, factor):
        self.time, self.values = time, values
        self.parameters = {"factor": factor}

    def groups(self):
        return {"doubled": Group({"time": self.time, "x": self.values}, {"factor": self.parameters["factor"]},
                                 {"time": "s"})}

    def summary(self):
        return {"sum": float(self.values.sum())}

    def plot(self):
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots()
        ax.plot(self.time, self.values)
        return fig, ax


class _Double(Step):
    name = "double"
    _parameter_constraints = {"factor": [Interval(float, 0, None, closed="neither")], "signal": ["string"]}

    def __init__(self, signal="robot/F_H", factor=2.0):
        self.signal = signal
        self.factor = factor

    def _compute(self, log):
        sig = log.signal(self.signal)
        return _Doubled(sig.time, sig.values * self.factor, self.factor)


def test_with_results_overlays_and_save_writes_provenance(tmp_path):
    log = _memory_log()
    res = _Double(factor=3.0).compute(log)
    log2 = log.with_results(res)
    assert "doubled" not in log.results and log2.results == ["doubled"]
    assert log2.signal("/doubled/x").values.tolist() == [3, 6, 12, 24, 48]
    log2.save(tmp_path / "b.h5")
    with h5py.File(tmp_path / "b.h5") as f:
        assert json.loads(f["doubled"].attrs["parameters"]) == {"factor": 3.0}
        assert f["doubled/time"].attrs["unit"] == "s"
        assert "streams/robot/F_H" in f


def test_step_checks_parameters_before_reading():
    with pytest.raises(ParameterError, match="factor must be a number > 0, got 0"):
        _Double(factor=0).compute("/nonexistent.h5")
    step = _Double()
    assert step.get_params() == {"signal": "robot/F_H", "factor": 2.0}
    with pytest.raises(UsageError, match="double has no parameter 'k'"):
        step.set_params(k=1)


def test_run_step_writes_atomically_with_figure(tmp_path):
    src = _memory_log().save(tmp_path / "in.h5")
    before = src.read_bytes()
    res = run_step(_Double(), src, tmp_path / "out.h5", plot=tmp_path / "fig.png")
    assert res.summary() == {"sum": 62.0}
    assert (tmp_path / "fig.png").stat().st_size > 0 and src.read_bytes() == before
    back = robconf.read_log(tmp_path / "out.h5")
    assert back.signal("/doubled/x").values.tolist() == [2, 4, 8, 16, 32]
    back.close()
    # re-running replaces its own group only
    run_step(_Double(factor=1.0), tmp_path / "out.h5", tmp_path / "out2.h5")
    with h5py.File(tmp_path / "out2.h5") as f:
        assert f["doubled/x"][...].tolist() == [1, 2, 4, 8, 16]


def test_run_step_failing_figure_leaves_no_output(tmp_path):
    src = _memory_log().save(tmp_path / "in.h5")

    class Broken(_Doubled):
        def plot(self):
            raise DataError("cannot draw")

    class BrokenStep(_Double):
        def _compute(self, log):
            r = super()._compute(log)
            return Broken(r.time, r.values, r.parameters["factor"])

    with pytest.raises(DataError, match="cannot draw"):
        run_step(BrokenStep(), src, tmp_path / "out.h5", plot=tmp_path / "fig.png")
    assert not (tmp_path / "out.h5").exists()
    assert not list(tmp_path.glob(".*robconf-tmp"))


def test_run_step_refuses_figure_over_output(tmp_path):
    src = _memory_log().save(tmp_path / "in.h5")
    with pytest.raises(UsageError, match="unknown figure format"):
        run_step(_Double(), src, tmp_path / "same.h5", plot=tmp_path / "same.h5")


def test_verbose_sets_the_level_for_one_call(caplog):
    from robconf._logging import logger, use_log_level

    caplog.handler.setLevel(logging.DEBUG)
    with use_log_level("warning"):
        with use_log_level("debug"):
            assert logger.getEffectiveLevel() == logging.DEBUG
            logger.debug("detail")
        logger.debug("hidden")
    assert [r.getMessage() for r in caplog.records if r.name == "robconf"] == ["detail"]
    with pytest.raises(ParameterError, match="verbose must be"):
        with use_log_level("loud"):
            pass


def test_top_level_names_resolve():
    for name in ("read_log", "Log", "Signal", "run_step", "read_spec", "Step", "Result"):
        assert getattr(robconf, name) is not None
    assert "score" in dir(robconf)
