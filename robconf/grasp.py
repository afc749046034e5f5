"""Established-grasp detection and grasp-pattern features (docs/method.md §3, thesis Fig 3.7).

A hand closing on the handlebar shows as a rise of the total pressure and of the number of
active cells (cells reading over 25 counts, thesis Fig 3.7); once both have risen and
settled the grasp is *established*, and only those frames say where the hand is. The
detector here finds contact spans (enough active cells), takes each span's plateau level of
total pressure and active-cell count, and marks the frames where both are within a tolerance
of their plateau and the total pressure changes slowly. Every threshold is a parameter of
:class:`GraspDetector` and reported with the result.

Features (docs/method.md §3): cell pressures normalised by the frame's total, so a firm and a light
grip of the same hand at the same place look alike.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from ._params import Interval, validate_params
from ._util import true_runs

__all__ = [
    "GRASP_CONSTRAINTS",
    "GraspDetector",
    "GraspDetection",
    "frame_stats",
    "clean_frames",
    "normalised_features",
    "moving_mean",
]


def moving_mean(x: np.ndarray, n: int) -> np.ndarray:
    """Centred moving mean over ``n`` samples (shorter windows at the ends), float64.

    Parameters
    ----------
    x : ndarray (T,)
        The values.
    n : int
        Window, samples.

    Returns
    -------
    ndarray (T,)
        The moving mean.
    """
    x = np.asarray(x, dtype=np.float64)
    if n <= 1 or len(x) == 0:
        return x.copy()
    c = np.concatenate(([0.0], np.cumsum(x)))
    idx = np.arange(len(x))
    lo = np.clip(idx - (n - 1) // 2, 0, len(x))
    hi = np.clip(idx + n // 2 + 1, 0, len(x))
    return (c[hi] - c[lo]) / (hi - lo)


@dataclass
class GraspDetection:
    """What :meth:`GraspDetector.detect` found.

    Parameters
    ----------
    established : ndarray of bool (T,)
        Frames of an established grasp.
    contact : ndarray of bool (T,)
        Frames with the hand on the bar (enough active cells).
    grasp : ndarray of int32 (T,)
        Number of the established-grasp span each frame belongs to, -1 elsewhere.
    spans : dict of ndarray
        One row per established span: ``start``, ``end`` (seconds), ``frames``, ``level``
        (plateau total), ``active`` (plateau active-cell count).
    parameters : dict
        The detector's thresholds.
    """

    established: np.ndarray
    contact: np.ndarray
    grasp: np.ndarray
    spans: dict[str, np.ndarray]
    parameters: dict

    @property
    def n_established(self) -> int:
        """Number of frames of an established grasp."""
        return int(self.established.sum())


_FRACTION = Interval(float, 0, 1, closed="neither")
#: What each parameter of :class:`GraspDetector` accepts (checked when one is made).
GRASP_CONSTRAINTS: dict[str, list[Any]] = {
    "active_threshold": [Interval(float, 0, None)],
    "min_active": [Interval(int, 1, None)],
    "smooth_s": [Interval(float, 0, None)],
    "level_tol": [_FRACTION],
    "active_tol": [_FRACTION],
    "max_rate": [Interval(float, 0, None, closed="neither")],
    "min_duration_s": [Interval(float, 0, None)],
}


@dataclass(frozen=True)
class GraspDetector:
    """Finds the frames of an established grasp from total pressure and active-cell count.

    Parameters
    ----------
    active_threshold : float
        A cell is active when its raw value exceeds this (thesis: 25 counts).
    min_active : int
        Active cells needed for the hand to be on the bar.
    smooth_s : float
        Width of the centred moving mean applied to both curves (removes tremor), seconds.
    level_tol : float
        Settled: the smoothed total within ``level_tol`` (relative) of the span's plateau.
    active_tol : float
        Settled: the smoothed active count at least ``1 - active_tol`` of the plateau's.
    max_rate : float
        Settled: ``|d total / dt|`` at most ``max_rate`` plateau levels per second.
    min_duration_s : float
        Established spans shorter than this are dropped.
    """

    active_threshold: float = 25.0
    min_active: int = 20
    smooth_s: float = 0.1
    level_tol: float = 0.12
    active_tol: float = 0.12
    max_rate: float = 0.6
    min_duration_s: float = 0.3

    def __post_init__(self) -> None:
        validate_params(GRASP_CONSTRAINTS, asdict(self), "GraspDetector")

    def parameters(self) -> dict[str, Any]:
        """The thresholds as a plain dict (reported and stored with results).

        Returns
        -------
        dict
            Parameter name to value.
        """
        return {k: (float(v) if isinstance(v, float) else int(v)) for k, v in asdict(self).items()}

    def detect(self, time: np.ndarray, total: np.ndarray, active: np.ndarray) -> GraspDetection:
        """Mark the established-grasp frames.

        Parameters
        ----------
        time : ndarray (T,)
            Frame times, seconds, increasing.
        total : ndarray (T,)
            Total pressure per frame (any unit; only ratios matter).
        active : ndarray (T,)
            Active-cell count per frame.

        Returns
        -------
        GraspDetection
            The established frames, their spans and the thresholds used.
        """
        time = np.asarray(time, dtype=np.float64)
        n = len(time)
        dt = float(np.median(np.diff(time))) if n > 1 else 1.0
        width = max(1, int(round(self.smooth_s / dt)))
        s_total = moving_mean(total, width)
        s_active = moving_mean(active, width)
        contact = np.asarray(active) >= self.min_active
        rate = np.gradient(s_total, time) if n > 1 else np.zeros(n)
        established = np.zeros(n, dtype=bool)
        starts, stops = true_runs(contact)
        levels = np.zeros(n)
        alevels = np.zeros(n)
        # One plateau per contact span (a loop over grasps, not over frames).
        for a, b in zip(starts, stops):
            seg = s_total[a:b]
            top = seg >= 0.5 * seg.max()
            levels[a:b] = np.median(seg[top]) if seg.max() > 0 else 0.0
            alevels[a:b] = np.median(s_active[a:b][top])
        with np.errstate(invalid="ignore", divide="ignore"):
            settled = (
                contact
                & (levels > 0)
                & (np.abs(s_total / levels - 1.0) <= self.level_tol)
                & (s_active >= (1.0 - self.active_tol) * alevels)
                & (np.abs(rate) <= self.max_rate * levels)
            )
        min_frames = max(1, int(round(self.min_duration_s / dt)))
        e_starts, e_stops = true_runs(settled)
        keep = (e_stops - e_starts) >= min_frames
        grasp = np.full(n, -1, dtype=np.int32)
        for i, (a, b) in enumerate(zip(e_starts[keep], e_stops[keep])):
            established[a:b] = True
            grasp[a:b] = i
        a, b = e_starts[keep], e_stops[keep]
        spans = {
            "start": time[a] if len(a) else np.zeros(0),
            "end": time[b - 1] if len(b) else np.zeros(0),
            "frames": (b - a).astype(np.int64),
            "level": levels[a] if len(a) else np.zeros(0),
            "active": alevels[a] if len(a) else np.zeros(0),
        }
        return GraspDetection(established, contact, grasp, spans, self.parameters())


def frame_stats(raw: np.ndarray, pressure: np.ndarray, active_threshold: float) -> tuple[np.ndarray, np.ndarray]:
    """Total pressure and active-cell count of each frame.

    Parameters
    ----------
    raw : ndarray (N, rows, cols)
        Raw counts (the active-cell count is taken on these, as in the thesis).
    pressure : ndarray (N, rows, cols)
        The cleaned or calibrated pressure whose sum is the total.

    active_threshold : float
        A cell with a raw count above this is active (25 in the thesis).

    Returns
    -------
    total : ndarray (N,)
        Sum of ``pressure`` per frame.
    active : ndarray (N,)
        Active cells per frame.
    """
    total = pressure.reshape(len(pressure), -1).sum(axis=1, dtype=np.float64)
    active = (raw.reshape(len(raw), -1) > active_threshold).sum(axis=1).astype(np.int32)
    return total, active


def clean_frames(raw: np.ndarray, floor: float, ignore: np.ndarray | None = None) -> np.ndarray:
    """Raw counts with the resting level removed, for use without a calibration.

    Cells at or below ``floor`` counts (offset plus noise) read 0; cells in ``ignore``
    (stuck cells) read 0. Returns float32 of the same shape.

    Parameters
    ----------
    raw : ndarray (N, rows, cols)
        Raw counts.
    floor : float
        Resting level, counts.
    ignore : ndarray of bool (rows, cols), optional
        Cells to zero.

    Returns
    -------
    ndarray of float32 (N, rows, cols)
        The cleaned counts.
    """
    out = raw.astype(np.float32)
    out[out <= floor] = 0.0
    if ignore is not None and ignore.any():
        out[:, ignore] = 0.0
    return out


def normalised_features(pressure: np.ndarray) -> np.ndarray:
    """Cell pressures divided by the frame's total: float32 (N, rows*cols).

    A frame with no pressure gives zeros.

    Parameters
    ----------
    pressure : ndarray (N, rows, cols)
        Cell pressures.

    Returns
    -------
    ndarray of float32 (N, rows*cols)
        The features.
    """
    flat = np.asarray(pressure, dtype=np.float32).reshape(len(pressure), -1)
    total = flat.sum(axis=1, keepdims=True)
    np.maximum(total, np.finfo(np.float32).tiny, out=total)
    return flat / total
