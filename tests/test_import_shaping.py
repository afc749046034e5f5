"""robconf import (docs/method.md §9, issue 31): the time base precedence (a record's own time
wins over a file-level variable), signals shaped at import (--rows FIELD:..., --stream
NAME=FIELD[a:b], --rename), FieldTrip-like structs, and odd characters in every option."""

from __future__ import annotations

import logging

import numpy as np
import pytest
import scipy.io
from test_import_records import cells

from robconf._util import parse_range, split_range
from robconf.exceptions import UsageError
from robconf.importers import ImportOptions, import_sources
from robconf.importers.errors import OptionError
from robconf.importers.listing import describe_sources
from robconf.io import open_log

# the LASA layout: a top-level dt (one value) and a dt field per record (their own, 74-103 Hz)
FILE_DT = 0.01018
RECORDS = ((962, 0.00970), (1239, 0.01347), (1096, 0.01251))


@pytest.fixture
def lasa_like(tmp_path):
    rng = np.random.default_rng(7)
    records = [{"name": f"demo_{i}", "dt": dt, "X": rng.normal(size=(13, n)), "X_dot": rng.normal(size=(6, n)),
                "J": rng.normal(size=(7, n))} for i, (n, dt) in enumerate(RECORDS)]
    path = tmp_path / "rim.mat"
    scipy.io.savemat(path, {"dt": FILE_DT, "proc_data": cells(*records)})
    return path, records


def one_line_error(result, code: int, start: str) -> str:
    """The one ``error:`` line (warnings about the file may come before it), exit ``code``."""
    assert result.exit_code == code, result.output
    lines = [line for line in result.stderr.strip().splitlines() if not line.startswith("warning: ")]
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("error: " + start), lines[0]
    assert "Traceback" not in result.output
    return lines[0]


# --------------------------------------------------------------------------- ranges
@pytest.mark.parametrize("text, ok", [("7:10", (7, 10)), (" 0 : 3 ", (0, 3)), ("0:1", (0, 1)),
                                      ("3:3", None), ("4:2", None), ("3", None), ("a:b", None), ("-1:2", None),
                                      ("1:", None), (":3", None), ("1:2:3", None), ("", None), ("{0}:1", None)])
def test_parse_range(text, ok):
    if ok is None:
        with pytest.raises(UsageError):
            parse_range(text)
    else:
        assert parse_range(text) == ok


def test_split_range():
    assert split_range("robot/X[7:10]") == ("robot/X", (7, 10))
    assert split_range("X_dot") == ("X_dot", None)
    for bad in ("X[7]", "X[7:10", "X]7:10[", "X[1:2][3:4]", "X[]"):
        with pytest.raises(UsageError):
            split_range(bad)


# --------------------------------------------------------------------------- time base precedence
def test_each_record_gets_its_own_dt_over_the_files(lasa_like, tmp_path, caplog):
    path, records = lasa_like
    with caplog.at_level(logging.WARNING, logger="robconf"):
        summary = import_sources([path], str(tmp_path / "r_{record}.h5"), ImportOptions())
    for (n, dt), log in zip(RECORDS, summary["logs"]):
        stream = log["streams"]["rim"]
        assert stream["samples"] == n
        assert stream["duration_s"] == pytest.approx((n - 1) * dt, rel=1e-12)
    with open_log(tmp_path / "r_1.h5") as log:
        assert log.stream_time("rim")[-1] == pytest.approx(1238 * 0.01347, rel=1e-12)  # 16.68 s, not 12.6 s
    warnings = [r.getMessage() for r in caplog.records]
    # 0.00970 is 4.7 % from 0.01018, 0.01347 32 %, 0.01251 23 %: every record warns, naming both values
    assert len(warnings) == 3, warnings
    assert "rim.mat record 1: the record's own sample time proc_data.dt = 0.01347 s" in warnings[1]
    assert "the file's sample time dt = 0.01018 s differ by 32%; the record's is used" in warnings[1]


