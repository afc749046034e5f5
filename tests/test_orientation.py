"""Hand-orientation identification (docs/method.md §3): detection, the classifiers, evaluation, model files."""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robconf.exceptions import ModelError, ParameterError, UsageError
from robconf.grasp import GraspDetector, moving_mean, normalised_features
from robconf.io import open_log, write_log, write_tree_file
from robconf.orientation import (
    CircularTemplateClassifier,
    WithinSubjectSplit,
    circular_error,
    evaluate,
    load_model,
    load_training_data,
    make_pipeline,
    parse_pca,
    predict_log,
    save_model,
    train_orientation,
)
from robconf.simulation import simulate
from robconf.simulation.grasp_orientation import write_orientation_set

SMALL = {"duration": 20.0, "hold": 1.0}


@pytest.fixture(scope="module")
def small_set(tmp_path_factory) -> list[Path]:
    """4 subjects x LF/LR x 20 s: every position grasped at least once per recording."""
    folder = tmp_path_factory.mktemp("orientation-set")
    return write_orientation_set(folder, subjects=4, seed=1, **SMALL)


@pytest.fixture(scope="module")
def small_data(small_set):
    return load_training_data([str(p) for p in small_set], stride=5)


@pytest.fixture(scope="module")
def new_subject(tmp_path_factory) -> Path:
    """A fifth subject the models never saw."""
    path = tmp_path_factory.mktemp("orientation-new") / "S5-LR.h5"
    write_log(path, simulate("grasp-orientation", seed=77, subject=5, recording="LR", **SMALL))
    return path


@pytest.fixture(scope="module")
def model_file(tmp_path_factory, small_data) -> Path:
    path = tmp_path_factory.mktemp("orientation-model") / "model.h5"
    save_model(train_orientation(small_data, "circular", None), str(path))
    return path


# --------------------------------------------------------------------------- detection
def _reference_moving_mean(x, n):
    out = []
    for i in range(len(x)):
        lo, hi = max(0, i - (n - 1) // 2), min(len(x), i + n // 2 + 1)
        out.append(sum(x[lo:hi]) / (hi - lo))
    return np.array(out)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-1e3, 1e3), min_size=1, max_size=60), st.integers(1, 12))
def test_moving_mean_matches_reference(values, n):
    np.testing.assert_allclose(moving_mean(np.array(values), n), _reference_moving_mean(values, n), atol=1e-6)


def test_detector_marks_the_plateau_of_a_hand_made_grasp():
    # 100 Hz: 1 s off, 0.5 s linear rise, 2 s plateau, 0.5 s fall, 1 s off.
    t = np.arange(500) / 100.0
    total = np.concatenate([np.zeros(100), np.linspace(0, 1000, 50), np.full(200, 1000.0),
                            np.linspace(1000, 0, 50), np.zeros(100)])
    active = np.where(total > 0, 30 + 270 * total / 1000, 0).astype(int)
    det = GraspDetector(smooth_s=0.0, min_duration_s=0.3).detect(t, total, active)
    idx = np.flatnonzero(det.established)
    # Rise rate is 2000/s = 2 plateaus/s > max_rate 0.6: only the flat part (and the last
    # few rise frames within level_tol whose gradient straddles the corner) is established.
    assert 148 <= idx[0] <= 150 and 349 <= idx[-1] <= 351
    assert len(det.spans["start"]) == 1 and det.spans["level"][0] == pytest.approx(1000.0)
    assert det.parameters["active_threshold"] == 25.0


def test_detector_finds_nothing_without_contact():
    t = np.arange(300) / 100.0
    det = GraspDetector().detect(t, np.full(300, 50.0), np.full(300, 3))
    assert det.n_established == 0 and len(det.spans["start"]) == 0


