"""HDF5 files that are not logs: robconf's model and calibration files, and foreign HDF5
files (MATLAB v7.3) read as plain values, all through the guards of :mod:`._guards`."""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import h5py
import numpy as np

from ..exceptions import DataError, ModelError
from ._guards import (
    H5_ERRORS,
    NUMERIC_KINDS,
    attrs_dict,
    check_dataset,
    check_link,
    check_whole_read,
    open_hdf5_file,
    raised_in_h5py,
)
from .reader import LogReader
from .writer import Provenance, ResultWriter, atomic_hdf5

__all__ = ["write_tree_file", "read_tree_file", "H5Node", "read_hdf5_nodes"]

#: Deepest group nesting read from a model or calibration file (robconf writes a few levels).
_MAX_TREE_DEPTH = 32
#: Deepest nesting of groups and followed object references in a foreign file.
_MAX_NODE_DEPTH = 64


# --------------------------------------------------------------------------- model and calibration files
def write_tree_file(
    dest: str | os.PathLike,
    root: str,
    tree: Mapping[str, Any],
    *,
    provenance: Provenance | None = None,
    readers: Sequence[LogReader] = (),
) -> None:
    """Write an HDF5 file that is not a log (model, calibration) atomically.

    ``tree`` is written under group ``root``: an ndarray becomes a dataset, a dict a
    subgroup, a :class:`~robconf.logdata.Table` a table, anything else an attribute.
    Provenance attributes (the reads of ``readers`` among them) are set on ``root``.

    Parameters
    ----------
    dest : path-like
        The new file.
    root : str
        The group holding the content (``"orientation_model"``).
    tree : mapping
        The content.
    provenance : Provenance, optional
        What ``root`` records; None: the running command.
    readers : sequence of LogReader
        The logs the content was computed from.
    """
    readers = list(readers)
    with atomic_hdf5(dest, [r.path for r in readers if r.path is not None]) as h5:
        h5.attrs["robconf_file"] = root.strip("/")
        writer = ResultWriter(h5, provenance or Provenance(), readers)
        writer.write_tree(root, tree)
        writer.finish()


def read_tree_file(path: str | os.PathLike, root: str, what: str) -> dict[str, Any]:
    """Read back a file written by :func:`write_tree_file`: nested dict of arrays and attrs.

    Parameters
    ----------
    path : path-like
        The file.
    root : str
        The group to read.
    what : str
        What the file is, for messages (``"model file"``).

    Returns
    -------
    dict
        Nested dict: datasets as arrays, subgroups as dicts, attributes as values.

    Raises
    ------
    ModelError
        The file is HDF5 but has no group ``root`` (it is not a ``what``), or is damaged.
    """
    root = "/" + root.strip("/")
    with open_hdf5_file(path, what) as h5:
        group = h5.get(root)
        if not isinstance(group, h5py.Group):
            raise ModelError(f"not a robconf {what}", f"{path}:{root}", f"expected group {root}")
        try:
            return _read_tree(group)
        except ModelError as exc:
            exc.where = f"{path}:{exc.where}" if exc.where else str(path)
            raise
        except H5_ERRORS as exc:
            if not raised_in_h5py(exc):
                raise
            raise ModelError(f"{what} cannot be read (truncated or corrupt)", str(path)) from exc


def _read_tree(group: h5py.Group, depth: int = 0) -> dict[str, Any]:
    if depth > _MAX_TREE_DEPTH:
        raise ModelError(f"groups nested more than {_MAX_TREE_DEPTH} deep", group.name)
    out: dict[str, Any] = attrs_dict(group)
    for key in group.keys():
        _model_check(check_link, group, key, f"{group.name}/{key}")
        obj = group.get(key)
        if isinstance(obj, h5py.Group):
            out[key] = _read_tree(obj, depth + 1)
        elif isinstance(obj, h5py.Dataset):
            _model_check(check_whole_read, obj, obj.name)
            if obj.dtype.kind in "SO" and h5py.check_string_dtype(obj.dtype) is not None:
                out[key] = np.array(obj.asstr()[...], dtype=object)
            elif obj.dtype.kind not in NUMERIC_KINDS:
                raise ModelError(f"dataset of unsupported type {obj.dtype}", obj.name)
            else:
                out[key] = obj[...]
    return out


def _model_check(check: Callable[..., None], *args: Any) -> None:
    """Run a guard; its DataError is a ModelError in a model or calibration file."""
    try:
        check(*args)
    except DataError as exc:
        raise ModelError(exc.what, exc.where, exc.hint) from exc


# --------------------------------------------------------------------------- foreign HDF5 files
@dataclass(eq=False)
class H5Node:
    """One object of an HDF5 file as plain values (see :func:`read_hdf5_nodes`).

    Parameters
    ----------
    name : str
        Its absolute path in the file.
    attrs : dict
        Its attributes, decoded (bytes to str, numpy scalars to Python).
    members : dict of str to H5Node, or None
        A group's members (by name); ``None`` for a dataset.
    value : Any
        A dataset's data as h5py reads it (an ndarray, or a numpy scalar). For a dataset of
        object references, an object ndarray of the referenced :class:`H5Node` (``None``
        for a null reference), and ``references`` is true.
    references : bool
        Whether ``value`` holds referenced nodes.
    """

    name: str
    attrs: dict[str, Any]
    members: dict[str, H5Node] | None = None
    value: Any = None
    references: bool = False


