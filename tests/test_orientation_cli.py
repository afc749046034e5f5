"""Bad input to train-orientation and predict-orientation: clear one-line errors, exit 2 or 3."""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
import pytest

from robconf.io import write_log, write_tree_file
from robconf.simulation import simulate

SMALL = {"duration": 20.0, "hold": 1.0}


def _write(path: Path, log) -> Path:
    write_log(path, log)
    return path


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("orientation-bad")
    out = {}
    for s in (1, 2):
        for j, rec in enumerate(("LF", "LR")):
            log = simulate("grasp-orientation", seed=10 * s + j, subject=s, recording=rec, **SMALL)
            out[f"S{s}-{rec}"] = _write(d / f"S{s}-{rec}.h5", log)
    small = simulate("grasp-orientation", seed=5, subject=1, rows=16, cols=16, **SMALL)
    out["small-sensor"] = _write(d / "S1-16.h5", small)
    out["four-positions"] = _write(d / "S1-4pos.h5",
                                   simulate("grasp-orientation", seed=6, subject=1, positions=4, **SMALL))
    log = simulate("grasp-orientation", seed=7, subject=3, **SMALL)
    del log.streams["grip"].signals["orientation"]
    out["no-labels"] = _write(d / "nolabels.h5", log)
    log = simulate("grasp-orientation", seed=8, subject=3, **SMALL)
    lab = log.streams["grip"].signals["orientation"]
    log.streams["grip"].signals["orientation"] = np.where(lab >= 0, 0, -1).astype(lab.dtype)
    out["one-class"] = _write(d / "oneclass.h5", log)
    log = simulate("grasp-orientation", seed=12, subject=6, **SMALL)
    lab = log.streams["grip"].signals["orientation"]
    log.streams["grip"].signals["orientation"] = np.full_like(lab, -1)
    out["all-unlabelled"] = _write(d / "unlabelled.h5", log)
    log = simulate("grasp-orientation", seed=9, subject=4, **SMALL)
    raw = log.streams["grip"].signals["pressure"]
    log.streams["grip"].signals["pressure"] = np.repeat(raw[:1], len(raw), axis=0)  # hand never on the bar
    out["no-grasp"] = _write(d / "nograsp.h5", log)
    log = simulate("grasp-orientation", seed=11, subject=5, **SMALL)
    del log.meta["subject"]
    out["no-subject"] = _write(d / "nosubject.h5", log)
    text = d / "notes.txt"
    text.write_text("not a model\n")
    out["text"] = text
    pickled = d / "pickled.h5"
    write_tree_file(pickled, "orientation_model", {
        "format": "robconf-orientation-model", "format_version": 1,
        "pipeline": np.frombuffer(pickle.dumps([1, 2, 3]), dtype=np.uint8).copy()})
    out["pickle"] = pickled
    return out


@pytest.fixture(scope="module")
def model(files, tmp_path_factory):
    from typer.testing import CliRunner

    from robconf_cli.main import app

    path = tmp_path_factory.mktemp("orientation-models") / "model.h5"
    res = CliRunner().invoke(app, ["train-orientation", str(files["S1-LF"]), str(files["S2-LF"]), "-o", str(path),
                                   "--evaluate", "none", "-q"])
    assert res.exit_code == 0, res.output
    small = path.parent / "model16.h5"
    res = CliRunner().invoke(app, ["train-orientation", str(files["small-sensor"]), "-o", str(small), "--evaluate",
                                   "none", "-q"])
    assert res.exit_code == 0, res.output
    return {"32": path, "16": small}


def _check_error(result, code: int, words: str, out: Path, inputs: list[Path], before: list[bytes]):
    assert result.exit_code == code, (result.exit_code, result.output)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert "Traceback" not in result.output
    assert words.lower() in lines[0].lower(), lines[0]
    assert not out.exists()
    assert [p.read_bytes() for p in inputs] == before


@pytest.mark.parametrize("case, code, words", [
    ("no-labels", 3, "no labels"),
    ("one-class", 3, "single class"),
    ("no-grasp", 3, "no labeled frame of an established grasp"),
    ("no-subject", 3, "no /meta attr 'subject'"),
    ("all-unlabelled", 3, "every label is -1 (no frame is labeled)"),
])
def test_train_bad_data(cli, files, tmp_path, case, code, words):
    inputs = [files["S1-LF"], files[case]] if case != "one-class" else [files[case]]
    before = [p.read_bytes() for p in inputs]
    out = tmp_path / "m.h5"
    _check_error(cli("train-orientation", *inputs, "-o", out, "--evaluate", "none"), code, words, out, inputs, before)


@pytest.mark.parametrize("evaluate", ["all", "method"])
def test_evaluation_of_a_single_subject_is_refused(cli, files, tmp_path, evaluate):
    """Scenario 2 needs two subjects; one subject's two recordings train fine without evaluation."""
    inputs = [files["S1-LF"], files["S1-LR"]]
    before = [p.read_bytes() for p in inputs]
    out = tmp_path / "m.h5"
    _check_error(cli("train-orientation", *inputs, "-o", out, "--evaluate", evaluate, "--method", "svm"), 3,
                 "the evaluation across subjects needs two or more subjects, the training frames are all subject S1",
                 out, inputs, before)
    ok = cli("train-orientation", *inputs, "-o", out, "--evaluate", "none", "--method", "svm", "-q")
    assert ok.exit_code == 0 and out.exists()


