"""ROS 1 and ROS 2 bag import through ``rosbags`` (no ROS installation needed).

Each chosen topic becomes a stream. The numeric fields of its messages become signals,
nested fields flattened with dots (``wrench.force.x``), fixed-length numeric arrays as
vector signals (``position`` of a JointState, shape (T, n)). Time is the message's
``header.stamp`` when every message has a non-zero, strictly increasing one, else the time
the bag recorded the message; both are seconds since the Unix epoch, as ROS keeps them.
ROS 2 bags are read from sqlite3 and MCAP storage alike. Memory stays bounded: a first pass
keeps only the time stamps, the values are read in batches while the log is written.
"""

from __future__ import annotations

import array
import contextlib
import dataclasses
import functools
import os
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import DataError
from . import SourceRecord, SourceStream, file_sha256, signal_name_from, stream_name_from
from .errors import OptionError

__all__ = ["plan_bag", "flatten_message"]


def _bag_paths(path: Path) -> Path:
    """The path AnyReader wants: a .bag file, or a ROS 2 bag folder."""
    if path.is_file() and path.suffix.lower() in (".db3", ".mcap") and (path.parent / "metadata.yaml").is_file():
        return path.parent
    return path


def _is_time(value: Any) -> bool:
    return dataclasses.is_dataclass(value) and {f.name for f in dataclasses.fields(value)} >= {"sec", "nanosec"} \
        and len([f for f in dataclasses.fields(value) if not f.name.startswith("__")]) == 2


def _fields(value: Any) -> list[str]:
    return [f.name for f in dataclasses.fields(value) if not f.name.startswith("__")]


def flatten_message(msg: Any, prefix: str = "") -> dict[str, Any]:
    """Every leaf of a message as ``dotted.name -> value`` (``header`` excluded).

    Time fields (``sec``/``nanosec`` messages) become float seconds; numeric arrays stay
    arrays; strings, lists of strings and lists of messages are returned as they are (the
    caller decides what to keep).
    """
    out: dict[str, Any] = {}
    for name in _fields(msg):
        if not prefix and name == "header":
            continue
        value = getattr(msg, name)
        key = f"{prefix}{name}"
        if _is_time(value):
            out[key] = value.sec + value.nanosec * 1e-9
        elif dataclasses.is_dataclass(value):
            out.update(flatten_message(value, key + "."))
        else:
            out[key] = value
    return out


def _stamp_ns(msg: Any) -> int | None:
    header = getattr(msg, "header", None)
    stamp = getattr(header, "stamp", None)
    if stamp is None or not _is_time(stamp):
        return None
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _parse_topics(topics: list[str]) -> list[tuple[str, str | None]]:
    out = []
    for item in topics:
        topic, sep, stream = item.partition("=")
        topic = topic.strip()
        if not topic:
            raise OptionError("topics", f"{{topics}} expects TOPIC or TOPIC=STREAM, got {item!r}", "{topics}")
        if sep and stream_name_from(stream.strip()) != stream.strip():
            raise OptionError("topics", f"bad stream name {stream.strip()!r} for topic {topic}", "{topics}")
        out.append((topic if topic.startswith("/") else "/" + topic, stream.strip() or None if sep else None))
    return out


