"""The ``/reactions`` table, its summary like thesis Table 3.7, and scoring against the truth."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .._params import Interval, validate_params
from ..exceptions import DataError, UsageError

__all__ = ["KINDS", "COLUMNS", "summarize_reactions", "score_reactions", "read_truth_csv"]

KINDS = ("unexpected", "human_initiated", "unknown")
#: Columns of the ``/reactions`` table: docs/method.md §6's first, then the extras.
COLUMNS = (
    "onset", "peak_time", "end", "baseline", "peak", "increase", "increase_pct", "latency", "kind",
    "rise_time", "direction", "robot_event", "human_event", "human_latency", "threshold",
)
#: Onset tolerance of scoring, s.
TOLERANCE = Interval(float, 0, None, closed="neither")


def _empty_table() -> dict[str, np.ndarray]:
    out = {c: np.zeros(0, dtype=np.float64) for c in COLUMNS}
    for c in ("kind", "direction"):
        out[c] = np.zeros(0, dtype=object)
    return out


def _mean_sd(values: np.ndarray) -> tuple[float, float]:
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    if not len(v):
        return math.nan, math.nan
    return float(np.mean(v)), float(np.std(v, ddof=1)) if len(v) > 1 else math.nan


def summarize_reactions(table: dict[str, np.ndarray]) -> list[dict[str, Any]]:
    """Thesis Table 3.7: per kind, count and mean ± SD of increase (N, %), latency, rise time.

    Rises are summarised per kind; falls (releases), when present, in one extra row
    ``release``. A kind with no event has count 0 and NaN statistics.

    Parameters
    ----------
    table : dict of str to ndarray
        The ``/reactions`` table (column name to values).

    Returns
    -------
    list of dict
        One row per kind: ``kind``, ``count`` and the means and SDs.
    """
    kinds = np.asarray(table["kind"], dtype=object)
    direction = np.asarray(table.get("direction", np.full(len(kinds), "rise")), dtype=object)
    groups = [(k, (kinds == k) & (direction == "rise")) for k in KINDS]
    if (direction == "fall").any():
        groups.append(("release", direction == "fall"))
    out = []
    for name, sel in groups:
        row: dict[str, Any] = {"kind": name, "count": int(sel.sum())}
        for col in ("increase", "increase_pct", "latency", "human_latency", "rise_time"):
            m, s = _mean_sd(np.asarray(table[col], dtype=np.float64)[sel])
            row[f"{col}_mean"], row[f"{col}_sd"] = m, s
        out.append(row)
    return out


def _match(pred: np.ndarray, true: np.ndarray, tol: float) -> list[tuple[int, int]]:
    """One-to-one matching of predicted to true onsets within ``tol``, closest pairs first."""
    if not len(pred) or not len(true):
        return []
    d = np.abs(pred[:, None] - true[None, :])
    pi, ti = np.nonzero(d <= tol)
    order = np.argsort(d[pi, ti], kind="stable")
    used_p, used_t, pairs = set(), set(), []
    for a, b in zip(pi[order], ti[order]):
        if a not in used_p and b not in used_t:
            used_p.add(a)
            used_t.add(b)
            pairs.append((int(a), int(b)))
    return pairs


def score_reactions(table: dict[str, np.ndarray], truth: dict[str, np.ndarray],
                    tolerance: float = 0.1) -> dict[str, Any]:
    """Precision, recall, onset error and kind accuracy against ``/truth/reactions``.

    Detected rises are matched one-to-one to true onsets within ``tolerance`` seconds.
    Overall precision = matched / detected, recall = matched / true. Per kind K: recall =
    true events of kind K that were matched / true events of kind K; precision = detections
    labelled K matched to a true event of kind K / detections labelled K. Kind accuracy is over
    the matched pairs. Without a ``kind`` column (one's own labels of onsets only) kind
    accuracy is NaN and there is no per-kind score.

    Parameters
    ----------
    table : dict of str to ndarray
        The ``/reactions`` table (column name to values).
    truth : dict of str to ndarray
        The true events: ``onset`` and optionally ``kind``.
    tolerance : float
        The largest onset error of a match, s.

    Returns
    -------
    dict
        ``detected``, ``true``, ``matched``, ``precision``, ``recall``, the onset errors
        (``onset_error_mean_s``, ``onset_error_abs_mean_s``, ``onset_error_abs_max_s``),
        ``kind_accuracy`` and ``per_kind`` (recall and precision per kind).
    """
    validate_params({"tolerance": [TOLERANCE]}, {"tolerance": tolerance}, "score_reactions")
    if "onset" not in truth:
        raise DataError("truth table has no column 'onset'", "/truth/reactions")
    has_kind = "kind" in truth
    direction = np.asarray(table.get("direction", np.full(len(table["onset"]), "rise")), dtype=object)
    rise = direction == "rise"
    p_on = np.asarray(table["onset"], dtype=np.float64)[rise]
    p_kind = np.asarray(table["kind"], dtype=object)[rise].astype(str)
    t_on = np.asarray(truth["onset"], dtype=np.float64)
    t_kind = np.asarray(truth["kind"] if has_kind else np.full(len(t_on), ""), dtype=object).astype(str)
    pairs = _match(p_on, t_on, tolerance)
    pi = np.array([a for a, _ in pairs], dtype=np.int64)
    ti = np.array([b for _, b in pairs], dtype=np.int64)
    err = p_on[pi] - t_on[ti] if len(pairs) else np.zeros(0)

    def ratio(a: int, b: int) -> float:
        return float(a / b) if b else math.nan

    out: dict[str, Any] = {
        "tolerance_s": tolerance,
        "detected": int(len(p_on)),
        "true": int(len(t_on)),
        "matched": int(len(pairs)),
        "precision": ratio(len(pairs), len(p_on)),
        "recall": ratio(len(pairs), len(t_on)),
        "onset_error_mean_s": float(np.mean(err)) if len(err) else math.nan,
        "onset_error_abs_mean_s": float(np.mean(np.abs(err))) if len(err) else math.nan,
        "onset_error_abs_max_s": float(np.max(np.abs(err))) if len(err) else math.nan,
        "kind_accuracy": ratio(int(np.sum(p_kind[pi] == t_kind[ti])) if len(pairs) else 0, len(pairs))
        if has_kind else math.nan,
        "per_kind": {},
    }
    for k in KINDS[:2] if has_kind else ():
        n_true = int(np.sum(t_kind == k))
        n_pred = int(np.sum(p_kind == k))
        matched_true = int(np.sum(t_kind[ti] == k)) if len(pairs) else 0
        both = int(np.sum((t_kind[ti] == k) & (p_kind[pi] == k))) if len(pairs) else 0
        out["per_kind"][k] = {
            "true": n_true,
            "detected": n_pred,
            "recall": ratio(matched_true, n_true),
            "precision": ratio(both, n_pred),
        }
    return out


def read_truth_csv(path: Any) -> dict[str, np.ndarray]:
    """One's own labels to score against: a CSV with an ``onset`` column and optionally ``kind``.

    ``onset`` is in seconds on the log's time axis; every value must be a finite number.
    ``kind`` (when present) is one of :data:`KINDS`. Other columns are ignored.

    Parameters
    ----------
    path : path-like
        The CSV file.

    Returns
    -------
    dict of str to ndarray
        ``onset`` (float) and, when given, ``kind`` (str).

    Raises
    ------
    UsageError
        The file does not exist.
    DataError
        No ``onset`` column, text or an empty cell in it, an unknown kind, not a CSV.
    """
    import csv
    from pathlib import Path

    where = str(path)
    if not Path(path).is_file():
        raise UsageError("truth CSV does not exist", where, "give the path of a CSV with an onset column")
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            reader = csv.DictReader(fh)
            rows = list(reader)
            header = [h.strip() for h in reader.fieldnames or []]
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise DataError(f"cannot read the truth CSV: {exc}", where) from None
    if "onset" not in header:
        raise DataError("truth CSV has no 'onset' column", where,
                        "the first line names the columns, e.g. onset,kind")
    cells = [{k.strip(): (v or "").strip() for k, v in row.items() if k is not None} for row in rows]
    onsets = []
    for i, cell in enumerate(cells, start=2):
        try:
            value = float(cell["onset"])
        except ValueError:
            value = math.nan
        if not math.isfinite(value):
            raise DataError(f"truth CSV line {i}: onset {cell['onset']!r} is not a number of seconds", where)
        onsets.append(value)
    out: dict[str, np.ndarray] = {"onset": np.asarray(onsets, dtype=np.float64)}
    if "kind" in header:
        kinds = [cell["kind"] for cell in cells]
        bad = sorted(set(kinds) - set(KINDS))
        if bad:
            raise DataError(f"truth CSV: unknown kind {bad[0]!r}", where, "kinds: " + ", ".join(KINDS))
        out["kind"] = np.asarray(kinds, dtype=object)
    return out
