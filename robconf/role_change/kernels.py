"""The role-change kernels: pure numpy, on arrays (docs/method.md §5, thesis ch. 5).

The robot watches the window means of its confidence in the human, of the confidence's
rate and of its acceleration over the horizon t_H, turns them into three terms ω1 (from
the acceleration), ω2 (from the rate) and ω3 (from the level), and sums them into the
control value Ω. It takes control while the human leads and Ω < −h, and gives it back
while it leads and Ω > +h.

Every formula lives in exactly one function, written so that the same code serves the
offline analysis of a whole log and an online controller fed one step at a time:

- :func:`window_terms` is the window-mean formula from a window's sum and end values;
  :func:`window_means` calls it for a whole series (sums from a cumulative sum) and
  :class:`WindowState` (the last n_C values of an online run) for one step;
- :func:`omega_terms` is elementwise on arrays of any shape, and on floats without numpy
  arrays (one online step);
- :func:`switch_wanted` and :func:`dwell_elapsed` are the two parts of the leader rule,
  used by :func:`leader_update` (one step, carried :class:`LeaderState`) and by the fast
  offline :func:`decide_leader`, which only visits the candidate switch indices;
- :func:`compute_roles` chains them for a whole series into a :class:`RoleSeries`;
  :func:`changes_from_leader`, :func:`dominant_terms` and :func:`robot_time` summarise it.

This module reads the parameters (:class:`~robconf.role_change.params.RoleParams`) and nothing
else of robconf: no log, no spec, no figure.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

from .params import LN3, RoleParams

__all__ = [
    "HUMAN",
    "ROBOT",
    "window_means",
    "window_terms",
    "WindowState",
    "omega_terms",
    "LeaderState",
    "switch_wanted",
    "dwell_elapsed",
    "leader_update",
    "decide_leader",
    "changes_from_leader",
    "RoleSeries",
    "compute_roles",
    "dominant_terms",
    "robot_time",
]

#: Relative tolerance when comparing elapsed time with min_dwell on a float time grid
#: (0.3 − 0.1 is 0.19999999999999998; a dwell of 0.2 s must still allow that switch).
_DWELL_TOL = 1e-9

HUMAN = 0
ROBOT = 1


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

    Parameters
    ----------
    total : float or ndarray
        Σ of the n_C values of the window.
    now, before, second, first : float or ndarray
        C_k, C_{k−1}, C_{k−n_C+2} and C_{k−n_C+1}.
    n_c : int
        Window length in steps (≥ 3).
    t_step : float
        Update period, s.

    Returns
    -------
    c_mean, c_rate, c_accel : float or ndarray
        C̄, C̄̇ (1/s) and C̄̈ (1/s²).
    """
    c_mean = total / n_c
    c_rate = (now - first) / ((n_c - 1) * t_step)
    c_accel = ((now - before) - (second - first)) / ((n_c - 2) * t_step * t_step)
    return c_mean, c_rate, c_accel


