"""What is in a log (``robconf inspect``) and whether it is well-formed (``robconf validate``).

Both report dead sensors as warnings (docs/method.md §4.1 sensor health), which never make a log
invalid: a signal is *frozen* when every sample equals the first (NaN equals NaN; at least two
samples), *stuck* when it is a floating-point signal with fewer than :data:`STUCK_DISTINCT`
distinct values (rows, for a vector) over more than :data:`STUCK_SAMPLES` samples. Integer and
boolean signals (buttons, labels, modes) are discrete by design and are not called stuck.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from ._json import jsonable
from ._logging import logger
from .exceptions import DataError
from .io import LogReader

__all__ = ["describe_log", "validate_log", "signal_health", "PROVENANCE_ATTRS", "STUCK_DISTINCT", "STUCK_SAMPLES",
           "HEALTH_MAX_BYTES"]

#: a float signal with fewer distinct values than this over more than STUCK_SAMPLES samples is stuck
STUCK_DISTINCT = 20
STUCK_SAMPLES = 1000
#: signals declaring more bytes than this are not scanned for health
HEALTH_MAX_BYTES = 1 << 28

PROVENANCE_ATTRS = ("robconf_version", "created", "command", "parameters", "inputs")
_BASE_GROUPS = {"streams", "meta"}


def signal_health(reader: LogReader) -> list[dict[str, Any]]:
    """The frozen and stuck signals of a log (see the module docstring), one warning each.

    Signals are read in chunks (bounded memory) and a scan stops as soon as a signal is known
    to be healthy; signals declaring more than :data:`HEALTH_MAX_BYTES`, or whose data cannot
    be read, are not checked (opening and validating the file is not about their data).

    Returns
    -------
    list of dict
        ``signal``, ``kind`` (``frozen`` / ``stuck``), ``samples``, ``distinct`` and ``message``;
        each message is also logged as a warning.

    Parameters
    ----------
    reader : LogReader
        The open log.
    """
    out = []
    for stream in reader.streams:
        for sig in reader.list_signals(stream):
            addr = f"{stream}/{sig}"
            info = reader.signal_info(addr)
            if info.length < 2 or int(np.prod(info.shape, dtype=np.int64)) * info.dtype.itemsize > HEALTH_MAX_BYTES:
                continue
            try:
                kind, distinct = _scan(reader, addr, info.dtype.kind == "f" and info.length > STUCK_SAMPLES)
            except DataError:
                logger.info("%s: %s not checked for health (its data cannot be read)", reader.display_name, addr)
                continue
            if kind is None:
                continue
            n = info.length
            message = (f"{addr} is frozen: all {n} samples are the same (a dead sensor?)" if kind == "frozen" else
                       f"{addr} is stuck: {distinct} distinct values over {n} samples (a stuck sensor?)")
            logger.warning("%s: %s", reader.display_name, message)
            out.append({"signal": addr, "kind": kind, "samples": n, "distinct": distinct, "message": message})
    return out


def _scan(reader: LogReader, addr: str, count: bool) -> tuple[str | None, int]:
    """``("frozen", 1)``, ``("stuck", distinct)`` or ``(None, 0)``, reading only as far as needed."""
    first: np.ndarray | None = None
    frozen = True
    rows: set[bytes] = set()
    for _, chunk in reader.iter_signal(addr):
        flat = np.ascontiguousarray(chunk).reshape(len(chunk), -1)
        if first is None:
            first = flat[0].copy()
        if frozen:
            same = flat == first
            if flat.dtype.kind == "f":
                same |= np.isnan(flat) & np.isnan(first)
            frozen = bool(same.all())
        if count and len(rows) < STUCK_DISTINCT:
            rows.update(r.tobytes() for r in np.unique(flat, axis=0))
        if not frozen and not (count and len(rows) < STUCK_DISTINCT):
            return None, 0
    if frozen:
        return "frozen", 1
    return ("stuck", len(rows)) if count and len(rows) < STUCK_DISTINCT else (None, 0)


def describe_log(reader: LogReader) -> dict[str, Any]:
    """A plain-dict description of a log: meta, streams, result groups with provenance.

    Streams report their sample count, duration and median rate; signals their shape,
    dtype and unit. Result groups report their datasets and provenance attributes.
    ``warnings`` lists the frozen and stuck signals (:func:`signal_health`).

    Parameters
    ----------
    reader : LogReader
        The open log.

    Returns
    -------
    dict
        ``meta``, ``streams``, ``groups`` and ``warnings`` (what ``robconf inspect`` prints).
    """
    streams = {}
    for name in reader.streams:
        time = reader.stream_time(name)
        with np.errstate(over="ignore"):  # a span beyond float64 is reported as inf
            dt = np.diff(time)
        signals = {}
        for sig in reader.list_signals(name):
            sig_info = reader.signal_info(f"{name}/{sig}")
            signals[sig] = {"shape": list(sig_info.shape), "dtype": str(sig_info.dtype), "unit": sig_info.unit}
        streams[name] = {
            "samples": int(len(time)),
            "start_s": float(time[0]),
            "duration_s": float(time[-1]) - float(time[0]),
            "rate_hz": float(1.0 / np.median(dt)) if len(dt) else None,
            "signals": signals,
            "attrs": jsonable(reader.stream_attrs(name), allow_nan=True),
        }
    groups: dict[str, Any] = {}
    for path, kind, info in reader.walk():
        top = path.strip("/").split("/")[0]
        if top in _BASE_GROUPS:
            continue
        if kind == "group":
            prov = {k: info[k] for k in PROVENANCE_ATTRS if k in info}
            for key in ("parameters", "command", "inputs"):
                if isinstance(prov.get(key), str):
                    try:
                        prov[key] = json.loads(prov[key])
                    except ValueError:
                        pass
            entry = groups.setdefault(path, {"datasets": {}})
            if prov:
                entry["provenance"] = prov
            if "columns" in info:
                entry["table_columns"] = [str(c) for c in np.atleast_1d(info["columns"])]
        else:
            parent = path.rsplit("/", 1)[0] or "/"
            groups.setdefault(parent, {"datasets": {}})["datasets"][path.rsplit("/", 1)[1]] = {
                "shape": list(info["shape"]),
                "dtype": info["dtype"],
                "unit": info["unit"],
            }
    root = reader.root_attrs
    return {
        "file": reader.display_name,
        "format": root.get("robconf_format"),
        "format_version": root.get("robconf_format_version"),
        "meta": jsonable(reader.meta, allow_nan=True),
        "streams": streams,
        "groups": groups,
        "warnings": signal_health(reader),
    }


def validate_log(reader: LogReader) -> dict[str, Any]:
    """Check a log beyond what opening it checks; raise the first problem found.

    Opening already checked the format, streams, times and signal lengths. This adds the
    result groups: tables have equal-length columns, step groups carry provenance and their
    datasets share the group's ``time`` length where they are time series.

    Returns
    -------
    dict
        Counts of what was checked, and ``warnings``: the frozen and stuck signals (these do
        not make a log invalid).

    Parameters
    ----------
    reader : LogReader
        The open log (opening it validated the format).

    Raises
    ------
    DataError
        One problem, with its place.
    """
    desc = describe_log(reader)
    checked_tables = 0
    for path, group in desc["groups"].items():
        where = f"{reader.display_name}:{path}"
        if path.startswith("/truth"):
            continue
        if "table_columns" in group:
            reader.read_table(path)  # raises on missing columns or unequal lengths
            checked_tables += 1
            continue
        top_level = path.count("/") <= 2 and group["datasets"]
        if top_level and "provenance" not in group and not _parent_has_provenance(desc, path):
            raise DataError("result group has no provenance attributes", where, "was it written by robconf?")
        ds = group["datasets"]
        if "time" in ds:
            n = ds["time"]["shape"][0] if ds["time"]["shape"] else 0
            for name, info in ds.items():
                if name != "time" and info["shape"] and info["shape"][0] != n and not _is_per_component(name):
                    raise DataError(
                        f"dataset has {info['shape'][0]} rows but the group's time has {n}", f"{where}/{name}"
                    )
    return {
        "file": reader.display_name,
        "valid": True,
        "streams": len(desc["streams"]),
        "result_groups": len([g for g in desc["groups"] if not g.startswith("/truth")]),
        "tables": checked_tables,
        "warnings": desc["warnings"],
    }


def _parent_has_provenance(desc: dict[str, Any], path: str) -> bool:
    parent = path.rsplit("/", 1)[0]
    while parent:
        if "provenance" in desc["groups"].get(parent, {}):
            return True
        parent = parent.rsplit("/", 1)[0]
    return False


def _is_per_component(name: str) -> bool:
    # Datasets indexed by component rather than by time (e.g. /confidence/critical).
    return name in {"critical", "components"}
