"""One row of metrics per log, from whatever results the log holds (docs/method.md §12).

Each family of metrics reads one result through that result's own reader
(:meth:`ConfidenceResult.from_log`, :meth:`RolesResult.from_log`, the ``/reactions`` table and
its Table 3.7 summary), so a metric is exactly what ``score``, ``roles`` and ``detect-reactions``
report for the log. A family whose result is missing gives NaN for its metrics and a note
naming what is missing; it never stops the study.
"""

from __future__ import annotations

import hashlib
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .._version import __version__

if TYPE_CHECKING:  # pragma: no cover
    from ..log import Log

__all__ = ["log_metrics", "file_sha256", "CURVE_POINTS", "TAKEOVER_WITHIN", "TRUTH_EVENTS", "METRIC_FAMILIES"]

#: Points of the normalised time axis (0..1) on which each log's confidence curve is kept.
CURVE_POINTS = 101
#: A take-over counts for a truth event when it comes between the event's start and this many
#: seconds after its end (a robot that reacts after the human recovered did not catch it).
TAKEOVER_WITHIN = 5.0
#: The ``/truth`` tables whose rows are episodes the robot should take control in.
TRUTH_EVENTS = ("/truth/misbehaviour", "/truth/stray")
#: Metric family -> the result it needs (named in the note when missing).
METRIC_FAMILIES = {
    "confidence": "/confidence (run robconf score)",
    "roles": "/roles (run robconf roles)",
    "takeover": "/truth episodes and /roles",
    "reactions": "/reactions (run robconf detect-reactions)",
    "orientation": "/orientation and /truth/orientation",
}
_NAN = math.nan


def file_sha256(path: str | os.PathLike, chunk: int = 1 << 20) -> str:
    """The SHA-256 of a file's bytes (the provenance of a metrics row).

    Parameters
    ----------
    path : path-like
    chunk : int
        Bytes read at a time.

    Returns
    -------
    str
        Hex digest.
    """
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while block := f.read(chunk):
            h.update(block)
    return h.hexdigest()


def _union_seconds(starts: np.ndarray, ends: np.ndarray) -> float:
    """Length of the union of the spans [start, end] (stale spans of several signals overlap)."""
    total, reach = 0.0, -math.inf
    for a, b in sorted(zip(np.asarray(starts, float), np.asarray(ends, float))):
        if b <= reach:
            continue
        total += b - max(a, reach)
        reach = b
    return float(total)


def _confidence(log: Log, row: dict[str, Any], notes: list[str]) -> np.ndarray | None:
    from ..scoring.confidence import ConfidenceResult  # lazy: the spec language

    result = ConfidenceResult.from_log(log)
    s = result.summary()
    row["mean_C"], row["min_C"], row["final_C"] = s["mean_C"], s["min_C"], s.get("final_C", _NAN)
    for thr, below in s["below"].items():
        row[f"below_{thr}_s"] = below["seconds"]
    row["drops"] = len(s["drops"])
    row["drop_s"] = float(sum(d["duration_s"] for d in s["drops"]))
    for name in result.components:
        row[f"drops_by_{name}"] = sum(name in d["components"] for d in s["drops"])
    h = result.health
    row["stale_s"] = _union_seconds(h["start"], h["end"]) if len(h.get("start", ())) else 0.0
    row["stale_spans"] = int(len(h.get("start", ())))
    if len(result.C) < 2:
        notes.append("confidence has fewer than 2 steps: no curve")
        return None
    u = (result.time - result.time[0]) / (result.time[-1] - result.time[0])
    return np.interp(np.linspace(0.0, 1.0, CURVE_POINTS), u, result.C)


def _roles(log: Log, row: dict[str, Any]) -> list[float]:
    from ..role_change.results import RolesResult  # lazy: role change sits above the reader

    s = RolesResult.from_log(log).summary()
    to = [c["to"] for c in s["changes"]]
    row["role_changes"] = len(to)
    row["takeovers"] = to.count("robot")
    row["handbacks"] = to.count("human")
    row["robot_time_s"] = float(s["robot_time_s"])
    return [c["time"] for c in s["changes"] if c["to"] == "robot"]


