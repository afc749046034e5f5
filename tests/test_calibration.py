"""Grip sensor model, calibration fit/apply and `robconf calibrate` (docs/method.md §2, issue 3)."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robconf.base import run_step
from robconf.calibration import (
    ApplyCalibration,
    Calibration,
    LoadRecording,
    apply_calibration,
    calibrated_chunks,
    circular_cop,
    fill_map,
    fit_calibration,
    parse_force,
)
from robconf.exceptions import DataError, ModelError, ParameterError, UsageError
from robconf.io import open_log, write_log
from robconf.logdata import LogData
from robconf.simulation import simulate
from robconf.simulation.sensor import SensorModel

SENSOR_SEED = 11


def _write(path: Path, name: str, seed: int, **options) -> Path:
    write_log(path, simulate(name, seed=seed, sensor_seed=SENSOR_SEED, **options))
    return path


@pytest.fixture(scope="module")
def recordings(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("cal")
    return {
        "zero": _write(d / "zero.h5", "sensor-zero", 1, duration=5.0),
        "equil": _write(d / "equil.h5", "sensor-equilibration", 2, duration=12.0),
        "load": _write(d / "load.h5", "sensor-load", 3, duration=20.0),
        "heldout": _write(d / "heldout.h5", "sensor-load", 4, duration=16.0, loads_n=[35.0, 75.0, 125.0, 175.0]),
        "dir": d,
    }


@pytest.fixture(scope="module")
def fitted(recordings) -> Calibration:
    cal, _ = fit_calibration(str(recordings["zero"]), str(recordings["equil"]),
                             [LoadRecording(str(recordings["load"]), signal="robot/F_H")])
    return cal


def _truth(path: Path) -> dict[str, np.ndarray]:
    with open_log(path) as r:
        return r.read_group("/truth/sensor").datasets


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


# --------------------------------------------------------------------------- sensor model
def test_sensor_model_is_deterministic_and_physical():
    a, b = SensorModel(seed=3), SensorModel(seed=3)
    assert np.array_equal(a.offset, b.offset) and np.array_equal(a.dead, b.dead)
    assert not np.array_equal(a.sensitivity, SensorModel(seed=4).sensitivity)
    assert a.shape == (32, 32) and a.dead.sum() == 3 and a.hot.sum() == 2
    assert (a.offset[a.hot] > a.cell_max / 2).all()
    p = np.zeros((50, 32, 32), np.float32)
    p[:, :, :] = 500.0  # far beyond full scale: clipped
    raw = a.raw_counts(p, np.random.default_rng(0))
    assert raw.dtype == np.uint8 and raw.max() == 127
    live = ~(a.dead | a.hot)
    assert (raw[:, live] == 127).all()
    # Dead cells never respond: the same reading loaded or not (noise aside).
    zero = a.raw_counts(np.zeros_like(p), np.random.default_rng(1))
    assert np.abs(raw[:, a.dead].mean(0) - zero[:, a.dead].mean(0)).max() < 0.5
    # Power-law response: 100 counts above offset at the reference pressure.
    assert a.response(np.float32(50.0)) == pytest.approx(100.0)
    assert a.response(np.float32(25.0)) == pytest.approx(100.0 * 0.5 ** 0.75, rel=1e-5)
    # True force: Σ p · area.
    assert a.true_force(np.full((1, 32, 32), 10.0))[0] == pytest.approx(10e3 * 1024 * 0.004 ** 2)
    stream = a.grip_stream(np.arange(50) / 100.0, raw)
    assert stream.attrs["cell_max"] == 127 and stream.attrs["wrap_axis"] == 2 and stream.units["pressure"] == "count"
    truth = a.truth()
    assert {"offset", "noise", "gain", "dead", "hot", "sensitivity"} <= set(truth)


def test_simulate_sensor_zero_cli(cli, tmp_path):
    out = tmp_path / "z.h5"
    res = cli("simulate", "sensor-zero", "-o", out, "--seed", "1", "--duration", "2")
    assert res.exit_code == 0, res.output
    with open_log(out) as r:
        _, raw = r.read_signal("grip/pressure")
        assert raw.shape == (200, 32, 32) and raw.dtype == np.uint8
        assert r.stream_attrs("grip")["cell_max"] == 127
        assert r.has("/truth/sensor/offset")


# --------------------------------------------------------------------------- fit vs truth
def test_fit_matches_truth(recordings, fitted):
    truth = _truth(recordings["zero"])
    dead, hot = truth["dead"].astype(bool), truth["hot"].astype(bool)
    assert np.array_equal(fitted.dead, dead), "every dead cell found, no false ones"
    assert np.array_equal(fitted.hot, hot)
    live = ~(dead | hot)
    assert np.abs(fitted.offset[live] - truth["offset"][live]).max() < 1.0
    gain_err = np.abs(fitted.gain[live] / truth["gain"][live] - 1.0)
    assert np.median(gain_err) < 0.05
    assert np.percentile(gain_err, 95) < 0.10
    assert fitted.force_model == "power"
    assert fitted.info["force_fit"]["r2"] > 0.98


def test_heldout_force_within_5_percent(recordings, fitted):
    with open_log(recordings["heldout"]) as r:
        _, raw = r.read_signal("grip/pressure")
        true_f = r.read_group("/truth/load").datasets["force"]
    force = fitted.apply_frames(raw).force
    for level in (35.0, 75.0, 125.0, 175.0):
        held = np.abs(true_f - level) < 1e-6
        assert held.sum() > 50
        assert abs(np.mean(force[held]) - level) / level < 0.05, level
    loaded = true_f > 20
    assert np.median(np.abs(force[loaded] - true_f[loaded]) / true_f[loaded]) < 0.05


def test_linear_model_and_constant_load(recordings, tmp_path, caplog):
    single = _write(tmp_path / "l80.h5", "sensor-load", 9, duration=8.0, loads_n=[80.0])
    cal, _ = fit_calibration(str(recordings["zero"]), str(recordings["equil"]),
                             [LoadRecording(str(single), value=80.0)], model="linear")
    assert cal.force_model == "linear" and cal.force_coef[1] == 1.0
    with open_log(single) as r:
        _, raw = r.read_signal("grip/pressure")
        true_f = r.read_group("/truth/load").datasets["force"]
    f = cal.apply_frames(raw).force
    held = np.abs(true_f - 80.0) < 1e-6
    assert abs(f[held].mean() - 80.0) < 0.05 * 80.0
    # The power law with one load level cannot fit an exponent: fixed at 1 and reported.
    with caplog.at_level("WARNING", logger="robconf"):
        cal_p, _ = fit_calibration(str(recordings["zero"]), None, [LoadRecording(str(single), value=80.0)])
    assert cal_p.force_coef[1] == 1.0
    assert any("one load level" in r.getMessage() for r in caplog.records if r.levelname == "WARNING")
    assert "warnings" not in cal_p.info


# --------------------------------------------------------------------------- apply
def _reference_apply(raw, cal):
    """Plain per-cell, per-frame reference of docs/method.md §2's formulas."""
    T, rows, cols = raw.shape
    bad = cal.dead | cal.hot
    p = np.zeros((T, rows, cols))
    for t in range(T):
        for i in range(rows):
            for j in range(cols):
                if not bad[i, j]:
                    floor = cal.offset[i, j] + cal.noise_k * cal.noise[i, j]
                    p[t, i, j] = max(0.0, raw[t, i, j] - floor) * cal.gain[i, j]
        for i in range(rows):  # one bad cell (no bad neighbours in these tests): mean of its 8 neighbours
            for j in range(cols):
                if bad[i, j]:
                    vals = [p[t, i + di, (j + dj) % cols] for di in (-1, 0, 1) for dj in (-1, 0, 1)
                            if (di or dj) and 0 <= i + di < rows]
                    p[t, i, j] = np.mean(vals)
    total = p.sum(axis=(1, 2))
    live = [(i, j) for i in range(rows) for j in range(cols) if not bad[i, j]]
    active = np.array([sum(raw[t, i, j] > cal.active_threshold for i, j in live) for t in range(T)])
    sat = np.array([sum(raw[t, i, j] >= cal.cell_max for i, j in live) for t in range(T)])
    angle = np.full(T, np.nan)
    axial = np.full(T, np.nan)
    for t in range(T):
        if total[t] > 0:
            x = sum(p[t, i, j] * np.cos(2 * np.pi * (j + 0.5) / cols) for i in range(rows) for j in range(cols))
            y = sum(p[t, i, j] * np.sin(2 * np.pi * (j + 0.5) / cols) for i in range(rows) for j in range(cols))
            angle[t] = np.arctan2(y, x) % (2 * np.pi)
            moment = sum(p[t, i, j] * (i + 0.5) * cal.cell_pitch_m for i in range(rows) for j in range(cols))
            axial[t] = moment / total[t]
    return p, total, active, sat, angle, axial


