"""Group summaries and comparisons of a study's metrics (docs/method.md §12).

Plain functions on arrays and DataFrames: effect sizes written out from their definitions,
the tests from :mod:`scipy.stats`, Holm's step-down correction.
"""

from __future__ import annotations

import itertools
import math
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    import pandas

__all__ = ["hedges_g", "cliffs_delta", "holm", "group_table", "compare_groups", "group_label"]


def hedges_g(a: np.ndarray, b: np.ndarray) -> float:
    """Hedges' g of two independent samples: Cohen's d on the pooled SD, bias-corrected.

    g = J · (mean(a) − mean(b)) / s_p, s_p² = ((n_a−1)s_a² + (n_b−1)s_b²)/(n_a+n_b−2),
    J = 1 − 3/(4(n_a+n_b) − 9). NaN with fewer than 2 values in a sample or no spread.
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    na, nb = len(a), len(b)
    if na < 2 or nb < 2:
        return math.nan
    sp2 = ((na - 1) * np.var(a, ddof=1) + (nb - 1) * np.var(b, ddof=1)) / (na + nb - 2)
    if sp2 <= 0:
        return math.nan
    return float((1 - 3 / (4 * (na + nb) - 9)) * (np.mean(a) - np.mean(b)) / math.sqrt(sp2))


def hedges_gz(diff: np.ndarray) -> float:
    """The paired effect size: mean / SD of the differences (d_z), corrected by J = 1 − 3/(4(n−1) − 1)."""
    d = np.asarray(diff, float)
    n = len(d)
    if n < 2 or np.var(d, ddof=1) <= 0:
        return math.nan
    return float((1 - 3 / (4 * (n - 1) - 1)) * np.mean(d) / np.std(d, ddof=1))


def cliffs_delta(a: np.ndarray, b: np.ndarray) -> float:
    """Cliff's δ = P(a > b) − P(a < b) over all pairs (NaN when a sample is empty)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if not len(a) or not len(b):
        return math.nan
    diff = a[:, None] - b[None, :]
    return float((np.sum(diff > 0) - np.sum(diff < 0)) / diff.size)


def holm(p: Any) -> np.ndarray:
    """Holm's step-down adjusted p-values; NaN entries stay NaN and do not count in m.

    p_(i) adjusted = max over j ≤ i of min(1, (m − j + 1) · p_(j)), with the p sorted ascending.
    """
    p = np.asarray(p, float)
    out = np.full(p.shape, math.nan)
    ok = np.flatnonzero(np.isfinite(p))
    m = len(ok)
    running = 0.0
    for rank, i in enumerate(ok[np.argsort(p[ok], kind="stable")]):
        running = max(running, min(1.0, (m - rank) * p[i]))
        out[i] = running
    return out


def group_label(key: Any) -> str:
    """A group key (one value or a tuple) as text: ``normal`` or ``role-change / normal``."""
    return " / ".join(str(k) for k in key) if isinstance(key, tuple) else str(key)


def _g(v: float) -> str:
    """A number for a table cell (``–`` for NaN: no value, or one value has no SD)."""
    return "–" if math.isnan(v) else f"{v:.4g}"


def group_table(metrics: pandas.DataFrame, by: list[str], names: list[str]) -> pandas.DataFrame:
    """Per metric and group: n (non-NaN), mean, SD, median, quartiles.

    Returns
    -------
    DataFrame
        Columns ``by...``, ``metric``, ``n``, ``mean``, ``sd``, ``median``, ``q1``, ``q3``,
        ``mean_sd`` and ``median_iqr`` (the two as text, for a paper's table).
    """
    import pandas as pd  # lazy: pandas is heavy

    rows = []
    for key, frame in metrics.groupby(by, sort=True, dropna=False):
        key = key if isinstance(key, tuple) else (key,)
        for name in names:
            v = pd.to_numeric(frame[name], errors="coerce").to_numpy(float)
            v = v[np.isfinite(v)]
            n = len(v)
            mean = float(np.mean(v)) if n else math.nan
            sd = float(np.std(v, ddof=1)) if n > 1 else math.nan
            med, q1, q3 = (float(x) for x in np.percentile(v, [50, 25, 75])) if n else (math.nan,) * 3
            rows.append({**dict(zip(by, key)), "metric": name, "n": n, "mean": mean, "sd": sd, "median": med,
                         "q1": q1, "q3": q3, "mean_sd": f"{_g(mean)} ± {_g(sd)}",
                         "median_iqr": f"{_g(med)} [{_g(q1)}, {_g(q3)}]"})
    return pd.DataFrame(rows)


