"""calibrate-apply, predict-orientation and detect-reactions as library steps (docs/method.md §10).

For each step: the library on a :class:`robconf.Log` in memory writes exactly what the command
writes for the same log saved to disk; a bad parameter names the parameter in the library and
the flag on the command line (exit 2); ``to_frame()`` and ``plot()`` hold the result's data.
"""

from __future__ import annotations

import json
import math
import tracemalloc
from pathlib import Path

import h5py
import matplotlib.pyplot as plt
import numpy as np
import pytest

import robconf
from robconf.base import run_step
from robconf.calibration import ApplyCalibration, Calibration
from robconf.exceptions import ParameterError
from robconf.logdata import LogData
from robconf.orientation import PredictOrientation, load_training_data, save_model, train_orientation
from robconf.reactions import COLUMNS, DetectReactions
from robconf.simulation.sensor import SensorModel

#: Attributes that say when and how a group was written, not what it holds.
PROVENANCE = {"created", "command", "inputs", "robconf_version"}


def _contents(path: Path, group: str) -> dict:
    """Every dataset under ``group`` (tables included) and every attribute but the provenance ones."""
    out: dict = {}
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            key = f"{group}/{name}"
            if isinstance(obj, h5py.Dataset):
                out[key] = obj[()]
            out[key + "@attrs"] = {k: v for k, v in obj.attrs.items() if k not in PROVENANCE}

        out[group + "@attrs"] = {k: v for k, v in f[group].attrs.items() if k not in PROVENANCE}
        f[group].visititems(visit)
    return out


def _assert_same(a: dict, b: dict) -> None:
    assert sorted(a) == sorted(b)
    for key, va in a.items():
        vb = b[key]
        if key.endswith("@attrs"):
            assert sorted(va) == sorted(vb), key
            for name in va:
                np.testing.assert_array_equal(va[name], vb[name], err_msg=f"{key}:{name}")
        else:
            assert va.dtype == vb.dtype and va.shape == vb.shape, key
            np.testing.assert_array_equal(va, vb, err_msg=key)


def _cli_fails_naming(cli, args: list, flag: str, text: str) -> None:
    res = cli(*args)
    assert res.exit_code == 2, (res.exit_code, res.output)
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {flag} must be {text}"), res.stderr
    assert lines[0].endswith(f"({flag})")


# --------------------------------------------------------------------------- calibrate-apply
@pytest.fixture(scope="module")
def sensor_files(tmp_path_factory):
    """A raw grip log of a simulated sensor and a calibration of that sensor with a power law."""
    d = tmp_path_factory.mktemp("calibrate-step")
    sensor = SensorModel(seed=11)
    gain = np.where(sensor.dead | sensor.hot, 1.0, sensor.expected_gain())  # the fit leaves bad cells at 1
    cal = Calibration(sensor.offset, sensor.noise_sd, gain, sensor.dead, sensor.hot,
                      cell_pitch_m=sensor.cell_pitch_m, force_model="power", force_coef=np.array([0.004, 1.05]))
    cal.save(d / "cal.h5")
    return {"cal": d / "cal.h5", "dir": d}


def test_calibrate_apply_library_equals_cli(cli, sensor_files, tmp_path):
    log = robconf.simulate("sensor-load", seed=3, sensor_seed=11, duration=4.0)
    raw = log.save(tmp_path / "raw.h5")
    res = robconf.apply_calibration(log, sensor_files["cal"], chunk=150, pressure="float32")
    log.with_results(res).save(tmp_path / "lib.h5")
    r = cli("calibrate", "apply", raw, "--calibration", sensor_files["cal"], "-o", tmp_path / "cli.h5",
            "--chunk", "150", "--pressure", "float32", "--json")
    assert r.exit_code == 0, r.output
    lib, out = _contents(tmp_path / "lib.h5", "calibrated"), _contents(tmp_path / "cli.h5", "calibrated")
    assert out["calibrated/grip/pressure"].shape == (400, 32, 32)
    _assert_same(lib, out)
    # the summary printed is the result's summary, and it says what the datasets hold
    summary = json.loads(r.stdout)
    grip = robconf.read_log(tmp_path / "cli.h5").group("/calibrated/grip").datasets
    assert {k: summary[k] for k in res.summary()} == res.summary()
    assert summary["frames"] == 400 and summary["total_max"] == pytest.approx(float(grip["total"].max()))
    assert summary["saturated_frames"] == int(np.count_nonzero(grip["saturated_cells"]))
    assert summary["force_max"] == pytest.approx(float(np.nanmax(grip["force"])))


