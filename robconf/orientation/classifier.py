"""The orientation classifiers (docs/method.md §3): the wrap-aware :class:`CircularTemplateClassifier`,
the Gaussian :class:`GaussianBayesClassifier`, the scikit-learn pipelines of every method
(:func:`make_pipeline`) and their hyper-parameters chosen by grouped cross-validation over
subjects (:class:`GroupTunedClassifier`, :func:`tune`).

Every pixel-wise pipeline standardises the normalised features first and, with PCA, fits the
PCA on the standardised features (PCA before the scaler would blow the low-variance noise
components up to unit variance, which cost ``svm + PCA`` up to 9 points; docs/orientation.md).

``svm``
    StandardScaler + (PCA) + RBF support vector machine (C and gamma by grouped CV) with
    Platt-scaled probabilities.
``bayes``
    StandardScaler + (PCA) + :class:`GaussianBayesClassifier`: Gaussian class-conditional
    likelihoods with regularised covariances (shrinkage chosen by grouped CV) and the class
    priors, giving the posterior of every reference position (thesis Fig 3.10), calibrated by
    temperature scaling.
``baseline`` (evaluation only)
    ``make_pipeline(StandardScaler(), SVC())`` with scikit-learn's defaults, so the tables show
    at once whether a method is worth its name.
``circular`` (beyond the thesis, the default)
    Turning the hand on the bar shifts its pattern around the circumference. The method sums
    the frame over the bar's axis (so where along the bar a person holds does not matter),
    learns one canonical angular profile of the hand by aligning the training frames of every
    position circularly, and scores a frame by its circular cross-correlation with that
    profile at every angle (FFT, interpolated to 1/8 cell): a position's score is the best
    correlation within its sector. A softmax with a temperature fitted on the training frames
    gives the probabilities. The correlation coefficient ignores grip strength and hand size
    mostly moves the fingertips, so it carries over to people it was not trained on.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin

from .._params import Interval, Options
from ..exceptions import ParameterError

__all__ = ["METHODS", "BASELINE", "DEFAULT_METHOD", "DEFAULT_PCA", "DEFAULT_PARAMS", "MIN_TUNING_GROUPS",
           "CircularTemplateClassifier", "GaussianBayesClassifier", "GroupTunedClassifier", "parse_pca",
           "check_method", "make_pipeline", "make_pca", "tune"]

#: Classifier names (the ``method`` of a model).
METHODS = ("circular", "svm", "bayes")
#: The plain scikit-learn pipeline evaluated next to the methods (not a method of a model).
BASELINE = "baseline"
#: Hyper-parameters used when they are not tuned (fewer than MIN_TUNING_GROUPS subjects).
#: They are scikit-learn's SVC defaults; the search leaves them only for a clear gain.
DEFAULT_PARAMS: dict[str, dict[str, Any]] = {"svm": {"C": 1.0, "gamma": "scale"}, "bayes": {"reg": 0.1}}
#: Training subjects needed to choose hyper-parameters by grouped cross-validation.
MIN_TUNING_GROUPS = 3
#: The default method: it wins across subjects (docs/orientation.md).
DEFAULT_METHOD = "circular"
#: The default PCA setting of svm and bayes (fraction of variance kept, or None).
DEFAULT_PCA: float | None = None


# --------------------------------------------------------------------------- the wrap-aware method
class CircularTemplateClassifier(ClassifierMixin, BaseEstimator):
    """Orientation from the circular shift of the hand's angular pressure profile.

    Parameters
    ----------
    shape : tuple of int
        ``(rows, cols)`` of the frames; the columns wrap around the bar. Features are the
        flattened frames (``rows * cols``).
    upsample : int
        Angular resolution of the correlation, in steps per cell.
    n_iter : int
        Rounds of aligning the training profiles to the template.
    n_positions : int, optional
        Number of equally spaced reference positions; labels are then position indices and
        every position is recognised, even one no training frame was at (its angle follows
        from the others'). Without it, each trained class's angle is learned on its own.

    Attributes
    ----------
    classes_ : ndarray
        Class labels.
    template_ : ndarray (cols,)
        Canonical angular profile (zero mean, unit norm).
    class_shift_ : ndarray (n_classes,)
        Angle of each class as a circular shift of the template, in cells.
    temperature_ : float
        Softmax inverse temperature applied to the correlation scores.
    log_prior_ : ndarray (n_classes,)
        Log class priors from the training frames.
    """

    def __init__(self, shape: tuple[int, int] = (32, 32), upsample: int = 8, n_iter: int = 3,
                 n_positions: int | None = None):
        self.shape = shape
        self.upsample = upsample
        self.n_iter = n_iter
        self.n_positions = n_positions

    def _profiles(self, X: np.ndarray) -> np.ndarray:
        rows, cols = (int(s) for s in self.shape)
        X = np.asarray(X, dtype=np.float32)
        if X.ndim != 2 or X.shape[1] != rows * cols:
            raise ValueError(f"expected features of {rows * cols} cells, got shape {X.shape}")
        a = X.reshape(len(X), rows, cols).sum(axis=1, dtype=np.float64)
        a -= a.mean(axis=1, keepdims=True)
        norm = np.linalg.norm(a, axis=1, keepdims=True)
        return a / np.maximum(norm, 1e-12)

    def _correlation(self, a: np.ndarray, template: np.ndarray) -> np.ndarray:
        """Circular cross-correlation at ``cols * upsample`` shifts: (N, cols*upsample)."""
        cols = a.shape[1]
        n = cols * int(self.upsample)
        spec = np.fft.rfft(a, axis=1) * np.conj(np.fft.rfft(template))[None, :]
        # Zero-padding the spectrum interpolates the (band-limited) correlation.
        return np.fft.irfft(spec, n=n, axis=1) * (n / cols)

    def _shift_of(self, corr: np.ndarray) -> np.ndarray:
        return np.argmax(corr, axis=1) / float(self.upsample)

    def _spaced_shifts(self, shifts: np.ndarray, labels: np.ndarray, weights: np.ndarray, cols: int) -> np.ndarray:
        """Shifts of all ``n_positions`` equally spaced positions fitted to the seen ones."""
        n = int(self.n_positions or 0)
        spacing = cols / n
        ang = 2 * np.pi * (shifts - labels * spacing) / cols
        offset = np.angle(np.sum(weights * np.exp(1j * ang))) * cols / (2 * np.pi)
        return (offset + np.arange(n) * spacing) % cols

    def fit(self, X: np.ndarray, y: np.ndarray) -> CircularTemplateClassifier:
        from scipy.optimize import minimize_scalar

        a = self._profiles(X)
        y = np.asarray(y)
        seen, yi = np.unique(y, return_inverse=True)
        if len(seen) < 2 and self.n_positions is None:
            raise ValueError("need at least two classes")
        spaced = self.n_positions is not None
        n_pos = int(self.n_positions or 0)
        if spaced and (seen.dtype.kind not in "iu" or seen.min() < 0 or seen.max() >= n_pos):
            raise ValueError(f"with n_positions, labels must be position indices 0..{n_pos - 1}")
        cols = a.shape[1]
        means = np.stack([a[yi == c].mean(axis=0) for c in range(len(seen))])
        counts = np.bincount(yi, minlength=len(seen)).astype(float)
        template = means[0] / max(np.linalg.norm(means[0]), 1e-12)
        freq = np.fft.rfftfreq(cols) * cols
        all_shifts = None
        for _ in range(max(1, int(self.n_iter))):
            shifts = self._shift_of(self._correlation(means, template))
            if spaced:
                # Equally spaced positions: one common offset fitted to every seen position.
                all_shifts = self._spaced_shifts(shifts, seen, counts, cols)
                shifts = all_shifts[seen]
            # Shift every class mean back to the template's pose and average (in frequency).
            phase = np.exp(2j * np.pi * freq[None, :] * shifts[:, None] / cols)
            aligned = np.fft.irfft(np.fft.rfft(means, axis=1) * phase, n=cols, axis=1)
            template = aligned.mean(axis=0)
            template -= template.mean()
            template /= max(np.linalg.norm(template), 1e-12)
        self.template_ = template
        if spaced:
            # Every position is known, trained or not; the priors are uniform because a new
            # recording need not visit the positions as often as the training recordings did.
            self.classes_ = np.arange(n_pos)
            self.class_shift_ = self._spaced_shifts(self._shift_of(self._correlation(means, template)), seen,
                                                    counts, cols)
            self.log_prior_ = np.full(len(self.classes_), -np.log(len(self.classes_)))
            target = y.astype(np.int64)
        else:
            self.classes_ = seen
            self.class_shift_ = self._shift_of(self._correlation(means, template))
            self.log_prior_ = np.log(counts / counts.sum())
            target = yi
        self.n_features_in_ = a.shape[1] * int(self.shape[0])
        scores = self._scores(a)

        def loss(log_beta: float) -> float:
            z = np.exp(log_beta) * scores + self.log_prior_
            z -= z.max(axis=1, keepdims=True)
            logp = z - np.log(np.exp(z).sum(axis=1, keepdims=True))
            return -float(logp[np.arange(len(target)), target].mean())

        self.temperature_ = float(np.exp(minimize_scalar(loss, bounds=(-2.0, 7.0), method="bounded").x))
        return self

    def _sector(self, n: int) -> np.ndarray:
        """Class index of every fine shift: the class whose angle is circularly nearest."""
        cols = len(self.template_)
        grid = np.arange(n) / float(self.upsample)
        d = np.abs(grid[:, None] - self.class_shift_[None, :])
        d = np.minimum(d, cols - d)
        return np.argmin(d, axis=1)

    def _scores(self, a: np.ndarray) -> np.ndarray:
        corr = self._correlation(a, self.template_)
        sector = self._sector(corr.shape[1])
        k = len(self.classes_)
        # Best correlation within each class's sector: sort the fine shifts by sector so every
        # sector is one contiguous block, then one maximum per block.
        order = np.argsort(sector, kind="stable")
        bounds = np.searchsorted(sector[order], np.arange(k))
        scores = np.full((len(a), k), -1.0)
        present = np.bincount(sector, minlength=k) > 0
        reduced = np.maximum.reduceat(corr[:, order], bounds[present], axis=1)
        scores[:, present] = reduced
        return scores

    def predict_log_proba(self, X: np.ndarray) -> np.ndarray:
        z = self.temperature_ * self._scores(self._profiles(X)) + self.log_prior_
        z -= z.max(axis=1, keepdims=True)
        return z - np.log(np.exp(z).sum(axis=1, keepdims=True))

    def predict_proba(self, X: np.ndarray) -> np.ndarray:
        return np.exp(self.predict_log_proba(X))

    def predict(self, X: np.ndarray) -> np.ndarray:
        return self.classes_[np.argmax(self._scores(self._profiles(X)) * self.temperature_ + self.log_prior_, axis=1)]


# --------------------------------------------------------------------------- Bayesian inference
class GaussianBayesClassifier(ClassifierMixin, BaseEstimator):
    """Bayes' rule with a Gaussian likelihood per class and the class priors (thesis Fig 3.10).

    Each class ``k`` has its mean and its own covariance, shrunk towards the variance pooled
    over all classes, ``s2 = sum_k trace(S_k (n_k - 1)) / ((n - K) p)``:
    ``(1 - reg) * S_k + reg * s2 * I``. With at most ``max_full`` features (e.g. after PCA)
    the covariance is full; above that it is diagonal with the same shrinkage, which floors
    every cell's variance at ``reg * s2`` (a full 1024 x 1024 covariance per class from a few
    hundred frames costs more than it brings). The posterior is ``prior_k * N(x; mu_k, Sigma_k)``
    normalised over the classes.

    Parameters
    ----------
    reg : float
        Shrinkage in [0, 1].
    max_full : int
        Most features for which the covariance is full.

    Attributes
    ----------
    classes_, class_prior_ : ndarray (K,)
    means_ : ndarray (K, p)
    variances_ : ndarray (K, p)
        Eigenvalues of each class's covariance (its variances when diagonal).
    rotations_ : ndarray (K, p, p) or (K, 0, 0)
        Eigenvectors of each class's covariance; empty when diagonal.
    """

    def __init__(self, reg: float = 0.1, max_full: int = 128):
        self.reg = reg
        self.max_full = max_full

    def fit(self, X: np.ndarray, y: np.ndarray) -> GaussianBayesClassifier:
        X = np.asarray(X, dtype=np.float64)
        self.classes_, yi = np.unique(np.asarray(y), return_inverse=True)
        if len(self.classes_) < 2:
            raise ValueError("need at least two classes")
        n, p = X.shape
        reg = float(self.reg)
        full = p <= int(self.max_full)
        counts = np.bincount(yi)
        self.class_prior_ = counts / counts.sum()
        means = np.stack([X[yi == k].mean(axis=0) for k in range(len(self.classes_))])
        D = X - means[yi]
        # The shrinkage target is the variance pooled over all classes: a class seen in one
        # grasp only has a tiny spread of its own, which would make every other grasp of it
        # look impossible.
        floor = 1e-9 * float(X.var(axis=0).mean()) + 1e-12
        target = max(float((D * D).sum()) / max(n - len(self.classes_), 1) / p, floor)
        variances, rotations = [], []
        for k in range(len(self.classes_)):
            Dk = D[yi == k]
            dof = max(len(Dk) - 1, 1)
            if full:
                w, V = np.linalg.eigh((1.0 - reg) * (Dk.T @ Dk / dof) + reg * target * np.eye(p))
                rotations.append(V)
            else:
                w = (1.0 - reg) * (Dk * Dk).sum(axis=0) / dof + reg * target
            variances.append(np.maximum(w, floor))
        self.means_ = means
        self.variances_ = np.stack(variances)
        self.rotations_ = np.stack(rotations) if full else np.zeros((len(self.classes_), 0, 0))
        self.n_features_in_ = p
        return self

    def _joint_log_likelihood(self, X: np.ndarray) -> np.ndarray:
        X = np.asarray(X, dtype=np.float64)
        out = np.empty((len(X), len(self.classes_)))
        for k in range(len(self.classes_)):
            Z = X - self.means_[k]
            if self.rotations_.shape[1]:
                Z = Z @ self.rotations_[k]
            w = self.variances_[k]
            out[:, k] = -0.5 * ((Z * Z / w).sum(axis=1) + np.log(w).sum() + len(w) * np.log(2 * np.pi))
        return out + np.log(self.class_prior_)

    def predict_log_proba(self, X: np.ndarray) -> np.ndarray:
        z = self._joint_log_likelihood(X)
        z -= z.max(axis=1, keepdims=True)
        return z - np.log(np.exp(z).sum(axis=1, keepdims=True))

    def predict_proba(self, X: np.ndarray) -> np.ndarray:
        return np.exp(self.predict_log_proba(X))

    def decision_function(self, X: np.ndarray) -> np.ndarray:
        """Log posteriors (what temperature scaling rescales)."""
        return self.predict_log_proba(X)

    def predict(self, X: np.ndarray) -> np.ndarray:
        return self.classes_[np.argmax(self._joint_log_likelihood(X), axis=1)]


# --------------------------------------------------------------------------- pipelines
_PCA_TEXT = "'none' or a variance fraction in (0, 1]"


def parse_pca(value: Any) -> float | None:
    """A ``pca`` setting: None, ``"none"``/``"off"``, or a variance fraction in (0, 1] (a number or its text).

    Raises
    ------
    ParameterError
        Anything else (naming the parameter ``pca``).
    """
    if value is None:
        return None
    if isinstance(value, str):
        text = value.strip().lower()
        if text in ("none", "off", "no", "0"):
            return None
        try:
            return parse_pca(float(text))
        except (ValueError, ParameterError):
            raise ParameterError("pca", _PCA_TEXT, value, "parse_pca") from None
    if not Interval(float, 0, 1, closed="right").is_satisfied_by(value):
        raise ParameterError("pca", _PCA_TEXT, value, "parse_pca")
    return float(value)


def check_method(method: Any, pca: float | None) -> None:
    """Refuse an unknown method, or PCA with the circular one (it would mix the angles).

    Raises
    ------
    ParameterError
        Naming ``method`` or ``pca``.
    """
    if not Options(*METHODS).is_satisfied_by(method):
        raise ParameterError("method", str(Options(*METHODS)), method, "orientation")
    if method == "circular" and pca is not None:
        raise ParameterError("pca", "None with method 'circular' (PCA would mix the angles of its angular profile)",
                             pca, "orientation")


def _config_name(method: str, pca: float | None) -> str:
    return f"{method}+pca{pca:g}" if pca is not None else method


def make_pipeline(method: str, pca: float | None, sensor_shape: tuple[int, int], random_state: int = 0,
                  n_positions: int | None = None, params: dict[str, Any] | None = None, calibrated: bool = True):
    """The scikit-learn pipeline of a method (or of :data:`BASELINE`).

    Parameters
    ----------
    n_positions : int, optional
        The number of equally spaced reference positions: lets the circular method recognise
        positions absent from the training frames.
    params : dict, optional
        Hyper-parameters of the classifier step ``clf`` (``C``, ``gamma`` of svm; ``reg`` of
        bayes); :data:`DEFAULT_PARAMS` fill the others.
    calibrated : bool
        Wrap svm and bayes in their probability calibration (False: the bare classifier,
        what the hyper-parameter search scores).

    Raises
    ------
    ParameterError
        Unknown method, or PCA asked of the circular method (:func:`check_method`).
    """
    from sklearn.calibration import CalibratedClassifierCV
    from sklearn.pipeline import Pipeline
    from sklearn.preprocessing import StandardScaler
    from sklearn.svm import SVC

    if method == BASELINE:
        return Pipeline([("scale", StandardScaler()), ("clf", SVC())])
    check_method(method, pca)
    if method == "circular":
        rows, cols = (int(s) for s in sensor_shape)
        return Pipeline([("circular", CircularTemplateClassifier(shape=(rows, cols), n_positions=n_positions))])
    steps: list[tuple[str, Any]] = [("scale", StandardScaler())]
    if pca is not None:
        steps.append(("pca", make_pca(pca, random_state)))
    chosen = {**DEFAULT_PARAMS[method], **(params or {})}
    clf: Any
    if method == "svm":
        clf = SVC(kernel="rbf", C=float(chosen["C"]), gamma=chosen["gamma"], random_state=random_state)
        # Platt scaling of the SVM's decision values, fitted out-of-fold (what SVC's
        # deprecated probability=True did internally).
        calibration = "sigmoid"
    else:
        clf = GaussianBayesClassifier(reg=float(chosen["reg"]))
        # One temperature for all log posteriors: keeps the Bayes decision, tempers the
        # over-confidence of many correlated cells.
        calibration = "temperature"
    if calibrated:
        clf = CalibratedClassifierCV(clf, method=calibration, cv=3, ensemble=False)
    return Pipeline(steps + [("clf", clf)])


def make_pca(variance: float, random_state: int = 0):
    """PCA keeping the fraction ``variance`` (all components at 1); scikit-learn picks the solver
    (a full SVD for a few hundred frames of 1024 cells, the covariance for many frames of few)."""
    from sklearn.decomposition import PCA

    return PCA(n_components=variance if variance < 1.0 else None, random_state=random_state)


def _grid(method: str, pipe: Any, X: np.ndarray) -> dict[str, list[Any]]:
    """Candidate hyper-parameters (the defaults among them); gamma around scikit-learn's
    ``scale`` (1 / (features x variance)) of the preprocessed frames."""
    if method == "bayes":
        return {"reg": [0.001, 0.003, 0.01, 0.03, 0.1, 0.3]}
    Z = pipe[:-1].fit_transform(X)
    scale = 1.0 / max(Z.shape[1] * float(Z.var()), 1e-12)
    return {"C": [1.0, 10.0], "gamma": [scale / 3.0, "scale", scale * 3.0]}


def tune(method: str, pca: float | None, X: np.ndarray, y: np.ndarray, groups: np.ndarray | None,
         sensor_shape: tuple[int, int], *, n_splits: int = 3, max_frames: int = 1200) -> dict[str, Any]:
    """Hyper-parameters of svm / bayes by grouped cross-validation over subjects.

    ``GridSearchCV`` with ``GroupKFold`` (at most ``n_splits`` folds, no subject in two folds)
    scores the bare classifier's accuracy on at most ``max_frames`` evenly spaced frames.
    The best candidate replaces the :data:`DEFAULT_PARAMS` only when it beats them by more
    than one standard error of its fold scores: with a handful of subjects the folds are
    noisy, and a lucky candidate generalises worse than the default. With fewer than
    :data:`MIN_TUNING_GROUPS` subjects (or for circular) nothing is searched and the defaults
    are used.

    Returns
    -------
    dict
        ``params`` (the choice), ``tuned`` (bool), ``subjects``, ``folds``, ``frames``, and
        when tuned ``grid`` (every candidate) with its mean CV accuracy ``cv_accuracy``.
    """
    import tempfile

    from joblib import Memory
    from sklearn.model_selection import GridSearchCV, GroupKFold

    n_groups = 0 if groups is None else len(np.unique(groups))
    out: dict[str, Any] = {"params": dict(DEFAULT_PARAMS.get(method, {})), "tuned": False, "subjects": n_groups,
                           "folds": 0, "frames": 0}
    if method not in DEFAULT_PARAMS or n_groups < MIN_TUNING_GROUPS:
        return out
    step = max(1, int(np.ceil(len(y) / max_frames)))
    Xs, ys, gs = X[::step], y[::step], np.asarray(groups)[::step]
    pipe = make_pipeline(method, pca, sensor_shape, calibrated=False)
    grid = {f"clf__{k}": v for k, v in _grid(method, pipe, Xs).items()}
    folds = min(int(n_splits), n_groups)
    with tempfile.TemporaryDirectory(prefix="robconf-tune-") as cache:
        # Only the classifier's parameters vary: each fold's scaler and PCA are fitted once.
        pipe.memory = Memory(cache, verbose=0)
        search = GridSearchCV(pipe, grid, cv=GroupKFold(n_splits=folds), n_jobs=1, refit=False,
                              error_score="raise")
        search.fit(Xs, ys, groups=gs)
    candidates = [{k.removeprefix("clf__"): _plain(v) for k, v in c.items()} for c in search.cv_results_["params"]]
    score = search.cv_results_["mean_test_score"]
    se = search.cv_results_["std_test_score"] / np.sqrt(folds)
    best, default = int(search.best_index_), candidates.index(DEFAULT_PARAMS[method])
    chosen = best if score[best] - score[default] > se[best] else default
    out.update({
        "params": candidates[chosen], "tuned": True, "folds": folds, "frames": int(len(ys)),
        "grid": candidates, "cv_accuracy": [float(a) for a in score], "cv_standard_error": [float(e) for e in se],
        "best_cv_accuracy": float(score[chosen]),
    })
    return out


def _plain(value: Any) -> Any:
    return value.item() if isinstance(value, np.generic) else value


class GroupTunedClassifier(ClassifierMixin, BaseEstimator):
    """A method's pipeline whose hyper-parameters :func:`tune` chooses on the training frames.

    ``fit(X, y, groups=subject)``: the search runs over the training subjects only, so in a
    leave-one-subject-out evaluation the left-out subject never influences the choice. Used by
    the evaluation and by :func:`~robconf.orientation.train_orientation`, which stores the
    fitted ``pipeline_`` (a plain Pipeline) in the model file.

    Attributes
    ----------
    pipeline_ : sklearn Pipeline
    search_ : dict
        What :func:`tune` returned.
    classes_ : ndarray
    """

    def __init__(self, method: str = "svm", pca: float | None = None, sensor_shape: tuple[int, int] = (32, 32),
                 n_positions: int | None = None):
        self.method = method
        self.pca = pca
        self.sensor_shape = sensor_shape
        self.n_positions = n_positions

    def fit(self, X: np.ndarray, y: np.ndarray, groups: np.ndarray | None = None) -> GroupTunedClassifier:
        self.search_ = tune(self.method, self.pca, X, y, groups, self.sensor_shape)
        self.pipeline_ = make_pipeline(self.method, self.pca, self.sensor_shape, n_positions=self.n_positions,
                                       params=self.search_["params"]).fit(X, y)
        self.classes_ = self.pipeline_.classes_
        return self

    def predict(self, X: np.ndarray) -> np.ndarray:
        return self.pipeline_.predict(X)

    def predict_proba(self, X: np.ndarray) -> np.ndarray:
        return self.pipeline_.predict_proba(X)


# Model files name the classes by their public place (skops records ``__module__``; TRUSTED_TYPES
# lists them), not by this submodule: files written before the package split still load.
CircularTemplateClassifier.__module__ = "robconf.orientation"
GaussianBayesClassifier.__module__ = "robconf.orientation"