class WindowState:
    """The last n_C confidence values of an online run, for :func:`window_terms`.

    The window sum is taken oldest first, as the cumulative sum of :func:`window_means`
    takes it; a NaN anywhere in the window makes all three means NaN, as offline.

    Parameters
    ----------
    n_c : int
        Window length in steps (≥ 3).
    t_step : float
        Update period, s.

    Raises
    ------
    ValueError
        ``n_c`` below 3.
    """

    __slots__ = ("n_c", "t_step", "values")

    def __init__(self, n_c: int, t_step: float):
        if n_c < 3:
            raise ValueError(f"n_c must be at least 3, got {n_c}")
        self.n_c = n_c
        self.t_step = t_step
        self.values: deque[float] = deque(maxlen=n_c)

    def push(self, C: float) -> tuple[float, float, float]:
        """Add C_k; C̄, C̄̇, C̄̈ at k (NaN until the window is full).

        Parameters
        ----------
        C : float
            The confidence at step k.

        Returns
        -------
        c_mean, c_rate, c_accel : float
        """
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

    Parameters
    ----------
    c_mean, c_rate, c_accel : float or array_like
        C̄, C̄̇ (1/s) and C̄̈ (1/s²), of one shape.
    params : RoleParams
        ``c_thresh``, ``omega_max`` and the two sensitivities are read.

    Returns
    -------
    omega1, omega2, omega3, omega : float or ndarray
        Floats for scalar inputs, arrays of the inputs' shape otherwise.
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

    Parameters
    ----------
    leader : int
        HUMAN (0) or ROBOT (1).
    last_switch : float or None
        Time of the last switch, s.
    """

    leader: int = HUMAN
    last_switch: float | None = None


def switch_wanted(leader: Any, omega: Any, hysteresis: float) -> Any:
    """Whether the rule asks the leader to change (elementwise; NaN Ω never does).

    The human leads and Ω < −h (the robot takes control), or the robot leads and Ω > +h
    (it gives control back).

    Parameters
    ----------
    leader : int or ndarray of int
        The current leader (HUMAN or ROBOT).
    omega : float or ndarray
        Ω.
    hysteresis : float
        h ≥ 0.

    Returns
    -------
    bool or ndarray of bool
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

    Parameters
    ----------
    time : float or ndarray
        Time of the decision, s.
    last_switch : float or None
        Time of the last switch, s (None: no switch yet).
    min_dwell : float
        s ≥ 0.

    Returns
    -------
    bool or ndarray of bool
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

    Parameters
    ----------
    state : LeaderState
        The state before this step.
    omega : float
        Ω at this step.
    time : float
        Time of this step, s.
    params : RoleParams
        ``hysteresis`` and ``min_dwell`` are read.

    Returns
    -------
    state : LeaderState
    switched : bool
    """
    if (switch_wanted(state.leader, omega, params.hysteresis)
            and dwell_elapsed(time, state.last_switch, params.dwell_before(state.leader == HUMAN))):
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

    Parameters
    ----------
    time : ndarray, shape (K,)
        The update grid, s.
    omega : ndarray, shape (K,)
        Ω.
    params : RoleParams
        ``hysteresis`` and ``min_dwell`` are read.
    state : LeaderState, optional
        The state before the first step (default: the human leads, no switch yet).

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
        dwell = params.dwell_before(leader == HUMAN)  # per direction (docs/method.md §5)
        if last is not None and dwell > 0:
            # First grid index where the dwell has elapsed (dwell_elapsed is monotone in time).
            ready = last + dwell
            j = np.searchsorted(time, ready - 2 * _DWELL_TOL * max(1.0, abs(ready)), side="left")
            lo = max(start, int(j))
            while lo < K and not dwell_elapsed(time[lo], last, dwell):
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
    """Indices where the leader changed (relative to ``initial`` before the first step).

    Parameters
    ----------
    time : ndarray, shape (K,)
        The update grid, s (the indices are into it).
    leader : ndarray, shape (K,)
        The leader after each step's decision.
    initial : int
        The leader before the first step.

    Returns
    -------
    ndarray of int
    """
    leader = np.asarray(leader)
    prev = np.concatenate(([initial], leader[:-1]))
    return np.flatnonzero(leader != prev)


# --------------------------------------------------------------------------- whole log
@dataclass
class RoleSeries:
    """Everything the role-change method computes for one confidence series.

    Parameters
    ----------
    time : ndarray, shape (K,)
        The update grid, s.
    C_mean, C_rate, C_accel : ndarray, shape (K,)
        The window means (NaN until the window is full).
    omega1, omega2, omega3, omega : ndarray, shape (K,)
        The ω terms and Ω.
    leader : ndarray of int8, shape (K,)
        HUMAN (0) or ROBOT (1) after each step's decision.
    change_index : ndarray of int
        The steps where the leader changed.
    params : RoleParams
        The parameters used.
    """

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
        """The arrays of the ``/roles`` group (docs/method.md §1 table).

        Returns
        -------
        dict of str to ndarray
        """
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

    Returns
    -------
    RoleSeries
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

    Parameters
    ----------
    result : RoleSeries

    Returns
    -------
    ndarray of str
        ``"omega1"``, ``"omega2"`` or ``"omega3"`` per change.
    """
    idx = result.change_index
    terms = np.stack([result.omega1[idx], result.omega2[idx], result.omega3[idx]], axis=1)
    to_robot = result.leader[idx] == ROBOT
    pick = np.where(to_robot, np.argmin(terms, axis=1), np.argmax(terms, axis=1)) if len(idx) else np.zeros(0, int)
    return _TERM_NAMES[pick]


def robot_time(time: np.ndarray, leader: np.ndarray, t_step: float) -> float:
    """Seconds under robot control: each step held until the next grid time (the last for t_step).

    Parameters
    ----------
    time : ndarray, shape (K,)
        The update grid, s.
    leader : ndarray, shape (K,)
        The leader after each step.
    t_step : float
        Update period, s (how long the last step is held).

    Returns
    -------
    float
    """
    time = np.asarray(time, dtype=np.float64)
    if len(time) == 0:
        return 0.0
    dt = np.diff(time, append=time[-1] + t_step)
    return float(np.sum(dt[np.asarray(leader) == ROBOT]))
