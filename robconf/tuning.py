"""``robconf tune``: search a task spec's numbers over many logs against their episodes (docs/method.md §13).

An engineer commissioning a cobot varies some numbers of its spec — any place of the spec
(:mod:`robconf.scoring.spec_paths`: ``c_thresh``, ``confidence.c_min``,
``components.path.penalties[0].zero``, ``tau`` ...) — over recordings of normal and poor
operators, and picks the candidate that never takes control from a normal operator and catches
the most episodes of misbehaviour, soonest:

- :func:`parse_vary` reads one ``PLACE=RANGE`` (a grid ``a:b:step``, a list ``a,b,c``, or a
  span ``a:b`` for a sampled search); :func:`candidates` makes the grid of every combination, or
  ``samples`` random combinations (seeded), the spec as given first (candidate 0, the baseline);
- each log is scored once per distinct set of *score* numbers (a candidate that differs only in
  ``roles:`` re-uses the confidence of another, and one that changes neither the observations,
  ``t_step`` nor ``health`` re-uses the observations), then role change and
  :func:`robconf.evaluation.evaluate` per candidate;
- logs run in the supervised batch pool (:mod:`robconf._pool`, one task per log and chunk of
  candidates); the per-log rows of each candidate are summed into its row;
- the objective is a list of the row's columns, minimised in order (``-caught`` maximises):
  by default ``false_takeovers, missed, latency_mean`` — no take-over from a normal operator
  first, then the fewest misses, then the fastest; :attr:`Tuning.front` holds the candidates
  no other beats on false take-overs, misses and latency at once (the figure's front).

:meth:`Tuning.chosen_text` writes the chosen numbers into the spec's own text with its comments
kept; :meth:`Tuning.write` leaves ``candidates.csv``, ``logs.csv`` (the chosen candidate per
log), ``front.png`` and ``<spec>-tuned.yaml`` in a folder.
"""

from __future__ import annotations

import csv
import itertools
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from .exceptions import DataError, ParameterError, RobconfError, UsageError
from .progress import ProgressCallback, no_progress
from .scoring.spec import TaskSpec, read_spec
from .scoring.spec_paths import SpecPath, check_path, parse_path, spec_data, spec_with_values, value_at

if TYPE_CHECKING:  # pragma: no cover
    import pandas

    from .log import Log

__all__ = ["Vary", "Tuning", "parse_vary", "parse_objective", "candidates", "tune", "OBJECTIVE", "ROW_COLUMNS"]

#: The default objective: minimised in this order.
OBJECTIVE = ("false_takeovers", "missed", "latency_mean")

#: The evaluation columns of a candidate's row (sums and means over its logs).
ROW_COLUMNS = ("logs", "episodes", "caught", "missed", "caught_fraction", "takeovers", "false_takeovers",
               "logs_with_false_takeovers", "latency_mean", "latency_median", "latency_max", "handback_delay_mean",
               "robot_time_in", "robot_time_out")

#: Most candidates one search may evaluate (a grid grows as the product of its ranges).
MAX_CANDIDATES = 100_000

#: Sections whose numbers change the observations (else a candidate re-uses them).
_OBSERVATION_SECTIONS = ("observations", "t_step", "health")


# --------------------------------------------------------------------------- what is varied
@dataclass(frozen=True)
class Vary:
    """One varied place and its range.

    Attributes
    ----------
    path : SpecPath
    values : tuple of float or None
        The grid or list; None for a span sampled uniformly.
    low, high : float
        The range's ends.
    text : str
        As given (``c_thresh=0.5:0.9:0.05``).
    """

    path: SpecPath
    values: tuple[float, ...] | None
    low: float
    high: float
    text: str


def _numbers(parts: Sequence[str], text: str) -> list[float]:
    try:
        nums = [float(p) for p in parts]
    except ValueError:
        nums = []
    if len(nums) != len(parts) or not all(math.isfinite(v) for v in nums):
        raise ParameterError("vary", "PLACE=a:b:step, PLACE=a,b,c or PLACE=a:b (with --samples), of numbers",
                             text, "tune")
    return nums


