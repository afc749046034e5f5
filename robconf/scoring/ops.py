"""Observation ops as plug-in classes, one registry (docs/method.md §4.1).

An op turns the samples of one signal into one value per update step. Each op is ONE
subclass of :class:`Op`; defining the class registers it in :data:`OPS` under its ``name``
(ruptures' cost-factory idea, filled by ``__init_subclass__``). Everything else is derived
from the registry: the spec's ``op`` choices and parameter fields
(:mod:`robconf.scoring.spec_schema`), the offline observations
(:func:`robconf.scoring.observations.compute_observations`), the online scorer
(:class:`robconf.scoring.online.OnlineObservations`) and the property tests.

An op declares:

- ``params``: its parameters beyond ``signal``, ``op`` and ``resample`` (a pydantic type,
  whether required); :meth:`Op.check` adds the checks that relate them;
- ``element``: the sample shape it reads (``scalar``, ``vector`` or ``points``);
- :meth:`Op.sample`: how the raw samples become one value per grid time (default: the
  ``resample`` rule, latest or mean);
- :meth:`Op.kernel`: the array computation on the sampled values; ``history`` says how many
  previous grid values it reads (the online scorer keeps exactly those, so offline and online
  run the same kernel on the same numbers and agree bit for bit);
- :meth:`Op.online_state`: for an op whose value depends on every raw sample since the
  start (``age``), the state the online scorer carries between steps.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Annotated, Any, ClassVar

import numpy as np
from pydantic import Field

from ..exceptions import SpecError
from .kernels import (
    ChangeState,
    change_times,
    distance_to_polyline,
    moving_stats,
    sample_age,
    sample_latest,
    sample_mean,
)

__all__ = ["Op", "OpParam", "OPS", "SIGNAL_ADDRESS", "op_class"]

Number = float  # strict mode: int and float accepted, strings and booleans are not

#: a signal address: ``stream/signal``, ``stream/signal[i, j]`` or ``/group/dataset``
#: an element ``i`` or a range ``a:b`` (docs/method.md §4.1) per axis after time
SIGNAL_ADDRESS = re.compile(r"^(?:[^/\[\]\s]+/[^/\[\]\s]+|/[^\[\]\s]+)"
                            r"(?:\[\s*\d+(?:\s*:\s*\d+)?(?:\s*,\s*\d+(?:\s*:\s*\d+)?)*\s*\])?$")

#: every registered op by name, in definition order (the order of the spec's choices)
OPS: dict[str, type[Op]] = {}


@dataclass(frozen=True)
class OpParam:
    """One parameter of an op.

    Parameters
    ----------
    annotation : type
        Its pydantic type (with bounds, e.g. ``Annotated[float, Field(gt=0)]``); the spec field
        is this type or None.
    required : bool
        Whether the op needs it.
    """

    annotation: Any
    required: bool = True


class Op:
    """Base class of an observation op; a subclass with a ``name`` registers itself in :data:`OPS`.

    Attributes
    ----------
    name : str
        The spec's ``op:`` value.
    params : dict of str to OpParam
        Parameters beyond ``signal``, ``op`` and ``resample``.
    element : str
        Sample shape read: ``"scalar"`` (after the address's index), ``"vector"`` (T, n) or
        ``"points"`` (T, d).
    history : int
        Previous grid values :meth:`kernel` reads (``delta`` 1, ``accel`` 2).
    resample : bool
        Whether the spec's ``resample`` applies (False: the op reads raw samples itself and
        ``resample`` may not be given).
    signal_params : tuple of str
        Parameters that may name a signal instead of holding values (``path``).
    not_behaviour : str or None
        Why ``spec fit`` must not place arcs reading this op from normal behaviour (None: it may).
    example : dict
        Valid parameters, for the property tests that run every registered op (offline ==
        online) and for the docs.
    """

    name: ClassVar[str]
    params: ClassVar[dict[str, OpParam]] = {}
    element: ClassVar[str] = "scalar"
    history: ClassVar[int] = 0
    resample: ClassVar[bool] = True
    signal_params: ClassVar[tuple[str, ...]] = ()
    not_behaviour: ClassVar[str | None] = None
    example: ClassVar[dict[str, Any]] = {}

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        name = cls.__dict__.get("name")
        if name is not None:
            if name in OPS:
                raise TypeError(f"op {name!r} is registered twice ({OPS[name].__name__}, {cls.__name__})")
            OPS[name] = cls

    @classmethod
    def check(cls, params: dict[str, Any], base: str, resample: str | None) -> None:
        """Check the op's parameters together, beyond their types (spec load time).

        Parameters
        ----------
        params : dict
            The op's parameters as written (absent ones are None).
        base : str
            The observation's place, ``observations.<name>``.
        resample : str or None
            The observation's ``resample`` as written (None: not written).

        Raises
        ------
        SpecError
            Naming ``<base>.<key>``.
        """
        if not cls.resample and resample is not None:
            raise SpecError(f"resample does not apply to op {cls.name}", f"{base}.resample",
                            f"{cls.name} reads the raw samples itself")
        for key, value in params.items():
            if isinstance(value, float) and not math.isfinite(value):
                raise SpecError("must be a finite number", f"{base}.{key}")

    @classmethod
    def check_element(cls, shape: tuple[int, ...], params: dict[str, Any]) -> tuple[str, str | None] | None:
        """Why samples of this element shape do not suit the op, or None.

        Parameters
        ----------
        shape : tuple of int
            The element shape of the signal (after the address's index).
        params : dict
            The op's parameters.

        Returns
        -------
        (what, hint) or None
        """
        if cls.element == "scalar" and shape != ():
            return (f"op {cls.name} needs a scalar signal, got samples of shape {shape}",
                    "pick an element (stream/signal[i]) or use op: norm")
        if cls.element == "vector" and len(shape) != 1:
            return (f"op {cls.name} needs a vector signal (T, n), got samples of shape {shape or 'scalar'}",
                    f"{cls.name} is over the last axis of a vector signal")
        if cls.element == "points" and len(shape) != 1:
            return f"op {cls.name} needs points (T, d), got samples of shape {shape or 'scalar'}", None
        return None

    @classmethod
    def sample(cls, t: np.ndarray, v: np.ndarray, grid: np.ndarray, *, t_step: float, resample: str,
               params: dict[str, Any], idx: np.ndarray | None = None) -> np.ndarray:
        """The signal's value at each grid time, before :meth:`kernel`.

        Parameters
        ----------
        t, v : ndarray
            The raw samples (time (n,), values (n, ...)).
        grid : ndarray
            Grid times.
        t_step : float
        resample : str
            ``latest`` or ``mean``.
        params : dict
            The op's parameters.
        idx : ndarray, optional
            :func:`~robconf.scoring.kernels.latest_index` of ``grid``, shared by the signals of one clock.

        Returns
        -------
        ndarray
        """
        if resample == "mean":
            return sample_mean(t, v, grid, t_step)
        return sample_latest(t, v, grid, idx)

    @classmethod
    def kernel(cls, x: np.ndarray, t_step: float, params: dict[str, Any]) -> np.ndarray:
        """The op on sampled values ``x`` of consecutive grid steps (default: ``x`` itself).

        Parameters
        ----------
        x : ndarray (K, ...)
        t_step : float
        params : dict
            The op's parameters (a signal-valued one already read as an array).

        Returns
        -------
        ndarray (K,)
        """
        return x

    @classmethod
    def lookback(cls, params: dict[str, Any]) -> float:
        """Seconds of raw samples before t_k that :meth:`sample` reads (the online buffer keeps them).

        Parameters
        ----------
        params : dict

        Returns
        -------
        float
        """
        return 0.0

    @classmethod
    def online_state(cls, params: dict[str, Any]) -> Any:
        """State the online scorer carries for an op that reads every raw sample (None: not such an op).

        Parameters
        ----------
        params : dict

        Returns
        -------
        object with ``observe(t, v, tk) -> float``, or None
        """
        return None


def op_class(name: str) -> type[Op]:
    """The registered op called ``name``.

    Parameters
    ----------
    name : str

    Returns
    -------
    type of Op

    Raises
    ------
    KeyError
        No such op (the spec validates names, so only code can ask for one).
    """
    return OPS[name]


def _difference(x: np.ndarray) -> np.ndarray:
    """x_k − x_{k−1}, NaN at k = 0."""
    d = np.empty_like(x)
    if len(x):
        d[0] = np.nan
        d[1:] = x[1:] - x[:-1]
    return d


# --------------------------------------------------------------------------- the ops
class Value(Op):
    """The signal's value."""

    name = "value"


class Abs(Op):
    """|x|."""

    name = "abs"

    @classmethod
    def kernel(cls, x, t_step, params):
        return np.abs(x)


class Norm(Op):
    """Euclidean norm over the last axis of a vector signal."""

    name = "norm"
    element = "vector"

    @classmethod
    def kernel(cls, x, t_step, params):
        return np.sqrt(np.sum(x * x, axis=-1))


class Delta(Op):
    """x_k − x_{k−1} (NaN at k = 0)."""

    name = "delta"
    history = 1

    @classmethod
    def kernel(cls, x, t_step, params):
        return _difference(x)


class Rate(Op):
    """(x_k − x_{k−1}) / t_step (NaN at k = 0)."""

    name = "rate"
    history = 1

    @classmethod
    def kernel(cls, x, t_step, params):
        return _difference(x) / t_step


class Accel(Op):
    """Second difference per t_step²: (x_k − 2·x_{k−1} + x_{k−2}) / t_step², NaN at k = 0 and 1."""

    name = "accel"
    history = 2

    @classmethod
    def kernel(cls, x, t_step, params):
        # the difference of consecutive deltas, the same operations at every step offline and online
        d = _difference(x)
        return _difference(d) / (t_step * t_step)


class Deviation(Op):
    """|x − expected|."""

    name = "deviation"
    params = {"expected": OpParam(Number)}
    example = {"expected": 0.3}

    @classmethod
    def kernel(cls, x, t_step, params):
        return np.abs(x - params["expected"])


class DistanceToPath(Op):
    """Euclidean distance from the point to a polyline (``path``: vertices or a signal holding them)."""

    name = "distance_to_path"
    params = {"path": OpParam(str | list[list[Number]])}
    element = "points"
    signal_params = ("path",)
    example = {"path": [[0.0, 0.0], [1.0, 0.5], [1.0, -1.0]]}

    @classmethod
    def check(cls, params, base, resample):
        super().check(params, base, resample)
        path = params["path"]
        if isinstance(path, str):
            if not SIGNAL_ADDRESS.match(path.strip()):
                raise SpecError(f"bad signal address {path!r}", f"{base}.path",
                                "give a list of points [[x, y], ...] or a signal whose rows are the vertices")
            return
        if len(path) < 2:
            raise SpecError("a path needs at least 2 points", f"{base}.path")
        dims = {len(p) for p in path}
        if len(dims) != 1 or dims.pop() < 1:
            raise SpecError("every point of the path must have the same number of coordinates", f"{base}.path")
        for i, p in enumerate(path):
            if not all(math.isfinite(v) for v in p):
                raise SpecError("must be finite numbers", f"{base}.path[{i}]")

    @classmethod
    def check_element(cls, shape, params):
        bad = super().check_element(shape, params)
        if bad is None and isinstance(params["path"], list) and len(params["path"][0]) != shape[0]:
            return f"path points have {len(params['path'][0])} coordinates but the signal has {shape[0]}", None
        return bad

    @classmethod
    def kernel(cls, x, t_step, params):
        return distance_to_polyline(x, params["path"])


class _Moving(Op):
    """Mean or population SD of the RAW samples in (t_k − window, t_k]."""

    params = {"window": OpParam(Annotated[Number, Field(gt=0)])}
    resample = False
    std: ClassVar[bool]
    example = {"window": 0.35}

    @classmethod
    def lookback(cls, params):
        return float(params["window"])

    @classmethod
    def sample(cls, t, v, grid, *, t_step, resample, params, idx=None):
        return moving_stats(t, v, grid, params["window"], std=cls.std)


class MovingMean(_Moving):
    """Mean of the raw samples in the window."""

    name = "moving_mean"
    std = False


class MovingStd(_Moving):
    """Population SD of the raw samples in the window."""

    name = "moving_std"
    std = True


class _AgeState:
    """Where :func:`~robconf.scoring.kernels.change_times` left off between online steps."""

    def __init__(self, tol: float):
        self.tol = tol
        self.state: ChangeState | None = None
        self.upto: float | None = None

    def observe(self, t: np.ndarray, v: np.ndarray, tk: float) -> float:
        """The age at ``tk``: the offline kernel run on the samples since the last step."""
        lo = int(np.searchsorted(t, self.upto, side="right")) if self.upto is not None else 0
        hi = int(np.searchsorted(t, tk, side="right"))
        if hi > lo:
            _, self.state = change_times(t[lo:hi], v[lo:hi], self.tol, self.state)
            self.upto = float(t[hi - 1])
        return math.nan if self.state is None else tk - self.state.time


class Age(Op):
    """Seconds since the signal last changed by more than ``tol`` (sensor health)."""

    name = "age"
    params = {"tol": OpParam(Annotated[Number, Field(ge=0, allow_inf_nan=False)], required=False)}
    element = "any"
    not_behaviour = "sensor health (op age)"
    example = {"tol": 0.05}

    @classmethod
    def check(cls, params, base, resample):
        super().check(params, base, None)
        if resample not in (None, "latest"):  # age reads raw samples; latest is the spec's default
            raise SpecError("does not apply to op age", f"{base}.resample",
                            "age reads the raw samples: the time since the last change")

    @classmethod
    def sample(cls, t, v, grid, *, t_step, resample, params, idx=None):
        return sample_age(t, change_times(t, v, params["tol"] or 0.0)[0], grid)

    @classmethod
    def online_state(cls, params):
        return _AgeState(params["tol"] or 0.0)
