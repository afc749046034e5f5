"""Hand orientation on the handlebar from the grasp pattern (SPEC §3, thesis ch. 3.2).

Training data are labeled grip frames of an established grasp (:mod:`robconf.grasp`), one log
per subject and recording (``/meta`` attrs ``subject`` and ``recording``). Features are the
cell pressures normalised by the frame's total. Classifiers are scikit-learn pipelines:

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

Evaluation (:func:`evaluate`) follows the thesis: Scenario 1 (same subject, train on one
recording, test on the other, both ways), Scenario 2 (train on subject Y, test on X for every
pair; and leave-one-subject-out), with per-subject accuracy, mean ± SD over subjects,
confusion matrices and the mean circular position error, using scikit-learn's grouped
cross-validation (:func:`~sklearn.model_selection.cross_val_predict`,
:class:`~sklearn.model_selection.LeaveOneGroupOut`, and the splitters :class:`WithinSubjectSplit` and
:class:`OneSubjectSplit` with :func:`~sklearn.model_selection.cross_validate`).

Model files (``/orientation_model``) hold the fitted pipeline serialised with skops (no pickle:
loading cannot run code) and are loaded only with :data:`TRUSTED_TYPES`.
"""

from __future__ import annotations

import json
import math
import time as _time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.model_selection import BaseCrossValidator

from .exceptions import DataError, ModelError, UsageError
from .grasp import GraspDetector, clean_frames, frame_stats, normalised_features

__all__ = [
    "METHODS",
    "DEFAULT_METHOD",
    "DEFAULT_PCA",
    "TRUSTED_TYPES",
    "CircularTemplateClassifier",
    "WithinSubjectSplit",
    "OneSubjectSplit",
    "TrainingData",
    "OrientationModel",
    "OrientationResult",
    "make_pipeline",
    "parse_pca",
    "load_training_data",
    "evaluate",
    "train",
    "save_model",
    "load_model",
    "archive_types",
    "predict_log",
    "predict_to_file",
    "circular_error",
]

#: Classifier names (``--method``).
METHODS = ("circular", "svm", "bayes")
#: The default method: it wins across subjects (docs/orientation.md).
DEFAULT_METHOD = "circular"
#: The default PCA setting of svm and bayes (fraction of variance kept, or None).
DEFAULT_PCA: float | None = None
#: Format tag of model files.
MODEL_FORMAT = "robconf-orientation-model"
MODEL_VERSION = 1
#: Raw counts at or below this are the cell's resting level when no calibration is given.
DEFAULT_FLOOR = 10.0
#: Every type a model file's pipeline may contain; nothing else is loaded.
TRUSTED_TYPES = [
    "robconf.orientation.CircularTemplateClassifier",
    "sklearn.pipeline.Pipeline",
    "sklearn.preprocessing._data.StandardScaler",
    "sklearn.decomposition._pca.PCA",
    "sklearn.svm._classes.SVC",
    "sklearn.calibration.CalibratedClassifierCV",
    "sklearn.calibration._CalibratedClassifier",
    "sklearn.calibration._SigmoidCalibration",
    "sklearn.discriminant_analysis.LinearDiscriminantAnalysis",
    "numpy.ndarray",
    "numpy.dtype",
    "numpy.float64",
    "numpy.float32",
    "numpy.int64",
    "numpy.int32",
    "builtins.tuple",
    "builtins.list",
    "builtins.dict",
    "builtins.str",
    "builtins.int",
    "builtins.float",
    "builtins.bool",
    "builtins.NoneType",
]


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
        spacing = cols / int(self.n_positions)
        ang = 2 * np.pi * (shifts - labels * spacing) / cols
        offset = np.angle(np.sum(weights * np.exp(1j * ang))) * cols / (2 * np.pi)
        return (offset + np.arange(int(self.n_positions)) * spacing) % cols

    def fit(self, X: np.ndarray, y: np.ndarray) -> CircularTemplateClassifier:
        from scipy.optimize import minimize_scalar

        a = self._profiles(X)
        y = np.asarray(y)
        seen, yi = np.unique(y, return_inverse=True)
        if len(seen) < 2 and self.n_positions is None:
            raise ValueError("need at least two classes")
        spaced = self.n_positions is not None
        if spaced and (seen.dtype.kind not in "iu" or seen.min() < 0 or seen.max() >= int(self.n_positions)):
            raise ValueError(f"with n_positions, labels must be position indices 0..{int(self.n_positions) - 1}")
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
            self.classes_ = np.arange(int(self.n_positions))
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
def parse_pca(value: Any) -> float | None:
    """``--pca`` value: ``none``/``off`` or a variance fraction in (0, 1].

    Raises
    ------
    UsageError
        Anything else.
    """
    if value is None:
        return None
    if isinstance(value, str):
        text = value.strip().lower()
        if text in ("none", "off", "no", "0"):
            return None
        try:
            value = float(text)
        except ValueError:
            raise UsageError(f"--pca must be 'none' or a variance fraction in (0, 1], got {value!r}", "--pca") from None
    value = float(value)
    if not (0.0 < value <= 1.0):
        raise UsageError(f"--pca must be 'none' or a variance fraction in (0, 1], got {value}", "--pca")
    return value


