"""The one shape of every pipeline step (docs/method.md §10): :class:`Step`, :class:`Result`, :func:`run_step`.

A step is an object whose constructor only stores its parameters (as in scikit-learn);
``_parameter_constraints`` declares what each accepts and :meth:`Step.check` validates them in
one place, with errors naming the parameter. :meth:`Step.compute` takes a :class:`~robconf.Log`
(from disk or memory) and returns a :class:`Result`, which knows the groups it writes, its
provenance, its summary, its DataFrame and its figure. :func:`run_step` is what a command,
``batch`` and the demo call: check, open, compute, write atomically (figures inside the write).

Adding a step is one subclass pair and one line in :data:`STEPS`.
"""

from __future__ import annotations

import inspect
import os
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

from ._logging import use_log_level
from ._params import validate_params

if TYPE_CHECKING:  # pragma: no cover
    import pandas

    from .io import Provenance, ResultWriter
    from .log import Log

__all__ = ["Group", "Result", "Step", "run_step", "STEPS", "step_class"]


@dataclass
class Group:
    """One group a result writes: datasets (arrays or :class:`~robconf.logdata.Table`), attributes, units."""

    datasets: dict[str, Any]
    attrs: dict[str, Any] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)


class Result(ABC):
    """What a step computed: groups to write, provenance, summary, frame and figure.

    Subclasses set :attr:`group` (the path written, replaced on a re-run), fill
    :attr:`parameters` (recorded as provenance) and :attr:`task_spec` where a spec was used,
    and implement :meth:`groups` and :meth:`summary`.
    """

    #: the result group's path, e.g. ``"confidence"``; a re-run replaces it
    group: ClassVar[str] = ""
    parameters: dict[str, Any]
    task_spec: str | None = None

    @property
    def replaces(self) -> list[str]:
        """Groups dropped from the input's copy because this result writes them anew."""
        return [self.group]

    @abstractmethod
    def groups(self) -> dict[str, Group]:
        """Path to :class:`Group` of everything this result writes."""

    def write(self, writer: ResultWriter) -> None:
        """Write the result's groups into an open output (:func:`robconf.io.write_result`)."""
        for path, g in self.groups().items():
            writer.write_group(path, g.datasets, attrs=g.attrs, units=g.units)

    def provenance(self) -> Provenance:
        """The provenance recorded on every group written (command, parameters, task spec)."""
        from .io import Provenance

        return Provenance(parameters=dict(getattr(self, "parameters", {}) or {}), task_spec=self.task_spec)

    @abstractmethod
    def summary(self) -> dict[str, Any]:
        """The numbers the command prints (JSON-safe)."""

    def to_frame(self) -> pandas.DataFrame:
        """The main per-step (or per-event) data as a pandas DataFrame."""
        import pandas as pd

        main = self.groups()[self.group]
        cols = {k: v for k, v in main.datasets.items() if getattr(v, "ndim", 0) == 1}
        return pd.DataFrame(cols)

    def plot(self, **kwargs: Any) -> tuple[Any, Any]:
        """The step's figure: ``(fig, axes)``, not shown."""
        from .exceptions import UsageError

        raise UsageError(f"the {self.group} step draws no figure", self.group)

    def save_figures(self, path: str | os.PathLike) -> list[str]:
        """Draw the figure(s) and save them; returns the files written."""
        from .plotting import save_figure

        fig, _ = self.plot()
        save_figure(fig, path)
        return [str(path)]


