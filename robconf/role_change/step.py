"""The ``roles`` step: role change on a log or a confidence in memory (docs/method.md §5, thesis ch. 5).

:class:`Roles` (the step) and :func:`roles` (the same as a function) take the confidence that
``score`` computed (a :class:`~robconf.scoring.confidence.ConfidenceResult` in memory, or a log holding
``/confidence``), resolve the parameters (:mod:`robconf.role_change.params`: the task spec's
``roles:`` section with the step's parameters on top), run the kernels
(:mod:`robconf.role_change.kernels`) and any sweep (:mod:`robconf.role_change.sweep`), and return
a :class:`~robconf.role_change.results.RolesResult`, which writes ``/roles``, prints the change
points and draws the figures.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, cast

from .._logging import use_log_level
from ..base import Result, Step
from ..exceptions import ParameterError
from ..logdata import Table
from ..scoring.confidence import ConfidenceResult
from ..scoring.spec import TaskSpec, read_spec
from .kernels import compute_roles
from .params import CONSTRAINTS, DEFAULT_T_STEP, RoleParams, RolesSection, check_overrides, role_params
from .results import ConfidenceData, RolesResult, changes_table, check_grid, grid_step, read_confidence
from .sweep import check_sweep, parse_sweep, sweep, sweep_grid

if TYPE_CHECKING:  # pragma: no cover
    from ..log import Log

__all__ = ["Roles", "roles"]


class Roles(Step):
    """Suggest when the robot should take control from its human co-worker, or give it back (docs/method.md §5).

    Every parameter but ``sweep`` defaults to the ``roles:`` section of the task spec (``task``,
    else the spec ``score`` recorded with the confidence), else to docs/method.md §5's defaults
    (:class:`~robconf.role_change.params.RolesSection`); the parameters' ranges are
    :data:`robconf.role_change.params.CONSTRAINTS`, the same as the spec's.

    Parameters
    ----------
    task : path-like or TaskSpec, optional
    t_horizon : float > 0, optional
        Window t_H, s (at least 3·t_step).
    c_thresh : float in (0, 1), optional
        C̄_thresh.
    risk : {"low", "moderate", "high", "severe"}, optional
        A preset of ``c_thresh`` (0.2, 0.4, 0.6, 0.8); not with ``c_thresh``.
    omega_max : 3 floats > 0, optional
        ω1, ω2, ω3 maxima.
    sensitivity_rate, sensitivity_accel : float > 0, optional
        λ_Ċ (1/s) and λ_C̈ (1/s²).
    hysteresis, min_dwell : float ≥ 0, optional
        h, and the seconds between switches.
    sweep : list of str, optional
        ``"PARAM=START:STOP:STEP"`` ranges (:data:`robconf.role_change.sweep.SWEEP_PARAMETERS`): the
        summary tabulates changes and robot time for every combination of their values (a grid).

    Raises
    ------
    ParameterError
        From :meth:`check` (and so :meth:`compute`): a parameter outside its constraint, ``risk``
        with ``c_thresh``, a bad sweep range, or a ``t_horizon`` that does not fit the spec's t_step.

    Examples
    --------
    >>> roles = robconf.Roles(risk="high").compute(conf)    # doctest: +SKIP
    """

    name = "roles"
    group = "roles"
    _parameter_constraints: ClassVar[dict[str, list[Any]]] = {
        "task": [None, "path", TaskSpec],
        **CONSTRAINTS,
        "sweep": [None, list, tuple],
    }

    def __init__(self, task: str | os.PathLike | TaskSpec | None = None, t_horizon: float | None = None,
                 c_thresh: float | None = None, risk: str | None = None, omega_max: Sequence[float] | None = None,
                 sensitivity_rate: float | None = None, sensitivity_accel: float | None = None,
                 hysteresis: float | None = None, min_dwell: float | None = None, sweep: Sequence[str] | None = None):
        self.task = task
        self.t_horizon = t_horizon
        self.c_thresh = c_thresh
        self.risk = risk
        self.omega_max = omega_max
        self.sensitivity_rate = sensitivity_rate
        self.sensitivity_accel = sensitivity_accel
        self.hysteresis = hysteresis
        self.min_dwell = min_dwell
        self.sweep = sweep

    def _check(self) -> None:
        check_overrides(self._overrides(), owner=self.name)
        each_omega = dict.fromkeys(("omega1_max", "omega2_max", "omega3_max"), [CONSTRAINTS["omega_max"][-1].each])
        for text in self.sweep or ():
            check_sweep(text, {**CONSTRAINTS, **each_omega}, self.name)

    def compute(self, log: ConfidenceResult | Log | str | os.PathLike, *, verbose: Any = None) -> Result:
        """Role change from a confidence in memory or a log holding ``/confidence``.

        Parameters
        ----------
        log : ConfidenceResult or Log or path-like
            A :class:`~robconf.scoring.confidence.ConfidenceResult` (used in memory, no file) or
            a log (a :class:`~robconf.Log` or a path) holding ``/confidence``.
        verbose : bool or str or int, optional

        Returns
        -------
        RolesResult

        Raises
        ------
        ParameterError
            A parameter outside its constraint.
        SpecError
            The task spec is invalid.
        DataError
            No usable ``/confidence``, or its grid does not match the spec's t_step.
        """
        if not isinstance(log, ConfidenceResult):
            return super().compute(log, verbose=verbose)
        with use_log_level(verbose):
            self.check()
            return self._roles(ConfidenceData.from_result(log), log.log)

    def _compute(self, log: Log) -> RolesResult:
        return self._roles(None, log)

    def _roles(self, conf: ConfidenceData | None, log: Log | None) -> RolesResult:
        spec = self._given_spec()
        if spec is None:
            source = "defaults (no task spec in the log)"
        else:
            source = (spec.source or "the task spec given") if isinstance(self.task, TaskSpec) else str(self.task)
            self._role_params(spec.roles, float(spec.t_step))  # a given spec and the parameters before the log
        if conf is None:
            if log is None:
                raise ValueError("Roles._roles needs a confidence or a log")
            conf = read_confidence(log.reader)
        if spec is None and conf.task_spec:
            spec, source = read_spec(conf.task_spec, source=f"{conf.where} attr task_spec"), "the spec score recorded"
        t_step = float(spec.t_step) if spec is not None else grid_step(conf.time) or DEFAULT_T_STEP
        section = spec.roles if spec is not None else None
        params = self._role_params(section, t_step)
        overrides = self._overrides()
        texts = list(self.sweep or ())
        swept = [parse_sweep(text) for text in texts]
        grid = sweep_grid(swept, overrides, params, texts) if swept else []
        plist = [self._role_params(section, t_step, ov, " ".join(texts)) for _, ov in grid]
        if spec is not None:
            check_grid(conf, t_step)
        series = compute_roles(conf.time, conf.C, params)
        label = " × ".join(name for name, _ in swept)
        rows = [{"parameter": label, "value": next(iter(values.values())) if len(values) == 1 else None,
                 "values": values, **row}
                for (values, _), row in zip(grid, sweep(conf.time, conf.C, plist))]
        return RolesResult(series, Table(changes_table(series, conf, spec)), conf, spec, source, rows, log)

    def _given_spec(self) -> TaskSpec | None:
        if self.task is None or isinstance(self.task, TaskSpec):
            return self.task
        return read_spec(Path(self.task))

    def _overrides(self) -> dict[str, Any]:
        return {key: getattr(self, key) for key in CONSTRAINTS}

    def _role_params(self, section: RolesSection | None, t_step: float, overrides: dict[str, Any] | None = None,
                     sweep_text: str | None = None) -> RoleParams:
        """:func:`~robconf.role_change.params.role_params` with these overrides; a swept window too
        short for t_step names the parameter ``sweep``."""
        values = self._overrides() if overrides is None else overrides
        try:
            return role_params(section, t_step, **values)
        except ParameterError as exc:
            if sweep_text is None or exc.param != "t_horizon":
                raise
            raise ParameterError("sweep", f"a range of t_horizon values, each {exc.requirement}", sweep_text,
                                 self.name) from None


def roles(conf: ConfidenceResult | Log | str | os.PathLike, spec: TaskSpec | str | os.PathLike | None = None, *,
          verbose: Any = None, **overrides: Any) -> RolesResult:
    """Suggest role-change points: ``Roles(task=spec, **overrides).compute(conf)``.

    Parameters
    ----------
    conf : ConfidenceResult or Log or path-like
        What :func:`robconf.score` returned (used in memory), or a log holding ``/confidence``.
    spec : TaskSpec or path-like, optional
        The parameters' spec (default: the one ``score`` used, else docs/method.md §5 defaults).
    verbose : bool or str or int, optional
    **overrides
        Any parameter of :class:`Roles` (``c_thresh=0.4``, ``risk="high"``, ``sweep=[...]``).

    Returns
    -------
    RolesResult
        The same as ``robconf roles``.

    Examples
    --------
    >>> roles = robconf.roles(robconf.score(log), risk="high")   # doctest: +SKIP
    >>> roles.changes.to_frame()                                  # doctest: +SKIP
    >>> fig, axes = roles.plot()                                  # doctest: +SKIP
    """
    return cast(RolesResult, Roles(task=spec, **overrides).compute(conf, verbose=verbose))