def _small_calibration(rng, rows=5, cols=7):
    dead = np.zeros((rows, cols), bool)
    hot = np.zeros((rows, cols), bool)
    dead[2, 0] = True  # on the wrap seam: filled from column cols-1 too
    hot[0, 4] = True
    return Calibration(
        offset=rng.uniform(2, 6, (rows, cols)), noise=rng.uniform(0.3, 1.5, (rows, cols)),
        gain=rng.uniform(0.7, 1.4, (rows, cols)), dead=dead, hot=hot, cell_max=127, wrap_axis=2,
        cell_pitch_m=0.004, force_model="power", force_coef=[0.01, 1.2],
    )


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2 ** 31 - 1), T=st.integers(1, 6))
def test_apply_frames_matches_reference(seed, T):
    rng = np.random.default_rng(seed)
    cal = _small_calibration(rng)
    raw = rng.integers(0, 128, (T, 5, 7)).astype(np.uint8)
    raw[rng.random(raw.shape) < 0.3] = 0
    fr = cal.apply_frames(raw)
    p, total, active, sat, angle, axial = _reference_apply(raw, cal)
    np.testing.assert_allclose(fr.pressure, p, rtol=1e-4, atol=1e-3)
    np.testing.assert_allclose(fr.total, total, rtol=1e-4, atol=1e-3)
    np.testing.assert_array_equal(fr.active_cells, active)
    np.testing.assert_array_equal(fr.saturated_cells, sat)
    ok = np.isfinite(angle)
    assert np.array_equal(np.isfinite(fr.cop_angle), ok)
    diff = np.angle(np.exp(1j * (fr.cop_angle[ok] - angle[ok])))
    assert np.abs(diff).max() < 1e-4
    np.testing.assert_allclose(fr.cop_axial[ok], axial[ok], rtol=1e-4)
    np.testing.assert_allclose(fr.contact_area, active * 0.004 ** 2, rtol=1e-6)
    pos = total > 0
    np.testing.assert_allclose(fr.force[pos], 0.01 * total[pos] ** 1.2, rtol=1e-3)
    # the features alone (gains and fill folded into the weights): the same, and no cube
    fe = cal.apply_frames(raw, cells=False)
    assert fe.pressure is None
    np.testing.assert_array_equal(fe.total, fr.total)
    for key in ("active_cells", "saturated_cells", "contact_area", "cop_axial", "cop_angle", "force"):
        np.testing.assert_array_equal(getattr(fe, key), getattr(fr, key), err_msg=key)


