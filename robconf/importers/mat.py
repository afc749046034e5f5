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
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._logging import logger
from ..exceptions import DataError
from ..io._guards import check_read_size
from . import SourceRecord, SourceStream, file_sha256, signal_name_from
from .errors import OptionError
from .mat73 import LazyArray
from .mat_records import check_cells, kind_of, parse_rows, pick_record, record_arrays, records_of, split_rows

__all__ = ["plan_mat", "load_mat", "record_count", "describe_mat", "TIME_VARIABLES", "DT_VARIABLES"]

#: variable / field names (case-insensitive) taken as time when none is named
TIME_VARIABLES = ("t", "time", "timestamp", "timestamps")
#: variable / field names (case-insensitive) taken as the sample time in seconds when none is named
DT_VARIABLES = ("dt", "ts", "sample_time", "sampling_time")
#: variable / field names (case-insensitive) taken as samples per second (FieldTrip's fsample)
RATE_VARIABLES = ("fsample", "fs", "srate", "sample_rate", "sampling_rate")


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


def record_count(path: str | os.PathLike, tree: dict[str, Any] | None = None) -> int | None:
    """How many records the struct or cell array(s) of a .mat file hold (None: none).

    Raises
    ------
    DataError
        Arrays of records of different lengths (one record index cannot pick from all).
    """
    arrays = record_arrays(load_mat(path)[0] if tree is None else tree)
    if not arrays:
        return None
    counts = {len(v) for v in arrays.values()}
    if len(counts) > 1:
        raise DataError("arrays of records of different lengths", str(path),
                        ", ".join(f"{k}: {len(v)}" for k, v in arrays.items()) + "; import them one record at a time")
    return counts.pop()


def _select_record(tree: dict[str, Any], record: int | None,
                   path: Path) -> tuple[dict[str, Any], set[str], list[str], list[str]]:
    """Replace every record array by its element ``record``; (tree, matrix records, notes,
    dotted names of the record arrays: what lies under them is the record's own)."""
    arrays = record_arrays(tree)
    if not arrays:
        if record is not None:
            raise OptionError("record", f"{{record}} {record} given but {path.name} holds no struct or cell array "
                              "of records", str(path), "variables: " + ", ".join(tree))
        return tree, set(), [], []
    check_cells(arrays, str(path))
    name, items = next(iter(arrays.items()))
    if record is None and all(len(v) == 1 for v in arrays.values()):
        record = 0  # one record (a FieldTrip 1x1 cell of trials): nothing to choose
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
    return picked, matrices, notes, list(arrays)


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
        elif isinstance(value, LazyArray):  # a large v7.3 array, still in the file
            arrays[name] = value  # type: ignore[assignment]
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


class _LazySamples:
    """A :class:`LazyArray` seen samples first (samples along MATLAB axis ``axis``)."""

    def __init__(self, lazy: LazyArray, axis: int, vector: bool):
        self.lazy, self.axis, self.vector = lazy, axis, vector
        rest = [n for i, n in enumerate(lazy.shape) if i != axis]
        self.shape = (lazy.shape[axis],) if vector else (lazy.shape[axis], *rest)

    def read(self, start: int, stop: int, h5: Any) -> np.ndarray:
        part = self.lazy.read(self.axis, start, stop, h5)
        return part.reshape(len(part)) if self.vector else part


def _orient(arr: np.ndarray, length: int, axis: str) -> np.ndarray | None:
    """``arr`` with samples along the first axis, or None when it has no such axis."""
    if isinstance(arr, LazyArray):
        if arr.ndim != 2:
            return None
        if _is_vector(arr.shape):
            along = int(np.argmax(arr.shape))
            return _LazySamples(arr, along, True) if arr.shape[along] == length else None
        if axis in ("rows", "auto") and arr.shape[0] == length:
            return _LazySamples(arr, 0, False)
        if axis in ("columns", "auto") and arr.shape[1] == length:
            return _LazySamples(arr, 1, False)
        return None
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
    if time_variable is not None and (rate is not None or dt_field is not None):
        other = "rate" if rate is not None else "dt_field"
        raise OptionError(other, f"give either {{time_field}} or {{{other}}}, not both")
    parse_rows(rows)  # a malformed --rows is refused before the file is read
    tree, version = load_mat(path)
    return _plan_tree(path, tree, version, stream, record=record, time_axis=time_axis,
                      time_variable=time_variable, dt_field=dt_field, rate=rate, rows=rows)


