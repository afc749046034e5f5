"""Numbers of a task spec addressed by their place, and specs edited with their comments kept.

``robconf tune`` varies any number of a spec by its place, written as a spec error names it
(docs/method.md §13): ``tau``, ``confidence.c_min``, ``roles.min_dwell``,
``components.path.penalties[0].zero``, ``roles.omega_max[2]``. The ``roles:`` parameters may
also be given by their short names (``c_thresh``, ``t_horizon``, ``min_dwell``,
``sensitivity_rate``, ``omega1_max`` ...), as ``robconf roles`` names them, and ``c_min`` is
``confidence.c_min``.

- :func:`parse_path` reads a place into its parts (names and list indices);
- :func:`check_path` checks it names a number of a given spec (or a key the spec may add, with
  its default), with a one-line error naming the place and what is there instead;
- :func:`spec_with_values` gives the validated spec with some numbers replaced (the spec's own
  checks name a bad value's place);
- :func:`edit_spec_text` writes numbers into the spec's YAML text in round-trip mode
  (ruamel.yaml), so comments, key order, flow style and quoting stay as the author wrote them.

The text edited has already been read and validated by :func:`robconf.scoring.spec.read_spec`
(the safe loader with its bomb and duplicate-key guards); the round trip only re-reads it.
"""

from __future__ import annotations

import copy
import difflib
import io
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ..exceptions import ParameterError, SpecError
from .spec import TaskSpec, parse_yaml, spec_error_from_validation

__all__ = ["ALIASES", "SpecPath", "parse_path", "check_path", "spec_with_values", "edit_spec_text",
           "SCORE_FREE_SECTIONS", "value_at", "spec_data"]

#: Short names of spec places (the ``robconf roles`` parameter names, and ``c_min``).
ALIASES: dict[str, str] = {
    "c_thresh": "roles.c_thresh",
    "t_horizon": "roles.t_horizon",
    "hysteresis": "roles.hysteresis",
    "min_dwell": "roles.min_dwell",
    "sensitivity_rate": "roles.sensitivity.rate",
    "sensitivity_accel": "roles.sensitivity.accel",
    "omega1_max": "roles.omega_max[0]",
    "omega2_max": "roles.omega_max[1]",
    "omega3_max": "roles.omega_max[2]",
    "c_min": "confidence.c_min",
}

#: Top-level sections whose numbers do not change the confidence (a candidate differing only
#: there re-uses the scored logs).
SCORE_FREE_SECTIONS = ("roles",)

#: Sections (and sub-sections) a spec may leave out: a place inside one creates it.
_OPTIONAL_SECTIONS = {("confidence",), ("roles",), ("health",), ("roles", "sensitivity")}

_SEGMENT = re.compile(r"([A-Za-z_][A-Za-z0-9_\-]*)((?:\[\d+\])*)$")
_INDEX = re.compile(r"\[(\d+)\]")


@dataclass(frozen=True)
class SpecPath:
    """A place in a task spec.

    Attributes
    ----------
    text : str
        The place as the user wrote it (``c_thresh``).
    parts : tuple of str and int
        Its canonical parts (``("roles", "c_thresh")``).
    """

    text: str
    parts: tuple[str | int, ...]

    @property
    def name(self) -> str:
        """The canonical dotted place (``roles.c_thresh``, ``roles.omega_max[0]``)."""
        out = ""
        for part in self.parts:
            out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else part)
        return out

    @property
    def changes_score(self) -> bool:
        """Whether a change of this number changes the confidence (else only role change)."""
        return self.parts[0] not in SCORE_FREE_SECTIONS


def _bad(text: str, requirement: str, owner: str) -> ParameterError:
    return ParameterError("vary", requirement, text, owner)


