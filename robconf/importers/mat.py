"""MATLAB .mat import: v4 to v7 through SciPy, v7.3 (HDF5) through :func:`.mat73.read_mat73`.

Numeric variables and the numeric fields of structs (nested fields as ``a.b``) become the
signals of one stream. ``record`` picks one element of a struct array (0-based: MATLAB's
``s(1)`` is record 0). Samples run along the rows of a MATLAB matrix unless ``time_axis``
says ``columns`` (a 3xT matrix is T samples of 3 values); ``auto`` takes, for each matrix,
the axis whose length is the stream's number of samples (the length most variables share).
"""

from __future__ import annotations

import os
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import DataError, UsageError
from . import SourceRecord, SourceStream, file_sha256, signal_name_from

__all__ = ["plan_mat", "load_mat", "record_count", "TIME_VARIABLES"]

#: variable / field names (case-insensitive) taken as time when none is named
TIME_VARIABLES = ("t", "time", "timestamp", "timestamps")


def _is_v73(path: Path) -> bool:
    with open(path, "rb") as fh:
        head = fh.read(128)
    return head.startswith(b"MATLAB 7.3")


def load_mat(path: str | os.PathLike) -> tuple[dict[str, Any], str]:
    """Every variable of a .mat file as plain values, and the file's version.

    Values: numeric ndarray in MATLAB's shape (at least 2-D), ``str``, ``dict`` (scalar
    struct), ``list`` of dict (struct array), object ndarray (cell array), or ``None``
    (a MATLAB type robconf does not read).

    Raises
    ------
    DataError
        Not a MATLAB file, or a truncated or corrupt one.
    """
    path = Path(path)
    if path.stat().st_size == 0:
        raise DataError("MATLAB file is empty", str(path))
    if _is_v73(path):
        from .mat73 import read_mat73

        return read_mat73(path), "7.3"
    import scipy.io

    try:
        raw = scipy.io.loadmat(path, squeeze_me=False, struct_as_record=False, chars_as_strings=True)
    except NotImplementedError as exc:  # an HDF5 file without the v7.3 text header
        raise DataError("MATLAB file format not supported", str(path), str(exc)) from exc
    except Exception as exc:  # scipy raises many types on a bad file
        raise DataError(
            "not a readable MATLAB .mat file",
            str(path),
            f"{type(exc).__name__}: {exc}" if str(exc) else "truncated or corrupt",
        ) from exc
    header = raw.get("__header__", b"")
    version = "5" if isinstance(header, bytes) and header.startswith(b"MATLAB 5.0") else "4"
    return {k: _from_scipy(v) for k, v in raw.items() if not k.startswith("__")}, version


def _from_scipy(value: Any) -> Any:
    from scipy.io.matlab import mat_struct

    if isinstance(value, mat_struct):
        return {k: _from_scipy(getattr(value, k)) for k in value._fieldnames}
    if isinstance(value, str):
        return value
    if isinstance(value, np.ndarray):
        if value.dtype.kind == "U":
            return "".join(value.ravel().tolist())
        if value.dtype == object:
            items = value.ravel(order="F")
            if items.size and all(isinstance(v, mat_struct) for v in items):
                elements = [_from_scipy(v) for v in items]
                return elements[0] if len(elements) == 1 else elements
            out = np.empty(value.shape, dtype=object)
            for idx in np.ndindex(value.shape):
                out[idx] = _from_scipy(value[idx])
            return out
        if value.dtype.kind in "iufbc":
            return value
    return None


def _struct_arrays(tree: dict[str, Any]) -> dict[str, int]:
    """Dotted name -> number of records of every struct array in a file's tree."""
    arrays: dict[str, int] = {}

    def find(value: Any, name: str) -> None:
        if isinstance(value, list):
            arrays[name] = len(value)
            for field, sub in value[0].items():
                find(sub, f"{name}.{field}")
        elif isinstance(value, dict):
            for field, sub in value.items():
                find(sub, f"{name}.{field}" if name else field)

    find(tree, "")
    return arrays


def record_count(path: str | os.PathLike) -> int | None:
    """How many records the struct array(s) of a .mat file hold (None: no struct array).

    Raises
    ------
    UsageError
        Struct arrays of different lengths (one ``--record`` cannot pick from all).
    """
    arrays = _struct_arrays(load_mat(path)[0])
    if not arrays:
        return None
    counts = set(arrays.values())
    if len(counts) > 1:
        raise UsageError("struct arrays of different lengths", str(path),
                         ", ".join(f"{k}: {v}" for k, v in arrays.items()) + "; import them with --record i")
    return counts.pop()


