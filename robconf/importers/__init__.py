"""Readers that turn what labs record (CSV, MATLAB, ROS bags) into robconf logs (docs/method.md §9).

Every reader turns one source file into one or more :class:`SourceStream` objects: the
stream's name, the signals it will hold and a ``blocks()`` generator yielding
``(time, {signal: values})`` pieces along time. :func:`import_sources` plans every source
first (headers parsed, MATLAB files and bags read, every option checked against what was
found) and only then writes the log, block by block through the io appender, so a huge CSV
is imported with bounded memory and nothing is written when anything is wrong.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import os
import re
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from .._logging import logger
from ..exceptions import DataError, ParameterError, UsageError
from ..io import Provenance, check_output_path, write_result
from .errors import OptionError, SourceError

__all__ = [
    "FORMATS",
    "SourceStream",
    "ImportOptions",
    "SourceRecord",
    "detect_format",
    "plan_import",
    "plan_source",
    "write_import",
    "import_sources",
    "stream_name_from",
    "signal_name_from",
]

#: format name -> what it reads
FORMATS = {
    "csv": "CSV / TSV text with a header row",
    "mat": "MATLAB .mat, v4 to v7 (SciPy) and v7.3 (HDF5)",
    "bag": "ROS 1 .bag file, ROS 2 bag folder or its .db3 / .mcap file (rosbags)",
    "xdf": "Lab Streaming Layer recording, .xdf (pyxdf)",
    "npz": "NumPy .npz archive of arrays",
    "npy": "NumPy .npy array, one recording (samples along the first axis)",
}

_EXTENSIONS = {".csv": "csv", ".tsv": "csv", ".txt": "csv", ".mat": "mat", ".bag": "bag", ".db3": "bag", ".mcap": "bag",
               ".xdf": "xdf", ".xdfz": "xdf", ".npz": "npz", ".npy": "npy"}

#: seconds per unit, for ``--unit time=ms`` and CSV time columns recorded in other units
TIME_UNITS = {"s": 1.0, "sec": 1.0, "ms": 1e-3, "us": 1e-6, "µs": 1e-6, "ns": 1e-9, "min": 60.0}

_BAD_NAME = re.compile(r"[/\[\]\s]+")
#: characters no option value may hold (NUL cannot be stored; others break one-line messages)
_CONTROL = re.compile(r"[\x00-\x1f\x7f]")


def stream_name_from(text: str) -> str:
    """A stream name from a file stem or ROS topic (``/ft/wrench`` -> ``ft_wrench``)."""
    name = _BAD_NAME.sub("_", str(text)).strip("_.")
    return name or "stream"


def signal_name_from(text: str) -> str:
    """A signal name that is a valid HDF5 name and robconf address part."""
    name = _BAD_NAME.sub("_", str(text).strip()).strip("_")
    return name or "signal"


# --------------------------------------------------------------------------- data classes
@dataclass
class SourceRecord:
    """What provenance records about one imported file: size, mtime, SHA-256 of its bytes."""

    file: str
    size: int = 0
    mtime: str = ""
    sha256: str = ""
    format: str = ""

    @classmethod
    def of(cls, path: str | os.PathLike, fmt: str, digest: str | None = None) -> SourceRecord:
        p = Path(path)
        st = p.stat()
        mtime = _dt.datetime.fromtimestamp(st.st_mtime, _dt.UTC).isoformat(timespec="seconds")
        return cls(str(path), st.st_size if p.is_file() else _tree_size(p), mtime, digest or "", fmt)

    def as_dict(self) -> dict[str, Any]:
        return {"file": self.file, "size": self.size, "mtime": self.mtime, "sha256": self.sha256, "format": self.format}


def _tree_size(path: Path) -> int:
    return sum(f.stat().st_size for f in path.rglob("*") if f.is_file())


def file_sha256(path: str | os.PathLike) -> str:
    """SHA-256 of a file's bytes (or of every file in a folder, in name order)."""
    digest = hashlib.sha256()
    p = Path(path)
    files = [p] if p.is_file() else sorted(f for f in p.rglob("*") if f.is_file())
    for f in files:
        with open(f, "rb") as fh:
            for chunk in iter(lambda: fh.read(1 << 20), b""):
                digest.update(chunk)
    return digest.hexdigest()


