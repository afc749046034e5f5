"""Reading and writing robconf logs (format version 1, SPEC §1).

This is the only module that imports h5py. Reading validates the layout and raises one
:class:`~robconf.exceptions.DataError` per problem, naming the file and dataset. Writing is
atomic: a result is written to a temporary file beside the destination and renamed over it
only when complete, so an interrupted run leaves the old file or the new one, never half.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import functools
import hashlib
import json
import os
import re
import shutil
import stat
import sys
import tempfile
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from . import _inputs
from ._version import __version__
from .exceptions import DataError, ModelError, RobconfError, UsageError
from .logdata import LogData, Stream, Table

__all__ = [
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "SignalInfo",
    "GroupData",
    "Provenance",
    "LogReader",
    "ResultWriter",
    "open_log",
    "write_result",
    "write_log",
    "memory_log",
    "MemoryOutput",
    "check_output_path",
    "open_hdf5_file",
    "write_tree_file",
    "read_tree_file",
]

FORMAT_NAME = "robconf-log"
FORMAT_VERSION = 1

#: Bytes of a signal read per chunk when streaming (frames are grouped to about this size).
CHUNK_BYTES = 32 * 1024 * 1024
#: Time values checked per block while validating (keeps memory flat on huge logs).
_TIME_BLOCK = 1 << 20
#: Largest HDF5 chunk robconf reads. Reading any part of a chunk inflates all of it, so a
#: file with one enormous compressed chunk (a "zip bomb") is refused before it is read.
#: h5py's automatic chunks and robconf's own are at most a few MB.
MAX_CHUNK_BYTES = 256 * 1024 * 1024
_ADDRESS = re.compile(r"^(?P<path>[^\[\]]+?)(?:\[(?P<index>[0-9,\s]+)\])?$")
_NUMERIC_KINDS = "iufb"


# --------------------------------------------------------------------------- data classes
@dataclass(frozen=True)
class SignalInfo:
    """Where a signal lives and what it looks like.

    ``index`` is the element selected by an address such as ``robot/F_H[2]`` (applied to
    the axes after time), or ``()`` for the whole signal.
    """

    address: str
    time_path: str
    data_path: str
    shape: tuple[int, ...]
    dtype: np.dtype
    unit: str | None
    index: tuple[int, ...] = ()

    @property
    def length(self) -> int:
        return self.shape[0]

    @property
    def element_shape(self) -> tuple[int, ...]:
        """Shape of one sample after the index is applied."""
        return self.shape[1 + len(self.index):]


@dataclass
class GroupData:
    """The datasets directly inside a group (strings decoded) and its attributes."""

    datasets: dict[str, np.ndarray]
    attrs: dict[str, Any]


@dataclass
class Provenance:
    """What a step records about how a group was made (SPEC §1)."""

    command: list[str] = field(default_factory=lambda: list(sys.argv))
    parameters: dict[str, Any] = field(default_factory=dict)
    task_spec: str | None = None

    def attrs(self, inputs: list[dict[str, Any]]) -> dict[str, Any]:
        out = {
            "robconf_version": __version__,
            "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
            "command": json.dumps(list(self.command)),
            "parameters": json.dumps(self.parameters, default=_json_default, sort_keys=True),
            "inputs": json.dumps(inputs),
        }
        if self.task_spec is not None:
            out["task_spec"] = self.task_spec
        return out


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


# --------------------------------------------------------------------------- helpers
def _decode(value: Any) -> Any:
    """HDF5 attribute or dataset value as plain Python / numpy (strings decoded)."""
    if isinstance(value, h5py.Empty):  # an attribute with a type but no value
        return None
    if isinstance(value, (h5py.Reference, h5py.RegionReference)):
        return str(value)
    if isinstance(value, np.void) or (isinstance(value, np.ndarray) and value.dtype.names):
        return _decode(value.tolist())  # compound values: tuples of plain values
    if isinstance(value, (list, tuple)):
        return [_decode(v) for v in value]
    if isinstance(value, bytes):
        return value.decode("utf-8", errors="replace")
    if isinstance(value, np.ndarray) and value.dtype.kind in "SO":
        return np.array([_decode(v) for v in value.ravel()], dtype=object).reshape(value.shape)
    if isinstance(value, np.generic):
        return value.item()
    return value


def _attrs_dict(obj: h5py.HLObject) -> dict[str, Any]:
    out = {}
    try:
        keys = list(obj.attrs)
    except (OSError, RuntimeError, ValueError, TypeError, KeyError) as exc:
        try:
            where = f"{obj.file.filename}:{obj.name}"
        except Exception:  # noqa: BLE001 - the file is too damaged to name the object
            where = None
        raise DataError("attributes cannot be read (truncated or corrupt file)", where) from exc
    for key in keys:
        try:
            out[key] = _decode(obj.attrs[key])
        except (OSError, TypeError, ValueError):
            out[key] = None  # an attribute of a type h5py cannot read: reported as missing
    return out


def _to_attr(value: Any) -> Any:
    if isinstance(value, (list, tuple)) and value and all(isinstance(v, str) for v in value):
        return np.array(value, dtype=h5py.string_dtype("utf-8"))
    if isinstance(value, (dict, list, tuple)):
        return json.dumps(value, default=_json_default)
    if value is None:
        return ""
    return value


def _string_array(values: Any) -> np.ndarray:
    return np.array(["" if v is None else str(v) for v in values], dtype=h5py.string_dtype("utf-8"))


def _as_dataset_value(values: Any) -> np.ndarray:
    arr = np.asarray(values)
    if arr.dtype.kind in "UO":
        return _string_array(arr.ravel()).reshape(arr.shape)
    return arr


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def _memory_budget() -> int:
    """Bytes one read may take: half the physical memory, or of the address-space limit."""
    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        total = 8 << 30
    try:
        import resource

        soft = resource.getrlimit(resource.RLIMIT_AS)[0]
        if soft != resource.RLIM_INFINITY and soft > 0:
            total = min(total, soft)
    except (ImportError, ValueError, OSError):
        pass
    return max(total // 2, 64 << 20)


def _check_read_size(nbytes: int, where: str, what: str = "dataset") -> None:
    """Refuse a read larger than memory allows (a file may declare far more than it holds)."""
    budget = _memory_budget()
    if nbytes > budget:
        raise DataError(
            f"{what} too large to read into memory ({nbytes / 1e9:.3g} GB, limit {budget / 1e9:.3g} GB)",
            where,
            "the file declares more data than this machine can hold",
        )


def _check_dataset(ds: h5py.Dataset, where: str) -> None:
    """Refuse datasets whose data lives outside the file or whose chunks are bombs."""
    try:
        external = ds.external
        virtual = ds.is_virtual
        chunks = ds.chunks
    except (OSError, RuntimeError, ValueError, TypeError) as exc:
        raise DataError("dataset cannot be read (truncated or corrupt file)", where) from exc
    if external or virtual:
        raise DataError(
            "dataset stores its data outside the file",
            where,
            "external storage and virtual datasets are refused; copy the data into the file (h5repack)",
        )
    if chunks:
        nbytes = int(np.prod(chunks, dtype=np.int64)) * ds.dtype.itemsize
        if nbytes > MAX_CHUNK_BYTES:
            raise DataError(
                f"HDF5 chunk too large ({nbytes / 1e6:.0f} MB, limit {MAX_CHUNK_BYTES // (1 << 20)} MB)",
                where,
                "rechunk the file, e.g. h5repack -l CHUNK=1024",
            )


def _check_link(group: h5py.Group, name: str, where: str) -> None:
    """Refuse a link that leaves the file (an external link), before following it."""
    try:
        link = group.get(name, getlink=True)
    except (OSError, RuntimeError, KeyError, ValueError) as exc:
        raise DataError("object cannot be read (truncated or corrupt file)", where) from exc
    if isinstance(link, h5py.ExternalLink):
        raise DataError(
            "link points outside the file",
            where,
            f"external link to {link.filename}:{link.path}; robconf reads only data inside the file",
        )


def check_output_path(dest: str | os.PathLike, inputs: list[str | os.PathLike] = (), in_place: bool = False) -> None:
    """Refuse an output path that cannot be written safely (SPEC §8: bad usage, exit 2).

    Raises
    ------
    UsageError
        The folder does not exist, the path is a folder, or it is one of the inputs
        (without ``in_place``).
    """
    if str(dest) == "-":
        return
    path = Path(dest)
    if path.is_dir():
        raise UsageError("output path is a directory", str(path), "give a file name with -o")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise UsageError("output folder does not exist", str(parent), "create it first; robconf does not")
    if not os.access(parent, os.W_OK):
        raise UsageError("output folder is not writable", str(parent))
    if path.exists() and not path.is_file():
        raise UsageError(
            "output path is not a regular file", str(path), "robconf replaces files only; use -o - for stdout"
        )
    if path.exists() and not os.access(path, os.W_OK):
        raise UsageError("output file is not writable", str(path))
    if not in_place:
        for src in inputs:
            if str(src) != "-" and _same_file(Path(src), path):
                raise UsageError("output is the input file", str(path), "use --in-place to update it, or another -o")


# --------------------------------------------------------------------------- opening files
_STDIN_SPOOLS: list[str] = []


def _spool_stdin() -> Path:
    """Copy stdin to a temporary file so HDF5 can seek in it."""
    fd, name = tempfile.mkstemp(prefix="robconf-stdin-", suffix=".h5")
    with os.fdopen(fd, "wb") as fh:
        shutil.copyfileobj(sys.stdin.buffer, fh, 1 << 20)
    _STDIN_SPOOLS.append(name)
    return Path(name)


def _cleanup_spools() -> None:
    while _STDIN_SPOOLS:
        with contextlib.suppress(OSError):
            os.unlink(_STDIN_SPOOLS.pop())


import atexit  # noqa: E402  (registered next to the spool it cleans)

atexit.register(_cleanup_spools)


def open_hdf5_file(path: str | os.PathLike, what: str = "file") -> h5py.File:
    """Open an HDF5 file read-only, turning every failure into one clear error.

    Parameters
    ----------
    path : path-like
        The file.
    what : str
        What the file is for the message ("log", "model file", "calibration file").
    """
    path = Path(path)
    if not path.exists():
        raise UsageError(f"{what} does not exist", str(path))
    if path.is_dir():
        raise UsageError(f"{what} is a directory", str(path))
    if not path.is_file():
        raise UsageError(f"{what} is not a regular file", str(path), "to read from a pipe, give - and redirect stdin")
    if path.stat().st_size == 0:
        raise DataError(f"{what} is empty", str(path), "expected an HDF5 file")
    _inputs.note(path)
    try:
        if not h5py.is_hdf5(path):
            raise DataError(f"{what} is not an HDF5 file", str(path), "expected a robconf HDF5 file")
        return h5py.File(path, "r", locking="best-effort")
    except DataError:
        raise
    except BlockingIOError as exc:
        raise DataError(f"{what} is locked by another process", str(path), "wait for it to finish") from exc
    except (OSError, ValueError, RuntimeError) as exc:
        msg = str(exc).lower()
        if "unable to lock" in msg or "file locking" in msg:
            raise DataError(f"{what} is locked by another process", str(path), "wait for it to finish") from exc
        raise DataError(f"{what} cannot be read as HDF5 (truncated or corrupt)", str(path)) from exc


#: What h5py raises on a damaged file, besides OSError: HDF5 reports corruption in many ways.
_H5_ERRORS = (OSError, RuntimeError, KeyError, ValueError, TypeError, IndexError, UnicodeDecodeError, OverflowError)


def _raised_in_h5py(exc: BaseException) -> bool:
    tb = exc.__traceback__
    while tb is not None:
        if f"{os.sep}h5py{os.sep}" in tb.tb_frame.f_code.co_filename:
            return True
        tb = tb.tb_next
    return isinstance(exc, (OSError, RuntimeError))


def _corruption_as_data_error(method):
    """Turn a failure inside h5py (a damaged file) into one DataError naming the file."""

    @functools.wraps(method)
    def wrapper(self, *args, **kwargs):
        try:
            return method(self, *args, **kwargs)
        except RobconfError:
            raise
        except _H5_ERRORS as exc:
            if not _raised_in_h5py(exc):
                raise
            place = args[0] if args and isinstance(args[0], str) else "/"
            raise DataError("file cannot be read (truncated or corrupt HDF5)", self._where(place)) from exc

    return wrapper


class LogReader:
    """An open robconf log, validated on opening.

    Use :func:`open_log` rather than the constructor. Every dataset read through the reader
    is hashed as it is read, so :meth:`inputs_record` can say exactly what a result came from.
    """

    def __init__(self, path: str | os.PathLike | None, *, validate: bool = True, _file: Any = None):
        if _file is not None:  # an in-memory log (HDF5 core driver), see memory_log
            self.display_name = str(path or "<memory>")
            self.path: Path | None = None
            self._file = _file
        else:
            if path is None:
                raise TypeError("LogReader needs a path")
            self.display_name = str(path)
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
                _corruption_as_data_error(LogReader._validate)(self)
        except BaseException:
            self.close()
            raise

    # -- context manager
    def __enter__(self) -> LogReader:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self._file.close()

    # -- validation
    def _where(self, path: str) -> str:
        return f"{self.display_name}:{path}"

    def _guard(self, path: str, read):
        """Run ``read`` and turn HDF5 read failures (truncated data) into DataError."""
        try:
            return read()
        except (OSError, RuntimeError, KeyError) as exc:
            raise DataError("file cannot be read here (truncated or corrupt file)", self._where(path)) from exc
        except _H5_ERRORS as exc:
            if not _raised_in_h5py(exc):
                raise
            raise DataError("file cannot be read here (truncated or corrupt file)", self._where(path)) from exc

    def _validate(self) -> None:
        f = self._file
        fmt = _decode(self._guard("/", lambda: f.attrs.get("robconf_format", None)))
        if fmt != FORMAT_NAME:
            raise DataError(
                "not a robconf log",
                self._where("/"),
                f"root attr robconf_format should be {FORMAT_NAME!r}, got {fmt!r}; use robconf import",
            )
        version = _decode(self._guard("/", lambda: f.attrs.get("robconf_format_version", None)))
        if version != FORMAT_VERSION:
            raise DataError(
                f"unsupported robconf log format version {version!r}",
                self._where("/"),
                f"this robconf reads version {FORMAT_VERSION}",
            )
        _check_link(f, "streams", self._where("/streams"))
        streams = self._guard("/streams", lambda: f.get("streams"))
        if not isinstance(streams, h5py.Group):
            raise DataError("missing /streams group", self._where("/streams"), "a log needs at least one stream")
        names = self._guard("/streams", lambda: list(streams.keys()))
        if not names:
            raise DataError("/streams holds no stream", self._where("/streams"))
        for name in names:
            _check_link(streams, name, self._where(f"/streams/{name}"))
            self._validate_stream(name, self._guard(f"/streams/{name}", lambda: streams.get(name)))
            self.streams.append(name)

    def _validate_stream(self, name: str, group: Any) -> None:
        base = f"/streams/{name}"
        if not isinstance(group, h5py.Group):
            raise DataError("stream is not a group", self._where(base))
        _check_link(group, "time", self._where(base + "/time"))
        time = self._guard(base + "/time", lambda: group.get("time"))
        if not isinstance(time, h5py.Dataset):
            raise DataError("stream has no time dataset", self._where(base + "/time"))
        _check_dataset(time, self._where(base + "/time"))
        if time.ndim != 1:
            raise DataError(f"time must be 1-D, got shape {time.shape}", self._where(base + "/time"))
        if time.dtype.kind not in "fiu":
            raise DataError(f"time must be numeric seconds, got dtype {time.dtype}", self._where(base + "/time"))
        if time.shape[0] == 0:
            raise DataError("stream has no samples (zero-length time)", self._where(base + "/time"))
        n = time.shape[0]
        for key in self._guard(base, lambda: list(group.keys())):
            if key == "time":
                continue
            _check_link(group, key, self._where(f"{base}/{key}"))
            ds = self._guard(f"{base}/{key}", lambda: group[key])
            if not isinstance(ds, h5py.Dataset):
                raise DataError("signal is not a dataset", self._where(f"{base}/{key}"))
            _check_dataset(ds, self._where(f"{base}/{key}"))
            if ds.dtype.kind not in _NUMERIC_KINDS:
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
        _check_read_size(n * 8, self._where(path), "time")
        blocks = []
        for start in range(0, n, _TIME_BLOCK):
            block = self._guard(path, lambda: np.asarray(time[start:start + _TIME_BLOCK], dtype=np.float64))
            bad = ~np.isfinite(block)
            if bad.any():
                i = start + int(np.argmax(bad))
                raise DataError(f"time is not finite ({block[i - start]})", self._where(f"{path}[{i}]"))
            steps = np.diff(np.concatenate(([prev], block)))
            if (steps <= 0).any():
                i = start + int(np.argmax(steps <= 0))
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

    @_corruption_as_data_error
    def inputs_record(self) -> dict[str, Any]:
        """Size, modification time and SHA-256 of the datasets read so far (SPEC §1)."""
        if self.path is None:
            return {"file": self.display_name, "in_memory": True, "sha256": self._hash.hexdigest(),
                    "datasets": list(self._hashed)}
        st = self.path.stat()
        return {
            "file": self.display_name,
            "size": st.st_size,
            "mtime": _dt.datetime.fromtimestamp(st.st_mtime, _dt.timezone.utc).isoformat(timespec="seconds"),
            "sha256": self._hash.hexdigest(),
            "datasets": list(self._hashed),
        }

    # -- simple accessors
    @property
    @_corruption_as_data_error
    def meta(self) -> dict[str, Any]:
        group = self._file.get("meta")
        return _attrs_dict(group) if isinstance(group, h5py.Group) else {}

    @property
    @_corruption_as_data_error
    def root_attrs(self) -> dict[str, Any]:
        return _attrs_dict(self._file)

    @_corruption_as_data_error
    def has(self, path: str) -> bool:
        return path.strip("/") in self._file if path.strip("/") else True

    @_corruption_as_data_error
    def group_attrs(self, path: str) -> dict[str, Any]:
        obj = self._require(path)
        return _attrs_dict(obj)

    @_corruption_as_data_error
    def stream_attrs(self, stream: str) -> dict[str, Any]:
        return self.group_attrs(f"/streams/{stream}")

    def stream_time(self, stream: str) -> np.ndarray:
        if stream not in self.streams:
            raise DataError(f"no stream {stream!r}", self._where("/streams"), f"streams: {', '.join(self.streams)}")
        return self._times[f"/streams/{stream}/time"]

    @_corruption_as_data_error
    def list_signals(self, stream: str) -> list[str]:
        group = self._require(f"/streams/{stream}")
        return [k for k in group.keys() if k != "time"]

    def _check_path(self, path: str) -> None:
        """Refuse a path that passes through an external link, before HDF5 follows it."""
        parent = self._file
        parts = [p for p in path.strip("/").split("/") if p]
        for depth, name in enumerate(parts):
            if not isinstance(parent, h5py.Group):
                return
            _check_link(parent, name, self._where("/" + "/".join(parts[: depth + 1])))
            parent = self._guard(path, lambda: parent.get(name))

    def _require(self, path: str) -> Any:
        key = "/" + path.strip("/")
        self._check_path(key)
        if key.strip("/") not in self._file and key != "/":
            raise DataError(f"missing {key}", self._where(key))
        return self._guard(key, lambda: self._file[key])

    # -- signals
    @_corruption_as_data_error
    def signal_info(self, address: str) -> SignalInfo:
        """Resolve ``stream/signal``, ``stream/signal[i]`` or ``/group/.../dataset``.

        An absolute path reads a dataset of a result group; its time is the ``time`` dataset
        of the same group.
        """
        m = _ADDRESS.match(address.strip())
        if not m:
            raise UsageError(f"bad signal address {address!r}", hint="use stream/signal or stream/signal[i]")
        path, index_text = m.group("path").strip(), m.group("index")
        index = tuple(int(i) for i in index_text.split(",")) if index_text else ()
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
            have = ""
            if group.strip("/") in self._file and isinstance(self._file[group], h5py.Group):
                have = "signals: " + ", ".join(k for k in self._file[group].keys() if k != "time")
            raise DataError(f"missing signal {address!r}", self._where(data_path), have or None)
        ds = self._guard(data_path, lambda: self._file[data_path])
        if not isinstance(ds, h5py.Dataset):
            raise DataError("signal is not a dataset", self._where(data_path))
        _check_dataset(ds, self._where(data_path))
        if ds.dtype.kind not in _NUMERIC_KINDS:
            raise DataError(f"signal must be numeric, got dtype {ds.dtype}", self._where(data_path))
        if time_path.strip("/") not in self._file:
            raise DataError("no time dataset beside signal", self._where(time_path))
        if ds.ndim == 0:
            raise DataError("signal is a scalar, expected samples along time", self._where(data_path))
        if index:
            if len(index) > ds.ndim - 1:
                raise DataError(
                    f"index {list(index)} needs a signal with {len(index) + 1} axes, got shape {ds.shape}",
                    self._where(data_path),
                )
            for axis, (i, size) in enumerate(zip(index, ds.shape[1:])):
                if i >= size:
                    raise DataError(f"index {i} out of range for axis {axis + 1} of size {size}", self._where(data_path))
        unit = _decode(ds.attrs.get("unit", None))
        return SignalInfo(address, time_path, data_path, tuple(ds.shape), ds.dtype, unit, index)

    @_corruption_as_data_error
    def time_of(self, info: SignalInfo) -> np.ndarray:
        """The validated time vector of a signal, checked against its length."""
        if info.time_path not in self._times:
            ds = self._require(info.time_path)
            if not isinstance(ds, h5py.Dataset) or ds.ndim != 1:
                raise DataError("time must be a 1-D dataset", self._where(info.time_path))
            if ds.dtype.kind not in "fiu":
                raise DataError(f"time must be numeric seconds, got dtype {ds.dtype}", self._where(info.time_path))
            _check_dataset(ds, self._where(info.time_path))
            self._check_time(info.time_path, ds)
        time = self._times[info.time_path]
        if len(time) != info.length:
            raise DataError(
                f"signal has {info.length} samples but its time has {len(time)}", self._where(info.data_path)
            )
        return time

    @_corruption_as_data_error
    def read_signal(self, address: str, dtype: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """Read a whole signal: ``(time, values)``, values indexed as the address says."""
        info = self.signal_info(address)
        time = self.time_of(info)
        ds = self._file[info.data_path]
        _check_read_size(int(np.prod(info.shape, dtype=np.int64)) * ds.dtype.itemsize, self._where(info.data_path), "signal")
        values = self._guard(info.data_path, lambda: ds[...])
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
        """
        info = self.signal_info(address)
        time = self.time_of(info)
        ds = self._file[info.data_path]
        if chunk is None:
            row_bytes = max(1, int(np.prod(info.shape[1:], dtype=np.int64)) * ds.dtype.itemsize)
            chunk = max(1, CHUNK_BYTES // row_bytes)
            if ds.chunks:  # whole HDF5 chunks per read
                chunk = max(ds.chunks[0], chunk // ds.chunks[0] * ds.chunks[0])
        row_bytes = max(1, int(np.prod(info.shape[1:], dtype=np.int64)) * ds.dtype.itemsize)
        _check_read_size(min(chunk, max(info.length, 1)) * row_bytes, self._where(info.data_path), "signal chunk")
        digest = hashlib.sha256()
        for start in range(0, info.length, chunk):
            stop = min(start + chunk, info.length)
            try:
                values = self._guard(info.data_path, lambda: ds[start:stop])
            except _H5_ERRORS as exc:
                raise DataError("file cannot be read (truncated or corrupt HDF5)", self._where(info.data_path)) from exc
            digest.update(np.ascontiguousarray(values).data)
            if info.index:
                values = values[(slice(None),) + info.index]
            yield time[start:stop], values
        self._record_hash(info.data_path, digest.digest())

    # -- groups and tables
    @_corruption_as_data_error
    def read_group(self, path: str) -> GroupData:
        """All datasets directly in a group (strings decoded) and its attributes."""
        group = self._require(path)
        if not isinstance(group, h5py.Group):
            raise DataError("expected a group", self._where(path))
        data = {}
        for key in self._guard(path, lambda: list(group.keys())):
            full = f"{group.name}/{key}"
            _check_link(group, key, self._where(full))
            ds = self._guard(full, lambda: group.get(key))
            if isinstance(ds, h5py.Dataset):
                _check_dataset(ds, self._where(full))
                _check_read_size(int(np.prod(ds.shape, dtype=np.int64)) * ds.dtype.itemsize, self._where(full))
                if ds.dtype.kind not in _NUMERIC_KINDS + "SO" or (
                    ds.dtype.kind == "O" and h5py.check_string_dtype(ds.dtype) is None
                ):
                    raise DataError(f"dataset of unsupported type {ds.dtype}", self._where(full))
                raw = self._guard(full, lambda: ds[...])
                if ds.dtype.kind in "SO":
                    raw = self._guard(full, lambda: np.array(ds.asstr()[...], dtype=object) if ds.shape else ds.asstr()[()])
                    self._record_hash(full, hashlib.sha256(repr(raw.tolist() if hasattr(raw, "tolist") else raw).encode()).digest())
                else:
                    self._record_hash(full, hashlib.sha256(np.ascontiguousarray(raw).data).digest())
                data[key] = raw
        return GroupData(data, _attrs_dict(group))

    @_corruption_as_data_error
    def read_table(self, path: str) -> dict[str, np.ndarray]:
        """A table's columns in the order of its ``columns`` attribute."""
        gd = self.read_group(path)
        order = gd.attrs.get("columns")
        if order is None:
            raise DataError("table has no columns attribute", self._where(path))
        order = [str(c) for c in np.atleast_1d(order)]
        missing = [c for c in order if c not in gd.datasets]
        if missing:
            raise DataError(f"table column {missing[0]!r} is missing", self._where(path))
        lengths = {len(gd.datasets[c]) for c in order}
        if len(lengths) > 1:
            raise DataError("table columns differ in length", self._where(path))
        return {c: gd.datasets[c] for c in order}

    @_corruption_as_data_error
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
                    {"shape": tuple(obj.shape), "dtype": str(obj.dtype), "unit": _decode(obj.attrs.get("unit", None))},
                ))
            else:
                items.append(("/" + name, "group", _attrs_dict(obj)))

        self._guard("/", lambda: self._file.visititems(visit))
        yield from items


