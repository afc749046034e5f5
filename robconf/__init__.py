"""robconf: robot confidence in its human co-worker, and role change, for pHRC.

The pipeline steps are modules of this package (:mod:`robconf.calibration`,
:mod:`robconf.orientation`, :mod:`robconf.reactions`, :mod:`robconf.confidence`,
:mod:`robconf.role_change`); logs are read and written by :mod:`robconf.io`. Submodules are
imported on first use so that ``import robconf`` stays light.
"""

from __future__ import annotations

import importlib
from typing import Any

from ._version import __version__
from .exceptions import DataError, ModelError, RobconfError, SpecError, UsageError

# Public names and the module that defines each (imported lazily, PEP 562).
_LAZY = {
    "open_log": "io",
    "write_log": "io",
    "write_result": "io",
    "Provenance": "io",
    "LogData": "logdata",
    "Stream": "logdata",
    "Table": "logdata",
    "simulate": "simulate",
}

__all__ = [
    "__version__",
    "RobconfError",
    "UsageError",
    "SpecError",
    "DataError",
    "ModelError",
    *_LAZY,
]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        module = importlib.import_module(f".{_LAZY[name]}", __name__)
        return module if name == _LAZY[name] else getattr(module, name)
    raise AttributeError(f"module 'robconf' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
