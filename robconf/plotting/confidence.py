"""The confidence figure (thesis Fig 4.14/4.15): observations and φ per component, then C."""

from __future__ import annotations

from typing import Any

import numpy as np

from .._util import true_runs

__all__ = ["plot_confidence"]


def _spans(ax: Any, time: np.ndarray, mask: np.ndarray, t_step: float, **kw: Any) -> None:
    """Shade the runs of ``mask`` (each to its last step plus one step, so one step shows)."""
    for a, b in zip(*true_runs(mask)):
        ax.axvspan(time[a], time[b - 1] + t_step, **kw)


def plot_confidence(result: Any, spec: Any, *, title: str | None = None, drop_below: float | None = None):
    """Draw what the robot observed, its perception φ of each component, and its confidence C.

    For each component one panel pair, like thesis Fig 4.14: the observations its arcs read
    (top) and φ (bottom, shaded where the component is disabled); last, C (Fig 4.15) with the
    marked-drop threshold.

    Parameters
    ----------
    result : robconf.scoring.confidence.ConfidenceResult
    spec : robconf.scoring.spec.TaskSpec
    title : str, optional
    drop_below : float, optional
        Draw this threshold on the C panel.

    Returns
    -------
    (fig, axes)
    """
    from . import use_agg

    use_agg()
    import matplotlib.pyplot as plt

    names = result.components
    n = len(names)
    fig, axes = plt.subplots(2 * n + 1, 1, sharex=True, figsize=(9, 1.7 * (2 * n + 1) + 0.6), squeeze=False)
    axes = axes[:, 0]
    t = result.time
    obs = result.observations.values if result.observations is not None else {}
    for j, name in enumerate(names):
        comp = spec.components[name]
        ax_o, ax_p = axes[2 * j], axes[2 * j + 1]
        seen: list[str] = []
        for _, _, arc in comp.arcs():
            if arc.observe not in seen and arc.observe in obs:
                seen.append(arc.observe)
        for oname in seen:
            ax_o.plot(t, obs[oname], lw=0.9, label=oname)
        if seen:
            ax_o.legend(loc="upper right", fontsize=7, frameon=False)
        ax_o.set_ylabel("observed", fontsize=8)
        ax_o.set_title(f"{name}{' (critical)' if comp.critical else f' (γ = {comp.weight:g})'}", fontsize=9, loc="left")
        ax_p.plot(t, result.phi[:, j], color="C3", lw=1.2)
        ax_p.set_ylim(-0.05, 1.05)
        ax_p.set_ylabel("φ", fontsize=9)
        if result.enabled is not None and comp.enabled is not None:
            _spans(ax_p, t, ~result.enabled[:, j], spec.t_step, color="0.85", lw=0, label="disabled")
    ax_c = axes[-1]
    ax_c.plot(t, result.C, color="k", lw=1.3, label="C")
    if drop_below is not None:
        ax_c.axhline(drop_below, color="C3", lw=0.8, ls="--", label=f"{drop_below:g}")
    ax_c.set_ylim(-0.05, 1.05)
    ax_c.set_ylabel("C", fontsize=9)
    ax_c.set_xlabel("time (s)")
    ax_c.legend(loc="lower left", fontsize=7, frameon=False)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig, axes
