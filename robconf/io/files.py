"""Output files of every kind, written the one safe way (docs/method.md §8, ``docs/safety.md``).

Every file robconf writes (logs, model and calibration files, CSV/JSON exports, fitted
specs, figures, batch summaries) is first written to a hidden temporary file
``.NAME.PID-XXXX.robconf-tmp`` beside the destination and renamed over it only when complete
and flushed to disk (:func:`atomic_path`). The new file gets the mode a file created under
the caller's umask would get, or the mode of the file it replaces. A process killed while
writing leaves its temporary file behind; the next write to the same folder and name
removes those of processes that no longer run (:func:`remove_stale_temps`). Writes to
stdout are checked (:func:`copy_to_stdout`, :func:`checked_stdout`): a short or failed
write is an error, never a silently truncated output.
"""

from __future__ import annotations

import codecs
import contextlib
import errno
import io
import os
import stat
import sys
import tempfile
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import BinaryIO, TextIO

from .. import _inputs
from ..exceptions import UsageError

__all__ = [
    "TEMP_SUFFIX",
    "TEXT_ERRORS",
    "atomic_path",
    "atomic_text",
    "checked_stdout",
    "copy_to_stdout",
    "disk_full_reason",
    "escape_text",
    "is_disk_full",
    "new_file_mode",
    "new_temp_file",
    "refuse_input_destination",
    "remove_stale_temps",
    "same_file",
    "spool_path",
    "write_stdout",
]

TEMP_SUFFIX = ".robconf-tmp"

#: The error handler of every text robconf writes (files and stdout): a file name that is not
#: UTF-8 (legal on Linux) reaches Python as surrogate escapes (os.fsdecode); each undecodable
#: byte is written as ``\xNN``, any other unencodable character as ``\uNNNN``. The text stays
#: valid UTF-8 and says which bytes the name had.
TEXT_ERRORS = "robconf-escape"


def _escape_undecodable(exc: UnicodeError) -> tuple[str, int]:
    if not isinstance(exc, UnicodeEncodeError):
        raise exc
    bad = exc.object[exc.start:exc.end]
    out = "".join(f"\\x{ord(c) - 0xDC00:02x}" if 0xDC80 <= ord(c) <= 0xDCFF else f"\\u{ord(c):04x}" for c in bad)
    return out, exc.end


codecs.register_error(TEXT_ERRORS, _escape_undecodable)


def escape_text(text: str) -> str:
    """``text`` with what UTF-8 cannot encode escaped as :data:`TEXT_ERRORS` does (for a
    writer that encodes itself, e.g. HDF5 string attributes)."""
    return text.encode("utf-8", TEXT_ERRORS).decode("utf-8")

_DISK_FULL = ("no space left", "file too large", "disk quota", "errno = 28", "errno = 27", "errno = 122")


def is_disk_full(exc: BaseException) -> bool:
    """Whether ``exc`` says the disk is full, a quota or the file-size limit is reached.

    Parameters
    ----------
    exc : BaseException
        The error raised.

    Returns
    -------
    bool
        True for ENOSPC, EDQUOT and EFBIG, also when only the message says so (HDF5's errors).
    """
    return getattr(exc, "errno", None) in (errno.ENOSPC, errno.EFBIG, errno.EDQUOT) or any(
        k in str(exc).lower() for k in _DISK_FULL
    )


def disk_full_reason(exc: BaseException) -> str:
    """The hint for a :func:`is_disk_full` error.

    Parameters
    ----------
    exc : BaseException
        The error raised.

    Returns
    -------
    str
        What to do about it.
    """
    text = str(exc).lower()
    if getattr(exc, "errno", None) == errno.EDQUOT or "quota" in text or "errno = 122" in text:
        return "disk quota exceeded"
    if getattr(exc, "errno", None) == errno.EFBIG or "too large" in text or "errno = 27" in text:
        return "file size limit reached"
    return "no space left on the device"


def same_file(a: Path, b: Path) -> bool:
    """Whether two paths name one existing file (also through symlinks and hard links).

    Parameters
    ----------
    a, b : Path
        The paths.

    Returns
    -------
    bool
        True when both exist and are the same file.
    """
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def refuse_input_destination(dest: str | os.PathLike, allowed: Sequence[str | os.PathLike] = ()) -> None:
    """Refuse a destination that is a file the running command read (spec, model, log...).

    ``allowed`` are inputs the caller may replace (the log itself, with ``--in-place``).

    Parameters
    ----------
    dest : path-like
        The destination.
    allowed : sequence of path-like
        Inputs that may be replaced.
    """
    for src in _inputs.paths():
        if not any(same_file(Path(src), Path(p)) for p in allowed) and same_file(Path(src), Path(dest)):
            raise UsageError("output is one of the command's input files", str(dest), "give the output a new file name")


