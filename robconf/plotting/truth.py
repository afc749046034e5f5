"""The truth of a simulated log, drawn the same way on every figure (docs/report.md).

Every figure of a simulated log shows what the simulator did beside what robconf found:
episodes a robot should respond to (``/truth/stray``, ``/truth/misbehaviour``) as grey hatched
spans, the brief lapses every operator has (``/truth/lapses``) as thin grey ticks at the top of
each panel, reaction onsets (``/truth/reactions``) as dotted grey lines. One legend entry per
kind, on the first axis, outside the data.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

__all__ = ["Truth", "read_truth", "draw_truth", "TRUTH_STYLE"]

#: the one style of truth on every figure: colour, span opacity, span hatch, onset line style
TRUTH_STYLE: tuple[str, float, str, Literal[":"]] = ("0.35", 0.18, "///", ":")


@dataclass
class Truth:
    """What a simulated log's ``/truth`` holds that a time axis can show."""

    #: (start, end, label) of the episodes a robot should respond to
    episodes: list[tuple[float, float, str]] = field(default_factory=list)
    #: (start, end) of the brief lapses
    lapses: list[tuple[float, float]] = field(default_factory=list)
    #: onset times of the true reactions
    onsets: list[float] = field(default_factory=list)
    #: what the episodes are ("stray", "misbehaviour")
    what: str = ""

    def __bool__(self) -> bool:
        return bool(self.episodes or self.lapses or self.onsets)


def read_truth(log: Any) -> Truth:
    """The drawable truth of a log (empty for a recorded one)."""
    truth = Truth()
    for path, what in (("/truth/stray", "stray"), ("/truth/misbehaviour", "misbehaviour")):
        if log.has(path):
            t = log.table(path)
            labels = [str(k) for k in t.get("kind", [])] or [f"section {s}" for s in t.get("section", [])]
            truth.episodes = [(float(a), float(b), lab) for a, b, lab in
                              zip(t["start"], t["end"], labels or [what] * len(t["start"]))]
            truth.what = what
            break
    if log.has("/truth/lapses"):
        t = log.table("/truth/lapses")
        truth.lapses = [(float(a), float(b)) for a, b in zip(t["start"], t["end"])]
    if log.has("/truth/reactions"):
        truth.onsets = [float(v) for v in log.table("/truth/reactions")["onset"]]
    return truth


def draw_truth(axes: Sequence[Any], truth: Truth, *, legend: bool = True) -> None:
    """Draw ``truth`` on every axis of a time-axis figure (see the module docstring)."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch  # lazy: matplotlib is heavy

    flat = [ax for ax in np.atleast_1d(np.asarray(axes, dtype=object)).ravel() if ax is not None]
    seen: set[tuple[float, ...]] = set()
    axes = []
    for ax in flat:  # a twin axis shares its host's box: shade each panel once
        box = tuple(round(v, 6) for v in ax.get_position().bounds)
        if box not in seen:
            seen.add(box)
            axes.append(ax)
    if not truth or not axes:
        return
    color, alpha, hatch, line = TRUTH_STYLE
    for ax in axes:
        for a, b, _ in truth.episodes:
            ax.axvspan(a, b, facecolor=color, alpha=alpha, hatch=hatch, edgecolor=color,
                       linewidth=0, zorder=0.5)
        for a, b in truth.lapses:
            ax.axvspan(a, b, ymin=0.96, ymax=1.0, color=color, alpha=0.6, linewidth=0)
        for t in truth.onsets:
            ax.axvline(t, color=color, linestyle=line, linewidth=1.0, zorder=0.6)
    if not legend:
        return
    handles: list[Any] = []
    if truth.episodes:
        handles.append(Patch(facecolor=color, alpha=alpha + 0.2, hatch=hatch,
                             label=f"truth: {truth.what}"))
    if truth.lapses:
        handles.append(Patch(color=color, alpha=0.6, label="truth: brief lapse (top ticks)"))
    if truth.onsets:
        handles.append(Line2D([], [], color=color, linestyle=line, label="truth: reaction onset"))
    fig = axes[0].figure
    fig.legend(handles=handles, loc="lower right", bbox_to_anchor=(1.0, 1.0), ncol=len(handles), frameon=False,
               fontsize="small", bbox_transform=axes[0].transAxes)
