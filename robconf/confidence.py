"""The performance model, confidence and attribution (SPEC §4.2–4.4).

One implementation of each formula, written so the same functions serve an offline run
over a whole log (numpy arrays of every step) and an online scorer fed one step at a time
(Python floats, the state carried between calls), with the same values bit for bit:

- :func:`flow_plan` compiles a spec's arcs once (observation, shape with its parameters
  bound, condition compiled to a closure); :func:`_component_flows` is the flow formula on
  that plan, called by :func:`arc_flows` (arrays: inflow, outflow and the enabling B of
  every component at each step) and :meth:`FlowPlan.step` (floats: one step). Dropouts: an
  arc whose observation is NaN carries no flow;
- :func:`advance_phi` — φ_k = clip(φ_{k−1} + B_k·(inflow_k − outflow_k), 0, 1) over many
  steps; :func:`phi_step` is the same step on floats;
- :func:`confidence_from_phi` / :func:`confidence_step` — C_k (SPEC §4.3), and
  :func:`loss_from_phi` / ``confidence_step(..., loss=True)`` — loss[k, A] (SPEC §4.4),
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
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import numpy as np

from .shapes import bind_shape
from .spec import TaskSpec

__all__ = [
    "Flows",
    "ConfidenceResult",
    "ArcPlan",
    "ComponentPlan",
    "FlowPlan",
    "flow_plan",
    "arc_flows",
    "phi_step",
    "advance_phi",
    "reference_phi",
    "ConfidenceWeights",
    "confidence_weights",
    "confidence_step",
    "confidence_from_phi",
    "loss_from_phi",
    "score",
    "summarize",
    "score_to_file",
]

#: below this many steps the blocked scan is not worth its set-up
_PLAIN_BELOW = 512


@dataclass
class Flows:
    """Per-step flows of every component (columns in the spec's component order).

    Attributes
    ----------
    inflow, outflow : ndarray (n, n_components)
        Σ G·R and Σ G·P at each step (dropped arcs contribute 0).
    enabled : ndarray of bool (n, n_components)
        B_A,k.
    dropouts : dict of str to ndarray of bool (n,)
        Per arc (``component.penalties[i]``) whether its observation was NaN at that step.
    """

    inflow: np.ndarray
    outflow: np.ndarray
    enabled: np.ndarray
    dropouts: dict[str, np.ndarray] = field(default_factory=dict)


@dataclass(frozen=True)
class ArcPlan:
    """One arc, compiled: what :func:`arc_flows` needs of it, without the spec.

    Attributes
    ----------
    key : str
        ``component.penalties[i]`` / ``component.rewards[i]`` (the dropout key).
    reward : bool
        Whether the arc is an inflow (reward) or an outflow (penalty).
    observe : str
        The observation it reads.
    amount : callable
        The shape with its maximum and parameters bound (:func:`robconf.shapes.bind_shape`).
    when : callable or None
        The compiled ``when`` condition (:attr:`robconf.conditions.Condition.compiled`).
    """

    key: str
    reward: bool
    observe: str
    amount: Callable[[Any], Any]
    when: Callable[[Mapping[str, Any]], Any] | None


@dataclass(frozen=True)
class ComponentPlan:
    """One component, compiled: its ``enabled_when`` and its arcs (penalties, then rewards)."""

    name: str
    enabled: Callable[[Mapping[str, Any]], Any] | None
    arcs: tuple[ArcPlan, ...]


@dataclass(frozen=True)
class FlowPlan:
    """The arcs of a task spec compiled once: observation, bound shape, compiled condition.

    The one implementation of the flow formula (:func:`_component_flows`) runs on this plan
    with numpy arrays (a whole log, :func:`arc_flows`) or with Python floats (one online
    step, :meth:`step`); the two give the same values bit for bit.
    """

    components: tuple[ComponentPlan, ...]

    @property
    def arc_keys(self) -> list[str]:
        return [arc.key for comp in self.components for arc in comp.arcs]

    def step(self, values: Mapping[str, float]) -> tuple[list[float], list[float], list[bool], list[str]]:
        """Inflow, outflow and B of every component at one step, from float observations.

        Returns
        -------
        inflow, outflow : list of float
        enabled : list of bool
        dropped : list of str
            The keys of the arcs whose observation was NaN.
        """
        ins, outs, ens, dropped = [], [], [], []
        for comp in self.components:
            inflow, outflow, enabled = _component_flows(comp, values, dropped)
            ins.append(inflow)
            outs.append(outflow)
            ens.append(bool(enabled))
        return ins, outs, ens, [key for key, miss in dropped if miss]


def flow_plan(spec: TaskSpec) -> FlowPlan:
    """Compile the arcs of a spec (see :class:`FlowPlan`)."""
    comps = []
    for cname, comp in spec.components.items():
        arcs = []
        for kind, i, arc in comp.arcs():
            cond = arc.condition
            arcs.append(ArcPlan(f"{cname}.{kind}[{i}]", kind == "rewards", arc.observe,
                                bind_shape(arc.shape, spec.arc_max(arc), arc.params()),
                                None if cond is None else cond.compiled))
        enabled = comp.enabled
        comps.append(ComponentPlan(cname, None if enabled is None else enabled.compiled, tuple(arcs)))
    return FlowPlan(tuple(comps))


def _zero_where(mask: Any, amount: Any) -> Any:
    if type(amount) is float:
        return 0.0 if mask else amount
    return np.where(mask, 0.0, amount)


def _component_flows(comp: ComponentPlan, values: Mapping[str, Any], dropped: list) -> tuple[Any, Any, Any]:
    """Σ G·R, Σ G·P and B of one component (values: floats, or float64 arrays).

    Appends ``(arc key, missing)`` for each arc to ``dropped``. A dropout (NaN amount) and
    an arc whose ``when`` is false carry no flow.
    """
    inflow = outflow = 0.0
    for arc in comp.arcs:
        amount = arc.amount(values[arc.observe])
        missing = amount != amount
        amount = _zero_where(missing, amount)
        if arc.when is not None:
            amount = _zero_where(arc.when(values) ^ True, amount)
        dropped.append((arc.key, missing))
        if arc.reward:
            inflow = inflow + amount
        else:
            outflow = outflow + amount
    enabled = True if comp.enabled is None else comp.enabled(values)
    return inflow, outflow, enabled


def arc_flows(spec: TaskSpec | FlowPlan, values: Mapping[str, np.ndarray]) -> Flows:
    """Inflow, outflow and enabling of each component from observation values.

    Parameters
    ----------
    spec : TaskSpec or FlowPlan
        The spec, or its plan compiled with :func:`flow_plan`.
    values : mapping of str to ndarray (n,)
        Every observation the spec names, at the steps to score (any n).
    """
    plan = spec if isinstance(spec, FlowPlan) else flow_plan(spec)
    values = {k: np.asarray(v, dtype=np.float64) for k, v in values.items()}
    n = len(next(iter(values.values()))) if values else 0
    ins, outs, ens = [], [], []
    dropped: list = []
    with np.errstate(invalid="ignore"):
        for comp in plan.components:
            inflow, outflow, enabled = _component_flows(comp, values, dropped)
            ins.append(np.broadcast_to(inflow, (n,)))
            outs.append(np.broadcast_to(outflow, (n,)))
            ens.append(np.broadcast_to(np.asarray(enabled, dtype=bool), (n,)))
    dropouts = {key: np.broadcast_to(miss, (n,)).copy() for key, miss in dropped}
    inflow, outflow, enabled = _columns(ins, n, float), _columns(outs, n, float), _columns(ens, n, bool)
    return Flows(inflow, outflow, enabled, dropouts)


def _columns(cols: list[np.ndarray], n: int, dtype: Any) -> np.ndarray:
    """(n, len(cols)) from per-component columns (built 1-D: contiguous while accumulating)."""
    return np.stack(cols, axis=1).astype(dtype, copy=False) if cols else np.zeros((n, 0), dtype=dtype)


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
    """The plain per-step loop of SPEC §4.2 (scalar Python arithmetic), for tests and bench."""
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
    """What SPEC §4.3 needs of the components, prepared once.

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
    """C_k = Π_critical φ · (C_min + (1 − C_min) · Σ_non-critical γ̂ φ)  (SPEC §4.3).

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
    """loss[k, A] = C_k with φ_A,k replaced by 1, minus C_k  (SPEC §4.4).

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


@dataclass
class ConfidenceResult:
    """What ``robconf score`` computes (written to ``/confidence``)."""

    time: np.ndarray
    C: np.ndarray
    phi: np.ndarray
    loss: np.ndarray
    components: list[str]
    critical: np.ndarray
    weights: np.ndarray
    quality: dict[str, np.ndarray]
    observations: Any = None
    enabled: np.ndarray | None = None


def _spec_vectors(spec: TaskSpec) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    comps = list(spec.components.values())
    return (
        np.array([c.initial for c in comps], dtype=np.float64),
        np.array([c.critical for c in comps], dtype=bool),
        np.array([c.weight for c in comps], dtype=np.float64),
    )


def score(spec: TaskSpec, source: Any) -> ConfidenceResult:
    """Score a log (or in-memory signals) with a task spec, SPEC §4.

    Parameters
    ----------
    spec : TaskSpec
    source : LogReader or ArraySource or mapping of address to (time, values)

    Returns
    -------
    ConfidenceResult
    """
    from .observations import compute_observations

    obs = compute_observations(spec, source)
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
    rows: dict[str, list] = {k: [] for k in ("component", "arc", "observation", "signal", "steps", "dropouts", "fraction")}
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
    quality = {
        "component": np.array(rows["component"], dtype=object),
        "arc": np.array(rows["arc"], dtype=object),
        "observation": np.array(rows["observation"], dtype=object),
        "signal": np.array(rows["signal"], dtype=object),
        "steps": np.array(rows["steps"], dtype=np.int64),
        "dropouts": np.array(rows["dropouts"], dtype=np.int64),
        "fraction": np.array(rows["fraction"], dtype=np.float64),
    }
    return ConfidenceResult(obs.time, C, phi, loss, list(spec.components), critical, weights, quality, obs, flows.enabled)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, stop) index pairs of the True runs of a boolean array."""
    if not len(mask):
        return []
    edges = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    return list(zip(np.flatnonzero(edges == 1).tolist(), np.flatnonzero(edges == -1).tolist()))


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
    for start, stop in _runs(C < drop_below):
        k = start + int(np.argmin(C[start:stop]))
        j = int(np.argmax(result.loss[k]))
        summary["drops"].append({
            "start": float(result.time[start]),
            "end": float(result.time[stop - 1]),
            "duration_s": (stop - start) * t_step,
            "min_C": float(C[k]),
            "t_min": float(result.time[k]),
            "component": result.components[j],
            "loss": float(result.loss[k, j]),
        })
    return summary


def score_to_file(
    log: str,
    output: str,
    *,
    task: Any = None,
    in_place: bool = False,
    thresholds: list[float] | None = None,
    drop_below: float | None = None,
    plot: Any = None,
) -> tuple[Any, "ConfidenceResult", dict[str, Any]]:
    """``robconf score`` as a library call: score a log and write ``/confidence``.

    The spec is ``task``, else the log's own, else the bundled one of its scenario
    (:func:`robconf.spec.spec_for_log`). ``/confidence`` gets time, C, phi, critical, loss,
    enabled and the quality table, ``/confidence/observations`` what the robot observed; the
    spec text goes into the provenance. The figure (``plot``) is drawn inside the atomic write,
    so a failing figure leaves no output either.

    Returns
    -------
    spec, result, summary
        The spec used, the :class:`ConfidenceResult` and the summary the command prints.
    """
    from pathlib import Path

    from .exceptions import DataError
    from .io import Provenance, open_log, write_result
    from .logdata import Table
    from .spec import spec_for_log

    with open_log(log) as reader:
        spec = spec_for_log(reader.meta, task, reader.display_name)
        result = score(spec, reader)
        if len(result.time) == 0:
            raise DataError("no update step: the streams overlap for less than one t_step", reader.display_name)
        c_thresh = spec.roles.c_thresh
        drop = c_thresh if drop_below is None else drop_below
        summary = summarize(result, spec.t_step, list(thresholds or [0.3, 0.5, c_thresh]), drop)
        summary = {"input": log, "output": output, "task": spec.task, "spec": spec.source, **summary,
                   "quality": {f"{c}.{a}": int(d) for c, a, d in zip(result.quality["component"], result.quality["arc"],
                                                                   result.quality["dropouts"])}}
        parameters = {"task": spec.task, "spec": spec.source, "t_step": spec.t_step, "tau": spec.tau,
                      "c_min": spec.confidence.c_min, "drop_below": drop}
        obs = result.observations
        with write_result(reader, output, provenance=Provenance(parameters=parameters, task_spec=spec.text),
                          in_place=in_place, replace=["confidence"]) as out:
            out.write_group(
                "confidence",
                {
                    "time": result.time,
                    "C": result.C,
                    "phi": result.phi,
                    "critical": result.critical,
                    "loss": result.loss,
                    "enabled": result.enabled,
                    "quality": Table(result.quality),
                },
                attrs={"components": list(result.components), "task": spec.task, "t_step": spec.t_step,
                       "tau": spec.tau, "c_min": spec.confidence.c_min, "weights": [float(w) for w in result.weights],
                       "spec_source": spec.source or ""},
                units={"time": "s"},
            )
            out.write_group("confidence/observations", {"time": obs.time, **obs.values},
                            attrs={"signals": [obs.signals[n] for n in obs.values],
                                   "observations": list(obs.values)}, units={"time": "s"})
            if plot is not None:
                from .plotting import save_figure
                from .plotting.confidence import plot_confidence

                fig, _ = plot_confidence(result, spec, title=f"{Path(reader.display_name).name}: {spec.task}",
                                         drop_below=drop)
                save_figure(fig, plot)
                summary["figure"] = str(plot)
    return spec, result, summary