def test_fill_respects_wrap_axis():
    bad = np.zeros((4, 6), bool)
    bad[1, 0] = True
    targets, sources, weights = fill_map(bad, wrap_axis=2)
    assert targets.tolist() == [6]
    got = {int(s) for s, w in zip(sources[0], weights[0]) if w > 0}
    expect = {r * 6 + c for r in (0, 1, 2) for c in (5, 0, 1)} - {6}
    assert got == expect
    assert weights[0].sum() == pytest.approx(1.0)
    # Without wrap the seam column is not a neighbour.
    _, src2, w2 = fill_map(bad, wrap_axis=None)
    assert {int(s) for s, w in zip(src2[0], w2[0]) if w > 0} == {0, 1, 7, 12, 13}
    # A 3x3 block of bad cells is filled from its rim inward (every weight row sums to 1).
    block = np.zeros((7, 7), bool)
    block[2:5, 2:5] = True
    t, s, w = fill_map(block)
    assert len(t) == 9 and np.allclose(w.sum(axis=1), 1.0)
    assert not block.ravel()[s[w > 0]].any(), "fills come from live cells only"


def test_circular_cop_across_the_seam():
    cols = 32
    frame = np.zeros((1, 32, cols), np.float32)
    frame[0, 10:14, [0, 1, cols - 2, cols - 1]] = 5.0  # split across the first and last columns
    angle = circular_cop(frame.sum(axis=1))[0]
    assert min(angle, 2 * np.pi - angle) < 1e-5, "the seam (0 = 2π), not the middle of the bar"
    assert 0 <= angle < 2 * np.pi
    # Uneven split: leaning towards column 0 gives a small positive angle.
    frame[0, 10:14, 1] = 9.0
    a2 = circular_cop(frame.sum(axis=1))[0]
    assert 0 < a2 < 2 * np.pi / cols
    # The same through apply_frames with a real calibration of a simulated sensor.
    sensor = SensorModel(seed=5, n_dead=0, n_hot=0)
    cal = Calibration(sensor.offset, sensor.noise_sd, sensor.expected_gain(), sensor.dead, sensor.hot,
                      cell_pitch_m=sensor.cell_pitch_m)
    p = np.zeros((20, 32, 32), np.float32)
    p[:, 8:20, [0, 1, 2, 29, 30, 31]] = 20.0
    fr = cal.apply_frames(sensor.raw_counts(p, np.random.default_rng(0)))
    dist = np.abs(np.angle(np.exp(1j * fr.cop_angle)))
    assert dist.max() < 0.05
    # A pattern centred on column k gives (k + 0.5)·2π/cols.
    for k in (0, 7, 16, 31):
        c = np.zeros((1, cols))
        c[0, [(k - 1) % cols, k, (k + 1) % cols]] = [1, 2, 1]
        assert circular_cop(c)[0] == pytest.approx((k + 0.5) * 2 * np.pi / cols, abs=1e-5)
    assert np.isnan(circular_cop(np.zeros((1, cols)))[0])


def _apply(src: Path, cal, dest: Path, **params):
    """``calibrate-apply`` through the library, written to ``dest``; returns the result."""
    return run_step(ApplyCalibration(cal, **params), src, dest)


def test_streaming_apply_equals_whole(recordings, fitted, tmp_path):
    out1, out2 = tmp_path / "a.h5", tmp_path / "b.h5"
    _apply(recordings["heldout"], fitted, out1, pressure="float32")
    _apply(recordings["heldout"], fitted, out2, chunk=37, pressure="float32")
    with open_log(out1) as a, open_log(out2) as b, open_log(recordings["heldout"]) as src:
        ga, gb = a.read_group("/calibrated/grip"), b.read_group("/calibrated/grip")
        _, raw = src.read_signal("grip/pressure")
        whole = fitted.apply_frames(raw)
        for key in ("time", "pressure", "total", "force", "active_cells", "contact_area", "cop_axial", "cop_angle",
                    "saturated_cells"):
            # Sums and filled cells may differ in the last float32 bit (BLAS blocking).
            np.testing.assert_allclose(ga.datasets[key], gb.datasets[key], rtol=1e-5, atol=1e-6)
        for key in ("active_cells", "saturated_cells"):
            np.testing.assert_array_equal(ga.datasets[key], gb.datasets[key])
        np.testing.assert_allclose(ga.datasets["pressure"], whole.pressure, rtol=1e-5, atol=1e-6)
        assert ga.datasets["pressure"].dtype == np.float32
        assert "robconf_version" in ga.attrs and json.loads(ga.attrs["inputs"])[0]["sha256"]


def test_calibration_file_round_trip(fitted, tmp_path):
    path = tmp_path / "cal.h5"
    fitted.save(path)
    back = Calibration.load(path)
    for key in ("offset", "noise", "gain", "dead", "hot"):
        np.testing.assert_array_equal(getattr(back, key), getattr(fitted, key))
    np.testing.assert_array_equal(back.force_coef, fitted.force_coef)
    assert back.force_model == fitted.force_model and back.cell_pitch_m == fitted.cell_pitch_m
    assert back.info["force_fit"]["r2"] == pytest.approx(fitted.info["force_fit"]["r2"])
    raw = np.random.default_rng(0).integers(0, 100, (4, 32, 32)).astype(np.uint8)
    np.testing.assert_array_equal(back.apply_frames(raw).force, fitted.apply_frames(raw).force)
    with pytest.raises(ModelError):
        back.check_compatible((8, 16), "x.h5:/streams/grip/pressure")


