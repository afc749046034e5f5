"""The orientation classifiers (SPEC §3): the wrap-aware :class:`CircularTemplateClassifier`
and the scikit-learn pipelines of every method (:func:`make_pipeline`).

``svm``
    (PCA) + StandardScaler + RBF support vector machine with Platt-scaled probabilities.
``bayes``
    (PCA) + linear discriminant analysis with Ledoit-Wolf shrinkage: Gaussian class-conditional
    likelihoods with a shared covariance and the class priors, giving the posterior of every
    reference position (thesis Fig 3.10). A shared, shrunk covariance rather than naive Bayes
    (cells under one pad are strongly correlated, so independence makes the posteriors wildly
    over-confident) or QDA (a 1024 x 1024 covariance per class from a few hundred frames is
    singular).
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

__all__ = ["METHODS", "DEFAULT_METHOD", "DEFAULT_PCA", "CircularTemplateClassifier", "parse_pca", "check_method",
           "make_pipeline"]

#: Classifier names (the ``method`` of a model).
METHODS = ("circular", "svm", "bayes")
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
                  n_positions: int | None = None):
    """The scikit-learn pipeline of a method.

    ``n_positions`` (the number of equally spaced reference positions) lets the circular
    method recognise positions absent from the training frames.

    Raises
    ------
    ParameterError
        Unknown method, or PCA asked of the circular method (:func:`check_method`).
    """
    from sklearn.calibration import CalibratedClassifierCV
    from sklearn.decomposition import PCA
    from sklearn.discriminant_analysis import LinearDiscriminantAnalysis
    from sklearn.pipeline import Pipeline
    from sklearn.preprocessing import StandardScaler
    from sklearn.svm import SVC

    check_method(method, pca)
    steps: list[tuple[str, Any]] = []
    if method == "circular":
        rows, cols = (int(s) for s in sensor_shape)
        return Pipeline([("circular", CircularTemplateClassifier(shape=(rows, cols), n_positions=n_positions))])
    if pca is not None:
        steps.append(("pca", PCA(n_components=pca if pca < 1.0 else None, svd_solver="covariance_eigh",
                                 random_state=random_state)))
    if method == "svm":
        # Platt scaling of the SVM's decision values, fitted out-of-fold (what SVC's
        # deprecated probability=True did internally).
        svc = SVC(kernel="rbf", C=10.0, gamma="scale", random_state=random_state)
        steps += [("scale", StandardScaler()),
                  ("svc", CalibratedClassifierCV(svc, method="sigmoid", cv=3, ensemble=False))]
    else:
        steps.append(("lda", LinearDiscriminantAnalysis(solver="lsqr", shrinkage="auto")))
    return Pipeline(steps)



# Model files name the class by its public place (skops records ``__module__``; TRUSTED_TYPES
# lists it), not by this submodule: files written before the package split still load.
CircularTemplateClassifier.__module__ = "robconf.orientation"