def new_file_mode(replaced: Path | None = None) -> int:
    """The permission bits of a new output: the replaced file's, else ``0o666`` less the umask.

    Parameters
    ----------
    replaced : Path, optional
        The file being replaced.

    Returns
    -------
    int
        Permission bits.
    """
    if replaced is not None:
        with contextlib.suppress(OSError):
            return stat.S_IMODE(replaced.stat().st_mode)
    mask = os.umask(0o022)
    os.umask(mask)
    return 0o666 & ~mask


#: bytes of a temporary name beside the destination's own: ``.`` ``.PID-XXXXXXXX`` (up to a
#: 10-digit pid and mkstemp's 8 characters) and :data:`TEMP_SUFFIX`
_TEMP_OVERHEAD = 1 + 1 + 10 + 1 + 8 + len(TEMP_SUFFIX)
#: the longest file name most file systems allow (NAME_MAX)
_NAME_MAX = 255


def _temp_prefix(name: str) -> str:
    """``.NAME.``; a name too long to carry the temporary parts is cut and given a hash of it.

    Any name the file system accepts as a destination then has a temporary name it accepts
    too (a 240-byte name plus the ~33 bytes of the temporary parts would exceed NAME_MAX).
    """
    raw = os.fsencode(name)
    room = _NAME_MAX - _TEMP_OVERHEAD
    if len(raw) > room:
        import hashlib

        digest = hashlib.sha256(raw).hexdigest()[:12]
        name = os.fsdecode(raw[: room - len(digest) - 1]) + "~" + digest
    return f".{name}."


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, ValueError):
        return True  # another user's process (or a number no process can have): leave it
    return True


def remove_stale_temps(dest: Path) -> list[Path]:
    """Remove the temporary files beside ``dest`` left by writers that were killed.

    A temporary file is named ``.NAME.PID-XXXX.robconf-tmp`` after its destination and the
    process writing it; one whose process no longer runs can never be completed. Files of a
    running process, or named another way, are left alone.

    Returns
    -------
    list of Path
        The files removed.

    Parameters
    ----------
    dest : Path
        The destination whose stale temporary files are removed.
    """
    parent = dest.parent if str(dest.parent) else Path(".")
    prefix = _temp_prefix(dest.name)
    removed: list[Path] = []
    try:
        candidates = [p for p in parent.iterdir() if p.name.startswith(prefix) and p.name.endswith(TEMP_SUFFIX)]
    except OSError:
        return removed
    for path in candidates:
        pid_text = path.name[len(prefix):].partition("-")[0]
        if not pid_text.isdigit() or int(pid_text) == os.getpid() or _pid_alive(int(pid_text)):
            continue
        with contextlib.suppress(OSError):
            path.unlink()
            removed.append(path)
    return removed


def _sync_folder(folder: Path) -> None:
    with contextlib.suppress(OSError):
        dir_fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(dir_fd)
        finally:
            os.close(dir_fd)


def new_temp_file(folder: Path, name: str) -> Path:
    """A new empty temporary file ``.NAME.PID-XXXX.robconf-tmp`` in ``folder`` (stale ones removed).

    Parameters
    ----------
    folder : Path
        Where (the destination's folder).
    name : str
        The destination's file name.

    Returns
    -------
    Path
        The new file.
    """
    remove_stale_temps(folder / name)
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f"{_temp_prefix(name)}{os.getpid()}-", suffix=TEMP_SUFFIX, dir=folder)
    except OSError as exc:
        raise UsageError("cannot create the output file", str(folder), exc.strerror or str(exc)) from exc
    os.close(fd)
    return Path(tmp_name)


@contextlib.contextmanager
def spool_path(name: str) -> Iterator[Path]:
    """A temporary file in the temporary folder (``TMPDIR``), removed when the block ends.

    Parameters
    ----------
    name : str
        Part of the file's name (for a reader of ``ls``).

    Yields
    ------
    Path
        The temporary file (it exists, empty).
    """
    tmp = new_temp_file(Path(tempfile.gettempdir()), name)
    try:
        yield tmp
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink()