def test_detector_agrees_with_the_simulated_truth(small_set):
    from robconf.grasp import clean_frames, frame_stats

    with open_log(small_set[0]) as r:
        t, raw = r.read_signal("grip/pressure")
        phase = r.read_group("/truth/orientation").datasets["phase"]
    p = clean_frames(raw, 10)
    det = GraspDetector().detect(t, *frame_stats(raw, p, 25))
    hold = phase == 3
    assert (det.established & hold).sum() >= 0.95 * hold.sum()
    # Nothing during approach, rise or release; at most the end of the settling overshoot.
    assert not (det.established & np.isin(phase, [0, 1])).any()
    assert (det.established & (phase == 4)).sum() <= 0.02 * det.n_established


def test_detector_rejects_bad_thresholds():
    with pytest.raises(ParameterError, match=r"level_tol must be a number in \(0, 1\), got 0"):
        GraspDetector(level_tol=0)
    with pytest.raises(ParameterError, match="min_active must be an integer ≥ 1, got 0"):
        GraspDetector(min_active=0)


def test_features_are_normalised_by_the_frame_total():
    p = np.array([[[1.0, 3.0], [0.0, 4.0]], [[0.0, 0.0], [0.0, 0.0]]])
    f = normalised_features(p)
    np.testing.assert_allclose(f[0], [0.125, 0.375, 0.0, 0.5])
    np.testing.assert_array_equal(f[1], 0.0)


# --------------------------------------------------------------------------- classifiers
def test_circular_error_hand_computed():
    np.testing.assert_array_equal(circular_error([0, 7, 3, 4], [7, 0, 3, 0], 8), [1, 1, 0, 4])


def _ring_frames(rng, n_per, k=8, rows=4, cols=32):
    base = np.zeros(cols)
    base[[0, 1, 2, 9, 10, 20]] = [5, 8, 4, 3, 6, 2]
    X, y = [], []
    for c in range(k):
        for _ in range(n_per):
            prof = np.roll(base, c * cols // k) + rng.uniform(0, 0.5, cols)
            X.append(np.tile(prof / rows, (rows, 1)).ravel())
            y.append(c)
    return np.array(X), np.array(y)


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 7), st.integers(0, 2**31 - 1))
def test_circular_method_is_equivariant_to_turning_the_hand(c, seed):
    """Shifting a frame by one position's worth of columns moves the prediction by one class."""
    rng = np.random.default_rng(seed)
    X, y = _ring_frames(np.random.default_rng(0), 5)
    clf = CircularTemplateClassifier(shape=(4, 32)).fit(X, y)
    frame = X[y == c][0].reshape(4, 32)
    for step in range(8):
        shifted = np.roll(frame, 4 * step, axis=1) * rng.uniform(0.5, 2)
        assert clf.predict(shifted.reshape(1, -1))[0] == (c + step) % 8
    proba = clf.predict_proba(X[:3])
    np.testing.assert_allclose(proba.sum(axis=1), 1.0)


def test_pca_option_parsing():
    assert parse_pca("none") is None and parse_pca("0.95") == 0.95 and parse_pca(None) is None
    for bad in ("abc", "1.5", "-0.1"):
        with pytest.raises(UsageError):
            parse_pca(bad)
    with pytest.raises(UsageError):
        make_pipeline("circular", 0.95, (32, 32))
    with pytest.raises(UsageError):
        make_pipeline("forest", None, (32, 32))


def test_within_subject_split_is_a_partition_of_recordings():
    groups = np.array([[0, 0], [0, 0], [0, 1], [1, 0], [1, 1], [1, 1]])
    splits = list(WithinSubjectSplit().split(np.zeros(6), groups=groups))
    assert WithinSubjectSplit().get_n_splits(groups=groups) == 4 == len(splits)
    tested = np.concatenate([te for _, te in splits])
    assert sorted(tested.tolist()) == list(range(6))
    for tr, te in splits:
        assert len({tuple(g) for g in groups[te]}) == 1
        assert set(groups[tr, 0]) == {groups[te[0], 0]} and groups[te[0], 1] not in set(groups[tr, 1])


