"""Task specs: YAML loaded safely and validated into typed objects (docs/method.md §4.1, §5).

A spec is read with ``yaml.safe_load`` after a guard against YAML bombs (too many aliases,
very deep nesting, very large text) and duplicate keys, then validated by pydantic models
that forbid unknown keys. Every problem becomes ONE :class:`~robconf.exceptions.SpecError`
whose ``where`` is the dotted place in the spec (``components.force.penalties[0].full``)
and whose ``what`` says what is wrong (``must be a number``). The whole spec, ``roles:``
included, is validated before any computation.
"""

from __future__ import annotations

import difflib
import math
import os
import re
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, Field, PrivateAttr, ValidationError, model_validator

from ..exceptions import SpecError
from ..role_change.params import RISK_PRESETS, RolesSection, SensitivitySection  # the roles: section (one model)
from .conditions import Condition, parse_condition
from .spec_schema import (
    ArcSpec,
    Number,
    ObservationSpec,
    SpecModel,
    arc_error,
    check_arc,
    check_observation,
)
from .spec_yaml import MAX_ALIASES, MAX_DEPTH, MAX_SPEC_BYTES, parse_yaml

__all__ = [
    "RISK_PRESETS",
    "ObservationSpec",
    "ArcSpec",
    "ComponentSpec",
    "ConfidenceSection",
    "SensitivitySection",
    "RolesSection",
    "HealthSection",
    "TaskSpec",
    "read_spec",
    "parse_yaml",
    "spec_error_from_validation",
    "spec_for_log",
    "MAX_ALIASES",
    "MAX_DEPTH",
    "MAX_SPEC_BYTES",
]


_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_COMPONENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_\-]*$")

#: A number YAML 1.1 (PyYAML) reads as a string: an exponent without a sign, ``1.0e12``.
_YAML11_FLOAT = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)[eE]\d+$")

_Model = SpecModel


# --------------------------------------------------------------------------- sections
class ComponentSpec(_Model):
    """A task component: a fluid place φ with its reward and penalty arcs (docs/method.md §4.2)."""

    critical: bool = False
    initial: Annotated[Number, Field(ge=0, le=1)] = 1.0
    weight: Annotated[Number, Field(ge=0)] = 1.0
    enabled_when: str | None = None
    penalties: list[ArcSpec] = Field(default_factory=list)
    rewards: list[ArcSpec] = Field(default_factory=list)

    _enabled: Condition | None = PrivateAttr(default=None)

    @property
    def enabled(self) -> Condition | None:
        """The parsed ``enabled_when`` (None: always enabled)."""
        return self._enabled

    def arcs(self) -> list[tuple[str, int, ArcSpec]]:
        """``(kind, index, arc)`` for every penalty then every reward.

        Returns
        -------
        list of (str, int, ArcSpec)
        """
        return [("penalties", i, a) for i, a in enumerate(self.penalties)] + [
            ("rewards", i, a) for i, a in enumerate(self.rewards)
        ]


class ConfidenceSection(_Model):
    """docs/method.md §4.3 parameters."""

    c_min: Annotated[Number, Field(ge=0, le=1)] = 0.0


class HealthSection(_Model):
    """Sensor health (docs/method.md §4.1): when a signal the spec reads counts as stale.

    ``ignore`` lists signals that hold their value by design (buttons, switches, modes):
    they are left out of ``/confidence/health``, its warning and the health penalties.
    ``penalize`` (``critical`` or ``all``) watches every signal a critical (or any) component
    reads: while it is stale or NaN for ``stale_after`` seconds or more, the component loses
    ``penalty`` per step (default τ); None (the default) keeps the thesis's formulas.
    """

    stale_after: Annotated[Number, Field(gt=0, allow_inf_nan=False)] = 2.0
    ignore: list[str] = Field(default_factory=list)
    penalize: Literal["critical", "all"] | None = None
    penalty: Annotated[Number, Field(gt=0, le=1)] | None = None


#: prefix of the observations :meth:`TaskSpec.scoring_spec` adds (one ``age`` per watched signal)
HEALTH_OBSERVATION = "__health_"


