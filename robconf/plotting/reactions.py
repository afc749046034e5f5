"""The reaction figure (thesis Fig 3.14/3.15): F_G, F_H and F_R with the detected events.

:func:`plot_reactions` draws one panel per signal, top to bottom: the grasp force F_G (raw
and filtered), the human's force F_H and the robot's force F_R (the last two when given).
Each detected onset is a vertical dashed line on every panel, coloured by kind (red
``unexpected``, blue ``human_initiated``, grey ``unknown``; a release is dotted); each peak
is a marker on F_G. Changes found in F_R and F_H are small triangles on their panels, and the
true onsets of a simulated log (``truth``) are black ticks under F_G. Legends stand right
of the panels: they never cover the data.

Artists carry a ``gid`` (``force``, ``filtered``, ``onset:<kind>``, ``peak``, ``truth``,
``robot-change``, ``human-change``) so tests and users can find them. matplotlib is imported
inside the function, which returns ``(fig, axes)`` and never shows.
"""

from __future__ import annotations

import numpy as np

__all__ = ["plot_reactions", "plot_force_relation", "KIND_COLOURS", "envelope"]

KIND_COLOURS = {"unexpected": "#d62728", "human_initiated": "#1f77b4", "unknown": "#7f7f7f"}
_MAX_POINTS = 200_000


