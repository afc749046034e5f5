"""What is in a log (``robconf inspect``) and whether it is well-formed (``robconf validate``)."""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from ._json import jsonable
from .exceptions import DataError
from .io import LogReader

__all__ = ["describe_log", "validate_log", "PROVENANCE_ATTRS"]

PROVENANCE_ATTRS = ("robconf_version", "created", "command", "parameters", "inputs")
_BASE_GROUPS = {"streams", "meta"}


def describe_log(reader: LogReader) -> dict[str, Any]:
    """A plain-dict description of a log: meta, streams, result groups with provenance.

    Streams report their sample count, duration and median rate; signals their shape,
    dtype and unit. Result groups report their datasets and provenance attributes.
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
    }


def validate_log(reader: LogReader) -> dict[str, Any]:
    """Check a log beyond what opening it checks; raise the first problem found.

    Opening already checked the format, streams, times and signal lengths. This adds the
    result groups: tables have equal-length columns, step groups carry provenance and their
    datasets share the group's ``time`` length where they are time series.

    Returns
    -------
    dict
        Counts of what was checked.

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