@dataclass
class SourceStream:
    """One stream of the log to be written, planned from a source file.

    Parameters
    ----------
    name : str
        Stream name in the log.
    source : str
        The file it comes from (for messages).
    signals : list of str
        Signal names, known before the data is read.
    blocks : callable
        ``blocks()`` yields ``(time, {signal: values})`` pieces in time order; time in
        seconds (before any ``--unit time=...`` conversion).
    units, attrs : dict
        Signal units found in the source, and stream group attributes.
    skipped : list of (str, str)
        What the reader left out and why.
    notes : list of str
        Choices the reader made that the user should know (time source, orientation).
    record : SourceRecord
        Provenance of the file; ``sha256`` may be filled while the blocks are read.
    """

    name: str
    source: str
    signals: list[str]
    blocks: Callable[[], Iterator[tuple[np.ndarray, dict[str, np.ndarray]]]]
    units: dict[str, str] = field(default_factory=dict)
    attrs: dict[str, Any] = field(default_factory=dict)
    skipped: list[tuple[str, str]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    record: SourceRecord | None = None
    #: work units of this stream for the progress bar (bytes for CSV), and how many are done
    work: int = 1
    done: Callable[[], int] | None = None
    #: samples the stream holds (or an estimate), when known before reading: sizes the chunks
    samples: int | None = None
    #: a table (``/NAME``, e.g. XDF markers as ``/events``): one block of columns, ``time`` first
    table: bool = False
    #: signal -> shape of one sample, for the signals whose shape the reader knows when planning
    shapes: dict[str, tuple[int, ...]] = field(default_factory=dict)


@dataclass
class ImportOptions:
    """The options of ``robconf import`` (see the command's help; each field is the option
    of the same name, and errors name the field).

    Attributes
    ----------
    streams : list of str
        Stream name of each source, in order; an item ``NAME=FIELD[a:b]`` (or
        ``NAME=FIELD``) instead cuts stream ``NAME`` from a signal (see
        :mod:`robconf.importers.shaping`).
    time_column : str, optional
        CSV column (or MATLAB variable) holding time.
    rate : float, optional
        Samples per second for sources without a time base.
    record : int, optional
        Element of a MATLAB struct or cell array of records (0-based).
    time_axis : {"auto", "rows", "columns"}
        Along which axis of a MATLAB matrix samples run.
    time_field, dt_field : str, optional
        MATLAB variable or field holding each record's time vector / sample time (s).
    rows : list of str
        ``FIELD:name=a:b,...`` names the rows of matrix (signal) ``FIELD``, one item per
        matrix; an item without ``FIELD:`` names the rows of the one matrix of a MATLAB
        file (``x,y,z`` or ``pos=0:3,F=6:9``). A single string is one item.
    rename : dict
        ``OLD`` or ``STREAM/OLD`` -> new signal name.
    topics : list of str
        ROS topics (``TOPIC`` or ``TOPIC=STREAM``).
    units, scale, meta : dict
        Units and factors per signal; recording metadata.
    format : str, optional
        Format of every source (default: by extension and content).
    synchronize_clocks, dejitter_timestamps : bool
        XDF: apply the recorded clock offsets / smooth the time stamps of regular streams
        (pyxdf's options of the same names).
    """

    streams: list[str] = field(default_factory=list)
    time_column: str | None = None
    rate: float | None = None
    record: int | None = None
    time_axis: str = "auto"
    time_field: str | None = None
    dt_field: str | None = None
    rows: list[str] | str | None = None
    rename: dict[str, str] = field(default_factory=dict)
    topics: list[str] = field(default_factory=list)
    units: dict[str, str] = field(default_factory=dict)
    scale: dict[str, float] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)
    format: str | None = None
    synchronize_clocks: bool = True
    dejitter_timestamps: bool = True

    def as_parameters(self) -> dict[str, Any]:
        from dataclasses import asdict

        return {k: v for k, v in asdict(self).items() if k != "meta"}


