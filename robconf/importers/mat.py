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

from .._logging import logger
from ..exceptions import DataError
from ..io._guards import check_read_size
from . import SourceRecord, SourceStream, file_sha256, signal_name_from
from .errors import OptionError
from .mat_records import check_cells, kind_of, parse_rows, pick_record, record_arrays, records_of, split_rows

__all__ = ["plan_mat", "load_mat", "record_count", "describe_mat", "TIME_VARIABLES", "DT_VARIABLES"]

#: variable / field names (case-insensitive) taken as time when none is named
TIME_VARIABLES = ("t", "time", "timestamp", "timestamps")
#: variable / field names (case-insensitive) taken as the sample time in seconds when none is named
DT_VARIABLES = ("dt", "ts", "sample_time", "sampling_time")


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

    _check_v5_sizes(path)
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


#: a compressed variable may inflate to this many bytes whatever its ratio ...
MAX_INFLATED_BYTES = 256 * 1024 * 1024
#: ... and beyond that, to at most this many times its compressed size (sensor data: 2-10)
MAX_INFLATE_RATIO = 100


def _check_v5_sizes(path: Path) -> None:
    """Refuse a v5 variable whose declared inflated size is a zip bomb, before inflating it.

    Each compressed variable (``miCOMPRESSED``) starts, once inflated, with the tag of its
    matrix, which says how many bytes it holds; only those first bytes are inflated here.
    """
    import struct
    import zlib

    with open(path, "rb") as fh:
        header = fh.read(128)
        if len(header) < 128 or header[:4] == b"\x00\x00\x00\x00":  # v4 files have no compression
            return
        order = "<" if header[126:128] == b"IM" else ">"
        offset = 128
        while True:
            tag = fh.read(8)
            if len(tag) < 8:
                return
            kind, nbytes = struct.unpack(order + "II", tag)
            if kind == 15:  # miCOMPRESSED
                head = zlib.decompressobj().decompress(fh.read(min(nbytes, 4096)), 8)
                if len(head) == 8:
                    declared = struct.unpack(order + "II", head)[1]
                    check_read_size(declared, f"{path}: variable at byte {offset}", "compressed variable")
                    if declared > max(MAX_INFLATED_BYTES, MAX_INFLATE_RATIO * nbytes):
                        raise DataError(
                            f"compressed variable inflates to {declared / 1e6:.0f} MB from {nbytes / 1e6:.2g} MB "
                            f"(more than {MAX_INFLATE_RATIO} times, above {MAX_INFLATED_BYTES >> 20} MB)",
                            f"{path}: variable at byte {offset}",
                            "a MATLAB file this compressible is refused as a zip bomb; save it with -v7.3 or "
                            "without compression (-v6)",
                        )
            offset += 8 + nbytes + (-nbytes % 8 if kind != 15 else 0)
            fh.seek(offset)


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


def record_count(path: str | os.PathLike) -> int | None:
    """How many records the struct or cell array(s) of a .mat file hold (None: none).

    Raises
    ------
    DataError
        Arrays of records of different lengths (one record index cannot pick from all).
    """
    arrays = record_arrays(load_mat(path)[0])
    if not arrays:
        return None
    counts = {len(v) for v in arrays.values()}
    if len(counts) > 1:
        raise DataError("arrays of records of different lengths", str(path),
                        ", ".join(f"{k}: {len(v)}" for k, v in arrays.items()) + "; import them one record at a time")
    return counts.pop()


