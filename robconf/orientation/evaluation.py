"""Evaluation of orientation models like the thesis (docs/method.md §3): Scenario 1 (same subject, train
on one recording, test on the other, both ways), Scenario 2 (train on subject Y, test on X for
every pair; and leave-one-subject-out), with per-subject accuracy, mean ± SD over subjects,
confusion matrices and the mean circular position error, using scikit-learn's grouped
cross-validation (:func:`~sklearn.model_selection.cross_val_predict`,
:class:`~sklearn.model_selection.LeaveOneGroupOut`, and the splitters :class:`WithinSubjectSplit`
and :class:`OneSubjectSplit` with :func:`~sklearn.model_selection.cross_validate`).
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from sklearn.model_selection import BaseCrossValidator

from .._params import Options
from ..exceptions import DataError, ParameterError
from .classifier import BASELINE, GroupTunedClassifier, _config_name, make_pca
from .training import TrainingData

__all__ = ["WithinSubjectSplit", "OneSubjectSplit", "circular_error", "evaluate", "configs_for", "pca_components",
           "PCA_CURVE_VARIANCE"]

#: Variance fraction of the thesis's Fig 3.8 (components needed per training-set size).
PCA_CURVE_VARIANCE = 0.95

#: What ``configs_for`` accepts: every method x PCA on/off, the trained one, or none.
EVALUATE = Options("all", "method", "none")


class WithinSubjectSplit(BaseCrossValidator):
    """Scenario 1 folds: train on the other recordings of a subject, test on one recording.

    ``groups`` is an (N, 2) integer array: subject code and recording code. With two
    recordings per subject this is "train on LF, test on LR" and the reverse, for every
    subject. When ``y`` is given, folds whose training frames hold fewer than
    ``min_train_classes`` classes are skipped (a recording of a single position teaches
    nothing about the others).
    """

    def __init__(self, min_train_classes: int = 2):
        self.min_train_classes = min_train_classes

    def _folds(self, y, groups):
        groups = np.asarray(groups)
        for s in np.unique(groups[:, 0]):
            of_subject = groups[:, 0] == s
            for r in np.unique(groups[of_subject, 1]):
                test = of_subject & (groups[:, 1] == r)
                train = of_subject & ~test
                if not train.any():
                    continue
                if y is not None and len(np.unique(np.asarray(y)[train])) < self.min_train_classes:
                    continue
                yield np.flatnonzero(train), np.flatnonzero(test)

    def split(self, X, y=None, groups=None):
        yield from self._folds(y, groups)

    def get_n_splits(self, X=None, y=None, groups=None):
        return sum(1 for _ in self._folds(y, groups))


class OneSubjectSplit(BaseCrossValidator):
    """Scenario 2 pairs: train on one subject, test on all the others (``groups`` = subject).

    Subjects whose frames hold fewer than ``min_train_classes`` classes (when ``y`` is
    given) are not used for training.
    """

    def __init__(self, min_train_classes: int = 2):
        self.min_train_classes = min_train_classes

    def _folds(self, y, groups):
        groups = np.asarray(groups)
        for g in np.unique(groups):
            train = groups == g
            if train.all():
                continue
            if y is not None and len(np.unique(np.asarray(y)[train])) < self.min_train_classes:
                continue
            yield np.flatnonzero(train), np.flatnonzero(~train)

    def split(self, X, y=None, groups=None):
        yield from self._folds(y, groups)

    def get_n_splits(self, X=None, y=None, groups=None):
        return sum(1 for _ in self._folds(y, groups))


def _fold_predictions(pipe: Any, X: np.ndarray, y: np.ndarray, groups: np.ndarray, cv: BaseCrossValidator,
                      n_jobs: int, subject: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Fit every fold with scikit-learn's cross_validate (each fit gets its frames' ``subject``
    for the grouped hyper-parameter search); predict each fold's test frames in one batch."""
    from sklearn.model_selection import cross_validate

    if cv.get_n_splits(X, y, groups) == 0:
        return []
    res = cross_validate(pipe, X, y, groups=groups, cv=cv, return_estimator=True, return_indices=True,
                         n_jobs=n_jobs, scoring=None, params={"groups": subject})
    return [(tr, te, est.predict(X[te])) for est, tr, te in zip(res["estimator"], res["indices"]["train"],
                                                                res["indices"]["test"])]


def circular_error(pred: np.ndarray, true: np.ndarray, n_positions: int) -> np.ndarray:
    """Circular distance between positions, in positions (0 .. n_positions // 2)."""
    d = np.abs(np.asarray(pred, dtype=np.int64) - np.asarray(true, dtype=np.int64)) % n_positions
    return np.minimum(d, n_positions - d)


def _confusion(true: np.ndarray, pred: np.ndarray, k: int) -> np.ndarray:
    return np.bincount(true * k + pred, minlength=k * k).reshape(k, k).astype(np.int64)


