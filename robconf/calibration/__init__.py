"""Grip sensor calibration (docs/method.md §2): fit from recordings, apply to logs chunk by chunk.

- :mod:`.fit`: :func:`fit_calibration` from a zero, an equilibration and known-load recordings;
- :mod:`.fit_step`: the ``calibrate-fit`` step :class:`FitCalibration` (recordings by role in,
  a calibration file out) and its result :class:`CalibrationFit`;
- :mod:`.model`: the fitted :class:`Calibration`, its file, and
  :meth:`Calibration.apply_frames` on a chunk of raw frames;
- :mod:`.cells`: the per-cell pieces (fill of bad cells, circular centre of pressure);
- :mod:`.apply`: the ``calibrate-apply`` step :class:`ApplyCalibration` and
  :func:`apply_calibration`, streamed; :func:`calibrated_chunks`, the calibrated cells of a log
  for any step (from a stored cube, or recomputed from the raw counts and the embedded calibration).
"""

from __future__ import annotations

from .apply import (
    PRESSURE_COMPRESSION,
    PRESSURE_DTYPES,
    ApplyCalibration,
    CalibratedGrip,
    apply_calibration,
    calibrated_chunks,
    read_ahead,
)
from .cells import CalibratedFrames, circular_cop, fill_map
from .fit import FIT_CONSTRAINTS, LoadRecording, fit_calibration, fit_force_model, fit_gains, fit_offsets, parse_force
from .fit_step import CalibrationFit, FitCalibration
from .model import (
    CALIBRATED_GROUP,
    CALIBRATED_UNIT,
    CALIBRATION_GROUP,
    FORCE_FORMULAS,
    RAW_SIGNAL,
    Calibration,
    cell_pitch,
)

__all__ = [
    "CALIBRATION_GROUP",
    "CALIBRATED_GROUP",
    "CALIBRATED_UNIT",
    "RAW_SIGNAL",
    "FORCE_FORMULAS",
    "FIT_CONSTRAINTS",
    "PRESSURE_COMPRESSION",
    "PRESSURE_DTYPES",
    "Calibration",
    "CalibratedFrames",
    "LoadRecording",
    "ApplyCalibration",
    "FitCalibration",
    "CalibrationFit",
    "CalibratedGrip",
    "fit_calibration",
    "fit_offsets",
    "fit_gains",
    "fit_force_model",
    "apply_calibration",
    "calibrated_chunks",
    "read_ahead",
    "cell_pitch",
    "fill_map",
    "circular_cop",
    "parse_force",
]
