"""What the report shows of each result group: figures and tables drawn from the log itself.

Each renderer reads a group back from the file (what ``robconf score``, ``roles``,
``detect-reactions``, ``predict-orientation`` and ``calibrate apply`` wrote); confidence and
roles are rebuilt as their results (:meth:`robconf.base.Result.from_log`) and drawn by the
results' own :meth:`~robconf.base.Result.plot` and :meth:`~robconf.base.Result.summary`, so the
report shows the same figures as the command's ``--plot``, plus the figures only the report has room for
(the task spec's shapes, the ω curves, F_G against F_H, the grip maps). A group no renderer
knows is listed with its datasets. A renderer that cannot draw (a group written by another
version, a signal missing) leaves a note and the report goes on.
"""

from __future__ import annotations

import functools
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..exceptions import DataError, RobconfError
from ..log import Log
from .html import TABLE_ROWS, esc, figure, table

__all__ = ["Rendered", "render_group", "RENDERERS"]


@dataclass
class Rendered:
    """The HTML of one group and the headline numbers it contributes to the summary table."""

    html: str
    summary: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


def _spec(text: str | None) -> Any:
    from ..scoring.spec import read_spec

    return read_spec(text, source="the log's task spec") if text else None


def _json_attr(attrs: dict[str, Any], key: str, default: Any) -> Any:
    value = attrs.get(key)
    if isinstance(value, str):
        try:
            return json.loads(value)
        except ValueError:
            return default
    return default if value is None else value


@functools.lru_cache(maxsize=16)
def _spec_shapes_figure(spec_text: str) -> str:
    """The spec's shapes figure, drawn once per spec (logs of one task share it)."""
    from ..plotting.spec import plot_spec_shapes

    spec = _spec(spec_text)
    fig, _ = plot_spec_shapes(spec)
    return figure(fig, f"Reward and penalty shape of every arc of task {spec.task} (thesis Fig 4.3, 4.7, 4.9)")


@functools.lru_cache(maxsize=16)
def _omega_figure(params: Any) -> str:
    """The ω curves of a parameter set, drawn once per set."""
    from ..plotting.spec import plot_omega_curves
    from ..role_change import omega_terms

    fig, _ = plot_omega_curves(params, omega_terms)
    return figure(fig, "The ω terms of this parameter set against their inputs (thesis Fig 5.1-5.3)")


# --------------------------------------------------------------------------- confidence
def _confidence(log: Log, name: str) -> Rendered:
    from ..scoring.confidence import ConfidenceResult

    conf = ConfidenceResult.from_log(log)
    fig, _ = conf.plot(title=f"{log.name}: confidence")
    parts = [figure(fig, "Observations, φ per component (grey: disabled) and confidence C (thesis Fig 4.14/4.15)"),
             _spec_shapes_figure(str(conf.task_spec))]
    rows = [[comp, float(np.nanmean(conf.phi[:, j])), float(np.nanmin(conf.phi[:, j])),
             float(np.nanmean(conf.loss[:, j])),
             float(np.nanmax(conf.loss[:, j])) if np.isfinite(conf.loss[:, j]).any() else np.nan]
            for j, comp in enumerate(conf.components)]
    parts.append("<h4>Components and attribution</h4>" + table(
        ["component", "mean φ", "min φ", "mean loss of C", "max loss of C"], rows))
    numbers = conf.summary()
    return Rendered("".join(parts), {key: np.nan if numbers[got] is None else numbers[got]
                                     for key, got in (("mean C", "mean_C"), ("min C", "min_C"))})


# --------------------------------------------------------------------------- roles
def _roles(log: Log, name: str) -> Rendered:
    from ..plotting.roles import plot_role_path
    from ..role_change.results import RolesResult

    roles = RolesResult.from_log(log)
    parts = []
    fig, _ = roles.plot(title=f"{log.name}: role change")
    parts.append(figure(fig, "Ω, C̄ with each ω term, φ and C; vertical lines: role changes (thesis Fig 5.8/5.11)"))
    drawn = plot_role_path(roles.series, roles.confidence, roles._figure_context(), title=log.name)
    if drawn is not None:
        parts.append(figure(drawn[0], "The path on the wall with the role-change points (thesis Fig 5.12)"))
    parts.append(_omega_figure(roles.params))
    # the table shows its first TABLE_ROWS rows, read as a bounded slice (a table of any length)
    changes = log.table("/roles/changes", rows=TABLE_ROWS) if log.has("/roles/changes") else {}
    if changes:
        cols = list(changes)
        parts.append("<h4>Role changes</h4>" + table(cols, zip(*(changes[c] for c in cols)), max_rows=TABLE_ROWS,
                                                     total=log.reader.table_length("/roles/changes")))
    numbers = roles.summary()
    return Rendered("".join(parts), {"role changes": len(numbers["changes"]),
                                     "robot control (s)": numbers["robot_time_s"]})


