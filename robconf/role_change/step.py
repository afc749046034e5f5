"""Confidence-based role change (docs/method.md §5, thesis ch. 5).

The robot watches the window means of its confidence in the human, of the confidence's
rate and of its acceleration over the horizon t_H, turns them into three terms ω1 (from
the acceleration), ω2 (from the rate) and ω3 (from the level), and sums them into the
control value Ω. It takes control while the human leads and Ω < −h, and gives it back
while it leads and Ω > +h.

:class:`Roles` (the step) and :func:`roles` (the same as a function) take the confidence that
``score`` computed (a :class:`~robconf.scoring.confidence.ConfidenceResult` in memory, or a log holding
``/confidence``) and return a :class:`~robconf.role_change.results.RolesResult`, which writes ``/roles``,
prints the change points and draws the figures; :mod:`robconf.role_change.results` holds what lies
between the kernels and a log (reading ``/confidence``, sweep ranges, the changes table, the
figures' context, the result).

Every formula lives in exactly one function, written so that the same code serves the
offline analysis of a whole log and an online controller fed one step at a time:

- :func:`window_terms` is the window-mean formula from a window's sum and end values;
  :func:`window_means` calls it for a whole series (sums from a cumulative sum) and
  :class:`WindowState` (the last n_C values of an online run) for one step;
- :func:`omega_terms` is elementwise on arrays of any shape, and on floats without numpy
  arrays (one online step);
- :func:`switch_wanted` and :func:`dwell_elapsed` are the two parts of the leader rule,
  used by :func:`leader_update` (one step, carried :class:`LeaderState`) and by the fast
  offline :func:`decide_leader`, which only visits the candidate switch indices.
"""

from __future__ import annotations

import math
import numbers
import os
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, cast

import numpy as np

from .._logging import use_log_level
from .._params import Interval, Length, Options
from ..base import Result, Step
from ..exceptions import ParameterError, SpecError
from ..logdata import Table
from ..scoring.spec import MAX_WINDOW_STEPS, RISK_PRESETS, RolesSection, TaskSpec, read_spec
from .results import ConfidenceData, RolesResult, changes_table, check_grid, grid_step, read_confidence
from .sweep import check_sweep, parse_sweep, sweep, sweep_overrides

if TYPE_CHECKING:  # pragma: no cover
    from ..log import Log
    from ..scoring.confidence import ConfidenceResult

__all__ = [
    "LN3",
    "RoleParams",
    "LeaderState",
    "RoleSeries",
    "role_params",
    "horizon_steps",
    "window_means",
    "window_terms",
    "WindowState",
    "omega_terms",
    "switch_wanted",
    "dwell_elapsed",
    "leader_update",
    "decide_leader",
    "changes_from_leader",
    "compute_roles",
    "dominant_terms",
    "robot_time",
    "sweep",
    "Roles",
    "roles",
]

LN3 = math.log(3.0)
#: Relative tolerance when comparing elapsed time with min_dwell on a float time grid
#: (0.3 − 0.1 is 0.19999999999999998; a dwell of 0.2 s must still allow that switch).
_DWELL_TOL = 1e-9

HUMAN = 0
ROBOT = 1


