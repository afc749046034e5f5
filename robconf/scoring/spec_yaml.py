"""Reading a task spec's YAML safely (docs/method.md §4.1): no Python objects, a guard against
YAML bombs (too many aliases, very deep nesting, very large text), no duplicate keys.
"""

from __future__ import annotations

from typing import Any

import yaml

from ..exceptions import SpecError

__all__ = ["parse_yaml", "MAX_SPEC_BYTES", "MAX_ALIASES", "MAX_DEPTH"]

#: YAML bomb guard
MAX_SPEC_BYTES = 1 << 20
MAX_ALIASES = 64
MAX_DEPTH = 32


class _UniqueKeyLoader(yaml.SafeLoader):
    """SafeLoader that refuses duplicate mapping keys (safe_load keeps the last silently)."""


def _construct_mapping(loader: _UniqueKeyLoader, node: yaml.MappingNode, deep: bool = False):
    loader.flatten_mapping(node)
    seen: dict[Any, Any] = {}
    for key_node, _value_node in node.value:
        key = loader.construct_object(key_node, deep=deep)
        try:
            hash(key)
        except TypeError:
            raise SpecError("mapping key must be a plain value", f"line {key_node.start_mark.line + 1}") from None
        if key in seen:
            raise SpecError(f"duplicate key {key!r}", f"line {key_node.start_mark.line + 1}",
                            f"first given on line {seen[key]}")
        seen[key] = key_node.start_mark.line + 1
    return loader.construct_mapping(node, deep=deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG,
                                 lambda loader, node: _construct_mapping(loader, node, True))


def _guard_yaml(text: str, name: str) -> None:
    """Refuse YAML bombs before building any object: many aliases, deep nesting, huge text."""
    if len(text.encode("utf-8", errors="replace")) > MAX_SPEC_BYTES:
        raise SpecError(f"spec is larger than {MAX_SPEC_BYTES // 1024} KiB", name)
    aliases = 0
    depth = 0
    try:
        for event in yaml.parse(text, Loader=yaml.SafeLoader):
            if isinstance(event, yaml.AliasEvent):
                aliases += 1
                if aliases > MAX_ALIASES:
                    raise SpecError(f"too many YAML aliases (more than {MAX_ALIASES})", name,
                                    "a task spec does not need anchors; write the values out")
            elif isinstance(event, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
                depth += 1
                if depth > MAX_DEPTH:
                    raise SpecError(f"YAML nested more than {MAX_DEPTH} levels deep", name,
                                    f"line {event.start_mark.line + 1}")
            elif isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
                depth -= 1
    except yaml.YAMLError as exc:
        raise _yaml_error(exc, name) from None


def _yaml_error(exc: yaml.YAMLError, name: str) -> SpecError:
    mark = getattr(exc, "problem_mark", None)
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    where = f"{name} line {mark.line + 1} column {mark.column + 1}" if mark is not None else name
    return SpecError(f"invalid YAML: {problem}", where)


def parse_yaml(text: str, name: str = "spec") -> dict:
    """YAML text to a mapping, safely (no Python objects, bomb guard, no duplicate keys).

    Parameters
    ----------
    text : str
    name : str
        Where the text comes from, for messages.

    Returns
    -------
    dict

    Raises
    ------
    SpecError
        Invalid YAML, a bomb, duplicate keys, or a document that is not a mapping.
    """
    if not isinstance(text, str):
        raise SpecError("spec text must be a string", name)
    _guard_yaml(text, name)
    try:
        data = yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 - a SafeLoader subclass
    except SpecError as exc:
        raise SpecError(exc.what, f"{name} {exc.where}", exc.hint) from None
    except yaml.YAMLError as exc:
        raise _yaml_error(exc, name) from None
    except ValueError as exc:  # an integer of more than 4300 digits (Python's conversion limit)
        raise SpecError("a number in the spec is too long to read", name, str(exc).split(";")[0]) from None
    if not isinstance(data, dict):
        got = "empty" if data is None else f"a {type(data).__name__}"
        raise SpecError(f"a task spec must be a YAML mapping, got {got}", name,
                        "start with task:, t_step:, tau:, observations:, components:")
    bad = [k for k in data if not isinstance(k, str)]
    if bad:
        raise SpecError(f"key {bad[0]!r} must be a string", name)
    return data
