"""The file-safety guards every HDF5 read goes through.

A file given to robconf may be truncated, corrupt or hostile. Before h5py follows or reads
anything, these checks refuse what could leave the file (external links, external storage,
virtual datasets) or exhaust the machine (enormous chunks, reads larger than memory), and
turn the many ways HDF5 reports a damaged file into one :class:`~robconf.exceptions.DataError`.
"""

from __future__ import annotations

import functools
import os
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
