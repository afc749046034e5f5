"""The role-change parameter model (robconf.role_change.params): one model for the spec's roles:
section and the Roles step, the same checks and the same defaults on both paths, and a package
whose modules import one way."""

from __future__ import annotations

import ast
import importlib
import inspect
import subprocess
import sys
import typing
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from roles_helpers import write_scored

import robconf
from robconf.exceptions import ParameterError, SpecError
from robconf.role_change import RoleParams, Roles, RolesSection, compute_roles, role_params
from robconf.role_change.params import CONSTRAINTS, DEFAULT_T_STEP, RISK_PRESETS, DwellSection, check_overrides
from robconf.scoring.spec import TaskSpec, read_spec

SPEC = """\
task: t
t_step: 0.1
tau: 1.0
observations:
  x: {signal: a/x}
components:
  c:
    penalties: [{observe: x, shape: linear, zero: 0.0, full: 1.0}]
"""

# (parameter, bad value, the spec's place, the spec's YAML for that value)
BAD = [
    ("t_horizon", 0.0, "roles.t_horizon", "roles: {t_horizon: 0.0}"),
    ("t_horizon", -1.0, "roles.t_horizon", "roles: {t_horizon: -1.0}"),
    ("c_thresh", 0.0, "roles.c_thresh", "roles: {c_thresh: 0.0}"),
    ("c_thresh", 1.0, "roles.c_thresh", "roles: {c_thresh: 1.0}"),
    ("risk", "extreme", "roles.risk", "roles: {risk: extreme}"),
    ("omega_max", [1.0, 2.0], "roles.omega_max", "roles: {omega_max: [1.0, 2.0]}"),
    ("omega_max", [1.0, -2.0, 3.0], "roles.omega_max[1]", "roles: {omega_max: [1.0, -2.0, 3.0]}"),
    ("sensitivity_rate", 0.0, "roles.sensitivity.rate", "roles: {sensitivity: {rate: 0.0}}"),
    ("sensitivity_accel", -3.0, "roles.sensitivity.accel", "roles: {sensitivity: {accel: -3.0}}"),
    ("hysteresis", -0.5, "roles.hysteresis", "roles: {hysteresis: -0.5}"),
    ("min_dwell", -0.1, "roles.min_dwell", "roles: {min_dwell: -0.1}"),
]


@pytest.mark.parametrize("param, value, where, yaml_text", BAD, ids=[f"{b[0]}={b[1]}" for b in BAD])
def test_each_bad_value_is_refused_by_the_step_the_function_and_the_spec(param, value, where, yaml_text):
    with pytest.raises(ParameterError) as step_err:
        Roles(**{param: value}).check()
    assert step_err.value.param == param and step_err.value.owner == "roles"
    with pytest.raises(ParameterError) as fn_err:
        role_params(None, 0.1, **{param: value})
    assert fn_err.value.param == param and fn_err.value.requirement == step_err.value.requirement
    with pytest.raises(SpecError) as spec_err:
        read_spec(SPEC + yaml_text + "\n")
    assert spec_err.value.where == where


def test_both_paths_take_a_bound_value_and_agree_on_it():
    """The boundary values the constraints allow are allowed by the spec too (same bounds)."""
    for text, given in [("hysteresis: 0.0", {"hysteresis": 0.0}), ("min_dwell: 0.0", {"min_dwell": 0.0}),
                        ("t_horizon: 0.3", {"t_horizon": 0.3}), ("c_thresh: 0.999", {"c_thresh": 0.999})]:
        spec = read_spec(SPEC + "roles: {" + text + "}\n")
        assert RoleParams.from_section(spec.roles, 0.1) == role_params(None, 0.1, **given)


def test_horizon_shorter_than_three_steps_names_t_horizon_on_both_paths():
    with pytest.raises(SpecError) as spec_err:
        read_spec(SPEC + "roles: {t_horizon: 0.25}\n")
    assert spec_err.value.where == "roles.t_horizon" and "at least 3·t_step = 0.3 s" in spec_err.value.what
    with pytest.raises(ParameterError) as err:
        role_params(None, 0.1, t_horizon=0.25)
    assert err.value.param == "t_horizon" and "at least 3·t_step = 0.3 s" in err.value.requirement
    assert role_params(None, 0.1, t_horizon=0.3).n_c == 3  # exactly three steps is allowed


