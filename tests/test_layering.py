"""The library's layering, read from its source with ``ast`` (nothing is imported).

docs/ARCHITECTURE.md ("Layers") explains the order declared in ``LAYERS``. The checks:

- no import cycle among modules through module-level imports (imports under
  ``if TYPE_CHECKING:`` are excluded: they never run);
- no upward import: a module imports only from its own layer or below, at module level or
  inside a function (type-only imports excluded);
- no module longer than ``MAX_LINES``;
- every import inside a function says why on its line or the line above (``# lazy: matplotlib``;
  one comment above a run of consecutive imports covers the run),
  since such imports hide dependencies (and once hid a cycle) from a reader of the module's head.

Each failure lists every violation, one per line, so one run shows the whole work left.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass, field
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "robconf"
MAX_LINES = 600

#: Bottom to top. A module belongs to the layer of the longest name below that matches it, so
#: ``robconf.plotting`` (the package's ``__init__``: figure-path check and atomic saving, which
#: ``run_step`` uses) sits lower than the figure modules ``robconf.plotting.*``. Imports within a
#: layer are allowed (the cycle check still applies to them).
LAYERS: list[tuple[str, tuple[str, ...]]] = [
    ("foundation", ("_version", "exceptions", "_util", "_json", "_params", "_logging", "_docs", "_inputs",
                    "progress", "_pool")),
    ("log content", ("logdata",)),
    ("HDF5 I/O", ("io", "plotting", "describe")),
    ("log and step contract", ("log", "base")),
    ("figures", ("plotting.",)),
    # role_change.params is the roles: section's model, pure (no scoring import), read by the spec language
    ("sensor domains", ("grasp", "calibration", "role_change.params")),
    ("analysis domains", ("scoring", "orientation", "reactions", "importers")),
    # the online scorer runs scoring and role change together, step by step
    ("role change", ("role_change", "scoring.online")),
    ("scenarios and live", ("simulation", "live")),
    ("commands' library layer", ("export", "pipeline", "report", "batch", "evaluation", "studies", "tuning")),
    ("public API", ("",)),  # robconf/__init__.py
]

XFAIL = pytest.mark.xfail(strict=False, reason="open (issue 24 blocked): 8 modules over 600 lines and 258 "
                          "function-level imports without a stated reason remain; the test lists them")


@dataclass
class Module:
    name: str
    path: Path
    lines: int
    runtime: set[str] = field(default_factory=set)  # module-level, not under TYPE_CHECKING
    functional: list[tuple[str, int]] = field(default_factory=list)  # (target, line) inside functions
    unexplained: list[int] = field(default_factory=list)  # lines of function imports without a reason


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _targets(node: ast.Import | ast.ImportFrom, package: str, known: set[str]) -> set[str]:
    """The robconf modules an import statement loads (a name imported from a package that is
    itself a module counts as that module)."""
    if isinstance(node, ast.Import):
        return {alias.name for alias in node.names if alias.name.split(".")[0] == "robconf"}
    if node.level:
        base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
        origin = ".".join(base + ([node.module] if node.module else []))
    else:
        origin = node.module or ""
    if origin.split(".")[0] != "robconf":
        return set()
    found = {f"{origin}.{alias.name}" for alias in node.names if f"{origin}.{alias.name}" in known}
    if len(found) < len(node.names):
        found.add(origin)
    return found


def _has_reason(source_lines: list[str], lineno: int) -> bool:
    here = source_lines[lineno - 1]
    above = source_lines[lineno - 2].strip() if lineno >= 2 else ""
    return "#" in here or above.startswith("#")


def _visit(mod: Module, node: ast.AST, in_function: bool, type_only: bool,
           ctx: tuple[str, set[str], list[str]]) -> None:
    """Record the imports under ``node`` in ``mod`` (ctx: package, known modules, source lines)."""
    package, known, source_lines = ctx
    explained = False  # one comment above a run of consecutive imports explains the run
    for child in ast.iter_child_nodes(node):
        if not isinstance(child, (ast.Import, ast.ImportFrom)):
            explained = False
        if isinstance(child, (ast.Import, ast.ImportFrom)):
            if in_function:
                mod.functional += [(t, child.lineno) for t in _targets(child, package, known)]
                explained = explained or _has_reason(source_lines, child.lineno)
                if not explained:
                    mod.unexplained.append(child.lineno)
            elif not type_only:
                mod.runtime |= _targets(child, package, known)
        elif isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            _visit(mod, child, True, type_only, ctx)
        elif isinstance(child, ast.If) and _is_type_checking(child.test):
            for stmt in child.body:
                _visit(mod, ast.Module(body=[stmt], type_ignores=[]), in_function, True, ctx)
            for stmt in child.orelse:
                _visit(mod, ast.Module(body=[stmt], type_ignores=[]), in_function, type_only, ctx)
        else:
            _visit(mod, child, in_function, type_only, ctx)



def _scan() -> dict[str, Module]:
    paths = sorted(PACKAGE.rglob("*.py"))
    known = {_module_name(p) for p in paths}
    modules: dict[str, Module] = {}
    for path in paths:
        name = _module_name(path)
        text = path.read_text(encoding="utf-8")
        source_lines = text.splitlines()
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        mod = Module(name, path, len(source_lines))

        _visit(mod, ast.parse(text, filename=str(path)), False, False, (package, known, source_lines))
        mod.runtime.discard(name)
        modules[name] = mod
    return modules


def _layer(name: str) -> int:
    rest = name.removeprefix("robconf").removeprefix(".")
    best, best_len = None, -1
    for index, (_, prefixes) in enumerate(LAYERS):
        for prefix in prefixes:
            matches = (rest == prefix or rest.startswith(prefix + ".")) if not prefix.endswith(".") \
                else rest.startswith(prefix)
            if prefix == "":
                matches = rest == ""
            if matches and len(prefix) > best_len:
                best, best_len = index, len(prefix)
    if best is None:
        raise AssertionError(f"{name} is in no layer of tests/test_layering.py::LAYERS: add it")
    return best


def _cycles(modules: dict[str, Module]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def strong(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in modules[v].runtime:
            if w not in modules:
                continue
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for name in sorted(modules):
        if name not in index:
            strong(name)
    return found


def _relpath(mod: Module) -> str:
    return str(mod.path.relative_to(PACKAGE.parent))


MODULES = _scan()


def test_every_module_has_a_layer():
    """Not xfail: a new top-level module must be placed in LAYERS deliberately."""
    for name in MODULES:
        _layer(name)


def test_no_import_cycles():
    cycles = _cycles(MODULES)
    assert not cycles, "import cycles through module-level imports:\n" + "\n".join(
        "  " + " <-> ".join(c) for c in cycles)


def test_no_upward_imports():
    bad = []
    for mod in MODULES.values():
        edges = [(t, "module level") for t in mod.runtime] + [(t, f"line {n}") for t, n in mod.functional]
        for target, where in sorted(edges):
            if target in MODULES and _layer(target) > _layer(mod.name):
                bad.append(f"  {_relpath(mod)} ({where}) imports {target}: layer "
                           f"'{LAYERS[_layer(target)][0]}' is above '{LAYERS[_layer(mod.name)][0]}'")
    assert not bad, "upward imports (see LAYERS):\n" + "\n".join(bad)


@XFAIL
def test_no_module_is_too_long():
    long = [f"  {_relpath(m)}: {m.lines} lines" for m in sorted(MODULES.values(), key=lambda m: -m.lines)
            if m.lines > MAX_LINES]
    assert not long, f"modules over {MAX_LINES} lines:\n" + "\n".join(long)


@XFAIL
def test_imports_inside_functions_say_why():
    bad = [f"  {_relpath(m)}:{n}" for m in MODULES.values() for n in m.unexplained]
    assert not bad, (f"{len(bad)} imports inside functions without a comment on that line or the one above "
                     "(e.g. `# lazy: matplotlib`):\n" + "\n".join(bad))


def test_the_checks_catch_what_they_are_for(tmp_path):
    """The scanner itself: a planted cycle, an upward import and an unexplained lazy import are found."""
    global PACKAGE
    pkg = tmp_path / "robconf"
    (pkg / "io").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "exceptions.py").write_text("from .io import reader\n")  # upward, and a cycle with io.reader
    (pkg / "io" / "__init__.py").write_text("")
    (pkg / "io" / "reader.py").write_text(
        "from typing import TYPE_CHECKING\nfrom ..exceptions import X\n"
        "if TYPE_CHECKING:\n    from ..log import Log\n"
        "def f():\n    import robconf.log\n\n"
        "def g():\n    # lazy: why\n    import numpy\n    import scipy\n")
    (pkg / "log.py").write_text("")
    PACKAGE = pkg
    try:
        mods = _scan()
    finally:
        PACKAGE = Path(__file__).resolve().parents[1] / "robconf"
    assert _cycles(mods) == [["robconf.exceptions", "robconf.io.reader"]]
    assert mods["robconf.io.reader"].runtime == {"robconf.exceptions"}  # TYPE_CHECKING excluded
    assert mods["robconf.io.reader"].functional == [("robconf.log", 6)]
    assert mods["robconf.io.reader"].unexplained == [6]  # lines 10-11 have their reason above them
    assert _layer("robconf.exceptions") < _layer("robconf.io.reader") < _layer("robconf.log")
    assert _layer("robconf.plotting") < _layer("robconf.log") < _layer("robconf.plotting.roles")
