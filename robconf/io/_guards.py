"""The file-safety guards every HDF5 read goes through.

A file given to robconf may be truncated, corrupt or hostile. Before h5py follows or reads
anything, these checks refuse what could leave the file (external links, external storage,
virtual datasets) or exhaust the machine (enormous chunks, reads larger than memory), and
turn the many ways HDF5 reports a damaged file into one :class:`~robconf.exceptions.DataError`.
"""

from __future__ import annotations

import faulthandler
import functools
import os
import select
import signal
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import h5py
import numpy as np

from .. import _inputs
from ..exceptions import DataError, RobconfError, UsageError

__all__ = [
    "H5_ERRORS",
    "MAX_CHUNK_BYTES",
    "NUMERIC_KINDS",
    "attrs_dict",
    "check_dataset",
    "check_link",
    "check_read_size",
    "corruption_as_data_error",
    "decode",
    "open_hdf5_file",
    "probe_hdf5_file",
    "raised_in_h5py",
]

#: Largest HDF5 chunk robconf reads. Reading any part of a chunk inflates all of it, so a
#: file with one enormous compressed chunk (a "zip bomb") is refused before it is read.
#: h5py's automatic chunks and robconf's own are at most a few MB.
MAX_CHUNK_BYTES = 256 * 1024 * 1024
#: dtype kinds of the datasets robconf reads as numbers (bool, int, unsigned, float)
NUMERIC_KINDS = "iufb"
#: What h5py raises on a damaged file, besides OSError: HDF5 reports corruption in many ways.
H5_ERRORS = (OSError, RuntimeError, KeyError, ValueError, TypeError, IndexError, UnicodeDecodeError, OverflowError)
#: Seconds the probe of a file's metadata may take before the file counts as hostile
#: (:func:`probe_hdf5_file`); ``ROBCONF_READ_TIMEOUT`` overrides it. A log of 50,000 signals
#: takes about a second here, a hanging file forever.
PROBE_SECONDS = 30.0


def decode(value: Any) -> Any:
    """HDF5 attribute or dataset value as plain Python / numpy (strings decoded).

    Parameters
    ----------
    value : Any
        What h5py returned.

    Returns
    -------
    Any
        str for bytes, lists of str for string arrays, Python scalars for numpy ones.
    """
    if isinstance(value, h5py.Empty):  # an attribute with a type but no value
        return None
    if isinstance(value, (h5py.Reference, h5py.RegionReference)):
        return str(value)
    if isinstance(value, np.void) or (isinstance(value, np.ndarray) and value.dtype.names):
        return decode(value.tolist())  # compound values: tuples of plain values
    if isinstance(value, (list, tuple)):
        return [decode(v) for v in value]
    if isinstance(value, bytes):
        return value.decode("utf-8", errors="replace")
    if isinstance(value, np.ndarray) and value.dtype.kind in "SO":
        return np.array([decode(v) for v in value.ravel()], dtype=object).reshape(value.shape)
    if isinstance(value, np.generic):
        return value.item()
    return value


def attrs_dict(obj: h5py.HLObject) -> dict[str, Any]:
    """An object's attributes as plain values; one that h5py cannot read is ``None``.

    Parameters
    ----------
    obj : h5py object
        A file, group or dataset.

    Returns
    -------
    dict
        Attribute name to value.
    """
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
            out[key] = decode(obj.attrs[key])
        except (OSError, TypeError, ValueError):
            out[key] = None  # an attribute of a type h5py cannot read: reported as missing
    return out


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


def check_read_size(nbytes: int, where: str, what: str = "dataset") -> None:
    """Refuse a read larger than memory allows (a file may declare far more than it holds).

    Parameters
    ----------
    nbytes : int
        The size of the read.
    where : str
        The place named in the error (``file:/path``).
    what : str
        What is read, for the message.
    """
    budget = _memory_budget()
    if nbytes > budget:
        raise DataError(
            f"{what} too large to read into memory ({nbytes / 1e9:.3g} GB, limit {budget / 1e9:.3g} GB)",
            where,
            "the file declares more data than this machine can hold",
        )