def test_parse_force():
    assert parse_force("50N") == 50.0 and parse_force("0.2kN") == 200.0 and parse_force(" 12 ") == 12.0
    with pytest.raises(UsageError):
        parse_force("fifty")


# --------------------------------------------------------------------------- CLI
def test_cli_fit_and_apply(cli, recordings, tmp_path):
    cal = tmp_path / "cal.h5"
    res = cli("calibrate", "fit", "--zero", recordings["zero"], "--equilibration", recordings["equil"],
              "--load", recordings["load"], "--load-signal", "robot/F_H", "-o", cal, "--json")
    assert res.exit_code == 0, res.output
    summary = json.loads(res.stdout)
    truth = _truth(recordings["zero"])
    assert sorted(map(tuple, summary["dead_cells"])) == sorted(map(tuple, np.argwhere(truth["dead"]).tolist()))
    assert summary["r2"] > 0.98 and summary["force_model"] == "power"
    res = cli("calibrate", "fit", "--zero", recordings["zero"], "--equilibration", recordings["equil"], "-o",
              tmp_path / "cal_nf.h5")
    assert res.exit_code == 0 and "dead cells" in res.stdout
    out = tmp_path / "out.h5"
    res = cli("calibrate", "apply", recordings["heldout"], "--calibration", cal, "-o", out, "--json",
              "--pressure", "float32")
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["frames"] == 1600
    with open_log(out) as r:
        g = r.read_group("/calibrated/grip")
        for key in ("time", "pressure", "total", "force", "active_cells", "contact_area", "cop_axial", "cop_angle",
                    "saturated_cells"):
            assert len(g.datasets[key]) == 1600, key
        assert g.datasets["pressure"].shape == (1600, 32, 32)
        assert r.has("/streams/grip/pressure")  # the input's content is kept
    # In place, re-run replaces the group only.
    copy = tmp_path / "copy.h5"
    copy.write_bytes(out.read_bytes())
    res = cli("calibrate", "apply", copy, "--calibration", cal, "--in-place", "--active-threshold", "40", "-q")
    assert res.exit_code == 0, res.output
    with open_log(copy) as r:
        assert r.group_attrs("/calibrated/grip")["active_threshold"] == 40.0


def _fails(res, code: int, text: str, out: Path | None = None):
    assert res.exit_code == code, (res.exit_code, res.output)
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), res.stderr
    assert text in lines[0], lines[0]
    assert "Traceback" not in res.output
    if out is not None:
        assert not out.exists()


def test_bad_calibration_shape(cli, fitted, simple_log, tmp_path):
    cal = tmp_path / "cal.h5"
    fitted.save(cal)
    before = _digest(simple_log)
    out = tmp_path / "o.h5"
    _fails(cli("calibrate", "apply", simple_log, "--calibration", cal, "-o", out), 3, "32x32 sensor", out)
    assert _digest(simple_log) == before


def test_bad_inputs_fit(cli, recordings, simple_log, tmp_path):
    d = tmp_path
    zero, equil, load = recordings["zero"], recordings["equil"], recordings["load"]
    out = d / "cal.h5"
    hand = _write(d / "hand.h5", "sensor-zero", 5, duration=2.0, hand_on=True)
    _fails(cli("calibrate", "fit", "--zero", hand, "-o", out), 3, "zero recording looks loaded", out)
    dull = _write(d / "dull.h5", "sensor-equilibration", 6, duration=3.0, levels_kpa=[0.0])
    _fails(cli("calibrate", "fit", "--zero", zero, "--equilibration", dull, "-o", out), 3, "no cell responds", out)
    noload = _write(d / "noload.h5", "sensor-load", 7, duration=3.0, loads_n=[0.0])
    _fails(cli("calibrate", "fit", "--zero", zero, "--load", noload, "--load-signal", "robot/F_H", "-o", out), 3,
           "zero load", out)
    _fails(cli("calibrate", "fit", "--zero", zero, "--load", load, "--load-value", "0N", "-o", out), 2, "> 0", out)
    _fails(cli("calibrate", "fit", "--zero", zero, "--load", load, "-o", out), 2, "known load", out)
    _fails(cli("calibrate", "fit", "--zero", zero, "--model", "cubic", "-o", out), 2, "--model", out)
    _fails(cli("calibrate", "fit", "--zero", zero, "-o", d / "nofolder" / "c.h5"), 2, "output folder does not exist")
    _fails(cli("calibrate", "fit", "--zero", zero, "--load", load, "--load-signal", "robot/nope", "-o", out), 3,
           "missing signal", out)
    _fails(cli("calibrate", "fit", "--zero", zero, "--equilibration", simple_log, "-o", out), 3, "same sensor", out)
    # Usable with a warning: tight gain bounds clip gains, reported.
    res = cli("calibrate", "fit", "--zero", zero, "--equilibration", equil, "--gain-min", "0.95", "--gain-max", "1.05",
              "-o", out, "--json")
    assert res.exit_code == 0, res.output
    s = json.loads(res.stdout)
    assert s["gains_clipped_low"] + s["gains_clipped_high"] > 0
    assert "warnings" not in s
    warned = [ln for ln in res.stderr.splitlines() if ln.startswith("warning: ")]
    assert any("gains clipped to the bounds 0.95..1.05" in ln for ln in warned), res.stderr


