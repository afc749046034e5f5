"""Small helpers shared across modules: signal addresses and runs of a boolean mask."""

from __future__ import annotations

import re

import numpy as np

from .exceptions import UsageError

__all__ = ["ADDRESS", "parse_address", "true_runs"]

#: ``stream/signal``, ``stream/signal[i]``, ``stream/signal[i, j]`` or ``/group/dataset[...]``
ADDRESS = re.compile(r"^(?P<path>[^\[\]]+?)(?:\[(?P<index>[0-9,\s]+)\])?$")


def parse_address(address: str) -> tuple[str, tuple[int, ...]]:
    """Split a signal address into its path and element index.

    Parameters
    ----------
    address : str
        ``stream/signal``, ``stream/signal[i]`` or an absolute dataset path, with an optional index.

    Returns
    -------
    path : str
        The address without its index.
    index : tuple of int
        The element index (empty: the whole signal).

    Examples
    --------
    >>> parse_address("robot/F_H[2]")
    ('robot/F_H', (2,))
    >>> parse_address("/calibrated/grip/force")
    ('/calibrated/grip/force', ())

    Raises
    ------
    UsageError
        Not of the form ``path`` or ``path[i, ...]``.
    """
    m = ADDRESS.match(str(address).strip())
    if not m:
        raise UsageError(f"bad signal address {address!r}", hint="use stream/signal or stream/signal[i]")
    index = tuple(int(i) for i in m.group("index").split(",")) if m.group("index") else ()
    return m.group("path").strip(), index


def true_runs(mask: np.ndarray, merge_gap: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Start and stop (exclusive) indices of the runs of True in ``mask``.

    Runs separated by at most ``merge_gap`` False samples are merged into one.

    Parameters
    ----------
    mask : ndarray of bool (T,)
        The samples.
    merge_gap : int
        Runs separated by at most this many False samples become one.

    Returns
    -------
    starts, stops : ndarray of int
        The first index of each run and the index after its last.

    Examples
    --------
    >>> true_runs(np.array([0, 1, 1, 0, 0, 1, 0, 1], dtype=bool))
    (array([1, 5, 7]), array([3, 6, 8]))
    >>> true_runs(np.array([0, 1, 1, 0, 0, 1, 0, 1], dtype=bool), merge_gap=1)
    (array([1, 5]), array([3, 8]))
    """
    m = np.concatenate(([False], np.asarray(mask, dtype=bool), [False])).astype(np.int8)
    d = np.diff(m)
    starts = np.flatnonzero(d == 1)
    stops = np.flatnonzero(d == -1)
    if len(starts) > 1 and merge_gap > 0:
        keep = np.concatenate([[True], starts[1:] - stops[:-1] > merge_gap])
        starts = starts[keep]
        stops = np.concatenate([stops[:-1][keep[1:]], stops[-1:]])
    return starts, stops