# --------------------------------------------------------------------------- reactions
def _reactions(log: Log, name: str) -> Rendered:
    from ..plotting.reactions import plot_force_relation, plot_reactions

    group = log.group("/reactions")
    attrs = group.attrs
    events = log.table("/reactions")
    parts = []
    notes: list[str] = []
    signal, human, robot = (str(attrs.get(k) or "") for k in ("signal", "human_force", "robot_force"))
    invert = bool(int(attrs.get("invert", 0) or 0))
    unit = str(attrs.get("unit") or "") or None
    try:
        t, f = log.reader.read_signal(signal)
        f = -np.asarray(f, dtype=np.float64) if invert else np.asarray(f, dtype=np.float64)
        hs = log.reader.read_signal(human) if human else None
        rs = log.reader.read_signal(robot) if robot else None
        truth = log.table("/truth/reactions") if log.has("/truth/reactions") else None
        fig, _ = plot_reactions(t, f, events, human=hs, robot=rs, truth=truth, unit=unit,
                                human_events=np.asarray(_json_attr(attrs, "human_changes", []), dtype=float),
                                robot_events=np.asarray(_json_attr(attrs, "robot_changes", []), dtype=float),
                                labels={"force": ("−" if invert else "") + signal, "human": human or "F_H",
                                        "robot": robot or "F_R"},
                                title=f"{log.name}: reactions in {signal}")
        parts.append(figure(fig, "F_G with onsets and peaks, F_H and F_R (thesis Fig 3.14)"))
        if hs is not None:
            fig, _ = plot_force_relation(t, f, hs, labels=(human, signal), unit=unit)
            parts.append(figure(fig, "Grasp force against the human's force (thesis Fig 3.16)"))
    except DataError as exc:
        notes.append(f"reaction figure not drawn: {exc}")
    rows = _json_attr(attrs, "summary", [])
    if rows:
        cols = list(rows[0])
        parts.append("<h4>Table 3.7: reactions per kind</h4>" + table(cols, ([r.get(c) for c in cols] for r in rows)))
    if events:
        cols = list(events)
        parts.append("<h4>Events</h4>" + table(cols, zip(*(events[c] for c in cols))))
    score = _json_attr(attrs, "score", None)
    if isinstance(score, dict):
        parts.append("<h4>Against the ground truth</h4>" + table(["measure", "value"], score.items()))
    return Rendered("".join(parts), {"reactions": int(len(next(iter(events.values()), [])))}, notes)


# --------------------------------------------------------------------------- orientation
def _orientation(log: Log, name: str) -> Rendered:
    from ..plotting.orientation import plot_posterior

    group = log.group("/orientation")
    d, attrs = group.datasets, group.attrs
    classes = [str(c) for c in np.atleast_1d(attrs.get("classes", []))]
    prob = np.asarray(d["probability"], dtype=np.float64)
    classes = classes if len(classes) == prob.reshape(len(prob), -1).shape[1] else \
        [str(i) for i in range(prob.reshape(len(prob), -1).shape[1])]
    fig, _ = plot_posterior(d["time"], prob, classes, np.asarray(d.get("established", []), dtype=bool) if
                            "established" in d else None, title=f"{log.name}: hand position")
    parts = [figure(fig, "Posterior probability of every hand position over time (thesis Fig 3.10)")]
    parts.append(_pca_figure(str(_json_attr(attrs, "parameters", {}).get("model") or "")))
    grasps = log.table("/orientation/grasps") if log.has("/orientation/grasps") else {}
    if grasps:
        cols = list(grasps)
        parts.append("<h4>Established grasps</h4>" + table(cols, zip(*(grasps[c] for c in cols))))
    spans = [(float(a), float(b)) for a, b in zip(grasps.get("start", []), grasps.get("end", []))]
    parts.append(_grip_figures(log, spans))
    return Rendered("".join(parts), {"grasps": int(len(grasps.get("start", [])))})


