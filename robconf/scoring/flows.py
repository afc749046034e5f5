"""The arcs of the performance model (docs/method.md §4.2): observation, shape and condition -> flows.

For each component A at step k, inflow = Σ_r G_r·R_r(x_r), outflow = Σ_p G_p·P_p(x_p) and
the enabling B_A (``enabled_when``). :func:`flow_plan` compiles a spec's arcs once (the shape
with its parameters bound, the condition compiled to a closure); :func:`_component_flows` is
the flow formula on that plan, called by :func:`arc_flows` on arrays (a whole log, offline)
and by :meth:`FlowPlan.step` on floats (one online step), which give the same values bit for
bit. Dropouts: an arc whose observation is NaN carries no flow and is counted.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .shapes import bind_shape
from .spec import TaskSpec

__all__ = ["Flows", "ArcPlan", "ComponentPlan", "FlowPlan", "flow_plan", "arc_flows"]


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
        The shape with its maximum and parameters bound (:func:`robconf.scoring.shapes.bind_shape`).
    when : callable or None
        The compiled ``when`` condition (:attr:`robconf.scoring.conditions.Condition.compiled`).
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

    def step(self, values: Mapping[str, float]) -> tuple[list[float], list[float], list[bool], list[str]]:
        """Inflow, outflow and B of every component at one step, from float observations.

        Returns
        -------
        inflow, outflow : list of float
        enabled : list of bool
        dropped : list of str
            The keys of the arcs whose observation was NaN.
        """
        ins, outs, ens = [], [], []
        dropped: list[tuple[str, Any]] = []
        for comp in self.components:
            inflow, outflow, enabled = _component_flows(comp, values, dropped)
            ins.append(inflow)
            outs.append(outflow)
            ens.append(bool(enabled))
        return ins, outs, ens, [key for key, miss in dropped if miss]


def flow_plan(spec: TaskSpec) -> FlowPlan:
    """Compile the arcs of a spec (see :class:`FlowPlan`).

    Parameters
    ----------
    spec : TaskSpec

    Returns
    -------
    FlowPlan
        Each arc's shape bound once (:func:`~robconf.scoring.shapes.bind_shape`).
    """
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

    Returns
    -------
    Flows
    """
    plan = spec if isinstance(spec, FlowPlan) else flow_plan(spec)
    values = {k: np.asarray(v, dtype=np.float64) for k, v in values.items()}
    n = len(next(iter(values.values()))) if values else 0
    ins, outs, ens = [], [], []
    dropped: list[tuple[str, Any]] = []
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
