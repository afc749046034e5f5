"""ROS 1 and ROS 2 bag import through ``rosbags`` (no ROS installation needed).

Each chosen topic becomes a stream. The numeric fields of its messages become signals,
nested fields flattened with dots (``wrench.force.x``), fixed-length numeric arrays as
vector signals (``position`` of a JointState, shape (T, n)). Time is the message's
``header.stamp`` when every message has a non-zero, strictly increasing one, else the time
the bag recorded the message; both are seconds since the Unix epoch, as ROS keeps them.
"""

from __future__ import annotations

import dataclasses
import functools
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import DataError, UsageError
from . import SourceRecord, SourceStream, file_sha256, signal_name_from, stream_name_from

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
            raise UsageError(f"--topic expects TOPIC or TOPIC=STREAM, got {item!r}", "--topic")
        if sep and stream_name_from(stream.strip()) != stream.strip():
            raise UsageError(f"bad stream name {stream.strip()!r} for topic {topic}", "--topic")
        out.append((topic if topic.startswith("/") else "/" + topic, stream.strip() or None if sep else None))
    return out


def plan_bag(
    path: str | os.PathLike, *, stream: str | None = None, topics: Sequence[str] = ()
) -> list[SourceStream]:
    """Plan the import of a ROS 1 or ROS 2 bag: one stream per chosen topic.

    Parameters
    ----------
    path : path-like
        A ROS 1 ``.bag`` file or a ROS 2 bag folder (or its ``.db3``/``.mcap`` file).
    stream : str, optional
        Stream name when a single topic is imported (``--stream``).
    topics : list of str
        ``TOPIC`` or ``TOPIC=STREAM``; default every topic with numeric fields.

    Raises
    ------
    DataError
        Not a readable bag, a chosen topic that is not in it, no numeric fields.
    UsageError
        ``stream`` given for several topics.
    """
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    path = Path(path)
    wanted = _parse_topics(list(topics))
    try:
        reader = AnyReader([_bag_paths(path)], default_typestore=get_typestore(Stores.LATEST))
        reader.open()
    except Exception as exc:  # rosbags raises its own error types for bad bags
        raise DataError("not a readable ROS bag", str(path), f"{type(exc).__name__}: {exc}") from exc
    try:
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
                raise UsageError(
                    f"--stream {stream} names one stream, but {len(chosen)} topics are imported from the bag",
                    str(path),
                    "choose one with --topic, or name each stream with --topic TOPIC=STREAM",
                )
            chosen = [(chosen[0][0], chosen[0][1] or stream)]
        planned: list[SourceStream] = []
        skipped_topics: list[tuple[str, str]] = []
        record = SourceRecord.of(path, "rosbag", file_sha256(path))
        for topic, name in chosen:
            result = _read_topic(reader, topic, path)
            if isinstance(result, str):
                if wanted:
                    raise DataError(f"topic {topic} has no numeric fields", str(path), result)
                skipped_topics.append((topic, result))
                continue
            time, signals, attrs, skipped, notes = result
            attrs["ros_topic"] = topic
            planned.append(SourceStream(
                name=name or stream_name_from(topic),
                source=f"{path}:{topic}",
                signals=list(signals),
                blocks=functools.partial(iter, [(time, signals)]),
                attrs=attrs,
                skipped=skipped,
                notes=notes,
                record=record,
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
    finally:
        reader.close()


def _read_topic(reader: Any, topic: str, path: Path):
    """(time, signals, attrs, skipped, notes) of a topic, or the reason it has no signals."""
    connections = [c for c in reader.connections if c.topic == topic]
    msgtype = connections[0].msgtype
    received: list[int] = []
    stamps: list[int | None] = []
    frames: set[str] = set()
    columns: dict[str, list[Any]] = {}
    order: list[str] | None = None
    try:
        for connection, timestamp, raw in reader.messages(connections=connections):
            msg = reader.deserialize(raw, connection.msgtype)
            flat = flatten_message(msg)
            if order is None:
                order = list(flat)
                columns = {k: [] for k in order}
            for k in order:
                columns[k].append(flat.get(k))
            received.append(int(timestamp))
            stamps.append(_stamp_ns(msg))
            frame_id = getattr(getattr(msg, "header", None), "frame_id", None)
            if isinstance(frame_id, str):
                frames.add(frame_id)
    except Exception as exc:  # a message that does not deserialise: the bag is damaged
        raise DataError(f"cannot read the messages of topic {topic}", str(path),
                        f"{type(exc).__name__}: {exc}") from exc
    if not received:
        return "no messages"
    signals: dict[str, np.ndarray] = {}
    attrs: dict[str, Any] = {"source_format": "rosbag", "ros_msgtype": msgtype}
    skipped: list[tuple[str, str]] = []
    for key in order or []:
        values = columns[key]
        first = values[0]
        name = signal_name_from(key)
        if isinstance(first, (bool, int, float, np.number, np.bool_)):
            signals[name] = np.asarray(values, dtype=np.float64 if isinstance(first, float) else None)
        elif isinstance(first, np.ndarray) and first.dtype.kind in "iufb":
            lengths = {v.shape for v in values}
            if len(lengths) != 1:
                skipped.append((key, "array length varies between messages"))
            elif first.size == 0:
                skipped.append((key, "empty array"))
            else:
                signals[name] = np.stack(values)
        elif isinstance(first, str) or (isinstance(first, list) and all(isinstance(v, str) for v in first)):
            if all(v == first for v in values):
                attrs[f"ros_{name}"] = list(first) if isinstance(first, list) else first
            else:
                skipped.append((key, "text that changes between messages"))
        else:
            skipped.append((key, "not numeric (a list of messages or text)"))
    if not signals:
        return "no numeric fields (" + ", ".join(k for k, _ in skipped) + ")" if skipped else "no numeric fields"
    notes = []
    if all(s is not None and s > 0 for s in stamps) and np.all(np.diff(np.asarray(stamps, dtype=np.int64)) > 0):
        time = np.asarray(stamps, dtype=np.int64) / 1e9
        notes.append("time from header.stamp")
    else:
        time = np.asarray(received, dtype=np.int64) / 1e9
        why = "no header" if all(s is None for s in stamps) else "header stamps zero or not increasing"
        notes.append(f"time from the bag's receive time ({why})")
    if len(frames) == 1 and next(iter(frames)):
        attrs["ros_frame_id"] = next(iter(frames))
    return time, signals, attrs, skipped, notes
