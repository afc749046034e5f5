"""Records in MATLAB files: struct arrays, cell arrays of structs or matrices, named rows.

Lab pipelines save several recordings in one .mat file as a struct array (``s(i).F``), a
cell array with one struct per cell (``demos{i}.F``) or a cell array of matrices whose rows
are channels (``demos{i}(1:3, :)``). Each element is a *record*; one record is imported at a
time (``record``), and ``rows`` names the rows of a matrix record (``x,y,z`` one signal per
row, ``pos=0:3,F=6:9`` a vector signal per range, 0-based, end excluded).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..exceptions import DataError, ParameterError

__all__ = [
    "RowName", "parse_rows", "valid_name", "records_of", "record_arrays", "pick_record", "check_cells", "split_rows",
    "kind_of",
]


@dataclass(frozen=True)
class RowName:
    """One entry of ``rows``: a signal name and the rows ``start:stop`` it takes."""

    name: str
    start: int
    stop: int
    #: True for a range (``pos=0:3``, a vector signal even of one row), False for a plain name
    vector: bool


def parse_rows(text: str | None) -> list[RowName]:
    """``"x,y,z"`` or ``"pos=0:3,F=6:9,Fz=8"`` -> the row names (empty for None).

    Ranges are read by :func:`robconf._util.parse_range` (0-based, end excluded), the one
    range syntax of robconf.

    Raises
    ------
    ParameterError
        A malformed item, an empty range, a name given twice or overlapping ranges.
    """
    from .._util import parse_range
    from ..exceptions import UsageError

    if text is None:
        return []
    out: list[RowName] = []
    for position, item in enumerate(part.strip() for part in text.split(",")):
        name, sep, span = (s.strip() for s in item.partition("="))
        if not valid_name(name):
            raise ParameterError("rows", "comma-separated signal names, e.g. x,y,z or pos=0:3,F=6:9 "
                                 "(letters, digits, '_', '-', '.')", text)
        if not sep:
            out.append(RowName(name, position, position + 1, False))
            continue
        if span.isdigit():
            out.append(RowName(name, int(span), int(span) + 1, False))
            continue
        try:
            start, stop = parse_range(span)
        except UsageError:
            raise ParameterError("rows", f"NAME=START:STOP with STOP > START (0-based, STOP excluded) for {name}",
                                 text) from None
        out.append(RowName(name, start, stop, True))
    names = [r.name for r in out]
    if len(set(names)) != len(names):
        raise ParameterError("rows", "distinct names", text)
    taken = sorted((r.start, r.stop) for r in out)
    if any(b[0] < a[1] for a, b in zip(taken, taken[1:])):
        raise ParameterError("rows", "ranges that do not overlap", text)
    return out


#: a name the user gives for a stream or signal: a valid HDF5 name and robconf address part
_NAME = re.compile(r"^[\w.\-]+$")


def valid_name(text: str) -> bool:
    """Whether ``text`` can name a stream or signal (letters, digits, ``_``, ``-``, ``.``)."""
    return bool(_NAME.match(text)) and text not in (".", "..")


def _cell_items(value: np.ndarray) -> list[Any]:
    return list(value.ravel(order="F"))


def _is_numeric(value: Any) -> bool:
    from .mat73 import LazyArray

    return isinstance(value, (np.ndarray, LazyArray)) and value.dtype.kind in "iufb" and value.size > 1


def records_of(value: Any) -> list[Any] | None:
    """The elements of a struct array, or of a cell array of structs or of numeric matrices."""
    if isinstance(value, list):
        return value
    if isinstance(value, np.ndarray) and value.dtype == object and value.size:
        items = _cell_items(value)
        if all(isinstance(v, dict) for v in items) or all(_is_numeric(v) for v in items):
            return items
    return None


def kind_of(value: Any) -> str:
    """What a MATLAB value is, in a few words (for listings and messages)."""
    if isinstance(value, list):
        return f"struct array of {len(value)} records"
    if isinstance(value, dict):
        return f"struct ({len(value)} fields)"
    if isinstance(value, str):
        return "text"
    if value is None:
        return "a MATLAB type robconf does not read"
    shape = "x".join(map(str, value.shape))
    if value.dtype != object:
        return f"{value.dtype} {shape}"
    items = _cell_items(value)
    if items and all(isinstance(v, str) for v in items):
        return f"cell array of {len(items)} strings (text, not records)"
    if records_of(value) is not None:
        what = "structs" if isinstance(items[0], dict) else "matrices"
        return f"cell array of {len(items)} {what} (records)"
    return f"cell array {shape} of mixed contents"


def record_arrays(tree: dict[str, Any]) -> dict[str, list[Any]]:
    """Dotted name -> records of every struct or cell array of records in a file's tree
    (a struct array's records are the list itself, a cell array's a new list)."""
    arrays: dict[str, list[Any]] = {}

    def find(value: Any, name: str) -> None:
        items = records_of(value) if name else None
        if items is not None:
            arrays[name] = value if isinstance(value, list) else items
            if isinstance(items[0], dict):
                for field, sub in items[0].items():
                    find(sub, f"{name}.{field}")
        elif isinstance(value, dict):
            for field, sub in value.items():
                find(sub, f"{name}.{field}" if name else field)

    find(tree, "")
    return arrays


def pick_record(tree: dict[str, Any], record: int) -> tuple[dict[str, Any], set[str]]:
    """The tree with every record array replaced by its element ``record``, and the dotted
    names of the matrices that came from cell arrays of matrices (what ``rows`` names)."""
    matrices: set[str] = set()

    def pick(value: Any, name: str) -> Any:
        items = records_of(value) if name else None
        if items is not None:
            value = items[record]
            if not isinstance(value, (dict, list)):  # a matrix (in memory or still in a v7.3 file)
                matrices.add(name)
        if isinstance(value, dict):
            return {k: pick(v, f"{name}.{k}" if name else k) for k, v in value.items()}
        return value

    return pick(tree, ""), matrices


def check_cells(arrays: dict[str, list[Any]], where: str) -> None:
    """Refuse a cell array of matrices whose cells have different numbers of rows and columns
    (a ragged matrix: no one layout of channels fits every record)."""
    for name, items in arrays.items():
        if not isinstance(items[0], np.ndarray):
            continue
        shapes = [v.shape for v in items]
        if any(len(s) != 2 for s in shapes):
            raise DataError(f"cell array {name} holds arrays of more than 2 dimensions", where,
                            "robconf reads cells of rows x samples matrices")
        if len({s[0] for s in shapes}) > 1 and len({s[1] for s in shapes}) > 1:
            first = next(i for i, s in enumerate(shapes) if s[0] != shapes[0][0])
            raise DataError(
                f"cell array {name} is ragged: cell 0 is {shapes[0][0]}x{shapes[0][1]}, "
                f"cell {first} is {shapes[first][0]}x{shapes[first][1]}",
                where,
                "every cell needs the same channels (rows) in the same order",
            )


def split_rows(matrix: np.ndarray, rows: list[RowName], name: str, where: str,
               time_axis: str) -> tuple[dict[str, np.ndarray], list[str]]:
    """The named rows of ``matrix`` as signals (samples first: (T,) or (T, k)), and notes.

    Plain names name every row (their count must be the number of rows); ranges pick rows.
    When the plain names match the columns and not the rows (a T x k matrix), or the
    samples run along rows (``time_axis="rows"``), the columns are named instead.

    Raises
    ------
    ParameterError
        The names do not match the matrix (count, or a range beyond its rows).
    """
    if matrix.ndim != 2:
        raise DataError(f"{name} is not a matrix (shape {matrix.shape})", where)
    plain = not any(r.vector or r.start != i for i, r in enumerate(rows))
    axis = 1 if time_axis == "rows" else 0
    if plain and matrix.shape[axis] != len(rows) and matrix.shape[1 - axis] == len(rows) and time_axis == "auto":
        axis = 1
    notes = []
    if axis == 1:
        matrix = matrix.T
        notes.append(f"rows names the columns of {name} (samples along its rows)")
    count = matrix.shape[0]
    shape = "x".join(map(str, matrix.shape if axis == 0 else matrix.T.shape))
    if plain and len(rows) != count:
        raise ParameterError("rows", f"{count} names, one per row of {name} ({shape})", ",".join(r.name for r in rows))
    beyond = [r for r in rows if r.stop > count]
    if beyond:
        raise ParameterError("rows", f"ranges within the {count} rows of {name} ({shape}), 0-based",
                             f"{beyond[0].name}={beyond[0].start}:{beyond[0].stop}")
    unnamed = count - sum(r.stop - r.start for r in rows)
    if unnamed:
        notes.append(f"{unnamed} of the {count} rows of {name} are not named, so not imported")
    out = {r.name: (matrix[r.start:r.stop].T if r.vector else matrix[r.start]) for r in rows}
    return out, notes
