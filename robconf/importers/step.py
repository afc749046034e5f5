"""``robconf import`` as a pipeline step (docs/method.md §9, §10): :class:`Import` has the
shape of every other step (parameters stored by the constructor, checked by ``check()``), so
``robconf batch`` runs it like the others; unlike them it reads a lab file, not a log."""

from __future__ import annotations

import os
from typing import Any, ClassVar

from .._params import Interval, Options
from ..base import Result, Step
from ..exceptions import UsageError

__all__ = ["Import", "ImportResult"]


class ImportResult(Result):
    """What an import gave: its summary (streams, samples, durations, what was skipped) and,
    for :meth:`Import.compute`, the imported :class:`~robconf.Log` in memory (``log``)."""

    group: ClassVar[str] = "streams"

    def __init__(self, summary: dict[str, Any], parameters: dict[str, Any], log: Any = None):
        self._summary = summary
        self.parameters = parameters
        self.log = log

    @property
    def replaces(self) -> list[str]:
        return []  # the streams are the log itself, written by the import

    def groups(self) -> dict[str, Any]:
        return {}

    def summary(self) -> dict[str, Any]:
        return self._summary


class Import(Step):
    """Import a lab recording (``robconf import``); the parameters are the fields of
    :class:`~robconf.importers.ImportOptions`, named the same.

    ``compute(path)`` imports into memory (``result.log``, as :func:`robconf.read_file` for
    one record); ``run(path, output)`` writes the log atomically, block by block (what
    ``robconf batch`` runs for an ``import`` step).
    """

    name: ClassVar[str] = "import"
    group: ClassVar[str] = "streams"
    # the types here; the values (ranges, names, row cuts) are checked by the importer's own
    # option checks in _check(), which name the option and the offending text
    _parameter_constraints: ClassVar[dict[str, list[Any]]] = {
        "streams": ["string_list", None],
        "time_column": ["string", None],
        "rate": [Interval(float, 0, None, closed="neither"), None],
        "record": [Interval(int, 0, None, closed="left"), None],
        "time_axis": [Options("auto", "rows", "columns")],
        "time_field": ["string", None],
        "dt_field": ["string", None],
        "rows": ["string_list", "string", None],
        "rename": ["mapping", None],
        "topics": ["string_list", None],
        "units": ["mapping", None],
        "scale": ["mapping", None],
        "meta": ["mapping", None],
        "format": ["string", None],
        "synchronize_clocks": ["boolean"],
        "dejitter_timestamps": ["boolean"],
    }

    def __init__(self, streams: list[str] | None = None, time_column: str | None = None, rate: float | None = None,
                 record: int | None = None, time_axis: str = "auto", time_field: str | None = None,
                 dt_field: str | None = None, rows: list[str] | str | None = None,
                 rename: dict[str, str] | None = None, topics: list[str] | None = None,
                 units: dict[str, str] | None = None, scale: dict[str, float] | None = None,
                 meta: dict[str, Any] | None = None, format: str | None = None,  # noqa: A002 - the option's name
                 synchronize_clocks: bool = True, dejitter_timestamps: bool = True):
        self.streams = streams
        self.time_column = time_column
        self.rate = rate
        self.record = record
        self.time_axis = time_axis
        self.time_field = time_field
        self.dt_field = dt_field
        self.rows = rows
        self.rename = rename
        self.topics = topics
        self.units = units
        self.scale = scale
        self.meta = meta
        self.format = format
        self.synchronize_clocks = synchronize_clocks
        self.dejitter_timestamps = dejitter_timestamps

    def options(self) -> Any:
        """The parameters as :class:`~robconf.importers.ImportOptions`."""
        from .reading import import_options

        return import_options({k: v for k, v in self.get_params().items() if v is not None})

    def _check(self) -> None:
        from . import _check_options
        from .shaping import parse_rename, parse_rows_options, parse_streams

        options = self.options()
        names, _cuts = parse_streams(options.streams)
        parse_rows_options(options.rows)
        parse_rename(options.rename)
        _check_options(options, names, max(1, len(names)))
        if options.format is not None:
            from . import FORMATS

            if options.format not in FORMATS:
                raise UsageError(f"unknown import format {options.format!r}", "format", "one of: " + ", ".join(FORMATS))

    def compute(self, log: Any, *, verbose: Any = None) -> ImportResult:
        """Import the lab file ``log`` (a path) into memory: ``result.log``."""
        from .._logging import use_log_level
        from .reading import read_file

        with use_log_level(verbose):
            self.check()
            options = self.options()
            imported = read_file(_source(log), **{k: v for k, v in self.get_params().items() if v is not None})
            if isinstance(imported, list):
                raise UsageError(f"the file holds {len(imported)} records", str(log),
                                 "give record=i, or use robconf.read_file for one Log per record")
            return ImportResult({"streams": imported.streams}, options.as_parameters(), imported)

    def _compute(self, log: Any) -> ImportResult:
        raise UsageError("the import step reads a lab file, not a robconf log", "import",
                         "use Import().compute(path) or Import().run(path, output)")

    def run(self, log: Any, output: str | os.PathLike | None, *, in_place: bool = False,
            plot: str | os.PathLike | None = None, verbose: Any = None) -> ImportResult:
        """Import the lab file ``log`` into the log ``output``, atomically, with provenance."""
        from .._logging import use_log_level
        from . import import_sources

        if output is None or in_place or plot is not None:
            raise UsageError("the import step writes a new log and draws no figure", "import",
                             "give an output file, without in_place or plot")
        with use_log_level(verbose):
            self.check()
            options = self.options()
            summary = import_sources([_source(log)], output, options)
        return ImportResult(summary, options.as_parameters())


def _source(log: Any) -> str | os.PathLike:
    if not isinstance(log, (str, os.PathLike)):
        raise UsageError(f"the import step reads a lab file path, got {type(log).__name__}", "import")
    return log