def _tests(a: np.ndarray, b: np.ndarray, paired: bool) -> list[dict[str, Any]]:
    from scipy import stats  # lazy: scipy.stats is slow to import

    out = []
    if paired:
        d = a - b
        if len(d) >= 2 and np.ptp(d) > 0:
            t = stats.ttest_rel(a, b)
            out.append({"test": "paired t", "statistic": float(t.statistic), "p": float(t.pvalue),
                        "effect": "hedges g_z", "effect_size": hedges_gz(d)})
        elif len(d) >= 2 and d[0] != 0:  # every pair differs by the same amount: t's limit, as for Welch
            out.append({"test": "paired t", "statistic": math.copysign(math.inf, d[0]), "p": 0.0,
                        "effect": "hedges g_z", "effect_size": math.nan,
                        "note": "no spread in the differences: the difference is exact"})
        else:
            out.append({"test": "paired t", "statistic": math.nan, "p": math.nan, "effect": "hedges g_z",
                        "effect_size": math.nan, "note": "fewer than 2 pairs or no spread in the differences"})
        if np.any(d != 0):
            w = stats.wilcoxon(a, b)
            out.append({"test": "wilcoxon signed-rank", "statistic": float(w.statistic), "p": float(w.pvalue),
                        "effect": "cliffs delta", "effect_size": cliffs_delta(a, b)})
        else:
            out.append({"test": "wilcoxon signed-rank", "statistic": math.nan, "p": math.nan,
                        "effect": "cliffs delta", "effect_size": cliffs_delta(a, b), "note": "all differences 0"})
        return out
    if len(a) >= 2 and len(b) >= 2 and (np.ptp(a) > 0 or np.ptp(b) > 0):
        t = stats.ttest_ind(a, b, equal_var=False)
        out.append({"test": "welch t", "statistic": float(t.statistic), "p": float(t.pvalue),
                    "effect": "hedges g", "effect_size": hedges_g(a, b)})
    elif len(a) >= 2 and len(b) >= 2 and a[0] != b[0]:
        # no spread within either group but different values: t's limit (±inf, p = 0), the
        # difference is exact (every normal operator 0 role changes, every poor one 2)
        out.append({"test": "welch t", "statistic": math.copysign(math.inf, a[0] - b[0]), "p": 0.0,
                    "effect": "hedges g", "effect_size": math.nan,
                    "note": "no spread within the groups: the difference is exact"})
    else:
        out.append({"test": "welch t", "statistic": math.nan, "p": math.nan, "effect": "hedges g",
                    "effect_size": hedges_g(a, b), "note": "fewer than 2 values in a group or no spread"})
    if len(a) and len(b) and np.ptp(np.r_[a, b]) > 0:
        u = stats.mannwhitneyu(a, b, alternative="two-sided")
        out.append({"test": "mann-whitney u", "statistic": float(u.statistic), "p": float(u.pvalue),
                    "effect": "cliffs delta", "effect_size": cliffs_delta(a, b)})
    else:
        out.append({"test": "mann-whitney u", "statistic": math.nan, "p": math.nan, "effect": "cliffs delta",
                    "effect_size": cliffs_delta(a, b), "note": "an empty group or all values equal"})
    return out


