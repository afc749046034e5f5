"""``robconf study``: from many logs to a study's tables, tests and figures (docs/method.md §12).

Per log one row of metrics (:mod:`.metrics`), the design from ``/meta`` or a CSV
(:mod:`.design`), per-group summaries and comparisons (:mod:`.stats`), figures
(:mod:`.figures`). ``robconf.study(logs, design=..., by=...)`` returns a :class:`Study`.
(A package named ``study`` would shadow the public function ``robconf.study``.)
"""

from __future__ import annotations

import json
import math
import os
import shutil
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .._version import __version__
from ..exceptions import DataError, RobconfError, UsageError
from .design import DESIGN_COLUMNS, design_from_meta, match_design, read_design
from .metrics import CURVE_POINTS, log_metrics

if TYPE_CHECKING:  # pragma: no cover
    import pandas

__all__ = ["Study", "study", "PROVENANCE", "STUDY_FILES"]

#: Columns of the metrics table that are not metrics.
PROVENANCE = ("path", "sha256", "robconf_version")
#: What :meth:`Study.save` writes (figures under ``figures/``).
STUDY_FILES = ("metrics.parquet", "metrics.csv", "groups.csv", "comparisons.csv", "reactions.csv", "curves.csv",
               "study.json")
_REACTION_KINDS = ("unexpected", "human_initiated", "unknown")


def _task(path: str) -> dict[str, Any]:
    """Metrics of one log (run in the pool's workers): never raises, an error is a field."""
    from ..log import read_log  # lazy: the log layer loads the step registry

    try:
        with read_log(path) as log:
            row, notes, curve = log_metrics(log, path=path)
            meta = design_from_meta(log.meta)
        return {"row": row, "notes": notes, "curve": None if curve is None else curve.tolist(), "meta": meta}
    except RobconfError as exc:
        return {"error": str(exc), "exit_code": exc.exit_code}
    except (OSError, ValueError, KeyError) as exc:  # a file that changed under us, a malformed result group
        return {"error": f"{path}: cannot compute its metrics ({type(exc).__name__}: {exc})", "exit_code": 3}


def _run(paths: list[str], jobs: int, timeout: float | None) -> list[dict[str, Any]]:
    if jobs <= 1:
        return [_task(p) for p in paths]
    from .._pool import run_supervised  # lazy: processes only for --jobs > 1

    def failed(path: str, reason: str) -> dict[str, Any]:
        return {"error": f"{path}: metrics worker {reason}", "exit_code": 3}

    return run_supervised(_task, paths, workers=jobs, timeout=timeout, on_failure=failed)


