"""robconf import of MATLAB .mat files: v4, v5 (SciPy) and v7.3 (HDF5 in MATLAB's layout)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.io

from robconf.importers import ImportOptions, import_sources
from robconf.io import open_log


def write_mat73(path: Path, variables: dict) -> Path:
    """A v7.3 .mat as MATLAB writes it: a 512-byte user block with the text header, arrays
    stored transposed (column-major), MATLAB_class attributes, chars as uint16, a struct
    as a group, a struct array as one array of object references per field into #refs#,
    a cell array (a tuple here) as an array of object references into #refs#."""
    import h5py

    def mark(obj, cls):
        obj.attrs["MATLAB_class"] = np.bytes_(cls)

    with h5py.File(path, "w", userblock_size=512) as h5:
        refs = h5.create_group("#refs#")
        count = [0]

        def put(group, name, value):
            if isinstance(value, dict):
                g = group.create_group(name)
                mark(g, "struct")
                for k, v in value.items():
                    put(g, k, v)
                return g
            if isinstance(value, list):  # a 1xN struct array
                g = group.create_group(name)
                mark(g, "struct")
                for field in value[0]:
                    targets = []
                    for element in value:
                        count[0] += 1
                        targets.append(put(refs, f"e{count[0]}", element[field]).ref)
                    g.create_dataset(field, data=np.array(targets, dtype=h5py.ref_dtype).reshape(len(value), 1))
                return g
            if isinstance(value, tuple):  # a 1xN cell array: references into #refs#
                targets = []
                for element in value:
                    count[0] += 1
                    targets.append(put(refs, f"c{count[0]}", element).ref)
                ds = group.create_dataset(name, data=np.array(targets, dtype=h5py.ref_dtype).reshape(len(value), 1))
                mark(ds, "cell")
                return ds
            if isinstance(value, str):
                ds = group.create_dataset(name, data=np.array([[ord(c)] for c in value], dtype=np.uint16))
                mark(ds, "char")
                ds.attrs["MATLAB_int_decode"] = np.int32(2)
                return ds
            arr = np.asarray(value)
            arr = arr.reshape(1, -1) if arr.ndim == 1 else arr.reshape(1, 1) if arr.ndim == 0 else arr
            cls = {"float64": "double", "float32": "single", "bool": "logical"}.get(str(arr.dtype), str(arr.dtype))
            ds = group.create_dataset(name, data=(arr.astype(np.uint8) if arr.dtype == bool else arr).T)
            mark(ds, cls)
            return ds

        for key, value in variables.items():
            put(h5, key, value)
    with open(path, "r+b") as fh:
        fh.write(b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: Sun Dec 13 03:00:00 2026 HDF5 schema 1.00 .".ljust(116))
    return path


def records(n=3, seed=0):
    rng = np.random.default_rng(seed)
    return [{"pos": rng.normal(size=(3, 20 + 5 * i)), "vel": rng.normal(size=(3, 20 + 5 * i)),
             "F": rng.normal(size=(3, 20 + 5 * i))} for i in range(n)]


def struct_array(recs):
    arr = np.empty((1, len(recs)), dtype=[("pos", "O"), ("vel", "O"), ("F", "O")])
    for i, r in enumerate(recs):
        arr[0, i] = (r["pos"], r["vel"], r["F"])
    return arr


@pytest.fixture(params=["v5", "v73"])
def panda_like(request, tmp_path):
    recs = records()
    path = tmp_path / f"symbols_{request.param}.mat"
    if request.param == "v5":
        scipy.io.savemat(path, {"symbol_data": struct_array(recs)})
    else:
        write_mat73(path, {"symbol_data": recs})
    return path, recs


def test_each_record_of_a_struct_array_becomes_a_log(cli, tmp_path, panda_like):
    path, recs = panda_like
    for i, rec in enumerate(recs):
        out = tmp_path / f"rec{i}.h5"
        result = cli("import", path, "--record", i, "--rate", "1000", "--time-axis", "columns", "--stream", "robot",
                     "--unit", "F=N", "-o", out)
        assert result.exit_code == 0, result.output
        with open_log(out) as log:
            T = rec["pos"].shape[1]
            np.testing.assert_allclose(log.stream_time("robot"), np.arange(T) * 0.001)
            for sig in ("pos", "vel", "F"):
                np.testing.assert_array_equal(log.read_signal(f"robot/{sig}")[1], rec[sig].T)
            np.testing.assert_array_equal(log.read_signal("robot/F[2]")[1], rec["F"][2])
            assert log.signal_info("robot/F").unit == "N"
            assert log.stream_attrs("robot")["mat_record"] == i


def test_auto_time_axis_finds_columns(tmp_path, panda_like):
    path, recs = panda_like
    summary = import_sources([path], tmp_path / "o.h5", ImportOptions(record=1, rate=1000.0))
    stream = summary["streams"][path.stem]
    assert stream["signals"]["pos"]["shape"] == [recs[1]["pos"].shape[1], 3]
    assert any("along columns" in n for n in stream["notes"])


def test_struct_array_needs_record(cli, tmp_path, panda_like):
    path, _ = panda_like
    out = tmp_path / "o.h5"
    result = cli("import", path, "--rate", "1000", "-o", out)
    assert result.exit_code == 2
    assert result.stderr.startswith("error: symbol_data is a struct array of 3 records")
    assert "--record" in result.stderr and not out.exists()
    result = cli("import", path, "--rate", "1000", "--record", "3", "-o", out)
    assert result.exit_code == 2 and "--record 3 is out of range" in result.stderr


def test_time_variable_rows_and_scalars(tmp_path):
    """Column vectors along rows, a time variable, a T x 2 matrix; a scalar becomes an attribute."""
    t = np.arange(0, 2, 0.01)[:, None]
    path = tmp_path / "trial.mat"
    scipy.io.savemat(path, {"t": t, "grip": np.sin(t), "xy": np.hstack([t, 2 * t]), "fs": 100.0, "label": "subject 4"})
    summary = import_sources([path], tmp_path / "o.h5", ImportOptions(time_axis="rows"))
    with open_log(tmp_path / "o.h5") as log:
        np.testing.assert_array_equal(log.stream_time("trial"), t.ravel())
        np.testing.assert_array_equal(log.read_signal("trial/grip")[1], np.sin(t).ravel())
        np.testing.assert_array_equal(log.read_signal("trial/xy")[1], np.hstack([t, 2 * t]))
        attrs = log.stream_attrs("trial")
        assert attrs["mat_fs"] == 100.0 and attrs["mat_label"] == "subject 4"
    assert "time from variable 't'" in summary["streams"]["trial"]["notes"]


def test_v4_file(tmp_path):
    path = tmp_path / "old.mat"
    x = np.arange(12.0).reshape(6, 2)
    scipy.io.savemat(path, {"x": x}, format="4")
    import_sources([path], tmp_path / "o.h5", ImportOptions(rate=2.0, time_axis="rows"))
    with open_log(tmp_path / "o.h5") as log:
        np.testing.assert_array_equal(log.read_signal("old/x")[1], x)
        np.testing.assert_allclose(log.stream_time("old"), np.arange(6) / 2)


def test_v73_nested_struct_and_mismatched_lengths_are_reported(tmp_path):
    t = np.linspace(0, 1, 11)
    path = write_mat73(tmp_path / "n.mat", {"rec": {"t": t, "arm": {"q": np.vstack([t, t ** 2])}, "gain": np.ones(4),
                                                       "note": "ok"}})
    summary = import_sources([path], tmp_path / "o.h5", ImportOptions())
    with open_log(tmp_path / "o.h5") as log:
        np.testing.assert_array_equal(log.stream_time("n"), t)
        np.testing.assert_array_equal(log.read_signal("n/arm.q")[1], np.vstack([t, t ** 2]).T)
        assert log.stream_attrs("n")["mat_note"] == "ok"
    skipped = {s["what"]: s["why"] for s in summary["streams"]["n"]["skipped"]}
    assert "rec.gain" in skipped and "11 samples" in skipped["rec.gain"]


def _one_error(result, code, start):
    assert result.exit_code == code, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: " + start), result.stderr
    assert "Traceback" not in result.output


def test_mat_without_numeric_variables(cli, tmp_path):
    path = tmp_path / "text.mat"
    scipy.io.savemat(path, {"name": "just text", "c": np.array([["a", "b"]], dtype=object)})
    before = path.read_bytes()
    out = tmp_path / "o.h5"
    _one_error(cli("import", path, "--rate", "10", "-o", out), 3, "MATLAB file has no numeric variables")
    assert not out.exists() and path.read_bytes() == before


def test_corrupt_mat(cli, tmp_path):
    path = tmp_path / "broken.mat"
    path.write_bytes(b"MATLAB 5.0 MAT-file" + b"\x00" * 200 + b"garbage")
    out = tmp_path / "o.h5"
    _one_error(cli("import", path, "--rate", "10", "-o", out), 3, "not a readable MATLAB .mat file")
    v73 = tmp_path / "cut.mat"
    v73.write_bytes(b"MATLAB 7.3 MAT-file".ljust(512) + b"not hdf5 at all")
    _one_error(cli("import", v73, "--rate", "10", "-o", out), 3, "MATLAB v7.3 file cannot be read")
    assert not out.exists()


def test_mat_without_time_or_rate(cli, tmp_path):
    path = tmp_path / "x.mat"
    scipy.io.savemat(path, {"x": np.arange(10.0)})
    _one_error(cli("import", path, "-o", tmp_path / "o.h5"), 2, "no time variable")


def test_scale_one_element_and_bad_time_axis(cli, tmp_path, panda_like):
    path, recs = panda_like
    out = tmp_path / "o.h5"
    result = cli("import", path, "--record", 0, "--rate", 1000, "--scale", "F[2]=-1", "--stream", "robot", "-o", out)
    assert result.exit_code == 0, result.output
    with open_log(out) as log:
        F = log.read_signal("robot/F")[1]
        np.testing.assert_array_equal(F[:, :2], recs[0]["F"][:2].T)
        np.testing.assert_array_equal(F[:, 2], -recs[0]["F"][2])
    _one_error(cli("import", path, "--record", 0, "--rate", 1000, "--time-axis", "diagonal", "-o", tmp_path / "x.h5"),
               2, "--time-axis must be rows, columns or auto")


def test_subprocess_bad_input_and_stdout_output(tmp_path):
    """As a user runs it: one error line, exit 3, no traceback; '-o -' writes the log to stdout."""
    from conftest import run_cli

    path = tmp_path / "x.mat"
    scipy.io.savemat(path, {"note": "no numbers here"})
    proc = run_cli("import", path, "--rate", "10", "-o", tmp_path / "o.h5")
    assert proc.returncode == 3
    err = proc.stderr.decode().strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: MATLAB file has no numeric variables")
    assert not (tmp_path / "o.h5").exists()
    good = tmp_path / "g.mat"
    scipy.io.savemat(good, {"t": np.arange(5.0), "x": np.arange(5.0) ** 2})
    proc = run_cli("import", good, "-o", "-", "--quiet")
    assert proc.returncode == 0, proc.stderr
    (tmp_path / "piped.h5").write_bytes(proc.stdout)
    with open_log(tmp_path / "piped.h5") as log:
        np.testing.assert_array_equal(log.read_signal("g/x")[1], np.arange(5.0) ** 2)


def test_one_log_per_record_with_output_template(cli, tmp_path, panda_like):
    path, recs = panda_like
    result = cli("import", path, "--rate", "1000", "--time-axis", "columns", "--stream", "robot",
                 "-o", tmp_path / "rec_{record}.h5", "--json")
    assert result.exit_code == 0, result.output
    import json

    assert [s["output"] for s in json.loads(result.stdout)["logs"]] == [str(tmp_path / f"rec_{i}.h5") for i in range(3)]
    for i, rec in enumerate(recs):
        with open_log(tmp_path / f"rec_{i}.h5") as log:
            np.testing.assert_array_equal(log.read_signal("robot/vel")[1], rec["vel"].T)
            assert log.stream_attrs("robot")["mat_record"] == i


def test_output_template_without_struct_array_is_usage_error(cli, tmp_path):
    path = tmp_path / "x.mat"
    scipy.io.savemat(path, {"t": np.arange(4.0), "x": np.arange(4.0)})
    _one_error(cli("import", path, "-o", tmp_path / "x_{record}.h5"), 2, "{record} in the output name needs a MATLAB source")
    assert not list(tmp_path.glob("x_*.h5"))


def _v73(path: Path, build) -> Path:
    """A v7.3 file written by ``build(h5)``, with MATLAB's text header in the user block."""
    import h5py

    with h5py.File(path, "w", userblock_size=512) as h5:
        build(h5)
    with open(path, "r+b") as fh:
        fh.write(b"MATLAB 7.3 MAT-file, Platform: GLNXA64".ljust(116))
    return path


def test_v73_cells_chars_logicals_empties_complex_and_unreadable_types(tmp_path):
    import h5py

    from robconf.importers.mat73 import read_mat73

    def build(h5):
        def mark(obj, cls):
            obj.attrs["MATLAB_class"] = np.bytes_(cls)
            return obj

        refs = h5.create_group("#refs#")
        mark(h5.create_dataset("name", data=np.array([[ord(c)] for c in "hi!"], dtype=np.uint16)), "char")
        mark(h5.create_dataset("flags", data=np.array([[1], [0], [1]], dtype=np.uint8)), "logical")
        empty = mark(h5.create_dataset("nothing", data=np.array([0, 3], dtype=np.uint64)), "double")
        empty.attrs["MATLAB_empty"] = np.uint8(1)
        z = np.zeros((2, 1), dtype=[("real", "f8"), ("imag", "f8")])
        z["real"], z["imag"] = [[1.0], [2.0]], [[-1.0], [0.5]]
        mark(h5.create_dataset("z", data=z), "double")
        one = mark(refs.create_dataset("c1", data=np.arange(4.0).reshape(2, 2)), "double")
        two = mark(refs.create_dataset("c2", data=np.array([[ord("x")]], dtype=np.uint16)), "char")
        mark(h5.create_dataset("cells", data=np.array([[one.ref], [two.ref]], dtype=h5py.ref_dtype)), "cell")
        sparse = mark(h5.create_group("sp"), "double")
        sparse.attrs["MATLAB_sparse"] = np.uint64(3)
        sparse.create_dataset("data", data=np.ones(2))
        mark(h5.create_dataset("handle", data=np.zeros((1, 1), dtype=np.uint32)), "function_handle")

    values = read_mat73(_v73(tmp_path / "kinds.mat", build))
    assert values["name"] == "hi!"
    assert values["flags"].dtype == bool and values["flags"].tolist() == [[True, False, True]]
    assert values["nothing"].shape == (0, 3)
    np.testing.assert_array_equal(values["z"], [[1 - 1j, 2 + 0.5j]])
    assert values["cells"].shape == (1, 2)
    np.testing.assert_array_equal(values["cells"][0, 0], np.arange(4.0).reshape(2, 2).T)  # MATLAB's layout
    assert values["cells"][0, 1] == "x"
    assert values["sp"] is None and values["handle"] is None
    assert "#refs#" not in values


def test_v73_hostile_content_is_a_data_error(tmp_path, cli):
    import h5py

    from robconf.exceptions import DataError
    from robconf.importers.mat73 import read_mat73

    def bad_chars(h5):
        h5.create_dataset("s", data=np.array([[0x110000]], dtype=np.uint32)).attrs["MATLAB_class"] = np.bytes_("char")

    with pytest.raises(DataError, match="char array holds codes that are not characters"):
        read_mat73(_v73(tmp_path / "chars.mat", bad_chars))

    def cycle(h5):
        g = h5.create_group("c")
        g.create_dataset("f", data=np.array([[g.ref]], dtype=h5py.ref_dtype))

    with pytest.raises(DataError, match="object references form a cycle"):
        read_mat73(_v73(tmp_path / "cycle.mat", cycle))

    def outside(h5):
        h5.create_dataset("t", data=np.arange(5.0).reshape(1, 5))
        h5["x"] = h5py.ExternalLink("/etc/hostname", "/x")

    path = _v73(tmp_path / "link.mat", outside)
    out = tmp_path / "o.h5"
    _one_error(cli("import", path, "-o", out), 3, "link points outside the file")
    assert not out.exists()
