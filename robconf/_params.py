"""Parameters declared once, with their constraints, and checked in one place.

Modelled on scikit-learn's ``utils/_param_validation.py``: a step (or any public function)
declares ``_parameter_constraints = {"name": [constraint, ...]}``; a value is valid when it
satisfies any one of its constraints. :func:`validate_params` raises one
:class:`~robconf.exceptions.ParameterError` naming the parameter, what was expected and what
was given. The command line maps the parameter name to its flag when it prints the error.

Constraints
-----------
``None``
    The value may be ``None`` (the step then uses its documented default behaviour).
``Interval(type, left, right, closed=...)``
    A real (or integral) number in a range; ``None`` for an open end. NaN and booleans never
    satisfy a numeric interval.
``Options(*values)``
    One of the given values.
``"boolean"``, ``"string"``, ``"path"``, ``"finite_list"``
    A bool; a str; a str or ``os.PathLike``; a non-empty sequence of finite numbers.
a type
    ``isinstance(value, type)``.
``Length(n, Interval)``
    A sequence of exactly ``n`` numbers each in the interval.
"""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from .exceptions import ParameterError

__all__ = ["Interval", "Options", "Length", "validate_params", "describe", "recorded"]


@dataclass(frozen=True)
class Interval:
    """A number in ``[left, right]`` (ends open or closed as ``closed`` says)."""

    type: type
    left: float | None
    right: float | None
    closed: str = "both"  # "both", "left", "right", "neither"

    def __post_init__(self) -> None:
        if self.closed not in ("both", "left", "right", "neither"):
            raise ValueError(f"closed must be both, left, right or neither, got {self.closed!r}")

    def is_satisfied_by(self, value: Any) -> bool:
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            return False
        if self.type is numbers.Integral or self.type is int:
            if not isinstance(value, numbers.Integral):
                return False
        value = float(value)
        if math.isnan(value):
            return False
        if self.left is not None:
            if value < self.left or (value == self.left and self.closed in ("right", "neither")):
                return False
        elif math.isinf(value) and value < 0:
            return False
        if self.right is not None:
            if value > self.right or (value == self.right and self.closed in ("left", "neither")):
                return False
        elif math.isinf(value) and value > 0:
            return False
        return True

    def __str__(self) -> str:
        kind = "an integer" if self.type in (int, numbers.Integral) else "a number"
        lo = None if self.left is None else f"{'≥' if self.closed in ('both', 'left') else '>'} {self.left:g}"
        hi = None if self.right is None else f"{'≤' if self.closed in ('both', 'right') else '<'} {self.right:g}"
        if lo and hi:
            lb = "[" if self.closed in ("both", "left") else "("
            rb = "]" if self.closed in ("both", "right") else ")"
            return f"{kind} in {lb}{self.left:g}, {self.right:g}{rb}"
        if lo or hi:
            return f"{kind} {lo or hi}"
        return f"a finite {kind[2:] if kind.startswith('a ') else kind}"


@dataclass(frozen=True)
class Options:
    """One of a fixed set of values."""

    values: tuple

    def __init__(self, *values: Any):
        object.__setattr__(self, "values", tuple(values))

    def is_satisfied_by(self, value: Any) -> bool:
        try:
            return value in self.values
        except TypeError:
            return False

    def __str__(self) -> str:
        names = [repr(v) if isinstance(v, str) else str(v) for v in self.values]
        return "one of " + ", ".join(names)


@dataclass(frozen=True)
class Length:
    """A sequence of exactly ``n`` numbers, each satisfying ``each``."""

    n: int
    each: Interval

    def is_satisfied_by(self, value: Any) -> bool:
        if isinstance(value, (str, bytes)) or not isinstance(value, Sequence) and not hasattr(value, "__len__"):
            return False
        try:
            items = list(value)
        except TypeError:
            return False
        return len(items) == self.n and all(self.each.is_satisfied_by(v) for v in items)

    def __str__(self) -> str:
        return f"{self.n} values, each {self.each}"


def _named(constraint: str, value: Any) -> bool:
    if constraint == "boolean":
        return isinstance(value, bool)
    if constraint == "string":
        return isinstance(value, str)
    if constraint == "path":
        return isinstance(value, (str, os.PathLike))
    if constraint == "string_list":
        return isinstance(value, Sequence) and not isinstance(value, (str, bytes)) and all(
            isinstance(v, str) for v in value)
    if constraint == "mapping":
        return isinstance(value, Mapping) and all(isinstance(k, str) for k in value)
    if constraint == "finite_list":
        if isinstance(value, (str, bytes)) or not isinstance(value, Sequence) or not len(value):
            return False
        return all(isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isfinite(v) for v in value)
    raise ValueError(f"unknown constraint {constraint!r}")


_NAMED_TEXT = {"boolean": "true or false", "string": "a string", "path": "a file path",
               "finite_list": "a list of finite numbers", "string_list": "a list of strings",
               "mapping": "a mapping with text keys"}


def _satisfied(constraint: Any, value: Any) -> bool:
    if constraint is None:
        return value is None
    if isinstance(constraint, str):
        return _named(constraint, value)
    if isinstance(constraint, type):
        return isinstance(value, constraint)
    return bool(constraint.is_satisfied_by(value))


def describe(constraints: Sequence[Any]) -> str:
    """What a list of constraints accepts, in words (``None`` last)."""
    parts = []
    for c in constraints:
        if c is None:
            continue
        if isinstance(c, str):
            parts.append(_NAMED_TEXT[c])
        elif isinstance(c, type):
            parts.append(f"a {c.__name__}")
        else:
            parts.append(str(c))
    if None in constraints:
        parts.append("None")
    return " or ".join(parts) if parts else "None"


def validate_params(constraints: Mapping[str, Sequence[Any]], params: Mapping[str, Any], owner: str) -> None:
    """Check every parameter that has constraints; raise on the first that satisfies none.

    Parameters
    ----------
    constraints : mapping of str to list
        ``_parameter_constraints`` of the owner.
    params : mapping of str to object
        The values, e.g. ``step.get_params()``.
    owner : str
        Named in the error (``"detect_reactions"``).

    Raises
    ------
    ParameterError
        A value satisfies none of its constraints (naming the parameter).
    TypeError
        A parameter has no constraints: a programming error, never skipped silently.
    """
    unconstrained = sorted(set(params) - set(constraints))
    if unconstrained:
        raise TypeError(f"{owner}: parameter(s) {', '.join(unconstrained)} have no constraints; "
                        "declare them in _parameter_constraints")
    for name, allowed in constraints.items():
        if name not in params:
            continue
        value = params[name]
        if not any(_satisfied(c, value) for c in allowed):
            raise ParameterError(name, describe(allowed), value, owner)


def recorded(value: Any) -> str | None:
    """A file-or-object parameter as provenance records it: the path, or ``<Type object>``."""
    if value is None or isinstance(value, (str, os.PathLike)):
        return None if value is None else str(value)
    return f"<{type(value).__name__} object>"