def _over_max_log(path: Path) -> Path:
    sensor = SensorModel(seed=SENSOR_SEED)
    raw = sensor.raw_counts(np.full((30, 32, 32), 5.0, np.float32), np.random.default_rng(0))
    raw[17, 3, 4] = 200  # above cell_max 127
    write_log(path, LogData(streams={"grip": sensor.grip_stream(np.arange(30) / 100.0, raw)}))
    return path


def test_raw_above_cell_max(cli, fitted, recordings, tmp_path):
    bad = _over_max_log(tmp_path / "over.h5")
    cal = tmp_path / "cal.h5"
    fitted.save(cal)
    out = tmp_path / "o.h5"
    before = _digest(bad)
    _fails(cli("calibrate", "apply", bad, "--calibration", cal, "-o", out), 3, "above cell_max", out)
    assert "[17]" in cli("calibrate", "apply", bad, "--calibration", cal, "-o", out).stderr
    _fails(cli("calibrate", "fit", "--zero", bad, "-o", out), 3, "above cell_max", out)
    assert _digest(bad) == before
    with pytest.raises(DataError):
        fitted.apply_frames(np.full((2, 32, 32), 128, np.int16))


def test_bad_inputs_apply(cli, recordings, simple_log, tmp_path):
    out = tmp_path / "o.h5"
    _fails(cli("calibrate", "apply", recordings["heldout"], "-o", out), 2,
           "--calibration must be a Calibration or a file path, got None", out)
    _fails(cli("calibrate", "apply", recordings["heldout"], "--calibration", simple_log, "-o", out), 3,
           "not a robconf calibration file", out)
    _fails(cli("calibrate", "apply", recordings["heldout"], "--calibration", tmp_path / "none.h5", "-o", out), 2,
           "does not exist", out)
    _fails(cli("calibrate", "apply", recordings["heldout"], "--calibration", simple_log), 2, "missing output", None)


def test_cell_power_model_independent_of_contact_area(recordings, fitted, tmp_path):
    """A per-cell power law predicts a load of another footprint; the total's power law cannot."""
    cal, _ = fit_calibration(str(recordings["zero"]), str(recordings["equil"]),
                             [LoadRecording(str(recordings["load"]), signal="robot/F_H")], model="cell-power")
    assert cal.force_model == "cell-power" and 1.0 < cal.force_coef[1] < 1.6
    assert cal.info["force_fit"]["r2"] > 0.98
    narrow = _write(tmp_path / "narrow.h5", "sensor-load", 12, duration=9.0, band_rows=[12, 18], loads_n=[30.0, 60.0])
    with open_log(narrow) as r:
        _, raw = r.read_signal("grip/pressure")
        true_f = r.read_group("/truth/load").datasets["force"]
    f_cell = cal.apply_frames(raw).force
    f_total = fitted.apply_frames(raw).force
    for level in (30.0, 60.0):
        held = np.abs(true_f - level) < 1e-6
        assert abs(f_cell[held].mean() - level) / level < 0.05
    held = np.abs(true_f - 60.0) < 1e-6
    assert abs(f_total[held].mean() - 60.0) / 60.0 > 0.08
    # Round trip keeps the model; the on-the-fly force equals a plain per-cell evaluation.
    path = tmp_path / "cp.h5"
    cal.save(path)
    back = Calibration.load(path)
    fr = back.apply_frames(raw[:50])
    a, b = back.force_coef
    expect = a * (fr.pressure.astype(np.float64) ** b).sum(axis=(1, 2))
    np.testing.assert_allclose(fr.force, expect, rtol=1e-4)


def test_cli_features_by_default_and_load_values(cli, recordings, tmp_path):
    cal = tmp_path / "cal.h5"
    res = cli("calibrate", "fit", "--zero", recordings["zero"], "--load", recordings["load"], "--load",
              recordings["heldout"], "--load-value", "50N", "--load-value", "70N", "--load-value", "80N", "-o", cal)
    _fails(res, 2, "--load-value must be one value for all 2 known-load recordings", cal)
    res = cli("calibrate", "fit", "--zero", recordings["zero"], "--load", recordings["load"], "--load-signal",
              "robot/F_H", "--load-value", "50N", "-o", cal)
    _fails(res, 2, "--load-value must be None when load_signal is given", cal)
    res = cli("calibrate", "fit", "--zero", recordings["zero"], "--equilibration", recordings["equil"], "--load",
              recordings["load"], "--load-signal", "robot/F_H", "--model", "linear", "-o", cal, "-q")
    assert res.exit_code == 0 and res.stdout == ""
    out = tmp_path / "o.h5"
    res = cli("calibrate", "apply", recordings["heldout"], "--calibration", cal, "-o", out, "--json")
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["pressure"] is None
    with open_log(out) as r:
        assert not r.has("/calibrated/grip/pressure")
        assert Calibration.from_log(r).force_model == "linear"  # the copy of the calibration used
        assert len(r.read_signal("/calibrated/grip/force")[1]) == 1600
        assert Calibration.load(cal).force_model == "linear"


def test_simulate_sensor_options_validated(cli, tmp_path):
    out = tmp_path / "x.h5"
    for args in (["sensor-zero", "--set", "sensor_seed=-1"], ["sensor-equilibration", "--set", "levels_kpa=[-3]"],
                 ["sensor-load", "--set", "band_rows=[20,10]"], ["sensor-load", "--duration", "0"]):
        res = cli("simulate", *args, "-o", out)
        _fails(res, 2, "", out)
    # Same sensor_seed, same sensor; the recording seed changes only the noise.
    a = simulate("sensor-zero", seed=1, sensor_seed=4, duration=1.0)
    b = simulate("sensor-zero", seed=2, sensor_seed=4, duration=1.0)
    np.testing.assert_array_equal(a.truth["sensor"]["offset"], b.truth["sensor"]["offset"])
    assert not np.array_equal(a.streams["grip"].signals["pressure"], b.streams["grip"].signals["pressure"])
    load = simulate("sensor-load", seed=1, sensor_seed=4, duration=6.0, loads_n=[40.0])
    f = load.streams["robot"].signals["F_H"]
    assert load.streams["robot"].units["F_H"] == "N" and 38 < np.percentile(f, 90) < 42