@contextlib.contextmanager
def _open(path: Path) -> Iterator[Any]:
    """An open rosbags reader of a ROS 1 bag or ROS 2 bag (sqlite3 or MCAP)."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    try:
        reader = AnyReader([_bag_paths(path)], default_typestore=get_typestore(Stores.LATEST))
        reader.open()
    except Exception as exc:  # rosbags raises its own error types for bad bags
        raise DataError("not a readable ROS bag", str(path), f"{type(exc).__name__}: {exc}") from exc
    try:
        yield reader
    finally:
        reader.close()


def plan_bag(
    path: str | os.PathLike, *, stream: str | None = None, topics: Sequence[str] = ()
) -> list[SourceStream]:
    """Plan the import of a ROS 1 or ROS 2 bag: one stream per chosen topic.

    The plan reads every message once to learn its fields and time stamps (keeping only
    the stamps); the values are read again, in batches, as the log is written, so a bag
    of any size is imported with bounded memory.

    Parameters
    ----------
    path : path-like
        A ROS 1 ``.bag`` file or a ROS 2 bag folder (or its ``.db3``/``.mcap`` file).
    stream : str, optional
        Stream name when a single topic is imported (``streams``).
    topics : list of str
        ``TOPIC`` or ``TOPIC=STREAM``; default every topic with numeric fields.

    Raises
    ------
    DataError
        Not a readable bag, a chosen topic that is not in it, no numeric fields.
    OptionError
        ``stream`` given for several topics.
    """
    path = Path(path)
    wanted = _parse_topics(list(topics))
    with _open(path) as reader:
        available = sorted({c.topic for c in reader.connections})
        if wanted:
            for topic, _ in wanted:
                if topic not in available:
                    raise DataError(f"bag has no topic {topic!r}", str(path),
                                    "topics: " + (", ".join(available) or "none"))
            chosen = wanted
        else:
            chosen = [(t, None) for t in available]
        if not chosen:
            raise DataError("bag holds no topics", str(path))
        if stream is not None:
            if len(chosen) != 1:
                raise OptionError(
                    "streams",
                    f"{{streams}} {stream} names one stream, but {len(chosen)} topics are imported from the bag",
                    str(path),
                    "choose one with {topics}, or name each stream with {topics} TOPIC=STREAM",
                )
            chosen = [(chosen[0][0], chosen[0][1] or stream)]
        record = SourceRecord.of(path, "rosbag", file_sha256(path))
        scans = {topic: _Scan(topic) for topic, _ in chosen}
        _scan(reader, scans, path)
    planned: list[SourceStream] = []
    skipped_topics: list[tuple[str, str]] = []
    for topic, name in chosen:
        scan = scans[topic]
        why = scan.failure()
        if why is not None:
            if wanted:
                raise DataError(f"topic {topic} has no numeric fields", str(path), why)
            skipped_topics.append((topic, why))
            continue
        time, note = scan.time()
        scan.attrs["ros_topic"] = topic
        planned.append(SourceStream(
            name=name or stream_name_from(topic),
            source=f"{path}:{topic}",
            signals=[signal_name_from(k) for k in scan.kept],
            blocks=functools.partial(_blocks, path, scan, time),
            attrs=scan.attrs,
            skipped=scan.skipped_fields(),
            notes=[note],
            record=record,
            samples=len(time),
        ))
    if not planned:
        raise DataError(
            "no topic of the bag has numeric fields",
            str(path),
            "; ".join(f"{t}: {why}" for t, why in skipped_topics),
        )
    if skipped_topics:
        planned[0].skipped.extend((f"topic {t}", why) for t, why in skipped_topics)
    return planned


#: messages per block written, at most (values of one block are held in memory at a time)
BATCH = 20_000
#: bytes of values per block, at most (a block of large messages holds fewer of them)
BATCH_BYTES = 32 << 20


class _Scan:
    """What the first pass learns about one topic: fields, their kind, the time stamps."""

    def __init__(self, topic: str):
        self.topic = topic
        self.msgtype = ""
        self.order: list[str] = []
        self.kinds: dict[str, str] = {}  # field -> "number", "array", "text" or why it is left out
        self.first: dict[str, Any] = {}
        self.received = array.array("q")
        self.stamps = array.array("q")
        self.frames: set[str] = set()
        self.attrs: dict[str, Any] = {}

    def add(self, msg: Any, timestamp: int) -> None:
        flat = flatten_message(msg)
        if not self.order:
            self.order = list(flat)
            self.first = flat
            self.kinds = {k: _kind(v) for k, v in flat.items()}
        for k in self.order:
            kind, value, first = self.kinds[k], flat.get(k), self.first[k]
            if kind == "array" and (not isinstance(value, np.ndarray) or value.shape != first.shape):
                self.kinds[k] = "array length varies between messages"
            elif kind == "text" and value != first:
                self.kinds[k] = "text that changes between messages"
        self.received.append(int(timestamp))
        stamp = _stamp_ns(msg)
        self.stamps.append(-1 if stamp is None else stamp)
        frame_id = getattr(getattr(msg, "header", None), "frame_id", None)
        if isinstance(frame_id, str):
            self.frames.add(frame_id)

    @property
    def kept(self) -> list[str]:
        return [k for k in self.order if self.kinds[k] in ("number", "array")]

    def skipped_fields(self) -> list[tuple[str, str]]:
        return [(k, kind) for k, kind in self.kinds.items() if kind not in ("number", "array", "text")]

    def failure(self) -> str | None:
        """Why the topic gives no stream, or None."""
        if not self.received:
            return "no messages"
        if not self.kept:
            left = [k for k, _ in self.skipped_fields()]
            return "no numeric fields" + (f" ({', '.join(left)})" if left else "")
        self.attrs = {"source_format": "rosbag", "ros_msgtype": self.msgtype}
        for k in self.order:
            if self.kinds[k] == "text":
                value = self.first[k]
                self.attrs[f"ros_{signal_name_from(k)}"] = list(value) if isinstance(value, list) else value
        if len(self.frames) == 1 and next(iter(self.frames)):
            self.attrs["ros_frame_id"] = next(iter(self.frames))
        return None

    def time(self) -> tuple[np.ndarray, str]:
        stamps = np.frombuffer(self.stamps, dtype=np.int64)
        if (stamps > 0).all() and np.all(np.diff(stamps) > 0):
            return stamps / 1e9, "time from header.stamp"
        why = "no header" if (stamps < 0).all() else "header stamps zero or not increasing"
        return np.frombuffer(self.received, dtype=np.int64) / 1e9, f"time from the bag's receive time ({why})"


def _kind(value: Any) -> str:
    if isinstance(value, (bool, int, float, np.number, np.bool_)):
        return "number"
    if isinstance(value, np.ndarray) and value.dtype.kind in "iufb":
        return "array" if value.size else "empty array"
    if isinstance(value, str) or (isinstance(value, list) and all(isinstance(v, str) for v in value)):
        return "text"
    return "not numeric (a list of messages or text)"


def _messages(reader: Any, topics: Sequence[str], path: Path) -> Iterator[tuple[str, int, Any]]:
    connections = [c for c in reader.connections if c.topic in topics]
    try:
        for connection, timestamp, raw in reader.messages(connections=connections):
            yield connection.topic, timestamp, reader.deserialize(raw, connection.msgtype)
    except Exception as exc:  # a message that does not deserialise: the bag is damaged
        raise DataError(f"cannot read the messages of topic(s) {', '.join(topics)}", str(path),
                        f"{type(exc).__name__}: {exc}") from exc


def _scan(reader: Any, scans: dict[str, _Scan], path: Path) -> None:
    for c in reader.connections:
        if c.topic in scans:
            scans[c.topic].msgtype = c.msgtype
    for topic, timestamp, msg in _messages(reader, list(scans), path):
        scans[topic].add(msg, timestamp)


def _blocks(path: Path, scan: _Scan, time: np.ndarray) -> Iterator[tuple[np.ndarray, dict[str, np.ndarray]]]:
    """The second pass: the kept fields of one topic, a batch of messages at a time."""
    kept = scan.kept
    names = [signal_name_from(k) for k in kept]
    row_bytes = sum(scan.first[k].nbytes if scan.kinds[k] == "array" else 8 for k in kept)
    batch = max(1, min(BATCH, BATCH_BYTES // max(1, row_bytes)))
    n = 0
    rows: dict[str, list[Any]] = {k: [] for k in kept}

    def block() -> tuple[np.ndarray, dict[str, np.ndarray]]:
        size = len(rows[kept[0]])
        values = {}
        for k, name in zip(kept, names):
            values[name] = (np.asarray(rows[k], dtype=np.float64 if isinstance(scan.first[k], float) else None)
                            if scan.kinds[k] == "number" else np.stack(rows[k]))
            rows[k] = []
        return time[n - size:n], values

    with _open(path) as reader:
        for _topic, _timestamp, msg in _messages(reader, [scan.topic], path):
            flat = flatten_message(msg)
            for k in kept:
                rows[k].append(flat[k])
            n += 1
            if n % batch == 0:
                yield block()
    if rows[kept[0]]:
        yield block()