def envelope(time: np.ndarray, values: np.ndarray, max_points: int = _MAX_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """At most ``max_points`` points that keep every spike: the min and max of each bin.

    A one-hour 1 kHz log is 3.6 M samples; drawing every one is slow and no sharper.

    Parameters
    ----------
    time : ndarray (T,)
        Sample times.
    values : ndarray (T,)
        The signal.
    max_points : int
        The most points returned.

    Returns
    -------
    time, values : ndarray
        The reduced curve (the input itself when it is short enough).
    """
    time = np.asarray(time, dtype=np.float64)
    values = np.asarray(values, dtype=np.float64)
    n = len(time)
    if n <= max_points:
        return time, values
    per = int(np.ceil(2 * n / max_points))
    m = n // per
    tb = time[: m * per].reshape(m, per)
    vb = values[: m * per].reshape(m, per)
    lo, hi = np.nanmin(vb, axis=1), np.nanmax(vb, axis=1)
    t = np.repeat(tb[:, 0], 2)
    v = np.column_stack([lo, hi]).ravel()
    return t, v


def plot_reactions(
    time: np.ndarray,
    force: np.ndarray,
    table: dict[str, np.ndarray],
    *,
    filtered: np.ndarray | None = None,
    filtered_time: np.ndarray | None = None,
    human: tuple[np.ndarray, np.ndarray] | None = None,
    robot: tuple[np.ndarray, np.ndarray] | None = None,
    human_events: np.ndarray | None = None,
    robot_events: np.ndarray | None = None,
    truth: dict[str, np.ndarray] | None = None,
    labels: dict[str, str] | None = None,
    unit: str | None = "N",
    title: str | None = None,
    window: tuple[float, float] | None = None,
):
    """Draw F_G (with onsets and peaks), F_H and F_R like thesis Fig 3.14.

    Parameters
    ----------
    time, force : ndarray
        The grasp force F_G.
    table : dict of ndarray
        The ``/reactions`` columns (:func:`robconf.reactions.ReactionDetector.detect`).
    filtered : ndarray, optional
        The filtered F_G, drawn over the raw one.
    filtered_time : ndarray, optional
        Its times (default ``time``; the detector may work at a lower rate).
    human, robot : (time, values), optional
        F_H and F_R; a vector signal is drawn per component.
    human_events, robot_events : ndarray, optional
        Times of the changes found in them.
    truth : dict, optional
        ``/truth/reactions`` of a simulated log (``onset`` column).
    labels : dict, optional
        Axis labels by panel (``force``, ``human``, ``robot``), e.g. the signal addresses.
    unit : str, optional
        Unit of F_G for its axis label.
    title : str, optional
    window : (t0, t1), optional
        Show only this time span (a magnified view like Fig 3.14b).

    Returns
    -------
    fig, axes
        ``axes`` is a list, F_G first.
    """
    from . import use_agg

    use_agg()
    import matplotlib.pyplot as plt

    labels = labels or {}
    panels = ["force"] + (["human"] if human is not None else []) + (["robot"] if robot is not None else [])
    fig, grid = plt.subplots(len(panels), 1, figsize=(11, 2.6 * len(panels) + 0.6), sharex=True, squeeze=False)
    axes = list(grid[:, 0])
    ax_f = axes[0]

    t, f = envelope(time, force)
    ax_f.plot(t, f, color="#9ecae1" if filtered is not None else "#1f77b4", lw=0.8, label="F_G", gid="force")
    if filtered is not None:
        tf, ff = envelope(time if filtered_time is None else filtered_time, filtered)
        ax_f.plot(tf, ff, color="#08519c", lw=1.2, label="F_G filtered", gid="filtered")
    ax_f.set_ylabel(labels.get("force", "F_G") + (f" ({unit})" if unit else ""))

    for key, series, events, gid in (("human", human, human_events, "human-change"),
                                     ("robot", robot, robot_events, "robot-change")):
        if series is None:
            continue
        ax = axes[panels.index(key)]
        ts, xs = np.asarray(series[0], dtype=np.float64), np.asarray(series[1], dtype=np.float64)
        cols = xs.reshape(len(xs), -1)
        for j in range(cols.shape[1]):
            te, xe = envelope(ts, cols[:, j])
            ax.plot(te, xe, lw=0.9, color="#2ca02c" if key == "human" else "#ff7f0e",
                    alpha=1.0 if cols.shape[1] == 1 else 0.5 + 0.5 / (j + 1),
                    label=(("F_H" if key == "human" else "F_R") + (f"[{j}]" if cols.shape[1] > 1 else "")))
        ax.set_ylabel(labels.get(key, "F_H" if key == "human" else "F_R") + " (N)")
        if events is not None and len(events):
            level = np.interp(events, ts, cols[:, 0])
            ax.plot(events, level, "v", color="black", ms=5, gid=gid,
                    label="change found" if key == "robot" else "change found")
        _legend_outside(ax)

    onset = np.asarray(table.get("onset", []), dtype=np.float64)
    kinds = np.asarray(table.get("kind", []), dtype=object)
    direction = np.asarray(table.get("direction", np.full(len(onset), "rise")), dtype=object)
    seen: set[str] = set()
    for o, k, d in zip(onset, kinds, direction):
        colour = KIND_COLOURS.get(str(k), "#7f7f7f")
        name = str(k) if d == "rise" else f"{k} (release)"
        for i, ax in enumerate(axes):
            ax.axvline(o, color=colour, ls="--" if d == "rise" else ":", lw=1.1, gid=f"onset:{k}",
                       label=(f"onset: {name}" if i == 0 and name not in seen else None))
        seen.add(name)
    if len(onset):
        ax_f.plot(table["peak_time"], table["peak"], "^", color="black", ms=6, gid="peak", label="peak")
    if truth is not None and len(truth.get("onset", [])):
        t_on = np.asarray(truth["onset"], dtype=np.float64)
        lo = np.nanmin(force) if np.isfinite(force).any() else 0.0
        ax_f.plot(t_on, np.full(len(t_on), lo), "|", color="black", ms=14, mew=2, gid="truth", label="true onset")
    _legend_outside(ax_f)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    if window is not None:
        axes[-1].set_xlim(*window)
    elif len(time):
        axes[-1].set_xlim(float(time[0]), float(time[-1]))
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig, axes


def _legend_outside(ax) -> None:
    """The panel's legend right of the axes, so it never covers the data (``tight_layout``
    makes room for it)."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, fontsize=8, frameon=False)


def plot_force_relation(time: np.ndarray, force: np.ndarray, human: tuple[np.ndarray, np.ndarray], *,
                        labels: tuple[str, str] = ("F_H", "F_G"), unit: str | None = "N", title: str | None = None,
                        max_points: int = 20000):
    """The grasp force F_G against the human's force F_H (thesis Fig 3.16), coloured by time.

    F_H (a vector signal: its norm) is sampled at F_G's times by linear interpolation.

    Parameters
    ----------
    time, force : ndarray
        F_G.
    human : (time, values)
        F_H.
    labels : (str, str)
        Axis names (x, y).
    unit : str, optional
    title : str, optional
    max_points : int
        At most this many points are drawn (evenly thinned).

    Returns
    -------
    (fig, ax)
        The points carry ``gid="fg-fh"`` (offsets: F_H, F_G).
    """
    from . import use_agg

    use_agg()
    import matplotlib.pyplot as plt

    th, vh = np.asarray(human[0], dtype=np.float64), np.asarray(human[1], dtype=np.float64)
    if vh.ndim > 1:
        vh = np.linalg.norm(vh.reshape(len(vh), -1), axis=1)
    t = np.asarray(time, dtype=np.float64)
    fg = np.asarray(force, dtype=np.float64).reshape(len(t), -1)[:, 0]
    inside = (t >= th[0]) & (t <= th[-1]) if len(th) else np.zeros(len(t), dtype=bool)
    t, fg = t[inside], fg[inside]
    fh = np.interp(t, th, vh) if len(t) else np.zeros(0)
    keep = np.isfinite(fg) & np.isfinite(fh)
    t, fg, fh = t[keep], fg[keep], fh[keep]
    stride = max(1, -(-len(t) // max_points))
    fig, ax = plt.subplots(figsize=(5.6, 4.6))
    points = ax.scatter(fh[::stride], fg[::stride], c=t[::stride], s=4, cmap="viridis", gid="fg-fh")
    fig.colorbar(points, ax=ax, label="time (s)")
    u = f" ({unit})" if unit else ""
    ax.set_xlabel(labels[0] + u)
    ax.set_ylabel(labels[1] + u)
    ax.grid(True, alpha=0.25)
    ax.set_title(title or f"{labels[1]} against {labels[0]}", loc="left", fontsize=10)
    fig.tight_layout()
    return fig, ax
