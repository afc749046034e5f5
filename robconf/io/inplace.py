"""Adding result groups to a log file in place, copying nothing of it (``--in-place``, SPEC §1, §2).

:func:`write_result` with ``in_place`` rewrites the whole file (a copy of the input plus the new
groups, renamed over it): for a log of gigabytes of raw counts that copy is most of the time
of a step that writes a few per-frame features. :func:`update_in_place` instead writes the new
groups to a temporary file beside the log, so the log is untouched while the step computes (a
crash or an error leaves it as it was), then grafts them in with one short write: the new
groups are copied in under temporary names, the groups they replace unlinked, the new ones
renamed into place, the file flushed and fsync'd. Only a kill during that graft (a fraction
of a second for per-frame features) can leave the log damaged; HDF5 does not reuse the space
of a replaced group across sessions, so each in-place re-run grows the file by the group's size.

HDF5 opens a file for writing only when no other process has it open. When another process
keeps the log open (another in-place update computing, a viewer) past a short wait, the log is
rewritten instead, as :func:`write_result` does: a copy of it plus the new groups, renamed over
it when complete (last writer wins, as with two ``-o`` of the same file).
"""

from __future__ import annotations

import contextlib
import os
import tempfile
import time
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import TypeVar

import h5py

from ..exceptions import DataError, UsageError
from ._guards import open_hdf5_file
from .files import disk_full_reason, is_disk_full
from .reader import LogReader
from .writer import Provenance, ResultWriter, atomic_hdf5

__all__ = ["update_in_place"]

_NEW = ".robconf-new"
#: Seconds to wait for another process to close the log before rewriting it instead.
_LOCK_WAIT = 10.0  # s: another in-place writer grafting under heavy load can hold the lock this long
_T = TypeVar("_T")


def _locked(exc: BaseException) -> bool:
    text = str(exc).lower()
    return isinstance(exc, BlockingIOError) or "unable to lock" in text or "file locking" in text


def _retrying(open_file: Callable[[], _T], seconds: float) -> _T:
    """``open_file()``, retried while another process holds the file's HDF5 lock."""
    deadline = time.monotonic() + seconds
    while True:
        try:
            return open_file()
        except (OSError, UsageError, DataError) as exc:
            if not (_locked(exc) or _locked(exc.__cause__ or exc)) or time.monotonic() > deadline:
                raise
            time.sleep(0.05)


@contextlib.contextmanager
def update_in_place(reader: LogReader, replace: Iterable[str] = (), *,
                    provenance: Provenance | None = None) -> Iterator[ResultWriter]:
    """Write result groups into the log ``reader`` has open, without copying the log.

    Parameters
    ----------
    reader : LogReader
        The log, opened from a file (it is closed for the graft and opened again after it).
    replace : list of str
        Group paths the new groups replace (unlinked in the graft).
    provenance : Provenance
        Recorded on every group written, with the reads of ``reader``.

    Raises
    ------
    UsageError
        The log is not a file, or cannot be written (read-only, locked, disk full).
    """
    if reader.path is None:
        raise UsageError("a log in memory cannot be updated in place", reader.display_name, "save it to a file")
    path = reader.path
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".robconf-tmp", dir=path.parent)
    os.close(fd)
    side = Path(name)
    try:
        with h5py.File(side, "w") as h5:
            writer = ResultWriter(h5, provenance or Provenance(), [reader])
            yield writer
            writer.finish()  # provenance records the log as it was read, before the graft
            written = [p for p in writer._written if not any(p.startswith(w + "/") for w in writer._written)]
        reader.close()  # HDF5 opens a file once per process: read-only or read-write
        try:
            try:
                target = _retrying(lambda: h5py.File(path, "r+", locking="best-effort"), _LOCK_WAIT)
            except (OSError, BlockingIOError) as exc:
                if not _locked(exc):
                    raise UsageError("cannot update the log in place", str(path),
                                     "it is read-only; give -o OUT instead") from exc
                _rewrite(side, path, written, replace)
            else:
                _graft(side, target, written, replace)
        finally:
            reader._file = _retrying(lambda: open_hdf5_file(path, "log"), 60.0)
    except (OSError, RuntimeError) as exc:
        if is_disk_full(exc):
            raise UsageError("cannot write the output file", str(path), disk_full_reason(exc)) from exc
        raise
    finally:
        with contextlib.suppress(OSError):
            side.unlink()


def _rewrite(side: Path, dest: Path, written: list[str], replace: Iterable[str]) -> None:
    """The log rewritten: a copy of it without ``replace``, plus the groups ``written`` of ``side``."""
    from .reader import _copy_except

    skip = {"/" + r.strip("/") for r in replace} | set(written)
    with atomic_hdf5(dest, [dest], in_place=True) as h5:
        with _retrying(lambda: open_hdf5_file(dest, "log"), 60.0) as log, h5py.File(side, "r") as src:
            _copy_except(log, h5, skip)
            for key in written:
                parent, leaf = key.rsplit("/", 1)
                src.copy(src[key], h5.require_group(parent or "/"), name=leaf)


def _graft(side: Path, h5: h5py.File, written: list[str], replace: Iterable[str]) -> None:
    """Copy the groups ``written`` of ``side`` into the open log ``h5``, replacing ``replace`` there."""
    dest = Path(h5.filename)
    with h5, h5py.File(side, "r") as src:
        try:
            for key in written:  # 1. the new groups beside the old ones: nothing lost if this fails
                parent, leaf = key.rsplit("/", 1)
                target = h5.require_group(parent or "/")
                if leaf + _NEW in target:
                    del target[leaf + _NEW]
                src.copy(src[key], target, name=leaf + _NEW)
        except BaseException:
            for key in written:
                with contextlib.suppress(KeyError, OSError, RuntimeError):
                    del h5[key + _NEW]
            raise
        for key in {"/" + r.strip("/") for r in replace} | set(written):  # 2. out with the old
            if key.strip("/") in h5:
                del h5[key]
        for key in written:  # 3. in with the new
            h5.move(key + _NEW, key)
        h5.flush()
    with open(dest, "rb+") as fh:
        os.fsync(fh.fileno())
