"""Reward and penalty shapes: an observation x to an amount in [0, m] (docs/method.md §4.1).

Every shape maps NaN to NaN (a dropout: the arc carries no flow at that step, counted in
``quality``), so callers can tell "no flow because of the shape" from "no data".

Each shape is written once and serves both an offline run (x a numpy array of every step)
and the online scorer (x one Python float per step): the few operations that differ
between the two (clip, select, max/min) go through the small helpers below, which do the
same IEEE arithmetic on a float as numpy does on an array element; transcendental functions
(exp, expm1, the logistic) are always numpy's, so an online step equals the offline value
bit for bit. :func:`bind_shape` fixes a shape's maximum and parameters once (the online
scorer calls the bound function at every step without touching the spec again).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import Any

import numpy as np
from scipy.special import expit

__all__ = ["evaluate_shape", "bind_shape", "SHAPE_FUNCTIONS"]


# -- operations that work on a Python float and on a numpy array with the same results
def _clip(u, lo, hi):
    if type(u) is float:
        return min(max(u, lo), hi)
    return np.clip(u, lo, hi)


def _maximum(a, b):
    if type(a) is float and type(b) is float:
        return max(a, b)
    return np.maximum(a, b)


def _minimum(a, b):
    if type(a) is float and type(b) is float:
        return min(a, b)
    return np.minimum(a, b)


def _select(cond, a, b):
    if type(cond) is bool:
        return a if cond else b
    return np.where(cond, a, b)


# -- the shapes (x: float or array; parameters as in the spec)
def _linear(x, m, zero, full):
    u = (x - zero) / (full - zero)
    return m * _clip(u, 0.0, 1.0)


def _step(x, m, at, above=True):
    hit = (x >= at) if above else (x <= at)
    return _select(hit, m, 0.0)


def _exponential(x, m, zero, full):
    u = (x - zero) / (full - zero)
    # -expm1(-3u) == 1 - e^{-3u}, accurate for small u; u < 0 gives 0
    return _select(u >= 0, m * -np.expm1(-3.0 * _maximum(u, 0.0)), 0.0)


def _sigmoid(x, m, mid, width):
    return m * expit((x - mid) / width)


def _gaussian(x, m, center, sigma):
    z = (x - center) / sigma
    return m * np.exp(-0.5 * z * z)


def _band(x, m, low, high, margin):
    outside = _maximum(_maximum(low - x, x - high), 0.0)
    return m * _minimum(outside / margin, 1.0)


def _table(x, m, x_pts, y_pts):
    return m * np.interp(x, np.asarray(x_pts, float), np.asarray(y_pts, float))


def _constant(x, m):
    if type(x) is float:
        return m
    return np.full(np.shape(x), m, dtype=np.float64)


SHAPE_FUNCTIONS: dict[str, Callable[..., Any]] = {
    "linear": _linear,
    "step": _step,
    "exponential": _exponential,
    "sigmoid": _sigmoid,
    "gaussian": _gaussian,
    "band": _band,
    "table": _table,
    "constant": _constant,
}


def bind_shape(shape: str, m: float, params: dict[str, Any]) -> Callable[[Any], Any]:
    """The amount function of one arc, its maximum and parameters fixed.

    Parameters
    ----------
    shape : str
        One of :data:`SHAPE_FUNCTIONS`.
    m : float
        The arc's maximum (its ``max``, default τ).
    params : dict
        The shape's parameters (``zero``/``full``, ``at``/``above``, ``mid``/``width``,
        ``center``/``sigma``, ``low``/``high``/``margin``, ``x``/``y``).

    Returns
    -------
    callable
        ``amount(x)``: for a Python float a float, for anything else a float64 array; in
        [0, m], NaN where ``x`` is NaN. Both give the same values.
    """
    p = dict(params)
    if shape == "table":
        p = {"x_pts": np.asarray(p.pop("x"), float), "y_pts": np.asarray(p.pop("y"), float)}
    bound = functools.partial(SHAPE_FUNCTIONS[shape], m=float(m), **p)
    nan = math.nan

    def amount(x):
        if type(x) is float:
            # a NaN is a dropout whatever the shape; parameters are validated (no division by 0)
            return nan if x != x else float(bound(x))
        x = np.asarray(x, dtype=np.float64)
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            out = np.asarray(bound(x), dtype=np.float64)
        return np.where(np.isnan(x), np.nan, out)

    return amount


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
        The shape's parameters (see :func:`bind_shape`).

    Returns
    -------
    ndarray of float64
        In [0, m], NaN where ``x`` is NaN.
    """
    return bind_shape(shape, m, params)(np.asarray(x, dtype=np.float64))
