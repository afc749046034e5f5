"""The figure of ``robconf evaluate``: one timeline per log (docs/method.md §13).

Each row shows the episodes (green when caught, orange when missed, with the catch window
hatched), the time under robot control (grey bar) and the take-overs (red ticks; a black cross
on a false one). This module imports no domain package: the evaluation passes plain arrays.
Artists carry a ``gid`` (``episode-caught``, ``episode-missed``, ``robot``, ``takeover``,
``false-takeover``) so tests can find them.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .roles import ROBOT_COLOUR, spans

__all__ = ["plot_evaluation"]


def plot_evaluation(timelines: Sequence[dict[str, Any]], within: float, *, max_logs: int = 40) -> tuple[Any, Any]:
    """Draw the timelines.

    Parameters
    ----------
    timelines : sequence of dict
        Per log: ``name``, ``time`` (grid), ``robot`` (bool per step), ``takeovers`` (s) and
        ``episodes`` (``(start, end, caught)`` triples).
    within : float
        The catch window, s (drawn after each episode's start).
    max_logs : int
        At most this many rows (the first ones); the title says how many were left out.

    Returns
    -------
    (Figure, Axes)
    """
    import matplotlib.pyplot as plt  # lazy: matplotlib

    shown = list(timelines)[:max_logs]
    fig, ax = plt.subplots(figsize=(10, 0.45 * max(len(shown), 2) + 1.2))
    for row, tl in enumerate(shown):
        y = len(shown) - 1 - row
        for start, end, caught in tl["episodes"]:
            ax.axvspan(start, end, ymin=0, ymax=0, alpha=0)  # keeps the x range when nothing else is drawn
            ax.broken_barh([(start, end - start)], (y - 0.35, 0.7), facecolors="#2ca02c" if caught else "#ff7f0e",
                           alpha=0.45, gid="episode-caught" if caught else "episode-missed")
            ax.broken_barh([(start, within)], (y - 0.35, 0.7), facecolors="none", edgecolors="0.4",
                           hatch="//", linewidth=0.0)
        t = np.asarray(tl["time"], dtype=np.float64)
        runs = [(a, b - a) for a, b, _ in spans(t, np.asarray(tl["robot"], dtype=bool))]
        if runs:
            ax.broken_barh(runs, (y - 0.12, 0.24), facecolors="0.35", gid="robot")
        for tk in tl["takeovers"]:
            inside = any(start - 1e-9 <= tk <= max(end, start + within) + 1e-9 for start, end, _ in tl["episodes"])
            ax.plot([tk, tk], [y - 0.4, y + 0.4], color=ROBOT_COLOUR, linewidth=1.5, gid="takeover")
            if not inside:
                ax.plot([tk], [y], marker="x", color="black", markersize=8, gid="false-takeover")
    ax.set_yticks(range(len(shown)))
    ax.set_yticklabels([tl["name"] for tl in reversed(shown)], fontsize=8)
    ax.set_xlabel("time (s)")
    left = len(timelines) - len(shown)
    ax.set_title(f"role changes against episodes (caught within {within:g} s: green; missed: orange; "
                 f"robot control: grey; take-over: red; false: x)" + (f"; {left} more logs not shown" if left else ""),
                 fontsize=9)
    ax.set_ylim(-0.6, len(shown) - 0.4)
    return fig, ax