def test_dt_field_looks_in_the_record_first(lasa_like, tmp_path):
    path, _ = lasa_like
    for name in ("dt", "proc_data.dt"):
        s = import_sources([path], tmp_path / f"{name}.h5", ImportOptions(record=1, dt_field=name))
        assert s["streams"]["rim"]["duration_s"] == pytest.approx(1238 * 0.01347, rel=1e-12)


def test_agreeing_time_bases_do_not_warn(tmp_path, caplog):
    rec = {"dt": 0.01001, "F": np.ones((3, 50))}
    path = tmp_path / "ok.mat"
    scipy.io.savemat(path, {"dt": 0.01, "proc_data": cells(rec, rec)})
    with caplog.at_level(logging.WARNING, logger="robconf"):
        import_sources([path], tmp_path / "o.h5", ImportOptions(record=0))
    assert not caplog.records  # 0.1 % apart


def test_a_records_time_vector_wins_over_a_file_dt(tmp_path, caplog):
    t = np.linspace(0, 2, 201)
    path = tmp_path / "tv.mat"
    scipy.io.savemat(path, {"dt": 0.02, "recs": cells({"t": t, "F": np.ones((3, 201))})})
    with caplog.at_level(logging.WARNING, logger="robconf"):
        s = import_sources([path], tmp_path / "o.h5", ImportOptions())  # one record: no --record needed
    assert s["streams"]["tv"]["duration_s"] == pytest.approx(2.0)
    assert "the record's own time vector recs.t (201 samples, 0.01 s apart)" in caplog.records[0].getMessage()


def test_rate_warning_names_the_records_own_dt(lasa_like, tmp_path, caplog):
    path, _ = lasa_like
    with caplog.at_level(logging.WARNING, logger="robconf"):
        import_sources([path], tmp_path / "o.h5", ImportOptions(record=0, rate=74.0))
    (msg,) = [r.getMessage() for r in caplog.records]
    assert "its own sample time proc_data.dt = 0.0097 s" in msg


def test_list_shows_each_records_time_base_and_duration(cli, lasa_like):
    path, _ = lasa_like
    result = cli("import", "--list", path)
    assert result.exit_code == 0, result.output
    assert "record 1: the record's sample time proc_data.dt = 0.01347 s: 1239 samples, 16.68 s" in result.stdout
    items = describe_sources([path])["sources"][0]["items"]
    assert [i["name"] for i in items[-3:]] == ["record 0", "record 1", "record 2"]


def test_summary_prints_every_records_duration(cli, lasa_like, tmp_path):
    path, _ = lasa_like
    result = cli("import", path, "-o", tmp_path / "r_{record}.h5")
    assert result.exit_code == 0, result.output
    for (n, dt) in RECORDS:
        assert f"{n} samples" in result.stdout and f"{(n - 1) * dt:.6g} s" in result.stdout
    durations = "; ".join(f"record {i}: {(n - 1) * dt:.4g} s" for i, (n, dt) in enumerate(RECORDS))
    assert result.stdout.strip().splitlines()[-1] == f"3 logs, one per record; durations: {durations}"
    one = cli("import", path, "--record", "2", "-o", tmp_path / "x_{record}.h5")
    assert one.stdout.strip().splitlines()[-1] == f"1 logs, one per record; durations: record 2: {1095 * 0.01251:.4g} s"


# --------------------------------------------------------------------------- FieldTrip
@pytest.fixture
def fieldtrip(tmp_path):
    """A FieldTrip raw-data struct: a 1x1 cell trial (191 channels x 1018 samples), time,
    fsample, labels and a nested grad with per-channel matrices (191 x 3, 191 x 191)."""
    rng = np.random.default_rng(2)
    fs = 508.63
    trial = rng.normal(size=(191, 1018))
    time = (np.arange(1018) / fs)[None, :] - 0.5
    grad = {"chanpos": rng.normal(size=(191, 3)), "chanori": rng.normal(size=(191, 3)),
            "coilpos": rng.normal(size=(191, 3)), "coilori": rng.normal(size=(191, 3)),
            "tra": np.eye(191), "unit": "cm"}
    label = np.empty((191, 1), dtype=object)
    label[:, 0] = [f"MEG{i:03d}" for i in range(191)]
    path = tmp_path / "ft.mat"
    scipy.io.savemat(path, {"data": {"trial": cells(trial), "time": cells(time), "fsample": fs, "label": label,
                                     "grad": grad}})
    return path, trial, time.ravel(), fs


