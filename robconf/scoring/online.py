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
from typing import TYPE_CHECKING, Any, TextIO

import numpy as np

from .. import role_change as _roles  # the kernels and parameters (robconf.role_change loads them lazily)
from .._json import jsonable
from ..exceptions import DataError, UsageError
from .flows import flow_plan
from .online_observations import MAX_GAP, ObservationStep, OnlineObservations

if TYPE_CHECKING:  # pragma: no cover
    from ..log import Log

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
        spec = spec.scoring_spec()  # with the health penalties (docs/method.md §4.1), if asked: as offline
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
