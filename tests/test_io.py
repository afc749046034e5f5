"""The log format v1: round trips, provenance, validation errors, atomic writes."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import make_simple_log, run_cli

from robconf.exceptions import DataError, UsageError
from robconf.io import Provenance, open_log, write_log, write_result
from robconf.logdata import LogData, Stream, Table


def _raw_h5(path: Path, build) -> Path:
    """Write an HDF5 file by hand (tests only) to make malformed logs."""
    import h5py

    with h5py.File(path, "w") as f:
        f.attrs["robconf_format"] = "robconf-log"
        f.attrs["robconf_format_version"] = 1
        build(f)
    return path


def test_round_trip_every_dataset_kind(tmp_path):
    rng = np.random.default_rng(1)
    t = np.cumsum(rng.uniform(0.001, 0.02, 500))
    signals = {
        "scalar_f64": rng.normal(size=500),
        "vector_f32": rng.normal(size=(500, 3)).astype(np.float32),
        "frames_u8": rng.integers(0, 128, (500, 4, 6)).astype(np.uint8),
        "labels_i16": rng.integers(-1, 8, 500).astype(np.int16),
        "flag_bool": rng.random(500) > 0.5,
    }
    truth = {
        "events": Table({"time": np.array([1.0, 2.5]), "kind": np.array(["unexpected", "human_initiated"])}),
        "offsets": rng.normal(size=(4, 6)),
        "nested": {"gain": np.ones(3), "note": "hello"},
        "seed": 7,
    }
    log = LogData(
        streams={"dev": Stream(time=t, signals=signals, units={"scalar_f64": "N"}, attrs={"cell_max": 127, "classes": ["a", "b"]})},
        meta={"subject": "S3", "recording": "LF", "trial": 2},
        truth=truth,
    )
    path = tmp_path / "rt.h5"
    write_log(path, log, compression="gzip")
    with open_log(path) as r:
        assert r.streams == ["dev"]
        assert r.meta == {"subject": "S3", "recording": "LF", "trial": 2}
        np.testing.assert_array_equal(r.stream_time("dev"), t)
        for name, values in signals.items():
            tt, vv = r.read_signal(f"dev/{name}")
            np.testing.assert_array_equal(vv, values)
            assert vv.dtype == values.dtype
        _, elem = r.read_signal("dev/vector_f32[2]")
        np.testing.assert_array_equal(elem, signals["vector_f32"][:, 2])
        _, cell = r.read_signal("dev/frames_u8[1,5]")
        np.testing.assert_array_equal(cell, signals["frames_u8"][:, 1, 5])
        assert r.signal_info("dev/scalar_f64").unit == "N"
        attrs = r.stream_attrs("dev")
        assert attrs["cell_max"] == 127 and list(attrs["classes"]) == ["a", "b"]
        events = r.read_table("/truth/events")
        assert list(events) == ["time", "kind"]
        assert list(events["kind"]) == ["unexpected", "human_initiated"]
        np.testing.assert_array_equal(r.read_group("/truth").datasets["offsets"], truth["offsets"])
        assert r.group_attrs("/truth/nested")["note"] == "hello"
        assert r.group_attrs("/truth")["seed"] == 7


def test_iter_signal_streams_whole_signal_in_chunks(simple_log):
    with open_log(simple_log) as r:
        _, whole = r.read_signal("grip/pressure")
        parts = list(r.iter_signal("grip/pressure", chunk=137))
    assert len(parts) == int(np.ceil(len(whole) / 137))
    np.testing.assert_array_equal(np.concatenate([v for _, v in parts]), whole)
    np.testing.assert_array_equal(np.concatenate([t for t, _ in parts]), open_log(simple_log).stream_time("grip"))


def test_result_group_and_table_with_provenance(simple_log, tmp_path):
    out_path = tmp_path / "out.h5"
    with open_log(simple_log) as r:
        r.read_signal("robot/speed")
        with write_result(r, out_path, provenance=Provenance(command=["robconf", "x"], parameters={"k": 2.0}, task_spec="task: t")) as out:
            out.write_group("confidence", {"time": np.arange(4.0), "C": np.full(4, 0.5)}, units={"time": "s"})
            out.write_table("reactions", {"onset": np.array([1.0, 2.0]), "kind": ["unexpected", "unknown"]})
            app = out.appender("calibrated/grip/pressure", "float32", (2, 3))
            app.append(np.ones((5, 2, 3)))
            app.append(np.zeros((2, 2, 3)))
    with open_log(out_path) as r:
        for group in ("/confidence", "/reactions", "/calibrated/grip"):
            attrs = r.group_attrs(group)
            assert attrs["robconf_version"]
            assert attrs["created"].endswith("+00:00")
            assert json.loads(attrs["command"]) == ["robconf", "x"]
            assert json.loads(attrs["parameters"]) == {"k": 2.0}
            assert attrs["task_spec"] == "task: t"
            inputs = json.loads(attrs["inputs"])
            assert inputs[0]["file"] == str(simple_log)
            assert inputs[0]["size"] == simple_log.stat().st_size
            assert "/streams/robot/speed" in inputs[0]["datasets"]
            assert len(inputs[0]["sha256"]) == 64
        assert r.read_table("/reactions")["kind"].tolist() == ["unexpected", "unknown"]
        data = r.read_group("/calibrated/grip").datasets["pressure"]
        assert data.shape == (7, 2, 3) and data[:5].sum() == 30 and data[5:].sum() == 0
        # everything of the input is still there
        np.testing.assert_array_equal(r.read_signal("grip/pressure")[1], open_log(simple_log).read_signal("grip/pressure")[1])


def test_sha256_depends_on_data_read(tmp_path):
    a = make_simple_log(tmp_path / "a.h5", seed=1)
    b = make_simple_log(tmp_path / "b.h5", seed=2)
    digests = []
    for path in (a, b):
        with open_log(path) as r:
            r.read_signal("robot/speed")
            digests.append(r.inputs_record()["sha256"])
    assert digests[0] != digests[1]


def test_rerun_replaces_only_its_group(simple_log, tmp_path):
    first, second = tmp_path / "1.h5", tmp_path / "2.h5"
    with open_log(simple_log) as r, write_result(r, first) as out:
        out.write_group("calibrated/grip", {"time": np.arange(3.0)})
        out.write_group("calibrated/other", {"time": np.arange(2.0)})
    with open_log(first) as r, write_result(r, second, replace=["calibrated/grip"]) as out:
        out.write_group("calibrated/grip", {"time": np.arange(9.0)})
    with open_log(second) as r:
        assert len(r.read_group("/calibrated/grip").datasets["time"]) == 9
        assert len(r.read_group("/calibrated/other").datasets["time"]) == 2


def test_error_inside_writer_leaves_nothing(simple_log, tmp_path):
    dest = tmp_path / "never.h5"
    with pytest.raises(RuntimeError):
        with open_log(simple_log) as r, write_result(r, dest) as out:
            out.write_group("x", {"time": np.arange(3.0)})
            raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == [simple_log]


def test_output_path_checks(simple_log, tmp_path):
    with open_log(simple_log) as r:
        with pytest.raises(UsageError, match="output folder does not exist"):
            with write_result(r, tmp_path / "missing" / "o.h5"):
                pass
        with pytest.raises(UsageError, match="output path is a directory"):
            with write_result(r, tmp_path):
                pass
        with pytest.raises(UsageError, match="output is the input file"):
            with write_result(r, simple_log):
                pass


def test_in_place_update_is_atomic_replacement(simple_log):
    before_inode = simple_log.stat().st_ino
    with open_log(simple_log) as r, write_result(r, simple_log, in_place=True) as out:
        out.write_group("confidence", {"time": np.arange(3.0)})
    with open_log(simple_log) as r:
        assert r.has("/confidence")
    assert simple_log.stat().st_ino != before_inode  # renamed over, never edited in place


# --------------------------------------------------------------------------- malformed logs
def _bad_logs(tmp_path: Path) -> dict[str, tuple[Path, str]]:
    good = make_simple_log(tmp_path / "good.h5")
    cases = {}
    (tmp_path / "text.h5").write_text("this is not hdf5\n")
    cases["not hdf5"] = (tmp_path / "text.h5", "not an HDF5 file")
    (tmp_path / "empty.h5").write_bytes(b"")
    cases["empty"] = (tmp_path / "empty.h5", "is empty")
    data = good.read_bytes()
    (tmp_path / "trunc.h5").write_bytes(data[: len(data) // 2])
    cases["truncated"] = (tmp_path / "trunc.h5", "truncated or corrupt")
    cases["not robconf"] = (_raw_h5(tmp_path / "foreign.h5", lambda f: f.attrs.__setitem__("robconf_format", "other")), "not a robconf log")
    cases["no streams"] = (_raw_h5(tmp_path / "nostreams.h5", lambda f: f.create_group("meta")), "missing /streams")

    def backwards(f):
        g = f.create_group("streams/s")
        g["time"] = np.array([0.0, 0.1, 0.05, 0.2])
        g["x"] = np.zeros(4)

    cases["time backwards"] = (_raw_h5(tmp_path / "back.h5", backwards), "not strictly increasing")

    def nan_time(f):
        g = f.create_group("streams/s")
        g["time"] = np.array([0.0, np.nan, 0.2])
        g["x"] = np.zeros(3)

    cases["nan time"] = (_raw_h5(tmp_path / "nan.h5", nan_time), "time is not finite")

    def length(f):
        g = f.create_group("streams/s")
        g["time"] = np.arange(5.0)
        g["x"] = np.zeros(4)

    cases["length mismatch"] = (_raw_h5(tmp_path / "len.h5", length), "4 samples but its stream time has 5")

    def rank(f):
        g = f.create_group("streams/s")
        g["time"] = np.zeros((3, 2))

    cases["time rank"] = (_raw_h5(tmp_path / "rank.h5", rank), "time must be 1-D")

    def strings(f):
        import h5py

        g = f.create_group("streams/s")
        g["time"] = np.arange(2.0)
        g.create_dataset("x", data=np.array(["a", "b"], dtype=h5py.string_dtype()))

    cases["string signal"] = (_raw_h5(tmp_path / "str.h5", strings), "signal must be numeric")
    return cases


def test_malformed_logs_raise_one_data_error_each(tmp_path):
    for name, (path, message) in _bad_logs(tmp_path).items():
        with pytest.raises(DataError, match=message):
            open_log(path)


def test_malformed_logs_through_the_cli(tmp_path):
    """Each case: exit 3, one line on stderr naming the problem and the file, no traceback."""
    for name, (path, message) in _bad_logs(tmp_path).items():
        before = path.read_bytes()
        out = tmp_path / f"out-{path.stem}.h5"
        proc = run_cli("validate", path)
        lines = proc.stderr.decode().strip().splitlines()
        assert proc.returncode == 3, (name, proc.stderr)
        assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0], (name, lines)
        assert str(path) in lines[0]
        assert "Traceback" not in proc.stderr.decode()
        assert path.read_bytes() == before
        assert not out.exists()


def test_missing_input_file_is_usage_error(tmp_path, cli):
    result = cli("inspect", tmp_path / "nope.h5")
    assert result.exit_code == 2
    assert "log does not exist" in result.stderr


def test_debug_shows_traceback(tmp_path):
    bad = tmp_path / "bad.h5"
    bad.write_text("x")
    proc = run_cli("--debug", "inspect", bad)
    assert proc.returncode == 3 and "Traceback" in proc.stderr.decode()


# --------------------------------------------------------------------------- crash safety
_SLOW_WRITER = r"""
import sys, numpy as np
from robconf.io import open_log, write_result
src, dest = sys.argv[1], sys.argv[2]
with open_log(src) as r, write_result(r, dest, in_place=(src == dest)) as out:
    app = out.appender("big/data", "float64", (256,))
    print("started", flush=True)
    for i in range(100000):
        app.append(np.full((64, 256), float(i)))