def parse_vary(text: str) -> Vary:
    """``"c_thresh=0.5:0.9:0.1"`` -> the place and its values (the end included when on the grid).

    Parameters
    ----------
    text : str
        ``PLACE=a:b:step`` (a grid), ``PLACE=a,b,c`` (a list) or ``PLACE=a:b`` (a span, sampled).

    Returns
    -------
    Vary

    Raises
    ------
    ParameterError
        (parameter ``vary``) Not of that form, a bad place, a non-positive step, b < a, or a
        grid of more than 10 000 values.
    """
    place, sep, rng = str(text).partition("=")
    if not sep or not place.strip() or not rng.strip():
        raise ParameterError("vary", "PLACE=a:b:step, PLACE=a,b,c or PLACE=a:b, e.g. c_thresh=0.5:0.9:0.05",
                             text, "tune")
    path = parse_path(place)
    if "," in rng:
        values = sorted(set(_numbers(rng.split(","), text)))
        return Vary(path, tuple(values), values[0], values[-1], text)
    parts = rng.split(":")
    if len(parts) not in (1, 2, 3):
        raise ParameterError("vary", "PLACE=a:b:step, PLACE=a,b,c or PLACE=a:b", text, "tune")
    nums = _numbers(parts, text)
    if len(nums) == 1:
        return Vary(path, (nums[0],), nums[0], nums[0], text)
    low, high = nums[0], nums[1]
    if high < low:
        raise ParameterError("vary", f"a range with its end at or above its start ({place}={high:g}:{low:g}?)",
                             text, "tune")
    if len(nums) == 2:
        return Vary(path, None, low, high, text)
    step = nums[2]
    if step <= 0:
        raise ParameterError("vary", "a range with a positive step", text, "tune")
    count = int(math.floor((high - low) / step + 1e-9)) + 1
    if count > 10_000:
        raise ParameterError("vary", f"a range of at most 10000 values (this one has {count})", text, "tune")
    return Vary(path, tuple(float(v) for v in np.round(low + step * np.arange(count), 12)), low, high, text)


def parse_objective(objective: str | Sequence[str]) -> tuple[str, ...]:
    """The objective's columns (``-`` before one maximises it).

    Parameters
    ----------
    objective : str or sequence of str
        ``"false_takeovers,missed,latency_mean"`` or the list of those names.

    Returns
    -------
    tuple of str

    Raises
    ------
    ParameterError
        (parameter ``objective``) Empty, or a name that is not a column of a candidate's row.
    """
    names = [p.strip() for p in objective.split(",")] if isinstance(objective, str) else [str(p).strip()
                                                                                            for p in objective]
    names = [n for n in names if n]
    if not names:
        raise ParameterError("objective", "one or more columns, e.g. false_takeovers,missed,latency_mean",
                             objective, "tune")
    for name in names:
        if name.lstrip("-") not in ROW_COLUMNS:
            raise ParameterError("objective", "columns of the candidates' rows, each optionally with - to maximise: "
                                 + ", ".join(ROW_COLUMNS), name, "tune")
    return tuple(names)


def candidates(spec: TaskSpec, vary: Sequence[Vary], *, samples: int | None = None,
               seed: int = 0) -> list[dict[SpecPath, float]]:
    """The values of every candidate: the spec as given first, then the grid or the samples.

    Parameters
    ----------
    spec : TaskSpec
    vary : sequence of Vary
    samples : int, optional
        Draw this many random combinations (each grid or list uniformly, each span uniformly
        over it, rounded to 6 significant digits) instead of the whole grid.
    seed : int
        Seed of the draws.

    Returns
    -------
    list of dict
        One ``{place: value}`` per candidate (no two alike).

    Raises
    ------
    ParameterError
        A span without ``samples``, the same place twice, a grid of more than
        :data:`MAX_CANDIDATES`, or a value the spec does not accept at its place.
    """
    names = [v.path.name for v in vary]
    if len(set(names)) != len(names):
        twice = next(n for n in names if names.count(n) > 1)
        raise ParameterError("vary", "each place once", twice, "tune")
    data = spec_data(spec)
    for v in vary:
        if v.values is None and samples is None:
            raise ParameterError("vary", "a grid a:b:step or a list a,b,c (a span a:b needs a sampled search)",
                                 v.text, "tune")
        for value in (v.values if v.values is not None else (v.low, v.high)):
            check_path(spec, v.path, value, data=data)
    base = {v.path: value_at(spec, v.path) for v in vary}
    out = [base]
    if samples is None:
        count = math.prod(len(v.values or ()) for v in vary)
        if count > MAX_CANDIDATES:
            raise ParameterError("vary", f"a grid of at most {MAX_CANDIDATES} candidates (this one has {count}; "
                                 "use larger steps or a sampled search)", " ".join(v.text for v in vary), "tune")
        combos: Any = itertools.product(*(v.values or () for v in vary))
    else:
        if isinstance(samples, bool) or not isinstance(samples, int) or not 1 <= samples <= MAX_CANDIDATES:
            raise ParameterError("samples", f"an integer from 1 to {MAX_CANDIDATES}", samples, "tune")
        rng = np.random.default_rng(seed)
        combos = ([float(rng.choice(v.values)) if v.values is not None else float(f"{rng.uniform(v.low, v.high):.6g}")
                   for v in vary] for _ in range(samples))
    seen = {tuple(base.values())}
    for combo in combos:
        key = tuple(float(c) for c in combo)
        if key not in seen:
            seen.add(key)
            out.append(dict(zip(base, key)))
    return out


