"""`spec check` warnings (docs/method.md §13): components that cannot cause a take-over, critical
signals nothing watches, thresholds outside what the logs show."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from roles_helpers import log_of

from robconf.scoring.confidence import confidence_from_phi
from robconf.scoring.spec import read_spec
from robconf.scoring.spec_check import check_spec, floor_confidence

DATA = Path(__file__).parent / "data" / "specs"

SPEC = """\
task: t
t_step: 0.1
tau: 0.02
observations:
  x: {signal: s/x}
  y: {signal: s/y}
  y_age: {signal: s/y, op: age}
components:
  a: {weight: 1.0, penalties: [{observe: x, shape: linear, zero: 5.0, full: 9.0}]}
  b: {weight: 3.0, penalties: [{observe: x, shape: linear, zero: 5.0, full: 9.0}],
      rewards: [{observe: x, shape: linear, zero: 5.0, full: 1.0, max: 0.005}]}
  safe:
    critical: true
    penalties: [{observe: y, shape: linear, zero: 0.5, full: 0.2}, {observe: y_age, shape: linear, zero: 2, full: 3}]
confidence: {c_min: 0.2}
roles: {c_thresh: 0.6}
"""


def test_floor_confidence_is_the_confidence_formula_with_one_component_at_zero():
    spec = read_spec(SPEC)
    names = list(spec.components)
    critical = np.array([spec.components[n].critical for n in names])
    weights = np.array([spec.components[n].weight for n in names])
    for j, name in enumerate(names):
        phi = np.ones((1, len(names)))
        phi[0, j] = 0.0
        ref = float(confidence_from_phi(phi, critical, weights, 0.2)[0])
        assert floor_confidence(spec, name) == pytest.approx(ref, abs=1e-12)
    # by hand: a holds 1/4 of the non-critical weight, b 3/4
    assert floor_confidence(spec, "a") == pytest.approx(0.2 + 0.8 * 0.75)
    assert floor_confidence(spec, "b") == pytest.approx(0.2 + 0.8 * 0.25)
    assert floor_confidence(spec, "safe") == 0.0


def test_warns_about_the_component_that_cannot_bring_c_below_the_threshold_only():
    warnings = check_spec(read_spec(SPEC))
    kinds = [(w.kind, w.where) for w in warnings]
    assert ("no-takeover", "components.a") in kinds  # 0.8 >= 0.6
    assert ("no-takeover", "components.b") not in kinds  # 0.4 < 0.6
    assert not any(w.kind == "unwatched" for w in warnings)  # s/y has an age penalty in a critical component
    assert "0.800" in next(w.message for w in warnings if w.where == "components.a")


def test_warns_about_a_critical_signal_with_no_health_watch():
    text = SPEC.replace(", {observe: y_age, shape: linear, zero: 2, full: 3}", "")
    warnings = check_spec(read_spec(text))
    unwatched = [w for w in warnings if w.kind == "unwatched"]
    assert [w.where for w in unwatched] == ["components.safe"] and "s/y" in unwatched[0].message
    # an age arc in a non-critical component does not watch a critical signal
    moved = text.replace("  a: {weight: 1.0, penalties: [",
                         "  a: {weight: 1.0, penalties: [{observe: y_age, shape: linear, zero: 2, full: 3}, ")
    assert any(w.kind == "unwatched" for w in check_spec(read_spec(moved)))
    # health.penalize: critical watches every signal of a critical component
    penalized = text + "health: {penalize: critical}\n"
    assert not any(w.kind == "unwatched" for w in check_spec(read_spec(penalized)))


def test_thresholds_outside_the_logs_range():
    spec = read_spec(SPEC)
    t = np.round(np.arange(100) * 0.1, 10)
    rng = np.random.default_rng(0)
    logs = [log_of({"s/x": (t, rng.uniform(0.0, 0.9, 100)), "s/y": (t, rng.uniform(0.6, 1.0, 100))})
            for _ in range(2)]
    warnings = {(w.kind, w.where) for w in check_spec(spec, logs)}
    # x never reaches 5: both penalties on it never act; b's reward (full below 1) is always full
    assert ("never-acts", "components.a.penalties[0]") in warnings
    assert ("never-acts", "components.b.penalties[0]") in warnings
    assert ("always-full", "components.b.rewards[0]") in warnings
    assert ("never-acts", "components.safe.penalties[0]") in warnings  # y stays above 0.5
    assert not any(w[1] == "components.safe.penalties[1]" for w in warnings)  # sensor health is left out
    # a log that reaches the thresholds silences them
    x = np.linspace(0.0, 10.0, 100)
    wide = log_of({"s/x": (t, x), "s/y": (t, np.linspace(0.0, 1.0, 100))})
    warnings = {(w.kind, w.where) for w in check_spec(spec, [wide])}
    assert not any(k in ("never-acts", "always-full") for k, _ in warnings)


def test_cli_warns_on_the_shipped_02_anbot_config(cli):
    """The anbot config shipped in 0.2 (kept in tests/data/specs): three equal weights and c_min 0.3
    leave C at 0.767 with any one non-critical component at its floor, above c_thresh 0.6, and its
    critical manipulability signal has no health watch."""
    res = cli("spec", "check", DATA / "anbot-0.2.yaml")
    assert res.exit_code == 0, res.output
    assert "valid task spec" in res.stdout
    lines = [line for line in res.stderr.splitlines() if line.startswith("warning: ")]
    assert len(lines) == 4, res.stderr
    for name in ("operator_force", "blasting_angle", "path_variation"):
        assert any(f"components.{name}:" in line and "0.767" in line and "c_thresh 0.6" in line for line in lines)
    assert any("robot/manipulability has no health watch" in line for line in lines)
    assert not any("robot/operator_force has no health watch" in line for line in lines)  # its age arc watches it
    res = cli("spec", "check", DATA / "anbot-0.2.yaml", "--json")
    info = json.loads(res.stdout)
    assert sorted(w["kind"] for w in info["warnings"]) == ["no-takeover"] * 3 + ["unwatched"]


def test_cli_with_logs_names_thresholds_outside_their_range(cli, tmp_path):
    spec = tmp_path / "s.yaml"
    spec.write_text(SPEC)
    t = np.round(np.arange(100) * 0.1, 10)
    paths = []
    for i in range(2):
        paths.append(tmp_path / f"n{i}.h5")
        log_of({"s/x": (t, np.full(100, 0.5 + i)), "s/y": (t, np.linspace(0.6, 1.0, 100))}).save(paths[-1])
    res = cli("spec", "check", spec, "--log", paths[0], "--log", paths[1])
    assert res.exit_code == 0, res.output
    assert "each of 2 logs" in res.stdout
    line = next(x for x in res.stderr.splitlines() if "components.a.penalties[0]" in x)
    assert "x 0.5 to 1.5 over 200 steps of 2 logs" in line and "never acts" in line