def _takeover(log: Log, takeovers: list[float] | None, row: dict[str, Any], notes: list[str]) -> None:
    source = next((p for p in TRUTH_EVENTS if log.has(p)), None)
    if source is None:
        notes.append("takeover: no /truth episodes (" + " or ".join(TRUTH_EVENTS) + ")")
        return
    if takeovers is None:
        notes.append("takeover: no /roles")
        return
    table = log.table(source)
    starts, ends = np.asarray(table["start"], float), np.asarray(table["end"], float)
    times = np.asarray(takeovers, float)
    latencies, used = [], np.zeros(len(times), bool)
    for a, b in zip(starts, ends):
        hit = np.flatnonzero((times >= a) & (times <= b + TAKEOVER_WITHIN))
        if len(hit):
            latencies.append(times[hit[0]] - a)
        used |= (times >= a) & (times <= b + TAKEOVER_WITHIN)
    row["truth_events"] = int(len(starts))
    row["truth_caught"] = len(latencies)
    row["false_takeovers"] = int((~used).sum())
    row["takeover_latency_s"] = float(np.mean(latencies)) if latencies else _NAN


def _reactions(log: Log, row: dict[str, Any]) -> None:
    from ..reactions.table import summarize_reactions  # lazy: the reactions domain

    for kind in summarize_reactions(log.table("/reactions")):
        k = kind["kind"]
        row[f"reactions_{k}"] = kind["count"]
        row[f"reactions_{k}_increase"] = kind["increase_mean"]
        row[f"reactions_{k}_latency"] = kind["latency_mean"]


def _orientation(log: Log, row: dict[str, Any], notes: list[str]) -> None:
    if not log.has("/truth/orientation/position"):
        notes.append("orientation: no true positions (/truth/orientation/position)")
        return
    pred = log.group("/orientation").datasets
    truth = log.group("/truth/orientation").datasets
    grip_time = log.reader.stream_time("grip")
    position = np.asarray(truth["position"])
    keep = position >= 0
    if "phase" in truth:  # only established grasps carry a position the model can know
        keep &= np.asarray(truth["phase"]) == 3
    t_pred = np.asarray(pred["time"], float)
    index = np.clip(np.searchsorted(grip_time, t_pred), 0, len(grip_time) - 1)
    sel = keep[index]
    if not sel.any():
        notes.append("orientation: no established grasp to score")
        return
    row["orientation_frames"] = int(sel.sum())
    row["orientation_accuracy"] = float(np.mean(np.asarray(pred["position"])[sel] == position[index][sel]))


def log_metrics(log: Log, *, path: str | os.PathLike | None = None) -> tuple[dict[str, Any], list[str],
                                                                                 np.ndarray | None]:
    """Every metric of one log that its results allow.

    Parameters
    ----------
    log : Log
        An open log.
    path : path-like, optional
        The file (hashed for the provenance columns); default the log's own path.

    Returns
    -------
    row : dict
        Provenance (``path``, ``sha256``, ``robconf_version``), ``duration_s`` and the metrics;
        a family whose result is missing is absent here (NaN in the table) and named in ``notes``.
    notes : list of str
        One line per family that could not be computed, naming what it needs.
    curve : ndarray or None
        C on :data:`CURVE_POINTS` points of normalised time (None without ``/confidence``).
    """
    file = Path(path) if path is not None else log.path
    row: dict[str, Any] = {"path": str(file) if file else log.name,
                           "sha256": file_sha256(file) if file else "",
                           "robconf_version": __version__}
    r = log.reader
    spans = [(float(t[0]), float(t[-1])) for t in (r.stream_time(s) for s in r.streams) if len(t)]
    row["duration_s"] = max(b for _, b in spans) - min(a for a, _ in spans) if spans else _NAN
    notes: list[str] = []
    curve = takeovers = None
    if log.has("/confidence"):
        curve = _confidence(log, row, notes)
    else:
        notes.append(f"confidence: no {METRIC_FAMILIES['confidence']}")
    if log.has("/roles"):
        takeovers = _roles(log, row)
    else:
        notes.append(f"roles: no {METRIC_FAMILIES['roles']}")
    _takeover(log, takeovers, row, notes)
    if log.has("/reactions"):
        _reactions(log, row)
    else:
        notes.append(f"reactions: no {METRIC_FAMILIES['reactions']}")
    if log.has("/orientation"):
        _orientation(log, row, notes)
    else:
        notes.append("orientation: no /orientation (run robconf predict-orientation)")
    return row, notes, curve

