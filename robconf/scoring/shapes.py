"""Reward and penalty shapes: an observation x to an amount in [0, m] (docs/method.md §4.1).

Every shape maps NaN to NaN (a dropout: the arc carries no flow at that step, counted in
``quality``), so callers can tell "no flow because of the shape" from "no data".

Each shape is written once and serves both an offline run (x a numpy array of every step)
and the online scorer (x one Python float per step): the few operations that differ
between the two (clip, select, max/min) go through the small helpers below, which do the
same IEEE arithmetic on a float as numpy does on an array element; transcendental functions
(exp, expm1, the logistic) are always numpy's, so an online step equals the offline value
bit for bit. Each shape is ONE subclass of :class:`Shape` (its parameters, their checks,
the value, the range a plot shows, how ``spec fit`` places it), registered in
:data:`SHAPES` when it is defined; the spec's arc models are derived from the registry.
:func:`bind_shape` fixes a shape's maximum and parameters once (the online
scorer calls the bound function at every step without touching the spec again).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..exceptions import SpecError

__all__ = ["Shape", "ShapeParam", "SHAPES", "evaluate_shape", "bind_shape"]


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


# -- the registry
@dataclass(frozen=True)
class ShapeParam:
    """One parameter of a shape.

    Parameters
    ----------
    annotation : type
        Its pydantic type (``float``, ``bool``, ``list[float]``).
    required : bool
        Whether the shape needs it (an optional one takes ``default``).
    default : object
        The value of an optional parameter not written.
    """

    annotation: Any = float
    required: bool = True
    default: Any = None


#: every registered shape by name, in definition order (the order of the spec's choices)
SHAPES: dict[str, type[Shape]] = {}


class Shape:
    """Base class of a reward/penalty shape; a subclass with a ``name`` registers itself in :data:`SHAPES`.

    A shape must say how ``robconf spec fit`` places its parameters: it overrides
    :meth:`place`, or it sets ``keeps_values`` to the reason it keeps them as written (a
    subclass doing neither is refused when it is defined).

    Attributes
    ----------
    name : str
        The spec's ``shape:`` value.
    params : dict of str to ShapeParam
        Its parameters, in the order the spec's messages list them.
    keeps_values : str or None
        Why ``spec fit`` keeps the parameters as written (None: :meth:`place` places them).
    """

    name: ClassVar[str]
    params: ClassVar[dict[str, ShapeParam]] = {}
    keeps_values: ClassVar[str | None] = None

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        name = cls.__dict__.get("name")
        if name is None:
            return
        if name in SHAPES:
            raise TypeError(f"shape {name!r} is registered twice ({SHAPES[name].__name__}, {cls.__name__})")
        if cls.keeps_values is None and cls.place.__func__ is Shape.place.__func__:  # type: ignore[attr-defined]
            raise TypeError(f"shape {name!r} must override place() or set keeps_values")
        SHAPES[name] = cls

    @staticmethod
    def value(x: Any, m: float, **params: Any) -> Any:
        """The amount at ``x`` (a Python float or a float64 array; same IEEE results for both).

        Parameters
        ----------
        x : float or ndarray
        m : float
            The arc's maximum.
        **params
            The shape's parameters (after :meth:`prepare`).

        Returns
        -------
        float or ndarray
            In [0, m] for finite ``x``.
        """
        raise NotImplementedError

    @classmethod
    def prepare(cls, params: dict[str, Any]) -> dict[str, Any]:
        """The parameters :meth:`value` is called with (default: as validated).

        Parameters
        ----------
        params : dict

        Returns
        -------
        dict
        """
        return dict(params)

    @classmethod
    def check(cls, params: dict[str, Any], where: str) -> None:
        """Check the parameters together, beyond their types (spec load time).

        Parameters
        ----------
        params : dict
            The shape's parameters, defaults filled in.
        where : str
            The arc's place, ``components.<c>.<penalties|rewards>[i]``.

        Raises
        ------
        SpecError
            Naming ``<where>.<key>``.
        """

    @classmethod
    def plot_points(cls, params: dict[str, Any]) -> list[float]:
        """Observation values the plotted range must include (default: the numeric parameters).

        Parameters
        ----------
        params : dict

        Returns
        -------
        list of float
        """
        return [float(v) for v in params.values() if isinstance(v, (int, float)) and not isinstance(v, bool)]

    @classmethod
    def plot_range(cls, params: dict[str, Any]) -> tuple[float, float]:
        """An observation range that shows the whole shape: :meth:`plot_points` with a margin around.

        Parameters
        ----------
        params : dict

        Returns
        -------
        (lo, hi)
        """
        pts = [v for v in cls.plot_points(params) if np.isfinite(v)]
        if not pts:
            return 0.0, 1.0
        lo, hi = min(pts), max(pts)
        pad = 0.25 * (hi - lo) if hi > lo else max(abs(lo), 1.0) * 0.5
        return lo - pad, hi + pad

    @classmethod
    def place(cls, penalty: bool, old: dict[str, Any], lo: float, med: float, hi: float, s: float,
              z: float) -> dict[str, float]:
        """The parameters ``spec fit`` gives the arc from the observed range (docs/score.md).

        Parameters
        ----------
        penalty : bool
            A penalty arc (else a reward).
        old : dict
            The parameters as written (their direction is kept).
        lo, med, hi : float
            The expected range's low percentile, median and high percentile.
        s : float
            Its width ``hi − lo`` (a small positive width when the range is one point).
        z : float
            The normal quantile of the high percentile (for a σ from the range).

        Returns
        -------
        dict
            The new values of the parameters placed.
        """
        raise NotImplementedError(f"shape {cls.name} keeps its values: {cls.keeps_values}")


# -- the shapes (x: float or array; parameters as in the spec)
class _Ramp(Shape):
    """A ramp from ``zero`` (amount 0) towards ``full``; its direction is the sign of full − zero."""

    params = {"zero": ShapeParam(), "full": ShapeParam()}

    @classmethod
    def check(cls, params, where):
        if params["zero"] == params["full"]:
            raise SpecError(f"must differ from zero ({params['zero']:g})", f"{where}.full",
                            "zero == full leaves no ramp")

    @classmethod
    def place(cls, penalty, old, lo, med, hi, s, z):
        # zero at the range's edge on the arc's side; full half a width beyond (penalty) or at the median (reward)
        rising = old["full"] > old["zero"]
        sign = 1.0 if rising else -1.0
        if penalty:
            edge = hi if rising else lo
            return {"zero": edge, "full": edge + sign * s / 2}
        edge = lo if rising else hi
        return {"zero": edge, "full": med if med != edge else edge + sign * s / 2}


class Linear(_Ramp):
    """0 at ``zero``, m at ``full``, linear between, clipped."""

    name = "linear"

    @staticmethod
    def value(x, m, zero, full):
        u = (x - zero) / (full - zero)
        return m * _clip(u, 0.0, 1.0)


class Step(Shape):
    """m where ``x >= at`` (``above``, default) or ``x <= at``, else 0."""

    name = "step"
    params = {"at": ShapeParam(), "above": ShapeParam(bool, required=False, default=True)}

    @staticmethod
    def value(x, m, at, above=True):
        hit = (x >= at) if above else (x <= at)
        return _select(hit, m, 0.0)

    @classmethod
    def place(cls, penalty, old, lo, med, hi, s, z):
        # penalty: the side it fires on; reward: the opposite edge, so normal values are rewarded
        above = bool(old["above"])
        return {"at": (hi if above else lo) if penalty else (lo if above else hi)}


class Exponential(_Ramp):
    """m·(1 − e^{−3u}) with u the linear ramp from ``zero`` to ``full`` (0 for u < 0)."""

    name = "exponential"

    @staticmethod
    def value(x, m, zero, full):
        u = (x - zero) / (full - zero)
        # -expm1(-3u) == 1 - e^{-3u}, accurate for small u; u < 0 gives 0
        return _select(u >= 0, m * -np.expm1(-3.0 * _maximum(u, 0.0)), 0.0)


class Sigmoid(Shape):
    """m·logistic((x − mid)/width)."""

    name = "sigmoid"
    params = {"mid": ShapeParam(), "width": ShapeParam()}

    @staticmethod
    def value(x, m, mid, width):
        # scipy is imported here, not with the module: reading a spec (which loads the shape
        # registry) must not pay for scipy; the logistic is scipy's on floats and arrays alike
        from scipy.special import expit

        return m * expit((x - mid) / width)

    @classmethod
    def check(cls, params, where):
        if params["width"] == 0:
            raise SpecError("must not be 0", f"{where}.width")

    @classmethod
    def plot_points(cls, params):
        return [params["mid"] - 4 * abs(params["width"]), params["mid"] + 4 * abs(params["width"])]

    @classmethod
    def place(cls, penalty, old, lo, med, hi, s, z):
        # penalty: mid s/2 beyond the edge, |width| s/8 (about 2 % of m at the edge); reward: mid at the edge
        rising = old["width"] > 0
        sign = 1.0 if rising else -1.0
        if penalty:
            return {"mid": (hi if rising else lo) + sign * s / 2, "width": sign * s / 8}
        return {"mid": lo if rising else hi, "width": sign * s / 8}


class Gaussian(Shape):
    """m·exp(−½((x − center)/sigma)²)."""

    name = "gaussian"
    params = {"center": ShapeParam(), "sigma": ShapeParam()}

    @staticmethod
    def value(x, m, center, sigma):
        z = (x - center) / sigma
        return m * np.exp(-0.5 * z * z)

    @classmethod
    def check(cls, params, where):
        if params["sigma"] == 0:
            raise SpecError("must not be 0", f"{where}.sigma")

    @classmethod
    def plot_points(cls, params):
        return [params["center"] - 4 * params["sigma"], params["center"] + 4 * params["sigma"]]

    @classmethod
    def place(cls, penalty, old, lo, med, hi, s, z):
        # sigma: the SD a normal distribution with that percentile range would have
        return {"center": med, "sigma": max(s / (2 * z), 1e-12)}


class Band(Shape):
    """0 inside [low, high], rising linearly to m over ``margin`` outside."""

    name = "band"
    params = {"low": ShapeParam(), "high": ShapeParam(), "margin": ShapeParam()}

    @staticmethod
    def value(x, m, low, high, margin):
        outside = _maximum(_maximum(low - x, x - high), 0.0)
        return m * _minimum(outside / margin, 1.0)

    @classmethod
    def check(cls, params, where):
        if not params["margin"] > 0:
            raise SpecError("must be > 0", f"{where}.margin")
        if params["high"] < params["low"]:
            raise SpecError(f"must be >= low ({params['low']:g})", f"{where}.high")

    @classmethod
    def plot_points(cls, params):
        return [params["low"] - 2 * params["margin"], params["high"] + 2 * params["margin"]]

    @classmethod
    def place(cls, penalty, old, lo, med, hi, s, z):
        return {"low": lo, "high": hi, "margin": s / 2}


class Triangle(Shape):
    """0 outside [left, right], m at ``peak``, linear between (left < peak < right)."""

    name = "triangle"
    params = {"left": ShapeParam(), "peak": ShapeParam(), "right": ShapeParam()}

    @staticmethod
    def value(x, m, left, peak, right):
        u = _minimum((x - left) / (peak - left), (right - x) / (right - peak))
        return m * _clip(u, 0.0, 1.0)

    @classmethod
    def check(cls, params, where):
        if not params["peak"] > params["left"]:
            raise SpecError(f"must be > left ({params['left']:g})", f"{where}.peak", "a triangle needs left < peak")
        if not params["right"] > params["peak"]:
            raise SpecError(f"must be > peak ({params['peak']:g})", f"{where}.right", "a triangle needs peak < right")

    @classmethod
    def place(cls, penalty, old, lo, med, hi, s, z):
        # reward: normal values rewarded, most at the median; penalty: a triangle just beyond the
        # range on the side it was written (normal values carry no penalty)
        if penalty:
            if old["peak"] >= med:
                return {"left": hi, "peak": hi + s / 2, "right": hi + s}
            return {"left": lo - s, "peak": lo - s / 2, "right": lo}
        left, right = (lo, hi) if hi > lo else (med - s / 2, med + s / 2)
        return {"left": left, "peak": med if left < med < right else (left + right) / 2, "right": right}


class Table(Shape):
    """m·y interpolated linearly over the points (x, y), held beyond them."""

    name = "table"
    params = {"x": ShapeParam(list[float]), "y": ShapeParam(list[float])}
    keeps_values = "a hand-drawn table"

    @staticmethod
    def value(x, m, x_pts, y_pts):
        return m * np.interp(x, x_pts, y_pts)

    @classmethod
    def prepare(cls, params):
        return {"x_pts": np.asarray(params["x"], float), "y_pts": np.asarray(params["y"], float)}

    @classmethod
    def check(cls, params, where):
        x, y = params["x"], params["y"]
        if len(x) < 2:
            raise SpecError("a table needs at least 2 points", f"{where}.x")
        if len(y) != len(x):
            raise SpecError(f"must have as many values as x ({len(x)}), got {len(y)}", f"{where}.y")
        for i in range(len(x)):
            if not math.isfinite(x[i]):
                raise SpecError("must be a finite number", f"{where}.x[{i}]")
            if i and not x[i] > x[i - 1]:
                raise SpecError("x must be strictly increasing", f"{where}.x[{i}]",
                                f"{x[i]:g} follows {x[i - 1]:g}")
            if not 0 <= y[i] <= 1:
                raise SpecError("must be in [0, 1] (the shape is scaled by max)", f"{where}.y[{i}]")

    @classmethod
    def plot_points(cls, params):
        return [float(v) for v in params["x"]]


class Constant(Shape):
    """m at every step with data."""

    name = "constant"
    keeps_values = "no parameter"

    @staticmethod
    def value(x, m):
        if type(x) is float:
            return m
        return np.full(np.shape(x), m, dtype=np.float64)


def bind_shape(shape: str, m: float, params: dict[str, Any]) -> Callable[[Any], Any]:
    """The amount function of one arc, its maximum and parameters fixed.

    Parameters
    ----------
    shape : str
        One of :data:`SHAPES`.
    m : float
        The arc's maximum (its ``max``, default τ).
    params : dict
        The shape's parameters (its class's ``params``).

    Returns
    -------
    callable
        ``amount(x)``: for a Python float a float, for anything else a float64 array; in
        [0, m], NaN where ``x`` is NaN. Both give the same values.
    """
    cls = SHAPES[shape]
    bound = functools.partial(cls.value, m=float(m), **cls.prepare(params))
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
        One of :data:`SHAPES`.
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