def _select_record(tree: dict[str, Any], record: int | None, path: Path) -> tuple[dict[str, Any], set[str], list[str]]:
    """Replace every record array by its element ``record``; (tree, matrix records, notes)."""
    arrays = record_arrays(tree)
    if not arrays:
        if record is not None:
            raise OptionError("record", f"{{record}} {record} given but {path.name} holds no struct or cell array "
                              "of records", str(path), "variables: " + ", ".join(tree))
        return tree, set(), []
    check_cells(arrays, str(path))
    name, items = next(iter(arrays.items()))
    if record is None:
        is_struct_array = isinstance(items, list) and any(items is v for v in _values(tree))
        kind, first = ("struct array", "(1)") if is_struct_array else ("cell array", "{{1}}")
        raise OptionError(
            "record",
            f"{name} is a {kind} of {len(items)} records",
            str(path),
            f"pick one with {{record}} i (0 to {len(items) - 1}; 0 is MATLAB's {name}{first}), "
            "or write one log per record with an output name holding {{record}}, e.g. 'name_{{record}}.h5'",
        )
    notes = []
    for name, items in arrays.items():
        if record >= len(items):
            raise OptionError("record", f"{{record}} {record} is out of range: {name} has {len(items)} records "
                              f"(0 to {len(items) - 1})", str(path))
        notes.append(f"record {record} of {len(items)} of {name}")
    picked, matrices = pick_record(tree, record)
    return picked, matrices, notes


def _values(tree: Any) -> list[Any]:
    """Every value of a tree of structs (and of the first record of struct arrays in it)."""
    out = []
    for value in tree.values():
        out.append(value)
        first = value[0] if isinstance(value, list) and value else value
        if isinstance(first, dict):
            out += _values(first)
    return out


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
            skipped.append((name, kind_of(value)))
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
    dt_field: str | None = None,
    rate: float | None = None,
    rows: str | None = None,
) -> SourceStream:
    """Plan the import of one .mat file (one record of it) as one stream.

    Parameters
    ----------
    path : path-like
        A MATLAB .mat file (v4, v5/v6/v7 or v7.3).
    stream : str
        The stream name.
    record : int, optional
        Element of the struct or cell array(s) of records to import (0-based); required
        when there is one.
    time_axis : {"auto", "rows", "columns"}
        Along which axis of a MATLAB matrix samples run.
    time_variable : str, optional
        Variable or field holding time in seconds (dotted for a field, ``data.t``);
        default one named ``t``/``time``/``timestamp``.
    dt_field : str, optional
        Variable or field holding the record's sample time in seconds (a scalar per
        record, or a vector with one value per record); default one named ``dt``/``Ts``.
    rate : float, optional
        Samples per second (time = sample / rate from 0), for files without a time base;
        a warning names a record whose own time base disagrees with it.
    rows : str, optional
        Names of the rows of a matrix record, see :func:`.mat_records.parse_rows`.

    Raises
    ------
    ParameterError
        A record array without ``record`` (or out of range), no time base, a named time
        variable that is not there, ``rows`` that do not fit the matrix.
    DataError
        Not a readable .mat file, one without numeric variables, a ragged cell array.
    """
    path = Path(path)
    row_names = parse_rows(rows)
    if time_variable is not None and (rate is not None or dt_field is not None):
        other = "rate" if rate is not None else "dt_field"
        raise OptionError(other, f"give either {{time_field}} or {{{other}}}, not both")
    tree, version = load_mat(path)
    tree, matrix_records, notes = _select_record(tree, record, path)
    arrays, attrs, skipped = _flatten(tree)
    if not arrays:
        found = "; ".join(f"{w}: {why}" for w, why in skipped) or ", ".join(tree)
        raise DataError(
            "MATLAB file has no numeric variables with more than one sample",
            str(path),
            "robconf imports numeric arrays, numeric struct fields and struct or cell arrays of records"
            + (f"; found: {found}" if found else ""),
        )
    # A struct variable alone in the file: its fields are the signals (pos, not symbol_data.pos).
    tops = {name.split(".", 1)[0] for name in arrays}
    drop_prefix = len(tops) == 1 and all("." in name for name in arrays)
    short = (lambda k: k.split(".", 1)[1] if drop_prefix and "." in k else k)  # noqa: E731

    ready: dict[str, np.ndarray] = {}  # signals already samples-first (named rows)
    if row_names:
        targets = sorted(matrix_records) or [k for k, a in arrays.items() if a.ndim == 2 and not _is_vector(a.shape)]
        if len(targets) != 1:
            raise OptionError("rows", f"{{rows}} names the rows of one matrix, but {path.name} holds "
                              f"{len(targets)} ({', '.join(targets) or 'none'})", str(path),
                              "give a cell array of matrices, or a file holding one matrix")
        split, row_notes = split_rows(arrays.pop(targets[0]), row_names, targets[0], str(path), time_axis)
        ready.update(split)
        notes += row_notes

    time, own, time_key = _time_base(path, arrays, attrs, time_variable, dt_field, rate, record, short, skipped)
    # The number of samples: the time variable's length, else the length most arrays share.
    lengths = [len(a) for a in ready.values()]
    if time is not None:
        length = len(time)
    elif lengths:
        length = Counter(lengths).most_common(1)[0][0]
    else:
        votes = Counter(n for arr in arrays.values() for n in _length_options(arr.shape, time_axis))
        length = max(votes, key=lambda n: (votes[n], n))
    signals: dict[str, np.ndarray] = {}
    along_columns = []
    for name, arr in ready.items():
        if len(arr) == length:
            signals[name] = arr
        else:
            skipped.append((name, f"{len(arr)} samples, the stream has {length}"))
    for name, arr in arrays.items():
        oriented = _orient(arr, length, time_axis)
        if oriented is None:
            where = {"rows": "rows", "columns": "columns"}.get(time_axis, "rows or columns")
            skipped.append((name, f"shape {'x'.join(map(str, arr.shape))} has no {length} samples along {where}"
                           + ("" if time_axis != "rows" else "; samples may run along the columns (time_axis)")))
            continue
        if not _is_vector(arr.shape) and oriented.shape[0] != arr.shape[0]:
            along_columns.append(name)
        signals[signal_name_from(short(name))] = oriented
    if not signals:
        raise DataError("MATLAB file has no numeric signals of a common length", str(path),
                        "; ".join(f"{w}: {why}" for w, why in skipped) or None)
    if along_columns:
        notes.append("samples along columns (MATLAB k x T) for " + ", ".join(along_columns))
    if time is None and rate is None:
        assert own is not None  # _time_base refused a file without a time base
        time = np.arange(length) * own[1]
        notes.append(f"time from the {own[0]}")
    elif time is None and rate is not None:
        time = np.arange(length) / rate
        notes.append(f"time = sample / {rate:g} Hz from 0 s")
        if own is not None:
            _warn_rate(path, record, rate, length, own)
    else:
        notes.append(f"time from {time_key}")
    stream_attrs: dict[str, Any] = {"source_format": f"mat v{version}"}
    for key, value in attrs.items():
        stream_attrs[f"mat_{signal_name_from(short(key))}"] = value
    if record is not None:
        stream_attrs["mat_record"] = int(record)
    record_info = SourceRecord.of(path, f"mat v{version}", file_sha256(path))
    final_time = time

    def blocks():
        yield final_time, signals

    return SourceStream(
        name=stream,
        source=str(path) if record is None else f"{path} record {record}",
        signals=list(signals),
        blocks=blocks,
        attrs=stream_attrs,
        skipped=skipped,
        notes=notes,
        record=record_info,
        samples=length,
    )


