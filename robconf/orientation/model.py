"""Orientation models (docs/method.md §3): :func:`train_orientation` and the model file.

Model files (``/orientation_model``) hold the fitted pipeline serialised with skops (no pickle:
loading cannot run code) and are loaded only with :data:`TRUSTED_TYPES`, plus classes, sensor
shape, preprocessing, training subjects and evaluation tables.
"""

from __future__ import annotations

import json
import time as _time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..exceptions import DataError, ModelError
from .classifier import DEFAULT_METHOD, DEFAULT_PCA, GroupTunedClassifier, _config_name
from .evaluation import evaluate
from .training import TrainingData

__all__ = ["TRUSTED_TYPES", "OrientationModel", "train_orientation", "save_model", "load_model", "archive_types"]

#: Format tag of model files.
MODEL_FORMAT = "robconf-orientation-model"
MODEL_VERSION = 1
#: Every type a model file's pipeline may contain; nothing else is loaded.
TRUSTED_TYPES = [
    "robconf.orientation.CircularTemplateClassifier",
    "robconf.orientation.GaussianBayesClassifier",
    "sklearn.pipeline.Pipeline",
    "sklearn.preprocessing._data.StandardScaler",
    "sklearn.decomposition._pca.PCA",
    "sklearn.svm._classes.SVC",
    "sklearn.calibration.CalibratedClassifierCV",
    "sklearn.calibration._CalibratedClassifier",
    "sklearn.calibration._SigmoidCalibration",
    "sklearn.calibration._TemperatureScaling",
    "sklearn.discriminant_analysis.LinearDiscriminantAnalysis",  # bayes of model files before issue 19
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


def train_orientation(
    data: TrainingData,
    method: str = DEFAULT_METHOD,
    pca: float | None = DEFAULT_PCA,
    *,
    evaluate_configs: Sequence[tuple[str, float | None]] = (),
    n_jobs: int = 1,
    progress: Callable[[int, int], None] | None = None,
) -> OrientationModel:
    """Fit the chosen pipeline on all training frames, and evaluate the given configurations.

    Parameters
    ----------
    data : TrainingData
        From :func:`~robconf.orientation.load_training_data`.
    method, pca
        The classifier (see :func:`~robconf.orientation.make_pipeline`).
    evaluate_configs : sequence of (method, pca)
        Configurations evaluated like the thesis (:func:`~robconf.orientation.evaluate`),
        e.g. :func:`~robconf.orientation.configs_for` ``("all", method, pca)``.
    n_jobs : int
        Parallel fits during the evaluation.

    Returns
    -------
    OrientationModel
        Save it with :func:`save_model`; ``info["tuning"]`` holds the hyper-parameters chosen
        by grouped cross-validation over the subjects (:func:`~robconf.orientation.tune`).
    """
    from threadpoolctl import threadpool_limits

    est = GroupTunedClassifier(method, pca, data.sensor_shape, n_positions=len(data.classes))
    evaluation = evaluate(data, evaluate_configs, n_jobs=n_jobs, progress=progress) if evaluate_configs else None
    t0 = _time.perf_counter()
    with threadpool_limits(limits=1):
        est.fit(data.X, data.y, groups=data.subject)
    pipe = est.pipeline_
    info = {
        "tuning": est.search_,
        "training_files": [{k: v for k, v in f.items()} for f in data.files],
        "training_frames": int(len(data.y)),
        "fit_seconds": _time.perf_counter() - t0,
        "class_frames": np.bincount(data.y, minlength=len(data.classes)).tolist(),
    }
    return OrientationModel(
        pipeline=pipe, method=method, pca=pca, classes=list(data.classes), sensor_shape=data.sensor_shape,
        cell_max=data.cell_max, stuck=data.stuck, preprocessing=data.preprocessing, detection=data.detection,
        training_subjects=data.subjects, evaluation=evaluation, info=info,
    )


def _evaluation_tree(ev: dict) -> dict:
    from ..logdata import Table

    curve = ev["pca_components"]
    tree: dict[str, Any] = {
        "summary": Table({k: np.asarray(v) for k, v in ev["summary"].items()}),
        "subjects": list(ev["subjects"]),
        "pca_components": Table({"frames": np.asarray(curve["frames"], dtype=np.int64),
                                 "components": np.asarray(curve["components"], dtype=np.int64)}),
        "pca_components_variance": float(curve["variance"]),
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

    from ..io import write_tree_file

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


#: Most bytes a model archive may inflate to (robconf's pipelines are a few MB): a member
#: declaring more (a padded schema.json, an .npy header claiming GBs) is refused before reading.
MAX_ARCHIVE_BYTES = 256 * 1024 * 1024


def check_archive_sizes(blob: bytes, where: str, limit: int = MAX_ARCHIVE_BYTES) -> None:
    """Refuse a skops archive whose members declare more than ``limit`` bytes in all, or whose
    ``.npy`` member declares an array larger than the member holds.

    Raises
    ------
    ModelError
    """
    import io as _io
    import zipfile

    try:
        with zipfile.ZipFile(_io.BytesIO(blob)) as zf:
            members = zf.infolist()
            total = sum(m.file_size for m in members)
            if total > limit:
                raise ModelError(f"model archive inflates to {total / 1e6:.0f} MB (limit {limit // (1 << 20)} MB)",
                                 where, "retrain with robconf train-orientation")
            for m in members:
                if m.filename.endswith(".npy"):
                    with zf.open(m) as fh:
                        major, _ = np.lib.format.read_magic(fh)
                        read_header = (np.lib.format.read_array_header_1_0 if major == 1
                                       else np.lib.format.read_array_header_2_0)
                        shape, _, dtype = read_header(fh)  # the header only, nothing inflated
                    declared = int(np.prod(shape, dtype=np.float64)) * dtype.itemsize
                    if declared > m.file_size:
                        raise ModelError(f"model array {m.filename} declares {declared / 1e6:.3g} MB "
                                         f"but holds {m.file_size / 1e6:.3g} MB", where,
                                         "the file is damaged or forged; retrain with robconf train-orientation")
    except ModelError:
        raise
    except Exception as exc:  # a corrupt archive: zipfile and numpy raise many kinds
        raise ModelError(f"model pipeline cannot be read ({type(exc).__name__})", where,
                         "retrain with robconf train-orientation") from exc


def _loads_pipeline(blob: bytes, where: str):
    import skops.io as sio

    if blob[:1] == b"\x80" or blob[:1] in (b"(", b"]", b"}", b"c") and not blob.startswith(b"PK"):
        raise ModelError("model file holds a pickle; robconf never loads pickles (they can run code)", where,
                         "retrain with robconf train-orientation")
    if not blob.startswith(b"PK"):
        raise ModelError("model pipeline is not a skops archive", where, "retrain with robconf train-orientation")
    check_archive_sizes(blob, where)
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
    from ..io import read_tree_file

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
        dims = [int(s) for s in json.loads(tree["sensor_shape"])]
        if len(dims) != 2:
            raise ModelError(f"model sensor shape {tuple(dims)} is not (rows, cols)", where)
        shape = (dims[0], dims[1])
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
    if model.stuck.shape != shape:
        raise ModelError(f"model sensor shape {shape} is not (rows, cols)", where)
    n_classes = len(getattr(pipe, "classes_", []))
    if n_classes and n_classes > len(classes):
        raise ModelError("model pipeline has more classes than the file lists", where)
    _probe(pipe, shape, where + "/pipeline")
    return model


def _probe(pipe: Any, shape: tuple[int, int], where: str) -> None:
    """Refuse a pipeline whose arrays do not fit the sensor (wrong shapes): one frame must predict."""
    from ..grasp import normalised_features

    frame = np.ones((1, *shape), dtype=np.float32)
    try:
        proba = np.asarray(pipe.predict_proba(normalised_features(frame)))
    except Exception as exc:  # sklearn raises ValueError, IndexError, TypeError ... on mismatched arrays
        raise ModelError(f"model pipeline does not fit its {shape[0]}x{shape[1]} sensor "
                         f"({type(exc).__name__}: {' '.join(str(exc).split())[:120]})", where,
                         "the file is damaged or forged; retrain with robconf train-orientation") from exc
    if proba.ndim != 2 or proba.shape[0] != 1:
        raise ModelError(f"model pipeline gives probabilities of shape {proba.shape} for one frame", where)

