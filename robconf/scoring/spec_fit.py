"""``robconf spec fit``: expected values of the robot's observations from normal behaviour.

This is the thesis's step "determining expected values for the robot's observations"
(ch. 4.4.3) done from data. From a log of normal behaviour the observations are computed
on the update grid; for each reward and penalty arc, the observation's values at the steps
where the arc applies (its component enabled and its ``when`` open) give the expected range
[p_low, p_high] (percentiles, default 1 and 99) and the median. The arc's parameters are then
placed around that range, keeping the arc's shape, direction and ``max``:

========================  ==========================================================
penalty, linear/exp.      ``zero`` at the range's edge on the arc's side, ``full``
                          half a range width (s/2) beyond it
reward, linear/exp.       ``zero`` at the range's edge on the arc's side, ``full`` at
                          the median
step                      ``at`` at the edge (penalty: the side it fires on; reward:
                          the opposite edge, so normal values are rewarded)
sigmoid                   penalty: ``mid`` s/2 beyond the edge, ``|width|`` s/8
                          (≈ 2 % of m at the edge); reward: ``mid`` at the edge
gaussian                  ``center`` the median, ``sigma`` the SD a normal
                          distribution with that percentile range would have
band                      ``low``/``high`` the range, ``margin`` s/2
table, constant           unchanged (hand-drawn / no parameter): the row's note says so
========================  ==========================================================

Each rule is the :meth:`~robconf.scoring.shapes.Shape.place` of its shape class; a shape
that keeps its values declares why (``keeps_values``), and the note of its rows says it.

The "side" of a linear arc is the direction its ramp runs (``full > zero``: high values).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._params import Interval, Length, validate_params
from ..exceptions import ParameterError
from .spec import TaskSpec, parse_yaml, read_spec

__all__ = ["FitResult", "fit_spec", "write_text_atomic"]

MIN_SAMPLES = 20
_FIT_CONSTRAINTS = {"percentiles": [Length(2, Interval(float, 0, 100))]}


@dataclass
class FitResult:
    """What :func:`fit_spec` chose.

    Attributes
    ----------
    observations : dict
        Per observation: ``signal``, ``n`` (non-NaN steps), ``p_low``, ``median``, ``p_high``.
    arcs : list of dict
        Per arc: ``where``, ``observe``, ``shape``, ``n`` (steps used), ``p_low``, ``median``,
        ``p_high``, ``old`` and ``new`` parameters, ``note``.
    text : str
        The fitted spec as YAML.
    spec : TaskSpec
        The fitted spec, validated.
    """

    observations: dict[str, dict[str, Any]]
    arcs: list[dict[str, Any]] = field(default_factory=list)
    text: str = ""
    spec: TaskSpec | None = None
    percentiles: tuple[float, float] = (1.0, 99.0)


def _round(x: float) -> float:
    """4 significant digits: readable in the YAML, far finer than the data justify."""
    if x == 0 or not math.isfinite(x):
        return float(x)
    return float(f"{x:.4g}")


def _place(penalty: bool, arc: Any, lo: float, med: float, hi: float, z: float) -> tuple[dict, str]:
    """The arc's fitted parameters (rounded) and the note of a shape that keeps its values."""
    shape = arc.shape_class
    if shape.keeps_values is not None:  # every shape says so explicitly (Shape.__init_subclass__)
        return {}, f"{shape.name}: kept as written ({shape.keeps_values})"
    s = hi - lo
    if s <= 0:
        s = max(abs(med) * 0.1, 1e-6)
    new = shape.place(penalty, arc.params(), lo, med, hi, s, z)
    return {k: _round(v) for k, v in new.items()}, ""