def _named(keys: Any, wanted: str | None, auto: tuple[str, ...], short: Any) -> list[str]:
    """Keys equal to ``wanted`` (its last part, or the key without the struct's prefix), or
    whose last part is one of ``auto`` (case-insensitive) when nothing is wanted."""
    if wanted is not None:
        return [k for k in keys if wanted in (k, short(k))]
    return [k for k in keys if k.rsplit(".", 1)[-1].lower() in auto]


def _time_base(path: Path, arrays: dict[str, np.ndarray], attrs: dict[str, Any], time_variable: str | None,
               dt_field: str | None, rate: float | None, record: int | None, short: Any,
               skipped: list[tuple[str, str]]) -> tuple[np.ndarray | None, tuple[str, float] | None, str]:
    """(time vector or None; the record's own time base as (what, duration or sample time)
    or None; what a time vector comes from). Without a time vector, time comes from the
    rate, else from the sample time in the second item. Time variables are removed from
    ``arrays``, a sample time from ``attrs``."""
    vectors = {k: a for k, a in arrays.items() if _is_vector(a.shape)}
    times = _named(vectors, time_variable, TIME_VARIABLES, short)
    if time_variable is not None and not times:
        raise OptionError("time_field", f"no numeric vector {time_variable!r} for {{time_field}}", str(path),
                          "vectors: " + (", ".join(vectors) or "none"))
    steps: dict[str, float] = {}
    for k in _named(attrs, dt_field, DT_VARIABLES, short):
        if isinstance(attrs[k], (int, float)) and not isinstance(attrs[k], bool):
            steps[k] = float(attrs.pop(k))
    for k in _named(vectors, dt_field, DT_VARIABLES, short):
        if record is not None and vectors[k].size > record and k not in times:
            steps[k] = float(arrays.pop(k).ravel()[record])  # one sample time per record
    if dt_field is not None and not steps:
        raise OptionError("dt_field", f"no numeric scalar {dt_field!r} for {{dt_field}}", str(path),
                          "a sample time in seconds per record (a scalar field, or a vector of one value per record)")
    for k, dt in steps.items():
        if not (np.isfinite(dt) and dt > 0):
            raise DataError(f"sample time {k} = {dt:g} is not a positive number of seconds", str(path))
    own: tuple[str, float] | None = None
    if times:
        key = times[0]
        t = np.asarray(arrays.pop(key), dtype=np.float64).ravel()
        if rate is None or time_variable is not None:
            return t, None, f"variable {key!r}"
        skipped.append((key, f"time comes from the rate {rate:g} Hz"))
        own = (f"time variable {short(key)!r}", float(t[-1] - t[0]))
    elif steps:
        key, dt = next(iter(steps.items()))
        if rate is None:
            return None, (f"sample time {short(key)} = {dt:.4g} s", dt), ""
        own = (f"sample time {short(key)} = {dt:.4g} s", dt)
    elif rate is None:
        raise OptionError(
            "rate",
            "no time variable",
            str(path),
            "give the sampling rate with {rate} HZ (1 ms sample time: {rate} 1000), or name the time vector with "
            "{time_field} or the sample time with {dt_field}",
        )
    return None, own, ""