def test_zero_with_a_passing_touch_warns(cli, tmp_path):
    sensor = SensorModel(seed=SENSOR_SEED)
    p = np.zeros((300, 32, 32), np.float32)
    p[240:270, 10:20, 5:15] = 20.0  # 10 % of the frames touched
    raw = sensor.raw_counts(p, np.random.default_rng(3))
    path = tmp_path / "touch.h5"
    write_log(path, LogData(streams={"grip": sensor.grip_stream(np.arange(300) / 100.0, raw)}))
    res = cli("calibrate", "fit", "--zero", path, "-o", tmp_path / "c.h5", "--json")
    assert res.exit_code == 0, res.output
    assert "warnings" not in json.loads(res.stdout)
    warned = [ln for ln in res.stderr.splitlines() if ln.startswith("warning: ")]
    assert len(warned) == 1 and "10.0 % of zero-recording frames show load" in warned[0], res.stderr
    cal = Calibration.load(tmp_path / "c.h5")
    live = ~(sensor.dead | sensor.hot)
    assert np.abs(cal.offset[live] - sensor.offset[live]).max() < 1.0


def test_check_log_for_on_the_fly_use(fitted, recordings, simple_log):
    with open_log(recordings["heldout"]) as r:
        where = fitted.check_log(r)
        assert where.endswith(":/streams/grip/pressure")
        chunks = [fitted.apply_frames(v, where=where).total for _, v in r.iter_signal("grip/pressure", chunk=500)]
        assert sum(len(c) for c in chunks) == 1600
    with open_log(simple_log) as r:
        with pytest.raises(ModelError):
            fitted.check_log(r)
        with pytest.raises(DataError):
            fitted.check_log(r, "robot/F_H")


# --------------------------------------------------------------------------- compression of the pressure
@pytest.mark.parametrize("compression", ["gzip", "lzf"])
def test_compressed_pressure_reads_back_identical(recordings, fitted, tmp_path, compression):
    plain, packed = tmp_path / "plain.h5", tmp_path / f"{compression}.h5"
    # 300-frame chunks straddle the 256-frame HDF5 chunks of the pressure dataset.
    _apply(recordings["heldout"], fitted, plain, chunk=300, pressure="float32")
    _apply(recordings["heldout"], fitted, packed, chunk=300, compression=compression, pressure="float32")
    with open_log(plain) as a, open_log(packed) as b, open_log(recordings["heldout"]) as src:
        ga, gb = a.read_group("/calibrated/grip"), b.read_group("/calibrated/grip")
        assert sorted(ga.datasets) == sorted(gb.datasets)
        for key, value in ga.datasets.items():
            assert gb.datasets[key].dtype == value.dtype, key
            np.testing.assert_array_equal(gb.datasets[key], value, err_msg=key)
        # Both equal the uncompressed computation of the whole recording.
        _, raw = src.read_signal("grip/pressure")
        expect = np.empty(raw.shape, np.float32)
        for start in range(0, len(raw), 300):
            fitted.apply_frames(raw[start:start + 300], out=expect[start:start + 300])
        np.testing.assert_array_equal(gb.datasets["pressure"], expect)
        params_a, params_b = json.loads(ga.attrs["parameters"]), json.loads(gb.attrs["parameters"])
        assert params_a.pop("compression") == "none" and params_b.pop("compression") == compression
        assert params_a == params_b
    # The calibrated cube is mostly zeros away from the load: the filter shrinks the file.
    assert packed.stat().st_size < 0.8 * plain.stat().st_size


def test_compression_bad_values(cli, recordings, fitted, tmp_path):
    cal = tmp_path / "cal.h5"
    fitted.save(cal)
    out = tmp_path / "o.h5"
    before = _digest(recordings["heldout"])
    _fails(cli("calibrate", "apply", recordings["heldout"], "--calibration", cal, "-o", out, "--compression", "zip"),
           2, "--compression must be one of 'none', 'gzip', 'lzf' or None, got 'zip'", out)
    _fails(cli("calibrate", "apply", recordings["heldout"], "--calibration", cal, "-o", out,
               "--compression", "gzip"), 2, "--compression must be None when the pressure cube is not stored", out)
    with pytest.raises(ParameterError, match="compression must be one of"):
        apply_calibration(str(recordings["heldout"]), fitted, compression="zstd")
    with pytest.raises(ParameterError, match=r"compression must be None .* \(parameter compression of calibrate"):
        _apply(recordings["heldout"], fitted, out, compression="lzf")
    assert not out.exists() and _digest(recordings["heldout"]) == before
    res = cli("calibrate", "apply", recordings["heldout"], "--calibration", cal, "-o", out, "--compression", "gzip",
              "--pressure", "float32", "--json")
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["frames"] == 1600
    with open_log(out) as r:
        assert json.loads(r.group_attrs("/calibrated/grip")["parameters"])["compression"] == "gzip"


# --------------------------------------------------------------------------- oblong cells (issue 18)
def _plain_calibration(rows: int, cols: int, wrap_axis: int | None, pitch) -> Calibration:
    """Offset 0, noise 0, gain 1, no bad cells: p is the raw count."""
    zeros = np.zeros((rows, cols))
    return Calibration(offset=zeros, noise=zeros, gain=np.ones((rows, cols)), dead=zeros.astype(bool),
                       hot=zeros.astype(bool), wrap_axis=wrap_axis, cell_pitch_m=pitch)