def fit_spec(spec: TaskSpec, source: Any, percentiles: tuple[float, float] = (1.0, 99.0)) -> FitResult:
    """Fit the expected range of each observation and place the arcs around it.

    Parameters
    ----------
    spec : TaskSpec
        The spec to fit (its text is re-used, comments are not kept).
    source : LogReader or mapping
        A log of normal behaviour.
    percentiles : (float, float)
        The expected range, in percent.

    Returns
    -------
    FitResult

    Raises
    ------
    ParameterError
        ``percentiles`` is not two numbers in [0, 100], low < high.
    DataError
        Signals missing or mis-shaped.
    """
    from scipy.stats import norm

    from .observations import compute_observations

    validate_params(_FIT_CONSTRAINTS, {"percentiles": percentiles}, "fit_spec")
    p_lo, p_hi = (float(p) for p in percentiles)
    if p_lo >= p_hi:
        raise ParameterError("percentiles", "low < high", (p_lo, p_hi), "fit_spec")
    z = float(norm.ppf(p_hi / 100)) if p_hi < 100 else 3.0
    z = z if z > 0 else 1.0
    obs = compute_observations(spec, source)
    data = parse_yaml(spec.text, spec.source or "spec") if spec.text else spec.model_dump(exclude_none=True)
    result = FitResult(observations={}, percentiles=(p_lo, p_hi))
    for name, values in obs.values.items():
        v = values[~np.isnan(values)]
        entry = {"signal": obs.signals[name], "n": int(len(v))}
        if len(v):
            entry.update(p_low=float(np.percentile(v, p_lo)), median=float(np.median(v)),
                         p_high=float(np.percentile(v, p_hi)))
        result.observations[name] = entry
    n_steps = len(obs.time)
    for cname, comp in spec.components.items():
        enabled = comp.enabled.evaluate(obs.values, n_steps) if comp.enabled is not None else np.ones(n_steps, bool)
        for kind, i, arc in comp.arcs():
            where = f"components.{cname}.{kind}[{i}]"
            x = obs.values[arc.observe]
            use = enabled & ~np.isnan(x)
            if arc.condition is not None:
                use &= arc.condition.evaluate(obs.values, n_steps)
            v = x[use]
            old = arc.params()
            row: dict[str, Any] = {"where": where, "observe": arc.observe, "shape": arc.shape, "n": int(len(v)),
                                   "old": {k: val for k, val in old.items() if val is not None}, "new": {}, "note": ""}
            reason = spec.observations[arc.observe].op_class.not_behaviour
            if reason is not None:  # e.g. a sensor's health, not the human's behaviour
                row["note"] = f"{reason}: kept as written"
                result.arcs.append(row)
                continue
            if len(v) < MIN_SAMPLES:
                row["note"] = f"only {len(v)} steps where the arc applies: kept as written"
                result.arcs.append(row)
                continue
            lo, med, hi = float(np.percentile(v, p_lo)), float(np.median(v)), float(np.percentile(v, p_hi))
            row.update(p_low=lo, median=med, p_high=hi)
            new, note = _place(kind == "penalties", arc, lo, med, hi, z)
            row["new"], row["note"] = new, note
            if new:
                data["components"][cname][kind][i].update(new)
            result.arcs.append(row)
    import yaml

    origin = getattr(source, "display_name", "arrays")
    header = (
        f"# Fitted by `robconf spec fit` from a log of normal behaviour ({origin}):\n"
        f"# expected range = percentiles {p_lo:g}-{p_hi:g} of each observation where its arc applies.\n"
        f"# Started from {spec.source}; comments of the original are not kept.\n"
    )
    text = header + yaml.safe_dump(data, sort_keys=False, default_flow_style=None, allow_unicode=True, width=110)
    result.text = text
    result.spec = read_spec(text, source="fitted spec")  # the fitted spec must be valid itself
    return result


def write_text_atomic(dest: str | os.PathLike, text: str) -> None:
    """Write a text file atomically (temporary file beside it, then rename).

    Parameters
    ----------
    dest : str or path-like
    text : str
    """
    from ..io.files import atomic_text

    with atomic_text(dest) as fh:
        fh.write(text)
