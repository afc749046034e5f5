"""XDF import (Lab Streaming Layer recordings) through pyxdf.

Each numeric LSL stream becomes a robconf stream named after the stream: its channels are
named signals when the channel metadata (``desc/channels/channel/label``) names every
channel distinctly, else one vector signal ``data``; units come from the channel metadata
(``unit``). Time stamps are on the recording computer's clock when ``synchronize_clocks``
applies the recorded clock offsets, and ``dejitter_timestamps`` smooths those of regularly
sampled streams (pyxdf's options of the same names; clock resets are handled). String
(marker) streams become one table ``/events`` with columns ``time``, ``value`` and
``stream``, in time order. A stream without samples is reported, not an error.
"""

from __future__ import annotations

import logging
import os
import re
from pathlib import Path
from typing import Any

import numpy as np

from .._logging import logger
from ..exceptions import DataError
from . import SourceRecord, SourceStream, file_sha256
from .errors import OptionError

__all__ = ["plan_xdf", "EVENTS"]

#: the table marker streams go to
EVENTS = "events"


def _first(info: dict[str, Any], key: str, default: Any = None) -> Any:
    value = info.get(key)
    if isinstance(value, list):
        return value[0] if value else default
    return default if value is None else value


def _channels(info: dict[str, Any]) -> list[dict[str, Any]]:
    """The channel metadata of a stream (label, unit ...), [] when it has none."""
    desc = _first(info, "desc")
    channels = _first(desc, "channels") if isinstance(desc, dict) else None
    listed = channels.get("channel") if isinstance(channels, dict) else None
    return [c for c in listed or [] if isinstance(c, dict)]


_UNSAFE = re.compile(r"[^A-Za-z0-9_.\-]+")


def _clean(text: str) -> str:
    """A stream or signal name of letters, digits, ``_``, ``.``, ``-`` from an LSL label."""
    return _UNSAFE.sub("_", text).strip("_.") or "stream"


def _check_complete(path: Path) -> None:
    """Walk the chunk headers: a chunk that runs past the end is a cut file (pyxdf reads the
    chunks before the cut and says nothing)."""
    size = path.stat().st_size
    with open(path, "rb") as fh:
        if fh.read(4) != b"XDF:":
            raise DataError("not an XDF file (no XDF: magic)", str(path))
        pos = 4
        while pos < size:
            fh.seek(pos)
            width = fh.read(1)
            if width not in (b"\x01", b"\x04", b"\x08"):
                raise DataError("XDF file is corrupt (bad chunk header)", f"{path}: byte {pos}")
            raw = fh.read(width[0])
            if len(raw) < width[0]:
                break
            length = int.from_bytes(raw, "little")
            pos += 1 + width[0] + length
        if pos != size:
            raise DataError("XDF file is truncated (its last chunk runs past the end of the file)", str(path),
                            "the recording was cut; copy the whole file again")


def _load(path: Path, synchronize_clocks: bool, dejitter_timestamps: bool) -> list[dict[str, Any]]:
    import pyxdf

    _check_complete(path)
    quiet = logging.getLogger("pyxdf")
    old = quiet.level
    quiet.setLevel(logging.ERROR)  # pyxdf's notes on clock segments are not the user's concern
    try:
        streams, _header = pyxdf.load_xdf(str(path), synchronize_clocks=synchronize_clocks,
                                          dejitter_timestamps=dejitter_timestamps, handle_clock_resets=True)
    except Exception as exc:  # pyxdf raises many types on a bad file
        raise DataError("not a readable XDF file", str(path),
                        f"{type(exc).__name__}: {exc}" if str(exc) else "truncated or corrupt") from exc
    finally:
        quiet.setLevel(old)
    return streams