# --------------------------------------------------------------------------- acceptance on simulated data
def test_training_data_from_simulated_subjects(small_data, small_set):
    assert small_data.subjects == ["S1", "S2", "S3", "S4"]
    assert small_data.classes == [f"P{i}" for i in range(1, 9)] and small_data.sensor_shape == (32, 32)
    assert set(np.unique(small_data.y)) == set(range(8))
    assert small_data.stuck.sum() == 2  # the simulated sensor's two hot cells
    assert len(small_data.files) == len(small_set) and all(f["used"] > 0 for f in small_data.files)


def test_default_method_meets_the_accuracy_targets(small_data):
    ev = evaluate(small_data, [("circular", None)])
    res = ev["configs"]["circular"]
    assert res["scenario1_mean"] >= 0.97
    assert res["loso_mean"] >= 0.90
    assert min(res["loso"]["accuracy"]) >= 0.85
    # Tables agree with their confusion matrices.
    conf = res["confusion_loso"]
    assert conf.sum() == len(small_data.y)
    assert np.trace(conf) / conf.sum() == pytest.approx(
        np.average(res["loso"]["accuracy"], weights=res["loso"]["frames"]))
    assert np.isnan(np.diag(res["pairs_accuracy"])).all()


# --------------------------------------------------------------------------- model file and prediction
def small_data_features(path: Path) -> np.ndarray:
    """Features of a few established-grasp frames of one log."""
    return load_training_data([str(path)], stride=50).X
def test_model_round_trip_and_prediction(model_file, small_data, new_subject):
    model = load_model(str(model_file))
    assert model.method == "circular" and model.training_subjects == ["S1", "S2", "S3", "S4"]
    assert model.sensor_shape == (32, 32) and model.classes == small_data.classes
    with open_log(new_subject) as r:
        res = predict_log(r, model, chunk=333)
        _, labels = r.read_signal("grip/orientation")
    est = res.established
    assert np.isnan(res.position[~est]).all() and np.isnan(res.probability[~est]).all()
    np.testing.assert_allclose(res.probability[est].sum(axis=1), 1.0, rtol=1e-5)
    both = est & (labels >= 0)
    assert both.sum() >= 0.9 * (labels >= 0).sum()
    assert (res.position[both] == labels[both]).mean() >= 0.9
    with open_log(new_subject) as r:  # chunking does not change the result
        whole = predict_log(r, model)
    np.testing.assert_array_equal(whole.position, res.position)


def test_a_pickle_in_the_model_file_is_refused(tmp_path, model_file):
    bad = tmp_path / "pickled.h5"
    blob = np.frombuffer(pickle.dumps({"evil": 1}), dtype=np.uint8).copy()
    tree = {"format": "robconf-orientation-model", "format_version": 1, "pipeline": blob}
    write_tree_file(bad, "orientation_model", tree)
    with pytest.raises(ModelError, match="pickle"):
        load_model(str(bad))


def test_untrusted_types_are_refused(tmp_path, small_data):
    import skops.io as sio
    from sklearn.linear_model import LogisticRegression
    from sklearn.pipeline import Pipeline

    pipe = Pipeline([("lr", LogisticRegression(max_iter=50))]).fit(small_data.X[:200], small_data.y[:200])
    bad = tmp_path / "untrusted.h5"
    tree = {"format": "robconf-orientation-model", "format_version": 1,
            "pipeline": np.frombuffer(sio.dumps(pipe), dtype=np.uint8).copy()}
    write_tree_file(bad, "orientation_model", tree)
    with pytest.raises(ModelError, match="untrusted type"):
        load_model(str(bad))