class TaskSpec(_Model):
    """A whole task spec (docs/method.md §4.1)."""

    task: str
    t_step: Annotated[Number, Field(gt=0)]
    tau: Annotated[Number, Field(gt=0)]
    observations: dict[str, ObservationSpec]
    components: Annotated[dict[str, ComponentSpec], Field(min_length=1)]
    confidence: ConfidenceSection = Field(default_factory=ConfidenceSection)
    roles: RolesSection = Field(default_factory=RolesSection)
    health: HealthSection = Field(default_factory=HealthSection)
    description: str | None = None

    _text: str | None = PrivateAttr(default=None)
    _source: str | None = PrivateAttr(default=None)

    @property
    def text(self) -> str | None:
        """The YAML text the spec was loaded from (recorded as provenance)."""
        return self._text

    @property
    def source(self) -> str | None:
        """Where the spec came from (a path, ``<log>``, ``configs/x.yaml``)."""
        return self._source

    @model_validator(mode="after")
    def _cross_checks(self) -> TaskSpec:
        if not self.task.strip():
            raise SpecError("must not be empty", "task")
        if not self.observations:
            raise SpecError("at least one observation is required", "observations")
        for name, obs in self.observations.items():
            _check_observation(name, obs)
        for name, comp in self.components.items():
            if not _COMPONENT.match(name):
                raise SpecError("component name must be letters, digits, '_' or '-'", f"components.{name}")
            base = f"components.{name}"
            if comp.enabled_when is not None:
                comp._enabled = self._condition(comp.enabled_when, f"{base}.enabled_when")
            for kind, i, arc in comp.arcs():
                where = f"{base}.{kind}[{i}]"
                if arc.observe not in self.observations:
                    raise SpecError(f"unknown observation {arc.observe!r}", f"{where}.observe",
                                    _suggest(arc.observe, self.observations))
                check_arc(arc, where)
                if arc.when is not None:
                    arc._when = self._condition(arc.when, f"{where}.when")
        noncritical = [c for c in self.components.values() if not c.critical]
        if not math.isfinite(sum(c.weight for c in self.components.values())):
            raise SpecError("the weights of the components sum beyond the largest number", "components",
                            "use weights of a sensible scale, e.g. 1 to 100")
        if noncritical and sum(c.weight for c in noncritical) <= 0:
            raise SpecError("weights of the non-critical components sum to zero", "components",
                            "give at least one non-critical component a positive weight")
        self.roles.check_horizon(self.t_step)
        read = [obs.signal for obs in self.observations.values()]
        for i, addr in enumerate(self.health.ignore):
            if addr not in read:
                raise SpecError(f"{addr!r} is not a signal the spec reads", f"health.ignore[{i}]",
                                "signals read: " + ", ".join(dict.fromkeys(read)))
        return self

    def _condition(self, text: str, where: str) -> Condition:
        cond = parse_condition(text, where)
        for n in cond.names:
            if n not in self.observations:
                raise SpecError(f"unknown observation {n!r} in condition {text!r}", where,
                                _suggest(n, self.observations))
        return cond

    def component_signals(self, name: str) -> list[str]:
        """The signals component ``name`` reads: through its arcs' observations, their ``when``
        and its ``enabled_when`` (in that order, each once; a path given as a signal is not
        counted: a polyline holds its value by design).

        Parameters
        ----------
        name : str
            A component of the spec.

        Returns
        -------
        list of str
        """
        comp = self.components[name]
        observed: list[str] = []
        for _, _, arc in comp.arcs():
            observed.append(arc.observe)
            if arc.condition is not None:
                observed.extend(arc.condition.names)
        if comp.enabled is not None:
            observed.extend(comp.enabled.names)
        return list(dict.fromkeys(self.observations[o].signal for o in observed))

    def health_watches(self) -> list[tuple[str, str]]:
        """``(component, signal)`` for every signal ``health.penalize`` watches (docs/method.md §4.1).

        Returns
        -------
        list of (str, str)
            Empty without ``health.penalize``; signals in ``health.ignore`` are left out.
        """
        mode = self.health.penalize
        if mode is None:
            return []
        return [(cname, addr) for cname, comp in self.components.items() if mode == "all" or comp.critical
                for addr in self.component_signals(cname) if addr not in self.health.ignore]

    def stale_watch(self, component: str, time: float, health: dict[str, Any]) -> list[str]:
        """The watched signals of ``component`` whose health penalty is on at ``time``.

        Parameters
        ----------
        component : str
            A component of the spec.
        time : float
            Seconds on the update grid.
        health : dict
            The ``/confidence/health`` table (``signal``, ``start``, ``end`` of each stale span).

        Returns
        -------
        list of str
            Signals stale for ``stale_after`` or more at ``time`` (empty without ``health.penalize``).
        """
        watched = [a for c, a in self.health_watches() if c == component]
        if not watched or not len(health.get("signal", ())):
            return []
        after = float(self.health.stale_after)
        return [str(a) for a, t0, t1 in zip(health["signal"], health["start"], health["end"], strict=True)
                if a in watched and t0 + after <= time + 1e-9 and time <= t1 + self.t_step + 1e-9]

    def scoring_spec(self) -> TaskSpec:
        """The spec the flows are computed from: itself, plus the health penalties if asked.

        With ``health.penalize``, each watched signal gets an observation
        ``__health_<i>`` (``op: age``, seconds since it last changed, NaN runs included) and its
        component a penalty ``{shape: step, at: stale_after, max: penalty}`` after its own, so
        offline and online scoring run the same arcs through the same code.

        Returns
        -------
        TaskSpec
            ``self`` when nothing is watched; else a validated copy (same text and source).
        """
        watches = self.health_watches()
        if not watches:
            return self
        from pydantic import TypeAdapter  # lazy: only specs with a health watch build arcs here

        expanded = self.model_copy(deep=True)  # the parsed conditions come along; nothing re-validated
        names: dict[str, str] = {}
        for addr in dict.fromkeys(a for _, a in watches):
            names[addr] = f"{HEALTH_OBSERVATION}{len(names)}"
            expanded.observations[names[addr]] = ObservationSpec.model_validate({"signal": addr, "op": "age"})
        amount = self.tau if self.health.penalty is None else self.health.penalty
        arc_model: TypeAdapter[Any] = TypeAdapter(ArcSpec)
        for cname, addr in watches:
            expanded.components[cname].penalties.append(arc_model.validate_python(
                {"observe": names[addr], "shape": "step", "at": float(self.health.stale_after), "max": float(amount)}))
        expanded._text, expanded._source = self._text, self._source
        return expanded

    def arc_max(self, arc: ArcSpec) -> float:
        """The arc's maximum amount m (its ``max``, default τ).

        Parameters
        ----------
        arc : ArcSpec

        Returns
        -------
        float
        """
        return self.tau if arc.max is None else arc.max