def _plan_tree(path: Path, tree: dict[str, Any], version: str, stream: str, *, record: int | None, time_axis: str,
               time_variable: str | None, dt_field: str | None, rate: float | None,
               rows: str | None) -> SourceStream:
    """:func:`plan_mat` on a file already read (``tree``, as :func:`load_mat` gives it)."""
    row_names = parse_rows(rows)
    tree, matrix_records, notes, prefixes = _select_record(tree, record, path)
    if record is None and prefixes:
        record = 0  # _select_record picked the only record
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
    scope = _Scope(prefixes, short)

    ready: dict[str, np.ndarray] = {}  # signals already samples-first (named rows)
    row_target = None
    if row_names:
        targets = sorted(matrix_records) or [k for k, a in arrays.items() if a.ndim == 2 and not _is_vector(a.shape)]
        if len(targets) != 1:
            raise OptionError("rows", f"{{rows}} without a FIELD: prefix names the rows of one matrix, but "
                              f"{path.name} holds {len(targets)} ({', '.join(targets) or 'none'})", str(path),
                              "name the matrix: {rows} FIELD:name=a:b,... (once per matrix)")
        row_target = (targets[0], arrays[targets[0]].size)
        matrix = np.asarray(arrays.pop(targets[0]))  # a large v7.3 matrix is read whole here
        split, row_notes = split_rows(matrix, row_names, targets[0], str(path), time_axis)
        ready.update(split)
        notes += row_notes

    base = _time_base(path, arrays, attrs, time_variable, dt_field, rate, record, scope, skipped)
    main = _main_data(arrays, row_target)
    # The number of samples: the record's time vector's length (even when --rate replaces its
    # values), else the length that keeps the main data (the largest matrix) in the stream.
    lengths = [len(a) for a in ready.values()]
    if base.length is not None:
        length = base.length
    elif lengths:
        length = Counter(lengths).most_common(1)[0][0]
    else:
        votes = Counter(n for arr in arrays.values() for n in _length_options(arr.shape, time_axis))
        options = _length_options(arrays[main].shape, time_axis) if main is not None else list(votes)
        length = max(options, key=lambda n: (votes[n], n))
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
            if name == main:
                raise DataError(
                    f"the main data {short(name)} ({'x'.join(map(str, arr.shape))}, the largest matrix) does not "
                    f"fit the time base ({length} samples from {base.describe(length)})",
                    str(path) if record is None else f"{path} record {record}",
                    "robconf does not import the side variables instead; check the time base, or the "
                    "axis samples run along (time_axis)",
                )
            continue
        if not _is_vector(arr.shape) and oriented.shape[0] != arr.shape[0]:
            along_columns.append(name)
        signals[signal_name_from(short(name))] = oriented
    if not signals:
        raise DataError("MATLAB file has no numeric signals of a common length", str(path),
                        "; ".join(f"{w}: {why}" for w, why in skipped) or None)
    if along_columns:
        notes.append("samples along columns (MATLAB k x T) for " + ", ".join(along_columns))
    time: np.ndarray
    if rate is not None:
        time = np.arange(length) / rate
        notes.append(f"time = sample / {rate:g} Hz from 0 s")
        if base.own is not None:
            _warn_rate(path, record, rate, length, base.own)
    elif base.time is not None:
        time = base.time
        notes.append(f"time from {base.key}")
    else:
        assert base.step is not None  # _time_base refused a file without a time base
        time = np.arange(length) * base.step
        notes.append(f"time from {base.key}")
    stream_attrs: dict[str, Any] = {"source_format": f"mat v{version}"}
    for key, value in attrs.items():
        stream_attrs[f"mat_{signal_name_from(short(key))}"] = value
    if record is not None:
        stream_attrs["mat_record"] = int(record)
    record_info = SourceRecord.of(path, f"mat v{version}", file_sha256(path))
    final_time = time
    lazy = [v for v in signals.values() if isinstance(v, _LazySamples)]

    def blocks():
        if not lazy:
            yield final_time, signals
            return
        from ..io._guards import open_hdf5_file

        step = min(v.lazy.piece_rows(v.axis) for v in lazy)
        with open_hdf5_file(path, "MATLAB v7.3 file", known_hdf5=True) as h5:
            for start in range(0, length, step):
                stop = min(length, start + step)
                yield final_time[start:stop], {k: (v.read(start, stop, h5) if isinstance(v, _LazySamples)
                                                   else v[start:stop]) for k, v in signals.items()}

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
        shapes={k: tuple(v.shape[1:]) for k, v in signals.items()},
    )


def _main_data(arrays: dict[str, np.ndarray], row_target: tuple[str, int] | None) -> str | None:
    """The variable holding most values among those that can be a time series (1-D or 2-D):
    the recording itself, which an import must never leave out for side variables. None when
    it is the matrix ``rows`` named (already split into signals)."""
    sizes = {k: a.size for k, a in arrays.items() if a.ndim <= 2}
    if not sizes:
        return None
    name = max(sizes, key=lambda k: sizes[k])
    if row_target is not None and row_target[1] >= sizes[name]:
        return None
    return name


