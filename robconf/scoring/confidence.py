"""The ``score`` step: the performance model, confidence and attribution (docs/method.md §4.2–4.4).

:class:`Score` (the step) and :func:`score` (the same as a function) read a log through its
validated reader and return a :class:`ConfidenceResult`, which writes ``/confidence``, prints
the summary, gives a DataFrame and draws the figure. Underneath, one implementation of each formula, written so the same
functions serve an offline run over a whole log (numpy arrays of every step) and an online
scorer fed one step at a time (Python floats, the state carried between calls), with the
same values bit for bit:

- :mod:`robconf.scoring.flows` — the arcs of each component compiled once and the flow formula
  (inflow, outflow and the enabling B at each step);
- :func:`advance_phi` — φ_k = clip(φ_{k−1} + B_k·(inflow_k − outflow_k), 0, 1) over many
  steps; :func:`phi_step` is the same step on floats;
- :func:`confidence_from_phi` / :func:`confidence_step` — C_k (docs/method.md §4.3), and
  :func:`loss_from_phi` / ``confidence_step(..., loss=True)`` — loss[k, A] (docs/method.md §4.4),
  both on the component-by-component formulas :func:`_confidence` and :func:`_loss`.

The clipped recursion is sequential, but each step is the clamp map
x ↦ min(max(x + d, 0), 1), and maps of the form x ↦ min(max(x + a, lo), hi) are closed under
composition (and composition is associative). :func:`advance_phi` cuts the steps into about
√n blocks, composes each block's maps in one vectorised sweep over all blocks at once
(√n numpy operations on arrays of √n blocks × components), chains the √n block maps to get
each block's entry state, and replays the plain recursion inside all blocks at once. That is
O(n) work in O(√n) numpy calls; inside a block the arithmetic is exactly the per-step one.
:func:`reference_phi` is the plain per-step loop, used by tests and the benchmark.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, cast

import numpy as np

from .._params import Interval
from .._util import true_runs
from ..base import Group, Result, Step
from .flows import arc_flows
from .spec import TaskSpec

if TYPE_CHECKING:  # pragma: no cover
    import os

    import pandas

    from ..log import Log
    from .observations import Observations

__all__ = [
    "ConfidenceResult",
    "phi_step",
    "advance_phi",
    "reference_phi",
    "ConfidenceWeights",
    "confidence_weights",
    "confidence_step",
    "confidence_from_phi",
    "loss_from_phi",
    "compute_confidence",
    "summarize",
    "Score",
    "score",
]

#: below this many steps the blocked scan is not worth its set-up
_PLAIN_BELOW = 512


def _clip01(x: Any) -> Any:
    if type(x) is float:
        return min(max(x, 0.0), 1.0)
    return np.minimum(np.maximum(x, 0.0), 1.0)


def phi_step(phi_prev: float, inflow: float, outflow: float, enabled: bool) -> float:
    """One step of the clipped recursion on floats (what :func:`advance_phi` does per step)."""
    return _clip01(phi_prev + (inflow - outflow) * enabled)


def advance_phi(phi_prev: Any, inflow: np.ndarray, outflow: np.ndarray, enabled: np.ndarray) -> np.ndarray:
    """φ after each of n steps: φ_k = clip(φ_{k−1} + B_k·(inflow_k − outflow_k), 0, 1).

    Parameters
    ----------
    phi_prev : array_like (n_components,)
        φ before the first of these steps (``initial`` at the start of a log; the last φ
        of the previous call online).
    inflow, outflow : ndarray (n, n_components)
    enabled : ndarray of bool (n, n_components)

    Returns
    -------
    ndarray (n, n_components)
        φ after each step; ``result[-1]`` is the state to carry.
    """
    d = np.subtract(np.asarray(inflow, dtype=np.float64), np.asarray(outflow, dtype=np.float64))
    if d.ndim == 1:
        d = d[:, None]
    d *= np.asarray(enabled, dtype=bool).reshape(d.shape)  # B = 0: no flow
    n, c = d.shape
    x = np.broadcast_to(np.asarray(phi_prev, dtype=np.float64), (c,)).copy()
    out = np.empty((n, c))
    if n < _PLAIN_BELOW:
        for k in range(n):
            x = _clip01(x + d[k])
            out[k] = x
        return out
    b = int(math.sqrt(n))
    nb = n // b
    m = nb * b  # the blocked part; the < b steps after it run plainly
    # views (block, position in block, component): no copy of the step arrays
    D = d[:m].reshape(nb, b, c)
    Y = out[:m].reshape(nb, b, c)
    # 1. each block's composed map x -> clip(x + a, lo, hi), all blocks in one sweep
    a = np.zeros((nb, c))
    lo = np.full((nb, c), -np.inf)
    hi = np.full((nb, c), np.inf)
    for j in range(b):  # in place: no temporaries per sweep step
        dj = D[:, j]
        a += dj
        lo += dj
        np.maximum(lo, 0.0, out=lo)
        np.minimum(lo, 1.0, out=lo)
        hi += dj
        np.maximum(hi, 0.0, out=hi)
        np.minimum(hi, 1.0, out=hi)
    # 2. chain the block maps: the state entering each block
    entry = np.empty((nb, c))
    for i in range(nb):
        entry[i] = x
        x = np.minimum(np.maximum(x + a[i], lo[i]), hi[i])
    # 3. the plain recursion inside every block at once
    y = entry
    for j in range(b):
        y += D[:, j]
        np.maximum(y, 0.0, out=y)
        np.minimum(y, 1.0, out=y)
        Y[:, j] = y
    x = Y[-1, -1].copy()
    for k in range(m, n):
        x = _clip01(x + d[k])
        out[k] = x
    return out


def reference_phi(phi_prev: Any, inflow: np.ndarray, outflow: np.ndarray, enabled: np.ndarray) -> np.ndarray:
    """The plain per-step loop of docs/method.md §4.2 (scalar Python arithmetic), for tests and bench."""
    inflow = np.asarray(inflow, dtype=np.float64)
    outflow = np.asarray(outflow, dtype=np.float64)
    enabled = np.asarray(enabled, dtype=bool)
    n, c = inflow.shape
    out = np.empty((n, c))
    for j in range(c):
        phi = float(np.asarray(phi_prev, dtype=np.float64).reshape(-1)[j] if np.ndim(phi_prev) else phi_prev)
        for k in range(n):
            b = 1.0 if enabled[k, j] else 0.0
            phi = min(max(phi + b * (float(inflow[k, j]) - float(outflow[k, j])), 0.0), 1.0)
            out[k, j] = phi
    return out


@dataclass(frozen=True)
class ConfidenceWeights:
    """What docs/method.md §4.3 needs of the components, prepared once.

    Attributes
    ----------
    critical : tuple of int
        Indices of the critical components.
    non_critical : tuple of int
        Indices of the others.
    w_hat : tuple of float
        γ̂ of the non-critical components (γ normalised to sum 1), in ``non_critical`` order.
    c_min : float
    """

    critical: tuple[int, ...]
    non_critical: tuple[int, ...]
    w_hat: tuple[float, ...]
    c_min: float


def confidence_weights(critical: np.ndarray, weights: np.ndarray, c_min: float) -> ConfidenceWeights:
    critical = np.asarray(critical, dtype=bool)
    weights = np.asarray(weights, dtype=np.float64)
    non = np.flatnonzero(~critical)
    w = weights[non]
    w_hat = tuple(float(v) for v in (w / w.sum())) if len(non) else ()
    return ConfidenceWeights(tuple(int(j) for j in np.flatnonzero(critical)), tuple(int(j) for j in non), w_hat, c_min)


# The formulas below take φ component by component (``cols[j]``: one float online, one
# array of steps offline) and sum and multiply in a fixed order, so one online step and the
# offline run give the same C and loss bit for bit (a matrix product or a reduction would
# round differently for different numbers of rows).
def _bracket(cols: Any, cw: ConfidenceWeights) -> Any:
    """C_min + (1 − C_min) · Σ_non-critical γ̂ φ (1.0 without non-critical components)."""
    if not cw.non_critical:
        return 1.0
    total = 0.0
    for wj, j in zip(cw.w_hat, cw.non_critical):
        total = total + wj * cols[j]
    return cw.c_min + (1.0 - cw.c_min) * total


def _confidence(cols: Any, cw: ConfidenceWeights) -> tuple[Any, Any, list]:
    """C, the bracket and the prefix products of the critical φ (prefix[0] = 1)."""
    prefix = [1.0]
    for j in cw.critical:
        prefix.append(prefix[-1] * cols[j])
    bracket = _bracket(cols, cw)
    return prefix[-1] * bracket, bracket, prefix


def _loss(cols: Any, cw: ConfidenceWeights, C: Any, bracket: Any, prefix: list, out: Any) -> Any:
    """loss of every component into ``out[j]`` (see :func:`loss_from_phi`)."""
    # products of the critical φ without each one: prefix × suffix products (no division by φ = 0)
    suffix = 1.0
    for i in range(len(cw.critical) - 1, -1, -1):
        j = cw.critical[i]
        out[j] = prefix[i] * suffix * bracket - C
        suffix = suffix * cols[j]
    prod = prefix[-1]
    scale = 1.0 - cw.c_min
    for wj, j in zip(cw.w_hat, cw.non_critical):
        # bracket with γ̂_j·φ_j replaced by γ̂_j
        out[j] = ((1.0 - cols[j]) * (scale * wj) + bracket) * prod - C
    return out


def confidence_step(phi: list[float], cw: ConfidenceWeights, loss: bool = False) -> tuple[float, list[float] | None]:
    """C (and the loss of every component) at one step from a list of float φ."""
    C, bracket, prefix = _confidence(phi, cw)
    if not loss:
        return C, None
    return C, _loss(phi, cw, C, bracket, prefix, [0.0] * len(phi))


def confidence_from_phi(phi: np.ndarray, critical: np.ndarray, weights: np.ndarray, c_min: float) -> np.ndarray:
    """C_k = Π_critical φ · (C_min + (1 − C_min) · Σ_non-critical γ̂ φ)  (docs/method.md §4.3).

    Parameters
    ----------
    phi : ndarray (n, n_components)
    critical : ndarray of bool (n_components,)
    weights : ndarray (n_components,)
        γ (used for the non-critical components; normalised to γ̂ here).
    c_min : float
    """
    phi = np.atleast_2d(np.asarray(phi, dtype=np.float64))
    cw = confidence_weights(critical, weights, c_min)
    C, _, _ = _confidence(np.ascontiguousarray(phi.T), cw)
    return np.broadcast_to(C, (len(phi),)).astype(np.float64)


def loss_from_phi(phi: np.ndarray, critical: np.ndarray, weights: np.ndarray, c_min: float,
                  C: np.ndarray | None = None) -> np.ndarray:
    """loss[k, A] = C_k with φ_A,k replaced by 1, minus C_k  (docs/method.md §4.4).

    Evaluated directly rather than by re-running :func:`confidence_from_phi` per component:
    for a critical A the product without φ_A times the bracket; for a non-critical A the
    product times the bracket with γ̂_A·φ_A replaced by γ̂_A.
    """
    phi = np.atleast_2d(np.asarray(phi, dtype=np.float64))
    n, c = phi.shape
    cw = confidence_weights(critical, weights, c_min)
    cols = np.ascontiguousarray(phi.T)  # (c, n): each component's φ contiguous
    C_own, bracket, prefix = _confidence(cols, cw)
    if C is None:
        C = C_own
    out = np.empty((c, n))
    _loss(cols, cw, C, bracket, prefix, out)
    return out.T


def _spec_vectors(spec: TaskSpec) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    comps = list(spec.components.values())
    return (
        np.array([c.initial for c in comps], dtype=np.float64),
        np.array([c.critical for c in comps], dtype=bool),
        np.array([c.weight for c in comps], dtype=np.float64),
    )


# --------------------------------------------------------------------------- the step
@dataclass(eq=False)
class ConfidenceResult(Result):
    """What ``score`` computes: φ, C and loss on the update grid, written to ``/confidence``.

    Attributes
    ----------
    spec : TaskSpec
        The spec scored with (its text is recorded as provenance).
    time : ndarray (K,)
        The update grid, s.
    C : ndarray (K,)
    phi, loss : ndarray (K, n_components)
    components : list of str
    critical : ndarray of bool (n_components,)
    weights : ndarray (n_components,)
    quality : dict of str to ndarray
        The ``quality`` table: dropouts and stale time (``stale_s``) per arc.
    health : dict of str to ndarray
        The ``health`` table: ``signal``, ``start``, ``end`` of every stale span.
    observations : Observations
        What the robot observed (``/confidence/observations``).
    enabled : ndarray of bool (K, n_components)
        B of every component.
    thresholds : list of float
        The summary reports the time with C below each (default 0.3, 0.5 and ``roles.c_thresh``).
    drop_below : float
        A marked drop is a run of steps with C below this (default ``roles.c_thresh``).
    log : Log or None
        The log scored (``roles`` reads its path signal for the path figure).
    """

    group: ClassVar[str] = "confidence"
    spec: TaskSpec
    time: np.ndarray
    C: np.ndarray
    phi: np.ndarray
    loss: np.ndarray
    components: list[str]
    critical: np.ndarray
    weights: np.ndarray
    quality: dict[str, np.ndarray]
    health: dict[str, np.ndarray]
    observations: Observations
    enabled: np.ndarray
    thresholds: list[float] | None = None
    drop_below: float | None = None
    log: Log | None = field(default=None, repr=False)
    parameters: dict[str, Any] = field(init=False)
    task_spec: str | None = field(init=False)

    def __post_init__(self) -> None:
        spec = self.spec
        c_thresh = spec.roles.c_thresh
        self.thresholds = [0.3, 0.5, c_thresh] if self.thresholds is None else [float(v) for v in self.thresholds]
        self.drop_below = c_thresh if self.drop_below is None else float(self.drop_below)
        self.parameters = {"task": spec.task, "spec": spec.source, "t_step": spec.t_step, "tau": spec.tau,
                           "c_min": spec.confidence.c_min, "drop_below": self.drop_below}
        self.task_spec = spec.text

    @property
    def name(self) -> str:
        """The name of the log scored (``"<memory>"`` for one built in memory)."""
        return self.log.name if self.log is not None else "<memory>"

    def __repr__(self) -> str:
        mean = f", mean C {float(np.mean(self.C)):.3f}" if len(self.C) else ""
        return (f"<ConfidenceResult {self.name!r}, task {self.spec.task!r}: {len(self.time)} steps of "
                f"{self.spec.t_step:g} s, components {', '.join(self.components)}{mean}>")

    def groups(self) -> dict[str, Group]:
        """``/confidence`` (time, C, phi, critical, loss, enabled, quality and health tables) and
        ``/confidence/observations``."""
        from ..logdata import Table

        spec, obs = self.spec, self.observations
        main = Group(
            {"time": self.time, "C": self.C, "phi": self.phi, "critical": self.critical, "loss": self.loss,
             "enabled": self.enabled, "quality": Table(self.quality), "health": Table(self.health)},
            attrs={"components": list(self.components), "task": spec.task, "t_step": spec.t_step, "tau": spec.tau,
                   "c_min": spec.confidence.c_min, "weights": [float(w) for w in self.weights],
                   "spec_source": spec.source or ""},
            units={"time": "s"},
        )
        observed = Group({"time": obs.time, **obs.values},
                         attrs={"signals": [obs.signals[n] for n in obs.values], "observations": list(obs.values)},
                         units={"time": "s"})
        return {"confidence": main, "confidence/observations": observed}  # the parent first

    @classmethod
    def from_log(cls, log: Log | str | os.PathLike) -> ConfidenceResult:
        """Rebuild the result from the ``/confidence`` and ``/confidence/observations`` groups of a log.

        Parameters
        ----------
        log : Log or path-like
            A log written by ``robconf score`` (or ``Score``). A :class:`~robconf.Log` stays
            open and is kept as :attr:`log`; a path is read and closed (``log`` is then None).

        Returns
        -------
        ConfidenceResult
            With the spec the log was scored with (its recorded text), the stored arrays and
            tables, and the recorded ``drop_below``; :meth:`summary` and :meth:`plot` work as on
            the computed result.

        Raises
        ------
        DataError
            The log has no ``/confidence`` group, or no task spec recorded on it.
        """
        import json
        from dataclasses import replace

        from ..exceptions import DataError
        from ..log import Log, read_log
        from .observations import Observations
        from .spec import read_spec

        if not isinstance(log, Log):
            with read_log(log) as opened:  # opened here, so closed here; the result holds arrays only
                return replace(cls.from_log(opened), log=None)
        where = f"{log.name}:/confidence"
        if not log.has("/confidence"):
            raise DataError("log has no /confidence group", where, f"run robconf score {log.name} -o scored.h5 first")
        group = log.group("/confidence")
        d, attrs = group.datasets, group.attrs
        if not attrs.get("task_spec"):
            raise DataError("/confidence records no task spec", where, "re-run robconf score")
        given = json.loads(str(attrs.get("parameters") or "{}"))
        spec = read_spec(str(attrs["task_spec"]), source=given.get("spec") or None)
        observed = log.group("/confidence/observations")
        names = [str(n) for n in np.atleast_1d(observed.attrs.get("observations", []))]
        signals = [str(n) for n in np.atleast_1d(observed.attrs.get("signals", []))]
        obs = Observations(time=np.asarray(observed.datasets["time"], dtype=np.float64),
                           values={n: np.asarray(observed.datasets[n], dtype=np.float64) for n in names},
                           signals=dict(zip(names, signals)))
        health = log.table("/confidence/health")
        return cls(spec=spec, time=np.asarray(d["time"], dtype=np.float64), C=np.asarray(d["C"], dtype=np.float64),
                   phi=np.asarray(d["phi"], dtype=np.float64), loss=np.asarray(d["loss"], dtype=np.float64),
                   components=[str(c) for c in np.atleast_1d(attrs["components"])],
                   critical=np.asarray(d["critical"]).astype(bool),
                   weights=np.asarray(json.loads(w) if isinstance(w := attrs["weights"], str) else w,
                                      dtype=np.float64),
                   quality=log.table("/confidence/quality"),
                   health={k: np.asarray(v) for k, v in health.items()},
                   observations=obs, enabled=np.asarray(d["enabled"]).astype(bool),
                   drop_below=given.get("drop_below"), log=log)

    def summary(self) -> dict[str, Any]:
        """What ``robconf score`` prints: the spec, :func:`summarize`, the dropouts per arc and the
        stale spans (``health``: ``[signal, start, end]`` rows)."""
        assert self.thresholds is not None and self.drop_below is not None  # set in __post_init__
        q, h = self.quality, self.health
        return {"task": self.spec.task, "spec": self.spec.source,
                **summarize(self, self.spec.t_step, self.thresholds, self.drop_below),
                "quality": {f"{c}.{a}": int(d) for c, a, d in zip(q["component"], q["arc"], q["dropouts"])},
                "health": [[str(a), float(b), float(e)] for a, b, e in zip(h["signal"], h["start"], h["end"])]}

    def to_frame(self) -> pandas.DataFrame:
        """Indexed by time: ``C``, one φ column per component (named by it), ``loss[<component>]``."""
        import pandas as pd

        columns: dict[str, np.ndarray] = {"C": self.C}
        columns.update({name: self.phi[:, j] for j, name in enumerate(self.components)})
        columns.update({f"loss[{name}]": self.loss[:, j] for j, name in enumerate(self.components)})
        return pd.DataFrame(columns, index=pd.Index(self.time, name="time"))

    def plot(self, **kwargs: Any) -> tuple[Any, Any]:
        """The confidence figure (thesis Fig 4.14/4.15): :func:`robconf.plotting.confidence.plot_confidence`."""
        from ..plotting.confidence import plot_confidence

        kwargs.setdefault("title", f"{Path(self.name).name}: {self.spec.task}")
        kwargs.setdefault("drop_below", self.drop_below)
        return plot_confidence(self, self.spec, **kwargs)


def compute_confidence(spec: TaskSpec, log: Log, *, thresholds: list[float] | None = None,
                       drop_below: float | None = None, max_steps: int | None = None,
                       observations: Observations | None = None) -> ConfidenceResult:
    """Score a log with a task spec (docs/method.md §4): observations, flows, φ, C and loss.

    Parameters
    ----------
    spec : TaskSpec
    log : Log
        Read through its validated, hashing reader (:attr:`robconf.Log.reader`).
    thresholds, drop_below : optional
        For the summary (see :class:`ConfidenceResult`).
    max_steps : int, optional
        Refuse an update grid of more steps; None: :data:`robconf.scoring.observations.MAX_GRID_STEPS`.
    observations : Observations, optional
        The observations of this log of ``spec.scoring_spec()``, computed before (``tune``
        re-uses them for every candidate that changes neither the observations, ``t_step`` nor
        ``health``).

    Returns
    -------
    ConfidenceResult
    """
    from .observations import MAX_GRID_STEPS, compute_observations

    given, spec = spec, spec.scoring_spec()  # with the health penalties (docs/method.md §4.1), if asked
    obs = observations or compute_observations(spec, log, max_steps=max_steps or MAX_GRID_STEPS)
    initial, critical, weights = _spec_vectors(spec)
    K = len(obs.time)
    flows = arc_flows(spec, obs.values)
    phi = np.empty((K, len(initial)))
    if K:
        phi[0] = initial
        phi[1:] = advance_phi(initial, flows.inflow[1:], flows.outflow[1:], flows.enabled[1:])
    c_min = spec.confidence.c_min
    C = confidence_from_phi(phi, critical, weights, c_min)
    loss = loss_from_phi(phi, critical, weights, c_min, C)
    stale_steps = {addr: _within(obs.time[1:], spans) for addr, spans in obs.stale.items()}
    rows: dict[str, list] = {k: [] for k in ("component", "arc", "observation", "signal", "steps", "dropouts",
                                             "fraction", "stale_s")}
    for cname, comp in spec.components.items():
        for kind, i, arc in comp.arcs():
            miss = flows.dropouts[f"{cname}.{kind}[{i}]"][1:]
            rows["component"].append(cname)
            rows["arc"].append(f"{kind}[{i}]")
            rows["observation"].append(arc.observe)
            rows["signal"].append(spec.observations[arc.observe].signal)
            rows["steps"].append(max(K - 1, 0))
            rows["dropouts"].append(int(miss.sum()))
            rows["fraction"].append(float(miss.mean()) if len(miss) else 0.0)
            signal = spec.observations[arc.observe].signal
            rows["stale_s"].append(int(stale_steps[signal].sum()) * spec.t_step if signal in stale_steps else 0.0)
    dtypes = {"steps": np.int64, "dropouts": np.int64, "fraction": np.float64, "stale_s": np.float64}
    quality = {k: np.array(v, dtype=dtypes.get(k, object)) for k, v in rows.items()}
    health = _health_table(obs.stale)
    _warn_stale(obs.stale, spec.health.stale_after, log.name)
    return ConfidenceResult(spec=given, time=obs.time, C=C, phi=phi, loss=loss, components=list(spec.components),
                            critical=critical, weights=weights, quality=quality, health=health, observations=obs,
                            enabled=flows.enabled, thresholds=thresholds, drop_below=drop_below, log=log)


def _within(times: np.ndarray, spans: np.ndarray) -> np.ndarray:
    """Whether each time lies in one of the (start, end) spans (sorted, disjoint)."""
    i = np.searchsorted(spans[:, 0], times, side="right") - 1
    return (i >= 0) & (times <= spans[np.maximum(i, 0), 1]) if len(spans) else np.zeros(len(times), dtype=bool)


def _health_table(stale: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The ``health`` table: one row per stale span, signal by signal in the spec's order."""
    return {
        "signal": np.array([addr for addr, spans in stale.items() for _ in spans], dtype=object),
        "start": np.array([s for spans in stale.values() for s in spans[:, 0]], dtype=np.float64),
        "end": np.array([e for spans in stale.values() for e in spans[:, 1]], dtype=np.float64),
    }