def open_log(path: str | os.PathLike, *, validate: bool = True) -> LogReader:
    """Open and validate a robconf log (``"-"`` reads it from stdin).

    Raises
    ------
    UsageError
        The path does not exist or is a folder.
    DataError
        Not HDF5, truncated, not a robconf log, missing ``/streams``, time not strictly
        increasing or not finite, a signal whose length differs from its time, ...
    """
    return LogReader(path, validate=validate)


# --------------------------------------------------------------------------- writing
class _Appender:
    """A dataset grown chunk by chunk along its first axis."""

    def __init__(self, ds: h5py.Dataset):
        self._ds = ds
        self.length = 0

    def append(self, values: np.ndarray) -> None:
        values = np.asarray(values)
        n = len(values)
        self._ds.resize(self.length + n, axis=0)
        self._ds[self.length:self.length + n] = values
        self.length += n


class ResultWriter:
    """The open temporary output of :func:`write_result`; see there."""

    def __init__(self, h5: h5py.File, provenance: Provenance, readers: list[LogReader]):
        self._h5 = h5
        self._prov = provenance
        self._readers = readers
        self._written: list[str] = []
        self._prov_of: dict[str, Provenance] = {}

    @contextlib.contextmanager
    def provenance(self, provenance: Provenance) -> Iterator[None]:
        """Groups created within the block record ``provenance`` instead of the writer's own."""
        before, self._prov = self._prov, provenance
        try:
            yield
        finally:
            self._prov = before

    def _new_group(self, path: str) -> h5py.Group:
        key = "/" + path.strip("/")
        if key.strip("/") in self._h5:
            del self._h5[key]
        group = self._h5.require_group(key)
        self._written.append(key)
        self._prov_of[key] = self._prov
        return group

    def write_group(
        self,
        path: str,
        datasets: Mapping[str, Any],
        attrs: Mapping[str, Any] | None = None,
        units: Mapping[str, str] | None = None,
    ) -> None:
        """Write a result group of datasets (replacing a group of the same path)."""
        group = self._new_group(path)
        for key, value in datasets.items():
            if isinstance(value, Table):
                self._fill_table(group.create_group(key), value.columns, value.attrs)
                continue
            arr = _as_dataset_value(value)
            kwargs = {"chunks": True} if arr.ndim and arr.size > 4096 else {}
            ds = group.create_dataset(key, data=arr, **kwargs)
            if units and key in units:
                ds.attrs["unit"] = units[key]
        for key, value in (attrs or {}).items():
            group.attrs[key] = _to_attr(value)

    def write_table(self, path: str, columns: Mapping[str, Any], attrs: Mapping[str, Any] | None = None) -> None:
        """Write a table: one 1-D dataset per column and the ``columns`` attribute."""
        lengths = {len(np.atleast_1d(v)) if np.ndim(v) else 1 for v in columns.values()}
        if len(lengths) > 1:
            raise ValueError(f"table {path}: columns differ in length {sorted(lengths)}")
        self._fill_table(self._new_group(path), columns, attrs)

    @staticmethod
    def _fill_table(group: h5py.Group, columns: Mapping[str, Any], attrs: Mapping[str, Any] | None) -> None:
        for key, value in columns.items():
            group.create_dataset(key, data=_as_dataset_value(np.atleast_1d(value)))
        group.attrs["columns"] = np.array(list(columns), dtype=h5py.string_dtype("utf-8"))
        for key, value in (attrs or {}).items():
            group.attrs[key] = _to_attr(value)

    def set_attrs(self, path: str, attrs: Mapping[str, Any]) -> None:
        """Set attributes on a group written in this output."""
        group = self._h5.require_group("/" + path.strip("/"))
        for key, value in attrs.items():
            group.attrs[key] = _to_attr(value)

    def appender(
        self,
        path: str,
        dtype: Any,
        inner_shape: tuple[int, ...] = (),
        unit: str | None = None,
        chunk_rows: int | None = None,
        compression: str | None = None,
    ) -> _Appender:
        """A dataset to fill chunk by chunk (streaming writes); its group must exist.

        The group is created (and its provenance recorded) by the first call for it.
        """
        group_path, name = ("/" + path.strip("/")).rsplit("/", 1)
        if group_path not in self._written and not any(group_path.startswith(w + "/") for w in self._written):
            self._new_group(group_path)
        group = self._h5[group_path or "/"]
        row_bytes = max(1, int(np.prod(inner_shape, dtype=np.int64)) * np.dtype(dtype).itemsize)
        rows = chunk_rows or max(1, min(65536, (1 << 20) // row_bytes))
        ds = group.create_dataset(
            name,
            shape=(0, *inner_shape),
            maxshape=(None, *inner_shape),
            dtype=dtype,
            chunks=(rows, *inner_shape),
            compression=compression,
        )
        if unit:
            ds.attrs["unit"] = unit
        return _Appender(ds)

    def _finish(self) -> None:
        inputs = [r.inputs_record() for r in self._readers]
        attrs: dict[int, dict[str, Any]] = {}
        for path in self._written:
            prov = self._prov_of.get(path, self._prov)
            group = self._h5[path]
            for key, value in attrs.setdefault(id(prov), prov.attrs(inputs)).items():
                group.attrs[key] = value


def _copy_except(src: h5py.Group, dst: h5py.Group, skip: set[str]) -> None:
    """Copy ``src`` into ``dst`` except the objects whose absolute path is in ``skip``."""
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


@contextlib.contextmanager
def write_result(
    source: LogReader | list[LogReader] | None,
    dest: str | os.PathLike,
    *,
    provenance: Provenance | None = None,
    in_place: bool = False,
    replace: list[str] = (),
) -> Iterator[ResultWriter]:
    """Write an output log atomically: the input's content plus the groups written.

    Parameters
    ----------
    source : LogReader or list of LogReader or None
        The log whose content is copied (the first one) and whose reads are recorded as
        provenance (all of them). ``None`` starts a new, empty log.
    dest : path-like or ``"-"``
        Destination; ``"-"`` writes the file to stdout once complete.
    provenance : Provenance
        Command, parameters and task spec recorded on every group written.
    in_place : bool
        Allow ``dest`` to be the input (it is still replaced atomically).
    replace : list of str
        Group paths dropped from the copy because this step writes them anew.
    """
    readers = [] if source is None else (list(source) if isinstance(source, (list, tuple)) else [source])
    if str(dest) != "-" and Path(dest).is_symlink():
        dest = os.path.realpath(dest)  # replace the file the link points to, not the link
    check_output_path(dest, [r.path for r in readers if r.path is not None], in_place)
    if str(dest) != "-" and not in_place:
        _refuse_locked_destination(Path(dest))
    if str(dest) == "-" and sys.stdout.isatty():
        raise UsageError("refusing to write a binary HDF5 file to the terminal", "-o -",
                         "redirect stdout (-o - > out.h5, or | robconf ...) or give -o FILE")
    if str(dest) != "-":
        # the other files this command read (task spec, model, calibration) are never replaced
        for src in _inputs.paths():
            if not any(r.path is not None and _same_file(Path(src), r.path) for r in readers) \
                    and _same_file(Path(src), Path(dest)):
                raise UsageError("output is one of the command's input files", str(dest),
                                 "give -o a new file name")
    to_stdout = str(dest) == "-"
    target_dir = Path(tempfile.gettempdir()) if to_stdout else (Path(dest).parent if str(Path(dest).parent) else Path("."))
    name = "stdout" if to_stdout else Path(dest).name
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{name}.", suffix=".robconf-tmp", dir=target_dir)
    except OSError as exc:
        raise UsageError("cannot create the output file", str(target_dir), exc.strerror or str(exc)) from exc
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        try:
            h5 = h5py.File(tmp, "w", locking="best-effort")
        except OSError as exc:
            raise UsageError("cannot write the output file", str(dest), str(exc).split("(")[0]) from exc
        with h5:
            writer = _start_output(h5, readers, replace, provenance)
            yield writer
            writer._finish()
        try:
            with open(tmp, "rb+") as fh:
                os.fsync(fh.fileno())
        except OSError as exc:
            raise UsageError("cannot write the output file", str(dest), exc.strerror or str(exc)) from exc
        if to_stdout:
            with open(tmp, "rb") as fh:
                shutil.copyfileobj(fh, sys.stdout.buffer, 1 << 20)
            sys.stdout.buffer.flush()
            tmp.unlink()
        else:
            final = Path(dest)
            mode = stat.S_IMODE(final.stat().st_mode) if final.exists() else 0o644
            try:
                os.chmod(tmp, mode)
                os.replace(tmp, final)
            except OSError as exc:
                raise UsageError("cannot replace the output file", str(final), exc.strerror or str(exc)) from exc
            with contextlib.suppress(OSError):
                dir_fd = os.open(final.parent if str(final.parent) else ".", os.O_RDONLY)
                os.fsync(dir_fd)
                os.close(dir_fd)
    except (OSError, RuntimeError) as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        if _is_disk_full(exc):
            raise UsageError("cannot write the output file", str(dest), _disk_full_reason(exc)) from exc
        raise
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def _start_output(h5: h5py.File, readers: list[LogReader], replace: Iterable[str],
                  provenance: Provenance | None) -> ResultWriter:
    """Fill a new output with the first input's content (less ``replace``), or a bare log root."""
    if readers:
        try:
            _copy_except(readers[0]._file, h5, {"/" + p.strip("/") for p in replace})
        except _H5_ERRORS as exc:
            if not _raised_in_h5py(exc) or _is_disk_full(exc):
                raise
            raise DataError(
                "input cannot be copied to the output (truncated or corrupt HDF5)", readers[0].display_name
            ) from exc
    else:
        h5.attrs["robconf_format"] = FORMAT_NAME
        h5.attrs["robconf_format_version"] = FORMAT_VERSION
    return ResultWriter(h5, provenance or Provenance(), readers)


class MemoryOutput:
    """The in-memory counterpart of :func:`write_result`: fill :attr:`writer`, then :meth:`reader`."""

    _count = 0

    def __init__(self, source: LogReader | None, *, replace: Iterable[str] = (), provenance: Provenance | None = None,
                 name: str = "<memory>"):
        MemoryOutput._count += 1
        self.name = name
        # the core driver keeps the whole file in memory; nothing touches the disk
        self._h5 = h5py.File(f"robconf-memory-{os.getpid()}-{MemoryOutput._count}.h5", "w", driver="core",
                             backing_store=False)
        self.writer = _start_output(self._h5, [source] if source is not None else [], replace, provenance)

    def reader(self) -> LogReader:
        """Finish the writes and open the result as a validated log."""
        self.writer._finish()
        self._h5.flush()
        return LogReader(self.name, _file=self._h5)


def memory_log(log: LogData, *, name: str = "<memory>", provenance: Provenance | None = None) -> LogReader:
    """A validated in-memory log (no file) holding :class:`~robconf.logdata.LogData`."""
    out = MemoryOutput(None, provenance=provenance, name=name)
    _fill_log(out.writer, log, compression=None)
    return out.reader()


def _refuse_locked_destination(dest: Path) -> None:
    """Refuse to replace an HDF5 file that another program is writing (it holds HDF5's lock).

    Renaming over it would succeed, but the other program would go on writing into the
    replaced file and lose its work.
    """
    try:
        if not dest.is_file() or dest.stat().st_size == 0 or not h5py.is_hdf5(dest):
            return
        with h5py.File(dest, "r", locking=True):
            pass
    except BlockingIOError as exc:
        raise UsageError("output file is being written by another program", str(dest),
                         "wait for it to finish, or choose another -o") from exc
    except (OSError, ValueError, RuntimeError) as exc:
        text = str(exc).lower()
        if "unable to lock" in text or "file locking" in text:
            raise UsageError("output file is being written by another program", str(dest),
                             "wait for it to finish, or choose another -o") from exc
        # an unreadable old file is simply replaced


_DISK_FULL = ("no space left", "file too large", "disk quota", "errno = 28", "errno = 27", "errno = 122")


def _is_disk_full(exc: OSError) -> bool:
    import errno

    return getattr(exc, "errno", None) in (errno.ENOSPC, errno.EFBIG, errno.EDQUOT) or any(
        k in str(exc).lower() for k in _DISK_FULL
    )


def _disk_full_reason(exc: OSError) -> str:
    text = str(exc).lower()
    if "quota" in text or "errno = 122" in text:
        return "disk quota exceeded"
    if "too large" in text or "errno = 27" in text:
        return "file size limit reached"
    return "no space left on the device"


def _write_tree(group: h5py.Group, tree: Mapping[str, Any]) -> None:
    for key, value in tree.items():
        if isinstance(value, Table):
            ResultWriter._fill_table(group.create_group(key), value.columns, value.attrs)
        elif isinstance(value, Mapping):
            _write_tree(group.create_group(key), value)
        elif isinstance(value, np.ndarray):
            group.create_dataset(key, data=_as_dataset_value(value), **({"chunks": True} if value.size > 4096 else {}))
        else:
            group.attrs[key] = _to_attr(value)


def write_log(
    dest: str | os.PathLike,
    log: LogData,
    *,
    provenance: Provenance | None = None,
    compression: str | None = None,
) -> None:
    """Write a new robconf log from :class:`~robconf.logdata.LogData`, atomically.

    Parameters
    ----------
    compression : str, optional
        HDF5 filter for signals (``"gzip"`` keeps sample logs small).
    """
    with write_result(None, dest, provenance=provenance) as out:
        _fill_log(out, log, compression)


def _fill_log(out: ResultWriter, log: LogData, compression: str | None) -> None:
    h5 = out._h5
    meta = h5.create_group("meta")
    for key, value in log.meta.items():
        meta.attrs[key] = _to_attr(value)
    streams = h5.create_group("streams")
    for name, stream in log.streams.items():
        _write_stream(streams.create_group(name), name, stream, compression)
    if log.truth:
        _write_tree(h5.create_group("truth"), log.truth)
    out._written.append("/streams")
    out._prov_of["/streams"] = out._prov


def _write_stream(group: h5py.Group, name: str, stream: Stream, compression: str | None) -> None:
    time = np.asarray(stream.time, dtype=np.float64)
    group.create_dataset("time", data=time).attrs["unit"] = "s"
    for sig, values in stream.signals.items():
        values = np.asarray(values)
        if len(values) != len(time):
            raise ValueError(f"stream {name}: signal {sig} has {len(values)} samples, time has {len(time)}")
        opts: dict[str, Any] = {}
        if values.size > 4096:
            opts["chunks"] = True
            if compression:
                opts.update(compression=compression, shuffle=True)
        ds = group.create_dataset(sig, data=values, **opts)
        if sig in stream.units:
            ds.attrs["unit"] = stream.units[sig]
    for key, value in stream.attrs.items():
        group.attrs[key] = _to_attr(value)


# --------------------------------------------------------------------------- other HDF5 files
def write_tree_file(
    dest: str | os.PathLike,
    root: str,
    tree: Mapping[str, Any],
    *,
    provenance: Provenance | None = None,
    readers: list[LogReader] = (),
) -> None:
    """Write an HDF5 file that is not a log (model, calibration) atomically.

    ``tree`` is written under group ``root``: an ndarray becomes a dataset, a dict a
    subgroup, a :class:`~robconf.logdata.Table` a table, anything else an attribute.
    Provenance attributes are set on ``root``.
    """
    readers = list(readers)
    with write_result(None, dest, provenance=provenance) as out:
        h5 = out._h5
        for key in ("robconf_format", "robconf_format_version"):
            del h5.attrs[key]
        h5.attrs["robconf_file"] = root.strip("/")
        _write_tree(out._new_group(root), tree)
        out._readers = readers


def read_tree_file(path: str | os.PathLike, root: str, what: str) -> dict[str, Any]:
    """Read back a file written by :func:`write_tree_file`: nested dict of arrays and attrs.

    Raises
    ------
    ModelError
        The file is HDF5 but has no group ``root`` (it is not a ``what``).
    """
    with open_hdf5_file(path, what) as h5:
        group = h5.get(root.strip("/"))
        if not isinstance(group, h5py.Group):
            raise ModelError(f"not a robconf {what}", f"{path}:/{root.strip('/')}", f"expected group /{root.strip('/')}")
        try:
            return _read_tree(group)
        except ModelError as exc:
            exc.where = f"{path}:{exc.where}" if exc.where else str(path)
            raise
        except _H5_ERRORS as exc:
            if not _raised_in_h5py(exc):
                raise
            raise ModelError(f"{what} cannot be read (truncated or corrupt)", str(path)) from exc


#: Deepest group nesting read from a model or calibration file (robconf writes a few levels).
_MAX_TREE_DEPTH = 32


def _read_tree(group: h5py.Group, depth: int = 0) -> dict[str, Any]:
    if depth > _MAX_TREE_DEPTH:
        raise ModelError(f"groups nested more than {_MAX_TREE_DEPTH} deep", group.name)
    out: dict[str, Any] = _attrs_dict(group)
    for key in group.keys():
        try:
            _check_link(group, key, f"{group.name}/{key}")
        except DataError as exc:
            raise ModelError(exc.what, exc.where, exc.hint) from exc
        obj = group.get(key)
        if isinstance(obj, h5py.Group):
            out[key] = _read_tree(obj, depth + 1)
        elif isinstance(obj, h5py.Dataset):
            try:
                _check_dataset(obj, obj.name)
                _check_read_size(int(np.prod(obj.shape, dtype=np.int64)) * obj.dtype.itemsize, obj.name)
            except DataError as exc:
                raise ModelError(exc.what, exc.where, exc.hint) from exc
            if obj.dtype.kind in "SO" and h5py.check_string_dtype(obj.dtype) is not None:
                out[key] = np.array(obj.asstr()[...], dtype=object)
            elif obj.dtype.kind not in _NUMERIC_KINDS:
                raise ModelError(f"dataset of unsupported type {obj.dtype}", obj.name)
            else:
                out[key] = obj[...]
    return out


# --------------------------------------------------------------------------- MATLAB v7.3
_MAT73_NUMERIC = {
    "double", "single", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64", "logical",
}


def read_mat73(path: str | os.PathLike) -> dict[str, Any]:
    """Read a MATLAB v7.3 .mat file (HDF5) into plain Python values, in MATLAB's layout.

    MATLAB writes arrays column-major, so HDF5 holds them with the axes reversed; they are
    transposed back here, so a MATLAB 3xT matrix comes back with shape (3, T).

    Returns
    -------
    dict
        Variable name -> value: a numeric ndarray in MATLAB's shape (``logical`` as bool),
        ``str`` for a char array, ``dict`` for a scalar struct (field -> value), ``list`` of
        such dicts for a struct array (MATLAB's linear order), an object ndarray of values
        for a cell array, and ``None`` for what robconf does not read (sparse matrices,
        function handles, class objects).

    Raises
    ------
    DataError
        The file is not HDF5 or cannot be read.
    """
    path = Path(path)
    try:
        h5 = h5py.File(path, "r", locking="best-effort")
    except (OSError, ValueError) as exc:
        raise DataError("MATLAB v7.3 file cannot be read as HDF5 (truncated or corrupt)", str(path)) from exc

    def mclass(obj: Any) -> str | None:
        value = obj.attrs.get("MATLAB_class", None)
        return None if value is None else _decode(value)

    def deref(ref: Any) -> Any:
        return value_of(h5[ref]) if ref else None

    def value_of(obj: Any) -> Any:
        cls = mclass(obj)
        if isinstance(obj, h5py.Group):
            if "MATLAB_sparse" in obj.attrs or cls not in (None, "struct"):
                return None
            fields = [k for k in obj.keys() if not k.startswith("#")]
            members = {k: obj[k] for k in fields}
            # A struct array stores, per field, an array of references without MATLAB_class.
            is_array = bool(members) and all(
                isinstance(m, h5py.Dataset) and h5py.check_dtype(ref=m.dtype) is not None and "MATLAB_class" not in m.attrs
                for m in members.values()
            )
            if not is_array:
                return {k: value_of(m) for k, m in members.items()}
            refs = {k: np.asarray(m[()]).T.ravel(order="F") for k, m in members.items()}
            count = len(next(iter(refs.values())))
            return [{k: deref(refs[k][i]) for k in fields} for i in range(count)]
        if obj.attrs.get("MATLAB_empty", 0):
            dims = np.asarray(obj[()]).ravel()
            shape = tuple(int(d) for d in dims) if cls != "char" else (0, 0)
            return "" if cls == "char" else np.zeros(shape or (0, 0), dtype=bool if cls == "logical" else np.float64)
        data = obj[()]
        if h5py.check_dtype(ref=obj.dtype) is not None:
            arr = np.asarray(data).T
            out = np.empty(arr.shape, dtype=object)
            for idx in np.ndindex(arr.shape):
                out[idx] = deref(arr[idx])
            return out
        if cls == "char":
            codes = np.asarray(data).T
            return "".join(chr(int(c)) for row in np.atleast_2d(codes) for c in row)
        if cls is not None and cls not in _MAT73_NUMERIC:
            return None
        arr = np.asarray(data)
        if arr.dtype.names and {"real", "imag"} <= set(arr.dtype.names):
            arr = arr["real"] + 1j * arr["imag"]
        if arr.dtype.kind not in "iufbc":
            return None
        arr = arr.T
        return arr.astype(bool) if cls == "logical" else arr

    try:
        with h5:
            return {name: value_of(obj) for name, obj in h5.items() if not name.startswith("#")}
    except (OSError, RuntimeError, KeyError, ValueError) as exc:
        raise DataError("MATLAB v7.3 file cannot be read (truncated or corrupt)", str(path)) from exc
