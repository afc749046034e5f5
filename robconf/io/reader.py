"""Reading robconf logs (format version 1, docs/method.md §1): :func:`open_log` and :class:`LogReader`.

Opening validates the layout and raises one :class:`~robconf.exceptions.DataError` per
problem, naming the file and dataset. Every dataset read is hashed as it is read, so a
result's provenance says exactly what it came from.
"""

from __future__ import annotations

import atexit
import contextlib
import datetime as _dt
import hashlib
import operator
import os
import shutil
import sys
import tempfile
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from .._util import Index, format_index, index_problem, indexed_shape, parse_address
from ..exceptions import DataError, UsageError
from ._guards import (
    H5_ERRORS,
    NUMERIC_KINDS,
    attrs_dict,
    check_dataset,
    check_link,
    check_read_size,
    check_whole_read,
    corruption_as_data_error,
    decode,
    open_hdf5_file,
    raised_in_h5py,
)
from .files import disk_full_reason, escape_text, is_disk_full, new_temp_file

__all__ = ["FORMAT_NAME", "FORMAT_VERSION", "CHUNK_BYTES", "SignalInfo", "GroupData", "LogReader", "open_log"]

FORMAT_NAME = "robconf-log"
FORMAT_VERSION = 1

#: Bytes of a signal read per chunk when streaming (frames are grouped to about this size).
CHUNK_BYTES = 32 * 1024 * 1024
#: Time values checked per block while validating (keeps memory flat on huge logs).
_TIME_BLOCK = 1 << 20

@dataclass(frozen=True)
class SignalInfo:
    """Where a signal lives and what it looks like.

    ``index`` is the element selected by an address such as ``robot/F_H[2]`` or the range of
    ``robot/X[7:10]`` (applied to the axes after time), or ``()`` for the whole signal.

    Parameters
    ----------
    address : str
        The address as given.
    data_path, time_path : str
        Absolute paths of the values and of the time vector.
    shape : tuple of int
        The dataset's shape (time first).
    dtype : numpy.dtype
        The dataset's type.
    unit : str or None
        The ``unit`` attribute.
    index : tuple of int or slice
        The selected element or range.
    """

    address: str
    time_path: str
    data_path: str
    shape: tuple[int, ...]
    dtype: np.dtype
    unit: str | None
    index: Index = ()

    @property
    def length(self) -> int:
        """Number of samples (the length of the time axis)."""
        return self.shape[0]

    @property
    def element_shape(self) -> tuple[int, ...]:
        """Shape of one sample after the index is applied."""
        return indexed_shape(self.index, self.shape[1:])


@dataclass
class GroupData:
    """The datasets directly inside a group (strings decoded) and its attributes.

    Parameters
    ----------
    datasets : dict of str to ndarray
        Dataset name to values.
    attrs : dict
        The group's attributes.
    """

    datasets: dict[str, np.ndarray]
    attrs: dict[str, Any]


#: Names a "missing signal" message lists at most (a file may hold 50,000 signals).
_NEAREST = 5


def nearest_names(name: str, names: list[str], what: str) -> str:
    """A hint listing the few of ``names`` nearest to ``name`` (all of them when few).

    Parameters
    ----------
    name : str
        What was asked for.
    names : list of str
        What exists.
    what : str
        What they are, for the hint (``"signals"``).

    Returns
    -------
    str
        ``"what: a, b, c"``.

    Examples
    --------
    >>> nearest_names("F_h", ["F_H", "speed", "grip"], "signals")
    'signals: F_H, speed, grip'
    """
    if len(names) <= _NEAREST:
        return f"{what}: " + ", ".join(names)
    import difflib

    close = difflib.get_close_matches(name, names, n=_NEAREST, cutoff=0.0)
    return f"nearest of {len(names)} {what}: " + ", ".join(close)


# --------------------------------------------------------------------------- opening files
_STDIN_SPOOLS: list[str] = []


