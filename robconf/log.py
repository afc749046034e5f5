"""The :class:`Log`: one robconf recording, lazy over its file or held in memory (docs/method.md §1, §10).

Modelled on MNE-Python's ``Raw``: a log read from disk keeps its file open and reads a signal
only when asked (every read is validated and hashed for provenance, through
:class:`robconf.io.LogReader`); :meth:`Log.from_streams` builds one in memory with the same
interface, so every pipeline step accepts either. Results of steps are attached with
:meth:`Log.with_results` and written with :meth:`Log.save` (atomic, with provenance).

>>> import numpy as np, robconf
>>> log = robconf.Log.from_streams({"robot": {"time": np.arange(3) / 10, "F_H": [1.0, 2.0, 4.0]}},
...                                units={"robot/F_H": "N"})
>>> log.signal("robot/F_H")
Signal('robot/F_H', 3 samples, unit 'N')
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ._logging import verbose
from .exceptions import DataError, UsageError
from .logdata import LogData, Stream

if TYPE_CHECKING:  # pragma: no cover
    import pandas

    from .base import Result
    from .io import GroupData, LogReader

__all__ = ["Signal", "Log", "read_log"]


@dataclass(frozen=True)
class Signal:
    """One signal of a log: its sample times, values and unit.

    Parameters
    ----------
    address : str
        ``stream/signal`` (or ``stream/signal[i]``, or an absolute dataset path).
    time : ndarray (T,)
        Seconds, strictly increasing.
    values : ndarray (T, ...)
        One row per sample.
    unit : str or None
        The ``unit`` attribute (None: SI / dimensionless).
    """

    address: str
    time: np.ndarray
    values: np.ndarray
    unit: str | None = None

    def __len__(self) -> int:
        return len(self.time)

    def __repr__(self) -> str:
        shape = "" if self.values.ndim == 1 else f" of shape {self.values.shape[1:]}"
        unit = f", unit {self.unit!r}" if self.unit else ""
        return f"Signal({self.address!r}, {len(self.time)} samples{shape}{unit})"


class Log:
    """A robconf log: streams of signals, metadata, and the result groups of steps.

    Do not call the constructor: use :func:`read_log` (a file, read lazily) or
    :meth:`from_streams` / :meth:`from_data` (in memory).

    Parameters
    ----------
    reader : LogReader
        The validated log underneath.
    pending : sequence of Result
        Step results attached with :meth:`with_results`, not yet written.
    """

    def __init__(self, reader: LogReader, pending: Sequence[Result] = ()):
        self._base = reader
        self._pending: tuple[Result, ...] = tuple(pending)
        self._merged: LogReader | None = None

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_data(cls, data: LogData, *, name: str = "<memory>") -> Log:
        """A log in memory from :class:`~robconf.logdata.LogData` (what simulate and import build).

        Parameters
        ----------
        data : LogData
            The streams, metadata and truth.
        name : str
            The name shown in messages and provenance.

        Returns
        -------
        Log
            A log backed by an HDF5 file in memory.

        Raises
        ------
        UsageError
            An empty stream or signal name, or one with ``/`` or a NUL; a ``/meta`` key empty or
            with a NUL.
        DataError
            A signal that is not numeric (text, objects) or is a single value, time that is not
            numeric or not 1-D, a ``/meta`` text value with a NUL (HDF5 cannot store it).
        """
        from .io import memory_log

        _check_data(data, name)
        return cls(memory_log(data, name=name))

    @classmethod
    def from_streams(
        cls,
        streams: Mapping[str, Stream | Mapping[str, Any]],
        *,
        meta: Mapping[str, Any] | None = None,
        units: Mapping[str, str] | None = None,
        truth: Mapping[str, Any] | None = None,
        name: str = "<memory>",
    ) -> Log:
        """A log in memory from arrays.

        Parameters
        ----------
        streams : mapping
            Stream name to a :class:`~robconf.logdata.Stream`, or to a mapping holding
            ``"time"`` and the signals (array-likes with one row per sample).
        meta : mapping, optional
            ``/meta`` attributes (``subject``, ``scenario``, ``task_spec`` ...).
        units : mapping, optional
            ``"stream/signal"`` to unit.
        truth : mapping, optional
            Ground truth written under ``/truth``.

        name : str
            The name shown in messages and provenance.

        Returns
        -------
        Log
            A log backed by an HDF5 file in memory.
        """
        built: dict[str, Stream] = {}
        for sname, content in streams.items():
            if isinstance(content, Stream):
                built[sname] = content
                continue
            if not isinstance(content, Mapping) or "time" not in content:
                raise UsageError(f"stream {sname!r} must be a Stream or a mapping with a 'time' array",
                                 f"streams[{sname!r}]")
            signals = {k: np.asarray(v) for k, v in content.items() if k != "time"}
            try:
                time = np.asarray(content["time"], dtype=np.float64)
            except (TypeError, ValueError) as exc:
                raise DataError(f"time is not numeric seconds ({exc})", f"{name}:/streams/{sname}/time") from None
            built[sname] = Stream(time, signals)
        for address, unit in (units or {}).items():
            sname, _, sig = address.partition("/")
            if sname not in built or sig not in built[sname].signals:
                raise UsageError(f"unit given for unknown signal {address!r}", "units")
            built[sname].units[sig] = unit
        _check_data(LogData(built, dict(meta or {})), name)
        for sname, stream in built.items():
            for sig, values in stream.signals.items():
                if len(values) != len(stream.time):
                    raise DataError(f"signal has {len(values)} samples but its time has {len(stream.time)}",
                                    f"{name}:/streams/{sname}/{sig}")
        return cls.from_data(LogData(built, dict(meta or {}), dict(truth or {})), name=name)

    # ------------------------------------------------------------------ the reader underneath
    @property
    def reader(self) -> LogReader:
        """The validated, hashing reader the steps read through (results attached included)."""
        if not self._pending:
            return self._base
        if self._merged is None:
            from .io import MemoryOutput

            out = MemoryOutput(self._base, replace=self._replaced(), name=self._base.display_name)
            for result in self._pending:
                with out.writer.provenance(result.provenance()):
                    result.write(out.writer)
            self._merged = out.reader()
        return self._merged

    def _replaced(self) -> list[str]:
        return sorted({g for r in self._pending for g in r.replaces})

    # ------------------------------------------------------------------ what is in it
    @property
    def name(self) -> str:
        """The file name as given (``"-"`` for stdin), or ``"<memory>"``."""
        return self._base.display_name

    @property
    def path(self) -> Path | None:
        """The file read, or None for a log in memory."""
        return self._base.path

    @property
    def meta(self) -> dict[str, Any]:
        """The ``/meta`` attributes."""
        return self.reader.meta

    @property
    def streams(self) -> dict[str, list[str]]:
        """Stream name to the names of its signals (``time`` excluded)."""
        r = self.reader
        return {s: r.list_signals(s) for s in r.streams}

    @property
    def results(self) -> list[str]:
        """The result groups present (``confidence``, ``roles``, ...): top-level groups other than
        ``meta``, ``streams`` and ``truth``."""
        r = self.reader
        return sorted({p.strip("/").split("/")[0] for p, kind, _ in r.walk() if kind == "group"}
                      - {"meta", "streams", "truth"})

    def has(self, path: str) -> bool:
        """Whether a group or dataset exists at ``path``.

        Parameters
        ----------
        path : str
            An absolute path in the file, e.g. ``"/confidence/C"``.

        Returns
        -------
        bool
            True when a group or dataset is there.
        """
        return self.reader.has(path)

    def signal(self, address: str) -> Signal:
        """Read one signal: ``stream/signal``, ``stream/signal[i]`` or ``/group/dataset``.

        Parameters
        ----------
        address : str
            The signal's address (docs/method.md §1).

        Returns
        -------
        Signal
            Its times, values and unit.
        """
        r = self.reader
        info = r.signal_info(address)
        time, values = r.read_signal(address)
        return Signal(address, time, values, info.unit)

    def iter_signal(self, address: str, chunk: int | None = None) -> Iterator[tuple[np.ndarray, np.ndarray]]:
        """Stream a signal in chunks of samples: yields ``(time, values)`` (memory flat in length).

        Parameters
        ----------
        address : str
            The signal's address (docs/method.md §1).
        chunk : int, optional
            Samples per chunk; None: the reader's default.

        Returns
        -------
        iterator of (ndarray, ndarray)
            Each chunk's sample times and values.
        """
        return self.reader.iter_signal(address, chunk)

    def group(self, path: str) -> GroupData:
        """The datasets directly in a group and its attributes.

        Parameters
        ----------
        path : str
            The group's path, e.g. ``"/confidence"``.

        Returns
        -------
        GroupData
            Its datasets (name to array) and attributes.
        """
        return self.reader.read_group(path)

    def table(self, path: str, rows: int | None = None) -> dict[str, np.ndarray]:
        """A table's columns, in order.

        Parameters
        ----------
        path : str
            The table group's path, e.g. ``"/roles/changes"``.
        rows : int, optional
            Only the first ``rows`` rows (a bounded read of a table of any length).

        Returns
        -------
        dict of str to ndarray
            Column name to values, in the order of the group's ``columns`` attribute.
        """
        return self.reader.read_table(path, rows)

    def to_frame(self, stream: str) -> pandas.DataFrame:
        """One stream as a pandas DataFrame indexed by time; vector signals become ``name[i]`` columns.

        Parameters
        ----------
        stream : str
            The stream's name.

        Returns
        -------
        pandas.DataFrame
            One column per signal element, indexed by ``time``.
        """
        import pandas as pd

        r = self.reader
        if stream not in r.streams:
            raise DataError(f"no stream {stream!r}", f"{self.name}:/streams", "streams: " + ", ".join(r.streams))
        time = r.stream_time(stream)
        columns: dict[str, np.ndarray] = {}
        for sig in r.list_signals(stream):
            _, values = r.read_signal(f"{stream}/{sig}")
            flat = values.reshape(len(values), -1)
            if values.ndim == 1:
                columns[sig] = values
            else:
                for j in range(flat.shape[1]):
                    index = np.unravel_index(j, values.shape[1:])
                    columns[f"{sig}[{','.join(str(i) for i in index)}]"] = flat[:, j]
        return pd.DataFrame(columns, index=pd.Index(time, name="time"))

    def describe(self) -> dict[str, Any]:
        """What ``robconf inspect`` shows: metadata, streams (rate, duration, signals) and groups.

        Returns
        -------
        dict
            The description, JSON-safe (what ``inspect --json`` prints).
        """
        from .describe import describe_log

        return describe_log(self.reader)

    def __repr__(self) -> str:
        r = self.reader
        pending = f", {len(self._pending)} unsaved result(s)" if self._pending else ""
        return f"<Log {self.name!r}: streams {', '.join(r.streams) or '-'}{pending}>"

    # ------------------------------------------------------------------ results and saving
    def with_results(self, *results: Result) -> Log:
        """A new log: this one plus the results' groups (each replacing a group of its path).

        Parameters
        ----------
        *results : Result
            Results of steps, written when the log is saved.

        Returns
        -------
        Log
            A new log; this one is unchanged.
        """
        return Log(self._base, self._pending + tuple(results))

    @verbose
    def save(self, path: str | os.PathLike, *, in_place: bool = False, overwrite: bool = True,
             figures: Mapping[str | os.PathLike, Result] | None = None, verbose: Any = None) -> Path:
        """Write the log and its attached results, atomically, with provenance on each result group.

        Parameters
        ----------
        path : path-like or ``"-"``
            Destination (``"-"``: stdout).
        in_place : bool
            Allow ``path`` to be the file this log was read from (it is still replaced
            atomically: a kill leaves the old file or the new one).
        overwrite : bool
            Allow replacing an existing file other than the input.
        figures : mapping of path to Result, optional
            Figures drawn by ``result.save_figures(path)`` inside the atomic write, so a failing
            figure leaves no output either.

        verbose : bool, str, int or None, optional
            Log level for this call (see :func:`robconf.set_log_level`); None keeps the current one.

        Returns
        -------
        Path
            ``path``.
        """
        from .io import write_result

        if not overwrite and str(path) != "-" and Path(path).exists():
            raise UsageError("output exists", str(path), "give overwrite=True or another name")
        target = write_result(self._base, path, in_place=in_place, replace=self._replaced())
        with target as out:
            for result in self._pending:
                with out.provenance(result.provenance()):
                    result.write(out)
            for fig_path, result in (figures or {}).items():
                result.save_figures(fig_path)
        return Path(path)

    def close(self) -> None:
        """Close the file underneath (a log in memory is freed)."""
        for r in (self._merged, self._base):
            if r is not None:
                r.close()

    def __enter__(self) -> Log:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


@verbose
def read_log(path: str | os.PathLike, *, verbose: Any = None) -> Log:
    """Open and validate a robconf log (lazy: signals are read when asked for).

    ``"-"`` reads the log from stdin.

    Parameters
    ----------
    path : path-like or ``"-"``
        The log file.
    verbose : bool, str, int or None, optional
        Log level for this call (see :func:`robconf.set_log_level`); None keeps the current one.

    Returns
    -------
    Log
        The log, open until :meth:`Log.close` (or the end of a ``with`` block).

    Raises
    ------
    UsageError
        The path does not exist or is a folder.
    DataError
        Not a valid robconf log (docs/method.md §1).
    """
    from .io import open_log

    return Log(open_log(path))


def as_log(log: Log | str | os.PathLike) -> Log:
    """A :class:`Log` from a Log or a path (read), for functions that accept either.

    Parameters
    ----------
    log : Log or path-like
        A log, or the path of one to read.

    Returns
    -------
    Log
        ``log`` itself, or the log read from the path.
    """
    if isinstance(log, Log):
        return log
    if isinstance(log, (str, os.PathLike)):
        return read_log(log)
    raise UsageError(f"expected a robconf Log or a path, got {type(log).__name__}", "log")


def _check_name(name: Any, what: str, where: str) -> None:
    if not isinstance(name, str) or not name or "/" in name or "\0" in name or name in (".", ".."):
        raise UsageError(f"{what} name {name!r} is not usable", where,
                         "give a non-empty name without '/' or NUL")


def _check_data(data: LogData, name: str) -> None:
    """What HDF5 would refuse with a raw TypeError/ValueError, refused first, naming the place."""
    for key, value in data.meta.items():
        if not isinstance(key, str) or not key or "\0" in key:
            raise UsageError(f"meta key {key!r} is not usable", f"{name}:/meta", "give a non-empty key without NUL")
        texts = [value] if isinstance(value, str) else [v for v in value if isinstance(v, str)] \
            if isinstance(value, (list, tuple)) else []
        if any("\0" in t for t in texts):
            raise DataError(f"meta value of {key!r} contains a NUL character", f"{name}:/meta",
                            "HDF5 text cannot hold NUL; remove it")
    for sname, stream in data.streams.items():
        _check_name(sname, "stream", f"{name}:/streams")
        time = np.asarray(stream.time)
        if time.dtype.kind not in "iuf" or time.ndim != 1:
            raise DataError(f"time must be 1-D numeric seconds, got dtype {time.dtype} and shape {time.shape}",
                            f"{name}:/streams/{sname}/time")
        for sig, values in stream.signals.items():
            where = f"{name}:/streams/{sname}/{sig}"
            _check_name(sig, "signal", f"{name}:/streams/{sname}")
            if sig == "time":
                raise UsageError("a signal cannot be named 'time'", where, "time is the stream's own")
            arr = np.asarray(values)
            if arr.dtype.kind not in "iufb":
                raise DataError(f"signal must be numeric, got dtype {arr.dtype}", where,
                                "text and objects are not signals; keep labels in meta")
            if arr.ndim == 0:
                raise DataError("signal is a single value, not one per sample", where,
                                "give an array with one row per sample of the stream's time")
