"""Task-spec loading and validation (docs/method.md §4.1, §5): one SpecError naming the place."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from robconf.exceptions import ParameterError, SpecError, UsageError
from robconf.scoring.spec import RISK_PRESETS, RolesSection, TaskSpec, bundled_spec_names, read_spec, spec_for_log

REPO = Path(__file__).resolve().parents[1]

BASE = """\
task: anbot
t_step: 0.1
tau: 0.02
observations:
  mu: {signal: robot/manipulability}
  mu_rate: {signal: robot/manipulability, op: rate}
  path_dev: {signal: robot/blast_point, op: distance_to_path, path: [[0.0, 0.0], [0.5, 0.0]]}
  blasting: {signal: robot/blast_button}
components:
  manipulability:
    critical: true
    initial: 1.0
    enabled_when: "blasting > 0.5"
    penalties:
      - {observe: mu, shape: linear, zero: 0.05, full: 0.02}
      - {observe: mu_rate, shape: linear, zero: -0.01, full: -0.05, when: "mu < 0.08"}
    rewards:
      - {observe: mu, shape: linear, zero: 0.05, full: 0.10, max: 0.01}
  operator_force:
    weight: 0.5
    penalties:
      - {observe: path_dev, shape: band, low: 0.0, high: 0.03, margin: 0.02}