@dataclass
class _Scope:
    """Which variables belong to the record (under one of ``prefixes``) and the short names."""

    prefixes: list[str]
    short: Callable[[str], str]

    def own(self, key: str) -> bool:
        """Whether ``key`` is a field of the record (not a file-level variable)."""
        return any(key == p or key.startswith(p + ".") for p in self.prefixes)

    def names(self, key: str) -> set[str]:
        """The names a user may give for ``key``: dotted, short, and relative to its record."""
        out = {key, self.short(key)}
        for p in self.prefixes:
            if key.startswith(p + "."):
                out.add(key[len(p) + 1:])
        return out

    def where(self, key: str) -> str:
        return "the record's" if self.own(key) else "the file's"


@dataclass
class _TimeBase:
    """The chosen time base: a vector (``time``), or a sample time (``step``); ``own`` is
    (what, duration or sample time) of the file's time base when ``--rate`` replaces it."""

    key: str
    time: np.ndarray | None = None
    step: float | None = None
    length: int | None = None
    own: tuple[str, float] | None = None

    def describe(self, length: int) -> str:
        return self.key if self.key else "the rate"


def _sample_time(value: np.ndarray | float) -> float:
    if isinstance(value, np.ndarray):
        return float(value[-1] - value[0]) / max(1, len(value) - 1)
    return float(value)


def _named(keys: Any, wanted: str | None, auto: tuple[str, ...], scope: _Scope) -> list[str]:
    """Keys a user's ``wanted`` names (dotted, short, or relative to the record), or whose
    last part is one of ``auto`` (case-insensitive) when nothing is wanted; the record's own
    fields first, then the file's variables (docs/method.md §9: the record's time wins)."""
    if wanted is not None:
        found = [k for k in keys if wanted in scope.names(k)]
    else:
        found = [k for k in keys if k.rsplit(".", 1)[-1].lower() in auto]
    return sorted(found, key=lambda k: not scope.own(k))


@dataclass
class _Candidate:
    key: str
    kind: str  # "vector" (a time vector), "step" (a sample time), "rate" (samples per second)
    value: Any
    own: bool

    @property
    def sample_time(self) -> float:
        return 1.0 / float(self.value) if self.kind == "rate" else _sample_time(self.value)

    def what(self) -> str:
        if self.kind == "vector":
            return f"time vector {self.key} ({len(self.value)} samples, {_sample_time(self.value):.4g} s apart)"
        if self.kind == "rate":
            return f"rate {self.key} = {float(self.value):.6g} Hz"
        return f"sample time {self.key} = {float(self.value):.4g} s"


def _candidates(path: Path, arrays: dict[str, np.ndarray], attrs: dict[str, Any], time_variable: str | None,
                dt_field: str | None, record: int | None, scope: _Scope) -> tuple[list[_Candidate], list[_Candidate]]:
    """(every time base the file holds, in precedence order; those the options name)."""
    vectors = {k: a for k, a in arrays.items() if _is_vector(a.shape)}
    scalars = {k: v for k, v in attrs.items() if isinstance(v, (int, float)) and not isinstance(v, bool)}
    per_record = {k: v for k, v in vectors.items() if record is not None and v.size > record}

    def found(wanted_time: str | None, wanted_dt: str | None, auto: bool) -> list[_Candidate]:
        out = []
        if auto or wanted_time is not None:
            out += [_Candidate(k, "vector", np.asarray(vectors[k], dtype=np.float64).ravel(), scope.own(k))
                    for k in _named(vectors, wanted_time, TIME_VARIABLES, scope)]
        if auto or wanted_dt is not None:
            out += [_Candidate(k, "step", scalars[k], scope.own(k))
                    for k in _named(scalars, wanted_dt, DT_VARIABLES, scope)]
            out += [_Candidate(k, "step", per_record[k].ravel()[record], False)  # one sample time per record
                    for k in _named(per_record, wanted_dt, DT_VARIABLES, scope) if not any(c.key == k for c in out)]
        if auto:
            out += [_Candidate(k, "rate", scalars[k], scope.own(k))
                    for k in _named(scalars, None, RATE_VARIABLES, scope)]
        order = {"vector": 0, "step": 1, "rate": 2}
        return sorted(out, key=lambda c: (not c.own, order[c.kind]))

    everything = found(None, None, True)
    named = found(time_variable, dt_field, False) if (time_variable or dt_field) else []
    if time_variable is not None and not named:
        raise OptionError("time_field", f"no numeric vector {time_variable!r} for {{time_field}}", str(path),
                          "vectors: " + (", ".join(vectors) or "none"))
    if dt_field is not None and not named:
        raise OptionError("dt_field", f"no numeric scalar {dt_field!r} for {{dt_field}}", str(path),
                          "a sample time in seconds per record (a scalar field, or a vector of one value per record)")
    for c in named + everything:
        if c.kind != "vector" and not (np.isfinite(c.value) and c.value > 0):
            what = "sample time" if c.kind == "step" else "rate"
            raise DataError(f"{what} {c.key} = {c.value:g} is not a positive number", str(path),
                            "seconds per sample" if c.kind == "step" else "samples per second")
    return everything, named