@dataclass(frozen=True)
class RoleParams:
    """The parameters of the role-change method, already validated.

    Build it from the task spec with :meth:`from_section` (the spec's ``roles:`` section is
    the one place parameters are validated); the constructor itself does not check values
    so that tests and online callers can build one cheaply.

    Parameters
    ----------
    t_step : float
        Period of the confidence update, s.
    t_horizon : float
        Window length t_H, s; ``n_c = round(t_H / t_step)`` values.
    c_thresh : float
        C̄_thresh: ω3 is negative below it.
    omega_max : tuple of 3 floats
        ω1,max, ω2,max, ω3,max (that order).
    sensitivity_rate : float
        λ_Ċ, 1/s: the mean rate at which ω2 reaches half its maximum.
    sensitivity_accel : float
        λ_C̈, 1/s²: the mean acceleration at which ω1 reaches half its maximum.
    hysteresis : float
        h ≥ 0: the robot takes control while Ω < −h, gives it back while Ω > +h.
    min_dwell : float
        s ≥ 0: no switch sooner than this after the last switch.
    """

    t_step: float = 0.1
    t_horizon: float = 2.0
    c_thresh: float = 0.5
    omega_max: tuple[float, float, float] = (100.0, 100.0, 100.0)
    sensitivity_rate: float = 0.15
    sensitivity_accel: float = 3.0
    hysteresis: float = 0.0
    min_dwell: float = 0.0

    @property
    def n_c(self) -> int:
        """Number of confidence values in the window."""
        return horizon_steps(self.t_horizon, self.t_step)

    @property
    def beta(self) -> float:
        """β = −ln 3 / λ_Ċ (thesis Fig 5.2)."""
        return -LN3 / self.sensitivity_rate

    @property
    def alpha(self) -> float:
        """α = −ln 3 / λ_C̈ (thesis Fig 5.3)."""
        return -LN3 / self.sensitivity_accel

    def as_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out["omega_max"] = list(self.omega_max)
        out["n_c"] = self.n_c
        out["beta"] = self.beta
        out["alpha"] = self.alpha
        return out

    @classmethod
    def from_section(cls, section: Any, t_step: float) -> RoleParams:
        """Parameters from a validated ``roles:`` section (:class:`robconf.scoring.spec.RolesSection`)."""
        sens = section.sensitivity
        rate = sens["rate"] if isinstance(sens, Mapping) else sens.rate
        accel = sens["accel"] if isinstance(sens, Mapping) else sens.accel
        c_thresh = section.c_thresh  # the value in force (a risk preset already applied)
        w1, w2, w3 = section.omega_max
        return cls(
            t_step=float(t_step),
            t_horizon=float(section.t_horizon),
            c_thresh=float(c_thresh),
            omega_max=(float(w1), float(w2), float(w3)),
            sensitivity_rate=float(rate),
            sensitivity_accel=float(accel),
            hysteresis=float(section.hysteresis),
            min_dwell=float(section.min_dwell),
        )


def role_params(section: Any, t_step: float, **overrides: Any) -> RoleParams:
    """Validated parameters: a spec's ``roles:`` section with command-line overrides.

    Validation happens in one place, :meth:`robconf.scoring.spec.RolesSection.with_overrides`
    (same messages as for the spec file, ``where`` = ``roles.<field>``); ``None`` values
    mean "not given". ``section`` ``None`` starts from the docs/method.md §5 defaults.

    Raises
    ------
    SpecError
        A value out of range (c_thresh outside (0, 1), t_horizon < 3·t_step, a
        non-positive sensitivity or ω_max, both risk and c_thresh, ...).
    """
    from ..scoring.spec import RolesSection

    section = RolesSection() if section is None else section
    checked = section.with_overrides(float(t_step), **overrides)
    return RoleParams.from_section(checked, t_step)


def horizon_steps(t_horizon: float, t_step: float) -> int:
    """n_C = round(t_H / t_step), halves rounded up (2.0 / 0.1 = 19.999… gives 20)."""
    return int(math.floor(t_horizon / t_step + 0.5))


