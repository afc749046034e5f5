"""Reading and writing robconf logs (format version 1, docs/method.md §1) and robconf's other HDF5 files.

This package is the only place that imports h5py. Reading validates the layout and raises
one :class:`~robconf.exceptions.DataError` per problem, naming the file and dataset; every
read goes through the file-safety guards (:mod:`._guards`). Writing is atomic: a result is
written to a temporary file beside the destination and renamed over it only when complete,
so an interrupted run leaves the old file or the new one, never half.

Modules: :mod:`.reader` (:func:`open_log`, :class:`LogReader`), :mod:`.writer`
(:func:`write_result`, :func:`write_log`, :class:`MemoryOutput`), :mod:`.trees` (model and
calibration files, foreign HDF5 files as plain values).
"""

from __future__ import annotations

from ._guards import MAX_CHUNK_BYTES, open_hdf5_file
from .reader import CHUNK_BYTES, FORMAT_NAME, FORMAT_VERSION, GroupData, LogReader, SignalInfo, open_log
from .trees import H5Node, read_hdf5_nodes, read_tree_file, write_tree_file
from .writer import (
    Appender,
    MemoryOutput,
    Provenance,
    ResultWriter,
    check_output_path,
    memory_log,
    write_log,
    write_result,
)

__all__ = [
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "CHUNK_BYTES",
    "MAX_CHUNK_BYTES",
    "SignalInfo",
    "GroupData",
    "Provenance",
    "LogReader",
    "ResultWriter",
    "Appender",
    "open_log",
    "write_result",
    "write_log",
    "memory_log",
    "MemoryOutput",
    "check_output_path",
    "open_hdf5_file",
    "write_tree_file",
    "read_tree_file",
    "H5Node",
    "read_hdf5_nodes",
]
