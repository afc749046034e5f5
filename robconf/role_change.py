"""Confidence-based role change (SPEC §5, thesis ch. 5).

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
  offline :func:`decide_leader`, which only visits the candidate switch indices.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from .exceptions import UsageError

__all__ = [
    "LN3",
    "RoleParams",
    "LeaderState",
    "RoleResult",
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
    "parse_sweep",
    "sweep",
    "sweep_overrides",
    "SWEEP_PARAMETERS",
    "ConfidenceData",
    "read_confidence",
    "check_grid",
    "grid_step",
    "responsible_components",
    "changes_table",
    "figure_context",
    "write_figures",
    "path_figure_name",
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
        """Parameters from a validated ``roles:`` section (:class:`robconf.spec.RolesSection`)."""
        sens = section.sensitivity
        rate = sens["rate"] if isinstance(sens, Mapping) else sens.rate
        accel = sens["accel"] if isinstance(sens, Mapping) else sens.accel
        c_thresh = section.c_thresh  # the value in force (a risk preset already applied)
        return cls(
            t_step=float(t_step),
            t_horizon=float(section.t_horizon),
            c_thresh=float(c_thresh),
            omega_max=tuple(float(v) for v in section.omega_max),
            sensitivity_rate=float(rate),
            sensitivity_accel=float(accel),
            hysteresis=float(section.hysteresis),
            min_dwell=float(section.min_dwell),
        )


def role_params(section: Any, t_step: float, **overrides: Any) -> RoleParams:
    """Validated parameters: a spec's ``roles:`` section with command-line overrides.

    Validation happens in one place, :meth:`robconf.spec.RolesSection.with_overrides`
    (same messages as for the spec file, ``where`` = ``roles.<field>``); ``None`` values
    mean "not given". ``section`` ``None`` starts from the SPEC §5 defaults.

    Raises
    ------
    SpecError
        A value out of range (c_thresh outside (0, 1), t_horizon < 3·t_step, a
        non-positive sensitivity or ω_max, both risk and c_thresh, ...).
    """
    from .spec import RolesSection

    section = RolesSection() if section is None else section
    checked = section.with_overrides(float(t_step), **overrides)
    return RoleParams.from_section(checked, t_step)


def horizon_steps(t_horizon: float, t_step: float) -> int:
    """n_C = round(t_H / t_step), halves rounded up (2.0 / 0.1 = 19.999… gives 20)."""
    return int(math.floor(t_horizon / t_step + 0.5))


# --------------------------------------------------------------------------- windows
def window_means(C: np.ndarray, n_c: int, t_step: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Window means of confidence, its rate and its acceleration (SPEC §5).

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
    if switch_wanted(state.leader, omega, params.hysteresis) and dwell_elapsed(time, state.last_switch, params.min_dwell):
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
class RoleResult:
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
    extra: dict[str, Any] = field(default_factory=dict)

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
        """The arrays of the ``/roles`` group (SPEC §1 table)."""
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


def compute_roles(time: np.ndarray, C: np.ndarray, params: RoleParams) -> RoleResult:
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
    return RoleResult(time, c_mean, c_rate, c_accel, o1, o2, o3, om, leader, idx, params)


_TERM_NAMES = np.array(["omega1", "omega2", "omega3"], dtype=object)


def dominant_terms(result: RoleResult) -> np.ndarray:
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


# --------------------------------------------------------------------------- sweep
#: Parameters ``--sweep`` can vary, and how each maps onto :class:`RoleParams` overrides.
SWEEP_PARAMETERS = (
    "t_horizon",
    "c_thresh",
    "sensitivity_rate",
    "sensitivity_accel",
    "hysteresis",
    "min_dwell",
    "omega1_max",
    "omega2_max",
    "omega3_max",
)


def parse_sweep(text: str) -> tuple[str, np.ndarray]:
    """``"c_thresh=0.2:0.8:0.1"`` -> ``("c_thresh", array([0.2, 0.3, ..., 0.8]))``.

    The stop value is included when it lies on the grid (to 1e-9 of a step). ``-`` in a
    name is read as ``_`` (``c-thresh`` works too).

    Raises
    ------
    UsageError
        Not ``NAME=START:STOP:STEP``, an unknown name, a non-positive step, stop < start,
        or more than 10 000 values.
    """
    name, sep, rng = text.partition("=")
    name = name.strip().replace("-", "_")
    where = f"--sweep {text}"
    if not sep:
        raise UsageError("--sweep expects NAME=START:STOP:STEP", where, "e.g. --sweep c_thresh=0.2:0.8:0.1")
    if name not in SWEEP_PARAMETERS:
        raise UsageError(f"--sweep cannot vary {name!r}", where, "one of: " + ", ".join(SWEEP_PARAMETERS))
    parts = rng.split(":")
    try:
        nums = [float(p) for p in parts]
    except ValueError:
        nums = []
    if len(parts) != 3 or len(nums) != 3 or not all(math.isfinite(v) for v in nums):
        raise UsageError("--sweep range must be START:STOP:STEP with three numbers", where, "e.g. 0.2:0.8:0.1")
    start, stop, step = nums
    if step <= 0:
        raise UsageError("--sweep step must be positive", where)
    if stop < start:
        raise UsageError("--sweep stop is below start", where)
    count = int(math.floor((stop - start) / step + 1e-9)) + 1
    if count > 10_000:
        raise UsageError(f"--sweep gives {count} values", where, "at most 10000; use a larger step")
    values = start + step * np.arange(count)
    return name, np.round(values, 12)


def sweep_overrides(name: str, value: float, base: Mapping[str, Any], params: RoleParams) -> dict[str, Any]:
    """The option overrides one sweep value stands for, on top of the ``base`` overrides
    (``params``: the parameters in force without the sweep, for the other two ω maxima)."""
    out = dict(base)
    if name.startswith("omega") and name.endswith("_max"):
        which = int(name[5]) - 1
        current = list(out.get("omega_max") or params.omega_max)
        current[which] = float(value)
        out["omega_max"] = current
    else:
        out[name] = float(value)
        if name == "c_thresh":
            out.pop("risk", None)  # the swept threshold replaces a --risk preset
    return out


def sweep(time: np.ndarray, C: np.ndarray, params_list: Sequence[RoleParams]) -> list[dict[str, Any]]:
    """Number of changes and time under robot control for each parameter set.

    The windows depend only on n_C, so they are computed once per distinct horizon.
    """
    time = np.asarray(time, dtype=np.float64)
    C = np.asarray(C, dtype=np.float64)
    windows: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
    rows = []
    for p in params_list:
        if p.n_c not in windows:
            windows[p.n_c] = window_means(C, p.n_c, p.t_step)
        o1, o2, o3, om = omega_terms(*windows[p.n_c], p)
        leader, _ = decide_leader(time, om, p)
        idx = changes_from_leader(time, leader)
        to_robot = int(np.sum(leader[idx] == ROBOT))
        rt = robot_time(time, leader, p.t_step)
        rows.append({
            "changes": int(len(idx)),
            "to_robot": to_robot,
            "to_human": int(len(idx)) - to_robot,
            "robot_time_s": rt,
            "robot_fraction": rt / max(len(time) * p.t_step, 1e-300),
            "first_change_s": float(time[idx[0]]) if len(idx) else None,
        })
    return rows


def with_values(params: RoleParams, **values: Any) -> RoleParams:
    """A copy of ``params`` with some fields replaced (no validation)."""
    return replace(params, **values)


# --------------------------------------------------------------------------- log level
@dataclass
class ConfidenceData:
    """What ``roles`` reads from a log's ``/confidence`` group (written by ``robconf score``)."""

    time: np.ndarray
    C: np.ndarray
    phi: np.ndarray | None
    loss: np.ndarray | None
    components: list[str]
    enabled: np.ndarray | None
    task_spec: str | None
    where: str