@pytest.mark.parametrize("extra", [[], ["--record", "0"], ["--rate", "508.63"], ["--record", "0", "--rate", "508.63"]])
def test_fieldtrip_struct_imports_trial_never_the_side_variables(cli, fieldtrip, tmp_path, extra):
    path, trial, time, fs = fieldtrip
    out = tmp_path / "o.h5"
    result = cli("import", path, *extra, "-o", out)
    assert result.exit_code == 0, result.output
    with open_log(out) as log:
        assert log.list_signals("ft") == ["trial"]
        np.testing.assert_array_equal(log.read_signal("ft/trial")[1], trial.T)
        t = log.stream_time("ft")
        assert len(t) == 1018
        if "--rate" in extra:
            np.testing.assert_allclose(t, np.arange(1018) / fs)
        else:
            np.testing.assert_array_equal(t, time)
    assert "grad" in result.stdout  # the side variables are named as left out


def test_main_data_that_does_not_fit_the_time_base_is_refused(cli, tmp_path):
    """A file whose main data cannot be found is refused, never replaced by what fits."""
    rng = np.random.default_rng(0)
    path = tmp_path / "bad.mat"
    scipy.io.savemat(path, {"data": {"trial": cells(rng.normal(size=(191, 1000))),
                                     "time": cells(np.arange(1018)[None, :] / 500.0),
                                     "grad": {"chanpos": rng.normal(size=(1018, 3))}}})
    out = tmp_path / "o.h5"
    one_line_error(cli("import", path, "-o", out), 3, "the main data trial (191x1000, the largest matrix) does not "
                   "fit the time base (1018 samples")
    assert not out.exists()


# --------------------------------------------------------------------------- shaping
def test_rows_per_matrix_give_the_signals_a_spec_reads(lasa_like, tmp_path):
    path, records = lasa_like
    out = tmp_path / "o.h5"
    import_sources([path], out, ImportOptions(record=2, streams=["robot"], rows=[
        "X:pos=0:3,quat=3:7,F=7:10,tau=10:13", "X_dot:vel=0:3,omega=3:6"]))
    X, Xd = records[2]["X"], records[2]["X_dot"]
    with open_log(out) as log:
        assert sorted(log.list_signals("robot")) == ["F", "J", "omega", "pos", "quat", "tau", "vel"]
        for name, rows in (("pos", X[0:3]), ("quat", X[3:7]), ("F", X[7:10]), ("tau", X[10:13]),
                           ("vel", Xd[0:3]), ("omega", Xd[3:6])):
            np.testing.assert_array_equal(log.read_signal(f"robot/{name}")[1], rows.T)


def test_rows_single_elements_plain_names_and_partial_ranges(lasa_like, tmp_path):
    path, records = lasa_like
    out = tmp_path / "o.h5"
    summary = import_sources([path], out, ImportOptions(record=0, rows=["X_dot:vx,vy,vz,wx,wy,wz", "X:Fz=9"]))
    with open_log(out) as log:
        np.testing.assert_array_equal(log.read_signal("rim/Fz")[1], records[0]["X"][9])
        np.testing.assert_array_equal(log.read_signal("rim/wy")[1], records[0]["X_dot"][4])
    assert any("12 of the 13 elements of X are not named" in n for n in summary["streams"]["rim"]["notes"])