def parse_path(text: str, owner: str = "tune") -> SpecPath:
    """Read a spec place: dotted names, each with optional ``[i]`` list indices.

    Parameters
    ----------
    text : str
        ``components.path.penalties[0].zero``, or a short name of :data:`ALIASES`.
    owner : str
        The function named by errors.

    Returns
    -------
    SpecPath

    Raises
    ------
    ParameterError
        (parameter ``vary``) Not a place of that form.
    """
    raw = str(text).strip()
    canonical = ALIASES.get(raw.replace("-", "_"), raw)
    parts: list[str | int] = []
    for segment in canonical.split("."):
        match = _SEGMENT.match(segment)
        if match is None:
            raise _bad(raw, "a spec place such as c_thresh, confidence.c_min or components.NAME.penalties[0].zero "
                            f"(bad part {segment!r})", owner)
        parts.append(match.group(1))
        parts.extend(int(i) for i in _INDEX.findall(match.group(2)))
    return SpecPath(raw, tuple(parts))


def _where(parts: Sequence[str | int]) -> str:
    return SpecPath("", tuple(parts)).name if parts else "the spec"


def _walk(data: Any, path: SpecPath, owner: str, create: bool = False) -> tuple[Any, str | int]:
    """The container holding the place's last part (the place itself may be absent; with
    ``create``, an optional section it lies in is added)."""
    node = data
    for i, part in enumerate(path.parts[:-1]):
        here = _where(path.parts[: i + 1])
        if create and isinstance(node, dict) and part not in node and tuple(path.parts[: i + 1]) in _OPTIONAL_SECTIONS:
            node[part] = {}
        if isinstance(part, int):
            if not isinstance(node, list) or part >= len(node):
                size = len(node) if isinstance(node, list) else 0
                raise _bad(path.text, f"a place in the spec: {here} does not exist ({_where(path.parts[:i])} "
                                      f"has {size} entries)", owner)
        elif not isinstance(node, dict) or part not in node:
            keys = list(node) if isinstance(node, dict) else []
            close = difflib.get_close_matches(str(part), [str(k) for k in keys], n=1)
            hint = f"did you mean {close[0]!r}? " if close else ""
            listed = f"{hint}{_where(path.parts[:i])} has " + (", ".join(map(str, keys)) or "no keys")
            raise _bad(path.text, f"a place in the spec: {here} does not exist ({listed})", owner)
        node = node[part]
    last = path.parts[-1]
    if isinstance(last, int):
        if not isinstance(node, list) or last >= len(node):
            raise _bad(path.text, f"a place in the spec: {path.name} does not exist", owner)
    elif not isinstance(node, dict):
        raise _bad(path.text, f"a place in the spec: {_where(path.parts[:-1])} is not a mapping", owner)
    return node, last


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def check_path(spec: TaskSpec, path: SpecPath, value: float, owner: str = "tune",
               data: dict[str, Any] | None = None) -> None:
    """Check that ``path`` names a number of ``spec`` and that ``value`` is valid there.

    A key the spec does not write (``roles.hysteresis``, ``confidence.c_min``) may be set:
    the spec's own validation decides whether it exists, and names it when not.

    Parameters
    ----------
    spec : TaskSpec
    path : SpecPath
    value : float
        One value the place will take (checked by the spec's own rules).
    owner : str
        The function named by errors.
    data : dict, optional
        The spec's parsed document, when the caller holds it.

    Raises
    ------
    ParameterError
        (parameter ``vary``) The place does not exist, holds something other than a number, or
        the value is not allowed there (the spec's message, with its place).
    """
    data = copy.deepcopy(data) if data is not None else spec_data(spec)
    node, last = _walk(data, path, owner, create=True)
    current = node[last] if (isinstance(last, int) or last in node) else None
    if current is not None and not _is_number(current):
        kind = "a mapping" if isinstance(current, dict) else "a list" if isinstance(current, list) else \
            f"{current!r}"
        raise _bad(path.text, f"a place holding a number, but {path.name} holds {kind}", owner)
    try:
        spec_with_values(spec, {path: value}, data, keep_text=False)
    except SpecError as exc:
        detail = f"{exc.what} at {exc.where}" + (f"; {exc.hint}" if exc.hint else "")
        raise _bad(path.text, f"a place the spec accepts {value:g} at: {detail}", owner) from None