def _pairs(frame: pandas.DataFrame, factor: str, la: Any, lb: Any, name: str) -> tuple[np.ndarray, np.ndarray]:
    """The per-subject means of a metric in two levels, on the subjects with a value in both."""
    import pandas as pd  # lazy: pandas is heavy

    values = pd.to_numeric(frame[name], errors="coerce")
    means = values.groupby([frame["subject"], frame[factor]]).mean().unstack(factor)
    both = means[[la, lb]].dropna()
    return both[la].to_numpy(float), both[lb].to_numpy(float)


def compare_groups(metrics: pandas.DataFrame, by: list[str], names: list[str],
                   paired: bool | None = None) -> tuple[pandas.DataFrame, list[str]]:
    """Every pair of levels of the last ``by`` column, within each combination of the others.

    Parameters
    ----------
    metrics : DataFrame
        One row per log.
    by : list of str
        The grouping columns; the last is compared, the others stratify.
    names : list of str
        The metrics compared.
    paired : bool or None
        None: paired exactly when both levels hold the same subjects (at least 2), the
        subject's mean over its trials forming the pair; True/False forces it.

    Returns
    -------
    comparisons : DataFrame
        One row per stratum, level pair, metric and test: ``n_a``, ``n_b`` (pairs for a paired
        test), means, statistic, p, ``p_holm`` (Holm over the metrics of that stratum, pair and
        test), effect size and a note.
    notes : list of str
    """
    import pandas as pd  # lazy: pandas is heavy

    factor, strata = by[-1], by[:-1]
    notes: list[str] = []
    rows: list[dict[str, Any]] = []
    groups = metrics.groupby(strata, sort=True, dropna=False) if strata else [((), metrics)]
    for skey, frame in groups:
        skey = skey if isinstance(skey, tuple) else (skey,)
        where = group_label(skey) if strata else "all logs"
        levels = sorted(frame[factor].dropna().unique(), key=str)
        if len(levels) < 2:
            notes.append(f"{where}: one group of {factor} ({', '.join(map(str, levels)) or 'none'}): no comparison")
            continue
        for la, lb in itertools.combinations(levels, 2):
            fa, fb = frame[frame[factor] == la], frame[frame[factor] == lb]
            sa, sb = set(fa.get("subject", pd.Series(dtype=object)).dropna()), \
                set(fb.get("subject", pd.Series(dtype=object)).dropna())
            same = factor != "subject" and len(sa) >= 2 and sa == sb
            is_paired = same if paired is None else paired
            if is_paired and not same:
                notes.append(f"{where}: {la} vs {lb}: paired asked but the subjects differ; pairing the common ones")
            if not is_paired and sa & sb and factor != "subject":
                notes.append(f"{where}: {la} vs {lb}: {len(sa & sb)} subjects appear in both groups; "
                             "the independent tests assume they do not")
            for name in names:
                if is_paired:
                    a, b = _pairs(frame, factor, la, lb, name)
                else:
                    a = pd.to_numeric(fa[name], errors="coerce").to_numpy(float)
                    b = pd.to_numeric(fb[name], errors="coerce").to_numpy(float)
                    a, b = a[np.isfinite(a)], b[np.isfinite(b)]
                for test in _tests(a, b, is_paired):
                    rows.append({**dict(zip(strata, skey)), "group_a": str(la), "group_b": str(lb), "metric": name,
                                 "design": "paired" if is_paired else "independent", "n_a": len(a), "n_b": len(b),
                                 "mean_a": float(np.mean(a)) if len(a) else math.nan,
                                 "mean_b": float(np.mean(b)) if len(b) else math.nan,
                                 "note": "", **test})
    columns = [*strata, "group_a", "group_b", "metric", "design", "test", "n_a", "n_b", "mean_a", "mean_b",
               "statistic", "p", "p_holm", "effect", "effect_size", "note"]
    out = pd.DataFrame(rows, columns=columns)
    if len(out):
        family = [*strata, "group_a", "group_b", "test"]
        out["p_holm"] = out.groupby(family, sort=False, dropna=False)["p"].transform(lambda p: holm(p.to_numpy()))
    return out, notes