@contextlib.contextmanager
def atomic_path(dest: str | os.PathLike, *, allowed_inputs: Sequence[str | os.PathLike] = ()) -> Iterator[Path]:
    """A temporary path beside ``dest`` that is renamed over it when the block completes.

    Write the new file at the path yielded (it exists, empty). On success it is flushed,
    given :func:`new_file_mode` (the mode of the file it replaces, or the umask's) and
    renamed over ``dest``; on any error it is removed and ``dest`` is untouched. Stale
    temporary files of killed writers of ``dest`` are removed first. ``dest`` must not be a
    file the command read, except ``allowed_inputs``.

    Parameters
    ----------
    dest : path-like
        The destination.
    allowed_inputs : sequence of path-like
        Inputs that may be replaced (``--in-place``).

    Yields
    ------
    Path
        The temporary file to write.

    Raises
    ------
    UsageError
        ``dest`` is an input, the temporary file cannot be created, or the disk is full
        (exit 2; nothing is left behind).
    """
    final = Path(dest)
    refuse_input_destination(final, allowed_inputs)
    parent = final.parent if str(final.parent) else Path(".")
    tmp = new_temp_file(parent, final.name)
    try:
        yield tmp
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.chmod(tmp, new_file_mode(final if final.exists() else None))
        os.replace(tmp, final)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        if isinstance(exc, OSError) and is_disk_full(exc):
            raise UsageError("cannot write the output file", str(final), disk_full_reason(exc)) from exc
        if isinstance(exc, OSError) and exc.errno is not None:  # the system refused (EIO, EROFS...)
            raise UsageError("cannot write the output file", str(final), exc.strerror or str(exc)) from exc
        raise
    _sync_folder(parent)


def write_stdout(data: bytes) -> None:
    """Write all of ``data`` to stdout's binary layer, or raise: a short write is an error.

    Unbuffered (``python -u``) or non-blocking, stdout may take fewer bytes than given; the
    rest is written again, and a write that takes nothing is an error.

    Parameters
    ----------
    data : bytes
        What to write.

    Raises
    ------
    UsageError
        The write failed (disk full, file-size limit) or took nothing (exit 2).
    """
    out = getattr(sys.stdout, "buffer", None)
    view = memoryview(data)
    while view:
        try:
            n = out.write(view) if out is not None else None
        except BrokenPipeError:
            raise
        except OSError as exc:
            reason = disk_full_reason(exc) if is_disk_full(exc) else (exc.strerror or str(exc))
            raise UsageError("cannot write the output to stdout", "-", reason) from exc
        if not n:
            raise UsageError("cannot write the output to stdout", "-", "stdout took no more bytes (short write)")
        view = view[n:]
    try:
        out.flush()  # type: ignore[union-attr]
    except BrokenPipeError:
        raise
    except OSError as exc:
        reason = disk_full_reason(exc) if is_disk_full(exc) else (exc.strerror or str(exc))
        raise UsageError("cannot write the output to stdout", "-", reason) from exc


class _CheckedStdout(io.TextIOBase):
    """Text for stdout, encoded and written in blocks by :func:`write_stdout`."""

    def __init__(self) -> None:
        super().__init__()
        self._pending: list[bytes] = []
        self._size = 0

    def writable(self) -> bool:
        return True

    def write(self, text: str) -> int:
        data = text.encode("utf-8", TEXT_ERRORS)
        self._pending.append(data)
        self._size += len(data)
        if self._size >= 1 << 20:
            self.flush()
        return len(text)

    def flush(self) -> None:
        data, self._pending, self._size = b"".join(self._pending), [], 0
        if data:
            write_stdout(data)


@contextlib.contextmanager
def checked_stdout() -> Iterator[TextIO]:
    """A text stream to stdout whose every write is checked (see :func:`write_stdout`)."""
    with contextlib.suppress(OSError, ValueError):
        sys.stdout.flush()  # what was printed before goes first
    out = _CheckedStdout()
    yield out  # type: ignore[misc]
    out.flush()


def copy_to_stdout(fh: BinaryIO) -> None:
    """Copy a binary file to stdout, checking every write (exit 2 on a short write).

    Parameters
    ----------
    fh : binary file
        Read from its current position to the end.
    """
    with contextlib.suppress(OSError, ValueError):
        sys.stdout.flush()
    while chunk := fh.read(1 << 20):
        write_stdout(chunk)


@contextlib.contextmanager
def atomic_text(dest: str | os.PathLike) -> Iterator[TextIO]:
    """A UTF-8 text file that appears at ``dest`` only when complete (``"-"``: checked stdout).

    Parameters
    ----------
    dest : path-like or ``"-"``
        The destination.

    Yields
    ------
    TextIO
        The file to write.
    """
    if str(dest) == "-":
        with checked_stdout() as out:
            yield out
        return
    with atomic_path(dest) as tmp, open(tmp, "w", encoding="utf-8", errors=TEXT_ERRORS, newline="") as fh:
        yield fh