# --------------------------------------------------------------------------- format detection
def detect_format(path: str | os.PathLike, explicit: str | None = None) -> str:
    """``csv``, ``mat`` or ``bag`` for a source, by ``explicit``, extension, then content.

    Raises
    ------
    UsageError
        The source does not exist, or ``explicit`` is not a known format.
    DataError
        The format cannot be recognised.
    """
    p = Path(path)
    if explicit is not None:
        if explicit not in FORMATS:
            raise OptionError("format", f"unknown import format {explicit!r}", "{format}",
                              "one of: " + ", ".join(FORMATS))
    if not p.exists():
        raise UsageError("source does not exist", str(p))
    if explicit is not None:
        return explicit
    if p.is_dir():
        if (p / "metadata.yaml").is_file() or any(p.glob("*.db3")) or any(p.glob("*.mcap")):
            return "bag"
        raise DataError("folder is not a ROS 2 bag (no metadata.yaml)", str(p), "give a file or a ROS 2 bag folder")
    ext = p.suffix.lower()
    if ext in _EXTENSIONS:
        return _EXTENSIONS[ext]
    with open(p, "rb") as fh:
        head = fh.read(512)
    if head.startswith(b"MATLAB"):
        return "mat"
    if head.startswith(b"#ROSBAG"):
        return "bag"
    if head.startswith(b"XDF:"):
        return "xdf"
    if head.startswith(b"PK\x03\x04") and ext == ".npz":
        return "npz"
    if head.startswith(b"\x93NUMPY"):
        return "npy"
    if head.startswith(b"\x89HDF"):
        raise DataError(
            "source is an HDF5 file, not a lab recording robconf imports",
            str(p),
            "a robconf log needs no import; other HDF5 files: export them to CSV or .mat first",
        )
    raise SourceError(
        f"unknown format of {p.name!r}",
        str(p),
        "robconf imports CSV (.csv/.tsv/.txt), MATLAB .mat, ROS bags, XDF, .npz and .npy; name the format with "
        "{format} " + "|".join(FORMATS),
    )


# --------------------------------------------------------------------------- planning
def _split_target(key: str, option: str = "units") -> tuple[str | None, str, tuple[int, ...]]:
    """``stream/sig[i]`` -> (stream, sig, (i,)); stream None when not given."""
    m = re.match(r"^(?:(?P<stream>[^/\[\]]+)/)?(?P<sig>[^/\[\]]+)(?:\[(?P<idx>[0-9,\s]+)\])?$", key.strip())
    if not m:
        raise OptionError(option, f"bad signal name {key!r}", f"{{{option}}}", "use SIGNAL, STREAM/SIGNAL or SIGNAL[i]")
    idx = tuple(int(i) for i in m.group("idx").split(",")) if m.group("idx") else ()
    return m.group("stream"), m.group("sig").strip(), idx


def plan_import(sources: Sequence[str | os.PathLike], options: ImportOptions) -> list[SourceStream]:
    """Read headers and contents of every source and check every option against them.

    Returns
    -------
    list of SourceStream
        In source order; a bag or XDF file gives one stream per topic or stream.

    Raises
    ------
    ParameterError
        Bad option values or options that match nothing in the sources (naming the
        :class:`ImportOptions` field).
    DataError
        A source that cannot be read.
    """
    if not sources:
        raise UsageError("no source given", "robconf import", "give one or more files to import")
    from .shaping import parse_rename, parse_rows_options, parse_streams, shape_streams

    names, cuts = parse_streams(options.streams)
    unscoped, scoped = parse_rows_options(options.rows)
    renames = parse_rename(options.rename)
    _check_options(options, names, len(sources))
    formats = [detect_format(src, options.format) for src in sources]
    for field_name, given, applies_to in (("record", options.record, "mat"), ("rows", unscoped, "mat"),
                                          ("time_field", options.time_field, "mat"),
                                          ("dt_field", options.dt_field, "mat"), ("topics", options.topics, "bag")):
        if given not in (None, []) and applies_to not in formats:
            what = {"mat": "MATLAB struct arrays", "bag": "ROS bags"}[applies_to]
            hint = "name the matrix: {rows} FIELD:name=a:b" if field_name == "rows" else None
            raise OptionError(field_name, f"{{{field_name}}} applies to {what}, but no source is a {applies_to} file",
                              "{" + field_name + "}", hint)
    planned: list[SourceStream] = []
    for i, (src, fmt) in enumerate(zip(sources, formats)):
        name = names[i] if i < len(names) else None
        planned.extend(plan_source(src, fmt, name, replace(options, rows=unscoped)))
    planned = shape_streams(planned, cuts, scoped, renames)
    seen: dict[str, str] = {}
    for s in planned:
        if s.name in seen:
            raise OptionError(
                "streams",
                f"two sources give the stream {s.name!r}",
                f"{seen[s.name]} and {s.source}",
                "name each source's stream with {streams} NAME (one per source, in order)",
            )
        seen[s.name] = s.source
    _check_targets(planned, options)
    return planned


