"""The ``train-orientation`` step (docs/method.md §3): :class:`TrainOrientation` and its result.

Training reads several labeled logs (one subject and recording each) and writes a model file
of its own. Its input contract is a mapping ``{"logs": [path, ...]}``;
:func:`robconf.base.run_step` checks the output against every input, computes, and saves the
model with :meth:`OrientationTraining.save` (and the PCA figure with ``plot``).
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable, Mapping
from typing import Any, ClassVar

from .._docs import fill_doc
from .._params import Interval, Options
from ..base import Group, Result, Step
from ..calibration import Calibration
from ..exceptions import UsageError
from ..grasp import GRASP_CONSTRAINTS, GraspDetector
from .classifier import DEFAULT_METHOD, DEFAULT_PCA, METHODS, check_method
from .evaluation import EVALUATE, configs_for
from .model import OrientationModel

__all__ = ["TrainOrientation", "OrientationTraining"]

#: the grasp detector's defaults, from its own fields (written once, in GraspDetector)
_GRASP: dict[str, Any] = {f.name: f.default for f in dataclasses.fields(GraspDetector)}
_GRASP_PARAMS = ("active_threshold", "min_active", "level_tol", "max_rate", "min_duration_s")


@fill_doc
class TrainOrientation(Step):
    """Train a hand-orientation model on labeled grasp logs and evaluate it like the thesis.

    Parameters
    ----------
    %(method)s
    %(pca)s
    evaluate : {"all", "method", "none"}
        Evaluate every method x PCA on/off and the scikit-learn baseline, the one trained, or
        nothing (evaluation needs two or more subjects).
    label : str
        Label signal (int per frame, -1 unlabeled).
    stride : int
        Use every N-th established-grasp frame.
    jobs : int
        Parallel fits during the evaluation (≥ 1).
    calibration : Calibration or path, optional
        Calibrate the raw frames on the fly before training.
    %(active_threshold)s
    %(min_active)s
    %(level_tol)s
    %(grasp:max_rate)s
    %(min_duration_s)s

    The last five are the established-grasp detector's (:class:`~robconf.grasp.GraspDetector`,
    whose fields hold the defaults).
    progress : callable, optional
        ``progress(done, total)`` while the logs are read.

    Examples
    --------
    >>> training = TrainOrientation(evaluate="none").compute({"logs": ["S1-L1.h5", "S1-L2.h5"]})  # doctest: +SKIP
    >>> training.save("orientation.h5")                                                     # doctest: +SKIP
    """

    name = "train-orientation"
    group = "orientation_model"
    #: compute takes ``{"logs": [...]}`` and the result is a model file of its own
    takes: ClassVar[str] = "recordings"
    _parameter_constraints: ClassVar[dict[str, list[Any]]] = {
        "method": [Options(*METHODS)],
        "pca": [Interval(float, 0, 1, closed="right"), None],
        "evaluate": [EVALUATE],
        "label": ["string"],
        "stride": [Interval(int, 1, None)],
        "jobs": [Interval(int, 1, None)],
        "calibration": [Calibration, "path", None],
        **{key: GRASP_CONSTRAINTS[key] for key in _GRASP_PARAMS},
        "progress": [Callable, None],
    }

    def __init__(
        self,
        *,
        method: str = DEFAULT_METHOD,
        pca: float | None = DEFAULT_PCA,
        evaluate: str = "method",
        label: str = "grip/orientation",
        stride: int = 20,
        jobs: int = 1,
        calibration: Calibration | str | os.PathLike | None = None,
        active_threshold: float = _GRASP["active_threshold"],
        min_active: int = _GRASP["min_active"],
        level_tol: float = _GRASP["level_tol"],
        max_rate: float = _GRASP["max_rate"],
        min_duration_s: float = _GRASP["min_duration_s"],
        progress: Callable[[int, int], None] | None = None,
    ):
        self.method = method
        self.pca = pca
        self.evaluate = evaluate
        self.label = label
        self.stride = stride
        self.jobs = jobs
        self.calibration = calibration
        self.active_threshold = active_threshold
        self.min_active = min_active
        self.level_tol = level_tol
        self.max_rate = max_rate
        self.min_duration_s = min_duration_s
        self.progress = progress

    def _check(self) -> None:
        check_method(self.method, self.pca)

    def input_paths(self, recordings: Mapping[str, Any]) -> list[str | os.PathLike]:
        """The training logs of ``{"logs": [...]}``.

        Raises
        ------
        UsageError
            Not such a mapping, or no log in it.
        """
        if not isinstance(recordings, Mapping) or set(recordings) - {"logs"}:
            raise UsageError(f"{self.name} takes {{'logs': [paths]}}", self.name)
        logs = list(recordings.get("logs") or [])
        if not logs:
            raise UsageError("no training logs", self.name, "give the labeled logs, one per subject and recording")
        return logs

    def compute(self, log: Any, *, verbose: Any = None) -> OrientationTraining:
        """Read the labeled frames of ``{"logs": [...]}``, train, and evaluate.

        Parameters
        ----------
        log : mapping
            ``{"logs": [path, ...]}``; named ``log`` as in every step.
        verbose : bool or str, optional

        Returns
        -------
        OrientationTraining
        """
        from .._logging import use_log_level
        from .model import train_orientation
        from .training import load_training_data

        with use_log_level(verbose):
            self.check()
            files = [str(p) for p in self.input_paths(log)]
            configs = configs_for(self.evaluate, self.method, self.pca)
            detector = GraspDetector(**{key: getattr(self, key) for key in _GRASP_PARAMS})
            cal = Calibration.given(self.calibration)
            data = load_training_data(files, label=self.label, detector=detector, calibration=cal,
                                      stride=self.stride, progress=self.progress)
            if cal is not None:
                data.preprocessing["calibration"] = str(self.calibration)
            model = train_orientation(data, self.method, self.pca, evaluate_configs=configs, n_jobs=self.jobs)
        parameters = {"method": self.method, "pca": self.pca, "evaluate": self.evaluate, "label": self.label,
                      "stride": self.stride, "calibration": str(self.calibration) if self.calibration else None,
                      "grasp_detection": data.detection}
        return OrientationTraining(model, parameters, data=data)

    def _compute(self, log: Any) -> OrientationTraining:
        return self.compute(log)


class OrientationTraining(Result):
    """A trained orientation model: the file ``train-orientation`` writes and what it prints.

    Attributes
    ----------
    model : OrientationModel
    parameters : dict
        What it was trained with (recorded as provenance).
    data : TrainingData or None
        The frames trained on (None when rebuilt from a model file).
    """

    group = "orientation_model"

    def __init__(self, model: OrientationModel, parameters: dict[str, Any], *, data: Any = None):
        self.model = model
        self.parameters = parameters
        self.data = data

    def groups(self) -> dict[str, Group]:
        """None: a model is a file of its own (:meth:`save`, skops, never pickle), not groups of a log."""
        return {}

    def save(self, path: str | os.PathLike) -> None:
        """Write the model file (atomically) with the provenance of the logs read."""
        from .model import save_model

        save_model(self.model, str(path), provenance=self.provenance(),
                   readers=self.data.readers if self.data is not None else ())

    @classmethod
    def from_log(cls, log: Any) -> OrientationTraining:
        """The training from a model file (``train-orientation``'s output; ``log`` is its path).

        Raises
        ------
        ModelError
            Not a model file.
        """
        from .model import load_model

        return cls(load_model(str(log)), {})

    def summary(self) -> dict[str, Any]:
        """Method, PCA, classes, sensor, subjects, frames, tuning, files, grasp detection and evaluation."""
        m = self.model
        return {
            "method": self.parameters.get("method", m.name),
            "pca": self.parameters.get("pca"),
            "classes": m.classes,
            "sensor_shape": list(m.sensor_shape),
            "training_subjects": m.training_subjects,
            "training_frames": m.info["training_frames"],
            "tuning": m.info["tuning"],
            "files": m.info["training_files"],
            "grasp_detection": self.data.detection if self.data is not None else m.detection,
            "preprocessing": self.data.preprocessing if self.data is not None else m.preprocessing,
            "evaluation": m.evaluation,
        }

    def plot(self, **kwargs: Any) -> tuple[Any, Any]:
        """The PCA components kept per training-set size (thesis Fig 3.8)."""
        from ..plotting.orientation import plot_pca_components
        from .pca_sizes import components_by_size, find_components_by_size

        found = find_components_by_size(self.model.evaluation)
        if found is None:
            if self.data is None:
                raise UsageError("the model holds no evaluation to draw", self.group)
            found = components_by_size(self.data.X)
        sizes, comps = found
        return plot_pca_components(sizes, comps)
