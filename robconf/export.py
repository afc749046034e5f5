"""Export one group of a log as CSV or JSON for spreadsheets and statistics packages (docs/method.md §9).

A time-series group (one with a ``time`` dataset: a stream, ``/confidence``, ``/roles``,
``/calibrated/grip`` ...) becomes one row per time step: ``time`` first, then every dataset
with one value per step, a vector dataset expanded as ``name[0]``, ``name[1]`` ... (a matrix
as ``name[i,j]``), the same addresses robconf uses for vector elements. A table (a group
with a ``columns`` attribute, e.g. ``/reactions``, ``/roles/changes``) becomes one row per
entry. Provenance goes in ``#`` header lines (CSV) or a ``provenance`` field (JSON). Missing
values (NaN) are empty cells in CSV and ``null`` in JSON. The output is written atomically.
"""

from __future__ import annotations

import contextlib
import csv
import json
import math
import os
import re
from typing import Any, TextIO

import numpy as np

from .exceptions import DataError, UsageError
from .io import LogReader, check_output_path, open_log
from .io.files import atomic_text

__all__ = ["export_group", "spreadsheet_safe", "PROVENANCE_KEYS", "FORMATS"]

FORMATS = ("csv", "json")
PROVENANCE_KEYS = ("robconf_version", "created", "command", "parameters", "inputs", "task_spec")
_JSON_KEYS = ("command", "parameters", "inputs")
_ROWS_PER_WRITE = 50_000
#: non-time datasets up to this many values are written into the CSV header
_SMALL = 64


# --------------------------------------------------------------------------- reading the group
def _resolve_group(reader: LogReader, group: str) -> str:
    key = group.strip().strip("/")
    if not key:
        raise UsageError("--group is empty", "--group", "e.g. --group confidence")
    groups = [path for path, kind, _ in reader.walk() if kind == "group"]
    if "/" + key in groups:
        return "/" + key
    if key in reader.streams:
        return f"/streams/{key}"
    choices = [g for g in groups if g not in ("/streams", "/meta") and not g.startswith("/truth")]
    raise DataError(
        f"no group {group!r}",
        f"{reader.display_name}",
        "groups: " + ", ".join(g.lstrip("/") for g in choices),
    )


def _provenance(attrs: dict[str, Any], parse: bool) -> dict[str, Any]:
    out = {}
    for key in PROVENANCE_KEYS:
        if key in attrs and attrs[key] is not None:
            value = attrs[key]
            if parse and key in _JSON_KEYS and isinstance(value, str):
                with contextlib.suppress(ValueError):
                    value = json.loads(value)
            out[key] = value
    return out


def _plain_attr(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return [_plain_attr(v) for v in value.tolist()]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float):
        return _json_float(value)
    return value


def _expand(name: str, values: np.ndarray, labels: list[str] | None = None) -> list[tuple[str, np.ndarray]]:
    """A (T, ...) dataset as 1-D columns named like robconf element addresses.

    A (T, n) dataset whose n columns have names (``labels``: the group's ``components`` or
    ``classes``) is named ``phi[manipulability]``; otherwise by index, ``phi[0]``.
    """
    if values.ndim == 1:
        return [(name, values)]
    if values.ndim == 2 and labels is not None and len(labels) == values.shape[1]:
        return [(f"{name}[{label}]", values[:, k]) for k, label in enumerate(labels)]
    inner = values.shape[1:]
    flat = values.reshape(len(values), -1)
    out = []
    for k, idx in enumerate(np.ndindex(*inner)):
        out.append((f"{name}[{','.join(map(str, idx))}]", flat[:, k]))
    return out