"""


def test_sigkill_mid_write_leaves_previous_file_or_none(tmp_path, simple_log):
    script = tmp_path / "writer.py"
    script.write_text(_SLOW_WRITER)
    previous = tmp_path / "dest.h5"
    make_simple_log(previous, seed=5)
    previous_bytes = previous.read_bytes()
    fresh = tmp_path / "fresh.h5"
    for dest in (previous, fresh, simple_log):  # overwrite, new file, --in-place
        before = dest.read_bytes() if dest.exists() else None
        proc = subprocess.Popen([sys.executable, str(script), str(simple_log), str(dest)], stdout=subprocess.PIPE)
        assert proc.stdout.readline().strip() == b"started"
        time.sleep(0.3)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        if before is None:
            assert not dest.exists()
        else:
            assert dest.read_bytes() == before
            with open_log(dest) as r:
                assert not r.has("/big")
        leftovers = [p for p in tmp_path.iterdir() if p.name.endswith(".robconf-tmp")]
        for p in leftovers:  # a killed process cannot clean up; the temp name never shadows a result
            assert p.name.startswith(".")
            p.unlink()
    assert previous.read_bytes() == previous_bytes


# --------------------------------------------------------------------------- pipes
_PIPE_WRITER = r"""
import numpy as np
from robconf.io import open_log, write_result
with open_log("-") as r, write_result(r, "-") as out:
    out.write_group("confidence", {"time": np.arange(3.0)})
