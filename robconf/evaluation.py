"""Role changes against the truth: what a commissioning engineer must show (docs/method.md §13).

:func:`evaluate` takes logs written by ``robconf roles`` (or :class:`~robconf.role_change.results.RolesResult`
objects) and their *episodes* — the spans where the robot should take control — from ``/truth``
(simulated logs) or from a labels CSV (``log, start, end, kind``), and counts per log and overall:

- an episode is *caught* when the robot leads at some time in ``[start, start + within]``
  (a take-over in that span, or control already with the robot at its start); its *latency* is
  that time minus ``start`` (0 when the robot already led) and its *hand-back delay* the first
  hand-back after the episode's end (or during it: then negative) minus ``end``;
- a take-over is *false* when it falls in no episode's ``[start, max(end, start + within)]``;
- robot-control time (each grid step held until the next, as ``roles`` counts it) is split into
  the time inside the union of the episodes and outside it.

Episodes in ``/truth`` (one reader for every simulator): ``misbehaviour`` (case studies),
``stray`` (role-change) and ``faults`` (``--fault`` spans; a clock drift has no span and is not an
episode). ``lapses`` are not episodes: every operator has them and a take-over there is false.
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .exceptions import DataError, UsageError
from .role_change.kernels import ROBOT

if TYPE_CHECKING:  # pragma: no cover
    import pandas

    from .log import Log
    from .role_change.results import RolesResult

__all__ = ["EPISODE_TABLES", "Episodes", "Evaluation", "evaluate", "truth_episodes", "read_labels_csv"]

#: ``/truth`` tables that hold episodes, and the kind given to rows without a ``kind`` column
EPISODE_TABLES: dict[str, str] = {"misbehaviour": "misbehaviour", "stray": "stray", "faults": "fault"}

#: per-log columns, in order
LOG_COLUMNS = ("log", "subject", "episodes", "caught", "missed", "takeovers", "false_takeovers", "handbacks",
               "latency_mean", "latency_max", "handback_delay_mean", "robot_time_in", "robot_time_out",
               "duration")
#: per-episode columns, in order
EPISODE_COLUMNS = ("log", "source", "kind", "start", "end", "caught", "latency", "handback_delay")


@dataclass
class Episodes:
    """Spans where the robot should take control, of one log.

    Parameters
    ----------
    start, end : ndarray (E,)
        Seconds on the log's time axis.
    kind : ndarray of str (E,)
        What happens (``singular_pose``, ``stray``, ``frozen robot/operator_force`` ...).
    source : ndarray of str (E,)
        Where the row came from (``misbehaviour``, ``stray``, ``faults``, ``labels``).
    """

    start: np.ndarray
    end: np.ndarray
    kind: np.ndarray
    source: np.ndarray

    def __len__(self) -> int:
        return len(self.start)


def _episodes(start: Any, end: Any, kind: Any, source: str) -> Episodes:
    start = np.asarray(start, dtype=np.float64)
    return Episodes(start, np.asarray(end, dtype=np.float64), np.asarray(kind, dtype=object).astype(str),
                    np.full(len(start), source, dtype=object).astype(str))


def _concat(parts: Sequence[Episodes]) -> Episodes:
    if not parts:
        return _episodes([], [], [], "")
    out = Episodes(*(np.concatenate([getattr(p, f) for p in parts]) for f in ("start", "end", "kind", "source")))
    order = np.argsort(out.start, kind="stable")
    return Episodes(out.start[order], out.end[order], out.kind[order], out.source[order])


def truth_episodes(log: Log) -> Episodes:
    """The episodes a simulator wrote under ``/truth`` (see :data:`EPISODE_TABLES`).

    Parameters
    ----------
    log : Log
        A simulated log (or one derived from it by ``score``/``roles``).

    Returns
    -------
    Episodes
        Sorted by start; empty for a normal operator without faults.

    Raises
    ------
    DataError
        The log has no ``/truth`` episode table (give a labels CSV instead).
    """
    parts = []
    for name, default_kind in EPISODE_TABLES.items():
        path = f"/truth/{name}"
        if not log.has(path):
            continue
        t = log.table(path)
        start, end = np.asarray(t.get("start", []), dtype=np.float64), np.asarray(t.get("end", []), dtype=np.float64)
        if name == "faults":
            kind = [f"{k} {s}" for k, s in zip(t["kind"], t["signal"], strict=True)]
        else:
            kind = list(t["kind"]) if "kind" in t else [default_kind] * len(start)
        span = np.isfinite(start) & np.isfinite(end)  # a clock drift has no span
        parts.append(_episodes(start[span], end[span], np.asarray(kind, dtype=object)[span], name))
    if not parts:
        raise DataError("log has no /truth episodes", f"{log.name}:/truth",
                        "tables: " + ", ".join(EPISODE_TABLES) + "; or give labels (--truth labels.csv)")
    return _concat(parts)


def read_labels_csv(path: str | os.PathLike) -> dict[str, Episodes]:
    """A user's own episode labels: a CSV with columns ``log``, ``start``, ``end``, ``kind``.

    ``log`` names a log by its file name or its path as given; ``start`` and ``end`` are seconds
    on that log's time axis (finite, ``end`` ≥ ``start``); ``kind`` may be left out (``labelled``).
    Other columns are ignored.

    Parameters
    ----------
    path : path-like
        The CSV file.

    Returns
    -------
    dict of str to Episodes
        The episodes of each named log.

    Raises
    ------
    UsageError
        The file does not exist.
    DataError
        A missing column, an empty log name, a start or end that is not a number, end before start.
    """
    where = str(path)
    if not Path(path).is_file():
        raise UsageError("labels CSV does not exist", where, "give a CSV with columns log,start,end,kind")
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            reader = csv.DictReader(fh)
            rows = list(reader)
            header = [h.strip() for h in reader.fieldnames or []]
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise DataError(f"cannot read the labels CSV: {exc}", where) from None
    missing = [c for c in ("log", "start", "end") if c not in header]
    if missing:
        raise DataError(f"labels CSV has no {missing[0]!r} column", where,
                        "the first line names the columns: log,start,end,kind")
    by_log: dict[str, list[tuple[float, float, str]]] = {}
    for line, row in enumerate(rows, start=2):
        cell = {k.strip(): (v or "").strip() for k, v in row.items() if k is not None}
        values = []
        for col in ("start", "end"):
            try:
                value = float(cell[col])
            except ValueError:
                value = math.nan
            if not math.isfinite(value):
                raise DataError(f"labels CSV line {line}: {col} {cell[col]!r} is not a number of seconds", where)
            values.append(value)
        if values[1] < values[0]:
            raise DataError(f"labels CSV line {line}: end {values[1]:g} is before start {values[0]:g}", where)
        if not cell["log"]:
            raise DataError(f"labels CSV line {line}: empty log name", where)
        by_log.setdefault(cell["log"], []).append((values[0], values[1], cell.get("kind") or "labelled"))
    return {name: _concat([_episodes([s[0] for s in spans], [s[1] for s in spans], [s[2] for s in spans], "labels")])
            for name, spans in by_log.items()}


@dataclass
class _Roles:
    """What the evaluation needs of one ``/roles``: the grid, the leader and the change points."""

    name: str
    subject: str
    time: np.ndarray
    leader: np.ndarray
    t_step: float
    change_time: np.ndarray
    change_to: np.ndarray
    log: Log | None


def _roles_of_log(log: Log) -> _Roles:
    if not log.has("/roles/leader"):
        raise DataError("log has no /roles group", f"{log.name}:/roles",
                        f"run robconf roles {log.name} -o roles.h5 first")
    d = log.group("/roles").datasets
    time = np.asarray(d["time"], dtype=np.float64)
    changes = log.table("/roles/changes") if log.has("/roles/changes") else {}
    return _Roles(log.name, str(log.meta.get("subject", "")), time, np.asarray(d["leader"]),
                  _grid_step(time), np.asarray(changes.get("time", []), dtype=np.float64),
                  np.asarray(changes.get("to", []), dtype=object).astype(str), log)


def _roles_of_result(result: RolesResult) -> _Roles:
    s, ch = result.series, result.changes.columns
    log = result.log
    name = log.name if log is not None else result.confidence.where.rsplit(":/", 1)[0]
    subject = str(log.meta.get("subject", "")) if log is not None else ""
    return _Roles(name, subject, np.asarray(s.time, dtype=np.float64), np.asarray(s.leader),
                  _grid_step(s.time),
                  np.asarray(ch.get("time", []), dtype=np.float64),
                  np.asarray(ch.get("to", []), dtype=object).astype(str), log)


def _grid_step(time: np.ndarray) -> float:
    return float(np.median(np.diff(time))) if len(time) > 1 else 0.0


def _evaluate_one(r: _Roles, episodes: Episodes, within: float) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    takeovers = r.change_time[r.change_to == "robot"]
    handbacks = r.change_time[r.change_to == "human"]
    rows = []
    for start, end, kind, source in zip(episodes.start, episodes.end, episodes.kind, episodes.source, strict=True):
        before = r.change_time <= start
        leads_at_start = bool(before.any() and r.change_to[before][-1] == "robot")
        later = takeovers[(takeovers >= start) & (takeovers <= start + within + 1e-9)]
        latency = 0.0 if leads_at_start else (float(later[0] - start) if len(later) else math.nan)
        caught = math.isfinite(latency)
        delay = math.nan
        if caught:
            back = handbacks[handbacks > start + latency]
            delay = float(back[0] - end) if len(back) else math.nan
        rows.append({"log": r.name, "source": source, "kind": kind, "start": float(start), "end": float(end),
                     "caught": caught, "latency": latency, "handback_delay": delay})
    attributed = np.zeros(len(takeovers), dtype=bool)
    for start, end in zip(episodes.start, episodes.end, strict=True):
        attributed |= (takeovers >= start) & (takeovers <= max(end, start + within) + 1e-9)
    dt = np.diff(r.time, append=r.time[-1] + r.t_step) if len(r.time) else np.zeros(0)
    robot = r.leader == ROBOT
    inside = np.zeros(len(r.time), dtype=bool)
    for start, end in zip(episodes.start, episodes.end, strict=True):
        inside |= (r.time >= start) & (r.time < end)
    latencies = [e["latency"] for e in rows if e["caught"]]
    delays = [e["handback_delay"] for e in rows if math.isfinite(e["handback_delay"])]
    caught_n = sum(e["caught"] for e in rows)
    row = {
        "log": r.name, "subject": r.subject, "episodes": len(rows), "caught": caught_n, "missed": len(rows) - caught_n,
        "takeovers": len(takeovers), "false_takeovers": int((~attributed).sum()), "handbacks": len(handbacks),
        "latency_mean": float(np.mean(latencies)) if latencies else math.nan,
        "latency_max": float(np.max(latencies)) if latencies else math.nan,
        "handback_delay_mean": float(np.mean(delays)) if delays else math.nan,
        "robot_time_in": float(dt[robot & inside].sum()), "robot_time_out": float(dt[robot & ~inside].sum()),
        "duration": float(dt.sum()),
    }
    return row, rows


@dataclass
class Evaluation:
    """Role changes against episodes, per log, per episode and overall.

    Attributes
    ----------
    logs : list of dict
        One row per log (:data:`LOG_COLUMNS`).
    episodes : list of dict
        One row per episode (:data:`EPISODE_COLUMNS`).
    overall : dict
        Totals over the logs: counts summed, ``caught_fraction``, ``logs_with_false_takeovers``,
        latency mean/median/max over the caught episodes, robot time in and out.
    within : float
        The catch window, s.
    """

    logs: list[dict[str, Any]]
    episodes: list[dict[str, Any]]
    overall: dict[str, Any]
    within: float
    _series: list[_Roles] = field(default_factory=list, repr=False)

    def to_frame(self, per: str = "log") -> pandas.DataFrame:
        """The table as a DataFrame.

        Parameters
        ----------
        per : {"log", "episode"}
            One row per log, or one row per episode.

        Returns
        -------
        pandas.DataFrame
        """
        import pandas as pd  # lazy: pandas

        if per not in ("log", "episode"):
            raise UsageError(f"per must be 'log' or 'episode', got {per!r}", "Evaluation.to_frame")
        columns = LOG_COLUMNS if per == "log" else EPISODE_COLUMNS
        return pd.DataFrame(self.logs if per == "log" else self.episodes, columns=list(columns))

    def to_csv(self, path: str | os.PathLike, per: str = "log") -> None:
        """Write the table as CSV (atomically; a file the command read is refused).

        Parameters
        ----------
        path : path-like
            The CSV file.
        per : {"log", "episode"}
            One row per log, or one row per episode.
        """
        from .export import spreadsheet_safe  # lazy: the export module (its CSV-safety rule)
        from .io.files import atomic_path  # lazy: the I/O package (h5py) behind it

        if per not in ("log", "episode"):
            raise UsageError(f"per must be 'log' or 'episode', got {per!r}", "Evaluation.to_csv")
        columns = LOG_COLUMNS if per == "log" else EPISODE_COLUMNS
        with atomic_path(path) as tmp, open(tmp, "w", newline="", encoding="utf-8") as fh:
            writer = csv.writer(fh)
            writer.writerow(columns)
            for row in self.logs if per == "log" else self.episodes:
                writer.writerow(["" if isinstance(row[c], float) and math.isnan(row[c])
                                 else spreadsheet_safe(row[c]) if isinstance(row[c], str) else row[c]
                                 for c in columns])

    def summary(self) -> dict[str, Any]:
        """The JSON summary: ``within``, ``overall``, ``logs`` and ``episodes``.

        Returns
        -------
        dict
        """
        return {"within": self.within, "overall": self.overall, "logs": self.logs, "episodes": self.episodes}

    def plot(self, path: str | os.PathLike | None = None, **kwargs: Any) -> tuple[Any, Any]:
        """One timeline per log: episodes, robot control, take-overs (false ones marked).

        Parameters
        ----------
        path : path-like, optional
            Save the figure there (PNG, SVG or PDF by extension) and close it.
        **kwargs
            Passed to :func:`robconf.plotting.evaluation.plot_evaluation`.

        Returns
        -------
        (Figure, Axes)
        """
        from .plotting import check_figure_path, save_figure  # lazy: matplotlib behind it
        from .plotting.evaluation import plot_evaluation  # lazy: matplotlib

        if path is not None:
            check_figure_path(path)
        by_log: dict[str, list[dict[str, Any]]] = {}
        for e in self.episodes:
            by_log.setdefault(e["log"], []).append(e)
        timelines = [{
            "name": Path(r.name).name, "time": r.time, "robot": r.leader == ROBOT,
            "takeovers": r.change_time[r.change_to == "robot"],
            "episodes": [(e["start"], e["end"], e["caught"]) for e in by_log.get(r.name, [])],
        } for r in self._series]
        fig, ax = plot_evaluation(timelines, self.within, **kwargs)
        if path is not None:
            save_figure(fig, path)
        return fig, ax


def _overall(logs: list[dict[str, Any]], episodes: list[dict[str, Any]]) -> dict[str, Any]:
    lat = np.array([e["latency"] for e in episodes if e["caught"]], dtype=np.float64)
    delays = np.array([e["handback_delay"] for e in episodes if math.isfinite(e["handback_delay"])])
    total = {k: int(sum(row[k] for row in logs))
             for k in ("episodes", "caught", "missed", "takeovers", "false_takeovers", "handbacks")}
    return {
        "logs": len(logs), **total,
        "caught_fraction": total["caught"] / total["episodes"] if total["episodes"] else math.nan,
        "logs_with_false_takeovers": sum(row["false_takeovers"] > 0 for row in logs),
        "latency_mean": float(lat.mean()) if len(lat) else math.nan,
        "latency_median": float(np.median(lat)) if len(lat) else math.nan,
        "latency_max": float(lat.max()) if len(lat) else math.nan,
        "handback_delay_mean": float(delays.mean()) if len(delays) else math.nan,
        "robot_time_in": float(sum(row["robot_time_in"] for row in logs)),
        "robot_time_out": float(sum(row["robot_time_out"] for row in logs)),
    }


def _labels_for(name: str, labels: dict[str, Episodes]) -> Episodes:
    for key in (name, Path(name).name):
        if key in labels:
            return labels[key]
    return _concat([])


def evaluate(logs_or_results: Sequence[Log | RolesResult | str | os.PathLike],
             truth: str | os.PathLike | dict[str, Episodes] | None = None, within: float = 5.0) -> Evaluation:
    """Evaluate role changes against the episodes of ``/truth`` or of a labels CSV.

    Parameters
    ----------
    logs_or_results : sequence of Log, RolesResult or path-like
        Logs with a ``/roles`` group (``robconf roles`` output) or role-change results.
    truth : path-like or dict, optional
        A labels CSV (:func:`read_labels_csv`) or its parsed form; None: each log's ``/truth``.
        With labels, a log no row names has no episodes (every take-over in it is false).
    within : float
        An episode is caught when the robot leads within this many seconds of its start.

    Returns
    -------
    Evaluation
        Per-log and per-episode rows, and the totals.

    Raises
    ------
    UsageError
        No logs, ``within`` not a positive number, a labels CSV that does not exist.
    DataError
        A log without ``/roles`` or (without labels) without ``/truth`` episodes; labels that
        name none of the logs; a bad labels CSV.
    """
    from .log import Log, as_log  # lazy: log imports base, which loads the step registry
    from .role_change.results import RolesResult  # lazy: the role-change result and its readers

    if not logs_or_results:
        raise UsageError("no logs to evaluate", "evaluate", "give logs written by robconf roles")
    if isinstance(within, bool) or not isinstance(within, (int, float)) or not math.isfinite(within) or within <= 0:
        raise UsageError(f"within must be a positive number of seconds, got {within!r}", "evaluate")
    labels = read_labels_csv(truth) if isinstance(truth, (str, os.PathLike)) else truth
    series: list[_Roles] = []
    episodes: list[Episodes] = []
    for item in logs_or_results:
        opened = None
        if isinstance(item, RolesResult):
            r = _roles_of_result(item)
        else:
            log = item if isinstance(item, Log) else as_log(item)
            opened = None if isinstance(item, Log) else log
            try:
                r = _roles_of_log(log)
            except BaseException:
                if opened is not None:
                    opened.close()
                raise
        try:
            if labels is not None:
                episodes.append(_labels_for(r.name, labels))
            elif r.log is None:
                raise DataError("role-change result carries no log to read /truth from", r.name,
                                "give labels (truth=labels.csv) or a RolesResult with its log")
            else:
                episodes.append(truth_episodes(r.log))
        finally:
            if opened is not None:
                opened.close()
                r.log = None
        series.append(r)
    if labels is not None and labels and not any(
            r.name in labels or Path(r.name).name in labels for r in series):
        raise DataError("labels name none of the logs", str(truth) if not isinstance(truth, dict) else "labels",
                        "the log column holds each log's file name, e.g. " + Path(series[0].name).name)
    log_rows, episode_rows = [], []
    for r, ep in zip(series, episodes, strict=True):
        row, rows = _evaluate_one(r, ep, float(within))
        log_rows.append(row)
        episode_rows.extend(rows)
    return Evaluation(log_rows, episode_rows, _overall(log_rows, episode_rows), float(within), series)