def _collect(reader: LogReader, path: str) -> dict[str, Any]:
    """Everything :func:`export_group` writes about one group."""
    gd = reader.read_group(path)
    units = {p.rsplit("/", 1)[1]: info.get("unit") for p, kind, info in reader.walk()
             if kind == "dataset" and p.rsplit("/", 1)[0] == path and info.get("unit")}
    children = [p for p, kind, info in reader.walk() if kind == "group" and p.rsplit("/", 1)[0] == path]
    attrs = {k: _plain_attr(v) for k, v in gd.attrs.items() if k not in PROVENANCE_KEYS and k != "columns"}
    out: dict[str, Any] = {"path": path, "attrs": attrs, "provenance_raw": gd.attrs, "units": units,
                           "tables": {}, "other": {}, "left_out": []}
    for child in children:
        child_attrs = reader.group_attrs(child)
        if "columns" in child_attrs:
            out["tables"][child.rsplit("/", 1)[1]] = reader.read_table(child)
        else:
            out["left_out"].append(f"{child} (a group; export it with --group {child.lstrip('/')})")
    if "columns" in gd.attrs:
        out["kind"] = "table"
        out["columns"] = [(c, np.asarray(v)) for c, v in reader.read_table(path).items()]
        return out
    data = gd.datasets
    if "time" not in data:
        raise DataError(
            "group is neither a time series (no time dataset) nor a table (no columns attribute)",
            f"{reader.display_name}:{path}",
            "export a stream, a result group with time, or a table",
        )
    time = np.asarray(data["time"])
    out["kind"] = "timeseries"
    named = next((gd.attrs[k] for k in ("components", "classes") if k in gd.attrs), None)
    labels = [str(v) for v in np.atleast_1d(named)] if named is not None else None
    columns = [("time", time)]
    for name, values in data.items():
        if name == "time":
            continue
        values = np.asarray(values)
        if values.ndim >= 1 and len(values) == len(time):
            columns.extend(_expand(name, values, labels))
        else:
            out["other"][name] = values
    out["columns"] = columns
    return out


# --------------------------------------------------------------------------- formatting
#: What a spreadsheet reads as the start of a formula (OWASP "CSV injection"), tab and CR included.
_FORMULA_START = ("=", "+", "-", "@", "\t", "\r")
#: Field separators of the spreadsheets' CSV dialects (comma, semicolon in some locales, tab).
_FIELD_SEPARATORS = re.compile(r"([,;\t])")


def spreadsheet_safe(text: str) -> str:
    """A text cell a spreadsheet shows as text: one that would start a formula gets a ``'`` prefix.

    Cells starting with ``= + - @``, a tab or a carriage return are prefixed with a single
    quote (as OWASP advises for CSV injection); a plain number such as ``-1.5`` is left as it is.

    Parameters
    ----------
    text : str
        The cell's text.

    Returns
    -------
    str
        ``text``, or ``text`` with a leading ``'``.
    """
    if not text.startswith(_FORMULA_START):
        return text
    try:
        float(text)
        return text
    except ValueError:
        return "'" + text


def _safe_comment(line: str) -> str:
    """A ``#`` comment line whose every field (between separators) is :func:`spreadsheet_safe`."""
    parts = _FIELD_SEPARATORS.split(line)
    return "".join(p if i % 2 or i == 0 else _safe_field(p) for i, p in enumerate(parts))


def _safe_field(field: str) -> str:
    stripped = field.lstrip(" ")
    return field[:len(field) - len(stripped)] + spreadsheet_safe(stripped)


def _csv_cells(values: np.ndarray) -> list[str]:
    if values.dtype.kind == "f":
        return ["" if v != v else repr(v) for v in values.tolist()]
    if values.dtype.kind == "b":
        return ["1" if v else "0" for v in values.tolist()]
    if values.dtype.kind in "iu":
        return [str(v) for v in values.tolist()]
    return ["" if v is None else spreadsheet_safe(str(v)) for v in values.tolist()]


def _json_float(v: float) -> Any:
    """A float for JSON: NaN (missing) is null, ±Inf the strings ``"Infinity"``/``"-Infinity"``."""
    if math.isfinite(v):
        return v
    if v != v:
        return None
    return "Infinity" if v > 0 else "-Infinity"


def _json_values(values: np.ndarray) -> list[Any]:
    if values.dtype.kind == "f":
        return [_json_float(v) for v in values.tolist()] if values.ndim == 1 else \
            [_json_values(row) for row in values]
    if values.dtype.kind == "O":
        return [None if v is None else str(v) for v in values.tolist()]
    return values.tolist()


def _comment_lines(text: str) -> list[str]:
    return [f"# {line}".rstrip() for line in str(text).splitlines()] or ["#"]


