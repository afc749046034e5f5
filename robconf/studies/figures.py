"""The study's figures: strip + box per metric, confidence over normalised time, Table 3.7 across subjects.

Each function receives tables (never logs) and returns ``(fig, axes)``; matplotlib is imported
inside them so a study without figures never loads it.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    import pandas

__all__ = ["plot_metrics", "plot_curves", "plot_reactions"]


def _pyplot() -> Any:
    import matplotlib  # lazy: matplotlib is heavy

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt  # lazy: matplotlib is heavy

    return plt


def plot_metrics(metrics: pandas.DataFrame, group: list[str], names: list[str], *, columns: int = 4,
                 seed: int = 0) -> tuple[Any, Any]:
    """One panel per metric: a box per group with every log drawn as a jittered point.

    Parameters
    ----------
    metrics : DataFrame
        One row per log; ``group`` holds each row's group label.
    group : list of str
        The group label of each row (same length as ``metrics``).
    names : list of str
        The metrics drawn.
    """
    plt = _pyplot()
    labels = sorted(set(group), key=str)
    rows = max(1, math.ceil(len(names) / columns))
    fig, axes = plt.subplots(rows, columns, figsize=(3.2 * columns, 2.6 * rows), squeeze=False)
    rng = np.random.default_rng(seed)  # the jitter is the same on every run
    g = np.asarray(group, dtype=object)
    for ax, name in zip(axes.flat, names):
        v = np.asarray(metrics[name], dtype=float)
        data = [v[(g == lab) & np.isfinite(v)] for lab in labels]
        ax.boxplot(data, showfliers=False, widths=0.5)
        for i, d in enumerate(data, start=1):
            ax.plot(i + rng.uniform(-0.15, 0.15, len(d)), d, "o", ms=3, alpha=0.6, color=f"C{i - 1}")
        ax.set_xticks(range(1, len(labels) + 1), [str(lab) for lab in labels], fontsize=8)
        ax.set_title(name, fontsize=9)
        ax.tick_params(axis="y", labelsize=8)
    for ax in list(axes.flat)[len(names):]:
        ax.set_visible(False)
    fig.tight_layout()
    return fig, axes


def plot_curves(curves: pandas.DataFrame) -> tuple[Any, Any]:
    """Mean confidence over normalised time per group, with the 95 % confidence band of the mean."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for i, (label, frame) in enumerate(curves.groupby("group", sort=True)):
        n = int(frame["n"].iloc[0])
        ax.plot(frame["u"], frame["mean"], color=f"C{i}", label=f"{label} (n={n})")
        ax.fill_between(frame["u"], frame["lo"], frame["hi"], color=f"C{i}", alpha=0.25, lw=0)
    ax.set_xlabel("normalised time (0 = start, 1 = end of each log)")
    ax.set_ylabel("confidence C")
    ax.set_ylim(-0.02, 1.02)
    ax.legend(fontsize=8, loc="lower left")
    ax.set_title("confidence per group: mean and 95 % band", fontsize=10)
    fig.tight_layout()
    return fig, ax


def plot_reactions(table: pandas.DataFrame) -> tuple[Any, Any]:
    """Thesis Table 3.7 across subjects: per kind and group, events per log and mean increase (± SD)."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.2))
    kinds = list(dict.fromkeys(table["kind"]))
    groups = list(dict.fromkeys(table["group"]))
    width = 0.8 / max(1, len(groups))
    for j, (col, title) in enumerate((("count", "events per log"), ("increase", "increase (force unit)"),
                                      ("latency", "latency (s)"))):
        ax = axes[j]
        for i, gname in enumerate(groups):
            sub = table[table["group"] == gname].set_index("kind").reindex(kinds)
            x = np.arange(len(kinds)) + (i - (len(groups) - 1) / 2) * width
            ax.bar(x, sub[f"{col}_mean"], width, yerr=sub[f"{col}_sd"].fillna(0), color=f"C{i}", label=str(gname),
                   capsize=2)
        ax.set_xticks(range(len(kinds)), [k.replace("_", " ") for k in kinds], fontsize=8)
        ax.set_title(title, fontsize=9)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    return fig, axes