def _config_name(method: str, pca: float | None) -> str:
    return f"{method}+pca{pca:g}" if pca is not None else method


def make_pipeline(method: str, pca: float | None, sensor_shape: tuple[int, int], random_state: int = 0,
                  n_positions: int | None = None):
    """The scikit-learn pipeline of a method.

    ``n_positions`` (the number of equally spaced reference positions) lets the circular
    method recognise positions absent from the training frames.

    Raises
    ------
    UsageError
        Unknown method, or PCA asked of the circular method.
    """
    from sklearn.calibration import CalibratedClassifierCV
    from sklearn.decomposition import PCA
    from sklearn.discriminant_analysis import LinearDiscriminantAnalysis
    from sklearn.pipeline import Pipeline
    from sklearn.preprocessing import StandardScaler
    from sklearn.svm import SVC

    if method not in METHODS:
        raise UsageError(f"unknown method {method!r}", "--method", "one of: " + ", ".join(METHODS))
    steps: list[tuple[str, Any]] = []
    if method == "circular":
        if pca is not None:
            raise UsageError("the circular method works on the angular profile; PCA would mix the angles",
                             "--pca", "use --pca none with --method circular")
        return Pipeline([("circular", CircularTemplateClassifier(shape=tuple(int(s) for s in sensor_shape),
                                                                 n_positions=n_positions))])
    if pca is not None:
        steps.append(("pca", PCA(n_components=pca if pca < 1.0 else None, svd_solver="covariance_eigh", random_state=random_state)))
    if method == "svm":
        # Platt scaling of the SVM's decision values, fitted out-of-fold (what SVC's
        # deprecated probability=True did internally).
        svc = SVC(kernel="rbf", C=10.0, gamma="scale", random_state=random_state)
        steps += [("scale", StandardScaler()),
                  ("svc", CalibratedClassifierCV(svc, method="sigmoid", cv=3, ensemble=False))]
    else:
        steps.append(("lda", LinearDiscriminantAnalysis(solver="lsqr", shrinkage="auto")))
    return Pipeline(steps)


# --------------------------------------------------------------------------- training data
@dataclass
class TrainingData:
    """Features and labels of the established-grasp frames of several logs.

    Attributes
    ----------
    X : ndarray float32 (N, rows*cols)
        Normalised cell pressures.
    y : ndarray int (N,)
        Class index.
    subject, recording : ndarray of str (N,)
        Whose grasp and which recording each frame is.
    classes : list of str
        Names of the reference positions, in angular order.
    sensor_shape : tuple
        ``(rows, cols)`` after putting the wrap axis last.
    files : list of dict
        Per file: path, subject, recording, frames, labeled, established, used.
    """

    X: np.ndarray
    y: np.ndarray
    subject: np.ndarray
    recording: np.ndarray
    classes: list[str]
    sensor_shape: tuple[int, int]
    cell_max: int
    files: list[dict]
    stuck: np.ndarray
    preprocessing: dict
    detection: dict
    readers: list = field(default_factory=list)

    @property
    def subjects(self) -> list[str]:
        return list(dict.fromkeys(self.subject.tolist()))


def _grip_stream(signal: str) -> str:
    return signal.split("/", 1)[0]


def _frames_wrap_last(raw: np.ndarray, wrap_axis: int) -> np.ndarray:
    return raw if wrap_axis == 2 else np.swapaxes(raw, 1, 2)


def _sensor_info(reader, signal: str) -> tuple[tuple[int, int], int, int]:
    """Sensor shape (wrap axis last), cell_max and wrap_axis of a log's grip signal."""
    info = reader.signal_info(signal)
    where = f"{reader.display_name}:{info.data_path}"
    if len(info.shape) != 3:
        raise DataError(f"grip pressure must be (T, rows, cols), got shape {info.shape}", where)
    attrs = reader.group_attrs(info.data_path.rsplit("/", 1)[0])
    wrap = attrs.get("wrap_axis", 2)
    try:
        wrap = int(wrap)
    except (TypeError, ValueError):
        wrap = -1
    if wrap not in (1, 2):
        raise DataError(f"wrap_axis must be 1 or 2, got {attrs.get('wrap_axis')!r}", where,
                        "the axis of pressure that goes around the bar")
    rows, cols = info.shape[1], info.shape[2]
    shape = (rows, cols) if wrap == 2 else (cols, rows)
    cell_max = attrs.get("cell_max", 127)
    return shape, int(cell_max) if cell_max is not None else 127, wrap


def _classes_of(reader, label: str) -> list[str] | None:
    info = reader.signal_info(label)
    attrs = reader.group_attrs(info.data_path.rsplit("/", 1)[0])
    classes = attrs.get("classes")
    if classes is None:
        return None
    return [str(c) for c in np.atleast_1d(classes)]


