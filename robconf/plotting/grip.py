"""Figures of the instrumented grip (thesis Fig 3.3b, 3.6 and 3.7).

:func:`plot_pressure_map` draws one frame of the pressure sensor as a heat map unrolled around
the bar (columns: the angle around the bar, 0 to 360°; rows: the position along it).
:func:`plot_grip_activity` draws the total pressure and the number of active cells over time,
with the established-grasp spans shaded (``gid="established"``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["plot_pressure_map", "plot_grip_activity", "peak_frames"]


def peak_frames(time: np.ndarray, total: np.ndarray, spans: Sequence[tuple[float, float]],
                max_panels: int = 8) -> tuple[list[int], list[str]]:
    """The frame of highest total pressure in each span (the whole recording without spans),
    at most ``max_panels``: their indices and panel labels (what :func:`plot_pressure_map` shows).

    Parameters
    ----------
    time : ndarray (T,)
        Frame times, s.
    total : ndarray (T,)
        Total pressure per frame.
    spans : sequence of (float, float)
        Time spans (start, end) to pick one frame from each; empty: the whole recording.
    max_panels : int
        The most frames returned.

    Returns
    -------
    indices : list of int
        The chosen frames.
    labels : list of str
        One panel label per frame.
    """
    time, total = np.asarray(time, dtype=np.float64), np.asarray(total, dtype=np.float64)
    chosen = list(spans[:max_panels]) or ([(float(time[0]), float(time[-1]))] if len(time) else [])
    picks, labels = [], []
    for k, (a, b) in enumerate(chosen):
        sel = np.flatnonzero((time >= a) & (time <= b) & np.isfinite(total))
        if len(sel):
            i = int(sel[np.argmax(total[sel])])
            picks.append(i)
            labels.append(f"grasp {k + 1} at {time[i]:.1f} s" if spans else f"peak frame at {time[i]:.1f} s")
    return picks, labels


def plot_pressure_map(frames: Sequence[np.ndarray], labels: Sequence[str], *, unit: str | None = None,
                      title: str | None = None):
    """Pressure frames as heat maps unrolled around the bar, side by side (one per subject/position).

    Parameters
    ----------
    frames : sequence of ndarray (rows, cols)
        One sensor frame each; columns go around the bar.
    labels : sequence of str
        Each panel's title (subject, position ...).
    unit : str, optional
        The colour bar's unit.
    title : str, optional

    Returns
    -------
    (fig, axes)
        The images carry ``gid="pressure"``; all share one colour scale.
    """
    from . import use_agg

    use_agg()
    import matplotlib.pyplot as plt

    maps = [np.asarray(f, dtype=np.float64) for f in frames]
    n = max(1, len(maps))
    fig, grid = plt.subplots(1, n, figsize=(min(3.0 * n + 1.2, 15), 3.4), squeeze=False)
    axes = list(grid[0])
    vmax = max([float(np.nanmax(f)) for f in maps if f.size] + [1e-12])
    image = None
    for ax, frame, label in zip(axes, maps, labels):
        rows, cols = frame.shape
        image = ax.imshow(frame, origin="lower", aspect="auto", cmap="viridis", vmin=0, vmax=vmax,
                          extent=(0, 360, 0, rows), interpolation="nearest", gid="pressure")
        ax.set_title(label, fontsize=9)
        ax.set_xticks([0, 180, 360] if n > 3 else [0, 90, 180, 270, 360])
        ax.tick_params(labelsize=7)
    axes[0].set_ylabel("cell along the bar", fontsize=8)
    fig.supxlabel("angle around the bar (°)", fontsize=9)
    if image is not None:
        fig.colorbar(image, ax=axes, label=f"pressure ({unit})" if unit else "pressure", shrink=0.9)
    if title:
        fig.suptitle(title, fontsize=10)
    return fig, axes


def plot_grip_activity(time: np.ndarray, total: np.ndarray, active: np.ndarray,
                       established: Sequence[tuple[float, float]] = (), *, unit: str | None = None,
                       title: str | None = None):
    """Total pressure and active cells over time with the established-grasp spans (thesis Fig 3.7).

    Parameters
    ----------
    time, total, active : ndarray (T,)
    established : sequence of (start, end)
        Established-grasp spans, seconds (shaded on both panels).
    unit : str, optional
        Unit of the total.
    title : str, optional

    Returns
    -------
    (fig, axes)
        ``axes``: ``[total, active cells]``; lines ``gid="total"`` and ``gid="active"``.
    """
    from . import use_agg

    use_agg()
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(10, 4.4))
    axes[0].plot(time, total, color="C0", lw=0.9, gid="total")
    axes[0].set_ylabel(f"total pressure ({unit})" if unit else "total pressure")
    axes[1].plot(time, active, color="C2", lw=0.9, gid="active")
    axes[1].set_ylabel("active cells")
    axes[1].set_xlabel("time (s)")
    for ax in axes:
        for a, b in established:
            ax.axvspan(a, b, color="0.55", alpha=0.2, lw=0, gid="established")
        ax.grid(True, alpha=0.25)
    axes[0].set_title(title or ("Grip activity; shaded: established grasps" if len(established) else "Grip activity"),
                      loc="left", fontsize=10)
    fig.tight_layout()
    return fig, list(axes)