@dataclass
class Study:
    """A study: one row of metrics per log, its design, and what is derived from them.

    Attributes
    ----------
    metrics : pandas.DataFrame
        One row per log: the provenance (``path``, ``sha256``, ``robconf_version``), the design
        columns, ``duration_s`` and every metric (NaN where the log lacks the result).
    by : list of str
        The grouping columns; :meth:`compare` compares the levels of the last one within
        each combination of the others.
    curves : ndarray (n_logs, CURVE_POINTS)
        C of each log over normalised time (NaN rows for logs without confidence).
    notes : list of str
        Every metric that could not be computed, and why; comparisons not made.
    paired : bool or None
        None: pair by subject when both groups hold the same subjects; True/False forces it.
    """

    metrics: pandas.DataFrame
    by: list[str]
    curves: np.ndarray
    notes: list[str] = field(default_factory=list)
    paired: bool | None = None
    design_columns: list[str] = field(init=False)
    metric_names: list[str] = field(init=False)

    def __post_init__(self) -> None:
        m = self.metrics
        first = list(m.columns).index("duration_s")
        self.design_columns = list(m.columns[len(PROVENANCE):first])
        self.metric_names = [c for c in m.columns[first:] if m[c].dtype.kind in "fiub"]

    @property
    def group_labels(self) -> list[str]:
        """Each log's group (the ``by`` values joined by `` / ``)."""
        return [" / ".join(str(v) for v in row) for row in self.metrics[self.by].itertuples(index=False)]

    def groups(self) -> pandas.DataFrame:
        """Per metric and group: n, mean ± SD, median [IQR] (:func:`robconf.studies.stats.group_table`)."""
        from .stats import group_table

        return group_table(self.metrics, self.by, self.metric_names)

    def compare(self) -> pandas.DataFrame:
        """Between the groups of the last ``by`` column: Welch t and Mann–Whitney U (independent) or
        paired t and Wilcoxon signed-rank (the same subjects in both), Hedges g and Cliff's δ,
        Holm over the metrics; see :func:`robconf.studies.stats.compare_groups`."""
        from .stats import compare_groups

        table, notes = compare_groups(self.metrics, self.by, self.metric_names, self.paired)
        self.notes.extend(n for n in notes if n not in self.notes)
        return table

    def reactions(self) -> pandas.DataFrame:
        """Thesis Table 3.7 across subjects: per group and kind, mean ± SD over logs of the count,
        the mean increase and the mean latency (only logs with ``/reactions``)."""
        import pandas as pd  # lazy: pandas is heavy

        m, rows = self.metrics, []
        labels = np.asarray(self.group_labels, dtype=object)
        for label in sorted(set(labels), key=str):
            sel = labels == label
            for kind in _REACTION_KINDS:
                col = f"reactions_{kind}"
                if col not in m:
                    continue
                row: dict[str, Any] = {"group": label, "kind": kind,
                                       "logs": int(np.isfinite(m.loc[sel, col].to_numpy(float)).sum())}
                for name, c in (("count", col), ("increase", f"{col}_increase"), ("latency", f"{col}_latency")):
                    v = m.loc[sel, c].to_numpy(float)
                    v = v[np.isfinite(v)]
                    row[f"{name}_mean"] = float(np.mean(v)) if len(v) else math.nan
                    row[f"{name}_sd"] = float(np.std(v, ddof=1)) if len(v) > 1 else math.nan
                rows.append(row)
        return pd.DataFrame(rows, columns=["group", "kind", "logs", "count_mean", "count_sd", "increase_mean",
                                           "increase_sd", "latency_mean", "latency_sd"])

    def confidence_curves(self) -> pandas.DataFrame:
        """Per group, C over normalised time: n, mean and the 95 % confidence band of the mean (t)."""
        import pandas as pd  # lazy: pandas is heavy
        from scipy import stats  # lazy: scipy.stats is slow to import

        labels = np.asarray(self.group_labels, dtype=object)
        u = np.linspace(0.0, 1.0, CURVE_POINTS)
        frames = []
        for label in sorted(set(labels), key=str):
            c = self.curves[labels == label]
            c = c[np.isfinite(c).all(axis=1)]
            if not len(c):
                continue
            mean = c.mean(axis=0)
            half = (stats.t.ppf(0.975, len(c) - 1) * c.std(axis=0, ddof=1) / math.sqrt(len(c))
                    if len(c) > 1 else np.full(len(u), math.nan))
            frames.append(pd.DataFrame({"group": label, "u": u, "n": len(c), "mean": mean, "lo": mean - half,
                                        "hi": mean + half}))
        return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(
            columns=["group", "u", "n", "mean", "lo", "hi"])

    def plot(self, kind: str = "metrics", **kwargs: Any) -> tuple[Any, Any]:
        """A study figure: ``"metrics"`` (strip + box per metric by group), ``"confidence"`` (C over
        normalised time per group) or ``"reactions"`` (Table 3.7 across subjects).

        Returns
        -------
        (Figure, axes)
        """
        from . import figures

        if kind == "metrics":
            return figures.plot_metrics(self.metrics, self.group_labels, self.metric_names, **kwargs)
        if kind == "confidence":
            return figures.plot_curves(self.confidence_curves(), **kwargs)
        if kind == "reactions":
            return figures.plot_reactions(self.reactions(), **kwargs)
        raise UsageError(f"unknown study figure {kind!r}", "Study.plot", "metrics, confidence or reactions")

    def summary(self) -> dict[str, Any]:
        """What ``robconf study`` prints: logs, groups, significant comparisons, notes."""
        comp = self.compare()
        hits = comp[comp["p_holm"] < 0.05] if len(comp) else comp
        return {
            "logs": int(len(self.metrics)),
            "by": self.by,
            "groups": {k: int(v) for k, v in zip(*np.unique(self.group_labels, return_counts=True))},
            "metrics": list(self.metric_names),
            "comparisons": int(len(comp)),
            "significant": [{k: (v.item() if hasattr(v, "item") else v) for k, v in r.items()}
                            for r in hits[["group_a", "group_b", "metric", "test", "n_a", "n_b", "p_holm",
                                           "effect", "effect_size"]].to_dict("records")],
            "notes": list(self.notes),
        }

    def save(self, folder: str | os.PathLike, *, figures: bool = True) -> list[str]:
        """Write the study folder: :data:`STUDY_FILES` and ``figures/*.png``.

        The folder is written beside its destination under a temporary name and renamed over
        it when complete; an existing study folder is replaced, any other existing folder is
        refused.

        Returns
        -------
        list of str
            The files written (relative to ``folder``).

        Raises
        ------
        UsageError
            The parent folder does not exist, or ``folder`` exists and is not a study folder.
        """
        dest = Path(folder)
        if not dest.parent.is_dir():
            raise UsageError("output folder's parent does not exist", str(dest.parent), "create it first")
        if dest.exists() and not (dest.is_dir() and ((dest / "study.json").exists() or not any(dest.iterdir()))):
            raise UsageError("output exists and is not a study folder", str(dest), "choose a new folder")
        tmp = dest.parent / f".{dest.name}.{os.getpid()}.robconf-tmp"
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.mkdir()
        try:
            written = self._write(tmp, figures)
            if dest.exists():
                old = dest.parent / f".{dest.name}.{os.getpid()}.old.robconf-tmp"
                dest.rename(old)
                tmp.rename(dest)
                shutil.rmtree(old, ignore_errors=True)
            else:
                tmp.rename(dest)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        return written

    def _write(self, out: Path, figures: bool) -> list[str]:
        from ..plotting import save_figure

        tables = {"metrics.csv": self.metrics, "groups.csv": self.groups(), "comparisons.csv": self.compare(),
                  "reactions.csv": self.reactions(), "curves.csv": self.confidence_curves()}
        for name, frame in tables.items():
            frame.to_csv(out / name, index=False)
        self.metrics.to_parquet(out / "metrics.parquet", index=False)
        written = ["metrics.parquet", *tables]
        if figures:
            (out / "figures").mkdir()
            import matplotlib.pyplot as plt  # lazy: matplotlib is heavy

            for kind in ("metrics", "confidence", "reactions"):
                if kind == "reactions" and not len(self.reactions()):
                    continue
                if kind == "confidence" and not np.isfinite(self.curves).all(axis=1).any():
                    continue
                fig, _ = self.plot(kind)
                save_figure(fig, out / "figures" / f"{kind}.png")
                plt.close(fig)
                written.append(f"figures/{kind}.png")
        info = {"robconf_version": __version__, "by": self.by, "paired": self.paired, "files": written,
                **{k: v for k, v in self.summary().items() if k != "significant"}}
        (out / "study.json").write_text(json.dumps(info, indent=1, default=str) + "\n")
        return [*written, "study.json"]


