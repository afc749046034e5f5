"""Real files from public repositories (tests/data/realfiles/, each folder with its licence,
source and a README stating what a correct import gives): one test per file, importing it
with the options its README names and checking every number the README states."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest

from robconf.importers import ImportOptions, import_sources
from robconf.io import open_log

REAL = Path(__file__).parent / "data" / "realfiles"


def _import(tmp_path, *sources, **options):
    out = tmp_path / "o.h5"
    summary = import_sources([REAL / s for s in sources], out, ImportOptions(**options))
    return summary, out


def test_every_folder_keeps_its_licence_and_readme():
    folders = [p for p in REAL.iterdir() if p.is_dir()]
    assert len(folders) == 7
    for folder in folders:
        assert (folder / "README.md").is_file(), folder
        assert any(p.name.upper().startswith("LICENSE") for p in folder.iterdir()), folder


# --------------------------------------------------------------------------- 02 Fusion IMU CSV
def test_fusion_imu_csv_units_in_the_header(tmp_path):
    summary, out = _import(tmp_path, "02-fusion-imu-csv/sensor_data.csv")
    s = summary["streams"]["sensor_data"]
    assert s["samples"] == 13514
    assert s["duration_s"] == pytest.approx(135.327, abs=5e-4)
    assert "time from column 'Time (s)'" in s["notes"]
    units = {name: info["unit"] for name, info in s["signals"].items()}
    assert len(units) == 9
    assert [units[f"Gyroscope_{a}"] for a in "XYZ"] == ["deg/s"] * 3
    assert [units[f"Accelerometer_{a}"] for a in "XYZ"] == ["g"] * 3
    assert [units[f"Magnetometer_{a}"] for a in "XYZ"] == ["uT"] * 3
    with open_log(out) as log:
        steps = np.diff(log.stream_time("sensor_data"))
    assert steps.min() == pytest.approx(0.0076, abs=5e-5) and steps.max() == pytest.approx(0.0302, abs=5e-5)
    assert np.median(steps) == pytest.approx(0.010079, abs=5e-6)


# --------------------------------------------------------------------------- 03 XDF example files
def test_xdf_minimal_matches_pyxdf_defaults(tmp_path):
    summary, out = _import(tmp_path, "03-xdf-example-files/minimal.xdf")
    assert summary["streams"]["SendDataC"]["samples"] == 9
    assert summary["tables"]["events"]["rows"] == 9
    with open_log(out) as log:
        time, data = log.read_signal("SendDataC/data")
        assert data.shape == (9, 3) and data.dtype == np.int16
        np.testing.assert_allclose(time, 5.0 + np.arange(9) / 10, atol=1e-9)  # offset -0.1 s applied
        events = log.read_table("events")
        np.testing.assert_allclose(events["time"], 5.1 + np.arange(9) / 10, atol=1e-9)


def test_xdf_clock_resets(tmp_path):
    summary, out = _import(tmp_path, "03-xdf-example-files/clock_resets.xdf")
    assert summary["streams"]["BioSemi"]["samples"] == 27815
    assert summary["tables"]["events"]["rows"] == 175
    with open_log(out) as log:
        time, data = log.read_signal("BioSemi/data")
    assert data.shape == (27815, 8) and data.dtype == np.float32
    assert time[0] == pytest.approx(810.030, abs=5e-4) and time[-1] == pytest.approx(1383.184, abs=5e-4)


# --------------------------------------------------------------------------- 07 rosbag2
def test_rosbag2_split_mcap_of_text_topics_is_refused(cli, tmp_path):
    for src in ("wbag", "wbag/wbag_2.mcap"):
        result = cli("import", REAL / "07-rosbag2-split-mcap-db3" / src, "-o", tmp_path / "o.h5")
        assert result.exit_code == 3, result.output
        assert result.stderr.startswith("error: no topic of the bag has numeric fields")
        assert "AAA: no numeric fields (data)" in result.stderr
        assert not (tmp_path / "o.h5").exists()


@pytest.mark.parametrize("src", ["cdr_test_db3", "cdr_test_db3/cdr_test_0.db3"])
def test_rosbag2_sqlite3_every_primitive_type(tmp_path, src):
    summary, out = _import(tmp_path, f"07-rosbag2-split-mcap-db3/{src}")
    arrays, basic = summary["streams"]["array_topic"], summary["streams"]["test_topic"]
    assert arrays["samples"] == 4 and basic["samples"] == 3
    assert "time from the bag's receive time (no header)" in arrays["notes"]
    assert {s["what"] for s in arrays["skipped"]} == {"basic_types_values", "constants_values", "defaults_values"}
    with open_log(out) as log:
        for kind in ("bool", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64",
                     "float32", "float64"):
            info = log.signal_info(f"array_topic/{kind}_values")
            assert info.shape == (4, 3)
            assert info.dtype == np.dtype(kind)  # native types kept: uint64 max does not overflow
        uint64 = log.read_signal("array_topic/uint64_values_default")[1]
        assert uint64.max() == np.iinfo(np.uint64).max
        assert log.read_signal("array_topic/int64_values_default")[1].min() == np.iinfo(np.int64).min
        assert log.signal_info("test_topic/float64_value").shape == (3,)


# --------------------------------------------------------------------------- 08 Vicon Nexus
def test_vicon_nexus_markers(tmp_path):
    summary, out = _import(tmp_path, "08-vicon-nexus-csv/markers.csv")
    s = summary["streams"]["markers"]
    assert s["samples"] == 580 and s["rate_hz"] == pytest.approx(100) and s["duration_s"] == pytest.approx(5.79)
    assert len(s["signals"]) == 51
    assert all(info["shape"] == [580, 3] and info["unit"] == "mm" for info in s["signals"].values())
    with open_log(out) as log:
        nan = [int(np.isnan(log.read_signal(f"markers/{sig}")[1]).sum()) for sig in s["signals"]]
        first = log.read_signal("markers/boite:gauche_ext")[1][0]
    assert sum(nan) == 915 and sum(1 for n in nan if n) * 3 >= 39  # marker gaps: 915 cells in 39 columns
    np.testing.assert_array_equal(first, [44.1628, -276.862, 675.697])


def test_vicon_nexus_analogs(tmp_path):
    summary, out = _import(tmp_path, "08-vicon-nexus-csv/analogs.csv")
    s = summary["streams"]["analogs"]
    assert s["samples"] == 11600 and s["rate_hz"] == pytest.approx(2000)
    assert len(s["signals"]) == 38 and all(info["unit"] == "V" for info in s["signals"].values())
    with open_log(out) as log:
        time, emg1 = log.read_signal("analogs/EMG1")
        first = log.read_signal("analogs/Imported_Analog_EMG_-_Voltage_1")[1][:2]
    frame, sub = np.repeat(np.arange(1, 581), 20), np.tile(np.arange(20), 580)
    np.testing.assert_allclose(time, ((frame - 1) * 20 + sub) / 2000)
    np.testing.assert_array_equal(first, [-0.0220516, -0.0199153])
    assert not np.isnan(emg1).any()


def test_vicon_listing_names_the_markers_not_the_title(cli):
    result = cli("import", "--list", REAL / "08-vicon-nexus-csv" / "markers.csv")
    assert result.exit_code == 0, result.output
    assert "stream of 51 signals" in result.stdout and "boite:gauche_ext: signal [mm]" in result.stdout
    assert "Trajectories" not in result.stdout


# --------------------------------------------------------------------------- 09 BioSPPy text
def test_biosppy_acc_comment_header(tmp_path):
    summary, out = _import(tmp_path, "09-biosppy-simple-text/acc.txt")
    s = summary["streams"]["acc"]
    assert s["samples"] == 2000 and s["rate_hz"] == pytest.approx(100) and s["duration_s"] == pytest.approx(19.99)
    assert {k: v["unit"] for k, v in s["signals"].items()} == {"acc_x": "m/s^2", "acc_y": "m/s^2", "acc_z": "m/s^2"}
    with open_log(out) as log:
        np.testing.assert_array_equal(log.read_signal("acc/acc_y")[1][:2], [-0.88965, -0.92285])


def test_biosppy_emg_comment_header(tmp_path):
    summary, out = _import(tmp_path, "09-biosppy-simple-text/emg.txt")
    s = summary["streams"]["emg"]
    assert s["samples"] == 100000 and s["rate_hz"] == pytest.approx(1000)
    assert s["duration_s"] == pytest.approx(99.999)
    assert list(s["signals"]) == ["EMG"]
    with open_log(out) as log:
        emg = log.read_signal("emg/EMG")[1]
    assert emg.min() == 2037 and emg.max() == 2071  # raw ADC counts


def test_a_rate_option_that_disagrees_with_the_header_warns(tmp_path, caplog):
    with caplog.at_level(logging.WARNING, logger="robconf"):
        summary, _ = _import(tmp_path, "09-biosppy-simple-text/acc.txt", rate=50.0)
    assert summary["streams"]["acc"]["duration_s"] == pytest.approx(39.98)
    assert "the given rate 50 Hz differs from the file's own 100 Hz" in caplog.records[0].getMessage()


# --------------------------------------------------------------------------- 10 OptiTrack .npy
@pytest.mark.parametrize("name, n", [("positions_0", 113), ("positions_1", 128)])
def test_optitrack_npy(tmp_path, name, n):
    summary, out = _import(tmp_path, f"10-optitrack-hammer-npy/{name}.npy", rate=100.0, rename={"data": "pos"})
    s = summary["streams"][name]
    assert s["samples"] == n and s["signals"]["pos"]["shape"] == [n, 3]
    with open_log(out) as log:
        np.testing.assert_array_equal(log.read_signal(f"{name}/pos")[1],
                                      np.load(REAL / "10-optitrack-hammer-npy" / f"{name}.npy"))


def test_npy_without_rate_names_the_option(cli, tmp_path):
    result = cli("import", REAL / "10-optitrack-hammer-npy" / "positions_0.npy", "-o", tmp_path / "o.h5")
    assert result.exit_code == 2
    assert result.stderr.startswith("error: a .npy file holds no time base") and "--rate HZ" in result.stderr


# --------------------------------------------------------------------------- LASA rim wiping
LASA = REAL / "lasa-rim-wiping"
#: README: record -> (T, dt, rate in Hz)
LASA_RECORDS = [(962, 0.00970, 103.1), (1239, 0.01347, 74.3), (1096, 0.01251, 79.9), (1457, 0.01109, 90.2),
                (1120, 0.00980, 102.0), (5046, 0.01018, 98.2)]


def test_lasa_rim_six_records_with_their_own_durations(tmp_path, caplog):
    with caplog.at_level(logging.WARNING, logger="robconf"):
        summary = import_sources([LASA / "demos_rim_processed_data.mat"], str(tmp_path / "r_{record}.h5"),
                                 ImportOptions())
    assert len(summary["logs"]) == 6
    for (n, dt, rate), log in zip(LASA_RECORDS, summary["logs"]):
        s = log["streams"]["demos_rim_processed_data"]
        assert s["samples"] == n
        assert s["duration_s"] == pytest.approx((n - 1) * dt, rel=5e-3)
        assert s["rate_hz"] == pytest.approx(rate, abs=0.06)
    assert summary["logs"][1]["streams"]["demos_rim_processed_data"]["duration_s"] == pytest.approx(16.67, abs=5e-3)
    warnings = [r.getMessage() for r in caplog.records]
    # records 0-4 disagree with the top-level dt = 0.01018 s by more than 1 %; record 5 is that dt
    assert len(warnings) == 5
    assert all("and the file's sample time dt = 0.01018 s differ by" in w for w in warnings)
    assert "record 1: the record's own sample time proc_data.dt = 0.01347 s" in warnings[1]


def test_lasa_rim_rows_give_the_signals_wiping_yaml_reads(cli, tmp_path):
    result = cli("import", LASA / "demos_rim_processed_data.mat", "--record", "5", "--stream", "robot",
                 "--rows", "X:pos=0:3,quat=3:7,F=7:10,tau=10:13", "--rows", "X_dot:vel=0:3,omega=3:6",
                 "-o", tmp_path / "r5.h5")
    assert result.exit_code == 0, result.output
    import scipy.io

    X = scipy.io.loadmat(LASA / "demos_rim_processed_data.mat")["proc_data"][0, 5]["X"][0, 0]
    with open_log(tmp_path / "r5.h5") as log:
        np.testing.assert_array_equal(log.read_signal("robot/F")[1], X[7:10].T)
        force = np.linalg.norm(log.read_signal("robot/F")[1], axis=1)
    assert force.max() == pytest.approx(25.0, abs=0.1)  # README: maximum |F| of record 5, 25.0 N
    scored = cli("score", tmp_path / "r5.h5", "--task", LASA / "wiping.yaml", "-o", tmp_path / "s5.h5")
    assert scored.exit_code == 0, scored.output


def test_lasa_circular_wiping_labels_renamed(tmp_path):
    summary, out = _import(tmp_path, "lasa-rim-wiping/circular_wiping_dataset.mat", record=0,
                           rename={"True_states": "state"})
    s = summary["streams"]["circular_wiping_dataset"]
    assert s["samples"] == 1238  # README: record 5, its first 1238 samples
    assert s["duration_s"] == pytest.approx(1237 * 0.01018, rel=5e-3)
    with open_log(out) as log:
        state = log.read_signal("circular_wiping_dataset/state")[1]
    assert set(np.unique(state)) <= {1, 2, 3}
