"""A live scoring session: LSL inlets in, :class:`robconf.scoring.online.OnlineScorer`, one LSL outlet out.

:class:`LiveSession` polls its inlets, feeds their samples (merged in time order, on the local
LSL clock) to the online scorer and publishes every update step at once as one sample of its
outlet (channels ``C``, ``omega``, ``leader``, then ``phi[<component>]`` per component),
timestamped t_k. A silent inlet does not stall the robot: once it has sent nothing for
``inlet_timeout`` seconds it is reported stale, and the scorer waits at most ``scorer_delay``
seconds for a late stream before it steps the grid on without it (its last value holds, the
latest-sample rule), driven by the LSL clock. Both default to the spec's ``health.stale_after``
(docs/method.md §4.1), the offline staleness of a signal. :meth:`LiveSession.recording` returns the
received samples with the offline score of them (``/confidence``, ``/roles``) and the live
steps (``/live``), and says whether the two agree.
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from .._docs import fill_doc
from .._logging import logger
from .._params import Interval, validate_params
from ..base import Group, Result
from ..exceptions import DataError
from ..scoring.online import OnlineScorer, StepResult
from ._lsl import lsl
from .inlets import Inlet, open_inlets

__all__ = ["LIVE_CONSTRAINTS", "LiveSession", "LiveResult", "outlet_channels"]

#: what the live session's timing parameters accept (None: the spec's ``health.stale_after``)
LIVE_CONSTRAINTS: dict[str, list[Any]] = {
    "scorer_delay": [Interval(float, 0, None, closed="neither"), None],
    "inlet_timeout": [Interval(float, 0, None, closed="neither"), None],
}


def outlet_channels(components: Sequence[str]) -> list[str]:
    """The channel labels of the live outlet."""
    return ["C", "omega", "leader", *(f"phi[{c}]" for c in components)]


@dataclass(eq=False)
class LiveResult(Result):
    """The steps a live session computed and published, written to ``/live``.

    ``latency`` is the time from the arrival of the sample that completed a step (the poll that
    read it) to the step's publication (s); ``published`` the local LSL clock at publication;
    ``matches`` says whether the offline score of the recorded
    samples gave the same steps (None when not checked).
    """

    group: ClassVar[str] = "live"
    time: np.ndarray
    C: np.ndarray
    phi: np.ndarray
    omega: np.ndarray
    leader: np.ndarray
    latency: np.ndarray
    published: np.ndarray
    components: list[str]
    inlets: dict[str, dict[str, Any]]
    matches: bool | None = None
    parameters: dict[str, Any] = field(default_factory=dict)

    def groups(self) -> dict[str, Group]:
        attrs = {"components": list(self.components), "inlets": _json(self.inlets),
                 "matches_offline": "unchecked" if self.matches is None else str(self.matches).lower()}
        return {"live": Group({"time": self.time, "C": self.C, "phi": self.phi, "omega": self.omega,
                               "leader": self.leader, "latency": self.latency,
                               "published": self.published}, attrs, {"time": "s", "latency": "s", "published": "s"})}

    def summary(self) -> dict[str, Any]:
        lat = self.latency[np.isfinite(self.latency)]
        return {"steps": int(len(self.time)), "matches_offline": self.matches,
                "latency_ms": {"p50": float(np.percentile(lat, 50) * 1e3) if len(lat) else None,
                               "p99": float(np.percentile(lat, 99) * 1e3) if len(lat) else None},
                "inlets": self.inlets}


def _json(obj: Any) -> str:
    import json

    from .._json import jsonable

    return json.dumps(jsonable(obj))


@fill_doc
class LiveSession:
    """Score LSL inlets online and publish every update step on one LSL outlet.

    Parameters
    ----------
    spec : TaskSpec
        The validated task spec.
    out : str
        Name of the outlet (its type is ``"Confidence"``, source id ``robconf:<name>:<task>``).
    %(scorer_delay)s
    %(inlet_timeout)s
    record : bool
        Keep the received samples (for :meth:`recording`).

    Raises
    ------
    ParameterError
        ``scorer_delay`` or ``inlet_timeout`` is not a positive finite number.

    Notes
    -----
    The outlet exists from construction on, so consumers can connect before the sources are
    found; :meth:`open` then resolves the inlets.
    """

    def __init__(self, spec: Any, out: str = "robconf", *, scorer_delay: float | None = None,
                 inlet_timeout: float | None = None, record: bool = True):
        # checked before the LSL outlet exists: a bad value opens nothing
        validate_params(LIVE_CONSTRAINTS, {"scorer_delay": scorer_delay, "inlet_timeout": inlet_timeout},
                        "LiveSession")
        pylsl = lsl()
        self.spec, self.record = spec, record
        self.inlets: list[Inlet] = []
        default = float(spec.health.stale_after)
        self.scorer_delay = default if scorer_delay is None else float(scorer_delay)
        self.inlet_timeout = default if inlet_timeout is None else float(inlet_timeout)
        self.scorer = OnlineScorer(spec, roles=True, max_delay=self.scorer_delay)
        self.components = list(spec.components)
        self.clock: Callable[[], float] = pylsl.local_clock
        info = pylsl.StreamInfo(out, "Confidence", 3 + len(self.components), 1.0 / float(spec.t_step),
                                pylsl.cf_double64, f"robconf:{out}:{spec.task}")
        chans = info.desc().append_child("channels")
        for label in outlet_channels(self.components):
            ch = chans.append_child("channel")
            ch.append_child_value("label", label)
            ch.append_child_value("unit", "1")
        info.desc().append_child("robconf").append_child_value("task", str(spec.task))
        self.outlet = pylsl.StreamOutlet(info)
        self.steps: list[StepResult] = []
        self.latency: list[float] = []
        self.published: list[float] = []  # local LSL clock at each step's push
        self.late = 0
        self.pulled = 0  # samples read by the last poll

    def open(self, inputs: Mapping[str, str], maps: Mapping[str, Sequence[str]] | None = None,
             timeout: float = 10.0) -> LiveSession:
        """Resolve and open the inlets (:func:`robconf.live.inlets.open_inlets`); returns the session."""
        self.inlets = open_inlets(self.spec, inputs, maps, timeout)
        return self

    # -- the loop
    def poll(self) -> list[StepResult]:
        """Read every inlet once, score what arrived, publish the steps it completes."""
        now = self.clock()
        batch: list[tuple[float, int, dict[str, Any], np.ndarray]] = []
        for i, inlet in enumerate(self.inlets):
            batch.extend((t, i, sample, row) for t, sample, row in inlet.pull(now))
            inlet.check_stale(now, self.inlet_timeout)
        batch.sort(key=lambda item: (item[0], item[1]))
        self.pulled = len(batch)
        done: list[StepResult] = []
        for t, i, sample, row in batch:
            try:
                results = self.scorer.update(t, sample)
            except DataError as exc:  # a sample older than a step taken without it
                self.late += 1
                if self.late == 1:
                    logger.warning("%s: %s; dropped (counted from now on)", self.inlets[i].where, exc.what)
                continue
            if self.record:
                self.inlets[i].times.append(t)
                self.inlets[i].rows.append(row)
            done.extend(self._publish(results, now))
        clock = self._data_clock(now) if any(inlet.stale for inlet in self.inlets) else None
        if clock is not None:
            done.extend(self._publish(self.scorer.update(clock, {}), now))
        return done

    def run(self, duration: float | None = None, stop: Callable[[], bool] | None = None,
            on_step: Callable[[StepResult, float], None] | None = None, idle: float = 0.0005) -> None:
        """Poll until ``duration`` seconds have passed or ``stop()`` is true, read what the inlets
        still hold, then :meth:`finish`.

        ``on_step(result, lag)`` is called for every published step (lag: local clock minus t_k).
        """
        def report(steps: list[StepResult]) -> None:
            if on_step is not None:
                for res in steps:
                    on_step(res, self.clock() - res.time)

        end = math.inf if duration is None else self.clock() + float(duration)
        while self.clock() < end and not (stop is not None and stop()):
            steps = self.poll()
            report(steps)
            if not steps:
                _time.sleep(idle)
        while True:  # the samples that arrived before the end
            report(self.poll())
            if not self.pulled:
                break
        report(self.finish())

    def finish(self) -> list[StepResult]:
        """Publish the last steps, up to the earliest last sample (as offline)."""
        return self._publish(self.scorer.finish(), self.clock())

    def _data_clock(self, now: float) -> float | None:
        """The newest sample time, advanced with the local clock since that sample arrived
        (None before any sample)."""
        return max((inlet.last_t + (now - inlet.last_arrival) for inlet in self.inlets
                    if inlet.last_t is not None and inlet.last_arrival is not None), default=None)

    def _publish(self, results: list[StepResult], arrival: float) -> list[StepResult]:
        for res in results:
            leader = math.nan if res.leader is None else float(res.leader)
            self.outlet.push_sample([res.C, res.omega, leader, *(res.phi[c] for c in self.components)], res.time)
            sent = self.clock()
            self.published.append(sent)
            self.latency.append(sent - arrival)
        self.steps.extend(results)
        return results

    # -- the recording
    def live_result(self) -> LiveResult:
        """The published steps as a :class:`LiveResult`."""
        s = self.steps
        inlets = {i.name: {"lsl": i.query, "source_id": i.source_id,
                           "samples": len(i.times), "jumps": len(i.jumps), "bad_stamps": i.bad_stamps,
                           "stale": [list(span) for span in i.stale_spans]} for i in self.inlets}
        return LiveResult(
            time=np.array([r.time for r in s], dtype=np.float64),
            C=np.array([r.C for r in s], dtype=np.float64),
            phi=np.array([[r.phi[c] for c in self.components] for r in s], dtype=np.float64).reshape(
                len(s), len(self.components)),
            omega=np.array([r.omega for r in s], dtype=np.float64),
            leader=np.array([-1 if r.leader is None else r.leader for r in s], dtype=np.int8),
            latency=np.array(self.latency, dtype=np.float64),
            published=np.array(self.published, dtype=np.float64),
            components=self.components, inlets=inlets,
            parameters={"task": self.spec.task, "scorer_delay": self.scorer_delay,
                        "inlet_timeout": self.inlet_timeout, "late_samples": self.late})

    def recording(self, meta: dict[str, Any] | None = None) -> tuple[Any, list[str]]:
        """The received samples as a log with the offline score, offline roles and the live steps.

        Returns
        -------
        log : Log
            In memory; ``log.save(path)`` writes it atomically.
        differences : list of str
            Where the live steps differ from the offline score of the same samples (empty
            when they agree: time and leader exactly, C and φ within :func:`live_tolerance`).

        Raises
        ------
        DataError
            No inlet delivered a sample (streams without samples are left out otherwise).
        """
        from ..log import Log
        from ..role_change import roles
        from ..scoring.confidence import score

        received = [i for i in self.inlets if i.times]
        if not received:
            raise DataError("no sample received from any inlet: nothing to record",
                            ", ".join(i.where for i in self.inlets))
        units = {f"{i.name}/{sig}": unit for i in received for sig, unit in i.units.items()}
        log = Log.from_streams({i.name: i.stream() for i in received}, units=units,
                               meta={"source": "robconf live", **(meta or {})}, name="<live>")
        live = self.live_result()
        results: list[Result] = []
        if len(received) == len(self.inlets):
            conf = score(log, self.spec)
            rol = roles(conf, self.spec)
            results = [conf, rol]
            differences = compare(live, conf.time, conf.C, conf.phi, rol.series.leader)
        else:
            differences = ["no sample from " + ", ".join(i.where for i in self.inlets if not i.times)
                           + ": nothing to score offline"]
        live.matches = not differences
        return log.with_results(*results, live), differences


def live_tolerance(n_steps: int, n_components: int) -> tuple[float, float]:
    """How far live φ and C may be from the offline score of the same samples: ``(phi, C)``.

    Both compute the same recursion but round differently: live adds one step at a time,
    offline advances long logs in blocks (:func:`robconf.scoring.confidence.advance_phi` sums a
    block's steps and applies the sum). Each rounded addition of values of magnitude at most 2
    errs by at most eps (2.2e-16), each way makes at most two per step, and the clip to [0, 1]
    never widens a difference, so after n steps φ differs by at most 4·n·eps; C, a product or
    weighted mean of the φ, by the sum over the components plus its own rounding. For an hour
    at 10 Hz that is 3e-11 — any real discrepancy (a sample lost or out of order, another
    observation) is many orders larger.
    """
    eps = float(np.finfo(np.float64).eps)
    phi = 4.0 * max(n_steps, 1) * eps
    return phi, max(n_components, 1) * phi + 4 * eps


def compare(live: LiveResult, time: np.ndarray, C: np.ndarray, phi: np.ndarray, leader: np.ndarray) -> list[str]:
    """Where the live steps differ from an offline score: time and leader exactly, C and φ
    beyond :func:`live_tolerance` (NaN equals NaN), and fewer live steps than offline.

    More live steps are no difference: the grid steps on while an inlet is silent (its last
    value holds), past the earliest last sample where offline stops.
    """
    out = []
    n = min(len(live.time), len(time))
    if len(live.time) < len(time):
        out.append(f"{len(live.time)} live steps, {len(time)} offline (the live run missed steps)")
    tol_phi, tol_C = live_tolerance(n, np.shape(phi)[1] if np.ndim(phi) == 2 else 1)
    for name, a, b, tol in (("time", live.time, time, 0.0), ("C", live.C, C, tol_C), ("phi", live.phi, phi, tol_phi),
                            ("leader", live.leader, leader, 0.0)):
        a, b = np.asarray(a[:n]), np.asarray(b[:n])
        if a.dtype.kind == "f":
            with np.errstate(invalid="ignore"):
                same = (np.abs(a - b) <= tol) | (np.isnan(a) & np.isnan(b))
        else:
            same = a == b
        bad = np.flatnonzero(~same.reshape(n, -1).all(axis=1))
        if len(bad):
            beyond = f" beyond {tol:.2g}" if tol else ""
            out.append(f"{name} differs{beyond} at {len(bad)} step(s), first k = {int(bad[0])}")
    if len(out) == 1 and len(live.time) < len(time):
        out[0] += f"; the first {n} steps agree"
    return out
