"""Role change on a log: what ``roles`` reads, the options it takes, what it adds (docs/method.md §5).

The kernels of :mod:`robconf.role_change` work on arrays; this module is what lies between
them and a log: :func:`read_confidence` (the ``/confidence`` group ``score`` wrote, checked)
or :meth:`ConfidenceData.from_result` (a :class:`~robconf.scoring.confidence.ConfidenceResult` in
memory), the check that the spec's ``t_step`` matches the confidence grid, the ``changes`` table with the component
responsible for each change, what the figures need from the log (:func:`figure_context`), and
:class:`RolesResult`, what :class:`robconf.role_change.Roles` returns.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, cast

import numpy as np

from ..base import Group, Result
from ..exceptions import DataError
from ..logdata import Table
from ..plotting import save_figure
from ..plotting.roles import plot_role_change, plot_role_path
from ..scoring.observations import compute_observations, latest_index, sample_latest
from .kernels import RoleSeries, changes_from_leader, dominant_terms, robot_time
from .params import RoleParams

if TYPE_CHECKING:  # pragma: no cover
    import pandas

    from ..io import LogReader
    from ..log import Log
    from ..scoring.confidence import ConfidenceResult
    from ..scoring.spec import TaskSpec

__all__ = [
    "ConfidenceData",
    "read_confidence",
    "grid_step",
    "check_grid",
    "responsible_components",
    "changes_table",
    "figure_context",
    "path_figure_name",
    "RolesResult",
]


@dataclass
class ConfidenceData:
    """What ``roles`` reads from a log's ``/confidence`` group (written by ``robconf score``).

    Parameters
    ----------
    time : ndarray, shape (K,)
        The update grid, s.
    C : ndarray, shape (K,)
        Confidence.
    phi, loss : ndarray, shape (K, n_components), or None
        Performance and confidence loss per component (loss None: no attribution).
    components : list of str
        The components' names.
    enabled : ndarray of bool, shape (K, n_components), or None
        Where each component is enabled, as score stored it.
    task_spec : str or None
        The YAML of the spec score used.
    where : str
        ``LOG:/confidence``, for messages.
    """

    time: np.ndarray
    C: np.ndarray
    phi: np.ndarray | None
    loss: np.ndarray | None
    components: list[str]
    enabled: np.ndarray | None
    task_spec: str | None
    where: str
    health: dict[str, np.ndarray] | None = None  # the stale spans (for naming a stale signal)

    @classmethod
    def from_result(cls, result: ConfidenceResult) -> ConfidenceData:
        """The same data from a :class:`~robconf.scoring.confidence.ConfidenceResult` in memory (no file).

        Parameters
        ----------
        result : ConfidenceResult

        Returns
        -------
        ConfidenceData
        """
        return cls(result.time, result.C, result.phi, result.loss, list(result.components), result.enabled,
                   result.task_spec, f"{result.name}:/confidence", result.health)


def _numeric(values: Any, where: str) -> np.ndarray:
    """A dataset as float64, or a DataError naming it when it holds strings or objects."""
    arr = np.asarray(values)
    if arr.dtype.kind not in "biuf":
        raise DataError(f"dataset must be numeric, got {arr.dtype.kind == 'O' and 'strings' or arr.dtype}", where,
                        "re-run robconf score")
    return arr.astype(np.float64, copy=False)


def read_confidence(reader: LogReader) -> ConfidenceData:
    """Read ``/confidence`` from an open log.

    Raises
    ------
    DataError
        No ``/confidence`` group (the log was not scored), or ``time``/``C`` missing,
        mis-shaped, or of different lengths.

    Parameters
    ----------
    reader : LogReader
        The open log.

    Returns
    -------
    ConfidenceData
    """
    where = f"{reader.display_name}:/confidence"
    if not reader.has("/confidence"):
        raise DataError("log has no /confidence group", where,
                        f"run robconf score {reader.display_name} -o scored.h5 first")
    group = reader.read_group("/confidence")
    data, attrs = group.datasets, group.attrs
    for key in ("time", "C"):
        if key not in data:
            raise DataError(f"/confidence has no {key} dataset", f"{where}/{key}", "re-run robconf score")
    time = _numeric(data["time"], f"{where}/time")
    C = _numeric(data["C"], f"{where}/C")
    if time.ndim != 1 or C.ndim != 1 or len(time) != len(C):
        raise DataError(f"/confidence time {time.shape} and C {C.shape} must be 1-D of equal length", where)
    if len(time) and (not np.isfinite(time).all() or (np.diff(time) <= 0).any()):
        raise DataError("/confidence/time is not finite and strictly increasing", f"{where}/time")
    valid = C[~np.isnan(C)]
    if len(valid) and ((valid < 0) | (valid > 1)).any():
        i = int(np.flatnonzero(~np.isnan(C) & ((C < 0) | (C > 1)))[0])
        raise DataError(f"confidence must be in [0, 1], got {C[i]}", f"{where}/C[{i}]", "re-run robconf score")
    comps = attrs.get("components")
    phi = data.get("phi")
    components: list[str] = []
    if phi is not None:
        phi = _numeric(phi, f"{where}/phi")
        if phi.ndim == 1:
            phi = phi[:, None]
        if phi.shape[0] != len(time):
            raise DataError(f"/confidence/phi has {phi.shape[0]} rows, time has {len(time)}", f"{where}/phi")
        components = [str(c) for c in np.atleast_1d(comps)] if comps is not None else []
        if len(components) != phi.shape[1]:
            components = [f"component {i + 1}" for i in range(phi.shape[1])]
    loss = data.get("loss")
    if loss is not None:
        loss = _numeric(loss, f"{where}/loss")
        if loss.ndim == 1:
            loss = loss[:, None]
        if phi is None or loss.shape != phi.shape:
            loss = None  # not usable for attribution; the rest still works
    enabled = data.get("enabled")
    if enabled is not None:
        enabled = np.asarray(enabled).astype(bool)
        if enabled.ndim == 1:
            enabled = enabled[:, None]
        if phi is None or enabled.shape != phi.shape:
            enabled = None
    spec_text = attrs.get("task_spec")
    health = reader.read_table("/confidence/health") if reader.has("/confidence/health") else None
    return ConfidenceData(time, C, phi, loss, components, enabled,
                          str(spec_text) if spec_text else None, where, health)


def grid_step(time: np.ndarray) -> float | None:
    """The step of an update grid (median difference), or None with fewer than 2 points.

    Parameters
    ----------
    time : ndarray
        The grid, s.

    Returns
    -------
    float or None
    """
    if len(time) < 2:
        return None
    return float(np.median(np.diff(time)))


def check_grid(conf: ConfidenceData, t_step: float) -> None:
    """Refuse a confidence grid whose step is not the spec's t_step (a mismatched --task).

    Raises
    ------
    DataError

    Parameters
    ----------
    conf : ConfidenceData
    t_step : float
        The spec's update period, s.
    """
    step = grid_step(conf.time)
    if step is not None and abs(step - t_step) > 1e-6 * t_step:
        raise DataError(
            f"confidence update step {step:g} s differs from the spec's t_step {t_step:g} s",
            f"{conf.where}/time",
            "the task spec does not match the one the log was scored with; re-score or fix --task",
        )


def responsible_components(conf: ConfidenceData, index: np.ndarray) -> np.ndarray:
    """For each step index, the component with the largest loss (docs/method.md §4.4), or ``""``.

    ``""`` where no component costs any confidence (all losses ≤ 0 or NaN) or no loss is stored.

    Parameters
    ----------
    conf : ConfidenceData
    index : array_like of int
        Step indices (the change points).

    Returns
    -------
    ndarray of str
    """
    index = np.asarray(index, dtype=np.int64)
    if conf.loss is None or not conf.components or len(index) == 0:
        return np.array([""] * len(index), dtype=object)
    rows = conf.loss[index]
    filled = np.where(np.isnan(rows), -np.inf, rows)
    best = np.argmax(filled, axis=1)
    top = filled[np.arange(len(index)), best]
    names = np.array(conf.components, dtype=object)[best]
    return np.where(top > 0, names, "").astype(object)


def changes_table(result: RoleSeries, conf: ConfidenceData, spec: TaskSpec | None = None) -> dict[str, np.ndarray]:
    """The ``/roles/changes`` table: the method's ``time``, ``to``, ``omega`` plus ``dominant``
    (the ω term that pushed hardest) and ``component`` (the largest confidence loss; with a
    health penalty on, ``manipulability (robot/manipulability stale)``, docs/method.md §4.1).

    Parameters
    ----------
    result : RoleSeries
    conf : ConfidenceData
        The confidence the series came from (its loss per component).
    spec : TaskSpec, optional
        The spec, for naming a stale signal its health watch penalises.

    Returns
    -------
    dict of str to ndarray
        One row per change.
    """
    idx = result.change_index
    return {
        "time": result.change_time.astype(np.float64),
        "to": result.change_to,
        "omega": result.change_omega.astype(np.float64),
        "dominant": dominant_terms(result),
        "component": _with_stale(responsible_components(conf, idx), result.change_time, conf, spec),
    }


def _with_stale(names: np.ndarray, times: np.ndarray, conf: ConfidenceData, spec: TaskSpec | None) -> np.ndarray:
    """Each responsible component, with the stale signals its health watch penalises then."""
    if spec is None or conf.health is None:
        return names
    out = []
    for name, t in zip(names, times, strict=True):
        stale = spec.stale_watch(str(name), float(t), conf.health) if name else []
        out.append(f"{name} ({', '.join(f'{a} stale' for a in stale)})" if stale else name)
    return np.array(out, dtype=object)


# --------------------------------------------------------------------------- figures
def figure_context(reader: LogReader | None, spec: TaskSpec | None, conf: ConfidenceData) -> dict[str, Any]:
    """What the figures need from the log besides ``/roles``: enabling spans and the 2-D path.

    ``enabled_by`` maps each component that has an ``enabled_when`` to its own enabled
    steps (K,) (from ``/confidence/enabled`` when score stored it, else evaluated from the
    spec's observations; a component always enabled has none); ``enabled`` (K,) is their
    union, None when no component has a condition; ``path`` is the first
    ``distance_to_path`` observation on a 2-D signal with an inline path: its raw trace,
    the polyline, and the point at every grid step.
    Without a reader (no log at hand) only what ``conf`` holds is used.

    Parameters
    ----------
    reader : LogReader or None
        The open log, for the signals (None: only ``conf`` is used).
    spec : TaskSpec or None
        The spec the parameters came from (None: no spans, no path).
    conf : ConfidenceData

    Returns
    -------
    dict
        ``enabled``, ``enabled_by``, ``enabled_label`` and ``path`` (with ``time``, ``points``,
        ``polyline``, ``grid_points`` and ``trace_step``, the grid step of each trace sample, −1
        before the first), what :mod:`robconf.plotting.roles` draws.
    """
    ctx: dict[str, Any] = {"enabled": None, "enabled_by": {}, "enabled_label": "enabling signal on", "path": None}
    if spec is None:
        return ctx
    K = len(conf.time)
    # only components with an enabled_when have enabled spans: one always enabled shades nothing
    conds = [(name, comp.enabled) for name, comp in spec.components.items() if comp.enabled is not None]
    by: dict[str, np.ndarray] = {}
    if conf.enabled is not None:
        by = {name: conf.enabled[:, conf.components.index(name)] for name, _ in conds if name in conf.components}
    elif conds and reader is not None:
        try:
            obs = compute_observations(spec, reader)
        except DataError:
            obs = None  # the log lacks a signal the spec reads: the figure goes without shading
        if obs is not None:
            for name, cond in conds:
                mask = np.asarray(cond.evaluate(obs.values, n=len(obs.time)), dtype=bool)
                # the observation grid is the confidence grid; resample in case a step lost an end
                if len(obs.time) != K or not np.allclose(obs.time, conf.time):
                    mask = sample_latest(obs.time, mask.astype(float), conf.time) > 0.5
                by[name] = mask
    if by:
        ctx["enabled_by"] = by
        ctx["enabled"] = np.logical_or.reduce(list(by.values()))
    if conds:
        texts = sorted({c.text for _, c in conds})
        ctx["enabled_label"] = "enabled (" + " or ".join(texts) + ")"
    for name, ospec in spec.observations.items():
        if reader is None:
            break
        if ospec.op != "distance_to_path" or isinstance(ospec.path, str) or ospec.path is None:
            continue
        try:
            t, v = reader.read_signal(ospec.signal)
        except DataError:
            continue  # not in this log: no path figure from it
        v = np.asarray(v, dtype=np.float64)
        if v.ndim != 2 or v.shape[1] != 2:
            continue
        polyline = np.asarray(ospec.path, dtype=np.float64)
        on_grid = np.stack([sample_latest(t, v[:, 0], conf.time), sample_latest(t, v[:, 1], conf.time)], axis=1)
        ctx["path"] = {"observation": name, "signal": ospec.signal, "time": t, "points": v,
                       "polyline": polyline, "grid_points": on_grid, "trace_step": latest_index(conf.time, t)}
        break
    return ctx


def path_figure_name(path: str | os.PathLike) -> Path:
    """Where the path figure (Fig 5.12) goes beside the figure ``FIG.EXT``: ``FIG-path.EXT``.

    Parameters
    ----------
    path : path-like
        The role-change figure.

    Returns
    -------
    Path
    """
    p = Path(path)
    return p.with_name(f"{p.stem}-path{p.suffix}")


# --------------------------------------------------------------------------- the result
@dataclass(eq=False)
class RolesResult(Result):
    """What ``roles`` computes: the windows, ω terms, Ω, the leader and the change points.

    Attributes
    ----------
    series : RoleSeries
        The arrays of ``/roles`` and the change indices.
    changes : Table
        ``/roles/changes``: ``time``, ``to``, ``omega``, ``dominant`` (the ω term that pushed
        hardest) and ``component`` (the largest confidence loss at the change).
    confidence : ConfidenceData
        The confidence the series came from (drawn with it).
    spec : TaskSpec or None
        The spec the parameters came from (None: docs/method.md §5 defaults).
    spec_source : str
        Where they came from, in words.
    sweep : list of dict
        One row per swept value: changes and time under robot control.
    log : Log or None
        The log (read for the figures' enabling spans and 2-D path).

    Parameters
    ----------
    series : RoleSeries
    changes : Table
    confidence : ConfidenceData
    spec : TaskSpec or None
    spec_source : str
    sweep : list of dict, optional
    log : Log or None, optional
        As the attributes above; ``parameters`` and ``task_spec`` are derived from them.
    """

    group: ClassVar[str] = "roles"
    series: RoleSeries
    changes: Table
    confidence: ConfidenceData
    spec: TaskSpec | None
    spec_source: str
    sweep: list[dict[str, Any]] = field(default_factory=list)
    log: Log | None = field(default=None, repr=False)
    parameters: dict[str, Any] = field(init=False)
    task_spec: str | None = field(init=False)
    _context: dict[str, Any] | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        self.parameters = {**self.params.as_dict(), "spec": self.spec_source}
        self.task_spec = self.spec.text if self.spec is not None else None

    @classmethod
    def from_log(cls, log: Log | str | os.PathLike) -> RolesResult:
        """Rebuild the result from the ``/roles`` and ``/confidence`` groups of a log.

        Parameters
        ----------
        log : Log or path-like
            A log written by ``robconf roles`` (or ``Roles``). A :class:`~robconf.Log` stays
            open and is kept as :attr:`log` (the figures read their enabling spans and path
            from it); a path is read and closed, after the figure context is read.

        Returns
        -------
        RolesResult
            The stored series and change table, the parameters recorded as provenance, the
            spec recorded on ``/roles`` (None when the defaults were used); ``sweep`` is empty
            (a sweep is printed, not stored).

        Raises
        ------
        DataError
            The log has no ``/roles`` or no ``/confidence`` group.
        """
        from ..log import Log, read_log  # lazy: log imports base, which loads the steps registry
        from ..scoring.spec import read_spec  # lazy: the spec language is only needed to read one back

        if not isinstance(log, Log):
            with read_log(log) as opened:  # opened here, so closed here: read the figure context first
                result = cls.from_log(opened)
                result._figure_context()
                result.log = None
                return result
        if not log.has("/roles"):
            raise DataError("log has no /roles group", f"{log.name}:/roles",
                            f"run robconf roles {log.name} -o roles.h5 first")
        group = log.group("/roles")
        d, attrs = group.datasets, group.attrs
        given = json.loads(str(attrs.get("parameters") or "{}"))
        fields = RoleParams.__dataclass_fields__
        chosen: dict[str, Any] = {k: (tuple(v) if k == "omega_max" else v) for k, v in given.items() if k in fields}
        params = RoleParams(**chosen)
        time = np.asarray(d["time"], dtype=np.float64)
        leader = np.asarray(d["leader"])
        arrays = {k: np.asarray(d[k], dtype=np.float64)
                  for k in ("C_mean", "C_rate", "C_accel", "omega1", "omega2", "omega3", "omega")}
        series = RoleSeries(time=time, **arrays, leader=leader, change_index=changes_from_leader(time, leader),
                            params=params)
        text = attrs.get("task_spec")
        spec = read_spec(str(text), source=given.get("spec") or None) if text else None
        changes = Table(log.table("/roles/changes")) if log.has("/roles/changes") else Table({})
        return cls(series=series, changes=changes, confidence=read_confidence(log.reader), spec=spec,
                   spec_source=str(given.get("spec") or ""), log=log)

    @property
    def params(self) -> RoleParams:
        """The parameters in force."""
        return self.series.params

    def __repr__(self) -> str:
        to = list(self.changes.columns["to"]) if len(self.changes) else []
        return (f"<RolesResult {self.confidence.where.rsplit(':/', 1)[0]!r}: {len(self.series.time)} steps, "
                f"{len(to)} changes ({to.count('robot')} to the robot), parameters from {self.spec_source}>")

    def groups(self) -> dict[str, Group]:
        """``/roles``: the docs/method.md §1 series and the ``changes`` table.

        Returns
        -------
        dict of str to Group
        """
        p = self.params
        return {"roles": Group(
            {**self.series.datasets(), "changes": self.changes},
            attrs={"n_c": p.n_c, "beta": p.beta, "alpha": p.alpha, "c_thresh": p.c_thresh,
                   "hysteresis": p.hysteresis, "min_dwell": p.min_dwell},
            units={"time": "s", "C_rate": "1/s", "C_accel": "1/s^2"},
        )}

    def summary(self) -> dict[str, Any]:
        """What ``robconf roles`` prints: parameters, change points, time under robot control, sweep rows.

        Returns
        -------
        dict
        """
        s, ch = self.series, self.changes.columns
        out: dict[str, Any] = {
            "spec": self.spec_source,
            "parameters": self.params.as_dict(),
            "steps": int(len(s.time)),
            "changes": [{"time": float(t), "to": str(to), "omega": float(om), "dominant": str(d),
                         "component": str(c) or None}
                        for t, to, om, d, c in zip(ch["time"], ch["to"], ch["omega"], ch["dominant"], ch["component"])],
            "robot_time_s": robot_time(s.time, s.leader, self.params.t_step),
        }
        if self.sweep:
            out["sweep"] = self.sweep
        return out

    def to_frame(self) -> pandas.DataFrame:
        """The ``/roles`` series indexed by time (``changes.to_frame()`` for the change points).

        Returns
        -------
        pandas.DataFrame
        """
        import pandas as pd  # lazy: pandas is heavy and only this method needs it

        data = self.series.datasets()
        time = data.pop("time")
        return pd.DataFrame(data, index=pd.Index(time, name="time"))

    @property
    def title(self) -> str:
        """The figures' title: the log's name and where the parameters came from."""
        name = Path(self.log.name).name if self.log is not None else "<memory>"
        return f"{name}: role change ({'task ' + self.spec.task if self.spec is not None else 'default parameters'})"

    def _figure_context(self) -> dict[str, Any]:
        if self._context is None:  # read from the log once, when a figure is first drawn
            self._context = figure_context(self.log.reader if self.log is not None else None, self.spec,
                                           self.confidence)
        return self._context

    def _detach(self) -> None:
        """The log closes (:meth:`robconf.base.Step.compute` opened it): read the figure context now."""
        self._figure_context()

    def plot(self, **kwargs: Any) -> tuple[Any, Any]:
        """The role-change figure (thesis Fig 5.8/5.11/5.13): ``(fig, axes)``, axes[0] drawing Ω.

        Parameters
        ----------
        **kwargs
            Passed to :func:`robconf.plotting.roles.plot_role_change` (``title``, default :attr:`title`).

        Returns
        -------
        fig : matplotlib Figure
        axes : list of Axes
        """
        kwargs.setdefault("title", self.title)
        return cast(tuple[Any, Any], plot_role_change(self.series, self.confidence, self._figure_context(), **kwargs))

    def figure_paths(self, path: str | os.PathLike) -> list[str]:
        """The files :meth:`save_figures` writes: ``path`` and, for a 2-D path, ``FIG-path.EXT``.

        Parameters
        ----------
        path : path-like
            The role-change figure.

        Returns
        -------
        list of str
        """
        has_path = self._figure_context().get("path") is not None
        return [str(path)] + ([str(path_figure_name(path))] if has_path else [])

    def save_figures(self, path: str | os.PathLike) -> list[str]:
        """Save the role-change figure and, when the task has a 2-D path, the path figure (Fig 5.12).

        Parameters
        ----------
        path : path-like
            The role-change figure (its suffix chooses the format).

        Returns
        -------
        list of str
            The files written.
        """
        fig, _ = self.plot()
        save_figure(fig, path)
        drawn = plot_role_path(self.series, self.confidence, self._figure_context(), title=self.title)
        if drawn is not None:
            save_figure(drawn[0], path_figure_name(path))
        return self.figure_paths(path)