def _numeric(values: Any, where: str) -> np.ndarray:
    """A dataset as float64, or a DataError naming it when it holds strings or objects."""
    from .exceptions import DataError

    arr = np.asarray(values)
    if arr.dtype.kind not in "biuf":
        raise DataError(f"dataset must be numeric, got {arr.dtype.kind == 'O' and 'strings' or arr.dtype}", where,
                        "re-run robconf score")
    return arr.astype(np.float64, copy=False)


def read_confidence(reader: Any) -> ConfidenceData:
    """Read ``/confidence`` from an open log.

    Raises
    ------
    DataError
        No ``/confidence`` group (the log was not scored), or ``time``/``C`` missing,
        mis-shaped, or of different lengths.
    """
    from .exceptions import DataError

    where = f"{reader.display_name}:/confidence"
    if not reader.has("/confidence"):
        raise DataError("log has no /confidence group", where,
                        f"run robconf score {reader.display_name} -o scored.h5 first")
    group = reader.read_group("/confidence")
    data, attrs = group.datasets, group.attrs
    for key in ("time", "C"):
        if key not in data:
            raise DataError(f"/confidence has no {key} dataset", f"{where}/{key}", "re-run robconf score")
    time = _numeric(data["time"], f"{where}/time")
    C = _numeric(data["C"], f"{where}/C")
    if time.ndim != 1 or C.ndim != 1 or len(time) != len(C):
        raise DataError(f"/confidence time {time.shape} and C {C.shape} must be 1-D of equal length", where)
    if len(time) and (not np.isfinite(time).all() or (np.diff(time) <= 0).any()):
        raise DataError("/confidence/time is not finite and strictly increasing", f"{where}/time")
    valid = C[~np.isnan(C)]
    if len(valid) and ((valid < 0) | (valid > 1)).any():
        i = int(np.flatnonzero(~np.isnan(C) & ((C < 0) | (C > 1)))[0])
        raise DataError(f"confidence must be in [0, 1], got {C[i]}", f"{where}/C[{i}]", "re-run robconf score")
    comps = attrs.get("components")
    phi = data.get("phi")
    components: list[str] = []
    if phi is not None:
        phi = _numeric(phi, f"{where}/phi")
        if phi.ndim == 1:
            phi = phi[:, None]
        if phi.shape[0] != len(time):
            raise DataError(f"/confidence/phi has {phi.shape[0]} rows, time has {len(time)}", f"{where}/phi")
        components = [str(c) for c in np.atleast_1d(comps)] if comps is not None else []
        if len(components) != phi.shape[1]:
            components = [f"component {i + 1}" for i in range(phi.shape[1])]
    loss = data.get("loss")
    if loss is not None:
        loss = _numeric(loss, f"{where}/loss")
        if loss.ndim == 1:
            loss = loss[:, None]
        if phi is None or loss.shape != phi.shape:
            loss = None  # not usable for attribution; the rest still works
    enabled = data.get("enabled")
    if enabled is not None:
        enabled = np.asarray(enabled).astype(bool)
        if enabled.ndim == 1:
            enabled = enabled[:, None]
        if phi is None or enabled.shape != phi.shape:
            enabled = None
    spec_text = attrs.get("task_spec")
    return ConfidenceData(time, C, phi, loss, components, enabled,
                          str(spec_text) if spec_text else None, where)