def _warn_rate(path: Path, record: int | None, rate: float, length: int, own: tuple[str, float]) -> None:
    """Warn when the given rate gives a record another duration than its own time base."""
    what, value = own
    given = (length - 1) / rate
    theirs = value * (length - 1) if what.startswith("sample time") else value
    if theirs > 0 and abs(given - theirs) > max(0.01 * theirs, 1.0 / rate):
        where = f"{path.name}" + (f" record {record}" if record is not None else "")
        logger.warning(
            f"{where}: the given rate {rate:g} Hz makes it {given:.4g} s long, but its own {what} gives "
            f"{theirs:.4g} s ({abs(given - theirs) / theirs:.0%} apart); the given rate is used"
        )


def describe_mat(path: str | os.PathLike) -> list[dict[str, Any]]:
    """What a .mat file holds, for ``import --list``: one item per variable, field and record
    array (``name``, ``kind``, ``depth``), the fields of a record array with the shape of
    that field in every record."""
    tree, _version = load_mat(path)
    items: list[dict[str, Any]] = []

    def shape(value: Any) -> str:
        return "x".join(map(str, value.shape)) if isinstance(value, np.ndarray) else kind_of(value)

    def walk(value: Any, name: str, depth: int) -> None:
        items.append({"name": name, "kind": kind_of(value), "depth": depth})
        records = None if isinstance(value, dict) else records_of(value)
        if records is not None and isinstance(records[0], dict):
            for field in records[0]:
                shapes = [shape(r.get(field)) for r in records]
                kind = kind_of(records[0][field])
                more = "" if len(set(shapes)) == 1 else " (per record: " + ", ".join(shapes) + ")"
                items.append({"name": field, "kind": kind + more, "depth": depth + 1})
        elif records is not None:
            items.append({"name": "cells", "kind": ", ".join(shape(r) for r in records), "depth": depth + 1})
        elif isinstance(value, dict):
            for field, sub in value.items():
                walk(sub, field, depth + 1)

    for name, value in tree.items():
        walk(value, name, 0)
    return items
