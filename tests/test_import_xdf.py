"""robconf import of XDF (Lab Streaming Layer), NumPy .npz, CSV vector headers and bags
without numeric fields: known values of the XDF maintainers' example files and round trips
of files the tests write."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest
from test_import_csv import one_line_error

from robconf.importers import ImportOptions, import_sources
from robconf.io import open_log

XDF = Path(__file__).parent / "data" / "xdf"  # the xdf-modules example files (MIT, LICENSE beside them)


def _varlen(n: int) -> bytes:
    return b"\x01" + struct.pack("<B", n) if n < 256 else b"\x04" + struct.pack("<I", n)


def _chunk(tag: int, body: bytes) -> bytes:
    return _varlen(len(body) + 2) + struct.pack("<H", tag) + body


def write_xdf(path: Path, streams: list[dict]) -> Path:
    """A small XDF file as LabRecorder writes it: file header, per stream a header (XML with
    channel labels and units), samples (each with its time stamp), clock offsets, a footer.

    Each stream: ``name``, ``format`` (``double64`` or ``string``), ``times``, ``values``
    (rows), optional ``labels``, ``units``, ``offsets`` [(time, value)].
    """
    out = b"XDF:" + _chunk(1, b"<?xml version='1.0'?><info><version>1.0</version></info>")
    for sid, s in enumerate(streams, start=1):
        labels, units = s.get("labels", []), s.get("units", [])
        channels = "".join(f"<channel><label>{a}</label><unit>{u}</unit></channel>" for a, u in zip(labels, units))
        count = 1 if s["format"] == "string" else len(s["values"][0])
        header = (f"<?xml version='1.0'?><info><name>{s['name']}</name><type>{s.get('type', 'Data')}</type>"
                  f"<channel_count>{count}</channel_count><nominal_srate>{s.get('rate', 0)}</nominal_srate>"
                  f"<channel_format>{s['format']}</channel_format><desc><channels>{channels}</channels></desc>"
                  "</info>").encode()
        out += _chunk(2, struct.pack("<I", sid) + header)
        body = struct.pack("<I", sid) + _varlen(len(s["times"]))
        for t, row in zip(s["times"], s["values"]):
            body += b"\x08" + struct.pack("<d", t)
            if s["format"] == "string":
                text = str(row).encode()
                body += _varlen(len(text)) + text
            else:
                body += struct.pack(f"<{len(row)}d", *row)
        out += _chunk(3, body)
        for t, v in s.get("offsets", []):
            out += _chunk(4, struct.pack("<Idd", sid, t, v))
        footer = (f"<?xml version='1.0'?><info><first_timestamp>{s['times'][0]}</first_timestamp>"
                  f"<last_timestamp>{s['times'][-1]}</last_timestamp><sample_count>{len(s['times'])}"
                  "</sample_count></info>").encode()
        out += _chunk(6, struct.pack("<I", sid) + footer)
    path.write_bytes(out)
    return path


# --------------------------------------------------------------------------- example files
def test_minimal_xdf_gives_the_upstream_values_without_synchronisation(cli, tmp_path):
    out = tmp_path / "m.h5"
    result = cli("import", XDF / "minimal.xdf", "--no-synchronize-clocks", "--no-dejitter-timestamps", "-o", out)
    assert result.exit_code == 0, result.output
    with open_log(out) as log:
        assert log.streams == ["SendDataC"]
        time, values = log.read_signal("SendDataC/data")
        np.testing.assert_allclose(time, [5.1, 5.2, 5.3, 5.4, 5.5, 5.6, 5.7, 5.8, 5.9])
        np.testing.assert_array_equal(values, [[192, 255, 238], [12, 22, 32], [13, 23, 33], [14, 24, 34],
                                               [15, 25, 35], [12, 22, 32], [13, 23, 33], [14, 24, 34], [15, 25, 35]])
        assert values.dtype == np.int16
        assert log.stream_attrs("SendDataC")["lsl_type"] == "EEG"
        events = log.read_table("events")
        np.testing.assert_allclose(events["time"], np.arange(51, 60) / 10)
        assert [str(v) for v in events["value"][1:]] == ["Hello", "World", "from", "LSL"] * 2
        assert str(events["value"][0]).startswith("<?xml")  # upstream: the first sample is an XML footer
        assert {str(s) for s in events["stream"]} == {"SendDataString"}


def test_minimal_xdf_clock_offset_is_applied_by_default(tmp_path):
    import_sources([XDF / "minimal.xdf"], tmp_path / "m.h5", ImportOptions(dejitter_timestamps=False))
    with open_log(tmp_path / "m.h5") as log:
        # offset -0.1 s (upstream table); the string stream has no offsets and keeps its stamps
        np.testing.assert_allclose(log.stream_time("SendDataC"), np.arange(50, 59) / 10, atol=1e-9)
        np.testing.assert_allclose(log.read_table("events")["time"], np.arange(51, 60) / 10)


def test_empty_streams_are_reported_not_fatal(cli, tmp_path):
    out = tmp_path / "e.h5"
    result = cli("import", XDF / "empty_streams.xdf", "-o", out)
    assert result.exit_code == 0, result.output
    assert "stream(s) without samples, not imported: Empty data stream" in result.stderr
    with open_log(out) as log:
        assert log.streams == ["Data_stream_test_stream_0_counter"]
        time, values = log.read_signal("Data_stream_test_stream_0_counter/ch_00")
        np.testing.assert_array_equal(values, np.arange(10))
        assert len(time) == 10 and np.all(np.diff(time) > 0)
        events = log.read_table("events")
        assert [str(v) for v in events["value"]] == ['{"state": 2}']


def test_clock_resets_need_synchronisation(cli, tmp_path):
    out = tmp_path / "c.h5"
    result = cli("import", XDF / "clock_resets.xdf", "-o", out, "--json")
    assert result.exit_code == 0, result.output
    with open_log(out) as log:
        time, values = log.read_signal("BioSemi/data")
        assert values.shape == (27815, 8) and values.dtype == np.float32  # upstream: 8 float32 channels, 27815
        assert np.all(np.diff(time) > 0)
        events = log.read_table("events")
        assert len(events["time"]) == 175  # upstream: 175 markers
        assert [str(v) for v in events["value"][:3]] == ["XXX", "Test", "Blah"]
        assert str(events["value"][-1]) == "XXX"
    # the raw stamps run backwards at the reset: refused, naming where
    one_line_error(cli("import", XDF / "clock_resets.xdf", "--no-synchronize-clocks", "-o", tmp_path / "r.h5"), 3,
                   "time is not strictly increasing")
    assert not (tmp_path / "r.h5").exists()


# --------------------------------------------------------------------------- written files
def test_written_xdf_round_trip_with_channel_labels_units_and_markers(tmp_path):
    rng = np.random.default_rng(2)
    t = 100 + np.arange(50) / 50
    force = rng.normal(size=(50, 3))
    path = write_xdf(tmp_path / "rec.xdf", [
        {"name": "FT sensor", "format": "double64", "rate": 50, "times": t, "values": force,
         "labels": ["Fx", "Fy", "Fz"], "units": ["N", "N", "N"], "offsets": [(100.0, 0.5), (101.0, 0.5)]},
        {"name": "Glove", "format": "double64", "times": t[::2], "values": force[::2, :2], "labels": ["a", "a"],
         "units": ["V", "V"]},
        {"name": "Markers", "format": "string", "times": [100.2, 100.7], "values": ["start", "stop"]},
    ])
    summary = import_sources([path], tmp_path / "o.h5", ImportOptions(dejitter_timestamps=False))
    assert summary["tables"]["events"]["rows"] == 2
    with open_log(tmp_path / "o.h5") as log:
        assert sorted(log.streams) == ["FT_sensor", "Glove"]
        for i, name in enumerate(["Fx", "Fy", "Fz"]):
            time, values = log.read_signal(f"FT_sensor/{name}")
            np.testing.assert_array_equal(values, force[:, i])
            assert log.signal_info(f"FT_sensor/{name}").unit == "N"
        np.testing.assert_allclose(time, t + 0.5)  # the clock offset applied
        # labels that repeat: one vector signal with the shared unit
        np.testing.assert_array_equal(log.read_signal("Glove/data")[1], force[::2, :2])
        assert log.signal_info("Glove/data").unit == "V"
        events = log.read_table("events")
        np.testing.assert_allclose(events["time"], [100.2, 100.7])
        assert [str(v) for v in events["value"]] == ["start", "stop"]


def test_xdf_cut_in_half_is_one_line_data_error(cli, tmp_path):
    data = (XDF / "minimal.xdf").read_bytes()
    cut = tmp_path / "cut.xdf"
    cut.write_bytes(data[: len(data) // 2])
    one_line_error(cli("import", cut, "-o", tmp_path / "o.h5"), 3, "XDF file is truncated")
    assert not (tmp_path / "o.h5").exists()


# --------------------------------------------------------------------------- npz, CSV vectors, bags
def test_npz_round_trip_with_time_array_and_with_rate(tmp_path):
    rng = np.random.default_rng(4)
    t, F, grip = np.arange(30) * 0.01, rng.normal(size=(30, 3)), rng.integers(0, 127, size=(30, 4, 4))
    np.savez(tmp_path / "r.npz", t=t, F=F, grip=grip, label=np.array(["x"]))
    summary = import_sources([tmp_path / "r.npz"], tmp_path / "a.h5", ImportOptions(units={"F": "N"}))
    with open_log(tmp_path / "a.h5") as log:
        np.testing.assert_array_equal(log.stream_time("r"), t)
        np.testing.assert_array_equal(log.read_signal("r/F")[1], F)
        np.testing.assert_array_equal(log.read_signal("r/grip")[1], grip)
        assert log.signal_info("r/F").unit == "N"
    assert ("label", "<U1 values (not numeric)") in {(s["what"], s["why"]) for s in summary["streams"]["r"]["skipped"]}
    import_sources([tmp_path / "r.npz"], tmp_path / "b.h5", ImportOptions(rate=200))
    with open_log(tmp_path / "b.h5") as log:
        np.testing.assert_allclose(log.stream_time("r"), np.arange(30) / 200)


def test_npz_object_arrays_are_never_unpickled(cli, tmp_path):
    np.savez(tmp_path / "p.npz", x=np.array([{"a": 1}], dtype=object))
    one_line_error(cli("import", tmp_path / "p.npz", "--rate", "10", "-o", tmp_path / "o.h5"), 3,
                   "archive has no numeric arrays")


def test_csv_vector_header_with_units_is_one_vector_signal(tmp_path):
    path = tmp_path / "v.csv"
    path.write_text("time [ms],F[0] [N],F[1] [N],F[2] [N],T[0] [N m],T[1] [Nm]\n0,1,2,3,4,5\n10,2,3,4,5,6\n")
    summary = import_sources([path], tmp_path / "v.h5", ImportOptions(units={"time": "ms"}))
    with open_log(tmp_path / "v.h5") as log:
        np.testing.assert_array_equal(log.read_signal("v/F")[1], [[1, 2, 3], [2, 3, 4]])
        assert log.signal_info("v/F").unit == "N"
        np.testing.assert_allclose(log.stream_time("v"), [0.0, 0.01])  # ms converted once, not twice
        # elements with different units stay scalars, each with its unit
        assert log.signal_info("v/T_0").unit == "N m" and log.signal_info("v/T_1").unit == "Nm"
    assert summary["streams"]["v"]["rate_hz"] == pytest.approx(100.0)


@pytest.mark.parametrize(("header", "message"), [
    ("time,Fx [N],Fx [lbf]", "columns 'Fx [N]' and 'Fx [lbf]' both become the signal 'Fx'"),
    ("time,a b,a_b", "columns 'a b' and 'a_b' both become the signal 'a_b'"),
])
def test_csv_columns_colliding_after_cleaning_are_refused(cli, tmp_path, header, message):
    path = tmp_path / "c.csv"
    path.write_text(header + "\n0,1,2\n1,2,3\n")
    one_line_error(cli("import", path, "-o", tmp_path / "o.h5"), 3, message)


def test_csv_header_of_dots(tmp_path):
    path = tmp_path / "d.csv"
    path.write_text("time,.,..\n0,1,2\n1,2,3\n")
    import_sources([path], tmp_path / "d.h5")
    with open_log(tmp_path / "d.h5") as log:
        assert sorted(log.list_signals("d")) == ["column2", "column3"]


def test_bag_with_no_numeric_fields_is_one_line_data_error(cli, tmp_path):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    String = store.types["std_msgs/msg/String"]
    path = tmp_path / "text_bag"
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection("/chatter", "std_msgs/msg/String", typestore=store)
        for k in range(5):
            writer.write(conn, 10**9 + k, store.serialize_cdr(String(data=f"hello {k}"), "std_msgs/msg/String"))
    one_line_error(cli("import", path, "-o", tmp_path / "o.h5"), 3, "no topic of the bag has numeric fields")
    assert not (tmp_path / "o.h5").exists()


def test_wide_csv_gets_chunks_sized_to_its_rows_and_long_headers_are_read(tmp_path):
    import h5py

    rows = np.random.default_rng(0).normal(size=(5, 2000))
    rows[:, 0] = np.arange(5)
    path = tmp_path / "wide.csv"
    header = "time," + ",".join(f"a_rather_long_column_name_{i}" for i in range(1999))  # 70 KB, over 64 KiB
    path.write_text(header + "\n" + "\n".join(",".join(f"{v:.6g}" for v in r) for r in rows) + "\n")
    import_sources([path], tmp_path / "w.h5")
    assert (tmp_path / "w.h5").stat().st_size < 20e6  # was 1 GB: 65,536-row chunks per signal
    with h5py.File(tmp_path / "w.h5") as h5:
        ds = h5["streams/wide/a_rather_long_column_name_1998"]
        assert ds.chunks[0] <= 64
        np.testing.assert_allclose(ds[()], rows[:, 1999], rtol=1e-5)


def test_list_shows_the_streams_of_an_xdf_file_and_the_signals_of_a_csv(cli, tmp_path):
    csv = tmp_path / "v.csv"
    csv.write_text("time,F[0] [N],F[1] [N]\n0,1,2\n1,2,3\n")
    result = cli("import", "--list", XDF / "minimal.xdf", csv)
    assert result.exit_code == 0, result.output
    lines = [line.strip() for line in result.stdout.splitlines()]
    assert "SendDataC: stream of 1 signals, 9 samples" in lines
    assert "events: table of 3 columns, 9 samples" in lines
    assert "F: signal [N]" in lines
    assert not list(tmp_path.glob("*.h5"))


def test_an_all_nan_column_is_named_in_a_warning(cli, tmp_path):
    path = tmp_path / "n.csv"
    path.write_text("time,a,b\n0,,1\n1,,2\n2,,nan\n")
    result = cli("import", path, "-o", tmp_path / "n.h5")
    assert result.exit_code == 0, result.output
    warnings = [line for line in result.stderr.splitlines() if line.startswith("warning:")]
    assert warnings == [f"warning: {path}: signal n/a is all NaN (every value missing)"]
