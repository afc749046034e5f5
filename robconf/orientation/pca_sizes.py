"""How many principal components keep 95 % of the variance, per training-set size (thesis Fig 3.8).

The model file's evaluation may hold these numbers already (:func:`find_components_by_size`
accepts any mapping in it with a ``sizes`` and a ``components`` entry); otherwise
:func:`components_by_size` computes them from the training frames with scikit-learn's PCA
on random subsets of growing size.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

__all__ = ["components_by_size", "find_components_by_size"]


def components_by_size(X: np.ndarray, sizes: Sequence[int] | None = None, *, variance: float = 0.95,
                       repeats: int = 3, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Components needed for ``variance`` on random subsets of ``X`` of each size.

    Parameters
    ----------
    X : ndarray (N, features)
        Training frames (normalised features).
    sizes : sequence of int, optional
        Subset sizes (default: 8 sizes spaced logarithmically from 20 frames to all of them).
    variance : float
        The share of the variance kept (thesis: 0.95).
    repeats : int
        Random subsets per size (the whole set once).
    seed : int

    Returns
    -------
    sizes : ndarray of int (S,)
    components : ndarray of int (S, repeats)
    """
    from sklearn.decomposition import PCA

    X = np.asarray(X, dtype=np.float64)
    n = len(X)
    wanted = np.unique(np.geomspace(max(min(20, n), 2), max(n, 2), 8).astype(int)) if sizes is None else sizes
    chosen = np.asarray([s for s in wanted if 2 <= s <= n], dtype=np.int64)
    rng = np.random.default_rng(seed)
    out = np.zeros((len(chosen), repeats), dtype=np.int64)
    for i, size in enumerate(chosen):
        for r in range(repeats):
            rows = rng.choice(n, size=int(size), replace=False) if size < n else np.arange(n)
            ratio = PCA().fit(X[rows]).explained_variance_ratio_
            out[i, r] = int(np.searchsorted(np.cumsum(ratio), variance - 1e-12) + 1)
    return chosen, out


def find_components_by_size(tree: Any) -> tuple[np.ndarray, np.ndarray] | None:
    """The first mapping in a model tree holding ``sizes`` (or ``frames``, as ``train-orientation
    --evaluate`` writes them) and ``components`` (equal lengths), or None."""
    if not isinstance(tree, Mapping):
        return None
    keys = {str(k).lower(): k for k in tree}
    size_key = next((keys[k] for k in keys if "size" in k or k == "frames"), None)
    comp_key = next((keys[k] for k in keys if "component" in k), None)
    if size_key is not None and comp_key is not None:
        sizes, comps = np.asarray(tree[size_key]), np.asarray(tree[comp_key])
        if sizes.ndim == 1 and comps.ndim >= 1 and len(comps) == len(sizes) and comps.dtype.kind in "iuf":
            return sizes.astype(float), comps.astype(float)
    for value in tree.values():
        found = find_components_by_size(value)
        if found is not None:
            return found
    return None