#: ``lazy(name, attrs, shape, dtype)``: a value standing for a dataset left in the file, or None to read it
LazyValue = Callable[[str, dict[str, Any], tuple[int, ...], np.dtype], Any]


def read_hdf5_nodes(
    path: str | os.PathLike, what: str, *, hidden: str | None = None, known_hdf5: bool = False,
    lazy: LazyValue | None = None,
) -> dict[str, H5Node]:
    """Read a whole HDF5 file into :class:`H5Node` trees, the root's members by name.

    Every object is read through the guards: external links, external storage, virtual
    datasets, oversized chunks and reads larger than memory are refused; object references
    are followed (each object read once) and a reference cycle is refused.

    Parameters
    ----------
    path : path-like
        The file.
    what : str
        What the file is, for messages ("MATLAB v7.3 file").
    hidden : str, optional
        Members whose name starts with this are not listed (they are still read when a
        reference points to them), e.g. ``"#"`` for MATLAB's ``#refs#``.
    known_hdf5 : bool
        The file says it is HDF5; see :func:`~robconf.io.open_hdf5_file`.
    lazy : callable, optional
        Called with each dataset's name, attributes, shape and dtype before it is read; a
        value other than None becomes the node's value instead of the data (the dataset is
        still checked by the guards), so a caller can read large arrays later in pieces.

    Returns
    -------
    dict of str to H5Node
        The root's members.

    Raises
    ------
    UsageError
        The path does not exist or is not a file.
    DataError
        Not HDF5, damaged, or refused by a guard (naming the object).
    """
    with open_hdf5_file(path, what, known_hdf5=known_hdf5) as h5:
        try:
            return _NodeReader(h5, str(path), hidden, lazy).members(h5, 0)
        except H5_ERRORS as exc:
            if not raised_in_h5py(exc):
                raise
            raise DataError(f"{what} cannot be read (truncated or corrupt)", str(path)) from exc


class _NodeReader:
    def __init__(self, h5: h5py.File, display: str, hidden: str | None, lazy: LazyValue | None = None):
        self._h5 = h5
        self._lazy = lazy
        self._display = display
        self._hidden = hidden
        self._done: dict[str, H5Node] = {}
        self._open: set[str] = set()  # objects being read: a reference to one is a cycle

    def _where(self, name: str) -> str:
        return f"{self._display}:{name}"

    def members(self, group: h5py.Group, depth: int) -> dict[str, H5Node]:
        out = {}
        for key in group.keys():
            if self._hidden and key.startswith(self._hidden):
                continue
            check_link(group, key, self._where(f"{group.name.rstrip('/')}/{key}"))
            obj = group.get(key)
            if isinstance(obj, (h5py.Group, h5py.Dataset)):  # a dangling link or a named type is no data
                out[key] = self.node(obj, depth + 1)
        return out

    def node(self, obj: h5py.Group | h5py.Dataset, depth: int) -> H5Node:
        name = obj.name
        if self._lazy is not None and isinstance(obj, h5py.Dataset) and name not in self._done:
            attrs = attrs_dict(obj)
            value = self._lazy(name, attrs, tuple(obj.shape), obj.dtype)
            if value is not None:
                check_dataset(obj, self._where(name))
                self._done[name] = H5Node(name, attrs, value=value)
        if name in self._done:
            return self._done[name]
        if name in self._open:
            raise DataError("object references form a cycle", self._where(name))
        if depth > _MAX_NODE_DEPTH:
            raise DataError(f"groups and references nested more than {_MAX_NODE_DEPTH} deep", self._where(name))
        self._open.add(name)
        attrs = attrs_dict(obj)
        if isinstance(obj, h5py.Group):
            node = H5Node(name, attrs, members=self.members(obj, depth))
        else:
            check_whole_read(obj, self._where(name))
            data = obj[()]
            if h5py.check_dtype(ref=obj.dtype) is None:
                node = H5Node(name, attrs, value=data)
            else:
                refs = np.asarray(data)
                targets = np.empty(refs.shape, dtype=object)
                # Resolve each distinct target once (by its address): 100,000 references to
                # one object took 20 s when each was resolved on its own.
                keys = np.arange(refs.size).reshape(refs.shape)
                if h5py.check_dtype(ref=obj.dtype) is h5py.Reference and refs.size:
                    keys = np.empty(refs.shape, dtype=np.uint64)
                    obj.id.read(h5py.h5s.ALL, h5py.h5s.ALL, keys, mtype=h5py.h5t.STD_REF_OBJ)
                resolved: dict[int, H5Node | None] = {}
                for idx in np.ndindex(refs.shape):
                    key = int(keys[idx])
                    if key not in resolved:
                        target = self._h5[refs[idx]] if refs[idx] else None
                        is_data = isinstance(target, (h5py.Group, h5py.Dataset))
                        resolved[key] = self.node(target, depth + 1) if is_data else None
                    targets[idx] = resolved[key]
                node = H5Node(name, attrs, value=targets, references=True)
        self._open.discard(name)
        self._done[name] = node
        return node
