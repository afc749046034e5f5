"""``robconf spec check`` warnings: where a valid spec cannot do what it promises (docs/method.md §13).

- **A component that can never cause a take-over.** With every other component perfect and
  this one at its floor (φ = 0), docs/method.md §4.3 gives
  C = C_min + (1 − C_min)·(1 − γ̂) for a non-critical component (γ̂ its share of the weights;
  0 for a critical one). When that is still at or above ``c_thresh``, C̄ never falls below the
  threshold through this component alone, so ω3 stays positive: only a fast fall (ω2, ω1) can
  tip Ω below zero, and control goes back once C settles.
- **A critical signal nothing watches.** A signal a critical component reads (its arcs'
  observations and its ``enabled_when``), with no penalty arc on an ``age`` of it in a critical
  component and no ``health.penalize`` covering it: a frozen or dead sensor there keeps the
  last trust.
- **Thresholds outside what the logs show** (with logs): an arc whose amount is zero at every
  step of every log where it applies never acts on them (a penalty nobody triggers, even the
  poor operators; a reward nobody earns), and one at its full amount at every step acts
  whatever the operator does. Arcs on a sensor's health (``age``) are left out: a healthy
  sensor never triggers them, by design.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .spec import TaskSpec

__all__ = ["SpecWarning", "floor_confidence", "check_spec"]


@dataclass(frozen=True)
class SpecWarning:
    """One warning: what (``kind``), where in the spec, and the message."""

    kind: str
    where: str
    message: str

    def __str__(self) -> str:
        return f"{self.where}: {self.message}"


def floor_confidence(spec: TaskSpec, component: str) -> float:
    """C with every component perfect but ``component`` at its floor (docs/method.md §4.3).

    Parameters
    ----------
    spec : TaskSpec
    component : str

    Returns
    -------
    float
    """
    comp = spec.components[component]
    if comp.critical:
        return 0.0
    total = sum(c.weight for c in spec.components.values() if not c.critical)
    share = comp.weight / total if total > 0 else 0.0
    c_min = float(spec.confidence.c_min)
    return c_min + (1.0 - c_min) * (1.0 - share)


def _signals_of(spec: TaskSpec, cname: str) -> list[str]:
    comp = spec.components[cname]
    names = [arc.observe for _, _, arc in comp.arcs()]
    if comp.enabled is not None:
        names += list(comp.enabled.names)
    return list(dict.fromkeys(spec.observations[n].signal for n in names
                              if spec.observations[n].op_class.not_behaviour is None
                              and spec.observations[n].signal not in spec.health.ignore))  # held by design


def _watched(spec: TaskSpec) -> set[str]:
    """Signals with an age penalty in a critical component, or covered by ``health.penalize``."""
    watched = set()
    for comp in spec.components.values():
        if not comp.critical:
            continue
        for arc in comp.penalties:
            obs = spec.observations[arc.observe]
            if obs.op == "age":
                watched.add(obs.signal)
    return watched | {addr for _, addr in spec.health_watches()}


def check_spec(spec: TaskSpec, logs: Sequence[Any] = ()) -> list[SpecWarning]:
    """The warnings of a valid spec (see the module's docstring), and with logs, of its thresholds.

    Parameters
    ----------
    spec : TaskSpec
    logs : sequence of Log or LogReader, optional
        Logs to compare the arcs' thresholds with (normal and poor operators alike).

    Returns
    -------
    list of SpecWarning
        Kinds ``no-takeover``, ``unwatched``, ``never-acts``, ``always-full``.

    Raises
    ------
    DataError
        A log lacks a signal the spec reads.
    """
    out: list[SpecWarning] = []
    c_thresh = float(spec.roles.c_thresh)
    c_min = float(spec.confidence.c_min)
    for name, comp in spec.components.items():
        floor = floor_confidence(spec, name)
        if not comp.critical and floor >= c_thresh:
            out.append(SpecWarning("no-takeover", f"components.{name}", (
                f"alone at its floor (φ = 0, every other component perfect) it leaves C at {floor:.3f}, not below "
                f"roles.c_thresh {c_thresh:g} (c_min {c_min:g}, weight {comp.weight:g} of the non-critical "
                f"weights): it can never hold confidence below the threshold, so only a fast fall takes control "
                f"and it returns once C settles (lower confidence.c_min, raise c_thresh or this weight)")))
    watched = _watched(spec)
    for name, comp in spec.components.items():
        if not comp.critical:
            continue
        for signal in _signals_of(spec, name):
            if signal not in watched:
                out.append(SpecWarning("unwatched", f"components.{name}", (
                    f"critical signal {signal} has no health watch: no age penalty on it in a critical component "
                    f"and no health.penalize covering it, so a frozen or dead {signal} keeps the robot's trust "
                    f"(add health: {{penalize: critical}})")))
    if logs:
        out.extend(_threshold_warnings(spec, logs))
    return out


def _threshold_warnings(spec: TaskSpec, logs: Sequence[Any]) -> list[SpecWarning]:
    from .spec_fit import pooled_values

    _, arcs = pooled_values(spec, logs)
    out = []
    for cname, comp in spec.components.items():
        for kind, i, arc in comp.arcs():
            where = f"components.{cname}.{kind}[{i}]"
            if spec.observations[arc.observe].op_class.not_behaviour is not None:
                continue
            x = arcs[where]
            if not len(x):
                continue
            m = spec.arc_max(arc)
            amount = arc.amount(x, m)
            params = ", ".join(f"{k} {v:g}" for k, v in arc.params().items() if isinstance(v, float))
            seen = f"{arc.observe} {float(np.min(x)):.4g} to {float(np.max(x)):.4g} over {len(x)} steps of " \
                   f"{len(logs)} log{'s' if len(logs) != 1 else ''}"
            what = "penalty" if kind == "penalties" else "reward"
            if m > 0 and float(np.max(amount)) <= 0:
                out.append(SpecWarning("never-acts", where, (
                    f"this {what} ({arc.shape} {params}) is 0 at every step the logs show ({seen}): its threshold "
                    f"lies outside the observed range, so it never acts on them")))
            elif m > 0 and float(np.min(amount)) >= m:
                out.append(SpecWarning("always-full", where, (
                    f"this {what} ({arc.shape} {params}) is at its full amount at every step the logs show ({seen}): "
                    f"its threshold lies outside the observed range, so it acts whatever the operator does")))
    return out
