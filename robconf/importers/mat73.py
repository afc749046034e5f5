"""MATLAB v7.3 .mat files (HDF5 in MATLAB's layout) as plain Python values.

The file is read through :func:`robconf.io.read_hdf5_nodes`, so the same guards as for a
log apply (no external links or storage, no chunk bombs, reads bounded by memory); this
module only interprets MATLAB's conventions on the values read.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import DataError
from ..io import H5Node, read_hdf5_nodes

__all__ = ["read_mat73"]

_NUMERIC = {
    "double", "single", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64", "logical",
}
_MAX_CODE_POINT = 0x10FFFF


def read_mat73(path: str | os.PathLike) -> dict[str, Any]:
    """Read a MATLAB v7.3 .mat file (HDF5) into plain Python values, in MATLAB's layout.

    MATLAB writes arrays column-major, so HDF5 holds them with the axes reversed; they are
    transposed back here, so a MATLAB 3xT matrix comes back with shape (3, T).

    Returns
    -------
    dict
        Variable name -> value: a numeric ndarray in MATLAB's shape (``logical`` as bool),
        ``str`` for a char array, ``dict`` for a scalar struct (field -> value), ``list`` of
        such dicts for a struct array (MATLAB's linear order), an object ndarray of values
        for a cell array, and ``None`` for what robconf does not read (sparse matrices,
        function handles, class objects).

    Raises
    ------
    DataError
        The file is not HDF5, cannot be read, or breaks MATLAB's layout.
    """
    path = Path(path)
    nodes = read_hdf5_nodes(path, "MATLAB v7.3 file", hidden="#", known_hdf5=True)
    return _Interpreter(str(path)).variables(nodes)


class _Interpreter:
    """MATLAB's meaning of the nodes; each node is interpreted once (references may share)."""

    def __init__(self, path: str):
        self._path = path
        self._seen: dict[int, Any] = {}

    def variables(self, nodes: dict[str, H5Node]) -> dict[str, Any]:
        return {name: self.value(node) for name, node in nodes.items()}

    def value(self, node: H5Node | None) -> Any:
        if node is None:  # a null reference
            return None
        if id(node) not in self._seen:
            self._seen[id(node)] = self._interpret(node)
        return self._seen[id(node)]

    def _fail(self, what: str, node: H5Node) -> DataError:
        return DataError(what, f"{self._path}:{node.name}", "not a MATLAB v7.3 layout")

    def _interpret(self, node: H5Node) -> Any:
        cls = node.attrs.get("MATLAB_class")
        if node.members is not None:
            if "MATLAB_sparse" in node.attrs or cls not in (None, "struct"):
                return None
            return self._struct(node)
        if node.attrs.get("MATLAB_empty", 0):
            return self._empty(node, cls)
        if node.references:  # a cell array
            cells = node.value.T
            out = np.empty(cells.shape, dtype=object)
            for idx in np.ndindex(cells.shape):
                out[idx] = self.value(cells[idx])
            return out
        if cls == "char":
            return self._chars(node)
        if cls is not None and cls not in _NUMERIC:
            return None
        arr = np.asarray(node.value)
        if arr.dtype.names and {"real", "imag"} <= set(arr.dtype.names):
            if arr.dtype["real"].kind not in "iuf" or arr.dtype["imag"].kind not in "iuf":
                return None
            arr = arr["real"] + 1j * arr["imag"]
        if arr.dtype.kind not in "iufbc":
            return None
        arr = arr.T
        return arr.astype(bool) if cls == "logical" else arr

    def _struct(self, node: H5Node) -> Any:
        members = node.members or {}
        # A struct array stores, per field, an array of references without MATLAB_class.
        is_array = bool(members) and all(
            m.references and "MATLAB_class" not in m.attrs for m in members.values()
        )
        if not is_array:
            return {k: self.value(m) for k, m in members.items()}
        refs = {k: m.value.T.ravel(order="F") for k, m in members.items()}
        counts = {len(r) for r in refs.values()}
        if len(counts) > 1:
            raise self._fail(f"struct array fields differ in length ({sorted(counts)})", node)
        return [{k: self.value(refs[k][i]) for k in members} for i in range(counts.pop())]

    def _empty(self, node: H5Node, cls: Any) -> Any:
        if cls == "char":
            return ""
        dims = np.asarray(node.value).ravel()
        if dims.dtype.kind not in "iu" or (dims < 0).any():
            raise self._fail("empty array with invalid dimensions", node)
        shape = tuple(int(d) for d in dims) or (0, 0)
        if 0 not in shape:
            raise self._fail(f"empty array declares dimensions {shape}", node)
        return np.zeros(shape, dtype=bool if cls == "logical" else np.float64)

    def _chars(self, node: H5Node) -> str | None:
        codes = np.asarray(node.value).T
        if codes.dtype.kind not in "iu":
            return None
        if codes.size and (codes.min() < 0 or codes.max() > _MAX_CODE_POINT):
            raise self._fail("char array holds codes that are not characters", node)
        return "".join(chr(int(c)) for c in codes.ravel())
