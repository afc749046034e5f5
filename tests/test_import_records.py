"""robconf import of what lab pipelines save in MATLAB: cell arrays of records, named rows,
nested structs, per-record time bases, --list, and the bad inputs of these layouts."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.io
from test_import_csv import one_line_error

from robconf.exceptions import ParameterError
from robconf.importers import ImportOptions, import_sources
from robconf.importers.errors import OptionError
from robconf.importers.listing import describe_sources
from robconf.importers.mat_records import parse_rows
from robconf.io import open_log


def cells(*items) -> np.ndarray:
    """A 1xN MATLAB cell array (an object array scipy writes as a cell)."""
    out = np.empty((1, len(items)), dtype=object)
    for i, item in enumerate(items):
        out[0, i] = item
    return out


@pytest.fixture
def demos(tmp_path) -> tuple[Path, list[dict]]:
    """A cell array of structs, each with its own sample time (74-103 Hz), as in the issue."""
    rng = np.random.default_rng(3)
    records = []
    for n, dt in ((1667, 1 / 100), (1234, 1 / 74), (2000, 1 / 103)):
        records.append({"pos": rng.normal(size=(3, n)), "F": rng.normal(size=(3, n)), "dt": dt,
                        "info": {"arm": {"q": rng.normal(size=(7, n))}}})
    path = tmp_path / "demos.mat"
    scipy.io.savemat(path, {"proc_data": cells(*records)})
    return path, records


def test_cell_array_of_structs_with_dt_gives_one_log_per_record_with_its_duration(cli, demos, tmp_path):
    path, records = demos
    result = cli("import", path, "--dt-field", "dt", "--time-axis", "columns", "-o", tmp_path / "demo_{record}.h5")
    assert result.exit_code == 0, result.output
    for i, rec in enumerate(records):
        n = rec["pos"].shape[1]
        with open_log(tmp_path / f"demo_{i}.h5") as log:
            time = log.stream_time("demos")
            assert len(time) == n
            assert time[-1] == pytest.approx((n - 1) * rec["dt"], rel=1e-12)  # 16.66 s, 16.66 s, 19.4 s
            np.testing.assert_array_equal(log.read_signal("demos/F")[1], rec["F"].T)
            np.testing.assert_array_equal(log.read_signal("demos/info.arm.q")[1], rec["info"]["arm"]["q"].T)


def test_dt_field_is_found_without_being_named(demos, tmp_path):
    path, records = demos
    summary = import_sources([path], tmp_path / "o.h5", ImportOptions(record=1, time_axis="columns"))
    stream = summary["streams"]["demos"]
    assert stream["duration_s"] == pytest.approx(1233 / 74)
    assert any("the record's sample time proc_data.dt" in note for note in stream["notes"])


def test_a_rate_that_disagrees_with_a_records_own_dt_warns(cli, demos, tmp_path):
    path, records = demos
    result = cli("import", path, "--rate", "98", "--time-axis", "columns", "-o", tmp_path / "d_{record}.h5")
    assert result.exit_code == 0, result.output
    warnings = [line for line in result.stderr.splitlines() if line.startswith("warning:")]
    # record 0 at 100 Hz is 2 % off, record 1 at 74 Hz 24 % off, record 2 at 103 Hz 5 % off
    assert len(warnings) == 3, result.stderr
    assert "demos.mat record 1: the given rate 98 Hz makes it 12.58 s long" in warnings[1]
    assert "sample time proc_data.dt = 0.01351 s gives 16.66 s (24% apart)" in warnings[1]
    with open_log(tmp_path / "d_1.h5") as log:  # the given rate is used
        assert log.stream_time("demos")[-1] == pytest.approx(1233 / 98)


def test_a_rate_that_agrees_does_not_warn(cli, tmp_path):
    path = tmp_path / "s.mat"
    scipy.io.savemat(path, {"s": cells({"t": np.arange(50) / 50.0, "x": np.arange(50.0)})})
    result = cli("import", path, "--record", "0", "--rate", "50", "-o", tmp_path / "o.h5")
    assert result.exit_code == 0, result.output
    assert "warning" not in result.stderr


def test_time_field_per_record(cli, tmp_path):
    t0, t1 = np.cumsum(np.full(40, 0.01)), 5 + np.cumsum(np.full(30, 0.02))
    path = tmp_path / "t.mat"
    scipy.io.savemat(path, {"trials": cells({"stamp": t0, "x": np.arange(40.0)}, {"stamp": t1, "x": np.arange(30.0)})})
    result = cli("import", path, "--record", "1", "--time-field", "stamp", "-o", tmp_path / "o.h5")
    assert result.exit_code == 0, result.output
    with open_log(tmp_path / "o.h5") as log:
        np.testing.assert_array_equal(log.stream_time("t"), t1)


def test_cell_array_of_matrices_with_named_rows_and_ranges(tmp_path):
    rng = np.random.default_rng(0)
    mats = [rng.normal(size=(9, 120)), rng.normal(size=(9, 80))]
    path = tmp_path / "m.mat"
    scipy.io.savemat(path, {"demos": cells(*mats), "dt": np.array([[0.01, 0.02]])})
    # a plain name per row
    names = "x,y,z,vx,vy,vz,Fx,Fy,Fz"
    import_sources([path], tmp_path / "a.h5", ImportOptions(record=1, rows=names, dt_field="dt"))
    with open_log(tmp_path / "a.h5") as log:
        assert log.stream_time("m")[-1] == pytest.approx(79 * 0.02)  # dt[1] of the per-record vector
        for i, name in enumerate(names.split(",")):
            np.testing.assert_array_equal(log.read_signal(f"m/{name}")[1], mats[1][i])
    # ranges: vector signals; rows 3..5 not named, so not imported
    summary = import_sources([path], tmp_path / "b.h5", ImportOptions(record=0, rows="pos=0:3,F=6:9", rate=100))
    with open_log(tmp_path / "b.h5") as log:
        np.testing.assert_array_equal(log.read_signal("m/pos")[1], mats[0][0:3].T)
        np.testing.assert_array_equal(log.read_signal("m/F")[1], mats[0][6:9].T)
        assert sorted(log.list_signals("m")) == ["F", "pos"]
    assert any("3 of the 9 rows of demos are not named" in n for n in summary["streams"]["m"]["notes"])


def test_rows_name_the_columns_of_a_samples_by_channels_matrix(tmp_path):
    mat = np.random.default_rng(1).normal(size=(50, 3))
    path = tmp_path / "tk.mat"
    scipy.io.savemat(path, {"rec": cells(mat)})
    import_sources([path], tmp_path / "o.h5", ImportOptions(record=0, rows="a,b,c", rate=10))
    with open_log(tmp_path / "o.h5") as log:
        np.testing.assert_array_equal(log.read_signal("tk/c")[1], mat[:, 2])


@pytest.mark.parametrize(("text", "ok"), [
    ("x,y,z", [("x", 0, 1, False), ("y", 1, 2, False), ("z", 2, 3, False)]),
    ("pos=0:3,F=6:9,Fz=8", None),  # F and Fz overlap
    ("pos=0:3, Fz=8", [("pos", 0, 3, True), ("Fz", 8, 9, False)]),
    ("a,a", None), ("p=3:1", None), ("p=x", None), ("a/b", None),
])
def test_parse_rows(text, ok):
    if ok is None:
        with pytest.raises(ParameterError, match="^rows must be"):
            parse_rows(text)
    else:
        assert [(r.name, r.start, r.stop, r.vector) for r in parse_rows(text)] == ok


def test_list_shows_variables_records_fields_and_shapes(cli, demos):
    path, _ = demos
    result = cli("import", "--list", path)
    assert result.exit_code == 0, result.output
    text = result.stdout
    assert "proc_data: cell array of 3 structs (records)" in text
    assert "pos: float64 3x1667 (per record: 3x1667, 3x1234, 3x2000)" in text
    listing = describe_sources([path])
    assert listing["sources"][0]["format"] == "mat"
    names = [i["name"] for i in listing["sources"][0]["items"]]
    assert names == ["proc_data", "pos", "F", "dt", "info", "time base per record", "record 0", "record 1", "record 2"]


def test_list_of_the_real_panda_file(cli, external_data):
    result = cli("import", "--list", external_data / "panda-comanipulation" / "symbol_data_17.mat")
    assert result.exit_code == 0, result.output
    assert "symbol_data: struct array of 6 records" in result.stdout
    assert "F: float64 3x5520 (per record: 3x5520, 3x5471, 3x8647, 3x9637, 3x17703, 3x15523)" in result.stdout


def test_real_panda_records_with_dt_field_missing_names_the_flag(cli, external_data, tmp_path):
    one_line_error(cli("import", external_data / "panda-comanipulation" / "symbol_data_17.mat", "--record", "0",
                       "--dt-field", "dt", "-o", tmp_path / "o.h5"), 2, "no numeric scalar 'dt' for --dt-field")


# --------------------------------------------------------------------------- bad input
def test_cell_array_of_strings_is_one_line_data_error(cli, tmp_path):
    path = tmp_path / "s.mat"
    scipy.io.savemat(path, {"names": cells("Fx", "Fy", "Fz")})
    line = one_line_error(cli("import", path, "--rate", "10", "-o", tmp_path / "o.h5"), 3,
                          "MATLAB file has no numeric variables")
    assert "names: cell array of 3 strings (text, not records)" in line
    assert not (tmp_path / "o.h5").exists()


def test_ragged_cell_array_of_matrices_is_one_line_data_error(cli, tmp_path):
    path = tmp_path / "r.mat"
    scipy.io.savemat(path, {"demos": cells(np.ones((26, 100)), np.ones((25, 90)))})
    one_line_error(cli("import", path, "--rate", "10", "-o", tmp_path / "o_{record}.h5"), 3,
                   "cell array demos is ragged: cell 0 is 26x100, cell 1 is 25x90")
    assert not list(tmp_path.glob("o_*.h5"))


def test_rows_of_the_wrong_length_is_one_line_usage_error(cli, tmp_path):
    path = tmp_path / "m.mat"
    scipy.io.savemat(path, {"demos": cells(np.ones((6, 100)), np.ones((6, 80)))})
    one_line_error(cli("import", path, "--rate", "10", "--rows", "x,y,z", "-o", tmp_path / "o_{record}.h5"), 2,
                   "--rows must be 6 names, one per row of demos (6x100), got 'x,y,z'")
    one_line_error(cli("import", path, "--rate", "10", "--rows", "pos=0:3,F=4:8", "-o", tmp_path / "o_{record}.h5"),
                   2, "--rows must be ranges within the 6 rows of demos")
    assert not list(tmp_path.glob("o_*.h5"))


def test_a_bad_record_leaves_no_log_and_keeps_an_existing_one(cli, tmp_path):
    path = tmp_path / "b.mat"
    good = {"t": np.arange(5.0), "x": np.arange(5.0)}
    bad = {"t": np.array([0.0, 1.0, 0.5, 2.0, 3.0]), "x": np.arange(5.0)}
    scipy.io.savemat(path, {"rec": cells(good, good, bad)})
    (tmp_path / "log_0.h5").write_bytes(b"old")
    one_line_error(cli("import", path, "-o", tmp_path / "log_{record}.h5"), 3, "time is not strictly increasing")
    assert (tmp_path / "log_0.h5").read_bytes() == b"old"
    assert not (tmp_path / "log_1.h5").exists() and not (tmp_path / "log_2.h5").exists()


def test_library_errors_name_option_fields_and_the_cli_its_flags(cli, demos, tmp_path):
    path, _ = demos
    with pytest.raises(OptionError) as info:
        import_sources([path], tmp_path / "o.h5", ImportOptions(rows="x"))
    assert "pick one with record i" in str(info.value) and "--" not in str(info.value)
    line = one_line_error(cli("import", path, "-o", tmp_path / "o.h5"), 2, "proc_data is a cell array of 3 records")
    assert "pick one with --record i (0 to 2; 0 is MATLAB's proc_data{1})" in line
    assert "'name_{record}.h5'" in line


def test_v73_cell_arrays_the_same_way(cli, tmp_path):
    from test_import_mat import write_mat73

    rng = np.random.default_rng(5)
    recs = [{"F": rng.normal(size=(3, n)), "dt": dt} for n, dt in ((300, 0.01), (200, 1 / 74))]
    mats = (rng.normal(size=(6, 90)), rng.normal(size=(6, 60)))
    path = write_mat73(tmp_path / "v73.mat", {"demos": tuple(recs)})
    result = cli("import", path, "--time-axis", "columns", "-o", tmp_path / "d_{record}.h5")
    assert result.exit_code == 0, result.output
    for i, rec in enumerate(recs):
        with open_log(tmp_path / f"d_{i}.h5") as log:
            np.testing.assert_array_equal(log.read_signal("v73/F")[1], rec["F"].T)
            assert log.stream_time("v73")[-1] == pytest.approx((rec["F"].shape[1] - 1) * rec["dt"])
    result = cli("import", path, "--rate", "100", "--record", "1", "-o", tmp_path / "r.h5")
    assert result.exit_code == 0 and "v73.mat record 1: the given rate 100 Hz makes it 1.99 s long" in result.stderr
    path = write_mat73(tmp_path / "m73.mat", {"arms": mats})
    import_sources([path], tmp_path / "m.h5", ImportOptions(record=1, rows="pos=0:3,F=3:6", rate=50))
    with open_log(tmp_path / "m.h5") as log:
        np.testing.assert_array_equal(log.read_signal("m73/F")[1], mats[1][3:6].T)


def test_a_cell_array_nested_in_a_struct_is_named_as_a_cell_array(cli, tmp_path):
    path = tmp_path / "n.mat"
    scipy.io.savemat(path, {"data": {"demos": cells({"x": np.arange(5.0)}, {"x": np.arange(6.0)}), "fs": 100}})
    line = one_line_error(cli("import", path, "--rate", "100", "-o", tmp_path / "o.h5"), 2,
                          "data.demos is a cell array of 2 records")
    assert "0 is MATLAB's data.demos{1}" in line
    result = cli("import", path, "--rate", "100", "--record", "1", "-o", tmp_path / "o.h5")
    assert result.exit_code == 0, result.output
    with open_log(tmp_path / "o.h5") as log:
        np.testing.assert_array_equal(log.read_signal("n/demos.x")[1], np.arange(6.0))
