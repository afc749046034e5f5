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

    def _detach(self) -> None:  # noqa: B027 - a hook with nothing to do by default, not an abstract method
        """Take into memory what the result would read later from its log: the log is about to close.

        Called by :meth:`Step.compute` on a log it opened itself; results that stream from the
        log or read it when drawing override this.
        """

    @classmethod
    def from_log(cls, log: Log | str | os.PathLike) -> Result:
        """Rebuild the result from the groups a log holds (the log written by its step).

        Parameters
        ----------
        log : Log or path-like

        Returns
        -------
        Result
            Of the subclass; its :meth:`summary` and :meth:`plot` work as on the computed one.

        Raises
        ------
        DataError
            The log holds no such group.
        """
        from .exceptions import UsageError

        raise UsageError(f"{cls.__name__} cannot be rebuilt from a log", cls.group)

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
    #: what :meth:`compute` takes: ``"log"`` (one log; the result is added to a copy of it) or
    #: ``"recordings"`` (a mapping of role to file(s), :meth:`input_paths`; the result is a file
    #: of its own, written by its ``save``: a calibration, an orientation model)
    takes: ClassVar[str] = "log"
    _parameter_constraints: ClassVar[dict[str, list[Any]]] = {}

    def __init_subclass__(cls, **kwargs: Any) -> None:
        """A concrete step must constrain every constructor parameter (checked when the class is defined)."""
        super().__init_subclass__(**kwargs)
        if inspect.isabstract(cls):
            return
        sig = inspect.signature(cls.__init__)
        if any(p.kind is p.VAR_KEYWORD for p in sig.parameters.values()):
            raise TypeError(f"{cls.__name__}.__init__ takes **kwargs: a step names every parameter")
        missing = [n for n in cls._param_names() if n not in cls._parameter_constraints]
        if missing:
            raise TypeError(f"{cls.__name__}: parameter(s) {', '.join(missing)} have no constraints; "
                            "declare them in _parameter_constraints")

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

    def input_paths(self, recordings: Any) -> list[str | os.PathLike]:
        """The files a ``takes = "recordings"`` step reads (checked), for the output check."""
        raise NotImplementedError(f"{self.name} takes one log")

    def _check(self) -> None:  # noqa: B027 - a hook with nothing to do by default, not an abstract method
        """Rules that involve several parameters or files (override; default none)."""

    def compute(self, log: Log | str | os.PathLike, *, verbose: Any = None) -> Result:
        """Run the step on a log and return its result.

        Parameters
        ----------
        log : Log or path-like
            A :class:`~robconf.Log` (left open: the caller owns it) or a path, which is opened
            here and closed before returning (the result first takes into memory what it reads
            lazily, :meth:`Result._detach`).
        verbose : bool or str, optional
            Log level while computing.

        Returns
        -------
        Result

        Raises
        ------
        ParameterError
            A parameter violates its constraints (named).
        """
        from .log import Log, as_log

        with use_log_level(verbose):
            self.check()
            if isinstance(log, Log):
                return self._compute(log)
            with as_log(log) as opened:  # opened here, so closed here, also when the step fails
                result = self._compute(opened)
                result._detach()
                return result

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
    log: Log | str | os.PathLike | Mapping[str, Any],
    output: str | os.PathLike | None,
    *,
    in_place: bool = False,
    plot: str | os.PathLike | None = None,
    verbose: Any = None,
) -> Result:
    """Check, open, :meth:`Step.compute`, and write the result atomically with provenance (figures inside the write).

    The parameters are checked before any file is opened; the log is opened here (not by
    ``compute``) so that a result which streams from it is written before it closes.

    Parameters
    ----------
    step : Step
    log : Log or path-like or ``"-"``, or mapping
        The input; a path is opened here and closed after the write. For a step that takes
        several recordings (``step.takes == "recordings"``), the mapping of them by role.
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
        if step.takes == "recordings":
            return _run_recordings(step, log, output, plot)
        if isinstance(log, Mapping):
            from .exceptions import UsageError

            raise UsageError(f"{step.name} takes one log, not a mapping of recordings", step.name)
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
            result = step.compute(lg)  # the step's own compute (its override too), on the log opened here
            if output is not None:
                lg.with_results(result).save(output, in_place=in_place,
                                             figures={plot: result} if plot is not None else None)
            elif plot is not None:
                result.save_figures(plot)
            return result
        finally:
            if opened:
                lg.close()


def _run_recordings(step: Step, recordings: Any, output: str | os.PathLike | None,
                    plot: str | os.PathLike | None) -> Result:
    """:func:`run_step` for a step that reads several recordings and writes a file of its own."""
    from .io import check_output_path
    from .plotting import check_figure_path

    inputs = step.input_paths(recordings)
    if output is not None:
        check_output_path(output, inputs)
    if plot is not None:
        check_figure_path(plot)
        check_output_path(plot, inputs, what="figure")
    result = step.compute(recordings)
    if output is not None:
        result.save(output)  # type: ignore[attr-defined]  # every "recordings" result writes its own file
    if plot is not None:
        result.save_figures(plot)
    return result


#: step name -> "module:Class" (imported on first use so ``robconf --help`` stays fast)
STEPS: Mapping[str, str] = {
    "calibrate-fit": "robconf.calibration:FitCalibration",
    "calibrate-apply": "robconf.calibration:ApplyCalibration",
    "train-orientation": "robconf.orientation:TrainOrientation",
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