def test_all_methods_with_and_without_pca_are_evaluated_and_stored(tmp_path, small_set, cli):
    out = tmp_path / "all.h5"
    result = cli("train-orientation", *small_set[:4], "-o", out, "--evaluate", "all", "--stride", "20", "--json")
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    configs = summary["evaluation"]["summary"]["config"]
    assert configs == ["circular", "svm", "svm+pca0.95", "bayes", "bayes+pca0.95", "baseline"]
    model = load_model(str(out))
    stored = model.evaluation
    assert list(stored["summary"]["config"]) == configs
    # Fig 3.8 data: PCA components per training-set size, in the output and the model file.
    curve = summary["evaluation"]["pca_components"]
    assert list(stored["pca_components"]["frames"]) == curve["frames"]
    assert curve["frames"][-1] == summary["training_frames"]
    assert list(stored["pca_components"]["components"]) == curve["components"]
    assert stored["pca_components_variance"] == 0.95
    for name in ("svm", "svm_pca0.95", "bayes", "bayes_pca0.95", "circular", "baseline"):
        assert stored[name]["confusion_loso"].shape == (8, 8)
        assert len(stored[name]["scenario1"]["accuracy"]) == 4  # 2 subjects x 2 test recordings
    human = cli("train-orientation", *small_set[:4], "-o", tmp_path / "m2.h5", "--method", "bayes", "--pca", "0.95",
                "--stride", "20")
    assert human.exit_code == 0, human.output
    for text in ("Scenario 1", "Scenario 2", "confusion matrix", "combined results", "bayes+pca0.95",
                 "hyper-parameters: reg=", "(thesis Fig 3.8)"):
        assert text in human.stdout
    m2 = load_model(str(tmp_path / "m2.h5"))
    assert m2.name == "bayes+pca0.95" and m2.pipeline[-1].estimator.__class__.__name__ == "GaussianBayesClassifier"
    assert "reg=0.1 (defaults: 2 subjects, 3 needed to tune)" in human.stdout
    assert m2.info["tuning"] == {"params": {"reg": 0.1}, "tuned": False, "subjects": 2, "folds": 0, "frames": 0}
    # Four training subjects: the shrinkage is chosen by grouped CV, printed and stored.
    tuned = cli("train-orientation", *small_set, "-o", tmp_path / "m4.h5", "--method", "bayes", "--stride", "20",
                "--evaluate", "none")
    assert tuned.exit_code == 0, tuned.output
    tuning = load_model(str(tmp_path / "m4.h5")).info["tuning"]
    assert tuning["tuned"] and tuning["subjects"] == 4 and tuning["folds"] == 3
    assert tuning["params"]["reg"] in [g["reg"] for g in tuning["grid"]]
    assert f"reg={tuning['params']['reg']:.4g} (grouped 3-fold cross-validation over 4 subjects" in tuned.stdout
    svm = cli("train-orientation", *small_set[:4], "-o", tmp_path / "svm.h5", "--method", "svm", "--stride", "20",
              "--evaluate", "none", "-q")
    assert svm.exit_code == 0, svm.output
    loaded = load_model(str(tmp_path / "svm.h5"))
    proba = loaded.pipeline.predict_proba(small_data_features(small_set[0]))
    np.testing.assert_allclose(proba.sum(axis=1), 1.0, rtol=1e-6)


def test_predict_cli_writes_orientation(tmp_path, cli, model_file, new_subject):
    out = tmp_path / "oriented.h5"
    before = new_subject.read_bytes()
    result = cli("predict-orientation", new_subject, "--model", model_file, "-o", out, "--json")
    assert result.exit_code == 0, result.output
    assert new_subject.read_bytes() == before
    summary = json.loads(result.stdout)
    with open_log(out) as r:
        g = r.read_group("/orientation")
        assert list(g.attrs["classes"]) == [f"P{i}" for i in range(1, 9)]
        n = len(r.stream_time("grip"))
        assert g.datasets["probability"].shape == (n, 8) and g.datasets["position"].shape == (n,)
        assert int(g.datasets["established"].sum()) == summary["established_frames"] > 0
        assert r.has("/orientation/grasps") and "provenance" not in g.attrs
        assert json.loads(g.attrs["parameters"])["method"] == "circular"