def test_pitch_pair_contact_area_and_axial_cop():
    # rows along the bar (wrap axis 2): cells 5 mm along, 2 mm around
    cal = _plain_calibration(4, 6, 2, [0.005, 0.002])
    raw = np.zeros((1, 4, 6), np.uint8)
    raw[0, 1, 2] = 30  # row 1: centre 1.5 pitches = 7.5 mm
    raw[0, 3, 4] = 90  # row 3: centre 3.5 pitches = 17.5 mm
    fr = cal.apply_frames(raw)
    assert fr.active_cells[0] == 2  # both above 25
    assert fr.contact_area[0] == pytest.approx(2 * 0.005 * 0.002, rel=1e-6)
    assert fr.cop_axial[0] == pytest.approx((30 * 0.0075 + 90 * 0.0175) / 120, rel=1e-6)
    assert cal.pitch == (0.005, 0.002) and cal.area_unit == "m^2" and cal.length_unit == "m"
    # the rows wrap (wrap axis 1): the columns run along the bar, so the axial CoP is over columns
    cal1 = _plain_calibration(6, 4, 1, [0.005, 0.002])
    fr1 = cal1.apply_frames(np.ascontiguousarray(raw.transpose(0, 2, 1)))
    assert fr1.cop_axial[0] == pytest.approx(fr.cop_axial[0], rel=1e-6)
    assert fr1.cop_angle[0] == pytest.approx(fr.cop_angle[0], abs=1e-6)
    assert fr1.contact_area[0] == pytest.approx(fr.contact_area[0], rel=1e-6)
    # one number is square cells
    square = _plain_calibration(4, 6, 2, 0.003).apply_frames(raw)
    assert square.contact_area[0] == pytest.approx(2 * 0.003 ** 2, rel=1e-6)
    assert square.cop_axial[0] == pytest.approx((30 * 1.5 + 90 * 3.5) / 120 * 0.003, rel=1e-6)


def test_pitch_pair_from_the_simulator_through_fit_apply_and_back(tmp_path):
    pitch = [0.005, 0.004]
    zero = _write(tmp_path / "zero.h5", "sensor-zero", 1, duration=3.0, cell_pitch_m=pitch)
    load = _write(tmp_path / "load.h5", "sensor-load", 3, duration=8.0, cell_pitch_m=pitch)
    with open_log(zero) as r:
        np.testing.assert_array_equal(r.stream_attrs("grip")["cell_pitch_m"], pitch)
    cal, _ = fit_calibration(str(zero), None, [LoadRecording(str(load), signal="robot/F_H")])
    assert cal.pitch == (0.005, 0.004)
    cal.save(tmp_path / "cal.h5")
    back = Calibration.load(tmp_path / "cal.h5")
    assert back.pitch == (0.005, 0.004)
    out = tmp_path / "out.h5"
    run_step(ApplyCalibration(back), load, out)
    with open_log(out) as r:
        g = r.read_group("/calibrated/grip")
        np.testing.assert_array_equal(g.attrs["cell_pitch_m"], pitch)
        active = g.datasets["active_cells"]
        np.testing.assert_allclose(g.datasets["contact_area"], active * 0.005 * 0.004, rtol=1e-6)
        assert Calibration.from_log(r).pitch == (0.005, 0.004)
    # the simulated load is a cuff over rows 8..23: its axial CoP is near the band's middle (row 16)
    cop = g.datasets["cop_axial"][g.datasets["total"] > 1000]
    assert np.median(cop) == pytest.approx(16 * 0.005, rel=0.05)


@pytest.mark.parametrize(("pitch", "message"), [
    (0.0, "cell_pitch_m must be > 0 m, got 0.0"),
    (-0.004, "cell_pitch_m must be > 0 m, got -0.004"),
    (np.array([0.004, 0.004, 0.004]), "cell_pitch_m has 3 values"),
    ("4mm", "cell_pitch_m must be a number or a pair [along, around] in m, got '4mm'"),
])
def test_bad_pitch_is_refused(cli, recordings, fitted, tmp_path, pitch, message):
    import h5py

    bad = tmp_path / "zero.h5"
    bad.write_bytes(recordings["zero"].read_bytes())
    with h5py.File(bad, "r+") as f:
        f["streams/grip"].attrs["cell_pitch_m"] = pitch
    before = _digest(bad)
    out = tmp_path / "cal.h5"
    _fails(cli("calibrate", "fit", "--zero", bad, "-o", out), 3, message, out)
    cal = tmp_path / "good_cal.h5"
    fitted.save(cal)
    _fails(cli("calibrate", "apply", bad, "--calibration", cal, "-o", out), 3, message, out)
    assert _digest(bad) == before
    with pytest.raises(ModelError, match="cell_pitch_m"):
        Calibration(offset=fitted.offset, noise=fitted.noise, gain=fitted.gain, dead=fitted.dead, hot=fitted.hot,
                    cell_pitch_m=pitch)
    res = cli("simulate", "sensor-zero", "-o", tmp_path / "s.h5", "--set",
              f"cell_pitch_m={json.dumps(pitch.tolist() if isinstance(pitch, np.ndarray) else pitch)}")
    _fails(res, 2, "cell_pitch_m", tmp_path / "s.h5")


