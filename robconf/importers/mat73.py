"""MATLAB v7.3 .mat files (HDF5 in MATLAB's layout) as plain Python values.

The file is read through robconf's HDF5 node reader (:func:`robconf.io.read_hdf5_nodes`), so
the same guards as for a log apply (no external links or storage, no chunk bombs, reads
bounded by memory); this module interprets MATLAB's conventions on the values read. Numeric
arrays larger than :data:`LAZY_BYTES` are not read here: they stay in the file as
:class:`LazyArray` and are read piece by piece along time while the log is written, so a
file larger than memory imports with bounded memory (docs/method.md §9).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import DataError
from ..io import H5Node

__all__ = ["read_mat73", "LazyArray", "LAZY_BYTES"]

#: numeric datasets above this many bytes stay in the file (:class:`LazyArray`)
LAZY_BYTES = 8 * 1024 * 1024
#: bytes read from a lazy array at a time (one piece of time, all its channels)
PIECE_BYTES = 32 * 1024 * 1024


class LazyArray:
    """A numeric MATLAB array left in a v7.3 file, in MATLAB's shape; read in pieces.

    HDF5 holds MATLAB's arrays with the axes reversed (column-major), so MATLAB's axis ``k``
    is the dataset's axis ``ndim - 1 - k``.
    """

    def __init__(self, path: str, dataset: str, h5_shape: tuple[int, ...], dtype: np.dtype, logical: bool):
        self.path = path
        self.dataset = dataset
        self.shape = tuple(reversed(h5_shape))
        self.dtype = np.dtype(bool) if logical else np.dtype(dtype)
        self._logical = logical

    @property
    def ndim(self) -> int:
        return len(self.shape)

    @property
    def size(self) -> int:
        return int(np.prod(self.shape, dtype=np.int64))

    def __len__(self) -> int:
        return self.shape[0]

    def read(self, axis: int, start: int, stop: int, h5: Any = None) -> np.ndarray:
        """Elements ``start:stop`` along MATLAB axis ``axis``, that axis first (samples first)."""
        from ..io._guards import open_hdf5_file

        h5_axis = self.ndim - 1 - axis
        index = tuple(slice(start, stop) if i == h5_axis else slice(None) for i in range(self.ndim))
        if h5 is None:
            with open_hdf5_file(self.path, "MATLAB v7.3 file", known_hdf5=True) as f:
                part = f[self.dataset][index]
        else:
            part = h5[self.dataset][index]
        part = np.moveaxis(np.asarray(part).T, axis, 0)
        return part.astype(bool) if self._logical else part

    def piece_rows(self, axis: int) -> int:
        """How many elements along ``axis`` one piece holds (:data:`PIECE_BYTES`)."""
        per = max(1, self.size // max(1, self.shape[axis])) * self.dtype.itemsize
        return max(1, PIECE_BYTES // per)

    def __array__(self, dtype: Any = None, copy: Any = None) -> np.ndarray:
        from ..io._guards import check_read_size

        check_read_size(self.size * self.dtype.itemsize, f"{self.path}:{self.dataset}", "MATLAB variable")
        whole = self.read(0, 0, self.shape[0]) if self.ndim else np.empty(0)
        return whole if dtype is None else whole.astype(dtype)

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
    from ..io import read_hdf5_nodes

    def lazy(name: str, attrs: dict[str, Any], shape: tuple[int, ...], dtype: np.dtype) -> LazyArray | None:
        cls = attrs.get("MATLAB_class")
        cls = cls.decode() if isinstance(cls, bytes) else cls
        big = (dtype.kind in "iufb" and cls in _NUMERIC and not attrs.get("MATLAB_empty", 0) and len(shape) >= 1
               and int(np.prod(shape, dtype=np.int64)) * dtype.itemsize > LAZY_BYTES)
        return LazyArray(str(path), name, shape, dtype, cls == "logical") if big else None

    path = Path(path)
    nodes = read_hdf5_nodes(path, "MATLAB v7.3 file", hidden="#", known_hdf5=True, lazy=lazy)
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
        if isinstance(node.value, LazyArray):
            return node.value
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