def _pca_figure(model_path: str) -> str:
    """Fig 3.8 from the evaluation of the model the log was predicted with, when it holds it."""
    from pathlib import Path

    from ..io import read_tree_file
    from ..orientation.pca_sizes import find_components_by_size
    from ..plotting.orientation import plot_pca_components

    if not model_path or not Path(model_path).is_file():
        return ""
    try:
        found = find_components_by_size(read_tree_file(model_path, "orientation_model", "orientation model"))
    except (RobconfError, OSError):
        return ""  # not a model file (any more): the figure is left out
    if found is None:
        return ""
    fig, _ = plot_pca_components(*found)
    return figure(fig, f"PCA components for 95 % of the variance per training-set size, {model_path} (thesis Fig 3.8)")


# --------------------------------------------------------------------------- grip
def _grip_figures(log: Log, spans: list[tuple[float, float]]) -> str:
    """Fig 3.6 (pressure map of the peak frame of each grasp) and Fig 3.7 (total, active cells)."""
    from ..plotting.grip import peak_frames, plot_grip_activity, plot_pressure_map

    if log.has("/calibrated/grip/pressure"):
        address, total_path, active_path = "/calibrated/grip/pressure", "/calibrated/grip/total", \
            "/calibrated/grip/active_cells"
    elif "grip" in log.streams and "pressure" in log.streams["grip"]:
        address, total_path, active_path = "grip/pressure", None, None
    else:
        return ""
    t, frames = log.reader.read_signal(address)
    frames = np.asarray(frames, dtype=np.float64)
    if frames.ndim != 3 or not len(frames):
        return ""
    total = np.asarray(log.signal(total_path).values, dtype=np.float64) if total_path else frames.sum(axis=(1, 2))
    active = (np.asarray(log.signal(active_path).values, dtype=np.float64) if active_path
              else (frames > 25).sum(axis=(1, 2)).astype(float))
    unit = log.signal(address).unit
    picks, labels = peak_frames(t, total, spans)
    subject = log.meta.get("subject")
    parts = []
    if picks:
        fig, _ = plot_pressure_map([frames[i] for i in picks], labels, unit=unit,
                                   title=f"{log.name}{' (subject ' + str(subject) + ')' if subject else ''}")
        parts.append(figure(fig, "Pressure unrolled around the bar, peak frame of each grasp (thesis Fig 3.3b/3.6)"))
    fig, _ = plot_grip_activity(t, total, active, spans, unit=unit)
    parts.append(figure(fig, "Total pressure and active cells; shaded: established grasps (thesis Fig 3.7)"))
    return "".join(parts)


def _calibrated(log: Log, name: str) -> Rendered:
    spans = []
    if log.has("/orientation/grasps"):
        g = log.table("/orientation/grasps")
        spans = [(float(a), float(b)) for a, b in zip(g["start"], g["end"])]
    parts = [_grip_figures(log, spans)]
    d = log.group("/calibrated/grip").datasets if log.has("/calibrated/grip") else {}
    if "force" in d:
        f = np.asarray(d["force"], dtype=np.float64)
        return Rendered("".join(parts), {"peak grip force": float(np.nanmax(f)) if np.isfinite(f).any() else np.nan})
    return Rendered("".join(parts))


#: top-level group name -> renderer
RENDERERS: dict[str, Callable[[Log, str], Rendered]] = {
    "confidence": _confidence,
    "roles": _roles,
    "reactions": _reactions,
    "orientation": _orientation,
    "calibrated": _calibrated,
}


def render_group(log: Log, name: str, described: dict[str, Any]) -> Rendered:
    """The group's figures and tables, then its datasets and attributes; a failing figure is a note."""
    parts = []
    rendered = Rendered("")
    renderer = RENDERERS.get(name)
    if renderer is not None:
        try:
            rendered = renderer(log, name)
        except (DataError, KeyError, ValueError, TypeError) as exc:
            rendered = Rendered("", notes=[f"figures of /{name} not drawn: {exc}"])
    parts.append(rendered.html)
    rows = []
    for path, info in sorted(described.items()):
        if path == f"/{name}" or path.startswith(f"/{name}/"):
            for ds, meta in info["datasets"].items():
                rows.append([f"{path}/{ds}", "×".join(str(s) for s in meta["shape"]) or "scalar", meta["dtype"],
                             meta["unit"] or ""])
    if rows:
        parts.append("<details><summary>Datasets of the group</summary>"
                     + table(["dataset", "shape", "dtype", "unit"], rows) + "</details>")
    notes = "".join(f'<p class="note">{esc(n)}</p>' for n in rendered.notes)
    return Rendered(notes + "".join(parts), rendered.summary, rendered.notes)
