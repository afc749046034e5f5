"""End to end on the real recordings: import, then score (guided motion) and detect-reactions."""

from __future__ import annotations

import csv
import io

import numpy as np
import scipy.io
from test_import_real import import_handover, import_panda

from robconf.io import open_log

REPO_CONFIGS = __import__("pathlib").Path(__file__).resolve().parents[1] / "configs"


def test_score_guided_motion_on_panda_logs(cli, external_data, tmp_path):
    mat = scipy.io.loadmat(external_data / "panda-comanipulation" / "symbol_data_17.mat")["symbol_data"]
    for record in (0, 3, 5):
        log = import_panda(cli, external_data, tmp_path, record)
        scored = tmp_path / f"scored_{record}.h5"
        result = cli("score", log, "--task", REPO_CONFIGS / "guided-motion.yaml", "-o", scored, "--json")
        assert result.exit_code == 0, result.output
        T = mat[0, record]["F"].shape[1]
        with open_log(scored) as out:
            conf = out.read_group("/confidence")
            time, C, phi = conf.datasets["time"], conf.datasets["C"], conf.datasets["phi"]
            # the 0.1 s update grid over the recording (1 kHz, T samples from 0 s)
            np.testing.assert_allclose(np.diff(time), 0.1, atol=1e-9)
            assert time[0] == 0.0 and time[-1] <= (T - 1) / 1000 < time[-1] + 0.1
            assert np.all((C >= 0) & (C <= 1)) and np.all((phi >= 0) & (phi <= 1))
            assert phi.shape == (len(time), 4)
            np.testing.assert_array_equal(phi[:, 3], 1.0)  # force_sensing: the real F/T sensor is never stale
            force = np.linalg.norm(mat[0, record]["F"], axis=0)
            if force.max() < 8.0:  # below the penalty's zero: the critical component stays perfect
                np.testing.assert_array_equal(phi[:, 0], 1.0)
        csv_path = tmp_path / f"conf_{record}.csv"
        assert cli("export", scored, "--group", "confidence", "-o", csv_path).exit_code == 0
        rows = [r for r in csv.reader(io.StringIO(csv_path.read_text())) if r and not r[0].startswith("#")]
        assert rows[0][:2] == ["time", "C"] and len(rows) == len(time) + 1


def test_detect_reactions_on_the_handover(cli, external_data, tmp_path):
    log = import_handover(cli, external_data, tmp_path)
    out = tmp_path / "reactions.h5"
    result = cli("detect-reactions", log, "--signal", "taker/Fz", "--robot-force", "giver/Fz",
                 "--human-force", "none", "-o", out)
    assert result.exit_code == 0, result.output
    # The taker's grip force (-Fz of the taker's sensor) rises to its maximum when the baton
    # is taken: a reaction must start before the grip reaches half of its maximum, within 1 s.
    raw = np.loadtxt(external_data / "kth-handover" / "Wrench_taker_saved.csv", delimiter=",", skiprows=1)
    grip = -raw[:, 2]
    t = np.arange(len(grip)) / 120
    t_half = t[np.argmax(grip >= 0.5 * grip.max())]
    with open_log(out) as res:
        table = res.read_table("/reactions")
    onsets = np.asarray(table["onset"], dtype=float)
    assert len(onsets) >= 1
    hit = (onsets <= t_half) & (onsets >= t_half - 1.0)
    assert hit.any(), (onsets, t_half)
    assert np.asarray(table["peak"], dtype=float)[hit].max() >= 0.5 * grip.max()
    csv_path = tmp_path / "reactions.csv"
    assert cli("export", out, "--group", "reactions", "-o", csv_path).exit_code == 0
    rows = [r for r in csv.reader(io.StringIO(csv_path.read_text())) if r and not r[0].startswith("#")]
    assert "onset" in rows[0] and len(rows) == len(onsets) + 1