# --------------------------------------------------------------------------- one log, many candidates
@dataclass(frozen=True)
class _Task:
    """A log and some candidates to evaluate on it (plain data: sent to a worker)."""

    log: int
    candidates: tuple[int, ...]


@dataclass
class _Plan:
    """What every worker shares (inherited by the forked workers, never pickled)."""

    spec: TaskSpec
    data: dict[str, Any]
    values: list[dict[SpecPath, float]]
    logs: list[Any]
    names: list[str]
    labels: dict[str, Any] | None
    within: float


def _key(values: dict[SpecPath, float], sections: Callable[[SpecPath], bool]) -> tuple:
    return tuple(sorted((p.name, v) for p, v in values.items() if sections(p)))


def _changes_observations(path: SpecPath) -> bool:
    return path.parts[0] in _OBSERVATION_SECTIONS


def _evaluate_task(plan: _Plan, task: _Task) -> dict[str, Any]:
    """Per-candidate evaluation rows of one log; a bad log is reported, not raised."""
    from ._logging import use_log_level
    from .evaluation import evaluate, truth_episodes
    from .log import Log, as_log
    from .role_change import Roles
    from .role_change.results import RolesResult
    from .scoring.confidence import compute_confidence
    from .scoring.observations import compute_observations

    item = plan.logs[task.log]
    log = item if isinstance(item, Log) else as_log(item)
    try:
        with use_log_level("ERROR"):  # a stale sensor's warning would repeat once per candidate
            episodes = plan.labels if plan.labels is not None else {log.name: truth_episodes(log)}
            observations: dict[tuple, Any] = {}
            confidence: dict[tuple, Any] = {}  # one at a time: candidates come grouped by their score numbers
            out = {}
            keys = {i: _key(plan.values[i], lambda p: p.changes_score) for i in task.candidates}
            for i in sorted(task.candidates, key=lambda i: (keys[i], i)):
                values = plan.values[i]
                score_key = keys[i]
                if score_key not in confidence:
                    confidence.clear()
                    spec = spec_with_values(plan.spec, {p: v for p, v in values.items() if p.changes_score},
                                            plan.data, keep_text=False)
                    obs_key = _key(values, _changes_observations)
                    if obs_key not in observations:
                        observations[obs_key] = compute_observations(spec.scoring_spec(), log)
                    conf = compute_confidence(spec, log, observations=observations[obs_key])
                    if len(conf.time) == 0:
                        raise DataError("no update step: the streams overlap for less than one t_step", log.name)
                    confidence[score_key] = conf
                spec = spec_with_values(plan.spec, values, plan.data, keep_text=False)
                result = cast(RolesResult, Roles(task=spec).compute(confidence[score_key]))
                ev = evaluate([result], truth=episodes, within=plan.within)
                out[i] = (ev.logs[0], ev.episodes)
        return {"rows": out}
    except RobconfError as exc:
        return {"error": (type(exc).__name__, exc.what, exc.where, exc.hint)}
    finally:
        if not isinstance(item, Log):
            log.close()


def _tasks(n_logs: int, n_candidates: int, jobs: int) -> list[_Task]:
    """One task per log, cut into chunks of candidates when there are fewer logs than workers need."""
    chunks = max(1, math.ceil(2 * jobs / max(n_logs, 1))) if jobs > 1 else 1
    size = math.ceil(n_candidates / chunks)
    return [_Task(i, tuple(range(s, min(s + size, n_candidates)))) for i in range(n_logs)
            for s in range(0, n_candidates, size)]


