"""Hand orientation on the handlebar from the grasp pattern (docs/method.md §3, thesis ch. 3.2).

Training data are labeled grip frames of an established grasp (:mod:`robconf.grasp`), one log
per subject and recording (``/meta`` attrs ``subject`` and ``recording``). Features are the
cell pressures normalised by the frame's total.

- :mod:`.classifier`: the methods (``circular``, the default and wrap-aware; ``svm``; ``bayes``)
  and the plain scikit-learn ``baseline`` as pipelines, their hyper-parameters chosen by
  grouped cross-validation over subjects (:class:`GroupTunedClassifier`);
- :mod:`.training`: :func:`load_training_data`;
- :mod:`.evaluation`: Scenario 1 and 2 of the thesis, :func:`evaluate`;
- :mod:`.model`: :func:`train_orientation` and the model file (skops, never pickle);
- :mod:`.train_step`: the ``train-orientation`` step :class:`TrainOrientation` (``{"logs": [...]}``
  in, a model file out) and its result :class:`OrientationTraining`;
- :mod:`.predict`: :func:`predict_log`, and the ``predict-orientation`` step
  :class:`PredictOrientation` / :func:`predict_orientation` writing ``/orientation``.
"""

from __future__ import annotations

from .classifier import (
    BASELINE,
    DEFAULT_METHOD,
    DEFAULT_PARAMS,
    DEFAULT_PCA,
    METHODS,
    CircularTemplateClassifier,
    GaussianBayesClassifier,
    GroupTunedClassifier,
    check_method,
    make_pipeline,
    parse_pca,
    tune,
)
from .evaluation import (
    PCA_CURVE_VARIANCE,
    OneSubjectSplit,
    WithinSubjectSplit,
    circular_error,
    configs_for,
    evaluate,
    pca_components,
)
from .model import TRUSTED_TYPES, OrientationModel, archive_types, load_model, save_model, train_orientation
from .predict import OrientationResult, PredictOrientation, predict_log, predict_orientation
from .train_step import OrientationTraining, TrainOrientation
from .training import DEFAULT_FLOOR, TrainingData, load_training_data

__all__ = [
    "TrainOrientation",
    "OrientationTraining",
    "METHODS",
    "BASELINE",
    "DEFAULT_METHOD",
    "DEFAULT_PARAMS",
    "PCA_CURVE_VARIANCE",
    "DEFAULT_PCA",
    "DEFAULT_FLOOR",
    "TRUSTED_TYPES",
    "CircularTemplateClassifier",
    "GaussianBayesClassifier",
    "GroupTunedClassifier",
    "WithinSubjectSplit",
    "OneSubjectSplit",
    "TrainingData",
    "OrientationModel",
    "OrientationResult",
    "PredictOrientation",
    "make_pipeline",
    "check_method",
    "parse_pca",
    "load_training_data",
    "evaluate",
    "tune",
    "pca_components",
    "configs_for",
    "train_orientation",
    "save_model",
    "load_model",
    "archive_types",
    "predict_log",
    "predict_orientation",
    "circular_error",
]
