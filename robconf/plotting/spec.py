"""Figures of a task spec and of role-change parameters.

:func:`plot_spec_shapes` draws the reward/penalty shape of every arc of a task spec (thesis
Fig 4.3, 4.7, 4.9 ...): one panel per component, the amount each arc moves into or out of
φ per step against the observation it reads. :func:`plot_omega_curves` draws the three ω
terms of a role-change parameter set against their inputs (thesis Fig 5.1-5.3).

Artists carry a ``gid``: ``arc:<component>:<penalties|rewards>:<i>`` and ``omega1`` ...
``omega3``, so tests and users can find them.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["plot_spec_shapes", "plot_omega_curves"]

_KIND_COLOUR = {"penalties": "#d62728", "rewards": "#2ca02c"}


def plot_spec_shapes(spec: Any, *, n: int = 400, title: str | None = None):
    """The shape of every arc of a task spec, one panel per component.

    Parameters
    ----------
    spec : robconf.scoring.spec.TaskSpec
        Each arc draws itself (``arc.amount``) over the range its shape asks for
        (``arc.shape_class.plot_range``).
    n : int
        Points per curve.
    title : str, optional

    Returns
    -------
    fig : matplotlib Figure
    axes : list of Axes
        One per component, in the spec's order.
    """
    from . import use_agg

    use_agg()
    import matplotlib.pyplot as plt

    names = list(spec.components)
    cols = min(3, len(names))
    rows = -(-len(names) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.0 * rows), squeeze=False)
    flat = list(axes.ravel())
    for ax in flat[len(names):]:
        ax.set_visible(False)
    for ax, name in zip(flat, names):
        comp = spec.components[name]
        # each shape says which range shows it whole (Shape.plot_range)
        ranges = [arc.shape_class.plot_range(arc.params()) for _, _, arc in comp.arcs()]
        observed = sorted({arc.observe for _, _, arc in comp.arcs()})
        for kind, i, arc in comp.arcs():
            params = arc.params()
            # one x range per panel: the union of its arcs' (arcs of one observation meet)
            lo, hi = (min(r[0] for r in ranges), max(r[1] for r in ranges)) if len(observed) == 1 else \
                arc.shape_class.plot_range(params)
            x = np.linspace(lo, hi, n)
            y = arc.amount(x, spec.arc_max(arc))
            sign = "−" if kind == "penalties" else "+"
            gate = f" when {arc.when}" if arc.when else ""
            ax.plot(x, y, color=_KIND_COLOUR[kind], ls="-" if i % 2 == 0 else "--", lw=1.4,
                    gid=f"arc:{name}:{kind}:{i}", label=f"{sign} {arc.shape}({arc.observe}){gate}")
        ax.axhline(spec.tau, color="0.5", lw=0.7, ls=":")
        ax.set_title(f"{name}{' (critical)' if comp.critical else ''}", loc="left", fontsize=10)
        ax.set_xlabel(observed[0] if len(observed) == 1 else "observation", fontsize=8)
        ax.set_ylabel("amount per step", fontsize=8)
        ax.grid(True, alpha=0.25)
        if comp.arcs():
            ax.legend(fontsize=7, frameon=False, loc="best")
        else:
            ax.text(0.5, 0.5, "no arcs", ha="center", va="center", transform=ax.transAxes, color="0.4")
    fig.suptitle(title or f"Task {spec.task}: reward (green) and penalty (red) shapes; τ = {spec.tau:g} dotted",
                 fontsize=10)
    fig.tight_layout()
    return fig, flat[:len(names)]


def plot_omega_curves(params: Any, omega_terms: Callable[..., Any], *, n: int = 401, title: str | None = None):
    """ω3 against C̄, ω2 against Ċ̄ and ω1 against C̈̄ of one parameter set (thesis Fig 5.1-5.3).

    Plotting sits below the domains: the caller hands over the role-change kernel, so this
    module does not import :mod:`robconf.role_change`.

    Parameters
    ----------
    params : robconf.role_change.RoleParams
        ``c_thresh``, ``sensitivity_rate``, ``sensitivity_accel``, ``omega_max``.
    omega_terms : callable
        ``omega_terms(c_mean, c_rate, c_accel, params) -> (ω1, ω2, ω3, ...)`` on arrays
        (:func:`robconf.role_change.omega_terms`).
    n : int
        Points per curve.
    title : str, optional

    Returns
    -------
    (fig, axes)
        ``axes``: ``[ω3, ω2, ω1]``.
    """
    from . import use_agg

    use_agg()
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(12, 3.3))
    c_mean = np.linspace(0.0, 1.0, n)
    rate = np.linspace(-4 * params.sensitivity_rate, 4 * params.sensitivity_rate, n)
    accel = np.linspace(-4 * params.sensitivity_accel, 4 * params.sensitivity_accel, n)
    zeros = np.zeros(n)
    w3 = omega_terms(c_mean, zeros, zeros, params)[2]
    w2 = omega_terms(np.full(n, params.c_thresh), rate, zeros, params)[1]
    w1 = omega_terms(np.full(n, params.c_thresh), zeros, accel, params)[0]
    panels = ((axes[0], c_mean, w3, "omega3", "mean confidence C̄", f"C̄_thresh = {params.c_thresh:g}",
               params.c_thresh),
              (axes[1], rate, w2, "omega2", "rate Ċ̄ (1/s)", f"λ_Ċ = {params.sensitivity_rate:g} /s",
               params.sensitivity_rate),
              (axes[2], accel, w1, "omega1", "acceleration C̈̄ (1/s²)", f"λ_C̈ = {params.sensitivity_accel:g} /s²",
               params.sensitivity_accel))
    for k, (ax, x, y, gid, xlabel, note, mark) in enumerate(panels):
        ax.plot(x, y, color="#ff7f0e", lw=1.6, gid=gid)
        ax.axhline(0, color="0.4", lw=0.7, ls=":")
        ax.axvline(mark, color="0.4", lw=0.7, ls="--")
        if k:  # the sensitivity is where the term reaches half its maximum
            ax.axhline(params.omega_max[2 - k] / 2, color="0.6", lw=0.6, ls="--")
        ax.set_xlabel(xlabel)
        ax.set_ylabel(f"ω{3 - k}")
        ax.set_title(f"ω{3 - k}: {note}", loc="left", fontsize=9)
        ax.grid(True, alpha=0.25)
    fig.suptitle(title or "Role-change terms (thesis Fig 5.1-5.3)", fontsize=10)
    fig.tight_layout()
    return fig, list(axes)