def _write_csv(fh: TextIO, info: dict[str, Any], source: str) -> None:
    prov = _provenance(info["provenance_raw"], parse=False)
    lines = [f"# robconf export of {info['path']} ({info['kind']}) from {source}"]
    for key, value in prov.items():
        if key == "task_spec":
            lines.append("# task_spec:")
            lines.extend("#   " + line for line in str(value).splitlines())
        else:
            lines.extend(_comment_lines(f"{key}: {value}"))
    for key, value in info["attrs"].items():
        shown = value if isinstance(value, str) else json.dumps(value, default=str)
        lines.extend(_comment_lines(f"attr {key}: {shown}"))
    if info["units"]:
        lines.append("# units: " + ", ".join(f"{k}={v}" for k, v in info["units"].items()))
    for name, values in info["other"].items():
        if values.size <= _SMALL:
            lines.extend(_comment_lines(f"{name}: {json.dumps(_plain_attr(values), default=str)}"))
    for line in lines:
        fh.write(_safe_comment(line) + "\n")
    writer = csv.writer(fh, lineterminator="\n")
    names = [spreadsheet_safe(c) for c, _ in info["columns"]]
    writer.writerow(names)
    n = len(info["columns"][0][1]) if info["columns"] else 0
    for start in range(0, n, _ROWS_PER_WRITE):
        stop = min(n, start + _ROWS_PER_WRITE)
        cells = [_csv_cells(values[start:stop]) for _, values in info["columns"]]
        writer.writerows(zip(*cells))


def _table_rows(columns: list[tuple[str, np.ndarray]]) -> list[dict[str, Any]]:
    lists = [(name, _json_values(values)) for name, values in columns]
    n = len(lists[0][1]) if lists else 0
    return [{name: vals[i] for name, vals in lists} for i in range(n)]


def _write_json(fh: TextIO, info: dict[str, Any], source: str) -> None:
    doc: dict[str, Any] = {
        "robconf_export": 1,
        "file": source,
        "group": info["path"],
        "kind": info["kind"],
        "provenance": _provenance(info["provenance_raw"], parse=True),
        "attrs": info["attrs"],
        "units": info["units"],
        "columns": [c for c, _ in info["columns"]],
    }
    if info["kind"] == "table":
        doc["rows"] = _table_rows(info["columns"])
    else:
        doc["data"] = {name: _json_values(values) for name, values in info["columns"]}
    if info["tables"]:
        doc["tables"] = {
            name: {"columns": list(cols), "rows": _table_rows([(c, np.asarray(v)) for c, v in cols.items()])}
            for name, cols in info["tables"].items()
        }
    if info["other"]:
        doc["other"] = {name: _json_values(np.asarray(v)) if np.ndim(v) else _plain_attr(v)
                        for name, v in info["other"].items()}
    json.dump(doc, fh, indent=1, allow_nan=False, default=str)
    fh.write("\n")


# --------------------------------------------------------------------------- entry point
def export_group(log: str | os.PathLike, group: str, dest: str | os.PathLike, *,
                 fmt: str | None = None) -> dict[str, Any]:
    """Write one group of a log as CSV or JSON (``robconf export``).

    Parameters
    ----------
    log : path-like
        The robconf log (``"-"`` reads stdin).
    group : str
        ``confidence``, ``reactions``, ``roles/changes``, ``calibrated/grip``, a stream
        name (``robot``) or ``streams/robot``.
    dest : path-like
        The output file (``"-"`` writes stdout).
    fmt : {"csv", "json"}, optional
        Default: ``json`` for a ``.json`` destination, else ``csv``.

    Returns
    -------
    dict
        Summary: group, kind, format, rows, columns, and what the CSV could not hold.

    Raises
    ------
    UsageError
        Unknown format, output folder missing.
    DataError
        No such group, or a group that is neither a time series nor a table.
    """
    if fmt is None:
        fmt = "json" if str(dest).lower().endswith(".json") else "csv"
    fmt = fmt.lower()
    if fmt not in FORMATS:
        raise UsageError(f"unknown export format {fmt!r}", "--format", "csv or json")
    check_output_path(dest, [log])
    with open_log(log) as reader:
        path = _resolve_group(reader, group)
        info = _collect(reader, path)
        source = reader.display_name
    left_out = list(info["left_out"])
    if fmt == "csv":
        left_out += [f"{info['path']}/{name} (a table; export it with --group {info['path'].lstrip('/')}/{name})"
                     for name in info["tables"]]
        left_out += [f"{info['path']}/{name} (shape {tuple(np.shape(v))}, not one value per time step)"
                     for name, v in info["other"].items() if np.size(v) > _SMALL]
    with atomic_text(dest) as fh:
        (_write_csv if fmt == "csv" else _write_json)(fh, info, source)
    return {
        "file": source,
        "group": info["path"],
        "kind": info["kind"],
        "format": fmt,
        "output": str(dest),
        "rows": int(len(info["columns"][0][1])) if info["columns"] else 0,
        "columns": [c for c, _ in info["columns"]],
        "left_out": left_out,
    }
