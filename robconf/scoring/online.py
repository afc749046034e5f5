"""Confidence and role change on the live robot, one step at a time.

The offline steps (``robconf score``, ``robconf roles``) see a whole log; a robot controller
sees one sample at a time and must decide at every update step. The objects here carry the
state between steps and CALL THE OFFLINE KERNELS for every formula, so online and offline
cannot drift apart:

- :class:`OnlineObservations` buffers raw samples per signal and, when the grid time t_k is
  crossed, evaluates each observation with :func:`robconf.scoring.observations.sample_latest` /
  ``sample_mean`` / ``moving_stats`` and the observation op of the offline code;
- :class:`OnlineScorer` turns one step of observations into arc flows, φ and C with the
  kernels of :mod:`robconf.scoring.confidence` on Python floats: the flow plan compiled once from
  the spec (:func:`robconf.scoring.flows.flow_plan`, the same plan ``arc_flows`` evaluates on
  whole arrays offline), :func:`~robconf.scoring.confidence.phi_step` and
  :func:`~robconf.scoring.confidence.confidence_step`;
- :class:`OnlineRoles` keeps the last n_C confidence values
  (:class:`robconf.role_change.WindowState`, which calls :func:`robconf.role_change.window_terms`, the
  formula of ``window_means``) and calls :func:`robconf.role_change.omega_terms` and
  :func:`robconf.role_change.leader_update`;
- :func:`run_stream` is the loop of ``robconf score --stream``: JSON lines of samples in,
  one JSON line per update step out, malformed lines reported on stderr and skipped.

When is a step emitted? The update grid starts at t_0, the time at which every signal the
spec reads has delivered its first sample (the latest stream start, as offline), and
t_k = t_0 + k·t_step. Step k is computed once every signal has delivered a sample later
than t_k: only then is "the latest sample at or before t_k" known for every signal (signals
may arrive out of step with each other, e.g. with different transport delays; each signal's
own samples come in time order). With ``max_delay`` a step waits at most that long for a
silent signal. :meth:`OnlineObservations.finish` emits the steps up to the earliest last
sample, which makes a log fed sample by sample give exactly the offline grid.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, TextIO, cast

import numpy as np

from .._json import jsonable
from .._util import parse_address
from ..exceptions import DataError, UsageError
from ..role_change import step as _roles
from . import observations as _obs
from .flows import flow_plan

if TYPE_CHECKING:  # pragma: no cover
    from ..log import Log

#: Seconds a stream's samples may jump past the latest one before it counts as a new recording.
MAX_GAP = 60.0

__all__ = [
    "MAX_GAP",
    "ObservationStep",
    "OnlineObservations",
    "RoleStep",
    "OnlineRoles",
    "StepResult",
    "OnlineScorer",
    "iter_samples",
    "run_stream",
]

# --------------------------------------------------------------------------- observations
@dataclass
class ObservationStep:
    """The observations at one grid time."""

    k: int
    time: float
    values: dict[str, float]


class _SignalBuffer:
    """The raw samples of one signal still needed by some observation.

    Held in growing numpy arrays with a start offset, so a step reads views (no copy) and
    dropping old samples is moving the offset.
    """

    __slots__ = ("times", "values", "lo", "hi", "first", "last", "shape")

    def __init__(self) -> None:
        self.times = np.empty(0)
        self.values = np.empty(0)
        self.lo = self.hi = 0
        self.first: float | None = None
        self.last: float | None = None
        self.shape: tuple[int, ...] | None = None

    def append(self, t: float, value: Any) -> None:
        if self.shape is None:
            self.shape = np.shape(value)
            self.times = np.empty(64)
            self.values = np.empty((64, *self.shape))
        if self.hi == len(self.times):
            n = self.hi - self.lo
            cap = max(64, 2 * n)
            times, values = np.empty(cap), np.empty((cap, *self.shape))
            times[:n], values[:n] = self.times[self.lo:self.hi], self.values[self.lo:self.hi]
            self.times, self.values, self.lo, self.hi = times, values, 0, n
        self.times[self.hi] = t
        self.values[self.hi] = value
        self.hi += 1
        if self.first is None:
            self.first = t
        self.last = t

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        return self.times[self.lo:self.hi], self.values[self.lo:self.hi]

    def drop_before(self, t: float, keep: float) -> None:
        """Drop samples no later step can need: keep the latest one at or before ``t``, and
        those inside ``(t − keep, t]``."""
        times = self.times[self.lo:self.hi]
        cut = min(int(np.searchsorted(times, t - keep, side="right")), int(np.searchsorted(times, t, side="right"))) - 1
        if cut > 0:
            self.lo += cut


class OnlineObservations:
    """A task spec's observations computed causally from samples fed one at a time.

    Parameters
    ----------
    spec : TaskSpec
        The validated task spec (:func:`robconf.scoring.spec.read_spec`).
    paths : mapping of str to array_like, optional
        Vertices of the polylines that ``distance_to_path`` observations name by signal
        (``path: robot/planned_path``): online there is no log to read them from.
    max_delay : float, optional
        Seconds a step may wait for a silent signal. ``None`` (default) waits until every
        signal has moved past t_k, which reproduces the offline grid exactly; a value lets a
        dead sensor not stall the robot (its last sample is then used, as the latest-sample
        rule says).
    max_gap : float or None
        Seconds a sample may jump past the latest one before the stream counts as a new
        recording (:meth:`gap`; default :data:`MAX_GAP`, 60 s): one glitched time stamp
        cannot make a live scorer compute millions of steps. ``None``: no bound.

    Notes
    -----
    Samples are keyed by the signal path without index (``"robot/F_H"`` with a vector
    value serves ``robot/F_H`` and ``robot/F_H[2]``). Values are floats or lists; ``None``
    means a dropout (NaN).
    """

    def __init__(self, spec: Any, paths: Mapping[str, Any] | None = None, max_delay: float | None = None,
                 max_gap: float | None = MAX_GAP):
        for key, value in (("max_delay", max_delay), ("max_gap", max_gap)):
            if value is not None and not (isinstance(value, (int, float)) and value >= 0):
                raise UsageError(f"{key} must be a non-negative number of seconds, got {value!r}", key)
        self.max_delay = None if max_delay is None else float(max_delay)
        self.max_gap = None if max_gap is None else float(max_gap)
        self.spec = spec
        self.t_step = float(spec.t_step)
        self._obs = dict(spec.observations)
        self._signal_of: dict[str, tuple[str, tuple[int, ...]]] = {}
        self._params: dict[str, dict[str, Any]] = {}
        given = dict(paths or {})
        for name, obs in self._obs.items():
            self._signal_of[name] = parse_address(obs.signal)
            for key in obs.op_class.signal_params:
                value = obs.op_params()[key]
                if isinstance(value, str) and value not in given:
                    raise UsageError(f"observation {name!r} reads its {key} from signal {value!r}",
                                     f"observations.{name}.{key}", f"give its vertices: {key}s={{address: array}}")
            self._params[name] = _obs.op_arrays(name, obs, given.__getitem__)
        self.signals = sorted({sig for sig, _ in self._signal_of.values()})
        # how far back each signal's raw samples are needed (moving windows)
        self._keep: dict[str, float] = dict.fromkeys(self.signals, 0.0)
        for name, obs in self._obs.items():
            sig = self._signal_of[name][0]
            self._keep[sig] = max(self._keep[sig], obs.op_class.lookback(self._params[name]))
        self.reset()

    def reset(self) -> None:
        """Forget every sample (a new recording starts)."""
        self._buf = {sig: _SignalBuffer() for sig in self.signals}
        self.t0: float | None = None
        self.k = 0
        self.last_time: float | None = None
        # the previous sampled values each op's kernel reads (its ``history``), oldest first
        self._prev_x: dict[str, list[np.ndarray]] = {name: [] for name in self._obs}
        self._prev_grid: float | None = None
        # ops reading every raw sample (age): the state they carry between steps
        self._state: dict[str, Any] = {name: obs.op_class.online_state(self._params[name])
                                       for name, obs in self._obs.items()}

    # -- feeding
    def grid_time(self, k: int) -> float:
        """t_k, computed as the offline grid computes it."""
        assert self.t0 is not None  # known once every signal has delivered a sample
        return float(self.t0 + np.float64(k) * self.t_step)

    def gap(self, t: float) -> float | None:
        """How far ``t`` jumps past the latest sample, when that is more than ``max_gap`` (else None)."""
        if self.max_gap is None or self.last_time is None or not t - self.last_time > self.max_gap:
            return None
        return t - self.last_time

    def update(self, t: float, samples: Mapping[str, Any]) -> list[ObservationStep]:
        """Feed the samples taken at time ``t``; returns the grid steps this completes.

        See :meth:`iter_update`, which yields each step as it is computed.
        """
        return list(self.iter_update(t, samples))

    def iter_update(self, t: float, samples: Mapping[str, Any]) -> Iterator[ObservationStep]:
        """Feed the samples taken at time ``t``; yields the grid steps this completes, one by one.

        Step k is complete when every signal has delivered a sample later than t_k (then
        "the latest sample at or before t_k" is known for all), or, with ``max_delay``, when
        any sample is later than t_k + ``max_delay`` (a silent signal's last value is used).
        Signals may arrive out of step with each other; each signal's own samples must come
        in time order.

        Raises
        ------
        DataError
            ``t`` is not finite, a signal's sample is not later than its previous one or
            comes after its step was computed, a value is not a number or has the wrong
            shape (also for the observations that read it). Nothing is ingested then.
        """
        try:
            t = float(t)
        except OverflowError:
            raise DataError(f"sample time is not finite ({t})", "t") from None
        if not math.isfinite(t):
            raise DataError(f"sample time is not finite ({t})", "t")
        parsed: dict[str, Any] = {}
        for key, value in samples.items():
            if key not in self._buf:
                continue  # signals the spec does not read are ignored
            buf = self._buf[key]
            if buf.last is not None and t <= buf.last:
                raise DataError(f"signal {key!r} sample at {t:g} s is not after its previous one ({buf.last:g} s)",
                                key, "each signal's samples must come in time order")
            if self._prev_grid is not None and t <= self._prev_grid:
                raise DataError(f"signal {key!r} sample at {t:g} s comes after step {self.k - 1} "
                                f"(t = {self._prev_grid:g} s) was computed", key, "increase max_delay")
            parsed[key] = self._value(key, value)
        for key, value in parsed.items():
            self._buf[key].append(t, value)
        self.last_time = t if self.last_time is None else max(self.last_time, t)
        firsts = [b.first for b in self._buf.values()]
        if self.t0 is None and None not in firsts:
            self.t0 = max(cast(list[float], firsts))
        yield from self._advance()

    def finish(self) -> list[ObservationStep]:
        """The remaining steps up to the earliest last sample (the offline grid's end)."""
        if self.t0 is None:
            return []
        t_end = min(self._lasts())
        n = int(np.floor((t_end - self.t0) / self.t_step + 1e-9)) + 1  # as observations.update_grid
        out = []
        while self.k < n:
            out.append(self._emit())
        return out

    def _value(self, key: str, value: Any) -> Any:
        """A sample as a float or a float array, checked against the signal's earlier samples."""
        try:
            if isinstance(value, (list, tuple, np.ndarray)):
                try:  # numpy reads None as NaN: the direct conversion serves nearly every sample
                    value = np.asarray(value, dtype=np.float64)
                except (TypeError, ValueError):
                    value = np.asarray([math.nan if v is None else v for v in np.asarray(value, dtype=object).ravel()],
                                       dtype=np.float64).reshape(np.shape(value))
                shape = value.shape
            else:
                value = math.nan if value is None else float(value)
                shape = ()
        except (TypeError, ValueError, OverflowError):
            raise DataError(f"signal {key!r} sample is not a number: {str(value)[:40]!r}", key) from None
        ref = self._buf[key].shape
        if ref is not None and shape != ref:
            raise DataError(f"signal {key!r} sample has shape {shape}, earlier ones {ref}", key)
        if ref is None:
            self._check_sample_shape(key, shape)
        return value

    def _check_sample_shape(self, key: str, shape: tuple[int, ...]) -> None:
        """The first sample of a signal must suit every observation reading it (as offline)."""
        for name, (sig, idx) in self._signal_of.items():
            if sig != key:
                continue
            if len(idx) > len(shape) or any(i >= s for i, s in zip(idx, shape)):
                raise DataError(f"signal {key!r} samples of shape {shape} have no element {list(idx)}",
                                f"observations.{name}.signal")
            _obs.check_element_shape(name, self._obs[name], shape[len(idx):])

    def _lasts(self) -> list[float]:
        """Each signal's last sample time (all are known once t0 is)."""
        return cast(list[float], [b.last for b in self._buf.values()])

    def _advance(self) -> Iterator[ObservationStep]:
        if self.t0 is None:
            return
        known = min(self._lasts())
        if self.max_delay is not None and self.last_time is not None:
            known = max(known, self.last_time - self.max_delay)
        while self.grid_time(self.k) < known:
            yield self._emit()

    def _emit(self) -> ObservationStep:
        tk = self.grid_time(self.k)
        grid = np.array([tk]) if self._prev_grid is None else np.array([self._prev_grid, tk])
        arrays = {sig: buf.arrays() for sig, buf in self._buf.items()}
        values: dict[str, float] = {}
        with np.errstate(invalid="ignore"):
            for name, obs in self._obs.items():
                values[name] = self._observe(name, obs, arrays, grid)
        step = ObservationStep(self.k, tk, values)
        self._prev_grid = tk
        self.k += 1
        self._trim(tk)
        return step

    def _observe(self, name: str, obs: Any, arrays: dict[str, tuple[np.ndarray, np.ndarray]],
                 grid: np.ndarray) -> float:
        """One observation at the last grid time, with the offline sampling kernels and op."""
        sig, idx = self._signal_of[name]
        t, v = arrays[sig]
        if idx:
            if v.ndim < 1 + len(idx) or any(i >= s for i, s in zip(idx, v.shape[1:])):
                raise DataError(f"index {list(idx)} out of range for samples of shape {v.shape[1:]}",
                                f"observations.{name}.signal = {obs.signal}")
            v = v[(slice(None),) + idx]
        op = obs.op_class
        state = self._state[name]
        if state is not None:
            return float(state.observe(t, v, float(grid[-1])))
        params = self._params[name]
        x = op.sample(t, v, grid, t_step=self.t_step, resample=obs.resample, params=params)[-1:]
        prev = self._prev_x[name]
        # the kernel sees the same consecutive sampled values as offline: bit for bit the same result
        window = np.concatenate(prev + [x]) if prev else x
        if op.history:
            prev.append(x)
            del prev[:-op.history]
        y = np.asarray(op.kernel(window, self.t_step, params), dtype=np.float64)
        return float(y[-1])

    def _trim(self, tk: float) -> None:
        for sig, buf in self._buf.items():
            if buf.hi - buf.lo > 64:  # trimming small buffers costs more than it saves
                buf.drop_before(tk, self._keep[sig])


# --------------------------------------------------------------------------- roles
@dataclass
class RoleStep:
    """The role-change quantities after the decision at one step."""

    time: float
    C: float
    C_mean: float
    C_rate: float
    C_accel: float
    omega1: float
    omega2: float
    omega3: float
    omega: float
    leader: int
    changed: bool

    def as_dict(self) -> dict[str, Any]:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


class OnlineRoles:
    """The role-change rule fed one confidence value per update step.

    Parameters
    ----------
    params : RoleParams
        From :func:`robconf.role_change.role_params` (or :meth:`from_spec`).
    """

    def __init__(self, params: _roles.RoleParams):
        self.params = params
        self.reset()

    @classmethod
    def from_spec(cls, spec: Any, **overrides: Any) -> OnlineRoles:
        """From a task spec's ``roles:`` section, with the same overrides as ``robconf roles``."""
        return cls(_roles.role_params(spec.roles, spec.t_step, **overrides))

    def reset(self) -> None:
        self.state = _roles.LeaderState()
        self._window = _roles.WindowState(self.params.n_c, self.params.t_step)
        self.changes: list[tuple[float, str, float]] = []

    @property
    def leader(self) -> int:
        return self.state.leader

    def step(self, time: float, C: float) -> RoleStep:
        """One update: the window means, ω terms, Ω and the leader's decision at ``time``."""
        time, C = float(time), float(C)
        c_mean, c_rate, c_accel = self._window.push(C)
        o1, o2, o3, om = _roles.omega_terms(c_mean, c_rate, c_accel, self.params)
        self.state, changed = _roles.leader_update(self.state, om, time, self.params)
        leader = int(self.state.leader)
        if changed:
            self.changes.append((time, "robot" if leader == _roles.ROBOT else "human", om))
        return RoleStep(time, C, c_mean, c_rate, c_accel, o1, o2, o3, om, leader, changed)


# --------------------------------------------------------------------------- confidence
@dataclass
class StepResult:
    """Everything known after update step k.

    ``phi``, ``loss`` map component names to values; ``roles`` is ``None`` when the scorer
    was built without role change; ``loss`` is empty unless asked for.
    """

    k: int
    time: float
    C: float
    phi: dict[str, float]
    observations: dict[str, float]
    roles: RoleStep | None = None
    loss: dict[str, float] = field(default_factory=dict)
    dropouts: list[str] = field(default_factory=list)

    @property
    def omega(self) -> float:
        return self.roles.omega if self.roles is not None else math.nan

    @property
    def leader(self) -> int | None:
        return self.roles.leader if self.roles is not None else None

    def as_dict(self) -> dict[str, Any]:
        """A JSON-ready mapping (NaN becomes ``None``): one line of ``score --stream``."""
        out: dict[str, Any] = {"k": self.k, "t": self.time, "C": self.C, "phi": dict(self.phi)}
        if self.loss:
            out["loss"] = dict(self.loss)
        if self.roles is not None:
            r = self.roles
            out.update(C_mean=r.C_mean, C_rate=r.C_rate, C_accel=r.C_accel, omega1=r.omega1, omega2=r.omega2,
                       omega3=r.omega3, omega=r.omega, leader=r.leader,
                       change=("robot" if r.leader == _roles.ROBOT else "human") if r.changed else None)
        out["observations"] = dict(self.observations)
        if self.dropouts:
            out["dropouts"] = list(self.dropouts)
        result: dict[str, Any] = jsonable(out)
        return result


class OnlineScorer:
    """φ, C (and Ω and the leader) after every update step, from a task spec.

    Feed it raw samples with :meth:`update` (results come out as grid steps are crossed) or
    one step of observation values with :meth:`step`. Both use the formulas of the offline
    code, on floats: the spec's :class:`~robconf.scoring.flows.FlowPlan` (compiled once),
    :func:`~robconf.scoring.confidence.phi_step`, :func:`~robconf.scoring.confidence.confidence_step` (C
    and loss), and :class:`OnlineRoles` for role change.

    Parameters
    ----------
    spec : TaskSpec
        The validated task spec.
    roles : bool
        Also run the role-change rule (the spec's ``roles:`` section with ``role_overrides``).
    loss : bool
        Also compute the attribution ``loss`` of every component at every step (docs/method.md §4.4).
    paths : mapping, optional
        Polyline vertices for ``distance_to_path`` observations that name a signal.
    max_delay, max_gap : float, optional
        See :class:`OnlineObservations`. A jump beyond ``max_gap`` ends the recording (its
        last steps are returned as by :meth:`finish`) and starts a new one (:meth:`reset`).
    **role_overrides
        As the options of ``robconf roles`` (``c_thresh=0.4``, ``risk="high"``, ...).

    Examples
    --------
    >>> scorer = OnlineScorer(read_spec("configs/role-change.yaml"))     # doctest: +SKIP
    >>> for t, samples in robot_bus():                                    # doctest: +SKIP
    ...     for res in scorer.update(t, samples):
    ...         if res.roles.changed: hand_over(res.leader)
    """

    def __init__(self, spec: Any, *, roles: bool = True, loss: bool = False, paths: Mapping[str, Any] | None = None,
                 max_delay: float | None = None, max_gap: float | None = MAX_GAP, **role_overrides: Any):
        from . import confidence as _conf

        self._conf = _conf
        self.spec = spec
        self.components = list(spec.components)
        self.initial, self.critical, self.weights = _conf._spec_vectors(spec)
        self.c_min = float(spec.confidence.c_min)
        self.with_loss = bool(loss)
        self.observer = OnlineObservations(spec, paths=paths, max_delay=max_delay, max_gap=max_gap)
        self.roles = OnlineRoles.from_spec(spec, **role_overrides) if roles else None
        self._names = list(spec.observations)
        self.t_step = float(spec.t_step)
        # compiled once: the per-step path never walks the spec again
        self._plan = flow_plan(spec)
        self._weights = _conf.confidence_weights(self.critical, self.weights, self.c_min)
        self._initial = [float(v) for v in self.initial]
        self.reset()

    def reset(self) -> None:
        """Start over: φ back to ``initial``, no samples, the human leading."""
        self.observer.reset()
        if self.roles is not None:
            self.roles.reset()
        self._phi = list(self._initial)
        self.k = 0
        self.dropout_counts: dict[str, int] = {}

    @property
    def phi(self) -> np.ndarray:
        """φ after the last step (``initial`` before the first), in component order."""
        return np.array(self._phi, dtype=np.float64)

    def step(self, values: Mapping[str, float], time: float | None = None) -> StepResult:
        """One update step from the observation values at t_k (NaN or ``None``: dropout).

        At the first step φ is ``initial`` (no flow, as offline); then
        φ_k = clip(φ_{k−1} + B·(inflow − outflow), 0, 1).
        """
        try:
            obs = {n: (math.nan if values[n] is None else float(values[n])) for n in self._names}
        except KeyError:
            missing = [n for n in self._names if n not in values]
            raise UsageError(f"missing observation {missing[0]!r}", "OnlineScorer.step",
                             "give every observation of the spec: " + ", ".join(self._names)) from None
        t = float(self.k * self.t_step if time is None else time)
        dropped: list[str] = []
        phi = self._phi
        if self.k:
            inflow, outflow, enabled, dropped = self._plan.step(obs)
            phi_step = self._conf.phi_step
            phi = [phi_step(p, i, o, e) for p, i, o, e in zip(phi, inflow, outflow, enabled)]
            counts = self.dropout_counts
            for arc in dropped:
                counts[arc] = counts.get(arc, 0) + 1
        self._phi = phi
        C, loss_row = self._conf.confidence_step(phi, self._weights, self.with_loss)
        loss = dict(zip(self.components, loss_row)) if loss_row is not None else {}
        role = self.roles.step(t, C) if self.roles is not None else None
        res = StepResult(self.k, t, C, dict(zip(self.components, phi)), obs, role, loss, dropped)
        self.k += 1
        return res

    def update(self, t: float, samples: Mapping[str, Any]) -> list[StepResult]:
        """Feed the samples taken at time ``t`` (``{"robot/speed": 0.2, "robot/F_H": [..]}``).

        Returns the results of the update steps that ``t`` completes (often none, sometimes
        several when samples are sparse); see :meth:`iter_update`.
        """
        return list(self.iter_update(t, samples))

    def iter_update(self, t: float, samples: Mapping[str, Any]) -> Iterator[StepResult]:
        """:meth:`update`, yielding each step's result as soon as it is computed.

        A ``t`` more than ``max_gap`` past the latest sample first yields the last steps
        of the recording so far (:meth:`finish`), then starts over (:meth:`reset`) with
        these samples as the first of a new recording.
        """
        if self.observer.gap(float(t)) is not None:
            yield from self.finish()
            self.reset()
        for s in self.observer.iter_update(t, samples):
            yield self.step(s.values, s.time)

    def finish(self) -> list[StepResult]:
        """The last steps, up to the earliest last sample (end of a recording)."""
        return [self.step(s.values, s.time) for s in self.observer.finish()]


# --------------------------------------------------------------------------- replay and stream
def iter_samples(log: Log, signals: Iterable[str]) -> Iterable[tuple[float, dict[str, Any]]]:
    """Replay recorded signals as a robot would see them: ``(t, {signal: value})`` in time order.

    Parameters
    ----------
    log : Log
        A log read from disk (:func:`robconf.read_log`) or built in memory
        (:meth:`robconf.Log.from_streams`); read through its validated reader.
    signals : iterable of str
        Signal paths (``stream/signal``, no index), e.g. ``OnlineObservations.signals``.
    """
    data = {}
    for sig in signals:
        t, v = log.reader.read_signal(sig)
        data[sig] = (np.asarray(t, dtype=np.float64), np.asarray(v, dtype=np.float64))
    times = np.unique(np.concatenate([t for t, _ in data.values()])) if data else np.empty(0)
    pos = {sig: np.searchsorted(t, times) for sig, (t, _) in data.items()}
    for i, t in enumerate(times):
        sample = {}
        for sig, (ts, vs) in data.items():
            j = pos[sig][i]
            if j < len(ts) and ts[j] == t:
                sample[sig] = vs[j]
        yield float(t), sample


def run_stream(spec: Any, in_lines: Iterable[str], out: TextIO, err: TextIO, *,
               paths: Mapping[str, Any] | None = None, max_delay: float | None = None,
               max_gap: float | None = MAX_GAP, **role_overrides: Any) -> dict[str, int]:
    """The loop of ``robconf score --stream``: JSON lines of samples in, JSON lines of steps out.

    Each input line is an object ``{"t": seconds, "stream/signal": value, ...}`` (a value is
    a number, a list for a vector signal, or ``null`` for a dropout; keys the spec does not
    read are ignored). Each update step the samples complete is written at once as one line
    (:meth:`StepResult.as_dict`) and flushed. A malformed line is reported on ``err`` as
    ``warning: line N: <why>; skipped`` and changes nothing. A line whose time jumps more
    than ``max_gap`` seconds past the latest sample is reported as ``warning: line N: ...;
    scoring restarts`` and starts a new recording (see :class:`OnlineScorer`). At the end
    of the input the last steps are emitted as offline (up to the earliest last sample).

    Returns
    -------
    dict
        ``lines``, ``skipped`` and ``steps`` counts.
    """
    scorer = OnlineScorer(spec, roles=True, loss=True, paths=paths, max_delay=max_delay, max_gap=max_gap,
                          **role_overrides)
    counts = {"lines": 0, "skipped": 0, "steps": 0, "restarts": 0}

    def write(results: Iterable[StepResult]) -> None:
        for res in results:  # each step is written and flushed as soon as it is computed
            out.write(json.dumps(res.as_dict(), allow_nan=False) + "\n")
            out.flush()
            counts["steps"] += 1

    for number, line in enumerate(in_lines, 1):
        if not line.strip():
            continue
        counts["lines"] += 1
        try:
            t, samples = _parse_line(line)
            gap = scorer.observer.gap(t)
            if gap is not None:
                counts["restarts"] += 1
                err.write(f"warning: line {number}: time jumps {gap:.6g} s past the latest sample "
                          f"(max_gap {max_gap:g} s); scoring restarts at t = {t:.6g} s\n")
                err.flush()
            write(scorer.iter_update(t, samples))
        except (ValueError, DataError) as exc:
            counts["skipped"] += 1
            err.write(f"warning: line {number}: {' '.join(str(exc).split())}; skipped\n")
            err.flush()
            continue
    write(scorer.finish())
    return counts


def _parse_line(line: str) -> tuple[float, dict[str, Any]]:
    try:
        obj = json.loads(line)
    except json.JSONDecodeError as exc:
        raise ValueError(f"not valid JSON ({exc.msg} at column {exc.colno})") from None
    except RecursionError:
        raise ValueError("JSON nested too deeply") from None
    if not isinstance(obj, dict):
        raise ValueError(f"expected a JSON object, got {type(obj).__name__}")
    if "t" not in obj:
        raise ValueError('no "t" (sample time in seconds)')
    t = obj.pop("t")
    try:
        finite = not isinstance(t, bool) and isinstance(t, (int, float)) and math.isfinite(float(t))
    except OverflowError:  # an integer of hundreds of digits
        finite = False
    if not finite:
        raise ValueError(f'"t" must be a finite number, got {str(t)[:40]}')
    return float(t), obj