# --------------------------------------------------------------------------- the result
def _sort_key(row: dict[str, Any], objective: Sequence[str]) -> tuple:
    key = []
    for name in objective:
        value = row[name.lstrip("-")]
        value = math.inf if value is None or (isinstance(value, float) and math.isnan(value)) else value
        key.append(-value if name.startswith("-") and math.isfinite(value) else value)
    return tuple(key)


def _front(rows: list[dict[str, Any]]) -> list[int]:
    """Candidates no other beats on false take-overs, misses and latency at once."""
    def point(r: dict[str, Any]) -> tuple[float, float, float]:
        lat = r["latency_mean"]
        return (r["false_takeovers"], r["missed"], math.inf if lat is None or math.isnan(lat) else lat)

    pts = [point(r) for r in rows]
    front = []
    for i, p in enumerate(pts):
        if not any(all(q[j] <= p[j] for j in range(3)) and q != p for q in pts):
            front.append(i)
    return front


@dataclass
class Tuning:
    """What :func:`tune` found.

    Attributes
    ----------
    spec : TaskSpec
        The spec tuned (candidate 0 is its own values).
    vary : list of Vary
    objective : tuple of str
    rows : list of dict
        One per candidate, in candidate order: ``candidate``, each varied place, the columns
        :data:`ROW_COLUMNS`, ``rank`` (1 = chosen), ``front``.
    log_rows : list of list of dict
        Per candidate, its per-log evaluation rows (``robconf evaluate``'s columns).
    chosen : int
        The index of the chosen candidate.
    front : list of int
        The candidates on the front (see the module's docstring).
    logs : list of str
        The logs' names.
    """

    spec: TaskSpec
    vary: list[Vary]
    objective: tuple[str, ...]
    rows: list[dict[str, Any]]
    log_rows: list[list[dict[str, Any]]]
    chosen: int
    front: list[int]
    logs: list[str]
    within: float
    values: list[dict[SpecPath, float]] = field(default_factory=list, repr=False)

    @property
    def chosen_values(self) -> dict[str, float]:
        """The chosen candidate's numbers by place."""
        return {p.name: v for p, v in self.values[self.chosen].items()}

    def chosen_spec(self) -> TaskSpec:
        """The spec with the chosen numbers (validated; its text is :meth:`chosen_text`).

        Returns
        -------
        TaskSpec
        """
        return read_spec(self.chosen_text(), source=f"{self.spec.source} (tuned)")

    def chosen_text(self) -> str:
        """The spec's YAML text with the chosen numbers written in, comments kept, and a header
        saying how they were chosen.

        Returns
        -------
        str
        """
        from .scoring.spec_paths import edit_spec_text

        row = self.rows[self.chosen]
        base = self.values[0]
        changed = ", ".join(f"{p.name} {base[p]:g} -> {v:g}" for p, v in self.values[self.chosen].items()
                            if v != base[p]) or "nothing (the spec as given was best)"
        header = (
            f"Tuned by `robconf tune` on {len(self.logs)} logs: candidate {self.chosen} of {len(self.rows)}, "
            f"objective {', '.join(self.objective)}.\n"
            f"Changed: {changed}.\n"
            f"On those logs: {row['caught']}/{row['episodes']} episodes caught within {self.within:g} s, "
            f"{row['false_takeovers']} false take-overs, mean latency {_fmt(row['latency_mean'])} s.\n"
            f"Started from {self.spec.source}; its comments are kept, so those describing tuned numbers may be out of "
            "date."
        )
        text = self.spec.text if self.spec.text else _dump(self.spec)
        return edit_spec_text(text, self.values[self.chosen], header=header)

    def to_frame(self) -> pandas.DataFrame:
        """The candidates' rows as a DataFrame.

        Returns
        -------
        pandas.DataFrame
        """
        import pandas as pd  # lazy: pandas

        return pd.DataFrame(self.rows, columns=self.columns)

    @property
    def columns(self) -> list[str]:
        """The columns of a row, in order."""
        return ["candidate", *(v.path.name for v in self.vary), *ROW_COLUMNS, "rank", "front"]

    def summary(self) -> dict[str, Any]:
        """The JSON summary: logs, vary, objective, chosen, front and every row.

        Returns
        -------
        dict
        """
        return {"logs": self.logs, "vary": [v.text for v in self.vary], "objective": list(self.objective),
                "within": self.within, "candidates": len(self.rows), "chosen": self.chosen,
                "chosen_values": self.chosen_values, "chosen_row": self.rows[self.chosen], "front": self.front,
                "rows": self.rows}

    def plot(self, path: str | os.PathLike | None = None) -> tuple[Any, Any]:
        """The front: false take-overs against misses, and misses against latency (every candidate).

        Parameters
        ----------
        path : path-like, optional
            Save there (PNG, SVG or PDF by extension) and close the figure.

        Returns
        -------
        (Figure, Axes)
        """
        from .plotting import check_figure_path, save_figure  # lazy: matplotlib behind it
        from .plotting.tuning import plot_front  # lazy: matplotlib

        if path is not None:
            check_figure_path(path)
        fig, axes = plot_front(self.rows, self.front, self.chosen,
                               title=f"{self.spec.task}: {len(self.rows)} candidates on {len(self.logs)} logs")
        if path is not None:
            save_figure(fig, path)
        return fig, axes

    def write(self, folder: str | os.PathLike, *, figure: bool = True) -> dict[str, str]:
        """Write ``candidates.csv``, ``logs.csv``, ``front.png`` and ``<spec>-tuned.yaml`` into a folder.

        Parameters
        ----------
        folder : path-like
            Created if missing (its parent must exist).
        figure : bool
            Draw ``front.png``.

        Returns
        -------
        dict of str to str
            What was written, by kind.

        Raises
        ------
        UsageError
            The folder's parent does not exist, or it is a file.
        """
        from .io.files import atomic_text  # lazy: the I/O package (h5py) behind it
        from .scoring.spec_fit import write_text_atomic

        out = Path(folder)
        if out.exists() and not out.is_dir():
            raise UsageError("output is a file, not a folder", str(out), "give a folder for the tuning results")
        if not out.parent.is_dir():
            raise UsageError("the output folder's parent does not exist", str(out), "create it first")
        out.mkdir(exist_ok=True)
        stem = Path(self.spec.source or "spec").stem.split(" ")[0] or "spec"
        files = {"candidates": str(out / "candidates.csv"), "logs": str(out / "logs.csv"),
                 "spec": str(out / f"{stem}-tuned.yaml")}
        with atomic_text(files["candidates"]) as fh:
            _write_rows(fh, self.columns, self.rows)
        log_columns = list(self.log_rows[self.chosen][0]) if self.log_rows[self.chosen] else ["log"]
        with atomic_text(files["logs"]) as fh:
            _write_rows(fh, log_columns, self.log_rows[self.chosen])
        write_text_atomic(files["spec"], self.chosen_text())
        if figure:
            files["figure"] = str(out / "front.png")
            self.plot(files["figure"])
        return files