def _select_record(tree: dict[str, Any], record: int | None, path: Path) -> tuple[dict[str, Any], list[str]]:
    """Replace every struct array by its element ``record``."""
    arrays = _struct_arrays(tree)
    notes: list[str] = []
    if not arrays:
        if record is not None:
            raise UsageError(f"--record {record} given but {path.name} holds no struct array", "--record",
                             "variables: " + ", ".join(tree))
        return tree, notes
    if record is None:
        name, count = next(iter(arrays.items()))
        raise UsageError(
            f"{name} is a struct array of {count} records",
            str(path),
            f"pick one with --record i (0 to {count - 1}; 0 is MATLAB's {name}(1)), "
            "or write one log per record with -o 'name_{record}.h5'",
        )
    for name, count in arrays.items():
        if record >= count:
            raise UsageError(f"--record {record} is out of range: {name} has {count} records (0 to {count - 1})",
                             "--record")
        notes.append(f"record {record} of {count} of struct array {name} (MATLAB {name}({record + 1}))")

    def pick(value: Any) -> Any:
        if isinstance(value, list):
            return pick(value[record])
        if isinstance(value, dict):
            return {k: pick(v) for k, v in value.items()}
        return value

    return pick(tree), notes


def _flatten(tree: dict[str, Any]) -> tuple[dict[str, np.ndarray], dict[str, Any], list[tuple[str, str]]]:
    """(numeric arrays by dotted path, scalar attrs, skipped) of a struct tree."""
    arrays: dict[str, np.ndarray] = {}
    attrs: dict[str, Any] = {}
    skipped: list[tuple[str, str]] = []

    def walk(value: Any, name: str) -> None:
        if isinstance(value, dict):
            for field, sub in value.items():
                walk(sub, f"{name}.{field}" if name else field)
        elif isinstance(value, str):
            attrs[name] = value
        elif value is None:
            skipped.append((name, "MATLAB type robconf does not read (sparse, object, function handle)"))
        elif isinstance(value, np.ndarray) and value.dtype == object:
            skipped.append((name, "cell array (not numeric)"))
        elif isinstance(value, np.ndarray):
            if value.dtype.kind == "c":
                skipped.append((name, "complex values"))
            elif value.size == 0:
                skipped.append((name, "empty"))
            elif value.size == 1:
                attrs[name] = value.ravel()[0].item()
            else:
                arrays[name] = value

    walk(tree, "")
    return arrays, attrs, skipped


def _is_vector(shape: tuple[int, ...]) -> bool:
    return len(shape) == 2 and 1 in shape


def _length_options(shape: tuple[int, ...], axis: str) -> list[int]:
    if _is_vector(shape):
        return [max(shape)]
    if axis == "rows":
        return [shape[0]]
    if axis == "columns":
        return [shape[1]]
    return sorted({shape[0], shape[1]}, reverse=True)


def _orient(arr: np.ndarray, length: int, axis: str) -> np.ndarray | None:
    """``arr`` with samples along the first axis, or None when it has no such axis."""
    shape = arr.shape
    if _is_vector(shape):
        return arr.ravel() if max(shape) == length else None
    if axis in ("rows", "auto") and shape[0] == length:
        return arr
    if axis in ("columns", "auto") and shape[1] == length:
        return np.moveaxis(arr, 1, 0)
    return None