def test_single_class_recordings_are_skipped_as_training_folds(small_data):
    """A recording of one position cannot train Scenario 1 or a Y->X pair; it is still tested."""
    import dataclasses

    y = small_data.y.copy()
    one = (small_data.subject == "S1") & (small_data.recording == "LF")
    y[one] = 0
    s2 = small_data.subject == "S2"
    y[s2] = 1  # S2 grasped a single position in both recordings
    data = dataclasses.replace(small_data, y=y)
    res = evaluate(data, [("circular", None)])["configs"]["circular"]
    rows = list(zip(res["scenario1"]["subject"], res["scenario1"]["test_recording"]))
    assert ("S1", "LF") in rows and ("S1", "LR") not in rows
    assert not any(s == "S2" for s, _ in rows)
    pairs = res["pairs_accuracy"]
    assert np.isnan(pairs[1]).all() and np.isfinite(pairs[0, 1])  # S2 never trains, is tested
    assert len(res["loso"]["subject"]) == 4


def test_circular_method_recognises_positions_it_never_saw():
    """With n_positions the angles of untrained positions follow from the trained ones."""
    X, y = _ring_frames(np.random.default_rng(1), 6)
    seen = y < 3
    clf = CircularTemplateClassifier(shape=(4, 32), n_positions=8).fit(X[seen], y[seen])
    assert clf.classes_.tolist() == list(range(8))
    assert (clf.predict(X) == y).mean() == 1.0
    np.testing.assert_allclose(np.diff(clf.class_shift_), 4.0, atol=1e-9)


# --------------------------------------------------------------------------- issue 19: the thesis's methods
def test_gaussian_bayes_posterior_matches_a_per_class_reference():
    """Posterior = prior x Gaussian likelihood (shrunk covariance), normalised; hand-built with scipy."""
    from scipy.stats import multivariate_normal

    from robconf.orientation import GaussianBayesClassifier

    rng = np.random.default_rng(3)
    X = np.concatenate([rng.normal(0, 1, (30, 3)), rng.normal(2, 0.5, (10, 3)) @ np.diag([1, 2, 0.5])])
    y = np.r_[np.zeros(30, int), np.ones(10, int)]
    reg = 0.2
    clf = GaussianBayesClassifier(reg=reg).fit(X, y)
    # Shrinkage target: the within-class variance pooled over both classes, per feature.
    pooled = sum(((X[y == k] - X[y == k].mean(axis=0)) ** 2).sum() for k in (0, 1)) / (40 - 2) / 3
    ref = []
    for k in (0, 1):
        S = (1 - reg) * np.cov(X[y == k].T) + reg * pooled * np.eye(3)
        ref.append(np.mean(y == k) * multivariate_normal(X[y == k].mean(axis=0), S).pdf(X))
    ref = np.array(ref).T
    np.testing.assert_allclose(clf.predict_proba(X), ref / ref.sum(axis=1, keepdims=True), rtol=1e-6, atol=1e-12)
    # Above max_full features the covariance is diagonal: the same shrinkage floors each variance.
    diag = GaussianBayesClassifier(reg=reg, max_full=2).fit(X, y)
    var = X[y == 1].var(axis=0, ddof=1)
    np.testing.assert_allclose(diag.variances_[1], (1 - reg) * var + reg * pooled)
    with pytest.raises(ValueError, match="two classes"):
        GaussianBayesClassifier().fit(X, np.zeros(len(X)))


def test_hyper_parameters_are_chosen_by_grouped_cv_over_the_training_subjects(small_data):
    from robconf.orientation import GroupTunedClassifier, tune

    X, y, g = small_data.X[::4], small_data.y[::4], small_data.subject[::4]
    three = np.isin(g, ["S1", "S2", "S3"])
    res = tune("svm", 0.95, X[three], y[three], g[three], small_data.sensor_shape)
    assert res["tuned"] and res["folds"] == 3 and res["subjects"] == 3
    assert len(res["grid"]) == len(res["cv_accuracy"]) == len(res["cv_standard_error"]) == 6
    assert {"C": 1.0, "gamma": "scale"} in res["grid"]
    # The default stays unless the best candidate beats it by more than one standard error.
    acc, se = np.array(res["cv_accuracy"]), np.array(res["cv_standard_error"])
    best, default = int(np.argmax(acc)), res["grid"].index({"C": 1.0, "gamma": "scale"})
    expected = best if acc[best] - acc[default] > se[best] else default
    assert res["params"] == res["grid"][expected] and res["best_cv_accuracy"] == acc[expected]
    # Two subjects are too few to tune: the defaults, said so.
    two = np.isin(g, ["S1", "S2"])
    res = tune("bayes", None, X[two], y[two], g[two], small_data.sensor_shape)
    assert not res["tuned"] and res["params"] == {"reg": 0.1} and res["subjects"] == 2
    est = GroupTunedClassifier("bayes", 0.95, small_data.sensor_shape).fit(X, y, groups=g)
    assert est.search_["tuned"] and set(est.search_["params"]) == {"reg"}
    np.testing.assert_allclose(est.predict_proba(small_data.X[:5]).sum(axis=1), 1.0)


