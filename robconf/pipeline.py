"""Pipeline files of ``robconf batch``: the steps to chain over each log, and their parameters.

A pipeline is YAML::

    name: blasting study        # optional
    timeout: 600                # optional: seconds one log may take
    steps:
      - calibrate-apply: {calibration: cal.h5}
      - score: {task: ../configs/anbot-blasting.yaml}
      - roles: {risk: moderate, plot: png}

A step is a step name alone or a one-key mapping from the name to its parameters: the
parameters of the library step (:data:`robconf.base.STEPS`; ``-`` and ``_`` alike), or the
fields of :class:`robconf.importers.ImportOptions` for ``import`` (first step only).
``plot: png|svg|pdf`` (or ``true``) asks for the step's figure beside the result. Every
parameter is checked by the step itself when the pipeline is read, so a bad pipeline is
refused before any log is touched, with the place named (``p.yaml:steps[1].roles.c_thresh``).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ConfigDict, ValidationError, field_validator

from .exceptions import ParameterError, RobconfError, SpecError, UsageError

__all__ = ["IMPORT", "StepSpec", "Pipeline", "parse_pipeline", "load_pipeline", "build_step"]

#: parameters a pipeline may not set: the batch owns input, output and where figures go
_RESERVED = {"output", "o", "in_place", "json", "quiet", "q", "help", "plot", "log", "verbose"}

#: the step that builds a log from lab files (it reads a lab file, not a log), and its group
IMPORT = "import"
_IMPORT_GROUP = "/streams"

def _known_steps() -> list[str]:
    """The steps a pipeline runs on each log: import, and every step that takes one log (not fit or train)."""
    from .base import STEPS, step_class

    return [IMPORT, *(name for name in STEPS if name != IMPORT and step_class(name).takes == "log")]


def _step_group(name: str) -> str:
    from .base import step_class

    return _IMPORT_GROUP if name == IMPORT else "/" + step_class(name).group.strip("/")


def _import_fields() -> dict[str, Any]:
    import dataclasses

    from .importers import ImportOptions

    return {f.name: f for f in dataclasses.fields(ImportOptions)}


def _path_params(name: str) -> set[str]:
    """The parameters of a step that name input files (resolved against the pipeline's folder)."""
    from .base import step_class

    if name == IMPORT:
        return set()
    return {key for key, allowed in step_class(name)._parameter_constraints.items() if "path" in allowed}


# --------------------------------------------------------------------------- pipeline file
class StepSpec(BaseModel):
    """One step of a pipeline: its name and its command-line options."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str
    options: dict[str, Any] = {}
    plot: str | None = None

    @field_validator("name")
    @classmethod
    def _known(cls, value: str) -> str:
        if value not in _known_steps():
            raise ValueError(f"unknown step {value!r}; steps: {', '.join(_known_steps())}")
        return value

    @field_validator("plot")
    @classmethod
    def _plot_ext(cls, value: str | None) -> str | None:
        if value is not None and value.lower() not in ("png", "svg", "pdf"):
            raise ValueError(f"plot must be png, svg or pdf, got {value!r}")
        return None if value is None else value.lower()


class Pipeline(BaseModel):
    """A validated pipeline file.

    ``base`` is the folder relative paths in step options are resolved against (the pipeline
    file's folder) and ``source`` the pipeline file itself (an input for resumption).
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str | None = None
    steps: list[StepSpec]
    timeout: float | None = None
    base: str = "."
    source: str | None = None

    @field_validator("steps")
    @classmethod
    def _order(cls, steps: list[StepSpec]) -> list[StepSpec]:
        if not steps:
            raise ValueError("a pipeline needs at least one step")
        names = [s.name for s in steps]
        if "import" in names[1:]:
            raise ValueError("import can only be the first step")
        return steps

    @field_validator("timeout")
    @classmethod
    def _positive(cls, value: float | None) -> float | None:
        if value is not None and not value > 0:
            raise ValueError("timeout must be a positive number of seconds")
        return value

    @property
    def final_group(self) -> str:
        return _step_group(self.steps[-1].name)

    def input_files(self) -> list[Path]:
        """Files other than the log the result depends on (pipeline, task specs, models ...)."""
        files = [Path(self.source)] if self.source else []
        for step in self.steps:
            for key in _path_params(step.name):
                if isinstance(step.options.get(key), str):
                    files.append(Path(_resolve(step.options[key], self.base)))
        return files


def _resolve(value: Any, base: str) -> str:
    path = Path(os.path.expanduser(str(value)))
    return str(path if path.is_absolute() else Path(base) / path)


def _format_loc(loc: Sequence[Any]) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def parse_pipeline(data: Any, *, where: str = "pipeline", base: str = ".", source: str | None = None) -> Pipeline:
    """Validate a parsed pipeline document.

    Parameters
    ----------
    data : mapping
        ``{"steps": [{"score": {...}}, "roles", ...], "name": ..., "timeout": ...}``; a step is a
        step name alone, or a one-key mapping from the name to its options (``plot: png`` among
        them asks for the step's figure beside the result).
    where : str
        The file name used in error messages.
    base : str
        Folder relative file options are resolved against.

    Raises
    ------
    SpecError
        Naming the place: ``pipeline.yaml:steps[1].score.tsk: unknown option``.
    """
    if not isinstance(data, dict):
        raise SpecError("a pipeline must be a mapping with a steps list", where, "see docs/batch_online.md")
    raw_steps = data.get("steps")
    if not isinstance(raw_steps, list):
        raise SpecError("steps: must be a list of steps", f"{where}:steps", "e.g. steps: [score, roles]")
    steps: list[dict[str, Any]] = []
    for i, item in enumerate(raw_steps):
        place = f"{where}:steps[{i}]"
        options: Any
        if isinstance(item, str):
            name, options = item, {}
        elif isinstance(item, dict) and len(item) == 1:
            name, options = next(iter(item.items()))
            options = {} if options is None else options
        else:
            raise SpecError("a step is a name or a one-key mapping {name: {options}}", place)
        if not isinstance(options, dict):
            raise SpecError("step options must be a mapping", f"{place}.{name}")
        clean: dict[str, Any] = {}
        plot = None
        for key, value in options.items():
            key_norm = str(key).replace("-", "_")
            if key_norm == "plot":
                plot = None if value in (None, False) else ("png" if value is True else str(value))
                continue
            if key_norm in _RESERVED:
                raise SpecError(f"option {key!r} is set by robconf batch itself", f"{place}.{name}.{key}")
            if isinstance(value, dict) or (isinstance(value, list) and any(isinstance(v, (dict, list)) for v in value)):
                raise SpecError("an option value must be a scalar or a list of scalars", f"{place}.{name}.{key}")
            clean[key_norm] = value
        steps.append({"name": name, "options": clean, "plot": plot})
    doc = {k: v for k, v in data.items() if k != "steps"}
    try:
        pipeline = Pipeline.model_validate({"steps": steps, "base": str(base), "source": source, **doc})
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = list(err["loc"])
        msg = err["msg"].removeprefix("Value error, ")
        if loc[:1] == ["steps"] and len(loc) >= 2 and isinstance(loc[1], int):
            place = f"{where}:steps[{loc[1]}]"
            if len(loc) > 2 and loc[2] != "name":
                place += "." + _format_loc(loc[2:])
        else:
            place = f"{where}:{_format_loc(loc)}" if loc else where
        if err["type"] == "extra_forbidden":
            msg = "unknown key"
            hint = "allowed: name, steps, timeout"
        else:
            hint = None
        raise SpecError(msg, place, hint) from None
    for i, step in enumerate(pipeline.steps):
        _check_step(step, f"{where}:steps[{i}].{step.name}", pipeline.base)
    return pipeline


def _check_step(step: StepSpec, place: str, base: str) -> None:
    """Every parameter of a pipeline step is one the step has, with a value it accepts.

    The step is built and checked exactly as it will run (files resolved against ``base``),
    so a pipeline is refused before any log is touched.
    """
    if step.name == IMPORT:
        known = set(_import_fields())
    else:
        from .base import step_class

        known = set(step_class(step.name)._param_names())
    for key in step.options:
        if key not in known:
            raise SpecError("unknown option", f"{place}.{key}", "parameters of this step: " + ", ".join(sorted(known)))
    if step.name == "roles" and step.options.get("sweep"):
        # a sweep's rows are a summary of one log, which batch's summary.csv has no place for: refused
        # rather than run and dropped
        raise SpecError("a sweep is not run inside a batch pipeline", f"{place}.sweep",
                        "sweep many logs with robconf roles LOG... --sweep, or search with robconf tune")
    paths = _path_params(step.name)
    for key in paths & set(step.options):
        value = step.options[key]
        if isinstance(value, str) and not Path(_resolve(value, base)).is_file():
            raise SpecError(f"file not found: {_resolve(value, base)}", f"{place}.{key}",
                            "relative paths are relative to the pipeline file")
    try:
        build_step(step, base).check()
    except ParameterError as exc:
        raise SpecError(f"{exc.param} must be {exc.requirement}, got {exc.got!r}", f"{place}.{exc.param}") from None
    except RobconfError as exc:
        raise SpecError(exc.what, f"{place}" + (f" ({exc.where})" if exc.where else ""), exc.hint) from None


def build_step(step: StepSpec, base: str) -> Any:
    """The library step of a pipeline step, its file parameters resolved against ``base``."""
    from .base import step_class

    cls = step_class(step.name)
    paths = _path_params(step.name)
    params = {k: (_resolve(v, base) if k in paths and isinstance(v, str) else v) for k, v in step.options.items()}
    return cls(**params)


def load_pipeline(path: str | os.PathLike) -> Pipeline:
    """Read and validate a pipeline YAML file; relative paths in it are relative to it."""
    path = Path(path)
    if not path.is_file():
        raise UsageError("pipeline file does not exist", str(path))
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except RecursionError:
        raise SpecError("pipeline is nested too deeply to be a pipeline", str(path)) from None
    except (yaml.YAMLError, ValueError) as exc:  # ValueError: bad UTF-8, or a 4300+ digit integer
        line = getattr(getattr(exc, "problem_mark", None), "line", None)
        where = f"{path}:{line + 1}" if line is not None else str(path)
        problem = getattr(exc, "problem", None) or (None if isinstance(exc, yaml.YAMLError) else str(exc).split(";")[0])
        raise SpecError("pipeline is not valid YAML", where, problem) from None
    return parse_pipeline(data, where=str(path), base=str(path.parent), source=str(path))


