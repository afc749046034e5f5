"""The ``calibrate-fit`` step (docs/method.md §2): :class:`FitCalibration` and its result.

Unlike the steps that add a group to one log, fitting reads several recordings, each in its
role, and writes a calibration file of its own. Its input contract is a mapping
``{"zero": path, "equilibration": path or None, "loads": [path, ...]}`` (:data:`ROLES`);
:func:`robconf.base.run_step` checks the output against every input, computes, and saves the
file with :meth:`CalibrationFit.save`.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Mapping
from typing import Any, ClassVar

import numpy as np

from .._params import Interval, validate_params
from ..base import Group, Result, Step
from ..exceptions import ParameterError, UsageError
from .fit import FIT_CONSTRAINTS, LoadRecording, _check_gain_bounds, fit_calibration
from .model import CALIBRATION_GROUP, FORCE_FORMULAS, RAW_SIGNAL, Calibration

__all__ = ["ROLES", "FitCalibration", "CalibrationFit"]

#: the roles of the recordings ``FitCalibration.compute`` takes, and whether each is required
ROLES: dict[str, bool] = {"zero": True, "equilibration": False, "loads": False}


class FitCalibration(Step):
    """Fit a grip-sensor calibration from a zero, an equilibration and known-load recordings.

    Parameters
    ----------
    model : {"power", "linear", "cell-power"}
        Force model of the total S: F = a·S^b, F = a·S, or F = a·Σ p_i^b (independent of the
        contact area).
    signal : str
        Raw grip signal (integer counts) in every recording.
    noise_k : float
        Noise floor k: p = max(0, raw − offset − k·noise)·gain (≥ 0).
    active_threshold : float
        A cell is active when its raw value is above this (thesis: 25).
    gain_bounds : (float, float)
        Lower and upper gain bound, 0 < low < 1 < high.
    min_load_fraction : float
        Frames whose known load is below this fraction of the recording's peak are left out.
    min_load_n : float
        A known-load recording whose load never reaches this (N) is an error.
    load_signal : str, optional
        Known-load signal in each load recording, e.g. ``robot/F_H`` (N; a vector gives its
        magnitude). Exactly one of ``load_signal`` and ``load_value`` with load recordings.
    load_value : list of float, optional
        Known constant load(s), N (> 0): one for every load recording, or one per recording.
    progress : callable, optional
        ``progress(done, total)`` per recording read.

    Examples
    --------
    >>> step = FitCalibration(load_signal="robot/F_H")                       # doctest: +SKIP
    >>> fit = step.compute({"zero": "z.h5", "equilibration": "e.h5", "loads": ["l.h5"]})  # doctest: +SKIP
    >>> fit.save("cal.h5"); fit.summary()["r2"]                              # doctest: +SKIP
    """

    name = "calibrate-fit"
    group = CALIBRATION_GROUP
    #: compute takes a mapping of recordings (:data:`ROLES`) and the result is a file of its own
    takes: ClassVar[str] = "recordings"
    _parameter_constraints: ClassVar[dict[str, list[Any]]] = {
        **FIT_CONSTRAINTS,
        "load_signal": ["string", None],
        "load_value": ["finite_list", None],
        "progress": [Callable, None],
    }

    def __init__(
        self,
        *,
        model: str = "power",
        signal: str = RAW_SIGNAL,
        noise_k: float = 2.0,
        active_threshold: float = 25.0,
        gain_bounds: tuple[float, float] = (0.2, 5.0),
        min_load_fraction: float = 0.05,
        min_load_n: float = 2.0,
        load_signal: str | None = None,
        load_value: list[float] | None = None,
        progress: Callable[[int, int], None] | None = None,
    ):
        self.model = model
        self.signal = signal
        self.noise_k = noise_k
        self.active_threshold = active_threshold
        self.gain_bounds = gain_bounds
        self.min_load_fraction = min_load_fraction
        self.min_load_n = min_load_n
        self.load_signal = load_signal
        self.load_value = load_value
        self.progress = progress

    def _check(self) -> None:
        _check_gain_bounds(self.gain_bounds, "gain_bounds", self.name)
        if self.load_signal is not None and self.load_value is not None:
            raise ParameterError("load_value", "None when load_signal is given (one known load)", self.load_value,
                                 self.name)
        if self.load_signal is not None and not self.load_signal.strip():
            raise ParameterError("load_signal", "a signal address", self.load_signal, self.name)
        for value in self.load_value or ():
            validate_params({"load_value": [Interval(float, 0, None, closed="neither")]}, {"load_value": value},
                            self.name)

    def input_paths(self, recordings: Mapping[str, Any]) -> list[str | os.PathLike]:
        """Every file of ``recordings`` (checked as :data:`ROLES` says), for the output check.

        Raises
        ------
        UsageError
            A role unknown or missing, or load values that do not match the load recordings.
        """
        if not isinstance(recordings, Mapping):
            raise UsageError(f"{self.name} takes a mapping of recordings, got {type(recordings).__name__}",
                             self.name, "roles: " + ", ".join(ROLES))
        unknown = sorted(set(recordings) - set(ROLES))
        if unknown:
            raise UsageError(f"unknown recording role {unknown[0]!r}", self.name, "roles: " + ", ".join(ROLES))
        if recordings.get("zero") is None:
            raise UsageError("no zero recording", self.name, "give the recording with nothing on the bar")
        loads = list(recordings.get("loads") or [])
        values = list(self.load_value or [])
        if loads and self.load_signal is None and not values:
            raise UsageError("known-load recordings need the known load", self.name,
                             "give load_signal (e.g. robot/F_H) or load_value (N)")
        if values and (not loads or len(values) not in (1, len(loads))):
            need = f"one value for all {len(loads)} known-load recordings, or one per recording" if loads \
                else "None without known-load recordings"
            raise ParameterError("load_value", need, values, self.name)
        eq = recordings.get("equilibration")
        return [recordings["zero"], *([eq] if eq is not None else []), *loads]

    def compute(self, log: Any, *, verbose: Any = None) -> CalibrationFit:
        """Fit the calibration from ``{"zero": ..., "equilibration": ..., "loads": [...]}`` (paths).

        Parameters
        ----------
        log : mapping of str to path or list of paths
            The recordings by role (:data:`ROLES`); named ``log`` as in every step.
        verbose : bool or str, optional

        Returns
        -------
        CalibrationFit
        """
        from .._logging import use_log_level

        with use_log_level(verbose):
            self.check()
            self.input_paths(log)
            loads = [str(p) for p in log.get("loads") or []]
            values = list(self.load_value or [])
            recs = [LoadRecording(p, signal=self.load_signal,
                                  value=(values[i] if len(values) > 1 else values[0]) if values else None)
                    for i, p in enumerate(loads)]
            eq = log.get("equilibration")
            cal, readers = fit_calibration(
                str(log["zero"]), None if eq is None else str(eq), recs, model=self.model, signal=self.signal,
                noise_k=self.noise_k, active_threshold=self.active_threshold,
                gain_bounds=(float(self.gain_bounds[0]), float(self.gain_bounds[1])),
                min_load_fraction=self.min_load_fraction, min_load_n=self.min_load_n, progress=self.progress)
        parameters = {"zero": str(log["zero"]), "equilibration": None if eq is None else str(eq), "load": loads,
                      "load_signal": self.load_signal, "load_value_n": values, "model": self.model,
                      "gain_bounds": list(self.gain_bounds), "noise_k": self.noise_k,
                      "active_threshold": self.active_threshold, "min_load_fraction": self.min_load_fraction,
                      "signal": self.signal}
        return CalibrationFit(cal, parameters, readers)

    def _compute(self, log: Any) -> CalibrationFit:
        return self.compute(log)


class CalibrationFit(Result):
    """A fitted calibration: the file ``calibrate fit`` writes and the numbers it prints.

    Attributes
    ----------
    calibration : Calibration
    parameters : dict
        What it was fitted with (recorded as provenance).
    """

    group = CALIBRATION_GROUP

    def __init__(self, calibration: Calibration, parameters: dict[str, Any], readers: list[Any] | None = None):
        self.calibration = calibration
        self.parameters = parameters
        self._readers = list(readers or [])

    def groups(self) -> dict[str, Group]:
        """The calibration tree (offset, noise, gain, dead and hot cells, force model) as groups."""
        from .apply import _tree_groups

        return _tree_groups(self.group, self.calibration.to_tree())

    def save(self, path: str | os.PathLike) -> None:
        """Write the calibration file (atomically), with the provenance of the recordings read."""
        self.calibration.save(path, provenance=self.provenance(), readers=self._readers)

    @classmethod
    def from_log(cls, log: Any) -> CalibrationFit:
        """The fit from a calibration file (``calibrate fit``'s output; ``log`` is its path).

        Parameters
        ----------
        log : path-like
            A calibration file.

        Returns
        -------
        CalibrationFit
            Its summary is the one ``calibrate fit`` printed (the fit statistics are stored).

        Raises
        ------
        ModelError
            Not a calibration file.
        """
        return cls(Calibration.load(log), {})

    def summary(self) -> dict[str, Any]:
        """Sensor shape, dead and hot cells, offsets, noise, gains (clipped), the force model and its fit."""
        cal = self.calibration
        info = cal.info
        gf = info.get("gain_fit", {}) or {}
        ff = info.get("force_fit", {}) or {}
        live = ~(cal.dead | cal.hot)
        has_force = cal.force_model != "none"
        return {
            "sensor_shape": list(cal.shape),
            "cells": int(cal.dead.size),
            "dead_cells": [[int(r), int(c)] for r, c in np.argwhere(cal.dead)],
            "hot_cells": [[int(r), int(c)] for r, c in np.argwhere(cal.hot)],
            "offset_median": float(np.median(cal.offset[live])) if live.any() else None,
            "noise_median": float(np.median(cal.noise[live])) if live.any() else None,
            "gain_min": float(cal.gain[live].min()) if live.any() else None,
            "gain_max": float(cal.gain[live].max()) if live.any() else None,
            "gains_clipped_low": int(gf.get("gains_clipped_low", 0)),
            "gains_clipped_high": int(gf.get("gains_clipped_high", 0)),
            "gain_bounds": json.loads(b) if isinstance(b := gf.get("gain_bounds"), str) else b,  # as the file has it
            "equilibration_loaded_frames": gf.get("loaded_frames"),
            "force_model": cal.force_model,
            "force_formula": FORCE_FORMULAS[cal.force_model],
            "force_a": float(cal.force_coef[0]) if has_force else None,
            "force_b": float(cal.force_coef[1]) if has_force else None,
            "r2": ff.get("r2"),
            "rmse_n": ff.get("rmse_n"),
            "max_abs_residual_n": ff.get("max_abs_residual_n"),
            "median_rel_error": ff.get("median_rel_error"),
            "force_points": ff.get("points"),
            "load_min_n": ff.get("load_min_n"),
            "load_max_n": ff.get("load_max_n"),
        }
