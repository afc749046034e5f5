"""The figure of ``robconf tune``: every candidate, its front and the chosen one (docs/method.md §13).

Left: false take-overs against missed episodes (the ROC-like trade-off of a commissioning
engineer: a take-over from a normal operator against an episode of misbehaviour let pass);
right: missed episodes against the mean latency of the caught ones. Every candidate is a grey
dot (the count written beside a point several share); the candidates on the front (no other
is better on false take-overs, misses and latency at once) are ringed in blue; each panel's
own trade-off (the best misses for each number of false take-overs, the best latency for each
number of misses) is a blue staircase; the chosen candidate is a red star. Artists carry a
``gid`` (``candidate``, ``front``, ``trade-off``, ``chosen``) so tests can find them. This module
imports no domain package.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence
from typing import Any

__all__ = ["plot_front"]


def _latency(row: dict[str, Any]) -> float:
    v = row.get("latency_mean")
    return math.nan if v is None else float(v)


def _staircase(points: Sequence[tuple[float, float]]) -> list[tuple[float, float]]:
    """The points no other beats on both coordinates (smaller is better), by x."""
    finite = sorted({p for p in points if all(math.isfinite(c) for c in p)})
    out: list[tuple[float, float]] = []
    for x, y in finite:
        if not out or y < out[-1][1]:
            out.append((x, y))
    return out


def plot_front(rows: Sequence[dict[str, Any]], front: Sequence[int], chosen: int, *,
               title: str | None = None) -> tuple[Any, Any]:
    """Draw the candidates.

    Parameters
    ----------
    rows : sequence of dict
        Per candidate: ``false_takeovers``, ``missed``, ``latency_mean`` (NaN when nothing was caught).
    front : sequence of int
        The candidates on the front.
    chosen : int
        The chosen candidate.
    title : str, optional

    Returns
    -------
    (Figure, Axes)
    """
    import matplotlib.pyplot as plt  # lazy: matplotlib

    fig, axes = plt.subplots(1, 2, figsize=(10.5, 4.4), layout="constrained")
    pairs = [("false_takeovers", "missed", "false take-overs (normal behaviour)", "missed episodes"),
             ("missed", "latency", "missed episodes", "mean latency of caught episodes (s)")]
    for ax, (xk, yk, xl, yl) in zip(axes, pairs):
        def xy(row: dict[str, Any], xk: str = xk, yk: str = yk) -> tuple[float, float]:
            return (float(row[xk]) if xk != "latency" else _latency(row),
                    float(row[yk]) if yk != "latency" else _latency(row))

        points = [xy(r) for r in rows]
        ax.scatter([p[0] for p in points], [p[1] for p in points], s=18, color="0.6", alpha=0.6,
                   label=f"candidates ({len(rows)})", gid="candidate", zorder=2)
        counts = Counter(p for p in points if all(math.isfinite(c) for c in p))
        for (x, y), n in counts.items():
            if n > 1:
                ax.annotate(f"×{n}", (x, y), textcoords="offset points", xytext=(5, 3), fontsize=7, color="0.35")
        on_front = [points[i] for i in front if all(math.isfinite(c) for c in points[i])]
        if on_front:
            ax.scatter([p[0] for p in on_front], [p[1] for p in on_front], s=60, facecolor="none",
                       edgecolor="tab:blue", linewidth=1.2, label="front (all three)", gid="front", zorder=3)
        stairs = _staircase(points)
        if stairs:
            ax.plot([p[0] for p in stairs], [p[1] for p in stairs], color="tab:blue", lw=1.0, alpha=0.7,
                    drawstyle="steps-post", label="trade-off", gid="trade-off", zorder=2)
        cx, cy = points[chosen]
        if math.isfinite(cx) and math.isfinite(cy):
            ax.scatter([cx], [cy], marker="*", s=220, color="tab:red", edgecolor="k", linewidth=0.6,
                       label=f"chosen (candidate {chosen})", gid="chosen", zorder=4)
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.grid(alpha=0.3)
        ax.margins(0.08)
        ax.xaxis.get_major_locator().set_params(integer=True)
    axes[0].yaxis.get_major_locator().set_params(integer=True)
    axes[0].legend(loc="upper right", fontsize=8)
    if title:
        fig.suptitle(title)
    return fig, axes