def _stats(values: Sequence[float]) -> tuple[float, float]:
    v = np.asarray([x for x in values if np.isfinite(x)], dtype=float)
    if len(v) == 0:
        return math.nan, math.nan
    return float(v.mean()), float(v.std(ddof=1)) if len(v) > 1 else 0.0


def pca_components(X: np.ndarray, variance: float = PCA_CURVE_VARIANCE, sizes: int = 8,
                   seed: int = 0) -> dict[str, Any]:
    """Components a PCA of the standardised features needs to keep ``variance``, per training-set size.

    The data of the thesis's Fig 3.8: ``sizes`` geometrically spaced frame counts from
    ``min(50, N)`` to all ``N`` frames, each a random subset (``seed``) of ``X``.

    Returns
    -------
    dict
        ``variance``, ``frames`` (list of int) and ``components`` (list of int).
    """
    from sklearn.preprocessing import StandardScaler

    n = len(X)
    counts = np.unique(np.round(np.geomspace(min(50, n), n, sizes)).astype(int)) if n >= 2 else np.array([], int)
    order = np.random.default_rng(seed).permutation(n)
    comps = []
    for m in counts:
        Z = StandardScaler().fit_transform(X[order[:m]])
        comps.append(int(make_pca(variance).fit(Z).n_components_))
    return {"variance": float(variance), "frames": [int(m) for m in counts], "components": comps}