def _suggest(name: str, choices) -> str:
    close = difflib.get_close_matches(name, list(choices), n=1)
    if close:
        return f"did you mean {close[0]!r}?"
    return "observations: " + ", ".join(choices) if choices else "define it under observations:"


def _check_observation(name: str, obs: ObservationSpec) -> None:
    base = f"observations.{name}"
    if not _IDENT.match(name) or name in ("and", "or", "not"):
        raise SpecError("observation name must be an identifier (letters, digits, '_'; not and/or/not)", base,
                        "conditions refer to observations by name")
    check_observation(obs, base)


# --------------------------------------------------------------------------- errors
def _loc_text(loc: tuple) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def _message(err: dict) -> str:
    kind = err.get("type", "")
    ctx = err.get("ctx") or {}
    if kind == "finite_number":
        return "must be a finite number"
    if kind in ("float_type", "float_parsing", "int_type", "int_parsing"):
        return "must be a number"
    if kind == "missing":
        return "is required"
    if kind == "extra_forbidden":
        return "unknown key"
    if kind in ("string_type",):
        return "must be a string"
    if kind in ("bool_type", "bool_parsing"):
        return "must be true or false"
    if kind in ("list_type", "tuple_type"):
        return "must be a list"
    if kind in ("dict_type", "model_type", "model_attributes_type"):
        return "must be a mapping"
    if kind == "literal_error":
        return f"must be one of {ctx.get('expected', '')}".replace("'", "")
    bounds = {"greater_than": (">", "gt"), "greater_than_equal": (">=", "ge"),
              "less_than": ("<", "lt"), "less_than_equal": ("<=", "le")}
    if kind in bounds:
        sign, key = bounds[kind]
        bound = ctx.get(key)
        return f"must be {sign} {bound:g}" if isinstance(bound, (int, float)) else f"must be {sign} {bound}"
    if kind in ("too_short", "too_long") and err.get("loc", ())[-1:] == ("omega_max",):
        return "must have exactly 3 values [ω1, ω2, ω3]"
    if kind == "too_short":
        return f"must have at least {ctx.get('min_length')} entries"
    if kind == "too_long":
        return f"must have at most {ctx.get('max_length')} entries"
    msg = str(err.get("msg", "invalid value"))
    return msg.removeprefix("Value error, ")


