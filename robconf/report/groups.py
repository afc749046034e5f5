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
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import DataError, RobconfError
from ..log import Log
from ..plotting.truth import draw_truth, read_truth
from . import findings
from .html import TABLE_ROWS, esc, figure, table

#: resolution of the figures shown open, and of those behind "More figures" (the file stays small)
MAIN_DPI, SECONDARY_DPI = 72, 50

__all__ = ["Rendered", "render_group", "RENDERERS"]


@dataclass
class Rendered:
    """The HTML of one group and the headline numbers it contributes to the summary table."""

    html: str
    summary: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    #: the findings sentences of this group (:mod:`robconf.report.findings`)
    sentences: list[str] = field(default_factory=list)
    #: the row this group adds to the summary table of its kind (kind -> {header: value})
    rows: dict[str, dict[str, Any]] = field(default_factory=dict)
    #: figures and tables shown only when the reader opens them (secondary figures)
    more: str = ""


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
    return figure(fig, f"Reward and penalty shape of every arc of task {spec.task} (thesis Fig 4.3, 4.7, 4.9)",
                  dpi=SECONDARY_DPI)


@functools.lru_cache(maxsize=16)
def _omega_figure(params: Any) -> str:
    """The ω curves of a parameter set, drawn once per set."""
    from ..plotting.spec import plot_omega_curves
    from ..role_change import omega_terms

    fig, _ = plot_omega_curves(params, omega_terms)
    return figure(fig, "The ω terms of this parameter set against their inputs (thesis Fig 5.1-5.3)",
                  dpi=SECONDARY_DPI)


# --------------------------------------------------------------------------- confidence
def _confidence(log: Log, name: str) -> Rendered:
    from ..scoring.confidence import ConfidenceResult

    conf = ConfidenceResult.from_log(log)
    fig, axes = conf.plot(title=f"{Path(log.name).name}: confidence")
    draw_truth(axes, read_truth(log))
    caption = "Observations, φ per component (grey: disabled) and confidence C (thesis Fig 4.14/4.15)"
    shown = figure(fig, caption, dpi=SECONDARY_DPI if log.has("/roles") else MAIN_DPI)
    parts: list[str] = []
    sentences = findings.confidence_sentences(conf)
    if not log.has("/roles"):  # a roles log compares its take-overs with the truth instead
        episodes, what = findings.truth_episodes(log)
        if what:
            numbers = conf.summary()
            drops = [(d["start"], d["end"] + conf.spec.t_step) for d in numbers["drops"]]
            sentences += findings.truth_sentences(episodes, what, drops, "C fell")
    rows = [[comp, float(np.nanmean(conf.phi[:, j])), float(np.nanmin(conf.phi[:, j])),
             float(np.nanmean(conf.loss[:, j])),
             float(np.nanmax(conf.loss[:, j])) if np.isfinite(conf.loss[:, j]).any() else np.nan]
            for j, comp in enumerate(conf.components)]
    parts.append("<h4>Components and attribution</h4>" + table(
        ["component", "mean φ", "min φ", "mean loss of C", "max loss of C"], rows))
    numbers = conf.summary()
    row = {"task": conf.spec.task, "mean C": round(numbers["mean_C"], 3), "min C": round(numbers["min_C"], 3),
           "min C at (s)": round(numbers["t_min_C"], 1),
           "threshold": numbers.get("drop_below"),
           "below threshold (s)": round(sum(d["duration_s"] for d in numbers["drops"]), 1),
           "drops": len(numbers["drops"]),
           "first cause": numbers["drops"][0]["component"] if numbers["drops"] else ""}
    more = _spec_shapes_figure(str(conf.task_spec)) + "".join(parts)
    if log.has("/roles"):  # the role-change figure draws φ and C again: this one waits to be opened
        return Rendered("", {}, sentences=sentences, rows={"confidence": row}, more=shown + more)
    return Rendered(shown, {}, sentences=sentences, rows={"confidence": row}, more=more)


