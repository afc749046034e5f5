"""A study's design: which subject, condition and trial each log is (docs/method.md §12).

From each log's ``/meta`` (``subject``, ``condition`` — or, for simulated logs, ``operator`` —
``trial``, ``scenario``) or from a CSV with one row per log (``file`` first, then ``subject``,
``condition`` and any other columns). The design is checked before any metric is computed:
every log has exactly one row and every row names a log of the study.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..exceptions import DataError, UsageError

if TYPE_CHECKING:  # pragma: no cover
    import pandas

__all__ = ["DESIGN_COLUMNS", "design_from_meta", "read_design", "match_design"]

#: Design columns read from ``/meta`` (``condition`` falls back to ``operator``).
DESIGN_COLUMNS = ("subject", "condition", "trial", "scenario")


def design_from_meta(meta: dict[str, Any]) -> dict[str, Any]:
    """The design columns of one log from its ``/meta`` attributes (None where absent)."""
    row = {c: meta.get(c) for c in DESIGN_COLUMNS}
    if row["condition"] is None:
        row["condition"] = meta.get("operator")  # what robconf simulate writes for the case studies
    return {k: (v.item() if v is not None and hasattr(v, "item") else v) for k, v in row.items()}


def read_design(source: str | os.PathLike | pandas.DataFrame) -> pandas.DataFrame:
    """Read a design table: a CSV file or a DataFrame with a ``file`` column.

    Relative ``file`` entries of a CSV are relative to the CSV's folder.

    Raises
    ------
    DataError
        Unreadable CSV, no ``file`` column, an empty or a duplicated file.
    UsageError
        The CSV does not exist.
    """
    import pandas as pd  # lazy: pandas is heavy

    if isinstance(source, pd.DataFrame):
        frame, base, where = source.copy(), Path.cwd(), "design"
    else:
        where = str(source)
        if not Path(source).is_file():
            raise UsageError("design file not found", where, "give a CSV with columns file, subject, condition")
        try:
            frame = pd.read_csv(source, dtype=str, keep_default_na=False)
        except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
            raise DataError(f"design is not a readable CSV ({' '.join(str(exc).split())[:80]})", where) from None
        base = Path(source).resolve().parent
    if "file" not in frame.columns:
        raise DataError("design has no 'file' column", where, "first row: file,subject,condition,...")
    frame["file"] = frame["file"].astype(str).str.strip()
    if (frame["file"] == "").any():
        raise DataError(f"design row {int((frame['file'] == '').to_numpy().argmax()) + 2} has no file", where)
    frame["_resolved"] = [str((base / f).resolve()) for f in frame["file"]]
    dup = frame["_resolved"][frame["_resolved"].duplicated()]
    if len(dup):
        raise DataError(f"design lists {frame['file'][dup.index[0]]} more than once", where,
                        "one row per log")
    for col in frame.columns:
        if col not in ("file", "_resolved"):
            frame[col] = frame[col].replace("", None)
    return frame


def match_design(paths: list[str], design: pandas.DataFrame) -> pandas.DataFrame:
    """The design rows of the logs, in the order of ``paths``.

    Raises
    ------
    DataError
        A design row names a file that is not one of the logs, or a log has no design row.
    """
    resolved = [str(Path(p).resolve()) for p in paths]
    rows = dict(zip(design["_resolved"], design.index))
    missing = [p for p, r in zip(paths, resolved) if r not in rows]
    if missing:
        more = f" and {len(missing) - 1} more" if len(missing) > 1 else ""
        raise DataError(f"log {missing[0]}{more} not in the design", "design", "add a row for each log")
    extra = sorted(set(rows) - set(resolved))
    if extra:
        names = [design.loc[rows[e], "file"] for e in extra]
        exists = "missing file" if not Path(extra[0]).exists() else "a file not among the logs given"
        more = f" and {len(extra) - 1} more" if len(extra) > 1 else ""
        raise DataError(f"design row for {names[0]}{more}: {exists}", "design",
                        "give every log of the design, or remove its row")
    out = design.loc[[rows[r] for r in resolved]].drop(columns=["file", "_resolved"]).reset_index(drop=True)
    return out