def grid_step(time: np.ndarray) -> float | None:
    """The step of an update grid (median difference), or None with fewer than 2 points."""
    if len(time) < 2:
        return None
    return float(np.median(np.diff(time)))


def check_grid(conf: ConfidenceData, t_step: float) -> None:
    """Refuse a confidence grid whose step is not the spec's t_step (a mismatched --task).

    Raises
    ------
    DataError
    """
    from .exceptions import DataError

    step = grid_step(conf.time)
    if step is not None and abs(step - t_step) > 1e-6 * t_step:
        raise DataError(
            f"confidence update step {step:g} s differs from the spec's t_step {t_step:g} s",
            f"{conf.where}/time",
            "the task spec does not match the one the log was scored with; re-score or fix --task",
        )


def responsible_components(conf: ConfidenceData, index: np.ndarray) -> np.ndarray:
    """For each step index, the component with the largest loss (SPEC §4.4), or ``""``.

    ``""`` where no component costs any confidence (all losses ≤ 0 or NaN) or no loss is stored.
    """
    index = np.asarray(index, dtype=np.int64)
    if conf.loss is None or not conf.components or len(index) == 0:
        return np.array([""] * len(index), dtype=object)
    rows = conf.loss[index]
    filled = np.where(np.isnan(rows), -np.inf, rows)
    best = np.argmax(filled, axis=1)
    top = filled[np.arange(len(index)), best]
    names = np.array(conf.components, dtype=object)[best]
    return np.where(top > 0, names, "").astype(object)


def changes_table(result: RoleResult, conf: ConfidenceData) -> dict[str, np.ndarray]:
    """The ``/roles/changes`` table: SPEC's ``time``, ``to``, ``omega`` plus ``dominant``
    (the ω term that pushed hardest) and ``component`` (the largest confidence loss)."""
    idx = result.change_index
    return {
        "time": result.change_time.astype(np.float64),
        "to": result.change_to,
        "omega": result.change_omega.astype(np.float64),
        "dominant": dominant_terms(result),
        "component": responsible_components(conf, idx),
    }


# --------------------------------------------------------------------------- figures
def path_figure_name(path: Any) -> Any:
    """Where the path figure (Fig 5.12) goes beside ``--plot FIG``: ``FIG-path.EXT``."""
    from pathlib import Path

    p = Path(path)
    return p.with_name(f"{p.stem}-path{p.suffix}")


