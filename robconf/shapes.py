"""Reward and penalty shapes: an observation x to an amount in [0, m] (SPEC §4.1).

Every shape maps NaN to NaN (a dropout: the arc carries no flow at that step, counted in
``quality``), so callers can tell "no flow because of the shape" from "no data".
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.special import expit

__all__ = ["evaluate_shape", "SHAPE_FUNCTIONS"]


def _linear(x, m, zero, full):
    u = (x - zero) / (full - zero)
    return m * np.clip(u, 0.0, 1.0)


def _step(x, m, at, above=True):
    hit = (x >= at) if above else (x <= at)
    return np.where(hit, m, 0.0)


def _exponential(x, m, zero, full):
    u = (x - zero) / (full - zero)
    # -expm1(-3u) == 1 - e^{-3u}, accurate for small u; u < 0 gives 0
    with np.errstate(over="ignore"):
        return np.where(u >= 0, m * -np.expm1(-3.0 * np.maximum(u, 0.0)), 0.0)


def _sigmoid(x, m, mid, width):
    return m * expit((x - mid) / width)


def _gaussian(x, m, center, sigma):
    z = (x - center) / sigma
    return m * np.exp(-0.5 * z * z)


def _band(x, m, low, high, margin):
    outside = np.maximum(np.maximum(low - x, x - high), 0.0)
    return m * np.minimum(outside / margin, 1.0)


def _table(x, m, x_pts, y_pts):
    return m * np.interp(x, np.asarray(x_pts, float), np.asarray(y_pts, float))


def _constant(x, m):
    return np.full(np.shape(x), m, dtype=np.float64)


SHAPE_FUNCTIONS = {
    "linear": _linear,
    "step": _step,
    "exponential": _exponential,
    "sigmoid": _sigmoid,
    "gaussian": _gaussian,
    "band": _band,
    "table": _table,
    "constant": _constant,
}


def evaluate_shape(shape: str, x: np.ndarray, m: float, params: dict[str, Any]) -> np.ndarray:
    """The amount of one arc at each step.

    Parameters
    ----------
    shape : str
        One of :data:`SHAPE_FUNCTIONS`.
    x : array_like
        Observation values; NaN where there is no data.
    m : float
        The arc's maximum (its ``max``, default τ).
    params : dict
        The shape's parameters (``zero``/``full``, ``at``/``above``, ``mid``/``width``,
        ``center``/``sigma``, ``low``/``high``/``margin``, ``x``/``y``).

    Returns
    -------
    ndarray of float64
        In [0, m], NaN where ``x`` is NaN.
    """
    x = np.asarray(x, dtype=np.float64)
    p = dict(params)
    if shape == "table":
        p = {"x_pts": p.pop("x"), "y_pts": p.pop("y")}
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        out = np.asarray(SHAPE_FUNCTIONS[shape](x, float(m), **p), dtype=np.float64)
    return np.where(np.isnan(x), np.nan, out)
