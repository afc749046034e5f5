"""Writing robconf logs and results, atomically (docs/method.md §1, §8).

A result is written to a temporary file beside the destination and renamed over it only
when complete, so an interrupted run leaves the old file or the new one, never half;
``"-"`` writes the finished file to stdout. Every group a step writes records its
provenance: the command, the parameters, the task spec and what was read from the inputs.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import io
import json
import os
import sys
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from .._json import jsonable
from .._version import __version__
from ..exceptions import DataError, UsageError
from ..logdata import LogData, Stream, Table
from ._guards import H5_ERRORS, raised_in_h5py
from .files import atomic_path, copy_to_stdout, disk_full_reason, is_disk_full, same_file, spool_path
from .reader import FORMAT_NAME, FORMAT_VERSION, LogReader

__all__ = [
    "Provenance",
    "ResultWriter",
    "Appender",
    "MemoryOutput",
    "check_output_path",
    "memory_log",
    "write_log",
    "write_result",
]


@dataclass
class Provenance:
    """What a step records about how a group was made (docs/method.md §1).

    Parameters
    ----------
    command : list of str
        The command line (default: this process's ``sys.argv``).
    parameters : dict
        Every parameter value used.
    task_spec : str, optional
        The task spec's text (``score``, ``roles``).
    """

    command: list[str] = field(default_factory=lambda: list(sys.argv))
    parameters: dict[str, Any] = field(default_factory=dict)
    task_spec: str | None = None

    def attrs(self, inputs: list[dict[str, Any]]) -> dict[str, Any]:
        """The provenance attributes of a group, given the input records of its readers.

        Parameters
        ----------
        inputs : list of dict
            The input records of the readers (:meth:`LogReader.inputs_record`).

        Returns
        -------
        dict
            ``robconf_version``, ``created``, ``command``, ``parameters``, ``inputs`` and, when set,
            ``task_spec``.
        """
        out = {
            "robconf_version": __version__,
            "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
            "command": json.dumps(list(self.command)),
            "parameters": json.dumps(jsonable(self.parameters, allow_nan=True), sort_keys=True),
            "inputs": json.dumps(inputs),
        }
        if self.task_spec is not None:
            out["task_spec"] = self.task_spec
        return out


#: HDF5 file format of robconf's outputs: 1.8's, whose dense attribute storage holds attributes
#: of any size (a spec of 5000 components lists 5000 names), readable by HDF5 1.8 and later.
LIBVER = ("v108", "v110")


# --------------------------------------------------------------------------- values
def to_attr(value: Any) -> Any:
    """An HDF5 attribute value: a list of str as a string array, containers as JSON, None as "".

    Parameters
    ----------
    value : Any
        A Python or numpy value.

    Returns
    -------
    Any
        A value h5py stores as an attribute.
    """
    if isinstance(value, (list, tuple)) and value and all(isinstance(v, str) for v in value):
        return np.array(value, dtype=h5py.string_dtype("utf-8"))
    if isinstance(value, (dict, list, tuple)):
        return json.dumps(jsonable(value, allow_nan=True))
    if value is None:
        return ""
    return value


def _as_dataset_value(values: Any) -> np.ndarray:
    """Dataset content: text (str or object arrays) as UTF-8 strings, None as ""."""
    arr = np.asarray(values)
    if arr.dtype.kind in "UO":
        flat = ["" if v is None else str(v) for v in arr.ravel()]
        return np.array(flat, dtype=h5py.string_dtype("utf-8")).reshape(arr.shape)
    return arr


def _write_tree(group: h5py.Group, tree: Mapping[str, Any]) -> None:
    for key, value in tree.items():
        if isinstance(value, Table):
            _fill_table(group.create_group(key), value.columns, value.attrs)
        elif isinstance(value, Mapping):
            _write_tree(group.create_group(key), value)
        elif isinstance(value, np.ndarray):
            group.create_dataset(key, data=_as_dataset_value(value), **({"chunks": True} if value.size > 4096 else {}))
        else:
            group.attrs[key] = to_attr(value)


def _fill_table(group: h5py.Group, columns: Mapping[str, Any], attrs: Mapping[str, Any] | None) -> None:
    for key, value in columns.items():
        group.create_dataset(key, data=_as_dataset_value(np.atleast_1d(value)))
    group.attrs["columns"] = np.array(list(columns), dtype=h5py.string_dtype("utf-8"))
    for key, value in (attrs or {}).items():
        group.attrs[key] = to_attr(value)


# --------------------------------------------------------------------------- the writer
class Appender:
    """A dataset grown chunk by chunk along its first axis (:meth:`ResultWriter.appender`).

    Parameters
    ----------
    ds : h5py.Dataset
        A dataset created resizable along its first axis.
    """

    def __init__(self, ds: h5py.Dataset):
        self._ds = ds
        self.length = 0

    def append(self, values: np.ndarray) -> None:
        """Add rows at the end.

        Parameters
        ----------
        values : ndarray
            Rows of the dataset's inner shape.
        """
        _check_room(self._ds.file)
        values = np.asarray(values)
        n = len(values)
        self._ds.resize(self.length + n, axis=0)
        self._ds[self.length:self.length + n] = values
        self.length += n


def _check_room(h5: Any) -> None:
    """Raise the disk-full failure of ``h5``'s file, if a write already hit it (stops a writer
    early instead of holding the rest of the output in memory; see :class:`_RoomCheckedFile`)."""
    raw = getattr(h5, "_robconf_room", None)
    if raw is not None and raw.failure is not None:
        raise raw.failure


class ResultWriter:
    """The open temporary output of :func:`write_result`; see there.

    Parameters
    ----------
    h5 : h5py.File
        The temporary output file.
    readers : list of LogReader
        The inputs (their hashes go into the provenance).
    provenance : Provenance, optional
        What the groups written record by default.
    """

    def __init__(self, h5: h5py.File, provenance: Provenance, readers: list[LogReader]):
        self._h5 = h5
        self._prov = provenance
        self._readers = readers
        self._written: list[str] = []
        self._prov_of: dict[str, Provenance] = {}

    @contextlib.contextmanager
    def provenance(self, provenance: Provenance) -> Iterator[None]:
        """Groups created within the block record ``provenance`` instead of the writer's own.

        Parameters
        ----------
        provenance : Provenance
            What those groups record.

        Yields
        ------
        None
            Groups created in the block carry it.
        """
        before, self._prov = self._prov, provenance
        try:
            yield
        finally:
            self._prov = before

    def _new_group(self, path: str) -> h5py.Group:
        _check_room(self._h5)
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
        """Write a result group of datasets (replacing a group of the same path).

        Parameters
        ----------
        path : str
            The group, e.g. ``"/confidence"``.
        datasets : mapping of str to array-like
            Dataset name to values.
        attrs : mapping, optional
            Attributes of the group (besides provenance).
        units : mapping of str to str, optional
            Dataset name to its ``unit`` attribute.
        """
        group = self._new_group(path)
        for key, value in datasets.items():
            if isinstance(value, Table):
                _fill_table(group.create_group(key), value.columns, value.attrs)
                continue
            arr = _as_dataset_value(value)
            kwargs = {"chunks": True} if arr.ndim and arr.size > 4096 else {}
            ds = group.create_dataset(key, data=arr, **kwargs)
            if units and key in units:
                ds.attrs["unit"] = units[key]
        for key, value in (attrs or {}).items():
            group.attrs[key] = to_attr(value)

    def write_table(self, path: str, columns: Mapping[str, Any], attrs: Mapping[str, Any] | None = None) -> None:
        """Write a table: one 1-D dataset per column and the ``columns`` attribute.

        Parameters
        ----------
        path : str
            The table's group.
        columns : mapping of str to array-like
            Column name to 1-D values of equal length, in order.
        attrs : mapping, optional
            Attributes of the group.
        """
        lengths = {len(np.atleast_1d(v)) if np.ndim(v) else 1 for v in columns.values()}
        if len(lengths) > 1:
            raise ValueError(f"table {path}: columns differ in length {sorted(lengths)}")
        _fill_table(self._new_group(path), columns, attrs)

    def set_attrs(self, path: str, attrs: Mapping[str, Any]) -> None:
        """Set attributes on a group written in this output.

        Parameters
        ----------
        path : str
            The group.
        attrs : mapping
            Attribute name to value.
        """
        _check_room(self._h5)
        group = self._h5.require_group("/" + path.strip("/"))
        for key, value in attrs.items():
            group.attrs[key] = to_attr(value)

    def appender(
        self,
        path: str,
        dtype: Any,
        inner_shape: tuple[int, ...] = (),
        unit: str | None = None,
        chunk_rows: int | None = None,
        compression: str | None = None,
    ) -> Appender:
        """A dataset to fill chunk by chunk (streaming writes); its group must exist.

        The group is created (and its provenance recorded) by the first call for it.

        Parameters
        ----------
        path : str
            The dataset's path.
        dtype : numpy dtype
            Its type.
        inner_shape : tuple of int
            The shape of one row (after the first axis).
        unit : str, optional
            Its ``unit`` attribute.
        chunk_rows : int, optional
            Rows per HDF5 chunk; None: chosen from the row size.
        compression : str, optional
            HDF5 filter, e.g. ``"gzip"``.

        Returns
        -------
        Appender
            Call :meth:`Appender.append` with each chunk.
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
        return Appender(ds)

    def write_tree(self, path: str, tree: Mapping[str, Any]) -> None:
        """Write a nested mapping as group ``path``: an ndarray becomes a dataset, a mapping a
        subgroup, a :class:`~robconf.logdata.Table` a table, anything else an attribute.

        Parameters
        ----------
        path : str
            The group to create.
        tree : mapping
            Its content.
        """
        _write_tree(self._new_group(path), tree)

    def finish(self) -> None:
        """Record the provenance on every group written (the writers call it when done)."""
        _check_room(self._h5)
        inputs = [r.inputs_record() for r in self._readers]
        attrs: dict[int, dict[str, Any]] = {}
        for path in self._written:
            prov = self._prov_of.get(path, self._prov)
            group = self._h5[path]
            for key, value in attrs.setdefault(id(prov), prov.attrs(inputs)).items():
                group.attrs[key] = value


