"""The parameters of role change, declared once (docs/method.md §5).

One model serves the spec's ``roles:`` section and the :class:`~robconf.role_change.Roles` step:

- :data:`CONSTRAINTS` holds the range of every parameter. The fields of :class:`RolesSection`
  (what a task spec's ``roles:`` section is validated into, with pydantic) are generated from
  it, and :func:`check_overrides` checks parameters given to the step, to :func:`role_params`
  or to :meth:`RolesSection.with_overrides` against the same constraints. A bad spec value
  raises :class:`~robconf.exceptions.SpecError` at ``roles.<field>``; a bad parameter raises
  :class:`~robconf.exceptions.ParameterError` naming it.
- The defaults are the field defaults of :class:`RolesSection`; :class:`RoleParams` (the
  resolved numbers the kernels read) takes its defaults from there.
- ``t_horizon`` against ``t_step`` (the window needs three values) is :func:`horizon_problem`,
  used by both.

This module imports nothing from :mod:`robconf.scoring` (whose spec imports it) nor from the
rest of :mod:`robconf.role_change`.

A parameter is added (or ``min_dwell`` given a per-direction form) in this module only: its
constraint in :data:`CONSTRAINTS`, its field in :class:`RolesSection`, its resolved value in
:meth:`RoleParams.from_section`.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from .._params import Interval, Length, Options, validate_params
from ..exceptions import ParameterError, SpecError

__all__ = [
    "LN3",
    "RISK_PRESETS",
    "MAX_WINDOW_STEPS",
    "DEFAULT_T_STEP",
    "CONSTRAINTS",
    "SensitivitySection",
    "DwellSection",
    "RolesSection",
    "RoleParams",
    "horizon_steps",
    "horizon_problem",
    "horizon_requirement",
    "check_overrides",
    "role_params",
]

LN3 = math.log(3.0)

#: c_thresh of each risk preset (thesis Table 5.1 guidelines, docs/method.md §5)
RISK_PRESETS = {"low": 0.2, "moderate": 0.4, "high": 0.6, "severe": 0.8}

#: Most confidence steps a role-change window may span (as many as an update grid holds)
MAX_WINDOW_STEPS = 10**7

#: The update period assumed when neither a task spec nor a confidence grid gives one, s
DEFAULT_T_STEP = 0.1

_POSITIVE = Interval(numbers.Real, 0, None, closed="neither")
_NON_NEGATIVE = Interval(numbers.Real, 0, None, closed="left")
_FRACTION = Interval(numbers.Real, 0, 1, closed="neither")

#: The range of every role-change parameter, by its parameter name (``sensitivity_rate`` is the
#: spec's ``sensitivity.rate``). ``None`` first: a parameter not given keeps the spec's value.
CONSTRAINTS: dict[str, list[Any]] = {
    "t_horizon": [None, _POSITIVE],
    "c_thresh": [None, _FRACTION],
    "risk": [None, Options(*RISK_PRESETS)],
    "omega_max": [None, Length(3, _POSITIVE)],
    "sensitivity_rate": [None, _POSITIVE],
    "sensitivity_accel": [None, _POSITIVE],
    "hysteresis": [None, _NON_NEGATIVE],
    "min_dwell": [None, _NON_NEGATIVE],
}


def _bounds(name: str) -> Any:
    """The pydantic bounds (gt/ge/lt/le) of parameter ``name`` (of each ``omega_max``) from :data:`CONSTRAINTS`."""
    interval = CONSTRAINTS[name][-1]
    if isinstance(interval, Length):
        interval = interval.each
    bounds: dict[str, float] = {}
    if interval.left is not None:
        bounds["ge" if interval.closed in ("both", "left") else "gt"] = interval.left
    if interval.right is not None:
        bounds["le" if interval.closed in ("both", "right") else "lt"] = interval.right
    return Field(**bounds)  # type: ignore[call-overload]


_OMEGA_COUNT = CONSTRAINTS["omega_max"][-1].n

if TYPE_CHECKING:
    _Risk = str
else:  # the preset names are RISK_PRESETS' keys (pydantic lists them when another is given)
    _Risk = Literal[tuple(RISK_PRESETS)]


class _Section(BaseModel):
    # as every section of a task spec: no unknown keys, strict numbers, finite values
    model_config = ConfigDict(extra="forbid", strict=True, frozen=False, allow_inf_nan=False)


class SensitivitySection(_Section):
    """λ_Ċ (``rate``, 1/s) and λ_C̈ (``accel``, 1/s²) of docs/method.md §5.

    Parameters
    ----------
    rate : float > 0
        λ_Ċ: the mean rate at which ω2 reaches half its maximum.
    accel : float > 0
        λ_C̈: the mean acceleration at which ω1 reaches half its maximum.
    """

    rate: Annotated[float, _bounds("sensitivity_rate")] = 0.15
    accel: Annotated[float, _bounds("sensitivity_accel")] = 3.0


class DwellSection(_Section):
    """``min_dwell`` per direction (docs/method.md §5): what a take-over and a hand-back wait, s.

    Parameters
    ----------
    takeover : float ≥ 0
        Seconds after the last switch before the robot may take control.
    handback : float ≥ 0
        Seconds after the last switch before the robot may give control back.
    """

    takeover: Annotated[float, _bounds("min_dwell")] = 0.0
    handback: Annotated[float, _bounds("min_dwell")] = 0.0


class RolesSection(_Section):
    """The ``roles:`` section of a task spec, and the parameters of the ``roles`` step (docs/method.md §5).

    ``risk`` is a preset for ``c_thresh`` (low 0.2, moderate 0.4, high 0.6, severe 0.8);
    giving both is an error. After validation ``c_thresh`` holds the value in force.
    ``t_horizon >= 3·t_step`` needs the spec's ``t_step``: :meth:`check_horizon`, called by
    :class:`~robconf.scoring.spec.TaskSpec` and :meth:`with_overrides`.

    Parameters
    ----------
    t_horizon : float > 0
        Window t_H, s.
    c_thresh : float in (0, 1)
        C̄_thresh: ω3 is negative below it.
    risk : {"low", "moderate", "high", "severe"}, optional
        A preset of ``c_thresh``.
    omega_max : list of 3 floats > 0
        ω1,max, ω2,max, ω3,max.
    sensitivity : SensitivitySection
        λ_Ċ and λ_C̈.
    hysteresis : float ≥ 0
        h: the robot takes control while Ω < −h, gives it back while Ω > +h.
    min_dwell : float ≥ 0 or DwellSection
        Seconds between two switches, or per direction (``{takeover: 0, handback: 3}``).

    Raises
    ------
    SpecError
        Both ``risk`` and ``c_thresh`` given (values out of range raise pydantic's
        ``ValidationError``, which :func:`robconf.scoring.spec.read_spec` turns into a SpecError).
    """

    t_horizon: Annotated[float, _bounds("t_horizon")] = 2.0
    c_thresh: Annotated[float, _bounds("c_thresh")] = 0.5
    risk: _Risk | None = None
    omega_max: Annotated[list[Annotated[float, _bounds("omega_max")]],
                         Field(min_length=_OMEGA_COUNT, max_length=_OMEGA_COUNT)] = Field(
        default_factory=lambda: [100.0, 100.0, 100.0]
    )
    sensitivity: SensitivitySection = Field(default_factory=SensitivitySection)
    hysteresis: Annotated[float, _bounds("hysteresis")] = 0.0
    # one place for min_dwell's type: a number, or the per-direction {takeover:, handback:} form
    min_dwell: Annotated[float, _bounds("min_dwell")] | DwellSection = 0.0

    @model_validator(mode="after")
    def _risk_preset(self) -> RolesSection:
        if self.risk is not None:
            if "c_thresh" in self.model_fields_set:
                raise SpecError("give either risk or c_thresh, not both", "roles.risk",
                                f"risk {self.risk!r} means c_thresh {RISK_PRESETS[self.risk]}")
            self.c_thresh = RISK_PRESETS[self.risk]
        return self

    def check_horizon(self, t_step: float, where: str = "roles.t_horizon") -> None:
        """Check ``t_horizon`` against the spec's ``t_step`` (:func:`horizon_problem`).

        Parameters
        ----------
        t_step : float
            The spec's update period, s.
        where : str
            The place named by the error.

        Raises
        ------
        SpecError
            The window holds fewer than three values, or (a t_horizon given) more than
            :data:`MAX_WINDOW_STEPS`.
        """
        problem = horizon_problem(self.t_horizon, t_step, given="t_horizon" in self.model_fields_set)
        if problem is not None:
            raise SpecError(problem[0], where, problem[1])

    def with_overrides(self, t_step: float, **overrides: Any) -> RolesSection:
        """A copy with some parameters replaced, checked by :func:`check_overrides`.

        Parameters
        ----------
        t_step : float
            The spec's t_step, for the ``t_horizon`` check.
        **overrides
            Parameters by their :data:`CONSTRAINTS` names (``c_thresh=0.4``, ``risk="high"``,
            ``omega_max=[..]``, ``sensitivity_rate=..``); None values are ignored. ``risk``
            replaces a ``c_thresh`` of the spec and ``c_thresh`` replaces a ``risk`` of the spec.

        Returns
        -------
        RolesSection

        Raises
        ------
        ParameterError
            An unknown parameter, a value outside its constraint, both ``risk`` and
            ``c_thresh``, or a ``t_horizon`` the window of ``t_step`` cannot use.
        SpecError
            The section's own ``t_horizon`` does not fit ``t_step`` (:meth:`check_horizon`).
        """
        given = check_overrides(overrides, t_step)
        data: dict[str, Any] = {}
        for key in self.model_fields_set:
            value = getattr(self, key)
            data[key] = value.model_dump() if isinstance(value, BaseModel) else value
        if "c_thresh" not in self.model_fields_set or self.risk is not None or "risk" in given:
            data.pop("c_thresh", None)  # derived from the risk preset, or replaced by the risk given
        if "c_thresh" in given:
            data.pop("risk", None)
        sens = dict(data.get("sensitivity", {}))
        for short in ("rate", "accel"):
            if f"sensitivity_{short}" in given:
                sens[short] = float(given.pop(f"sensitivity_{short}"))
        if sens:
            data["sensitivity"] = sens
        for key, value in given.items():  # numbers as floats: the model is strict (numpy ints are not floats)
            data[key] = [float(v) for v in value] if key == "omega_max" else value if key == "risk" else float(value)
        out = RolesSection.model_validate(data)
        out.check_horizon(t_step)  # the spec's own t_horizon on this grid (a given one is checked above)
        return out


def horizon_steps(t_horizon: float, t_step: float) -> int:
    """n_C = round(t_H / t_step), halves rounded up (2.0 / 0.1 = 19.999… gives 20).

    Parameters
    ----------
    t_horizon, t_step : float
        Window and update period, s.

    Returns
    -------
    int
    """
    return int(math.floor(t_horizon / t_step + 0.5))


def horizon_problem(t_horizon: float, t_step: float, given: bool = True) -> tuple[str, str] | None:
    """What is wrong with a window ``t_horizon`` on an update grid of ``t_step``, or None.

    At least 3·t_step (three values for the second derivative) and, when ``given``, at most
    ``MAX_WINDOW_STEPS``·t_step (the window is held in memory; the default horizon is never
    refused for a tiny t_step, whose grid the confidence step refuses first).

    Parameters
    ----------
    t_horizon, t_step : float
        Window and update period, s.
    given : bool
        Whether the horizon was given (not the default).

    Returns
    -------
    (what, hint) or None
        The problem and a hint for an error message.
    """
    if t_horizon < 3 * t_step - 1e-12:
        return (f"must be at least 3·t_step = {3 * t_step:g} s, got {t_horizon:g}",
                "the window needs three confidence values for the second derivative")
    if given and not t_horizon / t_step <= MAX_WINDOW_STEPS:
        return (f"must be at most {MAX_WINDOW_STEPS:.0e}·t_step = {MAX_WINDOW_STEPS * t_step:g} s, "
                f"got {t_horizon:g}", "a window of more steps than any recording holds")
    return None


def horizon_requirement(t_step: float) -> str:
    """What a ``t_horizon`` parameter must be on a grid of ``t_step`` (for a ParameterError).

    Parameters
    ----------
    t_step : float
        Update period, s.

    Returns
    -------
    str
    """
    return (f"at least 3·t_step = {3 * t_step:g} s (the window needs three confidence values) "
            f"and at most {MAX_WINDOW_STEPS:.0e}·t_step")


def check_overrides(overrides: dict[str, Any], t_step: float | None = None, owner: str = "roles") -> dict[str, Any]:
    """Check role-change parameters given on top of a ``roles:`` section; the ones given.

    Parameters
    ----------
    overrides : dict
        Parameters by their :data:`CONSTRAINTS` names; None means "not given".
    t_step : float, optional
        The update period; given, ``t_horizon`` is checked against it (:func:`horizon_problem`).
    owner : str
        The step or function named by the errors.

    Returns
    -------
    dict
        The parameters given (None values dropped).

    Raises
    ------
    ParameterError
        Naming the parameter: unknown, outside its constraint, ``risk`` with ``c_thresh``,
        or a ``t_horizon`` too short or too long for ``t_step``.
    """
    given = {k: v for k, v in overrides.items() if v is not None}
    for key in given:
        if key not in CONSTRAINTS:
            raise ParameterError(key, "not given (role-change parameters: " + ", ".join(CONSTRAINTS) + ")",
                                 given[key], owner)
    validate_params(CONSTRAINTS, given, owner)
    if "risk" in given and "c_thresh" in given:
        raise ParameterError("risk", "unset when c_thresh is given (risk is a preset of c_thresh)", given["risk"],
                             owner)
    horizon = given.get("t_horizon")
    if t_step is not None and horizon is not None and horizon_problem(float(horizon), t_step) is not None:
        raise ParameterError("t_horizon", horizon_requirement(t_step), horizon, owner)
    return given


_DEFAULTS = RolesSection()


@dataclass(frozen=True)
class RoleParams:
    """The resolved parameters the role-change kernels read (docs/method.md §5).

    Build it with :func:`role_params` or :meth:`from_section` (which check); the constructor
    itself only stores values, so that tests and online callers can build one cheaply. Its
    defaults are those of :class:`RolesSection` (and :data:`DEFAULT_T_STEP`).

    Parameters
    ----------
    t_step : float
        Period of the confidence update, s.
    t_horizon : float
        Window length t_H, s; ``n_c = round(t_H / t_step)`` values.
    c_thresh : float
        C̄_thresh: ω3 is negative below it (a risk preset already applied).
    omega_max : tuple of 3 floats
        ω1,max, ω2,max, ω3,max (that order).
    sensitivity_rate : float
        λ_Ċ, 1/s: the mean rate at which ω2 reaches half its maximum.
    sensitivity_accel : float
        λ_C̈, 1/s²: the mean acceleration at which ω1 reaches half its maximum.
    hysteresis : float
        h ≥ 0: the robot takes control while Ω < −h, gives it back while Ω > +h.
    min_dwell : float
        s ≥ 0: no switch sooner than this after the last switch.
    min_dwell_takeover, min_dwell_handback : float or None
        s ≥ 0: the dwell of a take-over / of a hand-back when given per direction (None:
        ``min_dwell``); see :meth:`dwell_before`.
    """

    t_step: float = DEFAULT_T_STEP
    t_horizon: float = _DEFAULTS.t_horizon
    c_thresh: float = _DEFAULTS.c_thresh
    omega_max: tuple[float, float, float] = tuple(_DEFAULTS.omega_max)  # type: ignore[assignment]
    sensitivity_rate: float = _DEFAULTS.sensitivity.rate
    sensitivity_accel: float = _DEFAULTS.sensitivity.accel
    hysteresis: float = _DEFAULTS.hysteresis
    min_dwell: float = 0.0
    min_dwell_takeover: float | None = None
    min_dwell_handback: float | None = None

    def dwell_before(self, takeover: bool) -> float:
        """The dwell the next switch waits after the last one: a take-over's or a hand-back's.

        Parameters
        ----------
        takeover : bool
            Whether the next switch gives the robot control (the human leads now).

        Returns
        -------
        float
            Seconds.
        """
        own = self.min_dwell_takeover if takeover else self.min_dwell_handback
        return self.min_dwell if own is None else own

    @property
    def n_c(self) -> int:
        """Number of confidence values in the window."""
        return horizon_steps(self.t_horizon, self.t_step)

    @property
    def beta(self) -> float:
        """β = −ln 3 / λ_Ċ (thesis Fig 5.2)."""
        return -LN3 / self.sensitivity_rate

    @property
    def alpha(self) -> float:
        """α = −ln 3 / λ_C̈ (thesis Fig 5.3)."""
        return -LN3 / self.sensitivity_accel

    def as_dict(self) -> dict[str, Any]:
        """The parameters with n_C, β and α, as recorded and printed.

        Returns
        -------
        dict
        """
        out = asdict(self)
        out["omega_max"] = list(self.omega_max)
        out["n_c"] = self.n_c
        out["beta"] = self.beta
        out["alpha"] = self.alpha
        return out

    @classmethod
    def from_section(cls, section: RolesSection, t_step: float) -> RoleParams:
        """The parameters of a validated ``roles:`` section on a grid of ``t_step``.

        Parameters
        ----------
        section : RolesSection
        t_step : float
            The update period, s.

        Returns
        -------
        RoleParams
        """
        w1, w2, w3 = section.omega_max
        dwell = section.min_dwell
        each = (float(dwell.takeover), float(dwell.handback)) if isinstance(dwell, DwellSection) else (None, None)
        return cls(
            t_step=float(t_step),
            t_horizon=float(section.t_horizon),
            c_thresh=float(section.c_thresh),  # the value in force (a risk preset already applied)
            omega_max=(float(w1), float(w2), float(w3)),
            sensitivity_rate=float(section.sensitivity.rate),
            sensitivity_accel=float(section.sensitivity.accel),
            hysteresis=float(section.hysteresis),
            min_dwell=0.0 if isinstance(dwell, DwellSection) else float(dwell),
            min_dwell_takeover=each[0],
            min_dwell_handback=each[1],
        )


def role_params(section: RolesSection | None, t_step: float, **overrides: Any) -> RoleParams:
    """Checked parameters: a spec's ``roles:`` section with parameters given on top.

    Parameters
    ----------
    section : RolesSection or None
        The spec's section; None starts from the docs/method.md §5 defaults.
    t_step : float
        The update period, s.
    **overrides
        Parameters by their :data:`CONSTRAINTS` names; None values mean "not given".

    Returns
    -------
    RoleParams

    Raises
    ------
    ParameterError
        A parameter outside its constraint (:func:`check_overrides`).
    SpecError
        The section's own ``t_horizon`` does not fit ``t_step``.
    """
    section = _DEFAULTS if section is None else section
    checked = section.with_overrides(float(t_step), **overrides)
    return RoleParams.from_section(checked, t_step)
