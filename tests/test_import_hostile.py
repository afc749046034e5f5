"""Hostile inputs of the newer readers (issue 26, items 8 and 9): exit 3 with one error line,
never an internal error, and no output file."""

from __future__ import annotations

import io
import zipfile

import numpy as np
import pytest
from test_import_csv import one_line_error
from test_import_xdf import write_xdf


def _npy(array: np.ndarray, shape_text: bytes | None = None) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array(buf, array)
    data = buf.getvalue()
    if shape_text is not None:  # forge the header's shape, keeping its length (the header is padded)
        old = repr(array.shape).encode()
        data = data.replace(old, shape_text + b" " * (len(old) - len(shape_text)), 1)
    return data


def _npz(path, members: dict[str, bytes]):
    with zipfile.ZipFile(path, "w") as zf:
        for name, data in members.items():
            zf.writestr(name + ".npy", data)
    return path


@pytest.mark.parametrize("members, start", [
    ({"time": _npy(np.arange(10.0)), "x": _npy(np.zeros((10, 0)))}, "array x has shape (10, 0)"),
    ({"x": _npy(np.zeros((10, 0)))}, "array x has shape (10, 0)"),
    ({"time": _npy(np.arange(100.0)), "x": _npy(np.zeros((100, 2)), b"(100, -1)")}, "array x declares shape"),
    ({"time": _npy(np.arange(100.0)), "x": _npy(np.zeros((100, 2)), b"(100,-1)")}, "array x declares shape"),
])
def test_npz_with_empty_or_negative_shapes_is_exit_3(cli, tmp_path, members, start):
    path = _npz(tmp_path / "bad.npz", members)
    out = tmp_path / "o.h5"
    args = ["import", path, "-o", out] + ([] if "time" in members else ["--rate", "10"])
    one_line_error(cli(*args), 3, start)
    assert not out.exists()


@pytest.mark.parametrize("marker", ["sta\x00rt", "\x00", "a\x00\x00b"])
def test_xdf_marker_holding_nul_is_exit_3(cli, tmp_path, marker):
    t = 10 + np.arange(20) / 10
    path = write_xdf(tmp_path / "nul.xdf", [
        {"name": "Force", "format": "double64", "rate": 10, "times": t, "values": np.ones((20, 2))},
        {"name": "Markers", "format": "string", "times": [10.2, 10.5], "values": ["ok", marker]},
    ])
    out = tmp_path / "o.h5"
    line = one_line_error(cli("import", path, "-o", out), 3, "marker 1 of stream 'Markers' holds a NUL character")
    assert "\x00" not in line
    assert not out.exists()
