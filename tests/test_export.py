"""robconf export: time series as columns, tables as rows, provenance, NaN, errors."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np
import pytest

from robconf.io import Provenance, open_log, write_result

SPEC_TEXT = "task: test\nt_step: 0.1\ntau: 0.02\n"


@pytest.fixture
def scored_log(tmp_path, simple_log) -> tuple[Path, dict]:
    """The simple log plus a /confidence group (vector phi, a NaN, a quality table) and /reactions."""
    k = 20
    time = np.arange(k) * 0.1
    C = np.linspace(1, 0.5, k)
    C[3] = np.nan
    phi = np.column_stack([np.linspace(1, 0, k), np.full(k, 0.25)])
    reactions = {"onset": np.array([1.5, 4.25]), "peak": np.array([12.0, np.nan]), "kind": np.array(["unexpected", "unknown"])}
    out = tmp_path / "scored.h5"
    with open_log(simple_log) as src, write_result(
        src, out, provenance=Provenance(command=["robconf", "score", "x"], parameters={"t_step": 0.1}, task_spec=SPEC_TEXT)
    ) as w:
        w.write_group("confidence", {"time": time, "C": C, "phi": phi, "critical": np.array([True, False])},
                      attrs={"components": ["force", "speed"]}, units={"time": "s"})
        w.write_table("confidence/quality", {"component": np.array(["force", "speed"]), "nan_steps": np.array([1, 0])})
        w.write_table("reactions", reactions)
    return out, {"time": time, "C": C, "phi": phi, "reactions": reactions}


def read_csv(path: Path) -> tuple[list[str], list[str], list[list[str]]]:
    lines = path.read_text().splitlines()
    comments = [line for line in lines if line.startswith("#")]
    rows = list(csv.reader(io.StringIO("\n".join(line for line in lines if not line.startswith("#")))))
    return comments, rows[0], rows[1:]


def num(cell: str) -> float:
    return float("nan") if cell == "" else float(cell)


def test_time_series_csv_columns_values_and_provenance(cli, tmp_path, scored_log):
    log, expect = scored_log
    out = tmp_path / "conf.csv"
    result = cli("export", log, "--group", "confidence", "--format", "csv", "-o", out, "--json")
    assert result.exit_code == 0, result.output
    comments, header, rows = read_csv(out)
    assert header == ["time", "C", "phi[force]", "phi[speed]"]  # named by the group's components
    assert len(rows) == len(expect["time"])
    cols = np.array([[num(c) for c in row] for row in rows])
    np.testing.assert_array_equal(cols[:, 0], expect["time"])  # repr round-trips exactly
    np.testing.assert_array_equal(cols[:, 1], expect["C"])  # NaN is an empty cell
    assert rows[3][1] == ""
    np.testing.assert_array_equal(cols[:, 2:], expect["phi"])
    text = "\n".join(comments)
    for key in ("robconf_version", "created", "command", "parameters", "inputs"):
        assert f"# {key}: " in text
    assert "#   task: test" in text and "#   tau: 0.02" in text  # the task spec, one comment line each
    assert 'attr components: ["force", "speed"]' in text
    assert "critical: [true, false]" in text
    summary = json.loads(result.stdout)
    assert summary["rows"] == 20 and any("confidence/quality" in item for item in summary["left_out"])


def test_table_csv_rows(cli, tmp_path, scored_log):
    log, expect = scored_log
    out = tmp_path / "r.csv"
    assert cli("export", log, "--group", "reactions", "-o", out).exit_code == 0
    _, header, rows = read_csv(out)
    assert header == ["onset", "peak", "kind"]
    assert rows == [["1.5", "12.0", "unexpected"], ["4.25", "", "unknown"]]
    out2 = tmp_path / "q.csv"
    assert cli("export", log, "--group", "/confidence/quality", "-o", out2).exit_code == 0
    assert read_csv(out2)[1:] == (["component", "nan_steps"], [["force", "1"], ["speed", "0"]])


def test_json_time_series_and_tables(cli, tmp_path, scored_log):
    log, expect = scored_log
    out = tmp_path / "conf.json"
    assert cli("export", log, "--group", "confidence", "-o", out).exit_code == 0  # format from the extension
    doc = json.loads(out.read_text())
    assert doc["group"] == "/confidence" and doc["kind"] == "timeseries"
    assert doc["provenance"]["command"] == ["robconf", "score", "x"]
    assert doc["provenance"]["parameters"] == {"t_step": 0.1}
    assert doc["provenance"]["task_spec"] == SPEC_TEXT
    assert doc["columns"] == ["time", "C", "phi[force]", "phi[speed]"]
    assert doc["data"]["C"][3] is None
    C = [v for i, v in enumerate(doc["data"]["C"]) if i != 3]
    np.testing.assert_array_equal(C, np.delete(expect["C"], 3))
    np.testing.assert_array_equal(doc["data"]["phi[speed]"], expect["phi"][:, 1])
    assert doc["tables"]["quality"]["rows"] == [{"component": "force", "nan_steps": 1}, {"component": "speed", "nan_steps": 0}]
    assert doc["other"]["critical"] == [True, False]
    assert doc["units"]["time"] == "s"
    out2 = tmp_path / "r.json"
    assert cli("export", log, "--group", "reactions", "--format", "json", "-o", out2).exit_code == 0
    rows = json.loads(out2.read_text())["rows"]
    assert rows == [{"onset": 1.5, "peak": 12.0, "kind": "unexpected"}, {"onset": 4.25, "peak": None, "kind": "unknown"}]


def test_stream_by_name_to_stdout(cli, simple_log):
    result = cli("export", simple_log, "--group", "robot", "-o", "-")
    assert result.exit_code == 0, result.output
    lines = [line for line in result.stdout.splitlines() if not line.startswith("#")]
    assert lines[0] == "time,F_H[0],F_H[1],F_H[2],speed"
    with open_log(simple_log) as log:
        t, F = log.read_signal("robot/F_H")
    assert len(lines) == len(t) + 1
    first = [float(c) for c in lines[1].split(",")]
    assert first[0] == t[0] and first[1:4] == F[0].tolist()
    assert not any(math.isnan(v) for v in first)


def _err(result, code, start):
    assert result.exit_code == code, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: " + start), result.stderr
    assert "Traceback" not in result.output


def test_bad_input(cli, tmp_path, scored_log):
    log, _ = scored_log
    before = log.read_bytes()
    out = tmp_path / "x.csv"
    out.write_text("old content\n")
    _err(cli("export", log, "--group", "nope", "-o", out), 3, "no group 'nope'")
    _err(cli("export", log, "--group", "meta", "-o", out), 3, "group is neither a time series")
    _err(cli("export", log, "--group", "confidence", "--format", "xlsx", "-o", out), 2, "unknown export format 'xlsx'")
    _err(cli("export", log, "--group", "confidence", "-o", tmp_path / "no" / "x.csv"), 2, "output folder does not exist")
    _err(cli("export", log, "--group", "confidence", "-o", log), 2, "output is the input file")
    notlog = tmp_path / "n.h5"
    notlog.write_text("hello")
    _err(cli("export", notlog, "--group", "confidence", "-o", out), 3, "log is not an HDF5 file")
    assert out.read_text() == "old content\n"  # untouched by every failure
    assert log.read_bytes() == before
    assert not any(p.name.endswith(".robconf-tmp") for p in tmp_path.iterdir())


from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(values=st.lists(st.floats(allow_infinity=False, width=64), min_size=1, max_size=40))
def test_csv_and_json_give_back_every_float(tmp_path, simple_log, values):
    """Any float (NaN included) survives export exactly: shortest repr in CSV, null for NaN in JSON."""
    from robconf.export import export_group

    x = np.array(values, dtype=np.float64)
    log = tmp_path / "h.h5"
    with open_log(simple_log) as src, write_result(src, log) as w:
        w.write_group("result", {"time": np.arange(len(x), dtype=float), "x": x})
    export_group(log, "result", tmp_path / "r.csv")
    _, header, rows = read_csv(tmp_path / "r.csv")
    got = np.array([num(r[1]) for r in rows])
    np.testing.assert_array_equal(got, x)
    export_group(log, "result", tmp_path / "r.json")
    data = json.loads((tmp_path / "r.json").read_text())["data"]["x"]
    np.testing.assert_array_equal(np.array([np.nan if v is None else v for v in data], dtype=float), x)