# --------------------------------------------------------------------------- windows
def window_means(C: np.ndarray, n_c: int, t_step: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Window means of confidence, its rate and its acceleration (docs/method.md §5).

    At step k the window holds C_{k−n_C+1..k}; Ċ_i = (C_i − C_{i−1})/t_step has n_C − 1
    values in it and C̈_i = (Ċ_i − Ċ_{i−1})/t_step has n_C − 2. Both sums telescope, so

        C̄̇_k = (C_k − C_{k−n_C+1}) / ((n_C − 1) t_step)
        C̄̈_k = (C_k − C_{k−1} − C_{k−n_C+2} + C_{k−n_C+1}) / ((n_C − 2) t_step²)

    which is exact (no accumulated sum) and O(1) per step. C̄ uses a cumulative sum. Values
    are NaN until the window is full (k < n_C − 1) and wherever the window holds a NaN.

    Parameters
    ----------
    C : array_like, shape (K,)
        Confidence on the update grid.
    n_c : int
        Window length in steps (≥ 3).
    t_step : float
        Update period, s.

    Returns
    -------
    C_mean, C_rate, C_accel : ndarray, shape (K,)
        C̄, C̄̇ (1/s) and C̄̈ (1/s²).
    """
    C = np.asarray(C, dtype=np.float64)
    if C.ndim != 1:
        raise ValueError(f"C must be 1-D, got shape {C.shape}")
    if n_c < 3:
        raise ValueError(f"n_c must be at least 3, got {n_c}")
    K = len(C)
    c_mean = np.full(K, np.nan)
    c_rate = np.full(K, np.nan)
    c_accel = np.full(K, np.nan)
    if K < n_c:
        return c_mean, c_rate, c_accel
    nan = np.isnan(C)
    clean = np.where(nan, 0.0, C)
    # Sums of windows from a cumulative sum; the cumulative sum of the window start is
    # subtracted in one go (values are in [0, 1], so the rounding stays ~1e-16 · K).
    csum = np.concatenate(([0.0], np.cumsum(clean)))
    last = slice(n_c - 1, K)
    # C_k, C_{k−1}, C_{k−n_C+2}, C_{k−n_C+1}
    c_mean[last], c_rate[last], c_accel[last] = window_terms(
        csum[n_c:] - csum[:K - n_c + 1], C[n_c - 1:], C[n_c - 2:K - 1], C[1:K - n_c + 2], C[:K - n_c + 1], n_c, t_step)
    if nan.any():
        ncount = np.concatenate(([0], np.cumsum(nan)))
        has_nan = (ncount[n_c:] - ncount[:K - n_c + 1]) > 0
        c_mean[last][has_nan] = np.nan
        c_rate[last][has_nan] = np.nan
        c_accel[last][has_nan] = np.nan
        # The telescoped forms already give NaN when an end value is NaN; a NaN inside the
        # window also makes the per-step means NaN, which the mask above reproduces.
    return c_mean, c_rate, c_accel


def window_terms(total: Any, now: Any, before: Any, second: Any, first: Any, n_c: int,
                 t_step: float) -> tuple[Any, Any, Any]:
    """C̄, C̄̇ and C̄̈ of a full window from its sum and its end values (floats or arrays).

    ``total`` = Σ of the n_C values, ``now`` = C_k, ``before`` = C_{k−1}, ``second`` =
    C_{k−n_C+2}, ``first`` = C_{k−n_C+1}: the telescoped sums of :func:`window_means`,
    which calls this for a whole series; the online window calls it for one step.
    """
    c_mean = total / n_c
    c_rate = (now - first) / ((n_c - 1) * t_step)
    c_accel = ((now - before) - (second - first)) / ((n_c - 2) * t_step * t_step)
    return c_mean, c_rate, c_accel


class WindowState:
    """The last n_C confidence values of an online run, for :func:`window_terms`.

    The window sum is taken oldest first, as the cumulative sum of :func:`window_means`
    takes it; a NaN anywhere in the window makes all three means NaN, as offline.
    """

    __slots__ = ("n_c", "t_step", "values")

    def __init__(self, n_c: int, t_step: float):
        if n_c < 3:
            raise ValueError(f"n_c must be at least 3, got {n_c}")
        self.n_c = n_c
        self.t_step = t_step
        self.values: deque[float] = deque(maxlen=n_c)

    def push(self, C: float) -> tuple[float, float, float]:
        """Add C_k; C̄, C̄̇, C̄̈ at k (NaN until the window is full)."""
        w = self.values
        w.append(C)
        if len(w) < self.n_c:
            return math.nan, math.nan, math.nan
        total = 0.0
        for v in w:
            total += v
        if total != total:
            return math.nan, math.nan, math.nan
        return window_terms(total, w[-1], w[-2], w[1], w[0], self.n_c, self.t_step)


# --------------------------------------------------------------------------- ω terms
def omega_terms(c_mean: Any, c_rate: Any, c_accel: Any, params: RoleParams) -> tuple[Any, Any, Any, Any]:
    """ω1, ω2, ω3 and Ω = ω1 + ω2 + ω3, elementwise (arrays of any shape or scalars).

    ω3 = ω3,max (C̄ − C̄_th)/(1 − C̄_th) for C̄ ≥ C̄_th, ω3,max (C̄ − C̄_th)/C̄_th otherwise;
    ω2 = ω2,max (1 − e^{βC̄̇})/(1 + e^{βC̄̇}) with β = −ln 3/λ_Ċ, computed as
    ω2,max tanh(ln 3 · C̄̇ / (2 λ_Ċ)) (the same function, no overflow); ω1 likewise with
    C̄̈, α and λ_C̈. NaN inputs give NaN outputs.
    """
    if type(c_mean) is float and type(c_rate) is float and type(c_accel) is float:
        scalar = True  # one online step: Python arithmetic, numpy only for tanh
    elif np.ndim(c_mean) == 0 and np.ndim(c_rate) == 0 and np.ndim(c_accel) == 0:
        scalar = True
        c_mean, c_rate, c_accel = float(c_mean), float(c_rate), float(c_accel)
    else:
        scalar = False
        c_mean = np.asarray(c_mean, dtype=np.float64)
        c_rate = np.asarray(c_rate, dtype=np.float64)
        c_accel = np.asarray(c_accel, dtype=np.float64)
    w1, w2, w3 = params.omega_max
    th = params.c_thresh
    # ω3: one scale per side of the threshold (a NaN C̄ takes the lower scale and stays NaN)
    scale = w3 / (1.0 - th), w3 / th
    if scalar:
        omega3 = (c_mean - th) * (scale[0] if c_mean >= th else scale[1])
    else:
        omega3 = c_mean - th
        omega3 *= np.where(c_mean >= th, *scale)
    # the same numpy tanh on a float as on an array (math.tanh may round differently)
    omega2 = np.tanh(c_rate * (LN3 / (2.0 * params.sensitivity_rate))) * w2
    omega1 = np.tanh(c_accel * (LN3 / (2.0 * params.sensitivity_accel))) * w1
    omega = omega1 + omega2 + omega3
    if scalar:
        return float(omega1), float(omega2), float(omega3), float(omega)
    return omega1, omega2, omega3, omega


# --------------------------------------------------------------------------- leader
@dataclass
class LeaderState:
    """What the leader rule carries from one step to the next.

    ``leader`` is 0 (human) or 1 (robot); ``last_switch`` the time of the last switch
    (``None`` before the first).
    """

    leader: int = HUMAN
    last_switch: float | None = None


def switch_wanted(leader: Any, omega: Any, hysteresis: float) -> Any:
    """Whether the rule asks the leader to change (elementwise; NaN Ω never does).

    The human leads and Ω < −h (the robot takes control), or the robot leads and Ω > +h
    (it gives control back).
    """
    if type(omega) is float and type(leader) is int:  # one online step
        return omega > hysteresis if leader == ROBOT else omega < -hysteresis
    omega = np.asarray(omega, dtype=np.float64)
    if np.ndim(leader) == 0:  # one leader for all steps: a single comparison (the offline hot path)
        out = omega > hysteresis if int(leader) == ROBOT else omega < -hysteresis
    else:
        out = np.where(np.asarray(leader) == ROBOT, omega > hysteresis, omega < -hysteresis)
    return bool(out) if out.ndim == 0 else out


def dwell_elapsed(time: Any, last_switch: float | None, min_dwell: float) -> Any:
    """Whether at least ``min_dwell`` seconds have passed since the last switch.

    Always true before the first switch. A relative tolerance of 1e-9 s·max(1, |t|) absorbs
    float rounding of the time grid.
    """
    if last_switch is None or min_dwell <= 0:
        t = np.asarray(time)
        return True if t.ndim == 0 else np.ones(t.shape, dtype=bool)
    if type(time) is float:  # one online step
        return time - last_switch >= min_dwell - _DWELL_TOL * max(1.0, abs(time))
    time = np.asarray(time, dtype=np.float64)
    tol = _DWELL_TOL * np.maximum(1.0, np.abs(time))
    out = time - last_switch >= min_dwell - tol
    return bool(out) if out.ndim == 0 else out


def leader_update(state: LeaderState, omega: float, time: float, params: RoleParams) -> tuple[LeaderState, bool]:
    """One decision of the leader rule; returns the new state and whether it switched.

    No decision is taken where Ω is NaN. Use this online, step by step; the offline
    :func:`decide_leader` gives the same leaders for a whole series.
    """
    if (switch_wanted(state.leader, omega, params.hysteresis)
            and dwell_elapsed(time, state.last_switch, params.min_dwell)):
        return LeaderState(ROBOT - state.leader, float(time)), True
    return state, False


def decide_leader(time: np.ndarray, omega: np.ndarray, params: RoleParams,
                  state: LeaderState | None = None) -> tuple[np.ndarray, LeaderState]:
    """The leader after the decision at every step, for a whole series.

    The rule is sequential (a switch decides which condition the next switch needs and
    when the dwell ends), but between switches nothing happens, so the loop only jumps from
    one switch to the next: each iteration finds the first index after the current switch
    where the dwell has elapsed and the opposite leader's condition holds, with a binary
    search in the sorted candidate indices. The Python loop runs once per switch.

    Returns
    -------
    leader : ndarray of int8, shape (K,)
    state : LeaderState
        The state after the last step (to continue online).
    """
    time = np.asarray(time, dtype=np.float64)
    omega = np.asarray(omega, dtype=np.float64)
    state = LeaderState() if state is None else state
    K = len(omega)
    # Candidate indices where each leader would be asked to change.
    cands = (
        np.flatnonzero(switch_wanted(HUMAN, omega, params.hysteresis)),
        np.flatnonzero(switch_wanted(ROBOT, omega, params.hysteresis)),
    )
    switch_idx: list[int] = []
    leader, last = state.leader, state.last_switch
    start = 0
    while start < K:
        cand = cands[leader]
        pos = np.searchsorted(cand, start)
        if last is not None and params.min_dwell > 0:
            # First grid index where the dwell has elapsed (dwell_elapsed is monotone in time).
            ready = last + params.min_dwell
            j = np.searchsorted(time, ready - 2 * _DWELL_TOL * max(1.0, abs(ready)), side="left")
            lo = max(start, int(j))
            while lo < K and not dwell_elapsed(time[lo], last, params.min_dwell):
                lo += 1  # at most a step or two: j already sits at the tolerance edge
            pos = np.searchsorted(cand, lo)
        if pos >= len(cand):
            break
        k = int(cand[pos])
        switch_idx.append(k)
        leader, last = ROBOT - leader, float(time[k])
        start = k + 1
    out = np.full(K, state.leader, dtype=np.int8)
    value = state.leader
    bounds = switch_idx + [K]
    for i, k in enumerate(switch_idx):
        value = ROBOT - value
        out[k:bounds[i + 1]] = value
    return out, LeaderState(leader, last)


def changes_from_leader(time: np.ndarray, leader: np.ndarray, initial: int = HUMAN) -> np.ndarray:
    """Indices where the leader changed (relative to ``initial`` before the first step)."""
    leader = np.asarray(leader)
    prev = np.concatenate(([initial], leader[:-1]))
    return np.flatnonzero(leader != prev)


# --------------------------------------------------------------------------- whole log
@dataclass
class RoleSeries:
    """Everything the role-change method computes for one confidence series."""

    time: np.ndarray
    C_mean: np.ndarray
    C_rate: np.ndarray
    C_accel: np.ndarray
    omega1: np.ndarray
    omega2: np.ndarray
    omega3: np.ndarray
    omega: np.ndarray
    leader: np.ndarray
    change_index: np.ndarray
    params: RoleParams

    @property
    def change_time(self) -> np.ndarray:
        return self.time[self.change_index]

    @property
    def change_to(self) -> np.ndarray:
        return np.where(self.leader[self.change_index] == ROBOT, "robot", "human").astype(object)

    @property
    def change_omega(self) -> np.ndarray:
        return self.omega[self.change_index]

    def datasets(self) -> dict[str, np.ndarray]:
        """The arrays of the ``/roles`` group (docs/method.md §1 table)."""
        return {
            "time": self.time,
            "C_mean": self.C_mean,
            "C_rate": self.C_rate,
            "C_accel": self.C_accel,
            "omega1": self.omega1,
            "omega2": self.omega2,
            "omega3": self.omega3,
            "omega": self.omega,
            "leader": self.leader,
        }


def compute_roles(time: np.ndarray, C: np.ndarray, params: RoleParams) -> RoleSeries:
    """Windows, ω terms, Ω and the leader for a whole confidence series.

    Parameters
    ----------
    time : ndarray, shape (K,)
        The update grid, s.
    C : ndarray, shape (K,)
        Confidence.
    params : RoleParams
    """
    time = np.asarray(time, dtype=np.float64)
    C = np.asarray(C, dtype=np.float64)
    c_mean, c_rate, c_accel = window_means(C, params.n_c, params.t_step)
    o1, o2, o3, om = omega_terms(c_mean, c_rate, c_accel, params)
    leader, _ = decide_leader(time, om, params)
    idx = changes_from_leader(time, leader)
    return RoleSeries(time, c_mean, c_rate, c_accel, o1, o2, o3, om, leader, idx, params)


_TERM_NAMES = np.array(["omega1", "omega2", "omega3"], dtype=object)


def dominant_terms(result: RoleSeries) -> np.ndarray:
    """The ω term that pushed hardest towards each change.

    For a change to the robot the most negative term, for a change back to the human the
    most positive one (the term that contributed most to crossing the threshold).
    """
    idx = result.change_index
    terms = np.stack([result.omega1[idx], result.omega2[idx], result.omega3[idx]], axis=1)
    to_robot = result.leader[idx] == ROBOT
    pick = np.where(to_robot, np.argmin(terms, axis=1), np.argmax(terms, axis=1)) if len(idx) else np.zeros(0, int)
    return _TERM_NAMES[pick]


def robot_time(time: np.ndarray, leader: np.ndarray, t_step: float) -> float:
    """Seconds under robot control: each step held until the next grid time (the last for t_step)."""
    time = np.asarray(time, dtype=np.float64)
    if len(time) == 0:
        return 0.0
    dt = np.diff(time, append=time[-1] + t_step)
    return float(np.sum(dt[np.asarray(leader) == ROBOT]))


# --------------------------------------------------------------------------- the step
_POSITIVE = Interval(numbers.Real, 0, None, closed="neither")
_NON_NEGATIVE = Interval(numbers.Real, 0, None, closed="left")
#: the parameters that override the spec's ``roles:`` section
_OVERRIDES = ("t_horizon", "c_thresh", "risk", "omega_max", "sensitivity_rate", "sensitivity_accel", "hysteresis",
              "min_dwell")


class Roles(Step):
    """Suggest when the robot should take control from its human co-worker, or give it back (docs/method.md §5).

    Every parameter but ``sweep`` defaults to the ``roles:`` section of the task spec (``task``,
    else the spec ``score`` recorded with the confidence), else to docs/method.md §5's defaults.

    Parameters
    ----------
    task : path-like or TaskSpec, optional
    t_horizon : float > 0, optional
        Window t_H, s (at least 3·t_step).
    c_thresh : float in (0, 1), optional
        C̄_thresh.
    risk : {"low", "moderate", "high", "severe"}, optional
        A preset of ``c_thresh`` (0.2, 0.4, 0.6, 0.8); not with ``c_thresh``.
    omega_max : 3 floats > 0, optional
        ω1, ω2, ω3 maxima.
    sensitivity_rate, sensitivity_accel : float > 0, optional
        λ_Ċ (1/s) and λ_C̈ (1/s²).
    hysteresis, min_dwell : float ≥ 0, optional
        h, and the seconds between switches.
    sweep : list of str, optional
        ``"PARAM=START:STOP:STEP"`` ranges (:data:`robconf.role_change.sweep.SWEEP_PARAMETERS`): the
        summary tabulates changes and robot time for each value.

    Examples
    --------
    >>> roles = robconf.Roles(risk="high").compute(conf)    # doctest: +SKIP
    """

    name = "roles"
    group = "roles"
    _parameter_constraints: ClassVar[dict[str, list[Any]]] = {
        "task": [None, "path", TaskSpec],
        "t_horizon": [None, _POSITIVE],
        "c_thresh": [None, Interval(numbers.Real, 0, 1, closed="neither")],
        "risk": [None, Options(*RISK_PRESETS)],
        "omega_max": [None, Length(3, _POSITIVE)],
        "sensitivity_rate": [None, _POSITIVE],
        "sensitivity_accel": [None, _POSITIVE],
        "hysteresis": [None, _NON_NEGATIVE],
        "min_dwell": [None, _NON_NEGATIVE],
        "sweep": [None, list, tuple],
    }

    def __init__(self, task: str | os.PathLike | TaskSpec | None = None, t_horizon: float | None = None,
                 c_thresh: float | None = None, risk: str | None = None, omega_max: Sequence[float] | None = None,
                 sensitivity_rate: float | None = None, sensitivity_accel: float | None = None,
                 hysteresis: float | None = None, min_dwell: float | None = None, sweep: Sequence[str] | None = None):
        self.task = task
        self.t_horizon = t_horizon
        self.c_thresh = c_thresh
        self.risk = risk
        self.omega_max = omega_max
        self.sensitivity_rate = sensitivity_rate
        self.sensitivity_accel = sensitivity_accel
        self.hysteresis = hysteresis
        self.min_dwell = min_dwell
        self.sweep = sweep

    def _check(self) -> None:
        if self.risk is not None and self.c_thresh is not None:
            raise ParameterError("risk", "unset when c_thresh is given (risk is a preset of c_thresh)", self.risk,
                                 self.name)
        each_omega = dict.fromkeys(("omega1_max", "omega2_max", "omega3_max"), [_POSITIVE])
        for text in self.sweep or ():
            check_sweep(text, {**self._parameter_constraints, **each_omega}, self.name)

    def compute(self, log: ConfidenceResult | Log | str | os.PathLike, *, verbose: Any = None) -> Result:
        """Role change from a :class:`~robconf.scoring.confidence.ConfidenceResult` (in memory, no file)
        or a log (a :class:`~robconf.Log` or a path) holding ``/confidence``."""
        from ..scoring.confidence import ConfidenceResult

        if not isinstance(log, ConfidenceResult):
            return super().compute(log, verbose=verbose)
        with use_log_level(verbose):
            self.check()
            return self._roles(ConfidenceData.from_result(log), log.log)

    def _compute(self, log: Log) -> RolesResult:
        return self._roles(None, log)

    def _roles(self, conf: ConfidenceData | None, log: Log | None) -> RolesResult:
        spec = self._given_spec()
        if spec is None:
            source = "defaults (no task spec in the log)"
        else:
            source = (spec.source or "the task spec given") if isinstance(self.task, TaskSpec) else str(self.task)
        if spec is not None:  # a given spec and the overrides are checked before the log is read
            self._role_params(spec.roles, float(spec.t_step))
        if conf is None:
            assert log is not None
            conf = read_confidence(log.reader)
        if spec is None and conf.task_spec:
            spec, source = read_spec(conf.task_spec, source=f"{conf.where} attr task_spec"), "the spec score recorded"
        t_step = float(spec.t_step) if spec is not None else grid_step(conf.time) or 0.1
        section = spec.roles if spec is not None else None
        params = self._role_params(section, t_step)
        overrides = self._overrides()
        swept = []
        for text in self.sweep or ():
            name, values = parse_sweep(text)
            swept.append((name, values, [self._role_params(section, t_step, sweep_overrides(name, v, overrides, params),
                                                           text) for v in values]))
        if spec is not None:
            check_grid(conf, t_step)
        series = compute_roles(conf.time, conf.C, params)
        rows = [{"parameter": name, "value": float(v), **row}
                for name, values, plist in swept for v, row in zip(values, sweep(conf.time, conf.C, plist))]
        return RolesResult(series, Table(changes_table(series, conf)), conf, spec, source, rows, log)

    def _given_spec(self) -> TaskSpec | None:
        if self.task is None or isinstance(self.task, TaskSpec):
            return self.task
        return read_spec(Path(self.task))

    def _overrides(self) -> dict[str, Any]:
        return {key: getattr(self, key) for key in _OVERRIDES}

    def _role_params(self, section: RolesSection | None, t_step: float, overrides: dict[str, Any] | None = None,
                     sweep_text: str | None = None) -> RoleParams:
        """:func:`role_params` with these overrides; a window too short for t_step names its parameter."""
        values = self._overrides() if overrides is None else overrides
        horizon = values.get("t_horizon")
        if horizon is not None:
            try:
                RolesSection.model_construct(t_horizon=horizon).check_horizon(t_step)
            except SpecError:
                need = (f"at least 3·t_step = {3 * t_step:g} s (the window needs three confidence values) "
                        f"and at most {MAX_WINDOW_STEPS:.0e}·t_step")
                if sweep_text is not None:
                    raise ParameterError("sweep", f"a range of t_horizon values, each {need}", sweep_text,
                                         self.name) from None
                raise ParameterError("t_horizon", need, horizon, self.name) from None
        return role_params(section, t_step, **values)


def roles(conf: ConfidenceResult | Log | str | os.PathLike, spec: TaskSpec | str | os.PathLike | None = None, *,
          verbose: Any = None, **overrides: Any) -> RolesResult:
    """Suggest role-change points: ``Roles(task=spec, **overrides).compute(conf)``.

    Parameters
    ----------
    conf : ConfidenceResult or Log or path-like
        What :func:`robconf.score` returned (used in memory), or a log holding ``/confidence``.
    spec : TaskSpec or path-like, optional
        The parameters' spec (default: the one ``score`` used, else docs/method.md §5 defaults).
    verbose : bool or str or int, optional
    **overrides
        Any parameter of :class:`Roles` (``c_thresh=0.4``, ``risk="high"``, ``sweep=[...]``).

    Returns
    -------
    RolesResult
        The same as ``robconf roles``.

    Examples
    --------
    >>> roles = robconf.roles(robconf.score(log), risk="high")   # doctest: +SKIP
    >>> roles.changes.to_frame()                                  # doctest: +SKIP
    >>> fig, axes = roles.plot()                                  # doctest: +SKIP
    """
    return cast(RolesResult, Roles(task=spec, **overrides).compute(conf, verbose=verbose))