class _Preprocessor:
    """Raw frames -> (cleaned or calibrated pressure, total, active cells)."""

    def __init__(self, calibration, floor: float, stuck: np.ndarray | None, active_threshold: float, wrap_axis: int):
        self.calibration = calibration
        self.floor = floor
        self.stuck = stuck
        self.active_threshold = active_threshold
        self.wrap_axis = wrap_axis

    def __call__(self, raw: np.ndarray, where: str | None = None, start: int = 0):
        if self.calibration is not None:
            cf = self.calibration.apply_frames(raw, where=where, start=start)
            p = _frames_wrap_last(cf.pressure, self.wrap_axis)
            return p, cf.total.astype(np.float64), cf.active_cells
        raw = _frames_wrap_last(raw, self.wrap_axis)
        p = clean_frames(raw, self.floor, self.stuck)
        total, active = frame_stats(raw, p, self.active_threshold)
        if self.stuck is not None and self.stuck.any():
            active = active - (raw[:, self.stuck] > self.active_threshold).sum(axis=1).astype(np.int32)
        return p, total, active


def _stuck_cells(idle_high: np.ndarray, idle_frames: int) -> np.ndarray:
    """Cells above the floor in most frames without a hand: stuck (hot) cells."""
    if idle_frames == 0:
        return np.zeros(idle_high.shape, dtype=bool)
    return idle_high / idle_frames > 0.5