def _check_options(options: ImportOptions, names: list[str], n_sources: int) -> None:
    if len(names) > n_sources:
        raise OptionError("streams", f"{len(names)} {{streams}} names for {n_sources} sources", "{streams}",
                          "give one {streams} NAME per source, in the order of the sources")
    if options.rate is not None and not (np.isfinite(options.rate) and options.rate > 0):
        raise ParameterError("rate", "a positive number of samples per second", options.rate)
    if options.time_axis not in ("auto", "rows", "columns"):
        raise ParameterError("time_axis", "rows, columns or auto", options.time_axis)
    if options.record is not None and options.record < 0:
        raise ParameterError("record", "0 or more (0 is the first element)", options.record)
    if options.time_field is not None and options.time_column is not None:
        raise OptionError("time_field", "give either {time_field} or {time_column}, not both")
    from .mat_records import valid_name

    for key, unit in options.units.items():
        if _CONTROL.search(str(unit)) or any(c in str(unit) for c in "{}[]"):
            raise OptionError("units", f"{{units}} {key}: bad unit {unit!r}", "{units}",
                              "a unit is plain text such as N, m/s or deg/s (no brackets or control characters)")
    for key, value in options.meta.items():
        if not valid_name(str(key)):
            raise OptionError("meta", f"bad {{meta}} key {key!r}", "{meta}",
                              "use letters, digits, '_', '-' or '.' (subject, session, ...)")
        if isinstance(value, str) and _CONTROL.search(value):
            raise OptionError("meta", f"{{meta}} {key}: the value holds a control character", "{meta}",
                              "metadata values are one line of text")


def plan_source(src: str | os.PathLike, fmt: str, name: str | None, options: ImportOptions) -> list[SourceStream]:
    """The stream(s) of one source of format ``fmt`` (a bag or XDF file may give several);
    ``name`` is the stream name given for it, if any."""
    default = name or stream_name_from(Path(src).stem)
    if fmt == "csv":
        from .csv import plan_csv

        return [plan_csv(src, default, time_column=options.time_column, rate=options.rate)]
    if fmt == "mat":
        from .mat import plan_mat
        from .shaping import parse_rows_options

        return [plan_mat(src, default, record=options.record, time_axis=options.time_axis,
                         time_variable=options.time_field or options.time_column, dt_field=options.dt_field,
                         rate=options.rate, rows=parse_rows_options(options.rows)[0])]
    if fmt == "npz":
        from .npz import plan_npz

        return [plan_npz(src, default, time_variable=options.time_column, rate=options.rate)]
    if fmt == "npy":
        from .npz import plan_npy

        return [plan_npy(src, default, rate=options.rate)]
    if fmt == "xdf":
        from .xdf import plan_xdf

        return plan_xdf(src, stream=name, synchronize_clocks=options.synchronize_clocks,
                        dejitter_timestamps=options.dejitter_timestamps)
    from .rosbag import plan_bag

    return plan_bag(src, stream=name, topics=options.topics)


def _matches(
    planned: list[SourceStream], key: str, option: str, allow_time: bool = False
) -> list[tuple[SourceStream, str, tuple[int, ...]]]:
    stream, sig, idx = _split_target(key, option)
    if stream is not None and stream not in {s.name for s in planned}:
        raise OptionError(option, f"{{{option}}} {key}: no stream {stream!r}", f"{{{option}}}",
                          "streams: " + ", ".join(s.name for s in planned))
    found = []
    for s in planned:
        if stream is not None and s.name != stream:
            continue
        if sig in s.signals or (allow_time and sig == "time"):
            found.append((s, sig, idx))
    if not found:
        have = "; ".join(f"{s.name}: {', '.join(s.signals)}" for s in planned)
        raise OptionError(option, f"{{{option}}} {key}: no imported signal {sig!r}", f"{{{option}}}",
                          f"signals: {have}")
    return found