def test_calibrate_apply_to_frame_and_plot(sensor_files):
    log = robconf.simulate("sensor-load", seed=4, sensor_seed=11, duration=2.0)
    res = ApplyCalibration(sensor_files["cal"]).compute(log)
    grip = log.with_results(res).group("/calibrated/grip")
    assert "pressure" not in grip.datasets and grip.attrs["pressure_dtype"] == "none"
    frame = res.to_frame()
    assert list(frame.columns) == ["time", "total", "force", "active_cells", "contact_area", "cop_axial",
                                   "cop_angle", "saturated_cells"]
    for column in frame.columns:
        np.testing.assert_array_equal(frame[column].to_numpy(), grip.datasets[column])
    fig, axes = res.plot()
    lines = {line.get_gid(): line for ax in axes for line in ax.get_lines()}
    assert set(lines) == {"force", "active_cells", "cop_axial", "cop_angle"}
    np.testing.assert_array_equal(lines["force"].get_xdata(), grip.datasets["time"])
    np.testing.assert_array_equal(lines["force"].get_ydata(), grip.datasets["force"])
    np.testing.assert_array_equal(lines["active_cells"].get_ydata(), grip.datasets["active_cells"])
    plt.close(fig)


def test_calibrate_apply_bad_parameters(cli, sensor_files, tmp_path):
    with pytest.raises(ParameterError, match=r"noise_k must be a number ≥ 0 or None, got -1 \(parameter noise_k of "
                                             r"calibrate-apply\)") as info:
        ApplyCalibration(sensor_files["cal"], noise_k=-1).check()
    assert info.value.param == "noise_k"
    with pytest.raises(ParameterError, match="calibration must be a Calibration or a file path, got 3"):
        ApplyCalibration(3).check()
    log = robconf.simulate("sensor-zero", seed=1, sensor_seed=11, duration=1.0)
    # the sensor's own range is known only once the calibration is read
    with pytest.raises(ParameterError, match=r"active_threshold must be a number in \[0, 127\] or None, got 200"):
        robconf.apply_calibration(log, sensor_files["cal"], active_threshold=200)
    raw = log.save(tmp_path / "raw.h5")
    base = ["calibrate", "apply", raw, "--calibration", sensor_files["cal"], "-o", tmp_path / "o.h5"]
    _cli_fails_naming(cli, [*base, "--noise-k", "-1"], "--noise-k", "a number ≥ 0 or None, got -1.0")
    _cli_fails_naming(cli, [*base, "--active-threshold", "200"], "--active-threshold", "a number in [0, 127]")
    _cli_fails_naming(cli, [*base, "--chunk", "0"], "--chunk", "an integer ≥ 1 or None, got 0")
    assert not (tmp_path / "o.h5").exists()