def _warn_stale(stale: dict[str, np.ndarray], stale_after: float, name: str, shown: int = 5) -> None:
    """One warning per stale signal, naming its spans (the first few of many)."""
    from .._logging import logger

    for addr, spans in stale.items():
        if len(spans):
            text = ", ".join(f"{a:.2f}-{b:.2f} s" for a, b in spans[:shown])
            more = f" and {len(spans) - shown} more" if len(spans) > shown else ""
            logger.warning("%s: signal %s did not change for more than %g s over %s%s (a frozen or stuck sensor?)",
                           name, addr, stale_after, text, more)


def summarize(result: ConfidenceResult, t_step: float, thresholds: list[float], drop_below: float) -> dict[str, Any]:
    """The numbers ``robconf score`` prints.

    Parameters
    ----------
    thresholds : list of float
        Report the time spent with C below each.
    drop_below : float
        A *marked drop* is a maximal run of steps with C < ``drop_below``; for each, the
        component with the largest loss at the drop's minimum is reported.
    """
    C = result.C
    K = len(C)
    if K == 0:
        return {"steps": 0, "duration_s": 0.0, "mean_C": None, "min_C": None, "below": {}, "drops": []}
    i_min = int(np.argmin(C))
    summary: dict[str, Any] = {
        "steps": K,
        "t_step": t_step,
        "duration_s": float(result.time[-1] - result.time[0]),
        "mean_C": float(np.mean(C)),
        "min_C": float(C[i_min]),
        "t_min_C": float(result.time[i_min]),
        "final_C": float(C[-1]),
        "below": {},
        "components": {},
        "drops": [],
        "drop_below": drop_below,
    }
    for thr in sorted(set(float(t) for t in thresholds)):
        n = int(np.sum(C < thr))
        summary["below"][f"{thr:g}"] = {"seconds": n * t_step, "fraction": n / K}
    for j, name in enumerate(result.components):
        summary["components"][name] = {
            "critical": bool(result.critical[j]),
            "mean_phi": float(np.mean(result.phi[:, j])),
            "min_phi": float(np.min(result.phi[:, j])),
            "mean_loss": float(np.mean(result.loss[:, j])),
        }
    for start, stop in zip(*true_runs(C < drop_below)):
        k = int(start) + int(np.argmin(C[start:stop]))
        names = responsible_at(result, k)
        j = list(result.components).index(names[0])
        summary["drops"].append({
            "start": float(result.time[start]),
            "end": float(result.time[stop - 1]),
            "duration_s": int(stop - start) * t_step,
            "min_C": float(C[k]),
            "t_min": float(result.time[k]),
            "component": " + ".join(names),
            "components": names,
            "loss": float(result.loss[k, j]),
        })
    return summary


