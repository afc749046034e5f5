"""The performance model, confidence and attribution (SPEC §4.2–4.4).

One implementation of each formula, written so the same functions serve an offline run
over a whole log and an online scorer fed one step at a time (length-1 arrays with the
state carried between calls):

- :func:`arc_flows` — inflow, outflow and the enabling B of every component at each step,
  from observation values (dropouts: an arc whose observation is NaN carries no flow);
- :func:`advance_phi` — φ_k = clip(φ_{k−1} + B_k·(inflow_k − outflow_k), 0, 1);
- :func:`confidence_from_phi` — C_k (SPEC §4.3);
- :func:`loss_from_phi` — loss[k, A] (SPEC §4.4).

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
from typing import Any, Mapping

import numpy as np

from .shapes import evaluate_shape
from .spec import TaskSpec

__all__ = [
    "Flows",
    "ConfidenceResult",
    "arc_flows",
    "advance_phi",
    "reference_phi",
    "confidence_from_phi",
    "loss_from_phi",
    "score",
    "summarize",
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


def arc_flows(spec: TaskSpec, values: Mapping[str, np.ndarray]) -> Flows:
    """Inflow, outflow and enabling of each component from observation values.

    Parameters
    ----------
    spec : TaskSpec
    values : mapping of str to ndarray (n,)
        Every observation the spec names, at the steps to score (any n, 1 for online use).
    """
    n = len(next(iter(values.values()))) if values else 0
    ins, outs, ens = [], [], []
    dropouts: dict[str, np.ndarray] = {}
    for cname, comp in spec.components.items():
        inflow = np.zeros(n)
        outflow = np.zeros(n)
        if comp.enabled is not None:
            ens.append(np.asarray(comp.enabled.evaluate(values, n), dtype=bool))
        else:
            ens.append(np.ones(n, dtype=bool))
        for kind, i, arc in comp.arcs():
            x = np.asarray(values[arc.observe], dtype=np.float64)
            amount = evaluate_shape(arc.shape, x, spec.arc_max(arc), arc.params())
            missing = np.isnan(amount)
            dropouts[f"{cname}.{kind}[{i}]"] = missing
            amount[missing] = 0.0  # a dropout carries no flow
            if arc.condition is not None:
                amount[~np.asarray(arc.condition.evaluate(values, n), dtype=bool)] = 0.0
            if kind == "rewards":
                inflow += amount
            else:
                outflow += amount
        ins.append(inflow)
        outs.append(outflow)
    inflow, outflow, enabled = _columns(ins, n, float), _columns(outs, n, float), _columns(ens, n, bool)
    return Flows(inflow, outflow, enabled, dropouts)


def _columns(cols: list[np.ndarray], n: int, dtype: Any) -> np.ndarray:
    """(n, len(cols)) from per-component columns (built 1-D: contiguous while accumulating)."""
    return np.stack(cols, axis=1) if cols else np.zeros((n, 0), dtype=dtype)


def _clip01(x: np.ndarray) -> np.ndarray:
    return np.minimum(np.maximum(x, 0.0), 1.0)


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


def _weighted_sum(columns: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Σ_j w_j·columns[j], summed component by component.

    A matrix product would round differently for different numbers of rows (BLAS blocking),
    so one online step and the offline run could differ in the last bit; this order does not.
    """
    total = np.zeros(columns.shape[1] if columns.ndim == 2 else 1)
    for wj, col in zip(w, columns):
        total += wj * col
    return total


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
    critical = np.asarray(critical, dtype=bool)
    weights = np.asarray(weights, dtype=np.float64)
    prod = np.prod(phi[:, critical], axis=1) if critical.any() else np.ones(len(phi))
    if (~critical).any():
        w = weights[~critical]
        bracket = c_min + (1.0 - c_min) * _weighted_sum(phi[:, ~critical].T, w / w.sum())
    else:
        bracket = np.ones(len(phi))
    return prod * bracket


def loss_from_phi(phi: np.ndarray, critical: np.ndarray, weights: np.ndarray, c_min: float,
                  C: np.ndarray | None = None) -> np.ndarray:
    """loss[k, A] = C_k with φ_A,k replaced by 1, minus C_k  (SPEC §4.4).

    Evaluated directly rather than by re-running :func:`confidence_from_phi` per component:
    for a critical A the product without φ_A times the bracket; for a non-critical A the
    product times the bracket with γ̂_A·φ_A replaced by γ̂_A.
    """
    phi = np.atleast_2d(np.asarray(phi, dtype=np.float64))
    critical = np.asarray(critical, dtype=bool)
    weights = np.asarray(weights, dtype=np.float64)
    n, c = phi.shape
    if C is None:
        C = confidence_from_phi(phi, critical, weights, c_min)
    crit_idx = np.flatnonzero(critical)
    non_idx = np.flatnonzero(~critical)
    cols = np.ascontiguousarray(phi.T)  # (c, n): each component's φ contiguous
    if len(non_idx):
        w = weights[non_idx] / weights[non_idx].sum()
        bracket = c_min + (1.0 - c_min) * _weighted_sum(cols[non_idx], w)
    else:
        bracket = np.ones(n)
    out = np.empty((c, n))
    # products of the critical φ without each one: prefix × suffix products (no division by φ = 0)
    m = len(crit_idx)
    prefix = [np.ones(n)]
    for j in crit_idx:
        prefix.append(prefix[-1] * cols[j])
    suffix = np.ones(n)
    for i in range(m - 1, -1, -1):
        j = crit_idx[i]
        np.multiply(prefix[i], suffix, out=out[j])
        out[j] *= bracket
        out[j] -= C
        suffix = suffix * cols[j]
    prod = prefix[-1]
    for i, j in enumerate(non_idx):
        # bracket with γ̂_j·φ_j replaced by γ̂_j
        np.subtract(1.0, cols[j], out=out[j])
        out[j] *= (1.0 - c_min) * w[i]
        out[j] += bracket
        out[j] *= prod
        out[j] -= C
    loss = out.T
    return loss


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