class Step(ABC):
    """A pipeline step: parameters stored by the constructor, checked by :meth:`check`.

    Subclasses declare :attr:`name` (the command's name), :attr:`group`, :attr:`_parameter_constraints`, an
    explicit ``__init__`` that stores each keyword parameter as an attribute of the same name,
    and :meth:`_compute`.
    """

    name: ClassVar[str] = ""
    #: the group its result writes (``"confidence"``), as :attr:`Result.group`
    group: ClassVar[str] = ""
    _parameter_constraints: ClassVar[dict[str, list[Any]]] = {}

    @classmethod
    def _param_names(cls) -> list[str]:
        sig = inspect.signature(cls.__init__)
        return [p.name for p in sig.parameters.values()
                if p.name != "self" and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)]

    def get_params(self) -> dict[str, Any]:
        """The parameters as given to the constructor."""
        return {name: getattr(self, name) for name in self._param_names()}

    def set_params(self, **params: Any) -> Step:
        """Change parameters (checked at the next :meth:`check` / :meth:`compute`)."""
        names = self._param_names()
        for key, value in params.items():
            if key not in names:
                from .exceptions import UsageError

                raise UsageError(f"{self.name} has no parameter {key!r}", self.name, "parameters: " + ", ".join(names))
            setattr(self, key, value)
        return self

    def check(self) -> None:
        """Validate every parameter against its constraints, then :meth:`_check` (cross-parameter rules).

        Raises
        ------
        ParameterError
            Naming the parameter, what it must be and what it was.
        """
        validate_params(self._parameter_constraints, self.get_params(), self.name)
        self._check()

    def _check(self) -> None:  # noqa: B027 - a hook with nothing to do by default, not an abstract method
        """Rules that involve several parameters or files (override; default none)."""

    def compute(self, log: Log | str | os.PathLike, *, verbose: Any = None) -> Result:
        """Run the step on a log (a :class:`~robconf.Log` or a path) and return its result."""
        from .log import as_log

        with use_log_level(verbose):
            self.check()
            return self._compute(as_log(log))

    @abstractmethod
    def _compute(self, log: Log) -> Result:
        """The step itself, on a checked parameter set."""

    def run(self, log: Log | str | os.PathLike, output: str | os.PathLike | None, *, in_place: bool = False,
            plot: str | os.PathLike | None = None, verbose: Any = None) -> Result:
        """:func:`run_step` of this step (the import step, which reads a lab file, overrides it)."""
        return run_step(self, log, output, in_place=in_place, plot=plot, verbose=verbose)

    def __repr__(self) -> str:
        params = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items() if v is not None)
        return f"{type(self).__name__}({params})"


def run_step(
    step: Step,
    log: Log | str | os.PathLike,
    output: str | os.PathLike | None,
    *,
    in_place: bool = False,
    plot: str | os.PathLike | None = None,
    verbose: Any = None,
) -> Result:
    """Check, open, compute, and write the result atomically with provenance (figures inside the write).

    Parameters
    ----------
    step : Step
    log : Log or path-like or ``"-"``
        The input; a path is opened here and closed after the write.
    output : path-like or ``"-"`` or None
        The output log (everything of the input plus the step's group); None computes (and
        draws ``plot``) without writing a log.
    in_place : bool
        Allow ``output`` to be the input file.
    plot : path-like, optional
        A figure file (PNG, SVG or PDF by extension).

    Returns
    -------
    Result
    """
    from .io import check_output_path
    from .log import Log, read_log
    from .plotting import check_figure_path

    with use_log_level(verbose):
        step.check()  # everything the parameters alone can tell, before any file is opened
        source = log.path if isinstance(log, Log) else log
        inputs = [source] if source is not None else []
        if plot is not None:  # a figure is an output like the log: never an input, never the log
            check_figure_path(plot)
            check_output_path(plot, inputs, what="figure")
        if output is not None:
            check_output_path(output, inputs, in_place)
            if plot is not None and str(output) != "-" and Path(plot).resolve() == Path(output).resolve():
                from .exceptions import UsageError

                raise UsageError("the figure and the output log are the same file", str(plot),
                                 "give the figure another name")
        opened = not isinstance(log, Log)
        lg = log if isinstance(log, Log) else read_log(log)
        try:
            result = step._compute(lg)  # parameters were checked above, before anything was opened
            if output is not None:
                lg.with_results(result).save(output, in_place=in_place,
                                             figures={plot: result} if plot is not None else None)
            elif plot is not None:
                result.save_figures(plot)
            return result
        finally:
            if opened:
                lg.close()


#: step name -> "module:Class" (imported on first use so ``robconf --help`` stays fast)
STEPS: Mapping[str, str] = {
    "calibrate-apply": "robconf.calibration:ApplyCalibration",
    "predict-orientation": "robconf.orientation:PredictOrientation",
    "detect-reactions": "robconf.reactions:DetectReactions",
    "score": "robconf.scoring.confidence:Score",
    "roles": "robconf.role_change:Roles",
    "import": "robconf.importers.step:Import",
}


def step_class(name: str) -> type[Step]:
    """The :class:`Step` subclass of a step name (``"score"``)."""
    import importlib

    from .exceptions import UsageError

    if name not in STEPS:
        raise UsageError(f"unknown step {name!r}", "steps", "steps: " + ", ".join(STEPS))
    module, cls = STEPS[name].split(":")
    step: type[Step] = getattr(importlib.import_module(module), cls)
    return step