def plan_xdf(path: str | os.PathLike, *, stream: str | None = None, synchronize_clocks: bool = True,
             dejitter_timestamps: bool = True) -> list[SourceStream]:
    """Plan the import of an XDF file: one stream per numeric LSL stream, markers a table.

    Raises
    ------
    DataError
        Not a readable XDF file (truncated, corrupt), or one without any samples.
    OptionError
        ``stream`` given for a file of several streams.
    """
    path = Path(path)
    streams = _load(path, synchronize_clocks, dejitter_timestamps)
    record = SourceRecord.of(path, "xdf", file_sha256(path))
    planned: list[SourceStream] = []
    empty: list[str] = []
    events: list[tuple[np.ndarray, list[str], str]] = []
    used: set[str] = {EVENTS}
    for s in streams:
        info = s.get("info", {})
        label = str(_first(info, "name", "stream"))
        times = np.asarray(s.get("time_stamps", []), dtype=np.float64)
        series = s.get("time_series")
        if len(times) == 0 or series is None or len(series) == 0:
            empty.append(label)
            continue
        if str(_first(info, "channel_format", "")) == "string":
            values = [str(row[0]) if len(row) else "" for row in series]
            bad = next((i for i, v in enumerate(values) if "\x00" in v), None)
            if bad is not None:  # HDF5 text cannot hold NUL, and dropping it would change the marker
                raise DataError(f"marker {bad} of stream {label!r} holds a NUL character", str(path),
                                f"at time {times[bad]:.6g} s; markers are text")
            events.append((times, values, label))
            continue
        name = _clean(label)
        base, k = name, 2
        while name in used:
            name, k = f"{base}_{k}", k + 1
        used.add(name)
        planned.append(_numeric_stream(path, name, label, info, times, np.asarray(series), record))
    if empty:
        logger.warning(f"{path.name}: stream(s) without samples, not imported: {', '.join(empty)}")
    if not planned and not events:
        raise DataError("XDF file holds no samples", str(path),
                        "streams: " + (", ".join(empty) or "none"))
    if events:
        planned.append(_events_table(path, events, record))
    if stream is not None:
        numeric = [p for p in planned if not p.table]
        if len(numeric) != 1:
            raise OptionError("streams", f"{{streams}} {stream} names one stream, but {path.name} holds "
                              f"{len(numeric)} numeric streams", str(path), "they keep their LSL names")
        numeric[0].name = stream
    for p in planned:
        p.skipped.extend((f"stream {e!r}", "no samples") for e in empty)
        break
    return planned


def _numeric_stream(path: Path, name: str, label: str, info: dict[str, Any], times: np.ndarray,
                    values: np.ndarray, record: SourceRecord) -> SourceStream:
    channels = _channels(info)
    labels = [str(_first(c, "label", "")) for c in channels]
    units = [str(_first(c, "unit", "") or "") for c in channels]
    names = [_clean(lab) for lab in labels]
    values = values.reshape(len(times), -1)
    notes = []
    if len(names) == values.shape[1] and all(labels) and len(set(names)) == len(names) and "time" not in names:
        signals = {n: values[:, i] for i, n in enumerate(names)}
        signal_units = {n: u for n, u in zip(names, units) if u}
        notes.append("one signal per channel, named by the channel labels")
    else:
        signals = {"data": values}
        shared = set(units)
        signal_units = {"data": shared.pop()} if len(shared) == 1 and units and units[0] else {}
        notes.append(f"channels as one vector signal 'data' ({values.shape[1]} channels)")
    attrs = {"source_format": "xdf", "lsl_name": label, "lsl_type": str(_first(info, "type", "")),
             "lsl_nominal_srate": float(_first(info, "nominal_srate", 0) or 0)}
    return SourceStream(
        name=name,
        source=f"{path}:{label}",
        signals=list(signals),
        blocks=lambda: iter([(times, signals)]),
        units=signal_units,
        attrs=attrs,
        notes=notes,
        record=record,
        samples=len(times),
    )


def _events_table(path: Path, events: list[tuple[np.ndarray, list[str], str]], record: SourceRecord) -> SourceStream:
    time = np.concatenate([t for t, _v, _s in events])
    value = np.array([v for _t, vs, _s in events for v in vs], dtype=object)
    source = np.array([s for t, _v, s in events for _ in range(len(t))], dtype=object)
    order = np.argsort(time, kind="stable")
    columns = {"value": value[order].astype(str), "stream": source[order].astype(str)}
    return SourceStream(
        name=EVENTS,
        source=f"{path}: " + ", ".join(s for _t, _v, s in events),
        signals=list(columns),
        blocks=lambda: iter([(time[order], columns)]),
        notes=[f"marker stream(s) {', '.join(s for _t, _v, s in events)} as the table /{EVENTS}"],
        record=record,
        samples=len(time),
        table=True,
    )
