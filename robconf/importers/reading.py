"""Import into memory (``robconf.read_file``): a lab file as a :class:`~robconf.Log`, with the
options of ``robconf import`` and no file written (docs/method.md §9, §10)."""

from __future__ import annotations

import dataclasses
import os
from typing import Any

from ..exceptions import UsageError
from . import ImportOptions, _import_provenance, detect_format, fill_import, plan_import

__all__ = ["read_file", "import_options"]


def import_options(options: dict[str, Any]) -> ImportOptions:
    """:class:`ImportOptions` from keyword arguments named as its fields (a string given for
    a list field is a list of one).

    Raises
    ------
    UsageError
        A keyword that is not an option.
    """
    fields = {f.name: f for f in dataclasses.fields(ImportOptions)}
    unknown = sorted(set(options) - set(fields))
    if unknown:
        raise UsageError(f"unknown import option {unknown[0]!r}", "read_file", "options: " + ", ".join(fields))
    given = dict(options)
    for key in ("streams", "topics"):
        if isinstance(given.get(key), str):
            given[key] = [given[key]]
    return ImportOptions(**given)


def read_file(path: str | os.PathLike, **options: Any) -> Any:
    """Import a lab recording (CSV, MATLAB .mat, XDF, .npz/.npy, ROS bag) into memory.

    Parameters
    ----------
    path : path-like
        The file (or ROS 2 bag folder).
    **options
        The options of ``robconf import``, named as the fields of
        :class:`~robconf.importers.ImportOptions`: ``rate=100``, ``record=2``,
        ``streams=["robot"]``, ``rows=["X:pos=0:3,F=7:10"]``, ``rename={"labels": "state"}``,
        ``units={"F": "N"}``, ``scale={"Fz": -1}``, ``meta={"subject": "s04"}`` ...

    Returns
    -------
    Log or list of Log
        One :class:`~robconf.Log` (in memory, with the provenance an imported file gets).
        A MATLAB file holding several records (a struct or cell array) imported without
        ``record`` gives a list, one Log per record in order, as ``robconf import -o
        'name_{record}.h5'`` gives one file per record.

    Raises
    ------
    UsageError, ParameterError
        An unknown option, or options that do not fit the file (naming the option).
    DataError
        A file that cannot be read, or bad data in it.

    Examples
    --------
    >>> log = robconf.read_file("demo.csv", rate=100.0, units={"F": "N"})  # doctest: +SKIP
    >>> logs = robconf.read_file("demos.mat", rows=["X:pos=0:3,F=7:10"])   # doctest: +SKIP
    """
    from ..io import MemoryOutput
    from ..log import Log
    from .mat import record_count

    opts = import_options(options)
    if opts.record is None and detect_format(path, opts.format) == "mat":
        count = record_count(path)
        if count is not None and count > 1:
            return [read_file(path, **{**options, "record": i}) for i in range(count)]
    planned = plan_import([path], opts)
    prov, records = _import_provenance(opts, None)
    out = MemoryOutput(None, provenance=prov, name=str(path))
    fill_import(out.writer, planned, opts, records)
    return Log(out.reader())