def _check_targets(planned: list[SourceStream], options: ImportOptions) -> None:
    for key, value in options.scale.items():
        if not np.isfinite(value):
            raise OptionError("scale", f"{{scale}} {key}: factor must be a finite number, got {value}", "{scale}")
        _matches(planned, key, "scale")
    for key, unit in options.units.items():
        for s, sig, idx in _matches(planned, key, "units", allow_time=True):
            if idx:
                raise OptionError("units", f"{{units}} {key}: a unit belongs to a whole signal, not an element",
                                  "{units}")
            if sig == "time" and unit not in TIME_UNITS:
                raise OptionError("units", f"{{units}} {key}={unit}: unknown time unit", "{units}",
                                  "time is stored in seconds; give the unit it was recorded in: "
                                  + ", ".join(TIME_UNITS))
            if sig == "time" and s.units.get("time") not in (None, unit):
                raise OptionError("units", f"{{units}} {key}={unit}: the source says time is in {s.units['time']}",
                                  s.source, "its time is converted to s already; leave out the time unit")


def _resolved(planned_stream: SourceStream, mapping: Mapping[str, Any]) -> list[tuple[str, tuple[int, ...], Any]]:
    """The (signal, index, value) entries of ``scale``/``units`` that hit this stream."""
    out = []
    for key, value in mapping.items():
        stream, sig, idx = _split_target(key)
        if stream in (None, planned_stream.name) and (sig in planned_stream.signals or sig == "time"):
            out.append((sig, idx, value))
    return out


# --------------------------------------------------------------------------- writing
class _ImportProvenance(Provenance):
    """Provenance whose ``inputs`` are the imported files (there is no input log)."""

    def __init__(self, sources: list[SourceRecord], **kwargs: Any):
        super().__init__(**kwargs)
        self.sources = sources

    def attrs(self, inputs: list[dict[str, Any]]) -> dict[str, Any]:
        return super().attrs(list(inputs) + [r.as_dict() for r in self.sources])


def _meta_value(value: Any) -> Any:
    if isinstance(value, str):
        for kind in (int, float):
            try:
                return kind(value)
            except ValueError:
                continue
    return value


