"""robconf: robot confidence in its human co-worker, and role change, for pHRC.

Everything a command does is a library call (docs/method.md §10)::

    import robconf
    log = robconf.read_log("run.h5")
    spec = robconf.read_spec("configs/role-change.yaml")
    conf = robconf.score(log, spec)
    roles = robconf.roles(conf, spec)
    fig, axes = roles.plot()
    log.with_results(conf, roles).save("out.h5")

Names are imported on first use (PEP 562), so ``import robconf`` stays light.
"""

from __future__ import annotations

import importlib
from typing import Any

from ._version import __version__
from .exceptions import DataError, ModelError, ParameterError, RobconfError, SpecError, UsageError

# Public name -> "module" or "module:attribute" (imported lazily).
_LAZY = {
    # logs
    "read_log": "log",
    "read_file": "importers.reading",
    "Log": "log",
    "Signal": "log",
    "Stream": "logdata",
    "Table": "logdata",
    # the step shape
    "Step": "base",
    "Result": "base",
    "run_step": "base",
    # task specs
    "read_spec": "scoring.spec",
    "TaskSpec": "scoring.spec",
    # the pipeline steps as objects (docs/method.md §10) and as functions
    "ApplyCalibration": "calibration",
    "PredictOrientation": "orientation",
    "DetectReactions": "reactions",
    "Score": "scoring.confidence",
    "Roles": "role_change",
    "Calibration": "calibration",
    "fit_calibration": "calibration",
    "apply_calibration": "calibration",
    "train_orientation": "orientation",
    "predict_orientation": "orientation",
    "detect_reactions": "reactions",
    "score": "scoring.confidence",
    "roles": "role_change",
    "simulate": "simulation:simulate_log",
    # the report (docs/method.md §11)
    "build_report": "report",
    "write_report": "report",
    # the study across logs (docs/method.md §12)
    "study": "studies",
    "Study": "studies",
    # logging
    "set_log_level": "_logging",
}

__all__ = [
    "__version__",
    "RobconfError",
    "UsageError",
    "ParameterError",
    "SpecError",
    "DataError",
    "ModelError",
    *_LAZY,
]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        module_name, _, attr = _LAZY[name].partition(":")
        module = importlib.import_module(f".{module_name}", __name__)
        return getattr(module, attr or name)
    raise AttributeError(f"module 'robconf' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