def _model_of(annotation: Any) -> Any:
    import typing

    origin = typing.get_origin(annotation)
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    args = typing.get_args(annotation)
    if origin is dict and len(args) == 2:
        inner = _model_of(args[1])
        return _DictOf(inner) if inner is not None else None
    for arg in args:
        inner = _model_of(arg)
        if inner is not None:
            return inner
    return None


class _DictOf:
    def __init__(self, inner):
        self.inner = inner


def _resolve_keys(loc: tuple, root: type[BaseModel]) -> list[str] | None:
    model: Any = root
    parts = list(loc[:-1])
    i = 0
    while i < len(parts):
        part = parts[i]
        if isinstance(model, _DictOf):
            model = model.inner  # the dict key is this part
        elif isinstance(part, int):
            pass
        elif isinstance(model, type) and issubclass(model, BaseModel):
            field = model.model_fields.get(part)
            if field is None:
                return None
            model = _model_of(field.annotation)
        else:
            return None
        i += 1
    if isinstance(model, type) and issubclass(model, BaseModel):
        return list(model.model_fields)
    return None


def spec_error_from_validation(exc: ValidationError, prefix: tuple = (),
                               root: type[BaseModel] | None = None) -> SpecError:
    """ONE SpecError from pydantic's errors: the first, with its dotted place.

    Parameters
    ----------
    exc : ValidationError
    prefix : tuple
        Path parts to put before pydantic's locations (``("roles",)``).
    root : pydantic model class, optional
        The model validated, for listing the allowed keys of an unknown one.

    Returns
    -------
    SpecError
    """
    errors = exc.errors(include_url=False)
    err = errors[0]
    dwell = ("constrained-float", "DwellSection")  # roles.min_dwell: a number or {takeover:, handback:}
    if any(p in dwell for p in err.get("loc", ())):
        # the error of the form written: inside the mapping when it is one, else the number's
        mapping = [e for e in errors if "DwellSection" in e.get("loc", ()) and e.get("type") != "model_type"]
        err = mapping[0] if mapping else next(e for e in errors if "constrained-float" in e.get("loc", ()))
        errors = [err]
    raw_loc = tuple(err.get("loc", ()))
    path_union = ("str", "list[list[float]]")
    union = (*path_union, *dwell)
    loc = tuple(p for p in raw_loc if not (isinstance(p, str) and p in union))
    what = _message(dict(err))
    hint = None
    in_arc = arc_error(loc, str(err.get("type", "")), dict(err.get("ctx") or {}))
    if in_arc is not None:  # inside the arcs' union on shape: its tag is not a place in the spec
        loc, arc_what, hint = in_arc
        what = arc_what or what
    where = _loc_text(prefix + loc) or "spec"
    if any(isinstance(p, str) and p in path_union for p in raw_loc):
        # the path union: one message for both alternatives, not pydantic's two
        errors = [e for e in errors if tuple(p for p in e.get("loc", ()) if p not in union) != loc]
        errors.insert(0, err)
        what = "must be a list of points [[x, y], ...] or the address of a signal holding the vertices"
    given = err.get("input")
    if err.get("type") == "float_type" and isinstance(given, int) and not isinstance(given, bool):
        what = "must be a finite number (this integer is beyond the float range)"
    if err.get("type") == "float_type" and isinstance(given, str) and _YAML11_FLOAT.match(given):
        mantissa, _, exponent = given.lower().partition("e")
        hint = f"YAML reads {given} as text; write {mantissa}e+{exponent} (a sign after the e)"
        if not math.isfinite(float(given)):
            what = "must be a finite number"
            hint = None
    if err.get("type") == "extra_forbidden" and in_arc is None:
        root = root or (RolesSection if prefix == ("roles",) else TaskSpec)
        keys = _resolve_keys(loc, root)
        if keys:
            close = difflib.get_close_matches(str(loc[-1]), keys, n=1)
            hint = (f"did you mean {close[0]!r}? " if close else "") + "keys: " + ", ".join(keys)
    if len(errors) > 1:
        hint = (hint + "; " if hint else "") + f"{len(errors) - 1} more problem(s) after this one"
    return SpecError(what, where, hint)