def _fmt(value: Any) -> str:
    return "-" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:.2f}"


def _write_rows(fh: Any, columns: Sequence[str], rows: Sequence[dict[str, Any]]) -> None:
    from .export import spreadsheet_safe  # lazy: the export module (its CSV-safety rule)

    writer = csv.writer(fh, lineterminator="\n")
    writer.writerow(columns)
    for row in rows:
        cells = []
        for c in columns:
            v = row.get(c)
            if isinstance(v, float):
                cells.append("" if math.isnan(v) else f"{v:.10g}")
            else:
                cells.append(spreadsheet_safe(str(v)) if isinstance(v, str) else "" if v is None else v)
        writer.writerow(cells)


def _dump(spec: TaskSpec) -> str:
    import yaml  # lazy: only for a spec built in memory, which has no text to keep

    return yaml.safe_dump(spec.model_dump(exclude_none=True), sort_keys=False, default_flow_style=None, width=110)


# --------------------------------------------------------------------------- the search
def tune(spec: TaskSpec | str | os.PathLike, logs: Sequence[str | os.PathLike | Log], *,
         vary: Sequence[str | Vary], objective: str | Sequence[str] = OBJECTIVE, samples: int | None = None,
         seed: int = 0, within: float = 5.0, truth: str | os.PathLike | None = None, jobs: int = 1,
         progress: ProgressCallback = no_progress) -> Tuning:
    """Evaluate candidate values of a spec's numbers on many logs and choose one.

    Parameters
    ----------
    spec : TaskSpec or path-like
    logs : sequence of path-like or Log
        Logs of normal and poor operators, with ``/truth`` episodes (simulated) or named in
        ``truth``. In-memory logs only with ``jobs=1``.
    vary : sequence of str or Vary
        ``PLACE=RANGE`` each (:func:`parse_vary`).
    objective : str or sequence of str
        Columns minimised in order (``-name`` maximises); default :data:`OBJECTIVE`.
    samples : int, optional
        A sampled search of this many candidates instead of the whole grid.
    seed : int
        Seed of the sampled search.
    within : float
        An episode is caught when the robot takes control within this many seconds of its start.
    truth : path-like, optional
        A labels CSV (``log, start, end, kind``) instead of each log's ``/truth``.
    jobs : int
        Worker processes (the supervised batch pool); -1 every core.
    progress : callable
        ``progress(done, total)`` in tasks (a log and a chunk of candidates).

    Returns
    -------
    Tuning

    Raises
    ------
    ParameterError
        A bad ``vary``, ``objective``, ``samples`` or ``jobs``.
    UsageError
        No logs; in-memory logs with several jobs.
    DataError
        A log that cannot be scored or evaluated (missing signals, no ``/truth``), naming it.
    SpecError
        The spec is invalid.
    """
    from ._pool import run_supervised
    from .evaluation import _overall, read_labels_csv
    from .log import Log

    spec = spec if isinstance(spec, TaskSpec) else read_spec(Path(spec))
    if not logs:
        raise UsageError("no logs to tune on", "tune", "give logs of normal and poor operators")
    if not vary:
        raise ParameterError("vary", "one or more PLACE=RANGE, e.g. c_thresh=0.5:0.9:0.05", [], "tune")
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs == 0 or jobs < -1:
        raise ParameterError("jobs", "a positive integer or -1", jobs, "tune")
    if isinstance(within, bool) or not isinstance(within, (int, float)) or not math.isfinite(within) or within <= 0:
        raise ParameterError("within", "a positive number of seconds", within, "tune")
    varies = [v if isinstance(v, Vary) else parse_vary(v) for v in vary]
    goal = parse_objective(objective)
    values = candidates(spec, varies, samples=samples, seed=seed)
    n_jobs = jobs if jobs > 0 else (os.cpu_count() or 1)
    if n_jobs > 1 and any(isinstance(item, Log) for item in logs):
        raise UsageError("logs in memory can only be tuned with jobs=1", "tune", "save them to files first")
    names = [item.name if isinstance(item, Log) else str(item) for item in logs]
    labels = read_labels_csv(truth) if truth is not None else None
    plan = _Plan(spec, spec_data(spec), values, list(logs), names, labels, float(within))
    tasks = _tasks(len(logs), len(values), n_jobs)
    done = [0]
    progress(0, len(tasks))

    def tick(i: int, result: Any) -> None:
        done[0] += 1
        progress(done[0], len(tasks))

    def work(task: _Task) -> dict[str, Any]:
        return _evaluate_task(plan, task)

    if n_jobs == 1:
        results = []
        for i, task in enumerate(tasks):
            results.append(work(task))
            tick(i, results[-1])
    else:
        results = run_supervised(work, tasks, workers=n_jobs, timeout=None, on_result=tick,
                                 on_failure=lambda task, why: {"error": ("RobconfError", f"worker {why}",
                                                                         names[task.log], None)})
    per_log: list[dict[int, tuple[dict[str, Any], list[dict[str, Any]]]]] = [{} for _ in logs]
    for task, result in zip(tasks, results):
        if "error" in result:
            kind, what, where, hint = result["error"]
            cls = UsageError if kind in ("UsageError", "SpecError", "ParameterError") else DataError
            raise cls(what, where or names[task.log], hint)
        per_log[task.log].update(result["rows"])
    rows, log_rows = [], []
    for i, vals in enumerate(values):
        lrows = [per_log[j][i][0] for j in range(len(logs))]
        erows = [e for j in range(len(logs)) for e in per_log[j][i][1]]
        overall = _overall(lrows, erows)
        rows.append({"candidate": i, **{p.name: v for p, v in vals.items()},
                     **{c: overall[c] for c in ROW_COLUMNS}})
        log_rows.append(lrows)
    order = sorted(range(len(rows)), key=lambda i: (_sort_key(rows[i], goal), i))
    for rank, i in enumerate(order, 1):
        rows[i]["rank"] = rank
    front = _front(rows)
    for i, row in enumerate(rows):
        row["front"] = i in front
    return Tuning(spec, varies, goal, rows, log_rows, order[0], front, names, float(within), values)
