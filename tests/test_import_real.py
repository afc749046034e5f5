"""The real recordings shipped in sample_logs/external import correctly (never skipped)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.io

from robconf.io import open_log

NAMES = ["Fx", "Fy", "Fz", "Tx", "Ty", "Tz"]


def import_panda(cli, external_data, tmp_path, record: int):
    out = tmp_path / f"panda_{record}.h5"
    result = cli("import", external_data / "panda-comanipulation" / "symbol_data_17.mat", "--record", record,
                 "--rate", "1000", "--time-axis", "columns", "--stream", "robot",
                 "--unit", "pos=m", "--unit", "vel=m/s", "--unit", "F=N", "--meta", "subject=panda-17",
                 "--meta", f"recording={record}", "-o", out)
    assert result.exit_code == 0, result.output
    return out


def import_handover(cli, external_data, tmp_path):
    folder = external_data / "kth-handover"
    out = tmp_path / "handover.h5"
    result = cli("import", folder / "Wrench_giver_saved.csv", folder / "Wrench_taker_saved.csv",
                 folder / "Wrench_interaction_saved.csv", "--stream", "giver", "--stream", "taker",
                 "--stream", "interaction", "--rate", "120", "--scale", "giver/Fz=-1", "--scale", "taker/Fz=-1",
                 "--unit", "Fx=N", "--unit", "Fy=N", "--unit", "Fz=N", "--unit", "Tx=N m", "--unit", "Ty=N m",
                 "--unit", "Tz=N m", "--meta", "dataset=KTH handovers", "-o", out)
    assert result.exit_code == 0, result.output
    return out


def test_every_panda_record_equals_the_matlab_arrays(cli, external_data, tmp_path):
    mat = scipy.io.loadmat(external_data / "panda-comanipulation" / "symbol_data_17.mat")["symbol_data"]
    assert mat.shape == (1, 6)
    for record in range(6):
        out = import_panda(cli, external_data, tmp_path, record)
        element = mat[0, record]
        T = element["pos"].shape[1]
        with open_log(out) as log:
            assert log.streams == ["robot"]
            np.testing.assert_allclose(log.stream_time("robot"), np.arange(T) * 0.001, rtol=0, atol=1e-12)
            for sig in ("pos", "vel", "F"):
                time, values = log.read_signal(f"robot/{sig}")
                assert values.shape == (T, 3)
                np.testing.assert_array_equal(values, element[sig].T)  # 3xT in MATLAB, (T, 3) here
            assert log.signal_info("robot/F").unit == "N"
            assert log.meta["recording"] == record and log.meta["subject"] == "panda-17"


def test_kth_handover_is_one_log_with_giver_and_taker_at_120_hz(cli, external_data, tmp_path):
    out = import_handover(cli, external_data, tmp_path)
    folder = external_data / "kth-handover"
    with open_log(out) as log:
        assert sorted(log.streams) == ["giver", "interaction", "taker"]
        for stream in log.streams:
            csv = np.loadtxt(folder / f"Wrench_{stream}_saved.csv", delimiter=",", skiprows=1)
            assert csv.shape == (801, 6)
            time = log.stream_time(stream)
            np.testing.assert_allclose(time, np.arange(801) / 120)
            assert time[-1] == pytest.approx(800 / 120)
            for i, name in enumerate(NAMES):
                sign = -1.0 if (name == "Fz" and stream != "interaction") else 1.0
                np.testing.assert_array_equal(log.read_signal(f"{stream}/{name}")[1], sign * csv[:, i])
            assert log.signal_info(f"{stream}/Tz").unit == "N m"


def test_real_panda_struct_array_without_record_says_how_many(cli, external_data, tmp_path):
    result = cli("import", external_data / "panda-comanipulation" / "symbol_data_17.mat", "--rate", "1000",
                 "-o", tmp_path / "x.h5")
    assert result.exit_code == 2
    assert "symbol_data is a struct array of 6 records" in result.stderr


def test_real_panda_one_log_per_record_template(cli, external_data, tmp_path):
    mat = scipy.io.loadmat(external_data / "panda-comanipulation" / "symbol_data_17.mat")["symbol_data"]
    result = cli("import", external_data / "panda-comanipulation" / "symbol_data_17.mat", "--rate", "1000",
                 "--time-axis", "columns", "--stream", "robot", "-o", tmp_path / "panda_{record}.h5", "--quiet")
    assert result.exit_code == 0, result.output
    for record in range(6):
        with open_log(tmp_path / f"panda_{record}.h5") as log:
            np.testing.assert_array_equal(log.read_signal("robot/F")[1], mat[0, record]["F"].T)
