"""JSON-safe values, shared by the summaries the CLI prints and the attributes steps write."""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from typing import Any

__all__ = ["jsonable"]


def jsonable(value: Any, *, allow_nan: bool = False) -> Any:
    """A JSON-safe copy: numpy scalars and arrays to Python, paths to str, tuples to lists.

    Parameters
    ----------
    value : Any
        Nested mappings, sequences, numpy values and plain values.
    allow_nan : bool
        Keep NaN and ±inf as floats (``json.dumps`` writes them as ``NaN`` / ``Infinity``,
        as the provenance attributes of robconf files always have); by default they become
        ``None`` (``null``), which every JSON reader accepts.

    Returns
    -------
    Any
        The copy, made of dict, list, str, int, float, bool and None.

    Examples
    --------
    >>> import numpy as np
    >>> jsonable({"a": np.float32(0.5), "b": (1, np.nan), 2: np.arange(2)})
    {'a': 0.5, 'b': [1, None], '2': [0, 1]}
    >>> jsonable([np.inf], allow_nan=True)
    [inf]
    """
    if hasattr(value, "tolist") and not isinstance(value, (str, bytes)):
        value = value.tolist()
    if isinstance(value, float):
        return value if allow_nan or math.isfinite(value) else None
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    if isinstance(value, Mapping):
        return {str(k): jsonable(v, allow_nan=allow_nan) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v, allow_nan=allow_nan) for v in value]
    return value