def responsible_at(result: ConfidenceResult, k: int) -> list[str]:
    """The components most responsible for the confidence at step ``k`` (docs/method.md §4.4).

    The one with the largest loss, or every one sharing it. When no loss is positive while
    several critical components fail together (each alone would leave C at its floor, so
    every loss is 0), every component at its floor (φ = 0) is named, critical first.
    """
    loss = np.where(np.isnan(result.loss[k]), -np.inf, result.loss[k])
    names = list(result.components)
    top = float(np.max(loss))
    if top > 0:
        return [names[j] for j in np.flatnonzero(loss >= top - 1e-12 * max(1.0, top))]
    floor = [j for j in np.flatnonzero(result.phi[k] <= 1e-12)]
    floor.sort(key=lambda j: not result.critical[j])
    return [names[j] for j in floor] or [names[int(np.argmax(loss))]]


@dataclass(frozen=True)
class _NonEmptyListOf:
    """Constraint (:mod:`robconf._params`): a non-empty list or tuple whose every item satisfies ``each``."""

    each: Interval

    def is_satisfied_by(self, value: Any) -> bool:
        return (isinstance(value, (list, tuple, np.ndarray)) and len(value) > 0
                and all(self.each.is_satisfied_by(v) for v in value))

    def __str__(self) -> str:
        return f"a non-empty list, each item {self.each}"