def _spool_stdin() -> Path:
    """Copy stdin to a temporary file so HDF5 can seek in it (removed when the process ends).

    Raises
    ------
    UsageError
        The temporary folder is full (the partial copy is removed).
    """
    folder = Path(tempfile.gettempdir())
    path = new_temp_file(folder, "stdin")
    _STDIN_SPOOLS.append(str(path))
    try:
        with open(path, "wb") as fh:
            shutil.copyfileobj(sys.stdin.buffer, fh, 1 << 20)
    except OSError as exc:
        _cleanup_spools()
        reason = disk_full_reason(exc) if is_disk_full(exc) else (exc.strerror or str(exc))
        raise UsageError("cannot copy stdin to a temporary file", str(folder),
                         f"{reason}; set TMPDIR to a folder with room, or give the log's path") from exc
    return path


def _cleanup_spools() -> None:
    while _STDIN_SPOOLS:
        with contextlib.suppress(OSError):
            os.unlink(_STDIN_SPOOLS.pop())


atexit.register(_cleanup_spools)

class LogReader:
    """An open robconf log, validated on opening.

    Use :func:`open_log` rather than the constructor. Every dataset read through the reader
    is hashed as it is read, so :meth:`inputs_record` can say exactly what a result came from.

    Parameters
    ----------
    path : path-like or ``"-"``
        The log file (``"-"``: stdin, spooled to a temporary file); with ``open_file``, the
        name the log is known by in messages.
    validate : bool
        Check the layout on opening (docs/method.md §1).
    open_file : h5py.File, optional
        An HDF5 file already open (an in-memory log, see :class:`~robconf.io.MemoryOutput`).
    """

    def __init__(self, path: str | os.PathLike | None, *, validate: bool = True, open_file: h5py.File | None = None):
        if open_file is not None:
            self.display_name = str(path or "<memory>")
            self.path: Path | None = None
            self._file = open_file
        else:
            if path is None:
                raise TypeError("LogReader needs a path")
            # a name that is not UTF-8 (legal on Linux) is shown with its undecodable bytes as \xNN,
            # in messages, figures, reports and exports alike; the file is opened by its own name
            self.display_name = escape_text(str(path))
            self.path = _spool_stdin() if str(path) == "-" else Path(path)
            try:
                self._file = open_hdf5_file(self.path, "log")
            except (UsageError, DataError) as exc:
                if str(path) == "-":  # name the pipe, not the spool file that is about to vanish
                    exc.where = "<stdin>"
                raise
        self._hash = hashlib.sha256()
        self._hashed: list[str] = []
        self.streams: list[str] = []
        self._times: dict[str, np.ndarray] = {}
        try:
            if validate:
                corruption_as_data_error(LogReader._validate)(self)
        except BaseException:
            self.close()
            raise

    # -- context manager
    def __enter__(self) -> LogReader:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def close(self) -> None:
        """Close the file (errors while closing are ignored: the data were read already)."""
        with contextlib.suppress(Exception):
            self._file.close()

    # -- validation
    def _where(self, path: str) -> str:
        return f"{self.display_name}:{path}"

    def _guard(self, path: str, read: Callable[..., Any], *args: Any) -> Any:
        """Run ``read(*args)`` and turn HDF5 read failures (truncated data) into DataError."""
        try:
            return read(*args)
        except (OSError, RuntimeError, KeyError) as exc:
            raise DataError("file cannot be read here (truncated or corrupt file)", self._where(path)) from exc
        except H5_ERRORS as exc:
            if not raised_in_h5py(exc):
                raise
            raise DataError("file cannot be read here (truncated or corrupt file)", self._where(path)) from exc

    def _validate(self) -> None:
        f = self._file
        fmt = decode(self._guard("/", f.attrs.get, "robconf_format"))
        if fmt != FORMAT_NAME:
            raise DataError(
                "not a robconf log",
                self._where("/"),
                f"root attr robconf_format should be {FORMAT_NAME!r}, got {fmt!r}; use robconf import",
            )
        version = decode(self._guard("/", f.attrs.get, "robconf_format_version"))
        if version != FORMAT_VERSION:
            raise DataError(
                f"unsupported robconf log format version {version!r}",
                self._where("/"),
                f"this robconf reads version {FORMAT_VERSION}",
            )
        check_link(f, "streams", self._where("/streams"))
        streams = self._guard("/streams", f.get, "streams")
        if not isinstance(streams, h5py.Group):
            raise DataError("missing /streams group", self._where("/streams"), "a log needs at least one stream")
        names = self._guard("/streams", list, streams)
        if not names:
            raise DataError("/streams holds no stream", self._where("/streams"))
        for name in names:
            check_link(streams, name, self._where(f"/streams/{name}"))
            self._validate_stream(name, self._guard(f"/streams/{name}", streams.get, name))
            self.streams.append(name)

    def _validate_stream(self, name: str, group: Any) -> None:
        base = f"/streams/{name}"
        if not isinstance(group, h5py.Group):
            raise DataError("stream is not a group", self._where(base))
        check_link(group, "time", self._where(base + "/time"))
        time = self._guard(base + "/time", group.get, "time")
        if not isinstance(time, h5py.Dataset):
            raise DataError("stream has no time dataset", self._where(base + "/time"))
        check_dataset(time, self._where(base + "/time"))
        if time.ndim != 1:
            raise DataError(f"time must be 1-D, got shape {time.shape}", self._where(base + "/time"))
        if time.dtype.kind not in "fiu":
            raise DataError(f"time must be numeric seconds, got dtype {time.dtype}", self._where(base + "/time"))
        if time.shape[0] == 0:
            raise DataError("stream has no samples (zero-length time)", self._where(base + "/time"))
        n = time.shape[0]
        for key in self._guard(base, list, group):
            if key == "time":
                continue
            check_link(group, key, self._where(f"{base}/{key}"))
            ds = self._guard(f"{base}/{key}", operator.getitem, group, key)
            if not isinstance(ds, h5py.Dataset):
                raise DataError("signal is not a dataset", self._where(f"{base}/{key}"))
            check_dataset(ds, self._where(f"{base}/{key}"))
            if ds.dtype.kind not in NUMERIC_KINDS:
                raise DataError(
                    f"signal must be numeric, got dtype {ds.dtype}", self._where(f"{base}/{key}")
                )
            if ds.ndim == 0 or ds.shape[0] != n:
                raise DataError(
                    f"signal has {ds.shape[0] if ds.ndim else 0} samples but its stream time has {n}",
                    self._where(f"{base}/{key}"),
                )
        self._check_time(base + "/time", time)

    def _check_time(self, path: str, time: h5py.Dataset) -> None:
        """Strictly increasing and finite, checked block by block (flat memory)."""
        digest_owner = hashlib.sha256()
        prev = -np.inf
        n = time.shape[0]
        check_read_size(n * 8, self._where(path), "time")
        blocks = []
        for start in range(0, n, _TIME_BLOCK):
            block = self._guard(path, operator.getitem, time, slice(start, start + _TIME_BLOCK))
            block = np.asarray(block, dtype=np.float64)
            bad = ~np.isfinite(block)
            if bad.any():
                i = start + int(np.argmax(bad))
                raise DataError(f"time is not finite ({block[i - start]})", self._where(f"{path}[{i}]"))
            seq = np.concatenate(([prev], block))
            backwards = seq[1:] <= seq[:-1]  # compared, not subtracted: a span beyond float64 is no overflow
            if backwards.any():
                i = start + int(np.argmax(backwards))
                raise DataError(
                    "time is not strictly increasing",
                    self._where(f"{path}[{i}]"),
                    "duplicate or backwards timestamps",
                )
            prev = block[-1]
            digest_owner.update(np.ascontiguousarray(block).data)
            blocks.append(block)
        self._record_hash(path, digest_owner.digest())
        self._times[path] = np.concatenate(blocks) if len(blocks) > 1 else blocks[0]

    # -- hashing of what was read
    def _record_hash(self, path: str, digest: bytes) -> None:
        if path in self._hashed:
            return
        self._hashed.append(path)
        self._hash.update(path.encode())
        self._hash.update(digest)

    @corruption_as_data_error
    def inputs_record(self) -> dict[str, Any]:
        """Size, modification time and SHA-256 of the datasets read so far (docs/method.md §1).

        Returns
        -------
        dict
            ``path``, ``size``, ``mtime`` and ``sha256`` of the datasets read (JSON-safe).
        """
        if self.path is None:
            return {"file": self.display_name, "in_memory": True, "sha256": self._hash.hexdigest(),
                    "datasets": list(self._hashed)}
        st = self.path.stat()
        return {
            "file": self.display_name,
            "size": st.st_size,
            "mtime": _dt.datetime.fromtimestamp(st.st_mtime, _dt.UTC).isoformat(timespec="seconds"),
            "sha256": self._hash.hexdigest(),
            "datasets": list(self._hashed),
        }

    # -- simple accessors
    @property
    @corruption_as_data_error
    def meta(self) -> dict[str, Any]:
        """The ``/meta`` attributes (empty when the group is absent)."""
        group = self._file.get("meta")
        return attrs_dict(group) if isinstance(group, h5py.Group) else {}

    @property
    @corruption_as_data_error
    def root_attrs(self) -> dict[str, Any]:
        """The file's root attributes (format and version)."""
        return attrs_dict(self._file)

    @corruption_as_data_error
    def has(self, path: str) -> bool:
        """Whether a group or dataset exists at ``path``.

        Parameters
        ----------
        path : str
            An absolute path in the file.

        Returns
        -------
        bool
            True when it exists (``"/"`` always does).
        """
        return path.strip("/") in self._file if path.strip("/") else True

    @corruption_as_data_error
    def group_attrs(self, path: str) -> dict[str, Any]:
        """The attributes of the object at ``path``.

        Parameters
        ----------
        path : str
            An absolute path in the file.

        Returns
        -------
        dict
            Attribute name to value (strings decoded).
        """
        obj = self._require(path)
        return attrs_dict(obj)

    @corruption_as_data_error
    def stream_attrs(self, stream: str) -> dict[str, Any]:
        """The attributes of one stream's group.

        Parameters
        ----------
        stream : str
            The stream's name.

        Returns
        -------
        dict
            Attribute name to value.
        """
        return self.group_attrs(f"/streams/{stream}")

    def stream_time(self, stream: str) -> np.ndarray:
        """The validated time vector of a stream.

        Parameters
        ----------
        stream : str
            The stream's name.

        Returns
        -------
        ndarray (T,)
            Seconds, strictly increasing and finite.
        """
        if stream not in self.streams:
            raise DataError(f"no stream {stream!r}", self._where("/streams"), f"streams: {', '.join(self.streams)}")
        return self._times[f"/streams/{stream}/time"]

    @corruption_as_data_error
    def list_signals(self, stream: str) -> list[str]:
        """The names of a stream's signals (``time`` excluded).

        Parameters
        ----------
        stream : str
            The stream's name.

        Returns
        -------
        list of str
            Signal names.
        """
        group = self._require(f"/streams/{stream}")
        return [k for k in group.keys() if k != "time"]

    def _check_path(self, path: str) -> None:
        """Refuse a path that passes through an external link, before HDF5 follows it."""
        parent = self._file
        parts = [p for p in path.strip("/").split("/") if p]
        for depth, name in enumerate(parts):
            if not isinstance(parent, h5py.Group):
                return
            check_link(parent, name, self._where("/" + "/".join(parts[: depth + 1])))
            parent = self._guard(path, parent.get, name)

    def _is_dataset(self, path: str) -> bool:
        """Whether ``path`` names a dataset (external links are refused, not followed)."""
        self._check_path(path)
        return path.strip("/") in self._file and isinstance(self._file[path], h5py.Dataset)

    def _require(self, path: str) -> Any:
        key = "/" + path.strip("/")
        self._check_path(key)
        if key.strip("/") not in self._file and key != "/":
            raise DataError(f"missing {key}", self._where(key))
        return self._guard(key, operator.getitem, self._file, key)

    # -- signals
    @corruption_as_data_error
    def signal_info(self, address: str) -> SignalInfo:
        """Resolve ``stream/signal``, ``stream/signal[i]`` or ``/group/.../dataset``.

        An absolute path reads a dataset of a result group; its time is the ``time`` dataset
        of the same group. A dataset whose name itself holds brackets (``robot/force [N]``,
        legal in HDF5 and written by importers) is read by its name.

        Parameters
        ----------
        address : str
            The signal's address (docs/method.md §1).

        Returns
        -------
        SignalInfo
            Where it lives and its shape, type and unit.
        """
        literal = address if address.startswith("/") else f"/streams/{address}"
        index: Index = ()
        if "[" in address and self._is_dataset(literal):
            path = address
        else:
            path, index = parse_address(address)
        if path.startswith("/"):
            data_path = path
            time_path = path.rsplit("/", 1)[0] + "/time"
        else:
            parts = path.split("/")
            if len(parts) != 2 or not all(parts):
                raise UsageError(f"bad signal address {address!r}", hint="use stream/signal, e.g. robot/F_H")
            stream, sig = parts
            if stream not in self.streams:
                raise DataError(
                    f"no stream {stream!r} for signal {address!r}",
                    self._where("/streams"),
                    f"streams: {', '.join(self.streams)}",
                )
            data_path = f"/streams/{stream}/{sig}"
            time_path = f"/streams/{stream}/time"
        self._check_path(data_path)
        self._check_path(time_path)
        if data_path.strip("/") not in self._file:
            group = data_path.rsplit("/", 1)[0]
            have = None
            if group.strip("/") in self._file and isinstance(self._file[group], h5py.Group):
                have = nearest_names(data_path.rsplit("/", 1)[1], [k for k in self._file[group].keys() if k != "time"],
                                     "signals")
            raise DataError(f"missing signal {address!r}", self._where(data_path), have)
        ds = self._guard(data_path, operator.getitem, self._file, data_path)
        if not isinstance(ds, h5py.Dataset):
            raise DataError("signal is not a dataset", self._where(data_path))
        check_dataset(ds, self._where(data_path))
        if ds.dtype.kind not in NUMERIC_KINDS:
            raise DataError(f"signal must be numeric, got dtype {ds.dtype}", self._where(data_path))
        if time_path.strip("/") not in self._file:
            raise DataError("no time dataset beside signal", self._where(time_path))
        if ds.ndim == 0:
            raise DataError("signal is a scalar, expected samples along time", self._where(data_path))
        if index:
            if len(index) > ds.ndim - 1:
                raise DataError(
                    f"index {format_index(index)} needs a signal with {len(index) + 1} axes, got shape {ds.shape}",
                    self._where(data_path),
                )
            problem = index_problem(index, tuple(ds.shape[1:]))
            if problem:
                raise DataError(problem, self._where(data_path))
        unit = decode(ds.attrs.get("unit", None))
        return SignalInfo(address, time_path, data_path, tuple(ds.shape), ds.dtype, unit, index)

    @corruption_as_data_error
    def time_of(self, info: SignalInfo) -> np.ndarray:
        """The validated time vector of a signal, checked against its length.

        Parameters
        ----------
        info : SignalInfo
            The signal, from :meth:`signal_info`.

        Returns
        -------
        ndarray (T,)
            Its sample times.
        """
        if info.time_path not in self._times:
            ds = self._require(info.time_path)
            if not isinstance(ds, h5py.Dataset) or ds.ndim != 1:
                raise DataError("time must be a 1-D dataset", self._where(info.time_path))
            if ds.dtype.kind not in "fiu":
                raise DataError(f"time must be numeric seconds, got dtype {ds.dtype}", self._where(info.time_path))
            check_dataset(ds, self._where(info.time_path))
            self._check_time(info.time_path, ds)
        time = self._times[info.time_path]
        if len(time) != info.length:
            raise DataError(
                f"signal has {info.length} samples but its time has {len(time)}", self._where(info.data_path)
            )
        return time

    @corruption_as_data_error
    def read_signal(self, address: str, dtype: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """Read a whole signal: ``(time, values)``, values indexed as the address says.

        Parameters
        ----------
        address : str
            The signal's address.
        dtype : numpy dtype, optional
            Convert the values to this type.

        Returns
        -------
        time, values : ndarray
            The sample times and the values.
        """
        info = self.signal_info(address)
        time = self.time_of(info)
        ds = self._file[info.data_path]
        nbytes = int(np.prod(info.shape, dtype=np.int64)) * ds.dtype.itemsize
        check_read_size(nbytes, self._where(info.data_path), "signal")
        values = self._guard(info.data_path, operator.getitem, ds, ...)
        self._record_hash(info.data_path, hashlib.sha256(np.ascontiguousarray(values).data).digest())
        if info.index:
            values = values[(slice(None),) + info.index]
        if dtype is not None:
            values = values.astype(dtype, copy=False)
        return time, values

    def iter_signal(self, address: str, chunk: int | None = None) -> Iterator[tuple[np.ndarray, np.ndarray]]:
        """Stream a signal along time in chunks: yields ``(time_chunk, values_chunk)``.

        Memory stays at one chunk whatever the log's length; the hash of the dataset is built
        as the chunks are read.

        Parameters
        ----------
        address : str
            The signal's address.
        chunk : int, optional
            Samples per chunk; None: the dataset's chunking, bounded in bytes.
        """
        info = self.signal_info(address)
        time = self.time_of(info)
        ds = self._file[info.data_path]
        row_bytes = max(1, int(np.prod(info.shape[1:], dtype=np.int64)) * ds.dtype.itemsize)
        if chunk is None:
            chunk = max(1, CHUNK_BYTES // row_bytes)
            if ds.chunks:  # whole HDF5 chunks per read
                chunk = max(ds.chunks[0], chunk // ds.chunks[0] * ds.chunks[0])
        check_read_size(min(chunk, max(info.length, 1)) * row_bytes, self._where(info.data_path), "signal chunk")
        digest = hashlib.sha256()
        for start in range(0, info.length, chunk):
            stop = min(start + chunk, info.length)
            try:
                values = self._guard(info.data_path, operator.getitem, ds, slice(start, stop))
            except H5_ERRORS as exc:
                raise DataError("file cannot be read (truncated or corrupt HDF5)", self._where(info.data_path)) from exc
            digest.update(np.ascontiguousarray(values).data)
            if info.index:
                values = values[(slice(None),) + info.index]
            yield time[start:stop], values
        self._record_hash(info.data_path, digest.digest())

    # -- groups and tables
    @corruption_as_data_error
    def read_group(self, path: str) -> GroupData:
        """All datasets directly in a group (strings decoded) and its attributes.

        Parameters
        ----------
        path : str
            The group's path.

        Returns
        -------
        GroupData
            Its datasets and attributes.
        """
        group = self._require(path)
        if not isinstance(group, h5py.Group):
            raise DataError("expected a group", self._where(path))
        data = {}
        for key in self._guard(path, list, group):
            full = f"{group.name}/{key}"
            check_link(group, key, self._where(full))
            ds = self._guard(full, group.get, key)
            if isinstance(ds, h5py.Dataset):
                data[key] = self._read_dataset(full, ds)
        return GroupData(data, attrs_dict(group))

    def _read_dataset(self, full: str, ds: h5py.Dataset) -> Any:
        """A whole dataset of a result group (strings decoded), hashed as it is read."""
        check_whole_read(ds, self._where(full))
        kind = ds.dtype.kind
        if kind not in NUMERIC_KINDS + "SO" or (kind == "O" and h5py.check_string_dtype(ds.dtype) is None):
            raise DataError(f"dataset of unsupported type {ds.dtype}", self._where(full))
        if kind in NUMERIC_KINDS:
            raw = self._guard(full, operator.getitem, ds, ...)
            self._record_hash(full, hashlib.sha256(np.ascontiguousarray(raw).data).digest())
            return raw
        strings = ds.asstr()
        text = self._guard(full, lambda: np.array(strings[...], dtype=object) if ds.shape else strings[()])
        plain = text.tolist() if hasattr(text, "tolist") else text
        self._record_hash(full, hashlib.sha256(repr(plain).encode()).digest())
        return text

    @corruption_as_data_error
    def read_table(self, path: str, rows: int | None = None) -> dict[str, np.ndarray]:
        """A table's columns in the order of its ``columns`` attribute.

        Parameters
        ----------
        path : str
            The table group's path.
        rows : int, optional
            Read only the first ``rows`` rows of each column (a report shows 200 of a table of
            any length: memory and time bounded by what is shown, not by the file).

        Returns
        -------
        dict of str to ndarray
            Column name to values.
        """
        if rows is None:
            gd = self.read_group(path)
            columns, attrs = gd.datasets, gd.attrs
        else:
            columns, attrs = self._table_head(path, max(int(rows), 0))
        order = attrs.get("columns")
        if order is None:
            raise DataError("table has no columns attribute", self._where(path))
        order = [str(c) for c in np.atleast_1d(order)]
        missing = [c for c in order if c not in columns]
        if missing:
            raise DataError(f"table column {missing[0]!r} is missing", self._where(path))
        lengths = {len(columns[c]) for c in order}
        if len(lengths) > 1:
            raise DataError("table columns differ in length", self._where(path))
        return {c: columns[c] for c in order}

    @corruption_as_data_error
    def table_length(self, path: str) -> int:
        """Rows of a table (its first column's length), read from the metadata only."""
        group = self._require(path)
        order = [str(c) for c in np.atleast_1d(attrs_dict(group).get("columns", []))]
        if not order or not isinstance(group.get(order[0]), h5py.Dataset) or not group[order[0]].shape:
            raise DataError("table has no columns attribute or no first column", self._where(path))
        return int(group[order[0]].shape[0])

    def _table_head(self, path: str, rows: int) -> tuple[dict[str, Any], dict[str, Any]]:
        """The first ``rows`` rows of every 1-D dataset of a table group (strings decoded)."""
        group = self._require(path)
        if not isinstance(group, h5py.Group):
            raise DataError("expected a group", self._where(path))
        out: dict[str, Any] = {}
        for key in self._guard(path, list, group):
            full = f"{group.name}/{key}"
            check_link(group, key, self._where(full))
            ds = self._guard(full, group.get, key)
            if not isinstance(ds, h5py.Dataset) or ds.ndim != 1:
                continue
            check_dataset(ds, self._where(full))
            part = slice(0, min(rows, ds.shape[0]))
            check_read_size((part.stop or 0) * ds.dtype.itemsize, self._where(full))
            if ds.dtype.kind in NUMERIC_KINDS:
                out[key] = self._guard(full, operator.getitem, ds, part)
            elif ds.dtype.kind in "SO" and h5py.check_string_dtype(ds.dtype) is not None:
                strings = ds.asstr()
                out[key] = self._guard(full, lambda s=strings, p=part: np.array(s[p], dtype=object))
            else:
                raise DataError(f"dataset of unsupported type {ds.dtype}", self._where(full))
        return out, attrs_dict(group)

    @corruption_as_data_error
    def walk(self) -> Iterator[tuple[str, str, dict[str, Any]]]:
        """Every object below the root: ``(path, kind, info)`` with kind group or dataset."""
        items: list[tuple[str, str, dict[str, Any]]] = []

        def visit(name: str, obj: Any) -> None:
            if isinstance(name, bytes):  # a name that is not UTF-8
                name = name.decode("utf-8", errors="replace")
            if isinstance(obj, h5py.Dataset):
                items.append((
                    "/" + name,
                    "dataset",
                    {"shape": tuple(obj.shape), "dtype": str(obj.dtype), "unit": decode(obj.attrs.get("unit", None))},
                ))
            else:
                items.append(("/" + name, "group", attrs_dict(obj)))

        self._guard("/", self._file.visititems, visit)
        yield from items

    def copy_to(self, dst: h5py.Group, skip: Iterable[str] = ()) -> None:
        """Copy the whole log into ``dst`` except the objects whose absolute path is in ``skip``.

        Parameters
        ----------
        dst : h5py.Group
            Destination (the root of the file being written).
        skip : iterable of str
            Absolute paths not copied (the groups a step replaces).
        """
        _copy_except(self._file, dst, {"/" + p.strip("/") for p in skip})


def _copy_except(src: h5py.Group, dst: h5py.Group, skip: set[str]) -> None:
    for key, value in src.attrs.items():
        dst.attrs[key] = value
    for name in src:
        path = f"{src.name.rstrip('/')}/{name}"
        if path in skip:
            continue
        if any(s.startswith(path + "/") for s in skip) and isinstance(src[name], h5py.Group):
            _copy_except(src[name], dst.require_group(name), skip)
        else:
            src.copy(src[name], dst, name=name)


def open_log(path: str | os.PathLike, *, validate: bool = True) -> LogReader:
    """Open and validate a robconf log (``"-"`` reads it from stdin).

    Parameters
    ----------
    path : path-like or ``"-"``
        The log file.
    validate : bool
        Check the format, streams and times on opening (``inspect`` of a broken file turns it off).

    Returns
    -------
    LogReader
        The open, hashing reader; close it (or use it in a ``with`` block).

    Raises
    ------
    UsageError
        The path does not exist or is a folder.
    DataError
        Not HDF5, truncated, not a robconf log, missing ``/streams``, time not strictly
        increasing or not finite, a signal whose length differs from its time, ...
    """
    return LogReader(path, validate=validate)