def evaluate(
    data: TrainingData,
    configs: Sequence[tuple[str, float | None]],
    *,
    n_jobs: int = 1,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """Scenario 1 and 2 of the thesis for every (method, pca) configuration.

    The hyper-parameters of svm and bayes are chosen inside every training fold, over that
    fold's subjects only (:class:`~robconf.orientation.GroupTunedClassifier`).

    Returns
    -------
    dict
        ``configs``: name -> per-configuration results (``scenario1`` rows per subject and
        test recording, ``pairs`` accuracy matrix train x test, ``loso`` rows per subject,
        confusion matrices, summary numbers, seconds); ``summary``: one row per configuration;
        ``pca_components`` (Fig 3.8 data, :func:`pca_components`); ``subjects``, ``classes``.

    Raises
    ------
    DataError
        Fewer than two subjects: Scenario 2 (across subjects) cannot be evaluated.
    """
    from threadpoolctl import threadpool_limits

    if configs and len(data.subjects) < 2:
        raise DataError(f"the evaluation across subjects needs two or more subjects, the training frames are all "
                        f"subject {data.subjects[0]}", ", ".join(f["file"] for f in data.files[:3]),
                        "add another subject's logs, or skip the evaluation (evaluate 'none')")

    # One BLAS thread per fit: the many small fits of the evaluation run several times faster
    # than with BLAS threads competing for the cores (parallelism comes from n_jobs instead).
    with threadpool_limits(limits=1):
        return _evaluate(data, configs, n_jobs=n_jobs, progress=progress)


def _evaluate(data: TrainingData, configs: Sequence[tuple[str, float | None]], *, n_jobs: int,
              progress: Callable[[int, int], None] | None) -> dict[str, Any]:
    from sklearn.model_selection import LeaveOneGroupOut, cross_val_predict

    progress = progress or (lambda done, total: None)
    k = len(data.classes)
    spacing = 360.0 / k
    subjects = data.subjects
    s_code = np.array([subjects.index(s) for s in data.subject])
    recs = sorted(set(data.recording.tolist()))
    r_code = np.array([recs.index(r) for r in data.recording])
    X, y = data.X, data.y
    n_subj = len(subjects)
    out: dict[str, Any] = {"subjects": subjects, "classes": data.classes, "configs": {},
                           "pca_components": pca_components(X)}
    steps = len(configs) * 3
    done = 0
    for method, pca in configs:
        name = _config_name(method, pca)
        t0 = _time.perf_counter()
        pipe = GroupTunedClassifier(method, pca, data.sensor_shape, n_positions=k)
        res: dict[str, Any] = {"method": method, "pca": "none" if pca is None else pca}
        # Scenario 1: same subject, across recordings.
        s1_rows: dict[str, list[Any]] = {key: [] for key in (
            "subject", "test_recording", "frames", "accuracy", "error_positions", "error_deg")}
        conf1 = np.zeros((k, k), dtype=np.int64)
        s1_subject_acc = [math.nan] * n_subj
        groups = np.stack([s_code, r_code], axis=1)
        folds = _fold_predictions(pipe, X, y, groups, WithinSubjectSplit(), n_jobs, s_code)
        tested = np.zeros(len(y), dtype=bool)
        pred_all = np.zeros(len(y), dtype=np.int64)
        for _, te, pred in folds:
            tested[te] = True
            pred_all[te] = pred
        if tested.any():
            conf1 = _confusion(y[tested], pred_all[tested], k)
        for si in range(n_subj):
            m_s = tested & (s_code == si)
            if not m_s.any():
                continue
            s1_subject_acc[si] = float((pred_all[m_s] == y[m_s]).mean())
            for ri in np.unique(r_code[m_s]):
                m = m_s & (r_code == ri)
                err = circular_error(pred_all[m], y[m], k)
                s1_rows["subject"].append(subjects[si])
                s1_rows["test_recording"].append(recs[ri])
                s1_rows["frames"].append(int(m.sum()))
                s1_rows["accuracy"].append(float((pred_all[m] == y[m]).mean()))
                s1_rows["error_positions"].append(float(err.mean()))
                s1_rows["error_deg"].append(float(err.mean() * spacing))
        done += 1
        progress(done, steps)
        # Scenario 2a: train on one subject, test on each other subject.
        pairs = np.full((n_subj, n_subj), math.nan)
        pair_err = np.full((n_subj, n_subj), math.nan)
        conf2 = np.zeros((k, k), dtype=np.int64)
        for train_idx, test_idx, pred in _fold_predictions(pipe, X, y, s_code, OneSubjectSplit(), n_jobs, s_code):
            ytr = s_code[train_idx[0]]
            yt = y[test_idx]
            conf2 += _confusion(yt, pred, k)
            for xi in np.unique(s_code[test_idx]):
                m = s_code[test_idx] == xi
                pairs[ytr, xi] = float((pred[m] == yt[m]).mean())
                pair_err[ytr, xi] = float(circular_error(pred[m], yt[m], k).mean())
        done += 1
        progress(done, steps)
        # Scenario 2b: leave one subject out.
        loso_rows: dict[str, list[Any]] = {key: [] for key in (
            "subject", "frames", "accuracy", "error_positions", "error_deg")}
        pred = cross_val_predict(pipe, X, y, groups=s_code, cv=LeaveOneGroupOut(), n_jobs=n_jobs,
                                 params={"groups": s_code})
        conf3 = _confusion(y, pred, k)
        for si in range(n_subj):
            m = s_code == si
            err = circular_error(pred[m], y[m], k)
            loso_rows["subject"].append(subjects[si])
            loso_rows["frames"].append(int(m.sum()))
            loso_rows["accuracy"].append(float((pred[m] == y[m]).mean()))
            loso_rows["error_positions"].append(float(err.mean()))
            loso_rows["error_deg"].append(float(err.mean() * spacing))
        done += 1
        progress(done, steps)
        pair_test_mean = [float(np.nanmean(pairs[:, xi])) if np.isfinite(pairs[:, xi]).any() else math.nan
                          for xi in range(n_subj)]
        s1_m, s1_sd = _stats(s1_subject_acc)
        p_m, p_sd = _stats(pair_test_mean)
        l_m, l_sd = _stats(loso_rows["accuracy"])
        s1_err = _stats([e for e in s1_rows["error_deg"]])[0]
        res.update({
            "scenario1": s1_rows,
            "scenario1_subject_accuracy": s1_subject_acc,
            "pairs_accuracy": pairs,
            "pairs_error_positions": pair_err,
            "pairs_test_mean": pair_test_mean,
            "loso": loso_rows,
            "confusion_scenario1": conf1,
            "confusion_pairs": conf2,
            "confusion_loso": conf3,
            "scenario1_mean": s1_m, "scenario1_sd": s1_sd,
            "pairs_mean": p_m, "pairs_sd": p_sd,
            "loso_mean": l_m, "loso_sd": l_sd,
            "scenario1_error_deg": s1_err,
            "pairs_error_deg": float(np.nanmean(pair_err) * spacing) if np.isfinite(pair_err).any() else math.nan,
            "loso_error_deg": _stats(loso_rows["error_deg"])[0],
            "seconds": _time.perf_counter() - t0,
        })
        out["configs"][name] = res
    out["summary"] = {
        "config": list(out["configs"]),
        **{key: [out["configs"][c][key] for c in out["configs"]] for key in (
            "scenario1_mean", "scenario1_sd", "scenario1_error_deg", "pairs_mean", "pairs_sd", "pairs_error_deg",
            "loso_mean", "loso_sd", "loso_error_deg", "seconds")},
    }
    return out


def configs_for(evaluate: str, method: str, pca: float | None) -> list[tuple[str, float | None]]:
    """The configurations to evaluate: ``"all"`` (every method x PCA on/off, the trained one,
    and the plain scikit-learn :data:`~robconf.orientation.BASELINE`), ``"method"`` (the
    trained one) or ``"none"``.

    Raises
    ------
    ParameterError
        ``evaluate`` is none of those.
    """
    if not EVALUATE.is_satisfied_by(evaluate):
        raise ParameterError("evaluate", str(EVALUATE), evaluate, "configs_for")
    if evaluate == "none":
        return []
    if evaluate == "method":
        return [(method, pca)]
    out: list[tuple[str, float | None]] = [("circular", None)]
    for m in ("svm", "bayes"):
        for p in (None, 0.95):
            out.append((m, p))
    if (method, pca) not in out:
        out.append((method, pca))
    out.append((BASELINE, None))
    return out