def test_bimanual_streams_cut_from_one_matrix(tmp_path):
    rng = np.random.default_rng(5)
    recs = [{"dt": 0.01, "X": rng.normal(size=(26, 300)), "labels": rng.integers(1, 4, size=(1, 300))}
            for _ in range(2)]
    path = tmp_path / "bi.mat"
    scipy.io.savemat(path, {"proc_data": cells(*recs)})
    out = tmp_path / "o.h5"
    summary = import_sources([path], out, ImportOptions(
        record=1, streams=["active=X[0:13]", "passive=X[13:26]", "active=labels"],
        rows=["X:pos=0:3,F=7:10"], rename={"labels": "state"}))
    X = recs[1]["X"]
    with open_log(out) as log:
        assert sorted(log.streams) == ["active", "passive"]
        assert sorted(log.list_signals("active")) == ["F", "pos", "state"]
        assert sorted(log.list_signals("passive")) == ["F", "pos"]
        np.testing.assert_array_equal(log.read_signal("active/F")[1], X[7:10].T)
        np.testing.assert_array_equal(log.read_signal("passive/F")[1], X[20:23].T)
        np.testing.assert_array_equal(log.read_signal("active/state")[1], recs[1]["labels"].ravel())
        np.testing.assert_array_equal(log.stream_time("active"), log.stream_time("passive"))
    assert summary["streams"]["passive"]["duration_s"] == pytest.approx(2.99)


def test_stream_of_a_csv_vector_and_rename(tmp_path):
    path = tmp_path / "ft.csv"
    path.write_text("time,F[0],F[1],F[2],grip\n" + "".join(f"{i / 10},{i},{2 * i},{3 * i},{-i}\n" for i in range(20)))
    out = tmp_path / "o.h5"
    import_sources([path], out, ImportOptions(streams=["hand=F[1:3]", "hand=grip"], rename={"hand/grip": "G"},
                                              units={"G": "N"}))
    with open_log(out) as log:
        np.testing.assert_array_equal(log.read_signal("hand/F")[1], np.c_[2 * np.arange(20), 3 * np.arange(20)])
        assert log.signal_info("hand/G").unit == "N"


@pytest.mark.parametrize("options, start", [
    (dict(rows=["X:pos=0:3", "X:F=7:10"]), "--rows names the rows of X twice"),
    (dict(rows=["pos=0:3", "F=7:10"]), "2 --rows without a FIELD: prefix"),
    (dict(rows=["pos=0:3"]), "--rows without a FIELD: prefix names the rows of one matrix, but rim.mat holds 3"),
    (dict(rows=["Q:pos=0:3"]), "--rows Q: no imported signal 'Q'"),
    (dict(rows=["X:pos=0:3,F=12:14"]), "--rows X:F: X has 13 elements"),
    (dict(rows=["X:a,b,c"]), "--rows X: 3 names for the 13 elements of X"),
    (dict(rows=["X:pos=0:3,J=3:5"]), "--rows makes a second signal 'J' in stream rim"),
    (dict(streams=["arm=X[0:14]"]), "--stream arm=X[0:14]: X has 13 elements"),
    (dict(streams=["arm=X[3:1]"]), "--stream 'arm=X[3:1]': empty range 3:1"),
    (dict(streams=["arm=Q"]), "--stream arm=Q: no imported signal 'Q'"),
    (dict(streams=["arm=X", "arm=X"]), "--stream arm takes X twice"),
    (dict(rename={"Q": "R"}), "--rename Q: no imported signal 'Q'"),
    (dict(rename={"X": "J"}), "--rename gives stream rim two signals 'J'"),
])
def test_bad_shaping_options_name_the_option(cli, lasa_like, tmp_path, options, start):
    path, _ = lasa_like
    args = ["import", path, "--record", "0", "-o", tmp_path / "o.h5"]
    for item in options.get("rows", []):
        args += ["--rows", item]
    for item in options.get("streams", []):
        args += ["--stream", item]
    for old, new in options.get("rename", {}).items():
        args += ["--rename", f"{old}={new}"]
    one_line_error(cli(*args), 2, start)
    assert not (tmp_path / "o.h5").exists()
    with pytest.raises(OptionError):
        import_sources([path], tmp_path / "o.h5", ImportOptions(record=0, **options))