confidence: {c_min: 0.3}
roles: {t_horizon: 2.0, c_thresh: 0.6, omega_max: [100, 100, 100], sensitivity: {rate: 0.15, accel: 3.0}}
"""


def variant(old: str, new: str) -> str:
    assert old in BASE, old
    return BASE.replace(old, new, 1)


def error_of(text: str) -> SpecError:
    with pytest.raises(SpecError) as info:
        read_spec(text)
    return info.value


def test_base_spec_loads_with_defaults():
    spec = read_spec(BASE)
    assert isinstance(spec, TaskSpec)
    assert spec.text == BASE
    m = spec.components["manipulability"]
    assert m.critical and m.enabled is not None and m.enabled.names == ("blasting",)
    assert m.penalties[1].condition.text == "mu < 0.08"
    f = spec.components["operator_force"]
    assert (f.critical, f.initial, f.weight) == (False, 1.0, 0.5)
    assert spec.arc_max(m.penalties[0]) == 0.02 and spec.arc_max(m.rewards[0]) == 0.01
    assert spec.roles.c_thresh == 0.6 and spec.roles.omega_max == [100.0, 100.0, 100.0]
    assert spec.confidence.c_min == 0.3


def test_defaults_when_sections_absent():
    text = "task: t\nt_step: 0.1\ntau: 0.1\nobservations: {x: {signal: s/x}}\ncomponents: {c: {}}\n"
    spec = read_spec(text)
    assert spec.confidence.c_min == 0.0
    r = spec.roles
    assert (r.t_horizon, r.c_thresh, r.risk, r.omega_max, r.hysteresis, r.min_dwell) == (2.0, 0.5, None, [100.0] * 3, 0.0, 0.0)
    assert (r.sensitivity.rate, r.sensitivity.accel) == (0.15, 3.0)


@pytest.mark.parametrize("old, new, where, what", [
    ("full: 0.02}", "full: abc}", "components.manipulability.penalties[0].full", "must be a number"),
    ("zero: 0.05, full: 0.02", "zero: 0.05, full: 0.05", "components.manipulability.penalties[0].full", "must differ from zero"),
    ("zero: 0.05, full: 0.02", "zero: 0.05", "components.manipulability.penalties[0].full", "is required by shape linear"),
    ("weight: 0.5", "weight: 0.5\n    wieght: 1", "components.operator_force.wieght", "unknown key"),
    ("task: anbot", "task: anbot\nbogus: 1", "bogus", "unknown key"),
    ("t_step: 0.1", "t_step: -0.1", "t_step", "must be > 0"),
    ("t_step: 0.1", "t_step: 0", "t_step", "must be > 0"),
    ("tau: 0.02", "tau: 0", "tau", "must be > 0"),
    ("tau: 0.02", "tau: -1", "tau", "must be > 0"),
    ("weight: 0.5", "weight: -0.5", "components.operator_force.weight", "must be >= 0"),
    ("weight: 0.5", "weight: 0", "components", "weights of the non-critical components sum to zero"),
    ("initial: 1.0", "initial: 1.5", "components.manipulability.initial", "must be <= 1"),
    ("initial: 1.0", "initial: -0.1", "components.manipulability.initial", "must be >= 0"),
    ("mu < 0.08", "nope < 1", "components.manipulability.penalties[1].when", "unknown observation 'nope'"),
    ("mu < 0.08", "__import__('os')", "components.manipulability.penalties[1].when", "function calls are not allowed"),
    ("blasting > 0.5", "blasting.x > 0.5", "components.manipulability.enabled_when", "attribute access"),
    ("observe: mu, shape: linear, zero: 0.05, full: 0.10", "observe: muu, shape: linear, zero: 0.05, full: 0.10",
     "components.manipulability.rewards[0].observe", "unknown observation 'muu'"),
    ("shape: band", "shape: bend", "components.operator_force.penalties[0].shape", "must be one of"),
    ("margin: 0.02", "margin: 0", "components.operator_force.penalties[0].margin", "must be > 0"),
    ("margin: 0.02", "margin: 0.02, at: 1", "components.operator_force.penalties[0].at", "unknown key for shape band"),
    ("c_thresh: 0.6", "c_thresh: 1.5", "roles.c_thresh", "must be < 1"),
    ("c_thresh: 0.6", "c_thresh: 0", "roles.c_thresh", "must be > 0"),
    ("c_thresh: 0.6", "c_thresh: 0.6, risk: high", "roles.risk", "give either risk or c_thresh"),
    ("t_horizon: 2.0", "t_horizon: 0.2", "roles.t_horizon", "must be at least 3·t_step"),
    ("omega_max: [100, 100, 100]", "omega_max: [100, 100]", "roles.omega_max", "exactly 3 values"),
    ("omega_max: [100, 100, 100]", "omega_max: [100, -1, 100]", "roles.omega_max[1]", "must be > 0"),
    ("rate: 0.15", "rate: 0", "roles.sensitivity.rate", "must be > 0"),
    ("c_min: 0.3", "c_min: 1.3", "confidence.c_min", "must be <= 1"),
    ("c_min: 0.3", "c_min: true", "confidence.c_min", "must be a number"),
    ("op: rate}", "op: speed}", "observations.mu_rate.op", "must be one of"),
    ("op: rate}", "op: deviation}", "observations.mu_rate.expected", "is required by op deviation"),
    ("op: rate}", "op: moving_std}", "observations.mu_rate.window", "is required by op moving_std"),
    ("op: rate}", "op: moving_std, window: 0}", "observations.mu_rate.window", "must be > 0"),
    ("op: rate}", "op: rate, window: 1}", "observations.mu_rate.window", "unknown key for op rate"),
    ("path: [[0.0, 0.0], [0.5, 0.0]]", "path: [[0.0, 0.0]]", "observations.path_dev.path", "at least 2 points"),
    ("path: [[0.0, 0.0], [0.5, 0.0]]", "path: 5", "observations.path_dev.path", "must be a list of points"),
    ("{signal: robot/blast_button}", "{signal: blast_button}", "observations.blasting.signal", "bad signal address"),
    ("task: anbot\n", "", "task", "is required"),
    ("  blasting: {signal: robot/blast_button}\n", "  blasting: {signal: robot/blast_button}\n  and: {signal: a/b}\n",
     "observations.and", "identifier"),
])
def test_each_error_names_its_place(old, new, where, what):
    err = error_of(variant(old, new))
    assert err.where == where
    assert what in err.what
    assert "\n" not in str(err)
    assert err.exit_code == 2


def test_table_shape_checks():
    arc = "{observe: path_dev, shape: table, x: [0.0, 0.02, 0.01], y: [0, 0.5, 1]}"
    err = error_of(variant("{observe: path_dev, shape: band, low: 0.0, high: 0.03, margin: 0.02}", arc))
    assert err.where == "components.operator_force.penalties[0].x[2]" and "strictly increasing" in err.what
    arc = "{observe: path_dev, shape: table, x: [0.0, 0.02], y: [0, 1.5]}"
    err = error_of(variant("{observe: path_dev, shape: band, low: 0.0, high: 0.03, margin: 0.02}", arc))
    assert err.where.endswith("y[1]") and "[0, 1]" in err.what
    for arc, where in [("{observe: mu, shape: sigmoid, mid: 0, width: 0}", "width"),
                       ("{observe: mu, shape: gaussian, center: 0, sigma: 0}", "sigma")]:
        err = error_of(variant("{observe: path_dev, shape: band, low: 0.0, high: 0.03, margin: 0.02}", arc))
        assert err.where.endswith(where) and "must not be 0" in err.what


def test_no_component_and_no_observation():
    text = "task: t\nt_step: 0.1\ntau: 0.1\nobservations: {x: {signal: s/x}}\ncomponents: {}\n"
    assert error_of(text).where == "components"
    text = "task: t\nt_step: 0.1\ntau: 0.1\nobservations: {}\ncomponents: {c: {}}\n"
    assert error_of(text).where == "observations"


@pytest.mark.parametrize("text, what", [
    ("task: [unclosed", "invalid YAML"),
    ("- a\n- b\n", "must be a YAML mapping"),
    ("", "must be a YAML mapping"),
    ("just a string", "must be a YAML mapping"),
    ("a: 1\na: 2\n", "duplicate key 'a'"),
    ("x: !!python/object/apply:os.system ['true']\n", "invalid YAML"),
])
def test_yaml_problems(text, what):
    assert what in error_of(text).what


def test_yaml_bombs_are_refused_before_building():
    bomb = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{chr(98 + i)}: &{chr(98 + i)} [*{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, "
        f"*{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}]\n" for i in range(9))
    assert "too many YAML aliases" in error_of(bomb).what
    deep = "a: " + "[" * 100 + "]" * 100
    assert "nested more than" in error_of(deep).what


def test_roles_section_presets_and_overrides():
    for risk, value in RISK_PRESETS.items():
        spec = read_spec(variant("c_thresh: 0.6", f"risk: {risk}"))
        assert spec.roles.c_thresh == value and spec.roles.risk == risk
    spec = read_spec(BASE)
    r = spec.roles.with_overrides(spec.t_step, c_thresh=0.3, sensitivity_rate=0.5, omega_max=[1, 2, 3], hysteresis=None)
    assert (r.c_thresh, r.sensitivity.rate, r.sensitivity.accel, r.omega_max) == (0.3, 0.5, 3.0, [1.0, 2.0, 3.0])
    assert spec.roles.c_thresh == 0.6  # the original is unchanged
    assert spec.roles.with_overrides(0.1, risk="severe").c_thresh == 0.8  # risk replaces the spec's c_thresh
    preset = read_spec(variant("c_thresh: 0.6", "risk: low"))
    assert preset.roles.with_overrides(0.1, c_thresh=0.45).c_thresh == 0.45  # and c_thresh replaces a risk
    # overrides are parameters: their errors name the parameter (robconf.role_change.params)
    for kwargs, param, what in [
        ({"c_thresh": 1.5}, "c_thresh", "a number in (0, 1)"),
        ({"t_horizon": 0.25}, "t_horizon", "at least 3·t_step"),
        ({"omega_max": [1, 2]}, "omega_max", "3 values"),
        ({"sensitivity_accel": -1.0}, "sensitivity_accel", "a number > 0"),
        ({"hysteresis": -0.1}, "hysteresis", "a number ≥ 0"),
        ({"min_dwell": -1}, "min_dwell", "a number ≥ 0"),
        ({"risk": "extreme"}, "risk", "one of"),
        ({"c_thresh": 0.5, "risk": "low"}, "risk", "unset when c_thresh is given"),
    ]:
        with pytest.raises(ParameterError) as info:
            spec.roles.with_overrides(spec.t_step, **kwargs)
        assert info.value.param == param and what in info.value.requirement, kwargs
    assert RolesSection().c_thresh == 0.5


def test_bundled_specs_are_valid_and_found_by_scenario():
    names = bundled_spec_names()
    for name in ("anbot-blasting", "smart-hoist", "teleop"):
        assert name in names
        spec = read_spec(REPO / "configs" / f"{name}.yaml")
        assert spec.text.startswith("#")  # commented
        assert spec_for_log({"scenario": name}).task == spec.task
    spec = spec_for_log({"task_spec": BASE, "scenario": "teleop"})
    assert spec.task == "anbot"  # the log's own spec wins over the scenario
    with pytest.raises(UsageError, match="no task spec"):
        spec_for_log({"scenario": "no-such-scenario"})
    with pytest.raises(UsageError, match="no task spec"):
        spec_for_log({})


def test_load_from_path_and_missing_file(tmp_path):
    p = tmp_path / "t.yaml"
    p.write_text(BASE)
    assert read_spec(p).source == str(p)
    assert read_spec(str(p)).task == "anbot"
    with pytest.raises(UsageError, match="does not exist"):
        read_spec(tmp_path / "missing.yaml")


def test_model_dump_round_trip():
    spec = read_spec(BASE)
    again = read_spec(yaml.safe_dump(spec.model_dump(exclude_none=True, exclude={"roles": {"risk"}})))
    assert again.model_dump() == spec.model_dump()


def test_risk_preset_in_spec_survives_overrides():
    """A spec with `risk:` (c_thresh derived from it) takes other overrides, and a c_thresh override."""
    from robconf.scoring.spec import RolesSection

    section = RolesSection.model_validate({"risk": "moderate"})
    assert section.c_thresh == 0.4
    assert section.with_overrides(0.1).c_thresh == 0.4
    assert section.with_overrides(0.1, hysteresis=2.0).c_thresh == 0.4
    assert section.with_overrides(0.1, c_thresh=0.7).c_thresh == 0.7
    assert section.with_overrides(0.1, risk="severe").c_thresh == 0.8


@pytest.mark.parametrize("percentiles, requirement, got", [
    ((90, 10), "low < high", "(90.0, 10.0)"),
    ((0, 101), "2 values, each a number in [0, 100]", "(0, 101)"),
    ((1, 50, 99), "2 values, each a number in [0, 100]", "(1, 50, 99)"),
    ((float("nan"), 99), "2 values, each a number in [0, 100]", "(nan, 99)"),
])
def test_fit_spec_names_its_percentiles_parameter(percentiles, requirement, got):
    from robconf.exceptions import ParameterError
    from robconf.scoring.spec_fit import fit_spec

    spec = read_spec(Path(__file__).parents[1] / "configs" / "teleop.yaml")
    with pytest.raises(ParameterError) as info:
        fit_spec(spec, {}, percentiles)  # refused before any data is read
    assert info.value.param == "percentiles"
    assert str(info.value) == f"percentiles must be {requirement}, got {got} (parameter percentiles of fit_spec)"


# --------------------------------------------------------------------------- every registered op and shape
# These iterate the registries: a new op or shape class is checked here without editing this file.
from robconf.scoring.ops import OPS  # noqa: E402
from robconf.scoring.shapes import SHAPES  # noqa: E402

_REG_BASE = "task: t\nt_step: 0.1\ntau: 0.1\nobservations: {{x: {obs}}}\ncomponents: {{c: {{penalties: [{arc}]}}}}\n"


def _flow(d: dict) -> str:
    import json

    return json.dumps(d)


def _example_arc(name: str) -> dict:
    from hypothesis import find
    from hypothesis import strategies as st
    from registry_cases import draw_shape_params

    return find(st.composite(lambda draw: draw_shape_params(draw, name, st.floats(-2, 2)))(), lambda p: True)


@pytest.mark.parametrize("name", list(SHAPES))
def test_every_shape_names_its_missing_and_foreign_keys(name):
    shape = SHAPES[name]
    params = _example_arc(name)
    ok = {"observe": "x", "shape": name, **params}
    spec = read_spec(_REG_BASE.format(obs=_flow({"signal": "s/x"}), arc=_flow(ok)))
    arc = spec.components["c"].penalties[0]
    assert arc.shape_class is shape and arc.params() == {**params}
    for key, param in shape.params.items():
        if param.required:
            err = error_of(_REG_BASE.format(obs=_flow({"signal": "s/x"}),
                                            arc=_flow({k: v for k, v in ok.items() if k != key})))
            assert (err.where, err.what) == (f"components.c.penalties[0].{key}", f"is required by shape {name}")
    foreign = next(k for other in SHAPES.values() for k in other.params if k not in shape.params)
    err = error_of(_REG_BASE.format(obs=_flow({"signal": "s/x"}), arc=_flow({**ok, foreign: 1.0})))
    assert (err.where, err.what) == (f"components.c.penalties[0].{foreign}", f"unknown key for shape {name}")
    assert f"{name} takes " in err.hint


@pytest.mark.parametrize("name", list(OPS))
def test_every_op_names_its_missing_and_foreign_keys(name):
    op = OPS[name]
    ok = {"signal": "s/x", "op": name, **op.example}
    arc = _flow({"observe": "x", "shape": "constant"})
    spec = read_spec(_REG_BASE.format(obs=_flow(ok), arc=arc))
    assert spec.observations["x"].op_class is op
    for key, param in op.params.items():
        if param.required:
            err = error_of(_REG_BASE.format(obs=_flow({k: v for k, v in ok.items() if k != key}), arc=arc))
            assert (err.where, err.what) == (f"observations.x.{key}", f"is required by op {name}")
    foreign = next((k for other in OPS.values() for k in other.params if k not in op.params), None)
    if foreign is not None:
        value = next(o.example[foreign] for o in OPS.values() if foreign in o.example)
        err = error_of(_REG_BASE.format(obs=_flow({**ok, foreign: value}), arc=arc))
        assert (err.where, err.what) == (f"observations.x.{foreign}", f"unknown key for op {name}")


def test_every_shape_says_how_spec_fit_places_it():
    from robconf.scoring.shapes import Shape

    for shape in SHAPES.values():
        assert shape.keeps_values is not None or shape.place.__func__ is not Shape.place.__func__, shape.name
    with pytest.raises(TypeError, match="must override place"):
        type("Nameless", (Shape,), {"name": "no_rule_shape"})
    assert "no_rule_shape" not in SHAPES


@pytest.mark.parametrize("params, where, what", [
    ({"left": 1.0, "peak": 1.0, "right": 2.0}, "peak", "must be > left (1)"),
    ({"left": 1.0, "peak": 0.5, "right": 2.0}, "peak", "must be > left (1)"),
    ({"left": 0.0, "peak": 2.0, "right": 2.0}, "right", "must be > peak (2)"),
    ({"left": 0.0, "peak": 1.0}, "right", "is required by shape triangle"),
    ({"left": 0.0, "peak": 1.0, "right": 2.0, "margin": 1.0}, "margin", "unknown key for shape triangle"),
])
def test_triangle_checks_its_points(params, where, what):
    arc = _flow({"observe": "x", "shape": "triangle", **params})
    err = error_of(_REG_BASE.format(obs=_flow({"signal": "s/x"}), arc=arc))
    assert err.where == f"components.c.penalties[0].{where}"
    assert err.what == what


def test_spec_fit_places_a_triangle_on_the_observed_range():
    from robconf.scoring.spec_fit import fit_spec

    text = ("task: t\nt_step: 0.1\ntau: 0.1\nobservations: {x: {signal: s/x}}\ncomponents:\n  c:\n"
            "    rewards: [{observe: x, shape: triangle, left: 0.0, peak: 1.0, right: 2.0}]\n"
            "    penalties: [{observe: x, shape: triangle, left: 5.0, peak: 6.0, right: 7.0}]\n")
    spec = read_spec(text)
    t = np.arange(0, 10.05, 0.1)
    x = np.linspace(10.0, 20.0, len(t))  # uniform: percentiles 0 and 100 are 10 and 20, median 15
    from roles_helpers import log_of

    fit = fit_spec(spec, log_of({"s/x": (t, x)}), percentiles=(0.0, 100.0))
    rows = {r["where"]: r for r in fit.arcs}
    assert rows["components.c.rewards[0]"]["new"] == {"left": 10.0, "peak": 15.0, "right": 20.0}
    # the penalty was written above the median's side? 6 < 15: below the range, just outside it
    assert rows["components.c.penalties[0]"]["new"] == {"left": 0.0, "peak": 5.0, "right": 10.0}
    assert fit.spec.components["c"].rewards[0].params() == {"left": 10.0, "peak": 15.0, "right": 20.0}
