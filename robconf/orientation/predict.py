"""Orientation of a log's grasps (docs/method.md §3): :func:`predict_log` and the ``predict-orientation``
step :class:`PredictOrientation`, whose :class:`OrientationResult` writes ``/orientation``.

>>> import robconf
>>> res = robconf.predict_orientation(robconf.read_log("S9-LR.h5"), "orientation.h5")  # doctest: +SKIP
>>> res.summary()["frames_per_position"], res.to_frame(), res.plot()                     # doctest: +SKIP
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar, cast

import numpy as np

from .._params import Interval, recorded
from ..base import Group, Result, Step
from ..calibration import CALIBRATED_GROUP, Calibration, calibrated_chunks
from ..exceptions import ModelError
from ..grasp import GraspDetector, normalised_features
from .model import OrientationModel, load_model
from .training import DEFAULT_FLOOR, _frames_wrap_last, _Preprocessor, _sensor_info

if TYPE_CHECKING:  # pragma: no cover
    import pandas

    from ..log import Log

__all__ = ["OrientationResult", "PredictOrientation", "predict_log", "predict_orientation"]


@dataclass
class OrientationResult(Result):
    """Per-frame orientation of a log: what ``/orientation`` holds.

    ``position`` is the class index as float (NaN outside an established grasp);
    ``probability`` (T, K) float32, NaN outside.
    """

    group: ClassVar[str] = "orientation"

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
    method: str = ""
    training_subjects: list[str] = field(default_factory=list)
    parameters: dict[str, Any] = field(default_factory=dict)

    def summary(self) -> dict[str, Any]:
        """Frames, established frames and grasps, frames per position, mean top probability."""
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

    def groups(self) -> dict[str, Group]:
        """``/orientation``: ``time``, ``position``, ``probability``, ``established``, ``grasp`` and
        the ``grasps`` table (one row per established grasp with the position most of its frames
        voted for); attr ``classes``."""
        from ..logdata import Table

        spans, est = self.spans, self.established
        votes = np.zeros((len(spans["start"]), len(self.classes)), dtype=np.int64)
        if est.any():
            np.add.at(votes, (self.grasp[est], self.position[est].astype(np.int64)), 1)
        voted = votes.argmax(axis=1).astype(np.int64) if len(votes) else np.zeros(0, np.int64)
        datasets = {"time": self.time, "position": self.position, "probability": self.probability,
                    "established": est.astype(np.uint8), "grasp": self.grasp,
                    "grasps": Table({**spans, "position": voted})}
        attrs = {"classes": list(self.classes), "method": self.method,
                 "training_subjects": list(self.training_subjects), "position_outside_grasp": "NaN",
                 "grasp_detection": self.detection}
        return {self.group: Group(datasets, attrs, {"time": "s"})}

    def to_frame(self) -> pandas.DataFrame:
        """One row per frame: time, position, established, grasp, and ``probability[<class>]`` per class."""
        import pandas as pd

        columns: dict[str, np.ndarray] = {"time": self.time, "position": self.position,
                                          "established": self.established, "grasp": self.grasp}
        for j, name in enumerate(self.classes):
            columns[f"probability[{name}]"] = self.probability[:, j]
        return pd.DataFrame(columns)

    def plot(self, **kwargs: Any) -> tuple[Any, Any]:
        """Position over time (a step plot, gaps outside an established grasp) over the
        probability of every position (an image, time by class).

        Returns
        -------
        fig, axes
            ``axes[0]`` the position (line gid ``position``), ``axes[1]`` the probability
            (image gid ``probability``).
        """
        import matplotlib

        from ..plotting import use_agg

        use_agg()
        import matplotlib.pyplot as plt

        k = len(self.classes)
        fig, axes = plt.subplots(2, 1, figsize=(11, 5.5), sharex=True, layout="constrained",
                                 gridspec_kw={"height_ratios": [1, 1.4]})
        ax_pos, ax_prob = axes
        ax_pos.step(self.time, self.position, where="post", color="#08519c", lw=1.2, gid="position")
        for ax in axes:
            ax.set_yticks(range(k), self.classes)
            ax.set_ylim(-0.5, k - 0.5)
        ax_pos.set_ylabel("position")
        ax_pos.grid(True, alpha=0.3)
        t0, t1 = (float(self.time[0]), float(self.time[-1])) if len(self.time) else (0.0, 1.0)
        cmap = matplotlib.colormaps["viridis"].with_extremes(bad="#eeeeee")  # outside an established grasp
        image = ax_prob.imshow(np.ma.masked_invalid(self.probability.T), aspect="auto", origin="lower",
                               interpolation="nearest", extent=(t0, t1, -0.5, k - 0.5), vmin=0.0, vmax=1.0,
                               cmap=cmap, gid="probability")
        fig.colorbar(image, ax=list(axes), label="probability", pad=0.01)
        ax_prob.set_ylabel("position")
        ax_prob.set_xlabel("time (s)")
        ax_prob.set_xlim(t0, t1)
        fig.suptitle(f"hand orientation ({self.method})" if self.method else "hand orientation")
        return fig, list(axes)


    def save_figures(self, path: str | os.PathLike) -> list[str]:
        """:meth:`plot` into ``path``; the posterior of every position over time (thesis Fig 3.10)
        into ``FIG-posterior.EXT``; total pressure and active cells with the established grasps
        (Fig 3.7) into ``FIG-grip.EXT``."""
        from ..plotting import save_figure, sibling_figure
        from ..plotting.grip import plot_grip_activity
        from ..plotting.orientation import plot_posterior

        save_figure(self.plot()[0], path)
        posterior, grip = sibling_figure(path, "posterior"), sibling_figure(path, "grip")
        save_figure(plot_posterior(self.time, self.probability, self.classes, self.established)[0], posterior)
        spans = list(zip(np.asarray(self.spans["start"], float), np.asarray(self.spans["end"], float)))
        save_figure(plot_grip_activity(self.time, self.total, self.active, spans)[0], grip)
        return [str(path), str(posterior), str(grip)]


def predict_log(
    reader: Any,
    model: OrientationModel,
    *,
    calibration: Calibration | None = None,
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
            raise ModelError(f"log's reference positions {log_classes} differ from the model's "
                             f"{list(model.classes)}", where, "use a model trained for these positions")
    cells = _calibrated_source(reader, model, calibration, signal)
    if cells is not None:
        cells.check_compatible(info.shape[1:], where, cell_max=attrs.get("cell_max"), wrap_axis=attrs.get("wrap_axis"))
    params = dict(model.detection)
    if detector is not None:
        params = detector.parameters()
    if cells is not None:
        params["active_threshold"] = float(cells.active_threshold)
    detector = GraspDetector(**params)
    n = info.length
    k = len(model.classes)
    proba = np.full((n, k), np.nan, dtype=np.float32)
    total = np.empty(n, dtype=np.float64)
    active = np.empty(n, dtype=np.int32)
    times = []
    start = 0
    pipe = model.pipeline
    cls = np.asarray(pipe.classes_, dtype=np.int64)
    for t_chunk, p, tot, act in _frames(reader, model, calibration, cells, signal, where, wrap, detector, chunk):
        m = len(t_chunk)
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
                             det.parameters, list(model.classes), method=model.name,
                             training_subjects=list(model.training_subjects))


def _calibrated_source(reader: Any, model: OrientationModel, calibration: Calibration | None,
                       signal: str) -> Calibration | None:
    """The calibration whose cells the model sees, or None for cleaned raw counts.

    ``calibration`` when given; else, for a model trained on calibrated cells, the one
    ``calibrate apply`` embedded in the log (its stored cube is then read when present, the
    cells recomputed from the raw counts when not); else None.
    """
    if calibration is not None:
        return calibration
    embedded = f"/{CALIBRATED_GROUP}/calibration"
    if model.preprocessing.get("pressure") != "calibrated" or not reader.has(embedded):
        return None
    if str(reader.group_attrs(f"/{CALIBRATED_GROUP}").get("source_signal", "")) != signal:
        return None
    return Calibration.from_log(reader, embedded)


def _frames(reader: Any, model: OrientationModel, calibration: Calibration | None, cells: Calibration | None,
            signal: str, where: str, wrap: int, detector: GraspDetector,
            chunk: int | None) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """``(time, pressure with the wrap axis last, total, active cells)`` per chunk (by default
    calibrated cells in the chunks of ``calibrate apply``, raw ones in 8192 frames: a few tens
    of MB of float32 working copies)."""
    if cells is not None:
        # the given calibration on the fly; else the log's stored cube, or its embedded calibration on the fly
        for t, p, tot, act in calibrated_chunks(reader, signal, calibration, chunk):
            yield t, _frames_wrap_last(p, wrap), tot.astype(np.float64), act
        return
    floor = float(model.preprocessing.get("floor_counts") or DEFAULT_FLOOR)
    pre = _Preprocessor(None, floor, model.stuck, detector.active_threshold, wrap)
    start = 0
    for t, raw in reader.iter_signal(signal, chunk=chunk or 8192):
        yield (t, *pre(raw, where, start))
        start += len(t)


class PredictOrientation(Step):
    """Identify the hand's orientation in every frame of established grasp; writes ``/orientation``.

    Parameters
    ----------
    model : OrientationModel or path
        A model from :func:`~robconf.orientation.train_orientation`, or its file
        (``robconf train-orientation``).
    calibration : Calibration or path, optional
        Calibrate the raw frames on the fly (as the model was trained, or better). Without it,
        a model trained on calibrated cells sees the log's own calibrated cells: the cube
        ``calibrate apply --pressure`` stored, or, when there is none, the cells recomputed
        from the raw counts and the calibration embedded in ``/calibrated/grip`` (the same
        values as a float32 cube).
    signal : str, optional
        The raw grip signal; default the one the model was trained on.
    chunk : int, optional
        Frames per chunk read (default: those of ``calibrate apply`` for calibrated cells,
        else 8192).
    progress : callable, optional
        ``progress(frames_done, frames)`` as the log is read.
    """

    name = "predict-orientation"
    group = "orientation"
    _parameter_constraints: ClassVar[dict[str, list[Any]]] = {
        "model": [OrientationModel, "path"],
        "calibration": [Calibration, "path", None],
        "signal": ["string", None],
        "chunk": [Interval(int, 1, None), None],
        "progress": [Callable, None],
    }

    def __init__(
        self,
        model: OrientationModel | str | os.PathLike | None = None,
        *,
        calibration: Calibration | str | os.PathLike | None = None,
        signal: str | None = None,
        chunk: int | None = None,
        progress: Callable[[int, int], None] | None = None,
    ):
        self.model = model
        self.calibration = calibration
        self.signal = signal
        self.chunk = chunk
        self.progress = progress

    def _compute(self, log: Log) -> OrientationResult:
        model = self.model if isinstance(self.model, OrientationModel) else load_model(str(self.model))
        result = predict_log(log.reader, model, calibration=Calibration.given(self.calibration), signal=self.signal,
                             chunk=self.chunk, progress=self.progress)
        result.parameters = {"model": recorded(self.model), "calibration": recorded(self.calibration),
                             "method": model.name, "grasp_detection": result.detection}
        return result


def predict_orientation(log: Log | str | os.PathLike, model: OrientationModel | str | os.PathLike, *,
                        verbose: Any = None, **params: Any) -> OrientationResult:
    """``PredictOrientation(model, **params).compute(log)``: the ``predict-orientation`` step."""
    return cast(OrientationResult, PredictOrientation(model, **params).compute(log, verbose=verbose))
