"""Figures of the role-change step (thesis Fig 5.8/5.11/5.13 and Fig 5.12).

:func:`plot_roles` draws, from top to bottom, the control value Ω; C̄ with ω1; C̄ with ω2;
C̄ with ω3; and the performance φ of every task component with the confidence C. Role-change
points are vertical lines on every panel (red: the robot takes control; blue: it gives it
back) and the spans where an enabling signal is on are shaded (coloured by path section
when the task has a 2-D path). :func:`plot_path` draws the blasting point's path on the wall
with the change points as red / blue circles. :func:`plot_role_change` and
:func:`plot_role_path` are the two figures of ``robconf roles --plot`` (what
``RolesResult.plot()`` and ``save_figures`` draw), from a role-change series, the confidence
it came from and the log's figure context (:func:`robconf.role_change.results.figure_context`).
This module imports no domain package (plotting is below them): the result passes what a
figure needs.

matplotlib is imported inside the functions; both return ``(fig, axes)`` and never show.
Artists carry a ``gid`` (``change-robot``, ``change-human``, ``enabled``, ``omega``,
``C_mean``, ``omega1`` ... ``phi:<component>``) so tests and users can find them.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["plot_roles", "plot_path", "plot_role_change", "plot_role_path", "spans", "nearest_segment",
           "run_sections", "SECTION_COLOURS", "ROBOT_COLOUR", "HUMAN_COLOUR"]

#: Section colours: green, red, blue, purple as in the thesis figures, then more (then repeated).
SECTION_COLOURS = ("#2ca02c", "#d62728", "#1f77b4", "#9467bd", "#8c564b", "#17becf", "#e377c2", "#bcbd22")
ROBOT_COLOUR = "red"
HUMAN_COLOUR = "blue"
_TERM_COLOUR = "#ff7f0e"


def spans(time: np.ndarray, mask: np.ndarray, labels: np.ndarray | None = None,
          t_step: float | None = None) -> list[tuple[float, float, Any]]:
    """Runs where ``mask`` is true: ``(start, end, label)``; a run also ends where the label changes.

    ``end`` is the time of the run's last step plus one step (so a one-step run is visible).
    """
    time = np.asarray(time, dtype=np.float64)
    mask = np.asarray(mask, dtype=bool)
    if len(time) == 0 or not mask.any():
        return []
    if t_step is None:
        t_step = float(np.median(np.diff(time))) if len(time) > 1 else 1.0
    lab = np.zeros(len(time), dtype=np.int64) if labels is None else np.asarray(labels)
    brk = np.ones(len(time), dtype=bool)
    brk[1:] = (mask[1:] != mask[:-1]) | (lab[1:] != lab[:-1])
    starts = np.flatnonzero(brk)
    ends = np.append(starts[1:], len(time)) - 1
    keep = mask[starts]
    return [(float(time[s]), float(time[e]) + t_step, (None if labels is None else lab[s].item()))
            for s, e in zip(starts[keep], ends[keep])]


def nearest_segment(points: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Index of the polyline segment nearest to each point (the path section it is on); -1 for NaN."""
    points = np.asarray(points, dtype=np.float64)
    path = np.asarray(path, dtype=np.float64)
    a, ab = path[:-1], np.diff(path, axis=0)
    len2 = np.einsum("sd,sd->s", ab, ab)
    ap = points[:, None, :] - a[None, :, :]
    with np.errstate(invalid="ignore", divide="ignore"):
        u = np.where(len2 > 0, np.clip(np.einsum("nsd,sd->ns", ap, ab) / len2, 0, 1), 0.0)
    diff = ap - u[..., None] * ab[None]
    d2 = np.einsum("nsd,nsd->ns", diff, diff)
    out = np.argmin(np.where(np.isnan(d2), np.inf, d2), axis=1)
    out[np.isnan(points).any(axis=1)] = -1
    return out


def run_sections(enabled: np.ndarray, segment: np.ndarray) -> np.ndarray:
    """Section of each step, taken per run of ``enabled`` as the run's most common nearest
    segment (-1 outside the runs).

    A section of the task is one press of the enabling button; near a corner the nearest
    segment flickers between two edges, so the run's majority names it.
    """
    enabled = np.asarray(enabled, dtype=bool)
    segment = np.asarray(segment)
    out = np.full(len(enabled), -1, dtype=np.int64)
    if not enabled.any():
        return out
    brk = np.flatnonzero(np.diff(np.concatenate(([0], enabled.astype(np.int8), [0]))))
    for s, e in zip(brk[::2], brk[1::2]):
        seg = segment[s:e]
        seg = seg[seg >= 0]
        if len(seg):
            out[s:e] = np.bincount(seg).argmax()
    return out