def write_import(
    planned: list[SourceStream],
    dest: str | os.PathLike,
    options: ImportOptions,
    *,
    command: list[str] | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """Write the planned streams as a new robconf log, block by block, atomically.

    Returns
    -------
    dict
        The summary: per stream its source, samples, rate, duration, signals (shape, unit),
        what was skipped and why, and notes.

    Raises
    ------
    DataError
        Bad data found while reading the blocks (the partial output is removed).
    """
    prov, records = _import_provenance(options, command)
    with write_result(None, dest, provenance=prov) as out:
        summary = {"output": str(dest), **fill_import(out, planned, options, records, progress)}
    return summary


def _import_provenance(options: ImportOptions,
                       command: list[str] | None) -> tuple[_ImportProvenance, list[SourceRecord]]:
    """The provenance of an import, and the list of source records it will record (filled
    while the streams are written)."""
    records: list[SourceRecord] = []
    prov_kwargs: dict[str, Any] = {"parameters": options.as_parameters()}
    if command is not None:
        prov_kwargs["command"] = list(command)
    return _ImportProvenance(records, **prov_kwargs), records


def fill_import(out: Any, planned: list[SourceStream], options: ImportOptions, records: list[SourceRecord],
                progress: Callable[[int, int], None] | None = None) -> dict[str, Any]:
    """Write the planned streams into ``out`` (a result writer: a file or in memory), block by
    block; the summary (see :func:`write_import`), without ``output``."""
    summary: dict[str, Any] = {"streams": {}}
    total = sum(max(1, s.work) for s in planned)
    done = 0
    for s in planned:
        base = done

        def tick(s=s, base=base) -> None:
            if progress is not None:
                progress(base + min(s.work, s.done() if s.done else 0), total)

        if s.table:
            summary.setdefault("tables", {})[s.name] = _write_table(out, s)
        else:
            summary["streams"][s.name] = _write_stream(out, s, options, tick)
        done += max(1, s.work)
        if progress is not None:
            progress(done, total)
        if s.record is not None and s.record not in records:
            records.append(s.record)
    meta = {key: _meta_value(value) for key, value in options.meta.items()}
    meta.setdefault("imported_from", [r.file for r in records])
    out.set_attrs("meta", meta)
    summary["meta"] = {k: (v if not isinstance(v, list) else list(v)) for k, v in meta.items()}
    summary["sources"] = [r.as_dict() for r in records]
    return summary


def _write_table(out: Any, s: SourceStream) -> dict[str, Any]:
    time, columns = next(iter(s.blocks()))
    out.write_table(s.name, {"time": np.asarray(time, dtype=np.float64), **columns}, s.attrs)
    return {"source": s.source, "rows": len(time), "columns": ["time", *columns], "notes": list(s.notes)}


def _check_time(time: np.ndarray, last: float | None, n: int, s: SourceStream) -> None:
    """Refuse a block of times that is not finite or not strictly increasing (after ``last``)."""
    bad = ~np.isfinite(time)
    if bad.any():
        i = n + int(np.argmax(bad))
        raise DataError(f"time is not finite ({time[i - n]})", f"{s.source}: stream {s.name}, sample {i}")
    steps = np.diff(time) if last is None else np.diff(np.concatenate(([last], time)))
    if (steps <= 0).any():
        k = int(np.argmax(steps <= 0))
        i = n + k + (0 if last is not None else 1)
        raise DataError(
            "time is not strictly increasing",
            f"{s.source}: stream {s.name}, sample {i}",
            "duplicate or backwards timestamps in the source",
        )


def _check_stream(s: SourceStream) -> None:
    """Read every block of a planned stream and check its time (before anything is written)."""
    last: float | None = None
    n = 0
    for time, _values in s.blocks():
        time = np.asarray(time, dtype=np.float64)
        if len(time):
            _check_time(time, last, n, s)
            last, n = float(time[-1]), n + len(time)


def _chunk_rows(s: SourceStream, arr: np.ndarray) -> int | None:
    """Chunk rows sized to the data when the stream's length is known (a short record or a
    wide CSV must not get 65,536-row chunks per signal); None for the writer's default."""
    if s.samples is None:
        return None
    row_bytes = max(1, int(np.prod(arr.shape[1:], dtype=np.int64)) * arr.dtype.itemsize)
    return max(1, min(s.samples, 65536, (1 << 20) // row_bytes))


def _write_stream(
    out: Any, s: SourceStream, options: ImportOptions, tick: Callable[[], None] = lambda: None
) -> dict[str, Any]:
    scales = _resolved(s, options.scale)
    units = dict(s.units)
    time_factor = 1.0
    for sig, _idx, unit in _resolved(s, options.units):
        if sig == "time":  # a source that gave time in its own unit has converted it already
            time_factor = TIME_UNITS[unit] if s.units.get("time") is None else 1.0
        else:
            units[sig] = unit
    base = f"streams/{s.name}"
    appenders: dict[str, Any] = {}
    shapes: dict[str, tuple[int, ...]] = {}
    all_nan = set(s.signals)  # signals without a value yet: named in a warning at the end
    n = 0
    first: float | None = None
    last: float | None = None
    for time, values in s.blocks():
        time = np.asarray(time, dtype=np.float64) * time_factor
        if len(time) == 0:
            continue
        _check_time(time, last, n, s)
        if not appenders:
            appenders["time"] = out.appender(f"{base}/time", dtype="float64", unit="s",
                                             chunk_rows=_chunk_rows(s, time))
            for sig in s.signals:
                arr = np.asarray(values[sig])
                dtype = np.float64 if (scales and any(sc[0] == sig for sc in scales)) else arr.dtype
                appenders[sig] = out.appender(f"{base}/{sig}", dtype=dtype, inner_shape=arr.shape[1:],
                                              unit=units.get(sig), chunk_rows=_chunk_rows(s, arr))
                shapes[sig] = arr.shape[1:]
        appenders["time"].append(time)
        for sig in s.signals:
            arr = np.asarray(values[sig])
            if arr.shape[1:] != shapes[sig] or len(arr) != len(time):
                raise DataError(
                    f"signal {sig!r} changes shape from {shapes[sig]} to {arr.shape[1:]}",
                    f"{s.source}: stream {s.name}, sample {n}",
                )
            for target, idx, factor in scales:
                if target == sig:
                    arr = arr.astype(np.float64, copy=True)
                    if idx:
                        if len(idx) > arr.ndim - 1 or any(i >= d for i, d in zip(idx, arr.shape[1:])):
                            raise OptionError("scale", f"{{scale}} {sig}{list(idx)}: index out of range for shape "
                                              f"{arr.shape[1:]}", "{scale}")
                        arr[(slice(None),) + idx] *= factor
                    else:
                        arr *= factor
            appenders[sig].append(arr)
            if sig in all_nan and (arr.dtype.kind != "f" or not np.isnan(arr).all()):
                all_nan.discard(sig)
        if first is None:
            first = float(time[0])
        last = float(time[-1])
        n += len(time)
        tick()
    if first is None or last is None:
        raise DataError("source holds no samples", s.source, "a stream needs at least one sample")
    for sig in sorted(all_nan):
        logger.warning(f"{s.source}: signal {s.name}/{sig} is all NaN (every value missing)")
    if s.attrs:
        out.set_attrs(base, s.attrs)
    duration = last - first
    return {
        "source": s.source,
        "samples": n,
        "rate_hz": (n - 1) / duration if duration > 0 else None,
        "start_s": first,
        "duration_s": duration,
        "signals": {sig: {"shape": [n, *shapes[sig]], "unit": units.get(sig)} for sig in s.signals},
        "skipped": [{"what": what, "why": why} for what, why in s.skipped],
        "notes": list(s.notes),
    }


def import_sources(
    sources: Sequence[str | os.PathLike],
    dest: str | os.PathLike,
    options: ImportOptions | None = None,
    *,
    command: list[str] | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """Import lab recordings into one robconf log (``robconf import``).

    Parameters
    ----------
    sources : sequence of path-like
        CSV files, MATLAB .mat files, ROS 1 bags, ROS 2 bag folders; each becomes a
        stream (a bag one stream per topic).
    dest : path-like
        The log to write (``"-"`` for stdout).
    options : ImportOptions
        Stream names, time, record, topics, units, scales, meta.

    Returns
    -------
    dict
        Summary of what was imported and skipped (see :func:`write_import`).
    """
    options = options or ImportOptions()
    if RECORD_FIELD in str(dest):
        return _import_per_record(sources, str(dest), options, command=command, progress=progress)
    check_output_path(dest, list(sources))
    planned = plan_import(sources, options)
    return write_import(planned, dest, options, command=command, progress=progress)


#: placeholder in the output path for one log per record of a MATLAB struct array
RECORD_FIELD = "{record}"


def _import_per_record(
    sources: Sequence[str | os.PathLike],
    dest: str,
    options: ImportOptions,
    *,
    command: list[str] | None,
    progress: Callable[[int, int], None] | None,
) -> dict[str, Any]:
    """``-o name_{record}.h5``: one log per record of the struct array(s); all planned first."""
    from dataclasses import replace

    from .mat import record_count

    if options.record is not None:
        records = [options.record]
    else:
        mats = [src for src in sources if detect_format(src, options.format) == "mat"]
        counts = {c for c in (record_count(src) for src in mats) if c is not None}
        if not counts:
            raise UsageError(f"{RECORD_FIELD} in the output name needs a MATLAB source with a struct array "
                             "or a cell array of records", dest, "give one output file, without {record}")
        if len(counts) > 1:
            raise UsageError("the .mat sources hold arrays of records of different lengths", dest,
                             "import them one by one")
        records = list(range(counts.pop()))
    outputs = [dest.replace(RECORD_FIELD, str(i)) for i in records]
    for out in outputs:
        check_output_path(out, list(sources))
    # Plan and check every record before writing any, so a bad record leaves no log behind
    # (nor replaces an existing one).
    plans = [(out, plan_import(sources, replace(options, record=i)), replace(options, record=i))
             for out, i in zip(outputs, records)]
    for _out, planned, _opts in plans:
        for s in planned:
            if not s.table:
                _check_stream(s)
    logs = []
    for k, (out, planned, opts) in enumerate(plans):
        logs.append(write_import(planned, out, opts, command=command))
        if progress is not None:
            progress(k + 1, len(plans))
    return {"output": dest, "records": records, "logs": logs}
