"""Numpydoc sections on the public API, checked with numpydoc's own validator.

The public API is every name of ``robconf.__all__`` and every public function, class and method
defined in a public module (a dotted path with no part starting with ``_``). For each, the
docstring must pass the numpydoc checks in ``CHECKS``:

- ``GL08``: there is a docstring;
- ``SS01``: it starts with a summary line;
- ``PR01``: every parameter of the signature is documented in ``Parameters``;
- ``PR02``: ``Parameters`` names no parameter the signature lacks (the two drift apart when a
  parameter is renamed or removed); a class that inherits its constructor is exempt from PR01
  and PR02 (the base documents the parameters, e.g. the error classes);
- ``RT01``: a function that returns a value has a ``Returns`` (or ``Yields``) section.

These are the checks that say whether a reader can call the function from its docstring.
Formatting checks (``SS03`` final period, ``SS05`` infinitive verb, ``PR08``/``PR09``
capitalisation and punctuation of descriptions, ``GL01``/``GL02`` blank lines, ``RT02``/``RT03``
return names and descriptions, ``ES01`` extended summary, ``SA01`` See Also, ``EX01`` Examples)
are left out: they are style, and enforcing them on 0.2's docstrings would be churn without a
reader's gain.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
from types import ModuleType

import pytest

numpydoc_validate = pytest.importorskip("numpydoc.validate")

import robconf  # noqa: E402

CHECKS = ("GL08", "SS01", "PR01", "PR02", "RT01")

#: Methods that a base class or Python documents (the protocol says what they do).
_INHERITED_CONTRACT = {"__init__", "__call__", "__enter__", "__exit__", "__iter__", "__len__", "__repr__",
                       "model_post_init"}


def _public_modules() -> list[ModuleType]:
    modules = [robconf]
    for info in pkgutil.walk_packages(robconf.__path__, prefix="robconf."):
        if any(part.startswith("_") for part in info.name.split(".")[1:]):
            continue
        modules.append(importlib.import_module(info.name))
    return modules


def _members(owner: type) -> list[str]:
    """Public methods and properties a class defines itself (not inherited, not generated)."""
    names = []
    for name, value in vars(owner).items():
        if name.startswith("_") and name not in ("__call__",):
            continue
        func = value.fget if isinstance(value, property) else getattr(value, "__func__", value)
        if inspect.isfunction(func) and func.__qualname__.startswith(owner.__qualname__ + "."):
            names.append(name)
    return names


def _public_api() -> dict[str, object]:
    """Import path (as numpydoc wants it) -> object, each object once."""
    found: dict[str, object] = {}
    seen: set[int] = set()

    def add(obj: object) -> None:
        module = getattr(obj, "__module__", None) or ""
        if not module.startswith("robconf") or id(obj) in seen:
            return
        seen.add(id(obj))
        found[f"{module}.{obj.__qualname__}"] = obj  # type: ignore[attr-defined]
        if inspect.isclass(obj):
            for name in _members(obj):
                found[f"{module}.{obj.__qualname__}.{name}"] = getattr(obj, name)

    for name in robconf.__all__:
        obj = getattr(robconf, name)
        if inspect.isclass(obj) or inspect.isfunction(obj):
            add(obj)
    for module in _public_modules():
        names = getattr(module, "__all__", None) or [n for n in vars(module) if not n.startswith("_")]
        for name in names:
            obj = getattr(module, name, None)
            if (inspect.isclass(obj) or inspect.isfunction(obj)) and obj.__module__ == module.__name__:
                add(obj)
    return found


def _problems(path: str, obj: object = None) -> list[str]:
    try:
        report = numpydoc_validate.validate(path)
    except Exception as exc:  # a docstring numpydoc cannot parse is a problem of its own
        return [f"{path}: numpydoc cannot read it ({type(exc).__name__}: {exc})"]
    checks = set(CHECKS)
    if inspect.isclass(obj) and "__init__" not in vars(obj):
        checks -= {"PR01", "PR02"}  # the constructor is inherited: its parameters are documented on the base
    return [f"{path}: {code} {message}" for code, message in report["errors"] if code in checks]


API = _public_api()


def test_the_public_api_is_found():
    """Not xfail: the walk itself must find the steps, their methods and the functions."""
    for path in ("robconf.log.read_log", "robconf.log.Log", "robconf.log.Log.signal",
                 "robconf.base.run_step", "robconf.scoring.confidence.Score",
                 "robconf.scoring.confidence.score"):
        assert path in API, sorted(API)[:50]
    assert len(API) > 200


def test_the_checks_catch_a_missing_section():
    """The validator with CHECKS flags what it is meant to (on a function written here)."""
    problems = _problems(f"{__name__}._undocumented_example")
    codes = {p.split(": ")[1].split()[0] for p in problems}
    assert codes == {"PR01", "RT01"}, problems
    assert not _problems(f"{__name__}._documented_example")


def _undocumented_example(x, y):
    """Add two numbers."""
    return x + y


def _documented_example(x, y):
    """Add two numbers.

    Parameters
    ----------
    x, y : float
        The numbers.

    Returns
    -------
    float
        Their sum.
    """
    return x + y


@pytest.mark.xfail(strict=False, reason="until the issue-24 branches merge")
def test_public_docstrings_have_numpydoc_sections():
    problems = [p for path, obj in sorted(API.items())
                if path.rsplit(".", 1)[-1] not in _INHERITED_CONTRACT for p in _problems(path, obj)]
    assert not problems, f"{len(problems)} numpydoc problems ({', '.join(CHECKS)}):\n" + "\n".join(problems)
