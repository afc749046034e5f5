"""``robconf spec fit``: expected values of the robot's observations from normal behaviour.

This is the thesis's step "determining expected values for the robot's observations"
(ch. 4.4.3) done from data. From one or more logs of normal behaviour the observations are
computed on each log's update grid; for each reward and penalty arc, the observation's values
at the steps where the arc applies (its component enabled and its ``when`` open), pooled over
every log, give the expected range [p_low, p_high] (percentiles, default 1 and 99) and the
median. Pooling the steps (rather than averaging per-log thresholds) weights each log by its
length and gives the percentiles of all normal behaviour seen, which is what a threshold must
stay outside of (docs/method.md §13). The arc's parameters are then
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
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._params import Interval, Length, validate_params
from ..exceptions import ParameterError
from .spec import TaskSpec, read_spec

__all__ = ["FitResult", "fit_spec", "pooled_values", "write_text_atomic"]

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
        The fitted spec as YAML (the original's comments kept).
    spec : TaskSpec
        The fitted spec, validated.
    """

    observations: dict[str, dict[str, Any]]
    arcs: list[dict[str, Any]] = field(default_factory=list)
    text: str = ""
    spec: TaskSpec | None = None
    percentiles: tuple[float, float] = (1.0, 99.0)
    logs: list[str] = field(default_factory=list)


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


def pooled_values(spec: TaskSpec, sources: Sequence[Any]) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Every observation's values, and every arc's values where it applies, over all logs.

    Returns ``(observations, arcs)``: observation name -> its non-NaN values; arc place
    (``components.c.penalties[0]``) -> the non-NaN values at the steps where the arc applies.
    """
    from .observations import compute_observations

    per_obs: dict[str, list[np.ndarray]] = {name: [] for name in spec.observations}
    per_arc: dict[str, list[np.ndarray]] = {}
    for source in sources:
        obs = compute_observations(spec, source)
        n_steps = len(obs.time)
        for name, values in obs.values.items():
            per_obs[name].append(values[~np.isnan(values)])
        for cname, comp in spec.components.items():
            enabled = comp.enabled.evaluate(obs.values, n_steps) if comp.enabled is not None else np.ones(n_steps, bool)
            for kind, i, arc in comp.arcs():
                x = obs.values[arc.observe]
                use = enabled & ~np.isnan(x)
                if arc.condition is not None:
                    use &= arc.condition.evaluate(obs.values, n_steps)
                per_arc.setdefault(f"components.{cname}.{kind}[{i}]", []).append(x[use])

    def joined(parts: list[np.ndarray]) -> np.ndarray:
        return np.concatenate(parts) if parts else np.empty(0)

    return ({k: joined(v) for k, v in per_obs.items()}, {k: joined(v) for k, v in per_arc.items()})


def fit_spec(spec: TaskSpec, source: Any, percentiles: tuple[float, float] = (1.0, 99.0)) -> FitResult:
    """Fit the expected range of each observation and place the arcs around it.

    Parameters
    ----------
    spec : TaskSpec
        The spec to fit (its text and comments are kept, its fitted numbers replaced).
    source : LogReader or Log, or a sequence of them
        One or more logs of normal behaviour; the steps of all of them are pooled.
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
    UsageError
        No log given.
    """
    from scipy.stats import norm  # lazy: scipy

    from ..exceptions import UsageError
    from .spec_paths import SpecPath, edit_spec_text

    validate_params(_FIT_CONSTRAINTS, {"percentiles": percentiles}, "fit_spec")
    p_lo, p_hi = (float(p) for p in percentiles)
    if p_lo >= p_hi:
        raise ParameterError("percentiles", "low < high", (p_lo, p_hi), "fit_spec")
    sources = list(source) if isinstance(source, (list, tuple)) else [source]
    if not sources:
        raise UsageError("no log of normal behaviour given", "fit_spec", "give one or more logs")
    z = float(norm.ppf(p_hi / 100)) if p_hi < 100 else 3.0
    z = z if z > 0 else 1.0
    pooled_obs, pooled_arcs = pooled_values(spec, sources)
    names = [getattr(s, "display_name", None) or getattr(s, "name", None) or "arrays" for s in sources]
    result = FitResult(observations={}, percentiles=(p_lo, p_hi), logs=[str(n) for n in names])
    for name, v in pooled_obs.items():
        entry = {"signal": spec.observations[name].signal, "n": int(len(v))}
        if len(v):
            entry.update(p_low=float(np.percentile(v, p_lo)), median=float(np.median(v)),
                         p_high=float(np.percentile(v, p_hi)))
        result.observations[name] = entry
    changes: dict[SpecPath, float] = {}
    for cname, comp in spec.components.items():
        for kind, i, arc in comp.arcs():
            where = f"components.{cname}.{kind}[{i}]"
            v = pooled_arcs[where]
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
            for key, value in new.items():
                changes[SpecPath(f"{where}.{key}", ("components", cname, kind, i, key))] = value
            result.arcs.append(row)
    origin = names[0] if len(names) == 1 else f"{len(names)} logs: {', '.join(map(str, names[:3]))}" + (
        ", ..." if len(names) > 3 else "")
    header = (
        f"Fitted by `robconf spec fit` from normal behaviour ({origin}):\n"
        f"expected range = percentiles {p_lo:g}-{p_hi:g} of each observation where its arc applies, "
        "over the steps of every log.\n"
        f"Started from {spec.source};\nits comments are kept, so those describing fitted numbers may be out of date."
    )
    text = spec.text if spec.text else _dump(spec)
    result.text = edit_spec_text(text, changes, header=header)
    result.spec = read_spec(result.text, source="fitted spec")  # the fitted spec must be valid itself
    return result


def _dump(spec: TaskSpec) -> str:
    """YAML of a spec built in memory (no text to keep)."""
    import yaml  # lazy: only for a spec without text

    return yaml.safe_dump(spec.model_dump(exclude_none=True), sort_keys=False, default_flow_style=None,
                          allow_unicode=True, width=110)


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
