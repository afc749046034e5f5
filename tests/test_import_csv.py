"""robconf import of CSV files: delimiters, time, units, vectors, streaming blocks, bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from robconf.importers import ImportOptions, import_sources
from robconf.io import open_log


def write_csv(path: Path, header: list[str], rows, delimiter: str = ",", pre: str = "") -> Path:
    lines = [delimiter.join(header)] + [delimiter.join(repr(float(v)) for v in row) for row in rows]
    path.write_text(pre + "\n".join(lines) + "\n")
    return path


def one_line_error(result, code: int, start: str) -> str:
    assert result.exit_code == code, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("error: " + start), lines[0]
    assert "Traceback" not in result.output
    return lines[0]


def test_kth_like_files_become_streams_at_rate(cli, tmp_path):
    rng = np.random.default_rng(1)
    a, b = rng.normal(size=(40, 6)), rng.normal(size=(40, 6))
    names = ["Fx", "Fy", "Fz", "Tx", "Ty", "Tz"]
    fa, fb = write_csv(tmp_path / "giver.csv", names, a), write_csv(tmp_path / "taker.csv", names, b)
    out = tmp_path / "h.h5"
    result = cli("import", fa, fb, "--stream", "giver", "--stream", "taker", "--rate", "120",
                 "--scale", "Fz=-1", "--unit", "Fz=N", "--meta", "subject=P3", "--meta", "trial=2", "-o", out, "--json")
    assert result.exit_code == 0, result.output
    with open_log(out) as log:
        assert log.streams == ["giver", "taker"]
        np.testing.assert_allclose(log.stream_time("giver"), np.arange(40) / 120)
        np.testing.assert_array_equal(log.read_signal("giver/Fx")[1], a[:, 0])
        np.testing.assert_array_equal(log.read_signal("giver/Fz")[1], -a[:, 2])
        np.testing.assert_array_equal(log.read_signal("taker/Fz")[1], -b[:, 2])
        assert log.signal_info("taker/Fz").unit == "N"
        assert log.meta["subject"] == "P3" and log.meta["trial"] == 2
    summary = json.loads(result.stdout)
    assert summary["streams"]["giver"]["rate_hz"] == pytest.approx(120)
    assert summary["streams"]["giver"]["duration_s"] == pytest.approx(39 / 120)
    assert summary["sources"][0]["sha256"] and summary["sources"][0]["format"] == "csv"


@pytest.mark.parametrize("delimiter", [",", ";", "\t", " ", "|"])
def test_delimiter_is_sniffed_and_time_column_found(tmp_path, delimiter):
    t = 0.5 + np.arange(30) * 0.01
    x = np.sin(t)
    path = write_csv(tmp_path / "d.csv", ["time", "x", "y"], np.column_stack([t, x, 2 * x]), delimiter)
    import_sources([path], tmp_path / "o.h5", ImportOptions())
    with open_log(tmp_path / "o.h5") as log:
        time, values = log.read_signal("d/y")
        np.testing.assert_array_equal(time, t)
        np.testing.assert_array_equal(values, 2 * x)


def test_units_in_header_vectors_comments_bom_and_time_in_ms(tmp_path):
    text = "\ufeff# exported by a lab tool\n# units: whatever\nstamp [ms],F[0],F[1],F[2],speed (m/s)\n"
    rows = [(10 * k, k, 2 * k, 3 * k, 0.1 * k) for k in range(1, 6)]
    text += "\n".join(",".join(str(v) for v in r) for r in rows) + "\n"
    path = tmp_path / "v.csv"
    path.write_text(text, encoding="utf-8")
    summary = import_sources([path], tmp_path / "o.h5", ImportOptions())
    with open_log(tmp_path / "o.h5") as log:
        np.testing.assert_allclose(log.stream_time("v"), np.arange(1, 6) * 0.01)
        _, F = log.read_signal("v/F")
        np.testing.assert_array_equal(F, np.array([[k, 2 * k, 3 * k] for k in range(1, 6)], dtype=float))
        assert log.signal_info("v/speed").unit == "m/s"
    assert summary["streams"]["v"]["signals"]["F"]["shape"] == [5, 3]


def test_explicit_time_column_and_unit_conversion(cli, tmp_path):
    path = write_csv(tmp_path / "c.csv", ["when", "x"], [(1000, 1), (2000, 2), (3500, 3)])
    out = tmp_path / "o.h5"
    result = cli("import", path, "--time-column", "when", "--unit", "time=ms", "-o", out)
    assert result.exit_code == 0, result.output
    with open_log(out) as log:
        np.testing.assert_allclose(log.stream_time("c"), [1.0, 2.0, 3.5])


def test_empty_cells_are_nan(tmp_path):
    path = tmp_path / "n.csv"
    path.write_text("t,a,b\n0,1,2\n1,,3\n2,4,\n")
    import_sources([path], tmp_path / "o.h5", ImportOptions())
    with open_log(tmp_path / "o.h5") as log:
        np.testing.assert_array_equal(log.read_signal("n/a")[1], [1, np.nan, 4])
        np.testing.assert_array_equal(log.read_signal("n/b")[1], [2, 3, np.nan])


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    data=st.lists(st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=3, max_size=3), min_size=1, max_size=300),
    delimiter=st.sampled_from([",", ";", "\t"]),
    block=st.integers(16, 600),
)
def test_blocks_of_any_size_give_the_same_values(tmp_path, monkeypatch, data, delimiter, block):
    """Streaming in blocks cut anywhere gives the values a whole-file parse gives."""
    import robconf.importers.csv as csv_mod

    monkeypatch.setattr(csv_mod, "BLOCK_BYTES", block)
    values = np.array(data)
    path = write_csv(tmp_path / "p.csv", ["a", "b", "c"], values, delimiter)
    out = tmp_path / "p.h5"
    import_sources([path], out, ImportOptions(rate=10.0))
    with open_log(out) as log:
        for i, name in enumerate("abc"):
            np.testing.assert_array_equal(log.read_signal(f"p/{name}")[1], values[:, i])
        np.testing.assert_allclose(log.stream_time("p"), np.arange(len(values)) / 10.0)


# --------------------------------------------------------------------------- bad input
@pytest.fixture
def small_blocks(monkeypatch):
    import robconf.importers.csv as csv_mod

    monkeypatch.setattr(csv_mod, "BLOCK_BYTES", 64)


def _bad(cli, tmp_path, text: str, *args: str):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    before = path.read_bytes()
    out = tmp_path / "out.h5"
    result = cli("import", path, "-o", out, *args)
    assert not out.exists()
    assert not any(p.name.endswith(".robconf-tmp") for p in tmp_path.iterdir())
    assert path.read_bytes() == before
    return result


def test_ragged_row_names_file_and_line(cli, tmp_path, small_blocks):
    rows = "".join(f"{k},{k}\n" for k in range(20))
    msg = one_line_error(_bad(cli, tmp_path, "t,x\n" + rows + "20,1,2\n21,3\n"), 3, "row has 3 cells, the header has 2")
    assert "bad.csv:22" in msg  # header is line 1, the 21st data row is line 22


def test_non_numeric_cell_names_line_and_column(cli, tmp_path, small_blocks):
    rows = "".join(f"{k},{k},{k}\n" for k in range(30))
    msg = one_line_error(_bad(cli, tmp_path, "t,x,force\n" + rows + "30,1,oops\n"), 3, "non-numeric cell 'oops'")
    assert "bad.csv:32" in msg and "column 'force'" in msg


def test_decimal_comma_gets_a_hint(cli, tmp_path):
    msg = one_line_error(_bad(cli, tmp_path, "t;x\n0;1,5\n1;2,5\n"), 3, "non-numeric cell '1,5'")
    assert "decimal commas" in msg


def test_time_going_backwards_names_line(cli, tmp_path, small_blocks):
    rows = "".join(f"{k * 0.1:.1f},{k}\n" for k in range(25)) + "1.0,7\n"
    msg = one_line_error(_bad(cli, tmp_path, "time,x\n" + rows), 3, "time goes backwards")
    assert "bad.csv:27" in msg and "column 'time'" in msg


def test_repeated_time(cli, tmp_path):
    one_line_error(_bad(cli, tmp_path, "time,x\n0,1\n0,2\n"), 3, "time repeats")


def test_missing_time_is_usage_error(cli, tmp_path):
    msg = one_line_error(_bad(cli, tmp_path, "a,b\n1,2\n"), 2, "no time column")
    assert "--rate" in msg


def test_numeric_first_row_is_not_a_header(cli, tmp_path):
    one_line_error(_bad(cli, tmp_path, "1,2\n3,4\n", "--rate", "10"), 3, "the first row is numbers, not a header")


def test_header_only_and_empty_file(cli, tmp_path):
    one_line_error(_bad(cli, tmp_path, "t,x\n"), 3, "source holds no samples")
    one_line_error(_bad(cli, tmp_path, ""), 3, "CSV file is empty")


def test_duplicate_columns(cli, tmp_path):
    one_line_error(_bad(cli, tmp_path, "t,x,x\n0,1,2\n"), 3, "duplicate column name 'x'")


def test_unknown_format_and_missing_source(cli, tmp_path):
    path = tmp_path / "rec.xyz"
    path.write_bytes(b"\x01\x02binary stuff")
    out = tmp_path / "o.h5"
    msg = one_line_error(cli("import", path, "-o", out), 3, "unknown format of 'rec.xyz'")
    assert "--format" in msg and not out.exists()
    one_line_error(cli("import", tmp_path / "nope.csv", "-o", out), 2, "source does not exist")
    one_line_error(cli("import", path, "--format", "xls", "-o", out), 2, "unknown import format 'xls'")


def test_bad_options_are_usage_errors(cli, tmp_path):
    path = write_csv(tmp_path / "a.csv", ["t", "x"], [(0, 1), (1, 2)])
    out = tmp_path / "o.h5"
    one_line_error(cli("import", path, "--scale", "nope=-1", "-o", out), 2, "--scale nope: no imported signal 'nope'")
    one_line_error(cli("import", path, "--scale", "x=minus", "-o", out), 2, "--scale x=minus: the factor must be a number")
    one_line_error(cli("import", path, "--rate", "-3", "-o", out), 2, "--rate must be a positive number")
    one_line_error(cli("import", path, "--stream", "a", "--stream", "b", "-o", out), 2, "2 --stream names for 1 sources")
    one_line_error(cli("import", path, path, "-o", out), 2, "two sources give the stream 'a'")
    one_line_error(cli("import", path, "--unit", "time=fortnights", "-o", out), 2, "--unit time=fortnights: unknown time unit")
    one_line_error(cli("import", path, "--record", "1", "-o", out), 2, "--record applies to MATLAB struct arrays")
    one_line_error(cli("import", path, "-o", tmp_path / "missing" / "o.h5"), 2, "output folder does not exist")
    assert not out.exists()


def test_csv_round_trip_through_export(cli, tmp_path, simple_log):
    """export -> import gives back the stream (vectors rebuilt from name[i] columns)."""
    csv_path = tmp_path / "robot.csv"
    assert cli("export", simple_log, "--group", "robot", "-o", csv_path).exit_code == 0
    out = tmp_path / "back.h5"
    result = cli("import", csv_path, "--stream", "robot", "-o", out)
    assert result.exit_code == 0, result.output
    with open_log(simple_log) as a, open_log(out) as b:
        np.testing.assert_array_equal(a.stream_time("robot"), b.stream_time("robot"))
        for sig in ("F_H", "speed"):
            np.testing.assert_array_equal(a.read_signal(f"robot/{sig}")[1], b.read_signal(f"robot/{sig}")[1])
            assert a.signal_info(f"robot/{sig}").unit == b.signal_info(f"robot/{sig}").unit  # from '# units:'