def read_spec(text_or_path: str | os.PathLike, *, source: str | None = None) -> TaskSpec:
    """Load and validate a task spec.

    Parameters
    ----------
    text_or_path : str or path-like
        YAML text, or the path of a YAML file (a ``Path``, or a string without a newline that
        names an existing file or ends in ``.yaml``/``.yml``).
    source : str, optional
        Name for messages and provenance (default: the path, or ``spec``).

    Returns
    -------
    TaskSpec
        With :attr:`TaskSpec.text` the YAML text.

    Raises
    ------
    SpecError
        Anything wrong with the spec, naming its place.
    UsageError
        The file does not exist.
    """
    from ..exceptions import UsageError

    text: str
    if isinstance(text_or_path, os.PathLike) or (
        isinstance(text_or_path, str) and "\n" not in text_or_path and ":" not in text_or_path.split("/")[-1]
        and (text_or_path.endswith((".yaml", ".yml")) or Path(text_or_path).is_file())
    ):
        path = Path(text_or_path)
        if not path.is_file():
            raise UsageError("task spec does not exist", str(path))
        from .. import _inputs

        _inputs.note(path)  # the command's output must never replace its task spec
        try:
            raw = path.read_bytes()
        except OSError as exc:
            raise UsageError(f"task spec cannot be read: {exc.strerror}", str(path)) from None
        if len(raw) > MAX_SPEC_BYTES:
            raise SpecError(f"spec is larger than {MAX_SPEC_BYTES // 1024} KiB", str(path))
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError:
            raise SpecError("task spec is not UTF-8 text", str(path)) from None
        name = source or str(path)
    else:
        text = str(text_or_path)
        name = source or "spec"
    data = parse_yaml(text, name)
    try:
        spec = TaskSpec.model_validate(data)
    except ValidationError as exc:
        raise spec_error_from_validation(exc) from None
    spec._text = text
    spec._source = name
    return spec


def bundled_spec_names() -> list[str]:
    """Names of the task specs bundled in ``robconf.configs`` (the top-level ``configs/``).

    Returns
    -------
    list of str
    """
    from importlib.resources import files

    return sorted(p.name[:-5] for p in files("robconf.configs").iterdir() if p.name.endswith(".yaml"))


def bundled_spec_text(name: str) -> str | None:
    """The YAML text of ``configs/<name>.yaml`` as installed, or None when there is none.

    Parameters
    ----------
    name : str

    Returns
    -------
    str or None
    """
    from importlib.resources import files

    if not name or "/" in name or "\\" in name or name.startswith("."):
        return None
    res = files("robconf.configs").joinpath(f"{name}.yaml")
    return res.read_text(encoding="utf-8") if res.is_file() else None


def spec_for_log(meta: dict, task: str | os.PathLike | None = None, log_name: str = "log") -> TaskSpec:
    """The task spec to score a log with (docs/method.md §4): ``task``, else the log's ``/meta`` attr
    ``task_spec``, else the bundled ``configs/<scenario>.yaml`` of its ``/meta`` attr ``scenario``.

    Parameters
    ----------
    meta : dict
        The log's ``/meta`` attributes.
    task : str or path-like, optional
        A spec file given by the user.
    log_name : str
        The log's name, for messages.

    Returns
    -------
    TaskSpec

    Raises
    ------
    UsageError
        None of the three is available.
    SpecError
        The spec found is invalid.
    """
    from ..exceptions import UsageError

    if task is not None:
        return read_spec(Path(task))
    text = meta.get("task_spec")
    if isinstance(text, str) and text.strip():
        return read_spec(text, source=f"{log_name}:/meta attr task_spec")
    scenario = meta.get("scenario")
    if isinstance(scenario, str) and scenario:
        bundled = bundled_spec_text(scenario)
        if bundled is not None:
            return read_spec(bundled, source=f"configs/{scenario}.yaml")
        raise UsageError(f"no task spec: the log's scenario {scenario!r} has no bundled spec", log_name,
                         "give --task TASK.yaml (bundled: " + ", ".join(bundled_spec_names()) + ")")
    raise UsageError("no task spec: the log has no /meta task_spec or scenario", log_name, "give --task TASK.yaml")