_UNIT_FRACTION = Interval(numbers.Real, 0, 1, closed="right")


class Score(Step):
    """Score the robot's confidence in its human co-worker from a task spec (docs/method.md §4).

    Parameters
    ----------
    task : path-like or TaskSpec, optional
        The task spec. None: the log's own (``/meta`` attr ``task_spec``), else the bundled
        ``configs/<scenario>.yaml`` named by its ``/meta`` attr ``scenario``.
    thresholds : list of float in (0, 1], optional
        The summary reports the time with C below each. None: 0.3, 0.5 and ``roles.c_thresh``.
    drop_below : float in (0, 1], optional
        A marked drop is a run of steps with C below this. None: ``roles.c_thresh``.
    max_steps : int >= 1, optional
        Refuse (exit 3) an update grid of more steps, before any work. None: 10**7
        (:data:`robconf.scoring.observations.MAX_GRID_STEPS`).

    Examples
    --------
    >>> conf = robconf.Score(task="configs/role-change.yaml").compute("run.h5")   # doctest: +SKIP
    """

    name = "score"
    group = "confidence"
    _parameter_constraints: ClassVar[dict[str, list[Any]]] = {
        "task": [None, "path", TaskSpec],
        "thresholds": [None, _NonEmptyListOf(_UNIT_FRACTION)],
        "drop_below": [None, _UNIT_FRACTION],
        "max_steps": [None, Interval(int, 1, None)],
    }

    def __init__(self, task: str | os.PathLike | TaskSpec | None = None, thresholds: list[float] | None = None,
                 drop_below: float | None = None, max_steps: int | None = None):
        self.task = task
        self.thresholds = thresholds
        self.drop_below = drop_below
        self.max_steps = max_steps

    def _compute(self, log: Log) -> ConfidenceResult:
        from ..exceptions import DataError
        from .spec import spec_for_log

        spec = self.task if isinstance(self.task, TaskSpec) else spec_for_log(log.meta, self.task, log.name)
        result = compute_confidence(spec, log, thresholds=self.thresholds, drop_below=self.drop_below,
                                    max_steps=self.max_steps)
        if len(result.time) == 0:
            raise DataError("no update step: the streams overlap for less than one t_step", log.name)
        return result


def score(log: Log | str | os.PathLike, spec: TaskSpec | str | os.PathLike | None = None, *,
          thresholds: list[float] | None = None, drop_below: float | None = None,
          verbose: Any = None) -> ConfidenceResult:
    """Score a log: ``Score(task=spec, thresholds=..., drop_below=...).compute(log)``.

    Parameters
    ----------
    log : Log or path-like
    spec : TaskSpec or path-like, optional
        See :class:`Score` (``task``).
    thresholds, drop_below : optional
        See :class:`Score`.
    verbose : bool or str or int, optional
        Log level for the call.

    Returns
    -------
    ConfidenceResult
        The same numbers as ``robconf score``.

    Examples
    --------
    >>> conf = robconf.score(robconf.read_log("run.h5"))     # doctest: +SKIP
    >>> conf.to_frame().head()                                 # doctest: +SKIP
    """
    step = Score(task=spec, thresholds=thresholds, drop_below=drop_below)
    return cast(ConfidenceResult, step.compute(log, verbose=verbose))