def test_calibrate_apply_streams_in_flat_memory(sensor_files, tmp_path):
    """The result keeps the log and calibrates it chunk by chunk inside the write: the Python
    heap peaks at a few chunks, not at the 4x-larger calibrated cube of the whole log."""
    frames, chunk = 24000, 500
    sensor = SensorModel(seed=11)
    rng = np.random.default_rng(0)
    block = sensor.raw_counts(rng.uniform(0, 40, (chunk, 32, 32)).astype(np.float32), rng)
    grip = sensor.grip_stream(np.arange(frames) / 100.0, np.tile(block, (frames // chunk, 1, 1)))
    path = robconf.Log.from_data(LogData(streams={"grip": grip})).save(tmp_path / "long.h5")
    del grip
    cube_mb = frames * 32 * 32 * 4 / 2**20  # the calibrated pressure: 94 MB
    tracemalloc.start()
    try:
        res = run_step(ApplyCalibration(sensor_files["cal"], chunk=chunk, pressure="float32"), path, tmp_path / "out.h5")
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert res.summary()["frames"] == frames
    with h5py.File(tmp_path / "out.h5") as f:
        assert f["calibrated/grip/pressure"].shape == (frames, 32, 32)
    assert peak / 2**20 < 0.15 * cube_mb, f"peak {peak / 2**20:.1f} MB for a {cube_mb:.0f} MB cube"


# --------------------------------------------------------------------------- predict-orientation
SMALL = {"duration": 20.0, "hold": 1.0}


@pytest.fixture(scope="module")
def model_file(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("orientation-step")
    files = []
    for s in (1, 2):
        files.append(robconf.simulate("grasp-orientation", seed=10 * s, subject=s, recording="LF", **SMALL)
                     .save(d / f"S{s}-LF.h5"))
    model = train_orientation(load_training_data([str(f) for f in files], stride=10))
    save_model(model, str(d / "model.h5"))
    return d / "model.h5"


def test_predict_orientation_library_equals_cli(cli, model_file, tmp_path):
    log = robconf.simulate("grasp-orientation", seed=77, subject=5, recording="LR", **SMALL)
    path = log.save(tmp_path / "S5.h5")
    res = robconf.predict_orientation(log, model_file, chunk=333)
    log.with_results(res).save(tmp_path / "lib.h5")
    r = cli("predict-orientation", path, "--model", model_file, "-o", tmp_path / "cli.h5", "--chunk", "333", "--json")
    assert r.exit_code == 0, r.output
    lib, out = _contents(tmp_path / "lib.h5", "orientation"), _contents(tmp_path / "cli.h5", "orientation")
    assert {"orientation/probability", "orientation/grasps/position"} <= set(out)
    _assert_same(lib, out)
    summary = json.loads(r.stdout)
    assert summary["method"] == "circular" and {k: summary[k] for k in res.summary()} == json.loads(
        json.dumps(res.summary()))
    assert summary["established_frames"] == int(out["orientation/established"].sum()) > 0


def test_predict_orientation_to_frame_and_plot(model_file):
    log = robconf.simulate("grasp-orientation", seed=78, subject=6, recording="LR", **SMALL)
    res = PredictOrientation(model_file).compute(log)
    k = len(res.classes)
    frame = res.to_frame()
    assert list(frame.columns) == ["time", "position", "established", "grasp"] + [f"probability[P{i}]"
                                                                                   for i in range(1, k + 1)]
    np.testing.assert_array_equal(frame["position"].to_numpy(), res.position)
    np.testing.assert_array_equal(frame["probability[P3]"].to_numpy(), res.probability[:, 2])
    fig, axes = res.plot()
    line = [ln for ln in axes[0].get_lines() if ln.get_gid() == "position"][0]
    np.testing.assert_array_equal(line.get_xdata(), res.time)
    np.testing.assert_array_equal(line.get_ydata(), res.position)  # NaN outside a grasp: gaps
    image = [im for im in axes[1].get_images() if im.get_gid() == "probability"][0]
    shown = image.get_array()
    assert shown.shape == (k, len(res.time))
    est = res.established
    np.testing.assert_allclose(shown[:, est].filled(np.nan), res.probability[est].T)
    assert shown.mask[:, ~est].all()
    assert [t.get_text() for t in axes[0].get_yticklabels()] == list(res.classes)
    plt.close(fig)


def test_predict_orientation_bad_parameters(cli, model_file, tmp_path):
    with pytest.raises(ParameterError, match=r"chunk must be an integer ≥ 1 or None, got 0 \(parameter chunk of "
                                             r"predict-orientation\)"):
        PredictOrientation(model_file, chunk=0).check()
    with pytest.raises(ParameterError, match="model must be an? OrientationModel or a file path, got None"):
        PredictOrientation().check()
    path = robconf.simulate("grasp-orientation", seed=79, subject=7, **SMALL).save(tmp_path / "S7.h5")
    _cli_fails_naming(cli, ["predict-orientation", path, "--model", model_file, "-o", tmp_path / "o.h5",
                            "--chunk", "0"], "--chunk", "an integer ≥ 1 or None, got 0")
    assert not (tmp_path / "o.h5").exists()


# --------------------------------------------------------------------------- detect-reactions
def test_detect_reactions_library_equals_cli(cli, tmp_path):
    log = robconf.simulate("grasp-reaction", seed=1, duration=40.0)
    path = log.save(tmp_path / "gr.h5")
    res = robconf.detect_reactions(log, score=True, k=4.5)
    log.with_results(res).save(tmp_path / "lib.h5")
    r = cli("detect-reactions", path, "-o", tmp_path / "cli.h5", "--score", "--k", "4.5", "--json")
    assert r.exit_code == 0, r.output
    lib, out = _contents(tmp_path / "lib.h5", "reactions"), _contents(tmp_path / "cli.h5", "reactions")
    assert list(out["reactions@attrs"]["columns"]) == list(COLUMNS)
    assert json.loads(out["reactions@attrs"]["parameters"])["k"] == 4.5
    _assert_same(lib, out)
    summary = json.loads(r.stdout)
    assert summary["count"] == len(res) == len(out["reactions/onset"]) > 0
    assert summary["score"]["recall"] == res.summary()["score"]["recall"] >= 0.9


def test_detect_reactions_truth_csv_and_levels_library_equals_cli(cli, tmp_path):
    log = robconf.simulate("press-task", seed=3, duration=40.0, noise=0.4, offset=-3.0)
    path = log.save(tmp_path / "press.h5")
    labels = tmp_path / "labels.csv"
    onsets = log.table("/truth/reactions")["onset"]
    labels.write_text("onset\n" + "".join(f"{float(o)!r}\n" for o in onsets))
    res = robconf.detect_reactions(log, truth=labels, tolerance=0.25, noise=0.4, threshold=0.3)
    log.with_results(res).save(tmp_path / "lib.h5")
    r = cli("detect-reactions", path, "-o", tmp_path / "cli.h5", "--truth", labels, "--tolerance", "0.25",
            "--noise", "0.4", "--threshold", "0.3", "--json")
    assert r.exit_code == 0, r.output
    lib, out = _contents(tmp_path / "lib.h5", "reactions"), _contents(tmp_path / "cli.h5", "reactions")
    _assert_same(lib, out)
    params = json.loads(out["reactions@attrs"]["parameters"])
    assert (params["noise"], params["threshold"], params["truth"]) == (0.4, 0.3, str(labels))
    score = json.loads(r.stdout)["score"]
    assert score["kind_accuracy"] is None and math.isnan(res.scores["kind_accuracy"])  # no kind labels
    assert {k: v for k, v in score.items() if k != "kind_accuracy"} == {
        k: v for k, v in res.scores.items() if k != "kind_accuracy"}
    assert score["recall"] >= 0.95
    for name, value in (("noise", 0.0), ("threshold", -1.0), ("min_snr", 0.0)):
        with pytest.raises(ParameterError, match=name):
            DetectReactions(**{name: value}).compute(log)


def test_detect_reactions_to_frame_and_plot():
    log = robconf.simulate("grasp-reaction", seed=2, duration=30.0)
    res = DetectReactions(plot_window=(5.0, 20.0)).compute(log)
    frame = res.to_frame()
    assert list(frame.columns) == list(COLUMNS) and len(frame) == len(res) > 0
    np.testing.assert_array_equal(frame["onset"].to_numpy(), res.table["onset"])
    assert frame["kind"].tolist() == [str(k) for k in res.table["kind"]]
    fig, axes = res.plot()
    assert len(axes) == 3 and axes[0].get_xlim() == (5.0, 20.0)
    gids = [line.get_gid() for ax in axes for line in ax.get_lines()]
    assert sum(1 for g in gids if g and g.startswith("onset:")) == 3 * len(res)
    peak = [line for line in axes[0].get_lines() if line.get_gid() == "peak"][0]
    np.testing.assert_array_equal(peak.get_xdata(), res.table["peak_time"])
    np.testing.assert_array_equal(peak.get_ydata(), res.table["peak"])
    force = [line for line in axes[0].get_lines() if line.get_gid() == "force"][0]
    np.testing.assert_array_equal(force.get_ydata(), log.signal("grip/force").values)
    truth = [line for line in axes[0].get_lines() if line.get_gid() == "truth"][0]
    np.testing.assert_array_equal(truth.get_xdata(), log.table("/truth/reactions")["onset"])
    plt.close(fig)


def test_detect_reactions_nothing_found_is_an_explicit_empty_result(tmp_path):
    rng = np.random.default_rng(0)
    log = robconf.Log.from_streams({"grip": {"time": np.arange(1500) / 100.0,
                                             "force": 10 + rng.normal(0, 0.05, 1500)}},
                                   meta={"grasp_force_signal": "grip/force"})
    res = robconf.detect_reactions(log)
    assert len(res) == 0 and res.summary()["result"] == "no reaction found"
    assert res.to_frame().empty and list(res.to_frame().columns) == list(COLUMNS)
    saved = log.with_results(res)
    assert saved.group("/reactions").attrs["found"] == 0
    assert all(len(v) == 0 for v in saved.table("/reactions").values())
    fig, axes = res.plot()
    assert not [line for line in axes[0].get_lines() if (line.get_gid() or "").startswith("onset:")]
    plt.close(fig)


@pytest.mark.parametrize("param, value, flag, text", [
    ("k", 0.0, "--k", "a number > 0, got 0.0"),
    ("baseline_window", -1.0, "--baseline-window", "a number > 0, got -1.0"),
    ("tolerance", 0.0, "--tolerance", "a number > 0, got 0.0"),
    ("release_pct", 150.0, "--release-pct", "a number in (0, 100], got 150.0"),
])
def test_detect_reactions_bad_parameters(cli, tmp_path, param, value, flag, text):
    with pytest.raises(ParameterError, match=rf"^{param} must be .* \(parameter {param} of detect-reactions\)$"):
        DetectReactions(**{param: value}).check()
    path = robconf.simulate("grasp-reaction", seed=3, duration=20.0).save(tmp_path / "gr.h5")
    _cli_fails_naming(cli, ["detect-reactions", path, "-o", tmp_path / "o.h5", flag, str(value)], flag, text)
    assert not (tmp_path / "o.h5").exists()


def test_detect_reactions_parameters_declared_once():
    step = DetectReactions(cutoff=12.0)
    params = step.get_params()
    assert params["cutoff"] == 12.0 and params["k"] == 4.0 and params["order"] == 1 and params["signal"] is None
    assert step.set_params(k=5.0).k == 5.0
    with pytest.raises(TypeError, match="'kk'"):  # explicit keyword parameters: Python itself refuses
        DetectReactions(kk=1.0)
    with pytest.raises(ParameterError, match=r"plot_window must be \(t0, t1\) with t0 < t1, got \(5.0, 1.0\)"):
        DetectReactions(plot_window=(5.0, 1.0)).check()


def test_top_level_names_of_the_three_steps():
    from robconf import base

    for name, cls in (("calibrate-apply", ApplyCalibration), ("predict-orientation", PredictOrientation),
                      ("detect-reactions", DetectReactions)):
        assert base.step_class(name) is cls and cls.name == name
    assert robconf.Calibration is Calibration and robconf.fit_calibration.__module__ == "robconf.calibration.fit"
    assert robconf.train_orientation is train_orientation