# --------------------------------------------------------------------------- roles
def _roles(log: Log, name: str) -> Rendered:
    from ..plotting.roles import plot_role_path
    from ..role_change.results import RolesResult

    roles = RolesResult.from_log(log)
    parts = []
    fig, axes = roles.plot(title=f"{Path(log.name).name}: role change")
    draw_truth(axes, read_truth(log))
    more = []
    caption = "Ω, C̄ with each ω term, φ and C; vertical lines: role changes (thesis Fig 5.8/5.11)"
    if len(roles.changes):
        parts.append(figure(fig, caption))
    else:  # nothing happened: the figure waits to be opened, the findings say so
        more.append(figure(fig, caption, dpi=SECONDARY_DPI))
    drawn = plot_role_path(roles.series, roles.confidence, roles._figure_context(), title=Path(log.name).name)
    if drawn is not None:
        more.append(figure(drawn[0], "The path on the wall with the role-change points (thesis Fig 5.12)",
                           dpi=SECONDARY_DPI))
    more.append(_omega_figure(roles.params))
    # the table shows its first TABLE_ROWS rows, read as a bounded slice (a table of any length)
    changes = log.table("/roles/changes", rows=TABLE_ROWS) if log.has("/roles/changes") else {}
    if changes:
        cols = list(changes)
        parts.append("<h4>Role changes</h4>" + table(cols, zip(*(changes[c] for c in cols)), max_rows=TABLE_ROWS,
                                                     total=log.reader.table_length("/roles/changes")))
    numbers = roles.summary()
    sentences, spans = findings.roles_sentences(roles)
    episodes, what = findings.truth_episodes(log)
    row: dict[str, Any] = {"role changes": len(numbers["changes"]),
                           "robot control (s)": round(numbers["robot_time_s"], 1),
                           "first take-over (s)": round(spans[0][0], 1) if spans else np.nan}
    if what:
        sentences += findings.truth_sentences(episodes, what, spans, "took over")
        cmp = findings.compare_with_truth(spans, episodes)
        lat = [m.latency for m in cmp.matched if m.latency is not None]
        row.update({"truth episodes": len(episodes), "truth (s)": round(sum(e.end - e.start for e in episodes), 1),
                    "mean latency (s)": round(float(np.mean(lat)), 1) if lat else np.nan, "missed": len(cmp.misses),
                    "false alarms": len(cmp.false_alarms)})
    return Rendered("".join(parts), {}, sentences=sentences, rows={"roles": row}, more="".join(more))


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
                                title=f"{Path(log.name).name}: reactions in {signal}")
        others = " and ".join(n for n, on in (("F_H", hs is not None), ("F_R", rs is not None)) if on)
        parts.append(figure(fig, f"F_G with onsets and peaks{', ' + others if others else ''} (thesis Fig 3.14)"))
        if hs is not None:
            fig, _ = plot_force_relation(t, f, hs, labels=(human, signal), unit=unit)
            parts.append(figure(fig, "Grasp force against the human's force (thesis Fig 3.16)", dpi=SECONDARY_DPI))
    except DataError as exc:
        notes.append(f"reaction figure not drawn: {exc}")
    rows = _json_attr(attrs, "summary", [])
    if rows:
        cols = list(rows[0])
        parts.append("<h4>Table 3.7: reactions per kind</h4>" + table(cols, (
            [findings.kind_label(str(r.get(c)), robot) if c == "kind" else r.get(c) for c in cols] for r in rows)))
    if events:
        cols = list(events)
        shown = {c: ([findings.kind_label(str(k), robot) for k in events[c]] if c == "kind" else events[c])
                 for c in cols}
        parts.append("<h4>Events</h4>" + table(cols, zip(*(shown[c] for c in cols))))

    score = _json_attr(attrs, "score", None)
    if isinstance(score, dict):
        parts.append("<h4>Against the ground truth</h4>" + table(
            ["measure", "value"], [(k, v) for k, v in score.items() if not isinstance(v, (dict, list))]))
    kinds = [findings.kind_label(str(k), robot) for k in events.get("kind", [])]
    row: dict[str, Any] = {"signal": signal, "reactions": len(kinds),
                           **{f"{k}": kinds.count(k) for k in dict.fromkeys(kinds)}}
    if isinstance(score, dict) and score.get("true") is not None:
        row.update({"true": score.get("true"), "found": score.get("matched"),
                    "max onset error (s)": score.get("onset_error_abs_max_s")})
    main, rest = parts[:1], parts[1:]
    return Rendered("".join(main), {}, notes, sentences=findings.reactions_sentences(events, attrs, score),
                    rows={"reactions": row}, more="".join(rest))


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
    pca, why = _pca_figure(str(_json_attr(attrs, "parameters", {}).get("model") or ""))
    parts.append(pca or f'<p class="muted">Fig 3.8 (PCA components per training-set size) not drawn: {esc(why)}.</p>')

    grasps = log.table("/orientation/grasps") if log.has("/orientation/grasps") else {}
    truth = log.table("/truth/orientation/grasps") if log.has("/truth/orientation/grasps") else None
    sentences, accuracy = findings.orientation_sentences(grasps, truth)
    if grasps:
        cols = list(grasps)
        shown = {c: ([f"P{int(p) + 1}" for p in grasps[c]] if c == "position" else grasps[c]) for c in cols}
        if truth is not None:
            shown["true position"] = [f"P{q + 1}" if q is not None else "–"
                                      for q in findings.truth_positions(grasps, truth)]
        parts.append("<h4>Established grasps</h4>" + table(list(shown), zip(*shown.values())))
    spans = [(float(a), float(b)) for a, b in zip(grasps.get("start", []), grasps.get("end", []))]
    more = _grip_figures(log, spans, SECONDARY_DPI)
    row = {"grasps": int(len(grasps.get("start", []))), "method": str(attrs.get("method") or ""),
           "accuracy (%)": np.nan if accuracy is None else 100 * accuracy}
    return Rendered("".join(parts), {}, sentences=sentences, rows={"orientation": row}, more=more)


