"""Figures of the hand-orientation model (thesis Fig 3.8 and 3.10).

:func:`plot_pca_components` draws how many principal components keep a given share of the
variance against the training-set size; :func:`plot_posterior` draws the posterior
probability of every hand position over time, with the established-grasp frames shaded.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["plot_pca_components", "plot_posterior"]


def plot_pca_components(sizes: np.ndarray, components: np.ndarray, *, variance: float = 0.95,
                        title: str | None = None):
    """Principal components needed to keep ``variance`` of the variance, per training-set size (Fig 3.8).

    Parameters
    ----------
    sizes : ndarray (N,)
        Training-set sizes (frames).
    components : ndarray (N,) or (N, R)
        Components kept; with R repeats, the mean is drawn with the min-max range.
    variance : float
    title : str, optional

    Returns
    -------
    (fig, ax)
        The line carries ``gid="components"``.
    """
    from . import use_agg

    use_agg()
    import matplotlib.pyplot as plt

    sizes = np.asarray(sizes, dtype=np.float64)
    comp = np.asarray(components, dtype=np.float64).reshape(len(sizes), -1)
    fig, ax = plt.subplots(figsize=(6.5, 3.6))
    mean = comp.mean(axis=1)
    ax.plot(sizes, mean, marker="o", color="C0", lw=1.4, gid="components")
    if comp.shape[1] > 1:
        ax.fill_between(sizes, comp.min(axis=1), comp.max(axis=1), color="C0", alpha=0.2, lw=0)
    ax.set_xlabel("training-set size (frames)")
    ax.set_ylabel(f"components for {variance:.0%} variance")
    ax.grid(True, alpha=0.25)
    ax.set_title(title or "PCA components per data size (thesis Fig 3.8)", loc="left", fontsize=10)
    fig.tight_layout()
    return fig, ax


def plot_posterior(time: np.ndarray, probability: np.ndarray, classes: Sequence[Any],
                   established: np.ndarray | None = None, *, title: str | None = None):
    """Posterior probability of every hand position over time (thesis Fig 3.10).

    Parameters
    ----------
    time : ndarray (T,)
    probability : ndarray (T, n_classes)
        NaN outside a grasp.
    classes : sequence
        The position of each column.
    established : ndarray of bool (T,), optional
        Shaded where true (``gid="established"``).
    title : str, optional

    Returns
    -------
    (fig, ax)
        One line per position, ``gid="posterior:<class>"``.
    """
    from . import use_agg

    use_agg()
    import matplotlib.pyplot as plt

    from .._util import true_runs

    probability = np.asarray(probability, dtype=np.float64).reshape(len(time), -1)
    fig, ax = plt.subplots(figsize=(10, 3.6))
    cmap = plt.get_cmap("tab10")
    for j, cls in enumerate(classes):
        ax.plot(time, probability[:, j], lw=1.1, color=cmap(j % 10), gid=f"posterior:{cls}", label=f"position {cls}")
    if established is not None and len(time):
        step = float(np.median(np.diff(time))) if len(time) > 1 else 0.0
        for a, b in zip(*true_runs(np.asarray(established, dtype=bool))):
            ax.axvspan(time[a], time[b - 1] + step, color="0.55", alpha=0.15, lw=0, gid="established")
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("posterior probability")
    ax.grid(True, alpha=0.25)
    ax.legend(fontsize=7, ncol=min(8, len(classes)), loc="upper center", bbox_to_anchor=(0.5, -0.2), frameon=False)
    ax.set_title(title or "Posterior per hand position; shaded: established grasp", loc="left", fontsize=10)
    fig.tight_layout()
    return fig, ax
