"""NumPy ``.npz`` import: the arrays of the archive become the signals of one stream.

Samples run along the first axis of every array. Time is the array named by
``time_variable``, else one named ``time``/``t``, else ``rate`` samples per second from 0 s.
Arrays are read one at a time, and only after their declared size has been checked (an
archive member may declare far more than the archive holds). Object arrays (pickles) are
never loaded.
"""

from __future__ import annotations

import os
import zipfile
from pathlib import Path

import numpy as np

from ..exceptions import DataError
from ..io._guards import check_read_size
from . import SourceRecord, SourceStream, file_sha256, signal_name_from
from .errors import OptionError

__all__ = ["plan_npz", "plan_npy"]

_TIME_NAMES = ("time", "t")


def _headers(path: Path) -> dict[str, tuple[tuple[int, ...], np.dtype]]:
    """Name -> (shape, dtype) of every ``.npy`` member, read from the member headers only."""
    out = {}
    try:
        with zipfile.ZipFile(path) as zf:
            for info in zf.infolist():
                if not info.filename.endswith(".npy"):
                    continue
                with zf.open(info) as fh:
                    out[info.filename[:-4]] = _read_header(fh, f"{path}:{info.filename}")
    except (zipfile.BadZipFile, ValueError, OSError, EOFError) as exc:
        raise DataError("not a readable NumPy .npz archive", str(path), f"{type(exc).__name__}: {exc}") from exc
    return out


def _read_header(fh, where: str) -> tuple[tuple[int, ...], np.dtype]:
    major, _minor = np.lib.format.read_magic(fh)
    read = np.lib.format.read_array_header_1_0 if major == 1 else np.lib.format.read_array_header_2_0
    shape, _fortran, dtype = read(fh)
    return tuple(shape), dtype


def plan_npy(path: str | os.PathLike, stream: str, *, rate: float | None = None) -> SourceStream:
    """Plan the import of one ``.npy`` array (one recording, samples along the first axis) as
    one stream with the signal ``data``; a ``.npy`` holds no time base, so ``rate`` is needed.

    Raises
    ------
    OptionError
        No rate.
    DataError
        Not a readable ``.npy`` file, not numeric (object arrays are never unpickled), a
        forged or empty shape.
    """
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            shape, dtype = _read_header(fh, str(path))
    except (ValueError, OSError, EOFError) as exc:
        raise DataError("not a readable NumPy .npy file", str(path), f"{type(exc).__name__}: {exc}") from exc
    name = "data"
    if dtype.kind not in "iufb" or dtype.hasobject:
        raise DataError(f"array holds {dtype} values, not numbers", str(path), "robconf imports numeric arrays")
    if any(int(d) < 0 for d in shape):
        raise DataError(f"array declares shape {shape}", str(path), "a dimension below 0: the file is corrupt")
    if len(shape) == 0 or shape[0] < 1 or 0 in shape[1:]:
        raise DataError(f"array has shape {shape}: no samples", str(path),
                        "samples run along the first axis, with at least one value each")
    check_read_size(int(np.prod(shape, dtype=np.int64)) * dtype.itemsize, str(path), "array")
    if rate is None:
        raise OptionError("rate", "a .npy file holds no time base", str(path),
                          "give the sampling rate with {rate} HZ")
    length = shape[0]

    def blocks():
        values = np.load(path, allow_pickle=False, mmap_mode="r")
        for start in range(0, length, 65536):  # bounded pieces of a memory-mapped array
            stop = min(length, start + 65536)
            yield np.arange(start, stop) / rate, {name: np.asarray(values[start:stop])}

    return SourceStream(
        name=stream,
        source=str(path),
        signals=[name],
        blocks=blocks,
        attrs={"source_format": "npy"},
        notes=[f"time = sample / {rate:g} Hz from 0 s", f"the array {'x'.join(map(str, shape))} as signal {name!r}"],
        record=SourceRecord.of(path, "npy", file_sha256(path)),
        samples=length,
        shapes={name: tuple(shape[1:])},
    )


def plan_npz(path: str | os.PathLike, stream: str, *, time_variable: str | None = None,
             rate: float | None = None) -> SourceStream:
    """Plan the import of one ``.npz`` archive as one stream.

    Raises
    ------
    OptionError
        No time array and no rate, both given, a named time array that is not there.
    DataError
        Not a readable archive, no numeric arrays, arrays of different lengths.
    """
    path = Path(path)
    headers = _headers(path)
    skipped: list[tuple[str, str]] = []
    numeric = {}
    for name, (shape, dtype) in headers.items():
        if dtype.kind not in "iufb" or dtype.hasobject:
            skipped.append((name, f"{dtype} values (not numeric)"))
        elif any(int(d) < 0 for d in shape):
            raise DataError(f"array {name} declares shape {tuple(shape)}", f"{path}:{name}",
                            "a dimension below 0: the archive is corrupt")
        elif len(shape) == 0 or shape[0] < 1:
            skipped.append((name, "a scalar or empty array"))
        elif 0 in shape[1:]:
            raise DataError(f"array {name} has shape {tuple(shape)}: no values per sample", f"{path}:{name}",
                            "every array needs at least one value per sample")
        else:
            check_read_size(int(np.prod(shape, dtype=np.int64)) * dtype.itemsize, f"{path}:{name}", "array")
            numeric[name] = shape
    if not numeric:
        raise DataError("archive has no numeric arrays", str(path),
                        "; ".join(f"{w}: {why}" for w, why in skipped) or "it is empty")
    if time_variable is not None and rate is not None:
        raise OptionError("rate", "give either {time_column} or {rate}, not both")
    times = [time_variable] if time_variable is not None else [n for n in numeric if n.lower() in _TIME_NAMES]
    if time_variable is not None and time_variable not in numeric:
        raise OptionError("time_column", f"no numeric array {time_variable!r}", str(path),
                          "arrays: " + ", ".join(numeric))
    time_key = times[0] if times and rate is None else None
    if time_key is None and rate is None:
        raise OptionError("rate", "no time array", str(path),
                          "give the sampling rate with {rate} HZ, or name the time array with {time_column}")
    length = numeric[time_key][0] if time_key else max(s[0] for s in numeric.values())
    signals = [n for n in numeric if n not in times]
    for name in list(signals):
        if numeric[name][0] != length:
            skipped.append((name, f"{numeric[name][0]} samples, the stream has {length}"))
            signals.remove(name)
    if not signals:
        raise DataError("archive has no signals besides time", str(path))
    notes = [f"time from array {time_key!r}" if time_key else f"time = sample / {rate:g} Hz from 0 s"]
    for name in times:
        if name != time_key:
            skipped.append((name, f"time comes from the rate {rate:g} Hz"))
    names = {name: signal_name_from(name) for name in signals}

    def blocks():
        with np.load(path, allow_pickle=False) as data:
            time = (np.asarray(data[time_key], dtype=np.float64).ravel() if time_key
                    else np.arange(length) / rate)
            yield time, {names[n]: data[n] for n in signals}

    return SourceStream(
        name=stream,
        source=str(path),
        signals=list(names.values()),
        blocks=blocks,
        attrs={"source_format": "npz"},
        skipped=skipped,
        notes=notes,
        record=SourceRecord.of(path, "npz", file_sha256(path)),
        samples=length,
        shapes={names[n]: tuple(numeric[n][1:]) for n in signals},
    )