def test_horizon_too_long_is_refused_only_when_given():
    with pytest.raises(ParameterError, match="t_horizon"):
        role_params(None, 1e-7, t_horizon=10.0)  # 1e8 steps
    with pytest.raises(SpecError, match="at most"):
        read_spec(SPEC.replace("t_step: 0.1", "t_step: 1.0e-7") + "roles: {t_horizon: 10.0}\n")
    assert role_params(None, 1e-7).t_horizon == 2.0  # the default horizon is not refused (2e7 steps)


def test_risk_and_c_thresh_together_are_refused_on_both_paths():
    with pytest.raises(ParameterError) as err:
        Roles(risk="high", c_thresh=0.3).check()
    assert err.value.param == "risk"
    with pytest.raises(SpecError) as spec_err:
        read_spec(SPEC + "roles: {risk: high, c_thresh: 0.3}\n")
    assert spec_err.value.where == "roles.risk"


def test_unknown_parameter_is_named():
    with pytest.raises(ParameterError) as err:
        role_params(None, 0.1, c_treshold=0.4)
    assert err.value.param == "c_treshold" and "c_thresh" in err.value.requirement
    with pytest.raises(SpecError) as spec_err:
        read_spec(SPEC + "roles: {c_treshold: 0.4}\n")
    assert spec_err.value.where == "roles.c_treshold"


def test_defaults_are_the_same_on_every_path(tmp_path):
    spec = read_spec(SPEC)
    from_spec = RoleParams.from_section(spec.roles, spec.t_step)
    assert from_spec == RoleParams() == role_params(None, DEFAULT_T_STEP) == role_params(RolesSection(), 0.1)
    assert (from_spec.t_horizon, from_spec.c_thresh, from_spec.omega_max) == (2.0, 0.5, (100.0, 100.0, 100.0))
    assert (from_spec.sensitivity_rate, from_spec.sensitivity_accel) == (0.15, 3.0)
    assert (from_spec.hysteresis, from_spec.min_dwell, from_spec.n_c) == (0.0, 0.0, 20)
    # the step with no spec anywhere uses the same defaults
    t = np.arange(60) * 0.1
    C = np.clip(1.0 - 0.02 * np.arange(60), 0.0, 1.0)
    result = Roles().compute(write_scored(tmp_path / "s.h5", t, C, spec_text=None))
    assert result.spec is None
    grid = result.params.t_step  # the grid's own step (median difference), not a default
    assert grid == pytest.approx(0.1) and result.params == replace(RoleParams(), t_step=grid)
    ref = compute_roles(t, C, result.params)
    np.testing.assert_array_equal(result.series.omega, ref.omega)


def test_overrides_on_a_spec_equal_the_same_values_written_in_the_spec():
    spec = read_spec(SPEC + "roles: {c_thresh: 0.7, hysteresis: 1.0}\n")
    given = role_params(spec.roles, 0.1, risk="moderate", sensitivity_rate=0.3, omega_max=[1, 2, 3], min_dwell=2)
    written = read_spec(SPEC + "roles: {risk: moderate, hysteresis: 1.0, sensitivity: {rate: 0.3}, "
                               "omega_max: [1.0, 2.0, 3.0], min_dwell: 2.0}\n")
    assert given == RoleParams.from_section(written.roles, 0.1)
    assert given.c_thresh == RISK_PRESETS["moderate"] and isinstance(given.min_dwell, float)
    assert spec.roles.c_thresh == 0.7  # the spec's section is unchanged


def test_numpy_numbers_are_accepted_as_overrides():
    p = role_params(None, 0.1, c_thresh=np.float64(0.4), t_horizon=np.int64(3), omega_max=np.array([1, 2, 3]))
    assert (p.c_thresh, p.t_horizon, p.omega_max) == (0.4, 3.0, (1.0, 2.0, 3.0))


def test_step_constraints_are_the_model_constraints():
    """The step's ranges and the spec section's bounds come from one table (CONSTRAINTS)."""
    for name, allowed in CONSTRAINTS.items():
        assert Roles._parameter_constraints[name] is allowed
    assert check_overrides({"c_thresh": None, "hysteresis": 1}) == {"hysteresis": 1}
    meta = {type(m).__name__: m for m in RolesSection.model_fields["c_thresh"].metadata}
    assert (meta["Gt"].gt, meta["Lt"].lt) == (0, 1)
    # min_dwell: a number (its bounds from CONSTRAINTS) or the per-direction section, bounded alike
    number = typing.get_args(RolesSection.model_fields["min_dwell"].annotation)[0]
    assert [type(m).__name__ for m in typing.get_args(number)[1:]] == ["FieldInfo"]
    assert [type(m).__name__ for m in DwellSection.model_fields["takeover"].metadata] == ["Ge"]