def load_training_data(
    files: Sequence[str],
    *,
    label: str = "grip/orientation",
    signal: str = "grip/pressure",
    detector: GraspDetector | None = None,
    calibration=None,
    floor: float = DEFAULT_FLOOR,
    stride: int = 20,
    progress: Callable[[int, int], None] | None = None,
) -> TrainingData:
    """Read the labeled established-grasp frames of training logs.

    Parameters
    ----------
    files : sequence of path
        Training logs; each ``/meta`` must have ``subject`` and ``recording``.
    label : str
        Label signal (int per frame, -1 unlabeled) with stream attr ``classes``.
    detector : GraspDetector
        Established-grasp detection.
    calibration : robconf.calibration.Calibration, optional
        Applied to the raw frames; without it, counts at or below ``floor`` are zeroed and
        cells stuck high while no hand touches the bar are ignored.
    stride : int
        Use every ``stride``-th established frame (neighbouring frames of one grasp are
        nearly identical; this keeps training fast).

    Raises
    ------
    UsageError
        No files, bad stride.
    DataError
        Missing ``subject``/``recording``/labels, mismatched sensors or classes, labels out
        of range, a single class, a subject with no labeled established grasp.
    """
    from .io import open_log

    if not files:
        raise UsageError("no training files", "robconf train-orientation", "give one or more logs")
    if int(stride) < 1:
        raise UsageError(f"--stride must be >= 1, got {stride}", "--stride")
    detector = detector or GraspDetector()
    progress = progress or (lambda done, total: None)
    if calibration is not None:
        detector = GraspDetector(**{**detector.parameters(), "active_threshold": float(calibration.active_threshold)})
    per_file = []
    readers = []
    classes: list[str] | None = None
    shape = None
    cell_max = None
    idle_high = None
    idle_frames = 0
    seen = set()
    for i, path in enumerate(files):
        with open_log(path) as reader:
            where = reader.display_name
            meta = reader.meta
            for key in ("subject", "recording"):
                if meta.get(key) in (None, ""):
                    raise DataError(f"training log has no /meta attr {key!r}", f"{where}:/meta",
                                    "set subject and recording (e.g. LF, LR) on every training file")
            subject, recording = str(meta["subject"]), str(meta["recording"])
            if (subject, recording) in seen:
                raise DataError(f"two training files are subject {subject} recording {recording}", where,
                                "each file must be one recording of one subject")
            seen.add((subject, recording))
            if _grip_stream(label) != _grip_stream(signal) or "/" not in label:
                raise UsageError(f"label {label!r} must be a signal of the {_grip_stream(signal)!r} stream",
                                 "--label", "e.g. grip/orientation")
            f_shape, f_max, wrap = _sensor_info(reader, signal)
            try:
                f_classes = _classes_of(reader, label)
            except DataError as exc:
                raise DataError(f"training log has no labels {label!r}", exc.where,
                                "label the frames (int per frame, -1 unlabeled) or name the signal with --label") from exc
            if f_classes is None:
                raise DataError("labels have no 'classes' attr", f"{where}:/streams/{_grip_stream(label)}",
                                "the stream needs attr classes: the reference position names in angular order")
            if classes is None:
                classes, shape, cell_max = f_classes, f_shape, f_max
            if f_classes != classes:
                raise DataError(f"classes {f_classes} differ from {classes} of {files[0]}", where,
                                "all training files must label the same reference positions")
            if f_shape != shape:
                raise DataError(f"sensor is {f_shape[0]}x{f_shape[1]}, {files[0]} has {shape[0]}x{shape[1]}", where,
                                "all training files must come from one sensor")
            if calibration is not None:
                calibration.check_compatible(reader.signal_info(signal).shape[1:], f"{where}:{signal}")
            _, raw = reader.read_signal(signal)
            t, lab = reader.read_signal(label)
            if lab.ndim == 1 and lab.dtype.kind == "f" and np.isfinite(lab).all() and (lab == np.round(lab)).all():
                lab = lab.astype(np.int64)  # integral labels stored as floats (e.g. imported from CSV)
            if lab.ndim != 1 or lab.dtype.kind not in "iu":
                raise DataError(f"labels must be integers per frame, got {lab.dtype} {lab.shape}", f"{where}:{label}",
                                "class index per frame, -1 for unlabeled")
            if len(lab) != len(raw):
                raise DataError("labels and pressure have different lengths", f"{where}:{label}")
            bad = (lab < -1) | (lab >= len(classes))
            if bad.any():
                raise DataError(f"label {int(lab[bad][0])} is not a class index (-1..{len(classes) - 1})",
                                f"{where}:{label}[{int(np.argmax(bad))}]")
            pre = _Preprocessor(calibration, floor, None, detector.active_threshold, wrap)
            p, total, active = pre(raw, f"{where}:{signal}")
            det = detector.detect(t, total, active)
            use = det.established & (lab >= 0)
            if calibration is None:
                idle = ~det.contact
                r = _frames_wrap_last(raw, wrap)
                high = (r[idle] > floor).sum(axis=0)
                idle_high = high if idle_high is None else idle_high + high
                idle_frames += int(idle.sum())
            idx = np.flatnonzero(use)[:: int(stride)]
            per_file.append({
                "file": str(path), "subject": subject, "recording": recording, "frames": int(len(raw)),
                "labeled": int((lab >= 0).sum()), "established": det.n_established, "used": int(len(idx)),
                "grasps": int(len(det.spans["start"])),
                "_p": p[idx], "_raw": _frames_wrap_last(raw, wrap)[idx], "_y": lab[idx].astype(np.int64),
            })
            readers.append(reader)
        progress(i + 1, len(files))
    stuck = _stuck_cells(idle_high, idle_frames) if calibration is None else np.zeros(shape, dtype=bool)
    # A subject with no usable frame at all is an error: nothing could be learned or tested.
    by_subject: dict[str, int] = {}
    for f in per_file:
        by_subject[f["subject"]] = by_subject.get(f["subject"], 0) + f["used"]
    for f in per_file:
        if by_subject[f["subject"]] == 0:
            raise DataError(f"subject {f['subject']} has no labeled frame of an established grasp", f["file"],
                            "check the labels, or loosen the detection (--min-active, --level-tol, --max-rate)")
    X_parts, y_parts, s_parts, r_parts = [], [], [], []
    for f in per_file:
        p = f.pop("_p")
        raw = f.pop("_raw")
        if calibration is None and stuck.any():
            p = p.copy()
            p[:, stuck] = 0.0
        X_parts.append(normalised_features(p))
        y_parts.append(f.pop("_y"))
        s_parts.append(np.full(len(p), f["subject"], dtype=object))
        r_parts.append(np.full(len(p), f["recording"], dtype=object))
        del raw
    y = np.concatenate(y_parts)
    present = np.unique(y)
    if len(present) < 2:
        raise DataError(
            f"training frames hold a single class ({classes[int(present[0])] if len(present) else 'none'})",
            ", ".join(str(f) for f in files[:3]) + (" ..." if len(files) > 3 else ""),
            "an orientation model needs grasps at two or more reference positions",
        )
    preprocessing = {
        "features": "cell pressure / frame total (wrap axis last)",
        "pressure": "calibrated" if calibration is not None else f"raw counts above {floor:g} (no calibration)",
        "floor_counts": None if calibration is not None else float(floor),
        "stuck_cells": int(stuck.sum()),
        "calibration": getattr(calibration, "info", {}).get("path") if calibration is not None else None,
        "stride": int(stride),
        "label": label,
        "signal": signal,
    }
    return TrainingData(
        X=np.concatenate(X_parts), y=y, subject=np.concatenate(s_parts).astype(str),
        recording=np.concatenate(r_parts).astype(str), classes=list(classes), sensor_shape=tuple(shape),
        cell_max=int(cell_max), files=per_file, stuck=stuck, preprocessing=preprocessing,
        detection=detector.parameters(), readers=readers,
    )


# --------------------------------------------------------------------------- evaluation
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


def _fold_predictions(pipe, X, y, groups, cv, n_jobs):
    """Fit every fold with scikit-learn's cross_validate; predict each fold's test frames in one batch."""
    from sklearn.model_selection import cross_validate

    if cv.get_n_splits(X, y, groups) == 0:
        return []
    res = cross_validate(pipe, X, y, groups=groups, cv=cv, return_estimator=True, return_indices=True,
                         n_jobs=n_jobs, scoring=None)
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


def _proba_to_pred(proba: np.ndarray, classes_seen: np.ndarray) -> np.ndarray:
    return classes_seen[np.argmax(proba, axis=1)]