def study(logs: Sequence[str | os.PathLike], *, design: str | os.PathLike | pandas.DataFrame | None = None,
          by: Sequence[str] | str = ("condition",), paired: bool | None = None, jobs: int = 1,
          timeout: float | None = None) -> Study:
    """Collect the metrics of many logs into a :class:`Study`.

    Parameters
    ----------
    logs : sequence of path-like
        The log files (each may hold ``/confidence``, ``/roles``, ``/reactions``, ``/orientation``).
    design : path-like, DataFrame or None
        A CSV (``file,subject,condition,...``) or DataFrame naming every log once; None: each
        log's ``/meta`` (``subject``, ``condition`` or ``operator``, ``trial``, ``scenario``).
    by : sequence of str or str
        Grouping columns (``"scenario,condition"`` as text too); the last is compared.
    paired : bool or None
        Force paired (True) or independent (False) tests; None decides from the subjects.
    jobs : int
        Worker processes for the metrics (the supervised pool of ``batch``; 1: in this process).
    timeout : float or None
        Seconds one log's metrics may take in the pool.

    Returns
    -------
    Study

    Raises
    ------
    DataError
        A log cannot be read, a design row names a file that is not a log of the study, a log
        is missing from the design or given twice.
    UsageError
        No logs, or a ``by`` column that is not in the design.
    """
    import pandas as pd  # lazy: pandas is heavy

    paths = [str(p) for p in logs]
    if not paths:
        raise UsageError("no logs given", "study", "give the log files of the study")
    by = [b.strip() for b in (by.split(",") if isinstance(by, str) else by) if b.strip()]
    if not by:
        raise UsageError("no grouping column", "by", "e.g. condition or scenario,condition")
    seen: dict[str, str] = {}
    for p in paths:
        key = str(Path(p).resolve())
        if key in seen:
            raise DataError(f"log {p} given twice", "study", "each log once")
        seen[key] = p
    frame = read_design(design) if design is not None else None
    given = match_design(paths, frame) if frame is not None else None  # checked before any metric
    if int(jobs) < 1:
        raise UsageError(f"jobs must be at least 1, got {jobs}", "jobs")
    results = _run(paths, int(jobs), timeout)
    errors = [r for r in results if "error" in r]
    if errors:
        more = f" (and {len(errors) - 1} more logs)" if len(errors) > 1 else ""
        raise DataError(f"{errors[0]['error']}{more}")
    rows: list[dict[str, Any]] = []
    notes: list[str] = []
    for i, (p, r) in enumerate(zip(paths, results)):
        row = dict(r["row"])
        prov = {k: row.pop(k) for k in PROVENANCE}
        des = dict(r["meta"]) if given is None else {k: v for k, v in given.iloc[i].items()}
        rows.append({**prov, **des, **row})
        notes.extend(f"{Path(p).name}: {n}" for n in r["notes"])
    metrics = pd.DataFrame(rows)  # columns in order of first appearance: provenance, design, metrics
    missing = [b for b in by if b not in metrics.columns or metrics[b].isna().all()]
    if missing:
        design_cols = list(given.columns) if given is not None else list(DESIGN_COLUMNS)
        raise UsageError(f"no design column {missing[0]!r} in the logs", "by",
                         "design columns: " + ", ".join(design_cols))
    curves = np.array([r["curve"] if r["curve"] is not None else [math.nan] * CURVE_POINTS for r in results],
                      dtype=float).reshape(len(paths), CURVE_POINTS)
    return Study(metrics=metrics, by=by, curves=curves, notes=_collapse(notes), paired=paired)


def _collapse(notes: list[str], shown: int = 3) -> list[str]:
    """The same note for many logs once, with the logs counted (a study of 1000 logs without
    /reactions says so in one line)."""
    by_text: dict[str, list[str]] = {}
    for n in notes:
        name, _, text = n.partition(": ")
        by_text.setdefault(text, []).append(name)
    out = []
    for text, names in by_text.items():
        who = ", ".join(names[:shown]) + (f" and {len(names) - shown} more" if len(names) > shown else "")
        out.append(f"{text} ({len(names)} logs: {who})" if len(names) > 1 else f"{names[0]}: {text}")
    return out
