"""What import sources hold, for ``robconf import --list`` (before choosing what to import)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

from . import ImportOptions, detect_format, plan_source
from .shaping import parse_rows_options

__all__ = ["describe_sources"]


def describe_sources(sources: Sequence[str | os.PathLike], options: ImportOptions | None = None) -> dict[str, Any]:
    """What each source holds, for ``robconf import --list``: MATLAB variables, records,
    fields and shapes; for other formats the streams and signals an import would give.

    Returns
    -------
    dict
        ``{"sources": [{"source", "format", "items": [{"name", "kind", "depth"}]}]}``.
    """
    options = options or ImportOptions()
    out = []
    for src in sources:
        fmt = detect_format(src, options.format)
        if fmt == "mat":
            from .mat import describe_mat

            items = describe_mat(src, time_axis=options.time_axis, time_variable=options.time_field or
                                 options.time_column, dt_field=options.dt_field, rate=options.rate,
                                 rows=parse_rows_options(options.rows)[0])
        else:
            needs_time = fmt in ("csv", "npz", "npy") and options.rate is None and options.time_column is None
            items = []
            for s in plan_source(src, fmt, None, replace(options, rate=1.0) if needs_time else options):
                kind = f"table of {len(s.signals) + 1} columns" if s.table else f"stream of {len(s.signals)} signals"
                # a CSV's sample count is only known once it is read (its plan holds a bound)
                count = f", {s.samples} samples" if s.samples is not None and fmt != "csv" else ""
                items.append({"name": s.name, "kind": kind + count, "depth": 0})
                items += [{"name": sig, "kind": "column" if s.table else "signal" + (
                    f" [{s.units[sig]}]" if s.units.get(sig) else ""), "depth": 1} for sig in s.signals]
        out.append({"source": str(src), "format": fmt, "items": items})
    return {"sources": out}