# --------------------------------------------------------------------------- odd characters
ODD = ["a{b}c", "{}", "{0}", "{rate}", "}{", "x%s", "a\tb", "a\x00b", "ü{", "a[0]"]


@pytest.mark.parametrize("text", ODD)
@pytest.mark.parametrize("option", ["--stream", "--time-column", "--time-field", "--dt-field", "--rows",
                                    "--topic", "--unit", "--scale", "--meta", "--format", "--time-axis",
                                    "--rename", "--record", "--rate"])
def test_odd_characters_in_any_option_are_one_line_usage_errors(cli, lasa_like, tmp_path, option, text):
    """User text never reaches str.format: '{}' in --dt-field was 'internal error: IndexError'."""
    path, _ = lasa_like
    value = {"--unit": f"X={text}", "--meta": f"{text}=1", "--scale": f"X={text}",
             "--rename": f"X={text}"}.get(option, text)
    out = tmp_path / "o.h5"
    extra = [] if option in ("--record", "--dt-field", "--time-field") else ["--record", "0"]
    result = cli("import", path, *extra, option, value, "-o", out)
    if option == "--unit" and text == "x%s":  # '%' is a unit: kept literally, never formatted
        assert result.exit_code == 0, result.output
        with open_log(out) as log:
            assert log.signal_info("rim/X").unit == "x%s"
        return
    one_line_error(result, 2, "")
    assert "internal error" not in result.output and not out.exists()


# --------------------------------------------------------------------------- v7.3 read lazily
def test_v73_large_arrays_are_read_in_pieces(tmp_path, monkeypatch):
    """Arrays above LAZY_BYTES stay in the file and are read piece by piece along time;
    values and time equal the whole-file read."""
    from test_import_mat import write_mat73

    from robconf.importers import mat73

    rng = np.random.default_rng(4)
    n = 5000
    t = np.arange(n) / 200.0
    X = rng.normal(size=(13, n))  # MATLAB 13 x T
    grip = rng.normal(size=(n, 2))  # T x 2
    flags = rng.random((1, n)) > 0.5
    path = write_mat73(tmp_path / "big.mat", {"rec": {"t": t[None, :], "X": X, "grip": grip, "flags": flags}})
    whole = import_sources([path], tmp_path / "whole.h5", ImportOptions(rows=["X:F=7:10"]))
    monkeypatch.setattr(mat73, "LAZY_BYTES", 1000)
    monkeypatch.setattr(mat73, "PIECE_BYTES", 13 * 8 * 333)  # 333 samples of X per piece
    reads = []
    real_read = mat73.LazyArray.read
    monkeypatch.setattr(mat73.LazyArray, "read", lambda self, axis, a, b, h5=None: (
        reads.append((self.dataset, b - a)), real_read(self, axis, a, b, h5))[1])
    lazy = import_sources([path], tmp_path / "lazy.h5", ImportOptions(rows=["X:F=7:10"]))
    assert max(size for name, size in reads if name.endswith("/X")) == 333
    assert whole["streams"]["big"]["signals"] == lazy["streams"]["big"]["signals"]
    with open_log(tmp_path / "whole.h5") as a, open_log(tmp_path / "lazy.h5") as b:
        np.testing.assert_array_equal(a.stream_time("big"), b.stream_time("big"))
        np.testing.assert_array_equal(b.stream_time("big"), t)
        for sig in ("F", "grip", "flags"):
            np.testing.assert_array_equal(a.read_signal(f"big/{sig}")[1], b.read_signal(f"big/{sig}")[1])
        np.testing.assert_array_equal(b.read_signal("big/F")[1], X[7:10].T)
        assert b.read_signal("big/flags")[1].dtype == bool