def check_dataset(ds: h5py.Dataset, where: str) -> None:
    """Refuse datasets whose data lives outside the file or whose chunks are bombs.

    Parameters
    ----------
    ds : h5py.Dataset
        The dataset.
    where : str
        The place named in the error (``file:/path``).
    """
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


def check_whole_read(ds: h5py.Dataset, where: str) -> None:
    """:func:`check_dataset`, and that the whole dataset fits in memory.

    Parameters
    ----------
    ds : h5py.Dataset
        The dataset.
    where : str
        The place named in the error (``file:/path``).
    """
    check_dataset(ds, where)
    check_read_size(int(np.prod(ds.shape, dtype=np.int64)) * ds.dtype.itemsize, where)


def check_link(group: h5py.Group, name: str, where: str) -> None:
    """Refuse a link that leaves the file (an external link), before following it.

    Parameters
    ----------
    group : h5py.Group
        The group holding the link.
    name : str
        The link's name.
    where : str
        The place named in the error (``file:/path``).
    """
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


def open_hdf5_file(path: str | os.PathLike, what: str = "file", *, known_hdf5: bool = False) -> h5py.File:
    """Open an HDF5 file read-only, turning every failure into one clear error.

    The file is noted as one of the running command's inputs (:mod:`robconf._inputs`), so
    no output replaces it.

    Parameters
    ----------
    path : path-like
        The file.
    what : str
        What the file is for the message ("log", "model file", "calibration file").
    known_hdf5 : bool
        The file says it is HDF5 (a MATLAB v7.3 header): when HDF5 cannot open it, it is
        reported as damaged rather than as a file of another format.

    Returns
    -------
    h5py.File
        The file, open read-only.

    Raises
    ------
    UsageError
        The path does not exist, or is not a regular file.
    DataError
        Empty, not HDF5, truncated or corrupt, or locked by another process.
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
    probe_hdf5_file(path, what)
    damaged = f"{what} cannot be read as HDF5 (truncated or corrupt)"
    try:
        if not h5py.is_hdf5(path):
            if known_hdf5:
                raise DataError(damaged, str(path))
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
        raise DataError(damaged, str(path)) from exc


def _probe_seconds() -> float:
    text = os.environ.get("ROBCONF_READ_TIMEOUT", "")
    if not text:
        return PROBE_SECONDS
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not value > 0 or value == float("inf"):
        raise UsageError(f"ROBCONF_READ_TIMEOUT must be a positive number of seconds, got {text!r}",
                         "environment", "unset it for the default of 30 s")
    return value


def _walk_metadata(path: Path) -> None:
    """What the readers touch first, in the probe child: every object, its attributes, and
    one element of each dataset (its chunk index and filters)."""
    def visit(_name: Any, obj: Any) -> None:
        for key in list(obj.attrs):
            try:
                obj.attrs[key]
            except (OSError, TypeError, ValueError, KeyError):
                pass
        if isinstance(obj, h5py.Dataset) and obj.size and not (obj.external or obj.is_virtual):
            chunks = obj.chunks
            if not chunks or int(np.prod(chunks, dtype=np.int64)) * obj.dtype.itemsize <= MAX_CHUNK_BYTES:
                obj[(0,) * obj.ndim] if obj.ndim else obj[()]

    with h5py.File(path, "r", locking=False) as f:
        visit("/", f)
        f.visititems(visit)


def probe_hdf5_file(path: str | os.PathLike, what: str = "file") -> None:
    """Refuse a file on which HDF5 does not return: its metadata is walked in a child process first.

    A damaged HDF5 file can make HDF5 loop forever inside one call (a mutated log spins in
    reading a root attribute), and C code cannot be interrupted from Python. So before this
    process touches the file, a forked child opens it and reads what the readers read first
    (:func:`_walk_metadata`); the parent waits at most :data:`PROBE_SECONDS`
    (``ROBCONF_READ_TIMEOUT``) and kills the child when the time is up. Any other outcome of
    the child (an error, a refused file) is left to the reader, which reports it itself.

    Raises
    ------
    DataError
        The probe did not finish in time, or HDF5 crashed the child (a signal).
    UsageError
        ``ROBCONF_READ_TIMEOUT`` is not a positive number.
    """
    limit = _probe_seconds()
    from .._pool import die_with_parent

    parent = os.getpid()
    done_r, done_w = os.pipe()
    try:
        # h5py's global lock is held across the fork: no other thread is inside HDF5 then, so
        # the child's copy of the library is consistent (the child owns the lock and releases it).
        with h5py._objects.phil, warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)  # fork with threads (Python 3.12)
            pid = os.fork()
        if pid == 0:  # the child: walk, say done, never return into the caller's code
            code = 0
            try:
                os.close(done_r)
                faulthandler.disable()  # a crash here is reported by the parent, not dumped twice
                for signum in (signal.SIGSEGV, signal.SIGBUS, signal.SIGFPE, signal.SIGILL):
                    signal.signal(signum, signal.SIG_DFL)  # nor by a crash handler inherited from the CLI
                die_with_parent(parent)
                signal.signal(signal.SIGINT, signal.SIG_DFL)
                _walk_metadata(Path(path))
            except BaseException:  # noqa: BLE001 - the reader reports what went wrong itself
                code = 1
            finally:
                try:
                    os.write(done_w, b"x")
                finally:
                    os._exit(code)
        os.close(done_w)
        done_w = -1
        deadline = time.monotonic() + limit
        while True:
            try:
                ready, _, _ = select.select([done_r], [], [], max(0.0, deadline - time.monotonic()))
                break
            except InterruptedError:  # pragma: no cover - retried by Python already (PEP 475)
                continue
        if not ready:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            raise DataError(f"{what} did not open within {limit:g} s (HDF5 loops on it: damaged or hostile file)",
                            str(path), "set ROBCONF_READ_TIMEOUT=SECONDS to allow longer on a very slow disk")
        _, status = os.waitpid(pid, 0)
        if os.WIFSIGNALED(status):
            raise DataError(f"{what} crashes HDF5 (signal {os.WTERMSIG(status)} while reading its metadata)",
                            str(path), "damaged or hostile file")
    finally:
        os.close(done_r)
        if done_w >= 0:
            os.close(done_w)


def raised_in_h5py(exc: BaseException) -> bool:
    """Whether ``exc`` comes from inside h5py (a damaged file), not from robconf's own code.

    Parameters
    ----------
    exc : BaseException
        The error raised.

    Returns
    -------
    bool
        True when a frame of its traceback is in h5py, or it is an OSError or RuntimeError
        (how h5py reports what the HDF5 library refused).
    """
    tb = exc.__traceback__
    while tb is not None:
        if f"{os.sep}h5py{os.sep}" in tb.tb_frame.f_code.co_filename:
            return True
        tb = tb.tb_next
    return isinstance(exc, (OSError, RuntimeError))


_Method = TypeVar("_Method", bound=Callable[..., Any])


def corruption_as_data_error(method: _Method) -> _Method:
    """Turn a failure inside h5py (a damaged file) into one DataError naming the file.

    For the methods of an object with a ``display_name``; the place named is the method's
    first argument when it is a path, else the root.

    Parameters
    ----------
    method : callable
        The method to wrap.

    Returns
    -------
    callable
        The wrapped method.
    """

    @functools.wraps(method)
    def wrapper(self: Any, *args: Any, **kwargs: Any) -> Any:
        try:
            return method(self, *args, **kwargs)
        except RobconfError:
            raise
        except H5_ERRORS as exc:
            if not raised_in_h5py(exc):
                raise
            place = args[0] if args and isinstance(args[0], str) else "/"
            raise DataError("file cannot be read (truncated or corrupt HDF5)", f"{self.display_name}:{place}") from exc

    return wrapper  # type: ignore[return-value]
