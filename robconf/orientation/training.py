"""Training data for the orientation models (docs/method.md §3): the labeled frames of an established
grasp (:mod:`robconf.grasp`) of one log per subject and recording (``/meta`` attrs ``subject``
and ``recording``), as features normalised by the frame's total.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from .._params import Interval
from ..exceptions import DataError, ParameterError, UsageError
from ..grasp import GraspDetector, clean_frames, frame_stats, normalised_features

__all__ = ["DEFAULT_FLOOR", "TrainingData", "load_training_data"]

#: Raw counts at or below this are the cell's resting level when no calibration is given.
DEFAULT_FLOOR = 10.0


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
        No files.
    ParameterError
        ``stride`` below 1, or a ``label`` outside the grip ``signal``'s stream.
    DataError
        Missing ``subject``/``recording``/labels, mismatched sensors or classes, labels out
        of range or all -1, a single class, a subject with no labeled established grasp.
    """
    from ..io import open_log

    if not files:
        raise UsageError("no training files", "load_training_data", "give one or more logs")
    if not Interval(int, 1, None).is_satisfied_by(stride):
        raise ParameterError("stride", "an integer ≥ 1", stride, "load_training_data")
    if _grip_stream(label) != _grip_stream(signal) or "/" not in label:
        raise ParameterError("label", f"a signal of the {_grip_stream(signal)!r} stream (e.g. grip/orientation)",
                             label, "load_training_data")
    detector = detector or GraspDetector()
    progress = progress or (lambda done, total: None)
    if calibration is not None:
        detector = GraspDetector(**{**detector.parameters(), "active_threshold": float(calibration.active_threshold)})
    per_file = []
    readers = []
    classes: list[str] = []
    shape: tuple[int, int] = (0, 0)
    cell_max = 127
    idle_high: np.ndarray | None = None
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
            f_shape, f_max, wrap = _sensor_info(reader, signal)
            try:
                f_classes = _classes_of(reader, label)
            except DataError as exc:
                raise DataError(f"training log has no labels {label!r}", exc.where,
                                "label the frames (int per frame, -1 unlabeled) or name the label signal") from exc
            if f_classes is None:
                raise DataError("labels have no 'classes' attr", f"{where}:/streams/{_grip_stream(label)}",
                                "the stream needs attr classes: the reference position names in angular order")
            if i == 0:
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
            if not (lab >= 0).any():
                raise DataError("every label is -1 (no frame is labeled)", f"{where}:{label}",
                                "label each grasp's frames with the index of its reference position")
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
    stuck = _stuck_cells(idle_high, idle_frames) if idle_high is not None else np.zeros(shape, dtype=bool)
    # A subject with no usable frame at all is an error: nothing could be learned or tested.
    by_subject: dict[str, int] = {}
    for f in per_file:
        by_subject[f["subject"]] = by_subject.get(f["subject"], 0) + f["used"]
    for f in per_file:
        if by_subject[f["subject"]] == 0:
            raise DataError(f"subject {f['subject']} has no labeled frame of an established grasp", f["file"],
                            "check the labels, or loosen the grasp detection (min_active, level_tol, max_rate)")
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
        recording=np.concatenate(r_parts).astype(str), classes=list(classes), sensor_shape=shape,
        cell_max=int(cell_max), files=per_file, stuck=stuck, preprocessing=preprocessing,
        detection=detector.parameters(), readers=readers,
    )