def figure_context(reader: Any, spec: Any, conf: ConfidenceData) -> dict[str, Any]:
    """What the figures need from the log besides ``/roles``: enabling spans and the 2-D path.

    ``enabled`` (K,) is true where any component's ``enabled_when`` holds (from
    ``/confidence/enabled`` when score stored it, else evaluated from the spec's
    observations); ``path`` is the first ``distance_to_path`` observation on a 2-D signal
    with an inline path: its raw trace, the polyline, and the point at every grid step.
    """
    from .exceptions import DataError
    from .observations import compute_observations, sample_latest

    ctx: dict[str, Any] = {"enabled": None, "enabled_label": "enabling signal on", "path": None}
    if spec is None:
        return ctx
    K = len(conf.time)
    conds = [(name, comp.enabled) for name, comp in spec.components.items() if comp.enabled is not None]
    if conf.enabled is not None:
        ctx["enabled"] = conf.enabled.any(axis=1)
    elif conds:
        try:
            obs = compute_observations(spec, reader)
        except DataError:
            obs = None  # the log lacks a signal the spec reads: the figure goes without shading
        if obs is not None:
            mask = np.zeros(len(obs.time), dtype=bool)
            for _, cond in conds:
                mask |= np.asarray(cond.evaluate(obs.values, n=len(obs.time)), dtype=bool)
            # the observation grid is the confidence grid; resample in case a step lost an end
            if len(obs.time) != K or not np.allclose(obs.time, conf.time):
                mask = sample_latest(obs.time, mask.astype(float), conf.time) > 0.5
            ctx["enabled"] = mask
    if conds:
        texts = sorted({c.text for _, c in conds})
        ctx["enabled_label"] = "enabled (" + " or ".join(texts) + ")"
    for name, obs in spec.observations.items():
        if obs.op != "distance_to_path" or isinstance(obs.path, str) or obs.path is None:
            continue
        try:
            t, v = reader.read_signal(obs.signal)
        except DataError:
            continue  # not in this log: no path figure from it
        v = np.asarray(v, dtype=np.float64)
        if v.ndim != 2 or v.shape[1] != 2:
            continue
        polyline = np.asarray(obs.path, dtype=np.float64)
        on_grid = np.stack([sample_latest(t, v[:, 0], conf.time), sample_latest(t, v[:, 1], conf.time)], axis=1)
        ctx["path"] = {"observation": name, "signal": obs.signal, "time": t, "points": v,
                       "polyline": polyline, "grid_points": on_grid}
        break
    return ctx


def write_figures(fig_path: Any, result: RoleResult, conf: ConfidenceData, ctx: dict[str, Any],
                  title: str | None = None) -> list[str]:
    """Draw and save the role-change figure and, with a 2-D path, the path figure.

    Returns
    -------
    list of str
        The files written.
    """
    from .observations import sample_latest
    from .plotting import save_figure
    from .plotting.roles import nearest_segment, plot_path, plot_roles, run_sections, spans

    sections = None
    path = ctx.get("path")
    enabled = ctx.get("enabled")
    # Sections are the presses of the enabling button (thesis ch. 5: one press per section of
    # the path), named by the path segment they follow. With fewer than two presses there is
    # nothing to tell apart in time: plain shading, and the path coloured segment by segment.
    by_runs = enabled is not None and len(spans(conf.time, enabled)) >= 2
    if path is not None and by_runs:
        sections = run_sections(enabled, nearest_segment(path["grid_points"], path["polyline"]))
    fig, _ = plot_roles(result, phi=conf.phi, components=conf.components, C=conf.C, enabled=ctx.get("enabled"),
                        sections=sections, enabled_label=ctx.get("enabled_label", "enabling signal on"), title=title)
    save_figure(fig, fig_path)
    written = [str(fig_path)]
    if path is not None:
        # the trace at the robot's rate, coloured by the section of its grid step
        if by_runs:
            trace_sections = sample_latest(conf.time, sections.astype(float), path["time"])
            trace_sections = np.where(np.isnan(trace_sections), -1, trace_sections).astype(np.int64)
        else:
            trace_sections = nearest_segment(path["points"], path["polyline"])
        idx = result.change_index
        fig, _ = plot_path(path["points"], path=path["polyline"], change_points=path["grid_points"][idx],
                           change_to=result.change_to, sections=trace_sections,
                           title=(title + ": path" if title else None))
        out = path_figure_name(fig_path)
        save_figure(fig, out)
        written.append(str(out))
    return written