def test_task_spec_object_and_file_agree(tmp_path):
    path = tmp_path / "t.yaml"
    path.write_text(SPEC + "roles: {t_horizon: 1.0}\n")
    spec = read_spec(path)
    assert isinstance(spec, TaskSpec)
    t = np.arange(40) * 0.1
    log = write_scored(tmp_path / "s.h5", t, 0.5 + 0.4 * np.sin(t))
    with pytest.raises(ParameterError) as err:
        Roles(task=spec, t_horizon=0.2).compute(log)  # 0.2 s is two steps of the spec's t_step
    assert err.value.param == "t_horizon" and "0.3 s" in err.value.requirement
    assert Roles(task=path).compute(log).params == Roles(task=spec).compute(log).params
    assert Roles(task=spec).compute(log).params.t_horizon == 1.0


# --------------------------------------------------------------------------- layering
PACKAGE = Path(robconf.__file__).parent / "role_change"
ORDER = ["params", "kernels", "results", "sweep", "step"]


def _imports(module: str) -> set[str]:
    tree = ast.parse((PACKAGE / f"{module}.py").read_text())
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level == 1 and node.module:
            found.add(node.module.split(".")[0])
    return found


def test_modules_import_one_way_and_are_short():
    for i, module in enumerate(ORDER):
        assert _imports(module) <= set(ORDER[:i]), module
        assert len((PACKAGE / f"{module}.py").read_text().splitlines()) <= 600, module
    params = (PACKAGE / "params.py").read_text()
    assert "scoring" not in {n.module.split(".")[0] for n in ast.walk(ast.parse(params))
                             if isinstance(n, ast.ImportFrom) and n.level == 2 and n.module}


def test_no_imports_inside_functions_but_heavy_libraries():
    heavy = {"matplotlib", "pandas", "importlib"}
    for module in ORDER + ["__init__"]:
        tree = ast.parse((PACKAGE / f"{module}.py").read_text())
        for fn in ast.walk(tree):
            if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
                for node in ast.walk(fn):
                    if isinstance(node, ast.Import):
                        assert {a.name.split(".")[0] for a in node.names} <= heavy, (module, fn.name)
                    assert not isinstance(node, ast.ImportFrom), (module, fn.name)


def test_plotting_roles_imports_no_domain():
    tree = ast.parse((PACKAGE.parent / "plotting" / "roles.py").read_text())
    relative = [n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.level >= 2]
    assert relative == []


@pytest.mark.parametrize("first", ["robconf.scoring.spec", "robconf.role_change.params", "robconf.role_change",
                                   "robconf.role_change.step", "robconf.scoring.online", "robconf.role_change.results"])
def test_any_import_order_works(first):
    """scoring/spec.py imports role_change/params.py, and role_change/step.py imports the spec."""
    code = (f"import importlib; importlib.import_module({first!r}); "
            "import robconf.role_change as r; r.Roles; import robconf.scoring.spec as s; s.RolesSection")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr


def test_public_face():
    package = importlib.import_module("robconf.role_change")
    assert set(package.__all__) == set(package._LAZY)
    for name in package.__all__:
        assert getattr(package, name) is not None
    assert robconf.roles is package.roles and robconf.Roles is package.Roles
    with pytest.raises(AttributeError):
        package.no_such_name  # noqa: B018


def _public(module):
    for name in module.__all__:
        obj = getattr(module, name)
        if not (inspect.isfunction(obj) or inspect.isclass(obj)) or obj.__module__ != module.__name__:
            continue
        yield name, obj
        if inspect.isclass(obj):
            for key, value in vars(obj).items():
                func = value.__func__ if isinstance(value, (classmethod, staticmethod)) else value
                if not key.startswith("_") and inspect.isfunction(func):
                    yield f"{name}.{key}", func


@pytest.mark.parametrize("module", ORDER)
def test_public_functions_and_classes_have_numpydoc_sections(module):
    mod = importlib.import_module(f"robconf.role_change.{module}")
    for name, obj in _public(mod):
        doc = inspect.getdoc(obj) or ""
        sig = inspect.signature(obj)
        if [p for p in sig.parameters if p not in ("self", "cls")]:
            assert "Parameters\n----------" in doc, name
        if inspect.isfunction(obj) and sig.return_annotation not in ("None", inspect.Signature.empty):
            assert "Returns\n-------" in doc, name