def _pca_figure(model_path: str) -> tuple[str, str]:
    """Fig 3.8 from the evaluation of the model the log was predicted with; or why it is not drawn."""
    from ..io import read_tree_file
    from ..orientation.pca_sizes import find_components_by_size
    from ..plotting.orientation import plot_pca_components

    if not model_path:
        return "", "the provenance names no model file"
    if not Path(model_path).is_file():
        return "", f"the model file {model_path} is not there any more"
    try:
        found = find_components_by_size(read_tree_file(model_path, "orientation_model", "orientation model"))
    except (RobconfError, OSError) as exc:
        return "", f"{model_path} is not a readable orientation model ({exc})"
    if found is None:
        return "", f"the model {model_path} was trained without --evaluate, so it holds no components per size"
    fig, _ = plot_pca_components(*found)
    return figure(fig, f"PCA components for 95 % of the variance per training-set size, {Path(model_path).name} "
                  "(thesis Fig 3.8)", dpi=SECONDARY_DPI), ""


# --------------------------------------------------------------------------- grip
def _grip_figures(log: Log, spans: list[tuple[float, float]], dpi: int = MAIN_DPI) -> str:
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
    calibrated = log.has("/calibrated/grip/force")
    unit: str | None
    if calibrated:  # the calibrated force, N, is what a reader compares (docs/calibration.md)
        total, unit = np.asarray(log.signal("/calibrated/grip/force").values, dtype=np.float64), "N"
    else:
        total = (np.asarray(log.signal(total_path).values, dtype=np.float64) if total_path
                 else frames.sum(axis=(1, 2)))
        unit = log.signal(address).unit
    active = (np.asarray(log.signal(active_path).values, dtype=np.float64) if active_path
              else (frames > 25).sum(axis=(1, 2)).astype(float))
    picks, labels = peak_frames(t, total, spans)
    subject = log.meta.get("subject")
    parts = []
    name = Path(log.name).name
    if picks:
        fig, _ = plot_pressure_map([frames[i] for i in picks], labels, unit=log.signal(address).unit,
                                   title=f"{name}{' (subject ' + str(subject) + ')' if subject else ''}")
        which = "the peak frame of each grasp" if len(picks) > 1 else "the peak frame"
        parts.append(figure(fig, f"Pressure unrolled around the bar, {which} (thesis Fig 3.3b/3.6)", dpi=dpi))
    fig, axes = plot_grip_activity(t, total, active, spans, unit=unit)
    if calibrated:
        axes[0].set_ylabel("grip force (N)")
    draw_truth(axes, read_truth(log))
    what = "Calibrated grip force" if calibrated else "Total pressure"
    shaded = "; shaded: established grasps" if spans else ""
    parts.append(figure(fig, f"{what} and active cells{shaded} (thesis Fig 3.7)", dpi=dpi))
    return "".join(parts)


def _calibrated(log: Log, name: str) -> Rendered:
    spans = []
    if log.has("/orientation/grasps"):
        g = log.table("/orientation/grasps")
        spans = [(float(a), float(b)) for a, b in zip(g["start"], g["end"])]

    parts = [_grip_figures(log, spans)]
    group = log.group("/calibrated/grip") if log.has("/calibrated/grip") else None
    d = group.datasets if group is not None else {}
    if "force" in d:
        attrs = group.attrs if group is not None else {}
        f = np.asarray(d["force"], dtype=np.float64)
        coef = _json_attr(attrs, "force_coefficients", [])
        fit = [["force model", str(attrs.get("force_model") or "–")],
               ["coefficients a, b", ", ".join(f"{float(c):.4g}" for c in coef) or "–"],
               ["dead cells", attrs.get("dead_cells", "–")], ["hot cells", attrs.get("hot_cells", "–")]]
        parts.append("<h4>Calibration applied</h4>" + table(["quantity", "value"], fit))
        row = {"peak grip force (N)": float(np.nanmax(f)) if np.isfinite(f).any() else np.nan,
               "dead cells": attrs.get("dead_cells"), "hot cells": attrs.get("hot_cells")}
        return Rendered("".join(parts), {}, sentences=findings.calibration_sentences(d["time"], f, attrs),
                        rows={"calibration": row})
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
    rendered = Rendered("")
    renderer = RENDERERS.get(name)
    if renderer is not None:
        try:
            rendered = renderer(log, name)
        except (DataError, KeyError, ValueError, TypeError) as exc:
            rendered = Rendered("", notes=[f"figures of /{name} not drawn: {exc}"])
    rows = []
    for path, info in sorted(described.items()):
        if path == f"/{name}" or path.startswith(f"/{name}/"):
            for ds, meta in info["datasets"].items():
                rows.append([f"{path}/{ds}", "×".join(str(s) for s in meta["shape"]) or "scalar", meta["dtype"],
                             meta["unit"] or ""])
    notes = "".join(f'<p class="note">{esc(n)}</p>' for n in rendered.notes)
    more = rendered.more + ("<h4>Datasets of the group</h4>" + table(["dataset", "shape", "dtype", "unit"], rows)
                            if rows else "")
    return Rendered(notes + rendered.html, rendered.summary, rendered.notes, rendered.sentences, rendered.rows,
                    more)
