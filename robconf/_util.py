"""Small helpers shared across modules: signal addresses and runs of a boolean mask."""

from __future__ import annotations

import re

import numpy as np

from .exceptions import UsageError

__all__ = ["ADDRESS", "parse_address", "RANGE", "parse_range", "split_range", "format_index", "index_problem",
           "indexed_shape", "true_runs"]

#: ``stream/signal``, ``stream/signal[i]``, ``stream/signal[i, j]``, ``stream/signal[a:b]``
#: (a range, docs/method.md §4.1) or ``/group/dataset[...]``
ADDRESS = re.compile(r"^(?P<path>[^\[\]]+?)(?:\[(?P<index>[0-9,:\s]+)\])?$")

#: One element of an address's index: ``i`` (that element, the axis dropped) or ``a:b`` (a slice)
Index = tuple[int | slice, ...]


def parse_address(address: str) -> tuple[str, Index]:
    """Split a signal address into its path and element index.

    Parameters
    ----------
    address : str
        ``stream/signal``, ``stream/signal[i]``, ``stream/signal[a:b]`` or an absolute dataset
        path, with an optional index (one entry per axis after time, each ``i`` or ``a:b``).

    Returns
    -------
    path : str
        The address without its index.
    index : tuple of int or slice
        The element index (empty: the whole signal); a range ``a:b`` is ``slice(a, b)``, read
        by :func:`parse_range` (the syntax of the importer's ``--rows`` and ``--stream``).

    Examples
    --------
    >>> parse_address("robot/F_H[2]")
    ('robot/F_H', (2,))
    >>> parse_address("robot/X[7:10]")
    ('robot/X', (slice(7, 10, None),))
    >>> parse_address("/calibrated/grip/force")
    ('/calibrated/grip/force', ())

    Raises
    ------
    UsageError
        Not of the form ``path`` or ``path[i, ...]``, or a range that is not ``a:b`` with ``b > a``.
    """
    m = ADDRESS.match(str(address).strip())
    if not m:
        raise UsageError(f"bad signal address {address!r}", hint="use stream/signal, stream/signal[i] or [a:b]")
    index: list[int | slice] = []
    for item in m.group("index").split(",") if m.group("index") else ():
        if ":" in item:
            index.append(slice(*parse_range(item)))
        elif item.strip():
            index.append(int(item))
        else:
            raise UsageError(f"bad signal address {address!r}", hint="use stream/signal[i], [i, j] or [a:b]")
    return m.group("path").strip(), tuple(index)


def format_index(index: Index) -> str:
    """``(slice(7, 10), 2)`` -> ``"[7:10, 2]"``, as written in an address.

    Parameters
    ----------
    index : tuple of int or slice

    Returns
    -------
    str
    """
    return "[" + ", ".join(f"{i.start}:{i.stop}" if isinstance(i, slice) else str(i) for i in index) + "]"


def index_problem(index: Index, shape: tuple[int, ...]) -> str | None:
    """Why ``index`` cannot select from samples of ``shape`` (the axes after time), or None.

    Parameters
    ----------
    index : tuple of int or slice
    shape : tuple of int
        The shape of one sample.

    Returns
    -------
    str or None
        ``"index 3 out of range for axis 1 of size 3"``, ``"range 7:10 out of range ..."``.
    """
    if len(index) > len(shape):
        return f"index {format_index(index)} needs a signal with {len(index) + 1} axes, got samples of shape {shape}"
    for axis, (i, size) in enumerate(zip(index, shape)):
        if isinstance(i, slice) and i.stop > size:
            return f"range {i.start}:{i.stop} out of range for axis {axis + 1} of size {size}"
        if not isinstance(i, slice) and i >= size:
            return f"index {i} out of range for axis {axis + 1} of size {size}"
    return None


def indexed_shape(index: Index, shape: tuple[int, ...]) -> tuple[int, ...]:
    """Shape of one sample of ``shape`` after ``index`` (a valid one, see :func:`index_problem`).

    Parameters
    ----------
    index : tuple of int or slice
    shape : tuple of int

    Returns
    -------
    tuple of int
    """
    # basic indexing: an int drops its axis, a slice keeps it with its width
    return tuple(i.stop - i.start for i in index if isinstance(i, slice)) + tuple(shape[len(index):])


#: ``a:b`` (0-based, ``b`` excluded, like Python's slices without a step or negative ends)
RANGE = re.compile(r"^\s*(?P<start>[0-9]+)\s*:\s*(?P<stop>[0-9]+)\s*$")
#: ``name[a:b]``: a name followed by one range in brackets
_RANGED = re.compile(r"^(?P<name>[^\[\]]+?)\s*\[(?P<range>[^\[\]]*)\]\s*$")


def parse_range(text: str) -> tuple[int, int]:
    """``"a:b"`` -> ``(a, b)``: elements ``a`` to ``b - 1`` (0-based, end excluded).

    The one range syntax of robconf: ``--rows X:F=7:10``, ``--stream arm=X[0:13]`` and a
    spec's ``robot/X[7:10]`` (docs/method.md §4.1, §9) all read their ranges here. Both
    ends are required (the width of a signal is not known where a range is parsed), no
    step, no negative ends, and ``b > a`` (an empty range selects nothing).

    >>> parse_range("7:10")
    (7, 10)
    >>> parse_range(" 0 : 3 ")
    (0, 3)

    Raises
    ------
    UsageError
        Not two non-negative integers ``a:b`` with ``b > a``.
    """
    m = RANGE.match(str(text))
    if not m:
        raise UsageError(f"bad range {str(text)!r}", hint="use START:STOP, 0-based with STOP excluded, e.g. 7:10")
    start, stop = int(m.group("start")), int(m.group("stop"))
    if stop <= start:
        raise UsageError(f"empty range {start}:{stop}", hint="STOP must be greater than START (STOP is excluded)")
    return start, stop


def split_range(text: str) -> tuple[str, tuple[int, int] | None]:
    """``"X[7:10]"`` -> ``("X", (7, 10))``; a name without brackets -> ``(name, None)``.

    >>> split_range("robot/X[7:10]")
    ('robot/X', (7, 10))
    >>> split_range("X_dot")
    ('X_dot', None)

    Raises
    ------
    UsageError
        Brackets that do not hold one range ``a:b`` (see :func:`parse_range`).
    """
    text = str(text).strip()
    if "[" not in text and "]" not in text:
        return text, None
    m = _RANGED.match(text)
    if not m:
        raise UsageError(f"bad range in {text!r}", hint="use NAME[START:STOP], e.g. X[7:10]")
    return m.group("name").strip(), parse_range(m.group("range"))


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