# --------------------------------------------------------------------------- destinations
def check_output_path(
    dest: str | os.PathLike, inputs: Sequence[str | os.PathLike] = (), in_place: bool = False, *,
    what: str = "output",
) -> None:
    """Refuse an output path that cannot be written safely (docs/method.md §8: bad usage, exit 2).

    ``what`` names the output in messages ("output", "figure").

    Parameters
    ----------
    dest : path-like or ``"-"``
        The output path.
    inputs : sequence of path-like
        The files the command reads.
    in_place : bool
        Allow ``dest`` to be one of ``inputs``.
    what : str
        What the output is, for messages.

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
            if str(src) != "-" and same_file(Path(src), path):
                hint = "use --in-place to update it, or another -o" if what == "output" else f"name the {what} anew"
                raise UsageError(f"{what} is the input file", str(path), hint)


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


class _RoomCheckedFile(io.RawIOBase):
    """The file HDF5 writes an output through (h5py's ``fileobj`` driver), surviving a full disk.

    When a write fails for lack of room (disk full, quota, the file-size limit ``ulimit -f``),
    HDF5 cannot be stopped cleanly: each later flush of its caches fails again, a dataset
    closed while the error unwinds prints a traceback (h5py cannot raise from there) and
    HDF5's clean-up at exit crashes the process (SIGSEGV). So the first such failure is kept
    (:attr:`failure`) and what HDF5 writes after it is held in memory, where HDF5 can read it
    back: HDF5 finishes and closes normally, and :func:`_hdf5_at` reports the failure once
    (the incomplete file is removed by :func:`~robconf.io.files.atomic_path`). The writer
    checks :attr:`failure` before each group or chunk it writes (:meth:`ResultWriter._room`),
    so what is held in memory stays about one dataset.
    """

    def __init__(self, path: Path):
        super().__init__()
        self._fd = os.open(path, os.O_RDWR)
        self._pos = 0
        self.failure: OSError | None = None
        self._held: list[tuple[int, bytes]] = []  # (offset, bytes) written after the failure, in order

    def readable(self) -> bool:
        return True

    def writable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return True

    def _end(self) -> int:
        size = os.fstat(self._fd).st_size
        return max([size, *(off + len(data) for off, data in self._held)])

    def seek(self, offset: int, whence: int = os.SEEK_SET) -> int:
        base = {os.SEEK_SET: 0, os.SEEK_CUR: self._pos, os.SEEK_END: self._end()}[whence]
        self._pos = base + offset
        return self._pos

    def tell(self) -> int:
        return self._pos

    def readinto(self, buffer: Any) -> int:
        view = memoryview(buffer).cast("B")
        n, got = len(view), 0
        while got < n:
            chunk = os.pread(self._fd, n - got, self._pos + got)
            if not chunk:
                break
            view[got:got + len(chunk)] = chunk
            got += len(chunk)
        view[got:] = bytes(n - got)  # past the end: zeros, as HDF5's own driver gives
        for off, data in self._held:  # later writes over earlier ones
            lo, hi = max(off, self._pos), min(off + len(data), self._pos + n)
            if lo < hi:
                view[lo - self._pos:hi - self._pos] = data[lo - off:hi - off]
        self._pos += n
        return n

    def _room(self, exc: OSError) -> None:
        if not is_disk_full(exc):
            raise exc
        self.failure = exc

    def write(self, data: Any) -> int:
        view = memoryview(data).cast("B")
        done = 0
        if self.failure is None:
            try:
                while done < len(view):
                    done += os.pwrite(self._fd, view[done:], self._pos + done)
            except OSError as exc:
                self._room(exc)
        if done < len(view):
            self._held.append((self._pos + done, bytes(view[done:])))
        self._pos += len(view)
        return len(view)

    def truncate(self, size: int | None = None) -> int:
        size = self._pos if size is None else size
        if self.failure is None:
            try:
                os.ftruncate(self._fd, size)
            except OSError as exc:
                self._room(exc)
        return size

    def flush(self) -> None:
        return None  # nothing is buffered here

    def close(self) -> None:
        if self._fd >= 0:
            with contextlib.suppress(OSError):
                os.close(self._fd)
            self._fd = -1
            self._held = []
        super().close()


@contextlib.contextmanager
def _hdf5_at(tmp: Path, dest: str | os.PathLike) -> Iterator[h5py.File]:
    """A new HDF5 file at ``tmp``; a full disk or file-size limit is one clean error (exit 2).

    HDF5 writes through :class:`_RoomCheckedFile`, which keeps the first failure for lack of
    room and lets HDF5 finish; the failure is raised once the file is closed.
    """
    try:
        raw = _RoomCheckedFile(tmp)
        h5 = h5py.File(raw, "w", libver=LIBVER)
        h5._robconf_room = raw  # read by ResultWriter._room
    except OSError as exc:
        reason = disk_full_reason(exc) if is_disk_full(exc) else str(exc).split("(")[0]
        raise UsageError("cannot write the output file", str(dest), reason) from exc
    try:
        try:
            yield h5
        except BaseException:
            with contextlib.suppress(Exception):
                h5.close()
            if raw.failure is not None:  # what went wrong first: the disk
                raise UsageError("cannot write the output file", str(dest), disk_full_reason(raw.failure)) from None
            raise
        h5.close()
        if raw.failure is not None:
            raise UsageError("cannot write the output file", str(dest), disk_full_reason(raw.failure)) from None
    finally:
        raw.close()


@contextlib.contextmanager
def atomic_hdf5(dest: str | os.PathLike, inputs: Sequence[Path] = (), *, in_place: bool = False) -> Iterator[h5py.File]:
    """A new HDF5 file that replaces ``dest`` (or goes to stdout for ``"-"``) only when complete.

    The destination is checked first (:func:`check_output_path`; not one of ``inputs``
    unless ``in_place``, nor a file the command read, nor a file another program is
    writing). On any error the temporary file is removed and ``dest`` is untouched
    (:func:`~robconf.io.files.atomic_path`).

    Parameters
    ----------
    dest : path-like or ``"-"``
        The destination.
    inputs : sequence of Path
        The files the command reads.
    in_place : bool
        Allow ``dest`` to be one of ``inputs``.

    Yields
    ------
    h5py.File
        The temporary file to fill.
    """
    if str(dest) != "-" and Path(dest).is_symlink():
        dest = os.path.realpath(dest)  # replace the file the link points to, not the link
    check_output_path(dest, inputs, in_place)
    if str(dest) != "-" and not in_place:
        _refuse_locked_destination(Path(dest))
    if str(dest) == "-":
        if sys.stdout.isatty():
            raise UsageError("refusing to write a binary HDF5 file to the terminal", "-o -",
                             "redirect stdout (-o - > out.h5, or | robconf ...) or give -o FILE")
        # built in a temporary file (HDF5 needs to seek), then copied out with every write checked
        with spool_path("stdout") as tmp:
            with _hdf5_at(tmp, dest) as h5:
                yield h5
            with open(tmp, "rb") as fh:
                copy_to_stdout(fh)
        return
    with atomic_path(dest, allowed_inputs=inputs) as tmp, _hdf5_at(tmp, dest) as h5:
        yield h5


# --------------------------------------------------------------------------- results
@contextlib.contextmanager
def write_result(
    source: LogReader | Sequence[LogReader] | None,
    dest: str | os.PathLike,
    *,
    provenance: Provenance | None = None,
    in_place: bool = False,
    replace: Iterable[str] = (),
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
    readers = [] if source is None else ([source] if isinstance(source, LogReader) else list(source))
    with atomic_hdf5(dest, [r.path for r in readers if r.path is not None], in_place=in_place) as h5:
        writer = _start_output(h5, readers, replace, provenance)
        yield writer
        writer.finish()


def _start_output(h5: h5py.File, readers: list[LogReader], replace: Iterable[str],
                  provenance: Provenance | None) -> ResultWriter:
    """Fill a new output with the first input's content (less ``replace``), or a bare log root."""
    if readers:
        try:
            readers[0].copy_to(h5, replace)
        except H5_ERRORS as exc:
            if not raised_in_h5py(exc) or is_disk_full(exc):
                raise
            raise DataError(
                "input cannot be copied to the output (truncated or corrupt HDF5)", readers[0].display_name
            ) from exc
    else:
        h5.attrs["robconf_format"] = FORMAT_NAME
        h5.attrs["robconf_format_version"] = FORMAT_VERSION
    return ResultWriter(h5, provenance or Provenance(), readers)


class MemoryOutput:
    """The in-memory counterpart of :func:`write_result`: fill :attr:`writer`, then :meth:`reader`.

    Parameters
    ----------
    source : LogReader or None
        The log whose content is copied first (None: an empty log).
    replace : iterable of str
        Groups of ``source`` not copied (they are rewritten).
    provenance : Provenance, optional
        What the groups written record.
    name : str
        The name of the log, for messages.
    """

    _count = 0

    def __init__(self, source: LogReader | None, *, replace: Iterable[str] = (), provenance: Provenance | None = None,
                 name: str = "<memory>"):
        MemoryOutput._count += 1
        self.name = name
        # the core driver keeps the whole file in memory; nothing touches the disk
        self._h5 = h5py.File(f"robconf-memory-{os.getpid()}-{MemoryOutput._count}.h5", "w", driver="core",
                             backing_store=False, libver=LIBVER)
        self.writer = _start_output(self._h5, [source] if source is not None else [], replace, provenance)

    def reader(self) -> LogReader:
        """Finish the writes and open the result as a validated log.

        Returns
        -------
        LogReader
            The log in memory.
        """
        self.writer.finish()
        self._h5.flush()
        return LogReader(self.name, open_file=self._h5)


def memory_log(log: LogData, *, name: str = "<memory>", provenance: Provenance | None = None) -> LogReader:
    """A validated in-memory log (no file) holding :class:`~robconf.logdata.LogData`.

    Parameters
    ----------
    log : LogData
        The content.
    name : str
        The log's name, for messages.
    provenance : Provenance, optional
        What the groups written record; None: the running command with no parameters.

    Returns
    -------
    LogReader
        The validated log.
    """
    out = MemoryOutput(None, provenance=provenance, name=name)
    _fill_log(out.writer, log, compression=None)
    return out.reader()


# --------------------------------------------------------------------------- new logs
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
    dest : path-like or ``"-"``
        The new file.
    log : LogData
        Its content.
    provenance : Provenance, optional
        What the groups written record; None: the running command with no parameters.
    compression : str, optional
        HDF5 filter for signals (``"gzip"`` keeps sample logs small).
    """
    with write_result(None, dest, provenance=provenance) as out:
        _fill_log(out, log, compression)


def _fill_log(out: ResultWriter, log: LogData, compression: str | None) -> None:
    h5 = out._h5
    meta = h5.create_group("meta")
    for key, value in log.meta.items():
        meta.attrs[key] = to_attr(value)
    streams = h5.create_group("streams")
    for name, stream in log.streams.items():
        _check_room(h5)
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
        group.attrs[key] = to_attr(value)