"""


def test_stdin_and_stdout_pipes(simple_log, tmp_path):
    data = simple_log.read_bytes()
    proc = subprocess.run([sys.executable, "-c", _PIPE_WRITER], input=data, capture_output=True)
    assert proc.returncode == 0, proc.stderr
    piped = tmp_path / "piped.h5"
    piped.write_bytes(proc.stdout)
    with open_log(piped) as r:
        assert r.has("/confidence") and r.streams == ["grip", "robot"]
    proc = run_cli("inspect", "-", "--json", input=data)
    assert proc.returncode == 0, proc.stderr
    desc = json.loads(proc.stdout)
    assert set(desc["streams"]) == {"grip", "robot"}
    assert desc["streams"]["robot"]["rate_hz"] == pytest.approx(250, rel=1e-6)


def test_inspect_shows_units_and_rates(simple_log):
    proc = run_cli("inspect", simple_log)
    text = proc.stdout.decode()
    assert proc.returncode == 0
    assert "robot: 2500 samples, 250 Hz" in text
    assert "F_H: (2500, 3) float64 [N]" in text  # unit in brackets is not eaten as markup
    assert "pressure: (1000, 8, 16) uint8" in text


def test_provenance_and_container_attrs_keep_their_json_conventions(tmp_path):
    """Parameters are JSON with NaN/Infinity kept (as robconf always wrote them) and numpy values plain."""
    out_path = tmp_path / "p.h5"
    params = {"k": np.float32(0.5), "limit": float("nan"), "window": np.arange(3), "spec": Path("t.yaml"), "pair": (1, 2)}
    with write_result(None, out_path, provenance=Provenance(command=["x"], parameters=params)) as out:
        out.write_group("g", {"time": np.arange(2.0)}, attrs={"thresholds": {"high": np.inf, "n": np.int64(3)}})
    with open_log(out_path, validate=False) as r:  # a root without streams: not a log
        attrs = r.group_attrs("/g")
    assert attrs["parameters"] == '{"k": 0.5, "limit": NaN, "pair": [1, 2], "spec": "t.yaml", "window": [0, 1, 2]}'
    assert attrs["thresholds"] == '{"high": Infinity, "n": 3}'


def test_tree_file_round_trip(tmp_path, simple_log):
    from robconf.exceptions import ModelError
    from robconf.io import read_tree_file, write_tree_file

    tree = {"w": np.arange(6.0).reshape(2, 3), "name": "model", "classes": ["a", "b"], "n": 3,
            "inner": {"bias": np.array([0.5]), "labels": np.array(["x", "y"], dtype=object)},
            "table": Table({"on": np.array([1.0, 2.0]), "kind": ["p", "q"]})}
    path = tmp_path / "m.h5"
    with open_log(simple_log) as reader:
        reader.read_signal("robot/speed")
        write_tree_file(path, "orientation_model", tree, provenance=Provenance(command=["t"]), readers=[reader])
        with pytest.raises(UsageError, match="output is the input file"):
            write_tree_file(simple_log, "orientation_model", tree, readers=[reader])
    back = read_tree_file(path, "orientation_model", "model file")
    np.testing.assert_array_equal(back["w"], tree["w"])
    assert back["name"] == "model" and list(back["classes"]) == ["a", "b"] and back["n"] == 3
    np.testing.assert_array_equal(back["inner"]["bias"], [0.5])
    assert back["inner"]["labels"].tolist() == ["x", "y"]
    assert back["table"]["kind"].tolist() == ["p", "q"] and list(back["table"]["columns"]) == ["on", "kind"]
    assert json.loads(back["inputs"])[0]["datasets"] == [
        "/streams/grip/time", "/streams/robot/time", "/streams/robot/speed"]
    with pytest.raises(ModelError, match="not a robconf calibration file"):
        read_tree_file(path, "sensor_calibration", "calibration file")


def _nodes_file(path, build):
    import h5py

    with h5py.File(path, "w") as h5:
        build(h5)
    return path


def test_hdf5_nodes_resolve_references_once_and_hide_members(tmp_path):
    import h5py

    from robconf.io import read_hdf5_nodes

    def build(h5):
        hidden = h5.create_group("#refs#")
        target = hidden.create_dataset("a", data=np.arange(3.0))
        target.attrs["kind"] = np.bytes_("shared")
        g = h5.create_group("g")
        g.attrs["n"] = np.int32(2)
        g.create_dataset("refs", data=np.array([target.ref, target.ref, h5py.Reference()], dtype=h5py.ref_dtype))
        h5.create_dataset("x", data=np.float64(1.5))

    nodes = read_hdf5_nodes(_nodes_file(tmp_path / "n.h5", build), "test file", hidden="#")
    assert sorted(nodes) == ["g", "x"]
    assert nodes["x"].members is None and nodes["x"].value == 1.5
    refs = nodes["g"].members["refs"]
    assert nodes["g"].attrs == {"n": 2} and refs.references
    first, second, null = refs.value
    assert first is second and null is None  # one node per object, however often referenced
    assert first.name == "/#refs#/a" and first.attrs == {"kind": "shared"}
    np.testing.assert_array_equal(first.value, [0.0, 1.0, 2.0])


def test_hdf5_nodes_refuse_cycles_links_and_non_hdf5(tmp_path):
    import h5py

    from robconf.io import read_hdf5_nodes

    def cycle(h5):
        a = h5.create_group("a")
        a.create_dataset("self", data=np.array([a.ref], dtype=h5py.ref_dtype))

    with pytest.raises(DataError, match="object references form a cycle"):
        read_hdf5_nodes(_nodes_file(tmp_path / "c.h5", cycle), "test file")

    def external(h5):
        h5["outside"] = h5py.ExternalLink("/etc/passwd", "/x")

    with pytest.raises(DataError, match="link points outside the file"):
        read_hdf5_nodes(_nodes_file(tmp_path / "e.h5", external), "test file")

    junk = tmp_path / "j.mat"
    junk.write_bytes(b"MATLAB 7.3 MAT-file".ljust(512) + b"not hdf5")
    with pytest.raises(DataError, match="^test file cannot be read as HDF5"):
        read_hdf5_nodes(junk, "test file", known_hdf5=True)
    with pytest.raises(DataError, match="^test file is not an HDF5 file"):
        read_hdf5_nodes(junk, "test file")


def test_only_the_io_package_imports_h5py():
    import re

    root = Path(__file__).resolve().parents[1]
    importing = sorted(str(p.relative_to(root)) for folder in ("robconf", "cli") for p in (root / folder).rglob("*.py")
                       if re.search(r"^\s*(import h5py|from h5py\b)", p.read_text(), re.M))
    assert importing and all(p.startswith("robconf/io/") for p in importing), importing