def _loso_reference(data, pipe) -> float:
    """Mean over subjects of leave-one-subject-out accuracy of a plain scikit-learn pipeline."""
    from sklearn.model_selection import LeaveOneGroupOut, cross_val_predict

    pred = cross_val_predict(pipe, data.X, data.y, groups=data.subject, cv=LeaveOneGroupOut())
    return float(np.mean([(pred[data.subject == s] == data.y[data.subject == s]).mean() for s in data.subjects]))


def _assert_thesis_methods_match_the_baseline(data):
    from sklearn.naive_bayes import GaussianNB
    from sklearn.pipeline import make_pipeline as sk_pipeline
    from sklearn.preprocessing import StandardScaler
    from sklearn.svm import SVC

    configs = [("svm", None), ("svm", 0.95), ("bayes", None), ("bayes", 0.95), ("baseline", None)]
    ev = evaluate(data, configs, n_jobs=2)
    loso = {name: res["loso_mean"] for name, res in ev["configs"].items()}
    # The baseline row is exactly the five-line scikit-learn pipeline.
    assert loso["baseline"] == pytest.approx(_loso_reference(data, sk_pipeline(StandardScaler(), SVC())))
    for name in ("svm", "svm+pca0.95", "bayes+pca0.95"):
        assert loso[name] >= loso["baseline"] - 0.01, (name, loso)
    assert loso["bayes"] >= _loso_reference(data, sk_pipeline(StandardScaler(), GaussianNB())), loso
    return ev


@pytest.fixture(scope="module")
def second_hand_data(tmp_path_factory):
    """Six subjects of another hand model on a 12 x 28 sensor (tests/orientation_hand.py)."""
    import orientation_hand

    files = orientation_hand.write_set(tmp_path_factory.mktemp("second-hand"), subjects=6, grasps=16)
    return load_training_data([str(p) for p in files])


def test_thesis_methods_match_the_plain_pipeline_on_another_hand_and_sensor(second_hand_data):
    assert second_hand_data.sensor_shape == (12, 28) and second_hand_data.cell_max == 255
    ev = _assert_thesis_methods_match_the_baseline(second_hand_data)
    curve = ev["pca_components"]
    assert curve["variance"] == 0.95 and curve["frames"][-1] == len(second_hand_data.y)
    assert curve["frames"] == sorted(curve["frames"]) and all(1 <= c <= 336 for c in curve["components"])


def test_thesis_methods_match_the_plain_pipeline_on_simulated_subjects(tmp_path_factory):
    files = write_orientation_set(tmp_path_factory.mktemp("six"), subjects=6, seed=2, **SMALL)
    _assert_thesis_methods_match_the_baseline(load_training_data([str(p) for p in files], stride=10))


def test_pca_components_against_a_plain_pca():
    from sklearn.decomposition import PCA
    from sklearn.preprocessing import StandardScaler

    from robconf.orientation import pca_components

    rng = np.random.default_rng(0)
    X = rng.normal(size=(400, 5)) @ rng.normal(size=(5, 40)) + 0.01 * rng.normal(size=(400, 40))
    curve = pca_components(X, sizes=4)
    assert curve["frames"] == [50, 100, 200, 400]
    full = PCA(0.95).fit(StandardScaler().fit_transform(X)).n_components_
    assert curve["components"][-1] == full <= 5