def _time_base(path: Path, arrays: dict[str, np.ndarray], attrs: dict[str, Any], time_variable: str | None,
               dt_field: str | None, rate: float | None, record: int | None, scope: _Scope,
               skipped: list[tuple[str, str]]) -> _TimeBase:
    """The time base of one record, by docs/method.md §9's precedence: the record's own time
    vector, then its own sample time (``dt``/``Ts``) or rate (``fsample``), then the file's;
    ``time_variable`` / ``dt_field`` choose among them (the record's first). A record and a
    file time base more than 1 % apart are named in a warning. The time variables found are
    removed from ``arrays``, sample times from ``attrs``."""
    everything, named = _candidates(path, arrays, attrs, time_variable, dt_field, record, scope)
    for c in everything + named:  # time vectors never become signals; scalars not used stay attributes
        arrays.pop(c.key, None)
    if not everything and not named:
        if rate is None:
            raise OptionError(
                "rate",
                "no time variable",
                str(path),
                "give the sampling rate with {rate} HZ (1 ms sample time: {rate} 1000), or name the time vector "
                "with {time_field} or the sample time with {dt_field}",
            )
        return _TimeBase(key="")
    chosen = (named or everything)[0]
    attrs.pop(chosen.key, None)
    for c in everything:
        if c.kind == "vector" and c.key != chosen.key:
            skipped.append((scope.short(c.key), f"time comes from the {chosen.what()}"))
    rival = next((c for c in everything if c.own != chosen.own), None)
    if rate is None and rival is not None:
        mine, theirs = chosen.sample_time, rival.sample_time
        if theirs > 0 and abs(mine - theirs) > 0.01 * theirs:
            where = path.name + (f" record {record}" if record is not None else "")
            logger.warning(
                f"{where}: {scope.where(chosen.key)} own {chosen.what()} and {scope.where(rival.key)} "
                f"{rival.what()} differ by {abs(mine - theirs) / theirs:.0%}; {scope.where(chosen.key)} is used "
                f"({chosen.key})"
            )
    length = len(chosen.value) if chosen.kind == "vector" else None
    if rate is not None:
        if chosen.kind == "vector":
            skipped.append((scope.short(chosen.key), f"time comes from the rate {rate:g} Hz"))
            own = (f"time variable {chosen.key!r}", _sample_time(chosen.value) * (len(chosen.value) - 1))
        else:
            own = (f"sample time {chosen.key} = {chosen.sample_time:.4g} s", chosen.sample_time)
        return _TimeBase(key="", length=length, own=own)
    if chosen.kind == "vector":
        return _TimeBase(key=f"variable {chosen.key!r}", time=np.asarray(chosen.value, dtype=np.float64).ravel(),
                         length=length)
    what = scope.where(chosen.key) + " " + chosen.what()
    return _TimeBase(key=what, step=chosen.sample_time)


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


def describe_mat(path: str | os.PathLike, **plan: Any) -> list[dict[str, Any]]:
    """What a .mat file holds, for ``import --list``: one item per variable, field and record
    array (``name``, ``kind``, ``depth``), the fields of a record array with the shape of
    that field in every record, then the time base and duration of each record (or of the
    file) as an import with the options ``plan`` (:func:`plan_mat`'s keywords) would take it."""
    tree, version = load_mat(path)
    items = _describe_tree(tree)
    count = record_count(path, tree)
    label = "time base" if count is None else "time base per record"
    items.append({"name": label, "kind": "as an import with these options takes it", "depth": 0})
    for i in [None] if count is None else range(count):
        items.append({"name": "file" if i is None else f"record {i}",
                      "kind": _time_base_text(Path(path), tree, version, i, plan), "depth": 1})
    return items


def _time_base_text(path: Path, tree: dict[str, Any], version: str, record: int | None, plan: dict[str, Any]) -> str:
    """``"sample time proc_data.dt = 0.01347 s: 1239 samples, 16.67 s"`` for one record."""
    from ..exceptions import RobconfError

    try:
        s = _plan_tree(path, tree, version, "x", record=record, **plan)
    except RobconfError as exc:
        return f"not importable as it is: {exc.what}"
    time, _values = next(iter(s.blocks()))
    base = next((n[len("time from "):] for n in s.notes if n.startswith("time from ")),
                next((n for n in s.notes if n.startswith("time = ")), "?"))
    return f"{base}: {s.samples} samples, {float(time[-1] - time[0]):.4g} s"


def _describe_tree(tree: dict[str, Any]) -> list[dict[str, Any]]:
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