def evaluate(
    data: TrainingData,
    configs: Sequence[tuple[str, float | None]],
    *,
    n_jobs: int = 1,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """Scenario 1 and 2 of the thesis for every (method, pca) configuration.

    Returns
    -------
    dict
        ``configs``: name -> per-configuration results (``scenario1`` rows per subject and
        test recording, ``pairs`` accuracy matrix train x test, ``loso`` rows per subject,
        confusion matrices, summary numbers, seconds); ``summary``: one row per configuration;
        ``subjects``, ``classes``.
    """
    from threadpoolctl import threadpool_limits

    # One BLAS thread per fit: the many small fits of the evaluation run several times faster
    # than with BLAS threads competing for the cores (parallelism comes from n_jobs instead).
    with threadpool_limits(limits=1):
        return _evaluate(data, configs, n_jobs=n_jobs, progress=progress)


def _evaluate(data, configs, *, n_jobs, progress):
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
    out: dict[str, Any] = {"subjects": subjects, "classes": data.classes, "configs": {}}
    steps = len(configs) * 3
    done = 0
    # cross_val_predict label-encodes y; position indices survive that only if all are present.
    n_positions = k if len(np.unique(y)) == k else None
    for method, pca in configs:
        name = _config_name(method, pca)
        t0 = _time.perf_counter()
        pipe = make_pipeline(method, pca, data.sensor_shape, n_positions=n_positions)
        res: dict[str, Any] = {"method": method, "pca": "none" if pca is None else pca}
        # Scenario 1: same subject, across recordings.
        s1_rows = {"subject": [], "test_recording": [], "frames": [], "accuracy": [], "error_positions": [],
                   "error_deg": []}
        conf1 = np.zeros((k, k), dtype=np.int64)
        s1_subject_acc = [math.nan] * n_subj
        groups = np.stack([s_code, r_code], axis=1)
        folds = _fold_predictions(pipe, X, y, groups, WithinSubjectSplit(), n_jobs)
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
        if n_subj >= 2:
            for train_idx, test_idx, pred in _fold_predictions(pipe, X, y, s_code, OneSubjectSplit(), n_jobs):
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
        loso_rows = {"subject": [], "frames": [], "accuracy": [], "error_positions": [], "error_deg": []}
        conf3 = np.zeros((k, k), dtype=np.int64)
        if n_subj >= 2:
            proba = cross_val_predict(pipe, X, y, groups=s_code, cv=LeaveOneGroupOut(), method="predict_proba",
                                      n_jobs=n_jobs)
            pred = _proba_to_pred(proba, np.unique(y))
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


# --------------------------------------------------------------------------- model
@dataclass
class OrientationModel:
    """A fitted orientation model and what it needs to be applied.

    Attributes
    ----------
    pipeline : sklearn Pipeline
        Maps normalised features (N, rows*cols) to classes 0..K-1.
    method, pca : str, float or None
    classes : list of str
    sensor_shape : tuple (rows, cols), wrap axis last
    cell_max : int
    stuck : ndarray of bool (rows, cols)
        Cells ignored without calibration.
    preprocessing, detection : dict
    training_subjects : list of str
    evaluation : dict or None
    info : dict
        Anything else stored (training files, frame counts).
    """

    pipeline: Any
    method: str
    pca: float | None
    classes: list[str]
    sensor_shape: tuple[int, int]
    cell_max: int
    stuck: np.ndarray
    preprocessing: dict
    detection: dict
    training_subjects: list[str]
    evaluation: dict | None = None
    info: dict = field(default_factory=dict)

    @property
    def name(self) -> str:
        return _config_name(self.method, self.pca)


def train(
    data: TrainingData,
    method: str = DEFAULT_METHOD,
    pca: float | None = DEFAULT_PCA,
    *,
    evaluate_configs: Sequence[tuple[str, float | None]] = (),
    n_jobs: int = 1,
    progress: Callable[[int, int], None] | None = None,
) -> OrientationModel:
    """Fit the chosen pipeline on all training frames, and evaluate the given configurations."""
    from threadpoolctl import threadpool_limits

    pipe = make_pipeline(method, pca, data.sensor_shape, n_positions=len(data.classes))
    evaluation = evaluate(data, evaluate_configs, n_jobs=n_jobs, progress=progress) if evaluate_configs else None
    t0 = _time.perf_counter()
    with threadpool_limits(limits=1):
        pipe.fit(data.X, data.y)
    info = {
        "training_files": [{k: v for k, v in f.items()} for f in data.files],
        "training_frames": int(len(data.y)),
        "fit_seconds": _time.perf_counter() - t0,
        "class_frames": np.bincount(data.y, minlength=len(data.classes)).tolist(),
    }
    return OrientationModel(
        pipeline=pipe, method=method, pca=pca, classes=list(data.classes), sensor_shape=tuple(data.sensor_shape),
        cell_max=data.cell_max, stuck=data.stuck, preprocessing=data.preprocessing, detection=data.detection,
        training_subjects=data.subjects, evaluation=evaluation, info=info,
    )


def _evaluation_tree(ev: dict) -> dict:
    from .logdata import Table

    tree: dict[str, Any] = {
        "summary": Table({k: np.asarray(v) for k, v in ev["summary"].items()}),
        "subjects": list(ev["subjects"]),
    }
    for name, res in ev["configs"].items():
        tree[name.replace("+", "_")] = {
            "config": name,
            "scenario1": Table({k: np.asarray(v) for k, v in res["scenario1"].items()}),
            "loso": Table({k: np.asarray(v) for k, v in res["loso"].items()}),
            "pairs_accuracy": np.asarray(res["pairs_accuracy"], dtype=np.float64),
            "pairs_error_positions": np.asarray(res["pairs_error_positions"], dtype=np.float64),
            "confusion_scenario1": res["confusion_scenario1"],
            "confusion_pairs": res["confusion_pairs"],
            "confusion_loso": res["confusion_loso"],
            "summary": json.dumps({k: res[k] for k in (
                "scenario1_mean", "scenario1_sd", "pairs_mean", "pairs_sd", "loso_mean", "loso_sd",
                "scenario1_error_deg", "pairs_error_deg", "loso_error_deg", "seconds")}, default=_nan_json),
        }
    return tree


def _nan_json(value):
    if isinstance(value, np.generic):
        return value.item()
    return str(value)


def save_model(model: OrientationModel, dest: str, *, provenance=None, readers: Sequence = ()) -> None:
    """Write the model file (``/orientation_model``), atomically, without pickle."""
    import skops.io as sio

    from .io import write_tree_file

    blob = sio.dumps(model.pipeline)
    tree: dict[str, Any] = {
        "format": MODEL_FORMAT,
        "format_version": MODEL_VERSION,
        "serialisation": "skops",
        "method": model.method,
        "pca": "none" if model.pca is None else float(model.pca),
        "classes": list(model.classes),
        "sensor_shape": json.dumps(list(model.sensor_shape)),
        "cell_max": int(model.cell_max),
        "preprocessing": json.dumps(model.preprocessing),
        "grasp_detection": json.dumps(model.detection),
        "training_subjects": list(model.training_subjects),
        "info": json.dumps(model.info, default=_nan_json),
        "pipeline": np.frombuffer(blob, dtype=np.uint8).copy(),
        "stuck_cells": model.stuck.astype(np.uint8),
    }
    if model.evaluation:
        tree["evaluation"] = _evaluation_tree(model.evaluation)
    write_tree_file(dest, "orientation_model", tree, provenance=provenance, readers=list(readers))


def archive_types(blob: bytes) -> list[str]:
    """Every ``module.class`` named in a skops archive's schema."""
    import io as _io
    import zipfile

    with zipfile.ZipFile(_io.BytesIO(blob)) as zf:
        schema = json.loads(zf.read("schema.json"))
    found: set[str] = set()

    def walk(node: Any) -> None:
        if isinstance(node, dict):
            if "__module__" in node and "__class__" in node:
                found.add(f"{node['__module__']}.{node['__class__']}")
            for value in node.values():
                walk(value)
        elif isinstance(node, list):
            for value in node:
                walk(value)

    walk(schema)
    return sorted(found)


def _loads_pipeline(blob: bytes, where: str):
    import skops.io as sio

    if blob[:1] == b"\x80" or blob[:1] in (b"(", b"]", b"}", b"c") and not blob.startswith(b"PK"):
        raise ModelError("model file holds a pickle; robconf never loads pickles (they can run code)", where,
                         "retrain with robconf train-orientation")
    if not blob.startswith(b"PK"):
        raise ModelError("model pipeline is not a skops archive", where, "retrain with robconf train-orientation")
    try:
        untrusted = set(sio.get_untrusted_types(data=blob)) | set(archive_types(blob))
    except Exception as exc:  # a corrupt archive: skops and zipfile raise many kinds
        raise ModelError(f"model pipeline cannot be read ({type(exc).__name__})", where,
                         "retrain with robconf train-orientation") from exc
    # Every type in the archive must be on robconf's own list, not merely on skops' default one.
    foreign = sorted(t for t in untrusted if t not in TRUSTED_TYPES)
    if foreign:
        raise ModelError(f"model pipeline contains untrusted type {foreign[0]!r}", where,
                         "only robconf's own orientation pipelines are loaded")
    try:
        pipe = sio.loads(blob, trusted=TRUSTED_TYPES)
    except Exception as exc:
        raise ModelError(f"model pipeline cannot be loaded ({type(exc).__name__}: {exc})", where,
                         "retrain with robconf train-orientation") from exc
    from sklearn.pipeline import Pipeline

    if not isinstance(pipe, Pipeline) or not hasattr(pipe, "predict_proba"):
        raise ModelError("model pipeline is not an orientation pipeline", where)
    return pipe


def load_model(path: str) -> OrientationModel:
    """Read a model file.

    Raises
    ------
    UsageError
        The file does not exist.
    ModelError
        Not HDF5 / not a model file / a pickle / untrusted types / missing parts.
    """
    from .io import read_tree_file

    try:
        tree = read_tree_file(path, "orientation_model", "model file")
    except ModelError:
        raise
    except DataError as exc:
        raise ModelError(exc.what, exc.where, "give a model written by robconf train-orientation") from exc
    where = f"{path}:/orientation_model"
    if tree.get("format") != MODEL_FORMAT:
        raise ModelError("not a robconf orientation model", where, f"attr format should be {MODEL_FORMAT!r}")
    if tree.get("format_version") != MODEL_VERSION:
        raise ModelError(f"unsupported model format version {tree.get('format_version')!r}", where,
                         f"this robconf reads version {MODEL_VERSION}")
    blob = tree.get("pipeline")
    if not isinstance(blob, np.ndarray) or blob.dtype != np.uint8 or blob.ndim != 1:
        raise ModelError("model file has no pipeline dataset (uint8 bytes)", where + "/pipeline")
    pipe = _loads_pipeline(blob.tobytes(), where + "/pipeline")
    try:
        shape = tuple(int(s) for s in json.loads(tree["sensor_shape"]))
        classes = [str(c) for c in np.atleast_1d(tree["classes"])]
        pca = None if tree.get("pca") in (None, "none", "") else float(tree["pca"])
        model = OrientationModel(
            pipeline=pipe, method=str(tree["method"]), pca=pca, classes=classes, sensor_shape=shape,
            cell_max=int(tree.get("cell_max", 127)),
            stuck=np.asarray(tree.get("stuck_cells", np.zeros(shape, np.uint8))).astype(bool),
            preprocessing=json.loads(tree.get("preprocessing") or "{}"),
            detection=json.loads(tree.get("grasp_detection") or "{}"),
            training_subjects=[str(s) for s in np.atleast_1d(tree.get("training_subjects", []))],
            evaluation=tree.get("evaluation"),
            info=json.loads(tree.get("info") or "{}"),
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise ModelError(f"model file is incomplete ({exc})", where, "retrain with robconf train-orientation") from exc
    if len(shape) != 2 or model.stuck.shape != shape:
        raise ModelError(f"model sensor shape {shape} is not (rows, cols)", where)
    n_classes = len(getattr(pipe, "classes_", []))
    if n_classes and n_classes > len(classes):
        raise ModelError("model pipeline has more classes than the file lists", where)
    return model


# --------------------------------------------------------------------------- prediction
@dataclass
class OrientationResult:
    """Per-frame orientation of a log.

    ``position`` is the class index as float (NaN outside an established grasp);
    ``probability`` (T, K) float32, NaN outside.
    """

    time: np.ndarray
    position: np.ndarray
    probability: np.ndarray
    established: np.ndarray
    grasp: np.ndarray
    total: np.ndarray
    active: np.ndarray
    spans: dict
    detection: dict
    classes: list[str]

    def summary(self) -> dict[str, Any]:
        est = self.established
        counts = np.bincount(self.position[est].astype(np.int64), minlength=len(self.classes)) if est.any() \
            else np.zeros(len(self.classes), dtype=np.int64)
        return {
            "frames": int(len(self.time)),
            "established_frames": int(est.sum()),
            "grasps": int(len(self.spans["start"])),
            "frames_per_position": {c: int(n) for c, n in zip(self.classes, counts)},
            "mean_max_probability": float(np.nanmean(self.probability.max(axis=1))) if est.any() else None,
            "detection": self.detection,
        }


def predict_log(
    reader,
    model: OrientationModel,
    *,
    calibration=None,
    signal: str | None = None,
    detector: GraspDetector | None = None,
    chunk: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> OrientationResult:
    """Predict the orientation of every established-grasp frame of an open log.

    The log is read in chunks (memory is one chunk plus (T, K) probabilities); features and
    probabilities are computed for every frame with the hand on the bar, and the frames that
    turn out not to be an established grasp are set to NaN.

    Raises
    ------
    ModelError
        The log's sensor shape or classes differ from the model's; calibration mismatch.
    """
    signal = signal or model.preprocessing.get("signal", "grip/pressure")
    progress = progress or (lambda done, total: None)
    shape, cell_max, wrap = _sensor_info(reader, signal)
    info = reader.signal_info(signal)
    where = f"{reader.display_name}:{info.data_path}"
    if tuple(shape) != tuple(model.sensor_shape):
        raise ModelError(
            f"model is for a {model.sensor_shape[0]}x{model.sensor_shape[1]} sensor but the log's is "
            f"{shape[0]}x{shape[1]}", where, "use a model trained on this sensor")
    attrs = reader.group_attrs(info.data_path.rsplit("/", 1)[0])
    log_classes = attrs.get("classes")
    if log_classes is not None:
        log_classes = [str(c) for c in np.atleast_1d(log_classes)]
        if log_classes != list(model.classes):
            raise ModelError(f"log's reference positions {log_classes} differ from the model's {list(model.classes)}",
                             where, "use a model trained for these positions")
    if calibration is not None:
        calibration.check_compatible(info.shape[1:], where, cell_max=attrs.get("cell_max"), wrap_axis=attrs.get("wrap_axis"))
    params = dict(model.detection)
    if detector is not None:
        params = detector.parameters()
    if calibration is not None:
        params["active_threshold"] = float(calibration.active_threshold)
    detector = GraspDetector(**params)
    stuck = model.stuck if calibration is None else None
    floor = float(model.preprocessing.get("floor_counts") or DEFAULT_FLOOR)
    pre = _Preprocessor(calibration, floor, stuck, detector.active_threshold, wrap)
    n = info.length
    k = len(model.classes)
    proba = np.full((n, k), np.nan, dtype=np.float32)
    total = np.empty(n, dtype=np.float64)
    active = np.empty(n, dtype=np.int32)
    times = []
    start = 0
    pipe = model.pipeline
    cls = np.asarray(pipe.classes_, dtype=np.int64)
    # 8192 frames per chunk keeps the float32 working copies to a few tens of MB.
    for t_chunk, raw in reader.iter_signal(signal, chunk=chunk or 8192):
        m = len(t_chunk)
        p, tot, act = pre(raw, where, start)
        total[start:start + m] = tot
        active[start:start + m] = act
        touching = np.flatnonzero(act >= detector.min_active)
        if len(touching):
            pr = pipe.predict_proba(normalised_features(p[touching]))
            block = np.zeros((len(touching), k), dtype=np.float32)
            block[:, cls] = pr
            proba[start + touching] = block
        times.append(t_chunk)
        start += m
        progress(start, n)
    time = np.concatenate(times) if times else np.zeros(0)
    det = detector.detect(time, total, active)
    proba[~det.established] = np.nan
    position = np.full(n, np.nan, dtype=np.float32)
    est = det.established
    if est.any():
        position[est] = np.argmax(proba[est], axis=1).astype(np.float32)
    return OrientationResult(time, position, proba, est, det.grasp, total, active, det.spans,
                             det.parameters, list(model.classes))


def configs_for(evaluate_what: str, method: str, pca: float | None) -> list[tuple[str, float | None]]:
    """The configurations ``--evaluate`` asks for: ``all``, ``method`` (the trained one), ``none``."""
    if evaluate_what == "none":
        return []
    if evaluate_what == "method":
        return [(method, pca)]
    if evaluate_what == "all":
        out = [("circular", None)]
        for m in ("svm", "bayes"):
            for p in (None, 0.95):
                out.append((m, p))
        if (method, pca) not in out:
            out.append((method, pca))
        return out
    raise UsageError(f"--evaluate must be all, method or none, got {evaluate_what!r}", "--evaluate")


def model_summary(model: OrientationModel, path: str | Path | None = None) -> dict[str, Any]:
    """Plain summary of a model (for --json)."""
    return {
        "model": str(path) if path else None,
        "method": model.method,
        "pca": model.pca,
        "classes": model.classes,
        "sensor_shape": list(model.sensor_shape),
        "training_subjects": model.training_subjects,
        "training_frames": model.info.get("training_frames"),
        "preprocessing": model.preprocessing,
        "grasp_detection": model.detection,
    }


def predict_to_file(
    log: str,
    model: OrientationModel,
    output: str,
    *,
    calibration: Any = None,
    parameters: dict[str, Any] | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> OrientationResult:
    """``robconf predict-orientation`` as a library call: predict and write ``/orientation``.

    Writes ``time``, ``position`` (NaN outside an established grasp), ``probability``,
    ``established``, ``grasp`` and the ``grasps`` table (one row per detected grasp with the
    position most of its frames voted for).
    """
    from .io import Provenance, check_output_path, open_log, write_result
    from .logdata import Table

    check_output_path(output, [log])
    with open_log(log) as reader:
        result = predict_log(reader, model, calibration=calibration, progress=progress)
        spans = result.spans
        est = result.established
        votes = np.zeros((len(spans["start"]), len(result.classes)), dtype=np.int64)
        if est.any():
            np.add.at(votes, (result.grasp[est], result.position[est].astype(np.int64)), 1)
        grasps = Table({**spans, "position": votes.argmax(axis=1).astype(np.int64) if len(votes) else np.zeros(0, np.int64)})
        params = {**(parameters or {}), "method": model.name, "grasp_detection": result.detection}
        with write_result(reader, output, provenance=Provenance(parameters=params), replace=["orientation"]) as out:
            out.write_group(
                "orientation",
                {"time": result.time, "position": result.position, "probability": result.probability,
                 "established": est.astype(np.uint8), "grasp": result.grasp, "grasps": grasps},
                attrs={"classes": list(result.classes), "method": model.name,
                       "training_subjects": list(model.training_subjects),
                       "position_outside_grasp": "NaN", "grasp_detection": result.detection},
                units={"time": "s"},
            )
    return result