@pytest.mark.parametrize("args, words", [
    (["--pca", "abc"], "--pca must be 'none' or a variance fraction in (0, 1], got 'abc'"),
    (["--method", "circular", "--pca", "0.95"], "--pca must be None with method 'circular'"),
    (["--method", "forest"], "--method must be one of 'circular', 'svm', 'bayes', got 'forest'"),
    (["--evaluate", "some"], "--evaluate must be one of 'all', 'method', 'none', got 'some'"),
    (["--stride", "0"], "--stride must be an integer ≥ 1, got 0"),
    (["--min-active", "0"], "--min-active must be an integer ≥ 1, got 0"),
    (["--min-duration", "-1"], "--min-duration must be a number ≥ 0, got -1.0"),
])
def test_train_bad_usage(cli, files, tmp_path, args, words):
    inputs = [files["S1-LF"], files["S1-LR"]]
    before = [p.read_bytes() for p in inputs]
    out = tmp_path / "m.h5"
    _check_error(cli("train-orientation", *inputs, "-o", out, *args), 2, words, out, inputs, before)


def test_train_output_folder_missing(cli, files, tmp_path):
    out = tmp_path / "missing" / "m.h5"
    _check_error(cli("train-orientation", files["S1-LF"], "-o", out), 2, "folder does not exist", out,
                 [files["S1-LF"]], [files["S1-LF"].read_bytes()])


@pytest.mark.parametrize("which, code, words", [
    ("log-as-model", 3, "not a robconf model file"),
    ("text", 3, "not an HDF5 file"),
    ("pickle", 3, "pickle"),
    ("16", 3, "model is for a 16x16 sensor"),
    ("missing", 2, "does not exist"),
])
def test_predict_bad_model(cli, files, model, tmp_path, which, code, words):
    path = {"log-as-model": files["S2-LR"], "text": files["text"], "pickle": files["pickle"], "16": model["16"],
            "missing": tmp_path / "nope.h5"}[which]
    log = files["S1-LR"]
    before = [log.read_bytes()]
    out = tmp_path / "o.h5"
    _check_error(cli("predict-orientation", log, "--model", path, "-o", out), code, words, out, [log], before)


def test_predict_other_classes(cli, files, model, tmp_path):
    log = files["four-positions"]
    out = tmp_path / "o.h5"
    _check_error(cli("predict-orientation", log, "--model", model["32"], "-o", out), 3, "reference positions", out,
                 [log], [log.read_bytes()])


def test_quiet_prints_nothing(cli, files, model, tmp_path):
    out = tmp_path / "o.h5"
    res = cli("predict-orientation", files["S1-LR"], "--model", model["32"], "-o", out, "-q")
    assert res.exit_code == 0 and out.exists() and res.stdout == ""


def test_calibration_on_the_fly(cli, files, tmp_path):
    """Train and predict through a sensor calibration fitted on the same simulated sensor."""
    from robconf.calibration import fit_calibration
    from robconf.io import open_log

    zero = _write(tmp_path / "zero.h5", simulate("sensor-zero", seed=1, duration=5.0))
    equi = _write(tmp_path / "equi.h5", simulate("sensor-equilibration", seed=2, duration=10.0))
    cal, _ = fit_calibration(str(zero), str(equi))
    cal_path = tmp_path / "cal.h5"
    cal.save(cal_path)
    model = tmp_path / "m.h5"
    res = cli("train-orientation", files["S1-LF"], files["S2-LF"], "-o", model, "--calibration", cal_path,
              "--evaluate", "none", "-q")
    assert res.exit_code == 0, res.output
    out = tmp_path / "o.h5"
    res = cli("predict-orientation", files["S1-LR"], "--model", model, "--calibration", cal_path, "-o", out, "-q")
    assert res.exit_code == 0, res.output
    with open_log(out) as r:
        on_the_fly = r.read_group("/orientation").datasets
        _, lab = r.read_signal("grip/orientation")
    pos = on_the_fly["position"]
    both = np.isfinite(pos) & (lab >= 0)
    assert both.sum() > 0.9 * (lab >= 0).sum() and (pos[both] == lab[both]).mean() >= 0.97

    # A log calibrated by `calibrate apply`, without the cube (the default), with a float32 and a
    # float16 cube: predict-orientation needs no --calibration, and the first two predict the same.
    predicted = {}
    for dtype in ("none", "float32", "float16"):
        calibrated, pred = tmp_path / f"cal-{dtype}.h5", tmp_path / f"pred-{dtype}.h5"
        extra = [] if dtype == "none" else ["--pressure", dtype]
        res = cli("calibrate", "apply", files["S1-LR"], "--calibration", cal_path, "-o", calibrated, "-q", *extra)
        assert res.exit_code == 0, res.output
        res = cli("predict-orientation", calibrated, "--model", model, "-o", pred, "-q")
        assert res.exit_code == 0, res.output
        with open_log(pred) as r:
            predicted[dtype] = r.read_group("/orientation").datasets
    for key in ("position", "probability", "established", "grasp"):
        np.testing.assert_array_equal(predicted["none"][key], predicted["float32"][key], err_msg=key)
        np.testing.assert_array_equal(predicted["none"][key], on_the_fly[key], err_msg=key)
    # float16 cells are float32 ones within float16 rounding: the same grasps, probabilities within 1e-2
    for key in ("established", "grasp"):
        np.testing.assert_array_equal(predicted["float16"][key], predicted["none"][key], err_msg=key)
    np.testing.assert_allclose(predicted["float16"]["probability"], predicted["none"]["probability"], atol=1e-2)
    est = predicted["none"]["established"].astype(bool)
    assert (predicted["float16"]["position"][est] == predicted["none"]["position"][est]).mean() > 0.99