def plan_mat(
    path: str | os.PathLike,
    stream: str,
    *,
    record: int | None = None,
    time_axis: str = "auto",
    time_variable: str | None = None,
    rate: float | None = None,
) -> SourceStream:
    """Plan the import of one .mat file as one stream.

    Parameters
    ----------
    path : path-like
        A MATLAB .mat file (v4, v5/v6/v7 or v7.3).
    stream : str
        The stream name.
    record : int, optional
        Element of the struct array(s) to import (0-based); required when there is one.
    time_axis : {"auto", "rows", "columns"}
        Along which axis of a MATLAB matrix samples run.
    time_variable : str, optional
        Variable or field holding time in seconds (dotted for a field, ``data.t``);
        default one named ``t``/``time``/``timestamp``, else ``rate`` is needed.
    rate : float, optional
        Samples per second (time = sample / rate from 0).

    Raises
    ------
    UsageError
        Struct array without ``record`` (or out of range), no time and no rate, a named
        time variable that is not there.
    DataError
        Not a readable .mat file, or one without numeric variables.
    """
    path = Path(path)
    tree, version = load_mat(path)
    tree, notes = _select_record(tree, record, path)
    arrays, attrs, skipped = _flatten(tree)
    if not arrays:
        raise DataError(
            "MATLAB file has no numeric variables with more than one sample",
            str(path),
            "robconf imports numeric arrays and numeric struct fields"
            + (f"; found: {', '.join(tree)}" if tree else ""),
        )
    # A struct variable alone in the file: its fields are the signals (pos, not symbol_data.pos).
    tops = {name.split(".", 1)[0] for name in arrays}
    drop_prefix = len(tops) == 1 and all("." in name for name in arrays)

    time_key = None
    if time_variable is not None:
        if rate is not None:
            raise UsageError("give either --time-column or --rate, not both", "robconf import")
        candidates = [k for k in arrays if k == time_variable or (drop_prefix and k.split(".", 1)[1] == time_variable)]
        if not candidates:
            raise UsageError(f"no numeric variable {time_variable!r}", str(path), "variables: " + ", ".join(arrays))
        time_key = candidates[0]
    else:
        auto = [k for k in arrays if k.rsplit(".", 1)[-1].lower() in TIME_VARIABLES and _is_vector(arrays[k].shape)]
        if auto and rate is None:
            time_key = auto[0]
        elif auto:
            for k in auto:
                skipped.append((k, f"time comes from --rate {rate:g}"))
                del arrays[k]
        elif rate is None:
            raise UsageError(
                "no time variable",
                str(path),
                "give the sampling rate with --rate HZ (1 ms sample time: --rate 1000), "
                "or name the time variable with --time-column",
            )
    if time_key is not None and not _is_vector(arrays[time_key].shape):
        raise DataError(f"time variable {time_key!r} is not a vector (shape {arrays[time_key].shape})", str(path))

    # The number of samples: the time variable's length, else the length most arrays share.
    if time_key is not None:
        length = max(arrays[time_key].shape)
    else:
        votes = Counter(n for arr in arrays.values() for n in _length_options(arr.shape, time_axis))
        length = max(votes, key=lambda n: (votes[n], n))
    signals: dict[str, np.ndarray] = {}
    along_columns = []
    for name, arr in arrays.items():
        if name == time_key:
            continue
        oriented = _orient(arr, length, time_axis)
        if oriented is None:
            where = {"rows": "rows", "columns": "columns"}.get(time_axis, "rows or columns")
            skipped.append((name, f"shape {'x'.join(map(str, arr.shape))} has no {length} samples along {where}"
                           + ("" if time_axis != "rows" else "; try --time-axis columns")))
            continue
        if not _is_vector(arr.shape) and oriented.shape[0] != arr.shape[0]:
            along_columns.append(name)
        key = name.split(".", 1)[1] if drop_prefix else name
        signals[signal_name_from(key)] = oriented
    if not signals:
        raise DataError("MATLAB file has no numeric signals of a common length", str(path),
                        "; ".join(f"{w}: {why}" for w, why in skipped) or None)
    if along_columns:
        notes.append("samples along columns (MATLAB k x T) for " + ", ".join(along_columns))
    if time_key is not None:
        time = np.asarray(arrays[time_key], dtype=np.float64).ravel()
        notes.append(f"time from variable {time_key!r}")
    else:
        time = np.arange(length) / rate
        notes.append(f"time = sample / {rate:g} Hz from 0 s")
    stream_attrs: dict[str, Any] = {"source_format": f"mat v{version}"}
    for key, value in attrs.items():
        stream_attrs[f"mat_{signal_name_from(key.split('.', 1)[1] if drop_prefix and '.' in key else key)}"] = value
    if record is not None:
        stream_attrs["mat_record"] = int(record)
    record_info = SourceRecord.of(path, f"mat v{version}", file_sha256(path))

    def blocks():
        yield time, signals

    return SourceStream(
        name=stream,
        source=str(path),
        signals=list(signals),
        blocks=blocks,
        attrs=stream_attrs,
        skipped=skipped,
        notes=notes,
        record=record_info,
    )