#: Change lines drawn at most per panel and direction: about one per pixel column of a wide
#: figure. More changes than this fall on the same pixels; the first of each column is drawn.
MAX_CHANGE_LINES = 2000


def decimate_times(times: np.ndarray, lo: float, hi: float, n: int = MAX_CHANGE_LINES) -> np.ndarray:
    """At most one of ``times`` (sorted) per each of ``n`` equal bins of ``[lo, hi]``: the first.

    >>> decimate_times(np.array([0.0, 0.1, 0.2, 5.0]), 0.0, 10.0, n=2)
    array([0., 5.])
    """
    times = np.asarray(times, dtype=np.float64)
    if len(times) <= n or not hi > lo:
        return times
    bins = np.minimum(((times - lo) / (hi - lo) * n).astype(np.int64), n - 1)
    first = np.ones(len(times), dtype=bool)
    first[1:] = bins[1:] != bins[:-1]
    return times[first]


#: Points per line beyond which a series is drawn from its per-column extremes (a figure is
#: ~1500 pixels wide; drawing 10^5 zig-zagging points per line takes seconds and shows nothing more).
MAX_LINE_POINTS = 3000


def decimate_line(t: np.ndarray, y: np.ndarray, n: int = MAX_LINE_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """A long series cut to about ``n`` points that draw the same: per block of consecutive
    samples its first, lowest, highest and last point (and a NaN where the block has one).

    >>> decimate_line(np.arange(8.0), np.array([0, 5, 1, 2, 9, 3, 4, 7.0]), n=4)[1]
    array([0., 9., 7.])
    """
    y = np.asarray(y, dtype=np.float64)
    if len(y) <= n:
        return np.asarray(t), y
    block = -(-len(y) // (n // 4))
    pad = -len(y) % block
    yb = np.concatenate((y, np.full(pad, np.nan))).reshape(-1, block)
    base = np.arange(yb.shape[0]) * block
    nan = np.isnan(yb)
    lo = np.argmin(np.where(nan, np.inf, yb), axis=1)
    hi = np.argmax(np.where(nan, -np.inf, yb), axis=1)
    last = np.minimum(block - 1, len(y) - 1 - base)
    picks = [base, base + lo, base + hi, base + last]
    gap = nan.any(axis=1) & (base + np.argmax(nan, axis=1) < len(y))
    picks.append((base + np.argmax(nan, axis=1))[gap])
    idx = np.unique(np.concatenate(picks))
    return np.asarray(t)[idx], y[idx]


def _line(ax, t: np.ndarray, y: np.ndarray, **kwargs: Any) -> None:
    ax.plot(*decimate_line(t, y), **kwargs)


def _change_lines(ax, times: np.ndarray, to: Sequence[str], span: tuple[float, float]) -> None:
    """The change points as vertical lines, one collection per direction (fast for many changes)."""
    who_to = np.asarray([str(v) for v in to])
    times = np.asarray(times, dtype=np.float64)
    for who, colour in (("robot", ROBOT_COLOUR), ("human", HUMAN_COLOUR)):
        sel = decimate_times(times[who_to == who], *span)
        if len(sel):
            ax.vlines(sel, 0, 1, transform=ax.get_xaxis_transform(), colors=colour, lw=1.4, linestyles="-",
                      alpha=0.9, zorder=5, gid=f"change-{who}")


def _shade(ax, shaded: list[tuple[float, float, Any]]) -> None:
    for t0, t1, label in shaded:
        colour = "0.6" if label is None else SECTION_COLOURS[int(label) % len(SECTION_COLOURS)]
        ax.axvspan(t0, t1, color=colour, alpha=0.13 if label is None else 0.16, lw=0, zorder=0, gid="enabled")


def plot_roles(
    result: Any,
    *,
    phi: np.ndarray | None = None,
    components: Sequence[str] = (),
    C: np.ndarray | None = None,
    enabled: np.ndarray | None = None,
    sections: np.ndarray | None = None,
    enabled_label: str = "enabling signal on",
    title: str | None = None,
    figsize: tuple[float, float] = (11.0, 12.0),
):
    """The role-change figure (thesis Fig 5.8 / 5.11 / 5.13).

    Parameters
    ----------
    result : robconf.role_change.RoleSeries
        Windows, ω terms, Ω, leader and change points.
    phi : ndarray (K, n_components), optional
        Performance of each component (``/confidence/phi``).
    components : sequence of str
        Their names.
    C : ndarray (K,), optional
        Confidence, drawn with φ.
    enabled : ndarray of bool (K,), optional
        Where an enabling signal is on (shaded).
    sections : ndarray of int (K,), optional
        Path section (0-based) of each step: shaded spans take the section's colour.
    enabled_label : str
        Legend text for the shaded spans.
    title : str, optional

    Returns
    -------
    fig : matplotlib Figure
    axes : list of Axes
        ``[Ω, C̄ & ω1, C̄ & ω2, C̄ & ω3, φ]``; the twin axes of the ω terms are in
        ``fig.roles_twin_axes``.
    """
    from . import use_agg

    use_agg()
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    p = result.params
    t = result.time
    n_panels = 5 if phi is not None and np.size(phi) else 4
    fig, axes = plt.subplots(n_panels, 1, figsize=figsize, sharex=True,
                             gridspec_kw={"height_ratios": [1.2, 1, 1, 1, 1.1][:n_panels]})
    axes = list(np.atleast_1d(axes))
    shaded = spans(t, enabled, sections, p.t_step) if enabled is not None else []
    ch_t, ch_to = result.change_time, result.change_to

    # Ω
    ax = axes[0]
    _line(ax, t, result.omega, color="black", lw=1.2, gid="omega", label="Ω")
    ax.axhline(0.0, color="0.4", lw=0.8, ls=":")
    if p.hysteresis > 0:
        for s in (-1, 1):
            ax.axhline(s * p.hysteresis, color="0.4", lw=0.8, ls="--", gid="hysteresis")
    ax.set_ylabel("control value Ω")
    finite = result.omega[np.isfinite(result.omega)]
    lim = 1.1 * max(float(np.max(np.abs(finite))) if len(finite) else 0.0, p.hysteresis, 10.0)
    ax.set_ylim(-lim, lim)  # symmetric: the sign of Ω is what decides
    if len(ch_t) == 0:
        ax.text(0.99, 0.06, "no role change", transform=ax.transAxes, ha="right", fontsize=9, color="0.25",
                gid="no-change")
    ax.set_title(title or "Confidence-based role change", loc="left", fontsize=11)

    # C̄ with each ω term (twin axes as in the thesis)
    twins = []
    terms = (("omega1", "ω1 (acceleration term)", result.omega1, f"λ_C̈ = {p.sensitivity_accel:g} /s²"),
             ("omega2", "ω2 (rate term)", result.omega2, f"λ_Ċ = {p.sensitivity_rate:g} /s"),
             ("omega3", "ω3 (confidence term)", result.omega3, f"C̄_thresh = {p.c_thresh:g}"))
    for ax, (gid, label, values, note) in zip(axes[1:4], terms):
        _line(ax, t, result.C_mean, color="black", lw=1.2, gid="C_mean")
        ax.set_ylabel("mean confidence C̄")
        ax.set_ylim(-0.05, 1.05)
        tw = ax.twinx()
        _line(tw, t, values, color=_TERM_COLOUR, lw=1.2, gid=gid)
        wmax = p.omega_max[int(gid[-1]) - 1]
        tw.set_ylim(-1.08 * wmax, 1.08 * wmax)
        tw.set_ylabel(label, color=_TERM_COLOUR)
        tw.tick_params(axis="y", colors=_TERM_COLOUR)
        tw.axhline(0.0, color=_TERM_COLOUR, lw=0.6, ls=":")
        ax.text(0.005, 0.06, note, transform=ax.transAxes, fontsize=8, color="0.25")
        twins.append(tw)
    axes[3].axhline(p.c_thresh, color="0.3", lw=0.8, ls="--", gid="c_thresh")

    # φ per component
    if n_panels == 5:
        ax = axes[4]
        phi = np.asarray(phi, dtype=np.float64).reshape(len(t), -1)
        names = list(components) or [f"component {i + 1}" for i in range(phi.shape[1])]
        cmap = plt.get_cmap("tab10")
        for i, name in enumerate(names):
            _line(ax, t, phi[:, i], lw=1.2, color=cmap(i % 10), gid=f"phi:{name}", label=f"φ {name}")
        if C is not None:
            _line(ax, t, C, color="black", lw=1.0, ls="--", gid="C", label="confidence C")
        ax.set_ylabel("performance φ")
        ax.set_ylim(-0.05, 1.05)
        ax.legend(loc="lower left", fontsize=8, ncol=min(4, len(names) + 1), framealpha=0.85)

    span = (float(t[0]), float(t[-1]) + p.t_step) if len(t) else (0.0, 1.0)
    for ax in axes:
        _shade(ax, shaded)
        _change_lines(ax, ch_t, ch_to, span)
        ax.grid(True, alpha=0.25)
    axes[-1].set_xlabel("time (s)")
    if len(t):
        axes[-1].set_xlim(t[0], t[-1] + p.t_step)

    handles: list[Any] = [Line2D([], [], color=ROBOT_COLOUR, lw=1.6, label="robot takes control"),
               Line2D([], [], color=HUMAN_COLOUR, lw=1.6, label="robot gives control back"),
               Line2D([], [], color="black", lw=1.2, label="Ω / C̄"),
               Line2D([], [], color=_TERM_COLOUR, lw=1.2, label="ω term (right axis)")]
    if shaded:
        labels = sorted({lab for _, _, lab in shaded if lab is not None})
        if labels:
            handles += [Patch(color=SECTION_COLOURS[int(lab) % len(SECTION_COLOURS)], alpha=0.35,
                              label=f"{enabled_label}, section {int(lab) + 1}") for lab in labels]
        else:
            handles.append(Patch(color="0.6", alpha=0.35, label=enabled_label))
    fig.legend(handles=handles, loc="upper center", ncol=4, fontsize=8.5, frameon=False,
               bbox_to_anchor=(0.5, 0.995))
    fig.tight_layout(rect=(0, 0, 1, 0.955))
    setattr(fig, "roles_twin_axes", twins)  # noqa: B010 (a Figure declares no such attribute)
    return fig, axes


def plot_path(
    points: np.ndarray,
    *,
    path: np.ndarray | None = None,
    change_points: np.ndarray | None = None,
    change_to: Sequence[str] | np.ndarray = (),
    sections: np.ndarray | None = None,
    unit: str = "m",
    title: str | None = None,
    figsize: tuple[float, float] = (8.0, 6.5),
):
    """The path of a 2-D point (e.g. the blasting point on the wall) with the role changes (Fig 5.12).

    Parameters
    ----------
    points : ndarray (N, 2)
        The point's trace (NaN rows are gaps).
    path : ndarray (P, 2), optional
        The reference path, drawn dashed.
    change_points : ndarray (M, 2), optional
        Where the point was at each role change.
    change_to : sequence of str
        ``robot`` (red circle) or ``human`` (blue circle) for each change point.
    sections : ndarray of int (N,), optional
        Section (0-based) of each point of the trace, for colour; -1 draws it grey.
    unit : str
        Unit of the coordinates, for the axis labels.

    Returns
    -------
    fig, ax
    """
    from . import use_agg

    use_agg()
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    points = np.asarray(points, dtype=np.float64)
    fig, ax = plt.subplots(figsize=figsize)
    handles: list[Any] = []
    if path is not None:
        path = np.asarray(path, dtype=np.float64)
        ax.plot(path[:, 0], path[:, 1], color="black", ls="--", lw=1.2, gid="reference-path")
        handles.append(Line2D([], [], color="black", ls="--", label="reference path"))
    if sections is None:
        ax.plot(points[:, 0], points[:, 1], color="0.3", lw=1.0, gid="trace")
        handles.append(Line2D([], [], color="0.3", label="actual path"))
    else:
        sections = np.asarray(sections)
        for sec in sorted(set(sections.tolist())):
            xy = np.where((sections == sec)[:, None], points, np.nan)  # NaN breaks the line elsewhere
            colour = "0.6" if sec < 0 else SECTION_COLOURS[sec % len(SECTION_COLOURS)]
            ax.plot(xy[:, 0], xy[:, 1], color=colour, lw=1.3, gid=f"trace:{sec}")
            if sec >= 0:
                handles.append(Line2D([], [], color=colour, lw=1.5, label=f"actual path, section {sec + 1}"))
            else:
                handles.append(Line2D([], [], color=colour, lw=1.5, label="actual path, not blasting"))
    if change_points is not None and len(change_points):
        cp = np.asarray(change_points, dtype=np.float64)
        to = np.asarray([str(v) for v in change_to])
        for who, colour, label in (("robot", ROBOT_COLOUR, "robot takes control"),
                                   ("human", HUMAN_COLOUR, "robot gives control back")):
            sel = to == who
            if sel.any():
                ax.plot(cp[sel, 0], cp[sel, 1], ls="none", marker="o", ms=11, mfc="none", mew=2.2,
                        color=colour, gid=f"change-{who}", zorder=6)
            handles.append(Line2D([], [], ls="none", marker="o", ms=9, mfc="none", mew=2, color=colour, label=label))
    ax.set_xlabel(f"x on the wall ({unit})")
    ax.set_ylabel(f"y on the wall ({unit})")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.25)
    ax.set_title(title or "Blasting path and role-change points", loc="left", fontsize=11)
    ax.legend(handles=handles, loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize=8.5, frameon=False)
    fig.tight_layout()
    return fig, ax


# --------------------------------------------------------------------------- the figures of `robconf roles --plot`
def _sections(time: np.ndarray, ctx: dict[str, Any]) -> tuple[bool, np.ndarray | None]:
    """Whether the shading goes by section, and the section of each grid step.

    Sections are the presses of the enabling button (thesis ch. 5: one press per section of
    the path), named by the path segment they follow. With fewer than two presses there is
    nothing to tell apart in time: plain shading, and the path coloured segment by segment.
    """
    path, enabled = ctx.get("path"), ctx.get("enabled")
    if enabled is None or len(spans(time, enabled)) < 2:
        return False, None
    if path is None:
        return True, None
    return True, run_sections(enabled, nearest_segment(path["grid_points"], path["polyline"]))


def plot_role_change(result: Any, conf: Any, ctx: dict[str, Any], *, title: str | None = None):
    """The role-change figure of a log (:func:`plot_roles` with its φ, C and enabling spans).

    Parameters
    ----------
    result : robconf.role_change.RoleSeries
    conf : robconf.role_change.results.ConfidenceData
        The confidence the series came from (φ per component, C).
    ctx : dict
        :func:`robconf.role_change.results.figure_context`.
    title : str, optional

    Returns
    -------
    (fig, axes)
    """
    _, sections = _sections(conf.time, ctx)
    fig, axes = plot_roles(result, phi=conf.phi, components=conf.components, C=conf.C, enabled=ctx.get("enabled"),
                           sections=sections, enabled_label=ctx.get("enabled_label", "enabling signal on"),
                           title=title)
    by = ctx.get("enabled_by") or {}
    if len(axes) == 5 and len(by) > 1:  # several conditions: each component's own spans, in its colour, on φ
        import matplotlib.pyplot as plt

        cmap = plt.get_cmap("tab10")
        for name, mask in by.items():
            colour = cmap(conf.components.index(name) % 10)
            for t0, t1, _ in spans(conf.time, mask, t_step=result.params.t_step):
                axes[4].axvspan(t0, t1, ymin=0, ymax=0.06, color=colour, alpha=0.6, lw=0, gid=f"enabled:{name}")
    return fig, axes


def plot_role_path(result: Any, conf: Any, ctx: dict[str, Any], *, title: str | None = None):
    """The path figure (Fig 5.12) of a log whose task has a 2-D path, or None.

    The trace is drawn at the robot's rate, coloured by the section of its grid step (or by
    its nearest path segment), with the point of every role change.

    Parameters
    ----------
    result : robconf.role_change.RoleSeries
    conf : robconf.role_change.results.ConfidenceData
    ctx : dict
        :func:`robconf.role_change.results.figure_context`; its ``path`` holds the trace
        (``time``, ``points``), the ``polyline``, the point at every grid step (``grid_points``)
        and the grid step of every trace sample (``trace_step``).
    title : str, optional

    Returns
    -------
    (fig, ax) or None
    """
    path = ctx.get("path")
    if path is None:
        return None
    by_runs, sections = _sections(conf.time, ctx)
    if by_runs and sections is not None:
        step = path["trace_step"]  # the grid step of each trace sample (−1 before the first)
        trace_sections = np.where(step < 0, -1, sections[np.maximum(step, 0)]).astype(np.int64)
    else:
        trace_sections = nearest_segment(path["points"], path["polyline"])
    idx = result.change_index
    return plot_path(path["points"], path=path["polyline"], change_points=path["grid_points"][idx],
                     change_to=result.change_to, sections=trace_sections,
                     title=(title + ": path" if title else None))