def test_pressure_int8_is_refused(cli, recordings, fitted, tmp_path):
    cal = tmp_path / "cal.h5"
    fitted.save(cal)
    out = tmp_path / "o.h5"
    _fails(cli("calibrate", "apply", recordings["heldout"], "--calibration", cal, "-o", out, "--pressure", "int8"),
           2, "--pressure must be one of 'float32', 'float16'", out)
    with pytest.raises(ParameterError, match="pressure must be one of"):
        apply_calibration(str(recordings["heldout"]), fitted, pressure=True)


# --------------------------------------------------------------------------- features by default, the cube on request
def test_features_and_calibration_by_default_cube_on_request(recordings, fitted, tmp_path):
    outs = {}
    for dtype in (None, "float32", "float16"):
        outs[dtype] = tmp_path / f"{dtype}.h5"
        run_step(ApplyCalibration(fitted, pressure=dtype), recordings["heldout"], outs[dtype])
    with open_log(outs[None]) as a, open_log(outs["float32"]) as b, open_log(outs["float16"]) as c:
        ga, gb, gc = (r.read_group("/calibrated/grip") for r in (a, b, c))
        assert "pressure" not in ga.datasets and ga.attrs["pressure_dtype"] == "none"
        for key in _FEATURE_KEYS:  # the features do not depend on whether the cube is stored
            np.testing.assert_array_equal(ga.datasets[key], gb.datasets[key], err_msg=key)
            np.testing.assert_array_equal(ga.datasets[key], gc.datasets[key], err_msg=key)
        # the embedded copy is the calibration used
        embedded = Calibration.from_log(a)
        for key in ("offset", "noise", "gain", "dead", "hot", "force_coef"):
            np.testing.assert_array_equal(getattr(embedded, key), getattr(fitted, key), err_msg=key)
        assert (embedded.noise_k, embedded.active_threshold, embedded.force_model) == \
            (fitted.noise_k, fitted.active_threshold, fitted.force_model)
        f32, f16 = gb.datasets["pressure"], gc.datasets["pressure"]
        assert f32.dtype == np.float32 and f16.dtype == np.float16
        # float16 is float32 rounded to nearest: within half a float16 ulp (relative 2^-11)
        np.testing.assert_array_equal(f16, f32.astype(np.float16))
        err = np.abs(f16.astype(np.float32) - f32)
        assert (err <= np.maximum(np.abs(f32) * 2.0 ** -11, 2.0 ** -25)).all()
        assert (f16 == 0).sum() == (f32 == 0).sum()
        # cells recomputed from the raw counts and the embedded calibration = the stored float32 cube
        chunks = list(calibrated_chunks(a))
        np.testing.assert_array_equal(np.concatenate([p for _, p, _, _ in chunks]), f32)
        np.testing.assert_array_equal(np.concatenate([t for t, _, _, _ in chunks]), ga.datasets["time"])
        stored = list(calibrated_chunks(b))  # the cube itself when stored
        np.testing.assert_array_equal(np.concatenate([p for _, p, _, _ in stored]), f32)
        np.testing.assert_array_equal(np.concatenate([s for _, _, s, _ in stored]), ga.datasets["total"])
    size = {k: v.stat().st_size for k, v in outs.items()}
    assert size["float16"] - size[None] < 0.6 * (size["float32"] - size[None])  # the cube, halved
    with open_log(recordings["heldout"]) as raw, pytest.raises(DataError, match="log has no calibration"):
        next(calibrated_chunks(raw))


_FEATURE_KEYS = ("time", "total", "force", "active_cells", "contact_area", "cop_axial", "cop_angle",
                 "saturated_cells")


def test_in_place_copies_nothing_and_equals_a_new_file(cli, recordings, fitted, tmp_path):
    import h5py

    cal = tmp_path / "cal.h5"
    fitted.save(cal)
    log = tmp_path / "log.h5"
    log.write_bytes(recordings["heldout"].read_bytes())
    with h5py.File(log, "r") as f:
        where_raw = f["streams/grip/pressure"].id.get_offset()
    res = cli("calibrate", "apply", log, "--calibration", cal, "--in-place", "-q")
    assert res.exit_code == 0, res.output
    new = tmp_path / "new.h5"
    assert cli("calibrate", "apply", recordings["heldout"], "--calibration", cal, "-o", new, "-q").exit_code == 0
    with h5py.File(log, "r") as f:  # the raw counts were not rewritten: they sit where they were
        assert f["streams/grip/pressure"].id.get_offset() == where_raw
        assert not [k for k in f["calibrated"] if k != "grip"]  # no temporary group left
    with open_log(log) as a, open_log(new) as b:
        ga, gb = a.read_group("/calibrated/grip"), b.read_group("/calibrated/grip")
        for key in _FEATURE_KEYS:
            np.testing.assert_array_equal(ga.datasets[key], gb.datasets[key], err_msg=key)
        assert json.loads(ga.attrs["inputs"])[0]["sha256"] == json.loads(gb.attrs["inputs"])[0]["sha256"]
        assert Calibration.from_log(a).force_model == fitted.force_model
    assert not list(tmp_path.glob(".log.h5.*"))  # the sidecar is gone
    # an error leaves the log untouched (here: a calibration for another sensor)
    before = _digest(log)
    other = Calibration(offset=np.zeros((4, 4)), noise=np.zeros((4, 4)), gain=np.ones((4, 4)),
                        dead=np.zeros((4, 4), bool), hot=np.zeros((4, 4), bool))
    other.save(tmp_path / "other.h5")
    _fails(cli("calibrate", "apply", log, "--calibration", tmp_path / "other.h5", "--in-place"), 3,
           "calibration is for a 4x4 sensor")
    assert _digest(log) == before and not list(tmp_path.glob(".log.h5.*"))