def value_at(spec: TaskSpec, path: SpecPath) -> float:
    """The number at a place of a validated spec (its default where the text leaves it out).

    Parameters
    ----------
    spec : TaskSpec
    path : SpecPath

    Returns
    -------
    float
    """
    node: Any = spec
    for part in path.parts:
        node = node[part] if isinstance(part, int) or isinstance(node, dict) else getattr(node, part)
    return float(node)


def spec_data(spec: TaskSpec) -> dict[str, Any]:
    """The spec's parsed document (from its text; from the model for a spec built in memory).

    Parameters
    ----------
    spec : TaskSpec

    Returns
    -------
    dict
    """
    return parse_yaml(spec.text, spec.source or "spec") if spec.text else spec.model_dump(exclude_none=True)


def spec_with_values(spec: TaskSpec, values: Mapping[SpecPath, float], data: dict[str, Any] | None = None,
                     keep_text: bool = True) -> TaskSpec:
    """The spec with the numbers at some places replaced, validated.

    Parameters
    ----------
    spec : TaskSpec
    values : mapping of SpecPath to float
    data : dict, optional
        The spec's parsed document, when the caller holds it (saves parsing it per candidate).
    keep_text : bool
        Give the edited spec its edited YAML text (comments kept); False leaves it without
        text (a candidate evaluated in memory, never written).

    Returns
    -------
    TaskSpec
        Its source says it was edited.

    Raises
    ------
    SpecError
        A value is not allowed at its place (naming the place).
    ParameterError
        A place does not exist.
    """
    from pydantic import ValidationError

    doc = copy.deepcopy(data if data is not None else spec_data(spec))
    for path, value in values.items():
        node, last = _walk(doc, path, "tune", create=True)
        node[last] = float(value)
    try:
        edited = TaskSpec.model_validate(doc)
    except ValidationError as exc:
        raise spec_error_from_validation(exc) from None
    edited._text = edit_spec_text(spec.text, values) if spec.text and keep_text else None
    edited._source = f"{spec.source or 'spec'} (edited)"
    return edited


def _yaml() -> Any:
    from ruamel.yaml import YAML  # lazy: only tune and spec fit write specs back

    yaml = YAML(typ="rt")  # round trip: comments, order, flow style kept; nothing is constructed
    yaml.preserve_quotes = True
    yaml.width = 4096  # never re-wrap the author's lines
    yaml.indent(mapping=2, sequence=4, offset=2)  # the indentation of the bundled configs
    return yaml


def _number(value: float) -> float:
    """A value as written in YAML: finite, and no float noise from a grid (0.30000000000000004)."""
    if not math.isfinite(value):
        raise ValueError(f"cannot write {value!r} into a spec")
    return float(f"{value:.12g}")


def edit_spec_text(text: str, values: Mapping[SpecPath, Any], header: str | None = None) -> str:
    """Write values at places of a spec's YAML text, keeping everything else as written.

    Parameters
    ----------
    text : str
        The spec's YAML text (already validated by :func:`~robconf.scoring.spec.read_spec`).
    values : mapping of SpecPath to value
        Numbers (written rounded to 12 significant digits) or plain values (mappings for
        ``spec fit``'s arcs are not needed: each number is its own place).
    header : str, optional
        Comment lines (without ``#``) put before the spec's own first line.

    Returns
    -------
    str
    """
    yaml = _yaml()
    doc = yaml.load(text)
    for path, value in values.items():
        node, last = _walk(doc, path, "tune", create=True)
        node[last] = _number(float(value)) if _is_number(value) else value
    out = io.StringIO()
    yaml.dump(doc, out)
    body = out.getvalue()
    if header:
        body = "".join(f"# {line}".rstrip() + "\n" for line in header.splitlines()) + body
    return body
