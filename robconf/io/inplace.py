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
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path

import h5py

from ..exceptions import UsageError
from ._guards import open_hdf5_file
from .reader import LogReader
from .writer import Provenance, ResultWriter, _disk_full_reason, _is_disk_full

__all__ = ["update_in_place"]

_NEW = ".robconf-new"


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
            _graft(side, path, written, replace)
        finally:
            reader._file = open_hdf5_file(path, "log")
    except (OSError, RuntimeError) as exc:
        if _is_disk_full(exc):
            raise UsageError("cannot write the output file", str(path), _disk_full_reason(exc)) from exc
        raise
    finally:
        with contextlib.suppress(OSError):
            side.unlink()


def _graft(side: Path, dest: Path, written: list[str], replace: Iterable[str]) -> None:
    """Copy the groups ``written`` of ``side`` into ``dest``, replacing ``replace`` there."""
    try:
        h5 = h5py.File(dest, "r+", locking="best-effort")
    except (OSError, BlockingIOError) as exc:
        raise UsageError("cannot update the log in place", str(dest),
                         "it is read-only or open in another program; give -o OUT instead") from exc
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
