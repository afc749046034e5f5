"""robconf.scoring.online: fed sample by sample it gives the offline /confidence and /roles."""

from __future__ import annotations

import io
import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from roles_helpers import log_of

from robconf import role_change as roles
from robconf.exceptions import DataError, UsageError
from robconf.scoring import confidence, flows
from robconf.scoring.online import OnlineObservations, OnlineRoles, OnlineScorer, iter_samples, run_stream
from robconf.scoring.spec import read_spec

SPEC_TEXT = """
task: online-test
t_step: {t_step}
tau: 0.05
observations:
  x:      {{signal: a/x}}
  x_rate: {{signal: a/x, op: rate}}
  speed:  {{signal: a/v, op: norm}}
  dev:    {{signal: b/y, op: deviation, expected: 0.5}}
  dist:   {{signal: a/v, op: distance_to_path, path: [[0, 0], [1, 0], [1, 1]]}}
  active: {{signal: b/on}}
  held:   {{signal: a/s, op: age}}
  v_age:  {{signal: a/v, op: age, tol: 0.05}}
components:
  level:
    critical: {critical}
    initial: {initial}
    enabled_when: "active > 0.5"
    penalties:
      - {{observe: x, shape: linear, zero: {zero}, full: {full}}}
      - {{observe: x_rate, shape: step, at: 2.0, when: "x < 0.8"}}
    rewards:
      - {{observe: x, shape: linear, zero: {zero}, full: 1.0, max: 0.02}}
  motion:
    weight: 2.0
    penalties:
      - {{observe: speed, shape: sigmoid, mid: 1.0, width: 0.2}}
    rewards:
      - {{observe: dist, shape: gaussian, center: 0.0, sigma: 0.3, max: 0.01}}
  steady:
    weight: 1.0
    penalties:
      - {{observe: dev, shape: band, low: 0.0, high: 0.2, margin: 0.3}}
      - {{observe: held, shape: linear, zero: 0.3, full: 1.0}}
      - {{observe: v_age, shape: step, at: 0.2, max: 0.01}}
    rewards:
      - {{observe: dev, shape: constant, max: 0.005}}
confidence: {{c_min: {c_min}}}
roles: {{t_horizon: {t_h}, c_thresh: {c_thresh}, hysteresis: {hyst}, min_dwell: {dwell}}}
"""


def make_spec(t_step=0.1, critical="true", initial=1.0, zero=0.4, full=0.1, c_min=0.2, t_h=1.0, c_thresh=0.55,
              hyst=0.0, dwell=0.0):
    return read_spec(SPEC_TEXT.format(t_step=t_step, critical=critical, initial=initial, zero=zero, full=full,
                                      c_min=c_min, t_h=t_h, c_thresh=c_thresh, hyst=hyst, dwell=dwell))


def make_log(seed: int, duration: float, rate_a: float, rate_b: float, off_a: float, off_b: float, nan_frac: float):
    """A log in memory: two streams at different rates and starts; random walks with dropouts."""
    rng = np.random.default_rng(seed)
    ta = off_a + np.arange(0, duration, 1 / rate_a)
    tb = off_b + np.arange(0, duration, 1 / rate_b)
    x = np.clip(0.6 + np.cumsum(rng.normal(0, 0.05, len(ta))), -0.5, 1.5)
    v = np.cumsum(rng.normal(0, 0.05, (len(ta), 2)), axis=0)
    y = 0.5 + np.cumsum(rng.normal(0, 0.04, len(tb)))
    on = (np.sin(tb * 0.7 + seed) > -0.3).astype(float)
    for arr in (x, y):
        arr[rng.random(len(arr)) < nan_frac] = np.nan
    v[rng.random(len(v)) < nan_frac] = np.nan
    held = np.round(x * 3) / 3  # a coarse copy of x: it holds for a while, NaN runs included
    return log_of({"a/x": (ta, x), "a/v": (ta, v), "a/s": (ta, held), "b/y": (tb, y), "b/on": (tb, on)})


def feed(scorer: OnlineScorer, log) -> list:
    out = []
    for t, sample in iter_samples(log, scorer.observer.signals):
        out += scorer.update(t, sample)
    return out + scorer.finish()


def offline(spec, log, **overrides):
    res = confidence.compute_confidence(spec, log)
    params = roles.role_params(spec.roles, spec.t_step, **overrides)
    return res, roles.compute_roles(res.time, res.C, params)


def as_arrays(steps, components):
    return {
        "time": np.array([s.time for s in steps]),
        "C": np.array([s.C for s in steps]),
        "phi": np.array([[s.phi[c] for c in components] for s in steps]).reshape(len(steps), len(components)),
        "loss": np.array([[s.loss[c] for c in components] for s in steps]).reshape(len(steps), len(components)),
        "omega": np.array([s.roles.omega for s in steps]),
        "C_mean": np.array([s.roles.C_mean for s in steps]),
        "C_rate": np.array([s.roles.C_rate for s in steps]),
        "C_accel": np.array([s.roles.C_accel for s in steps]),
        "leader": np.array([s.roles.leader for s in steps]),
    }


def assert_matches(on, off, rr):
    # /confidence: the same kernels on the same numbers. φ is bit for bit the offline φ (logs
    # under 512 steps, where confidence.advance_phi runs its plain recursion); C and loss go
    # through a matrix product whose rounding depends on the number of rows (1 online, K
    # offline), so they agree to a few units in the last place.
    np.testing.assert_array_equal(on["time"], off.time)
    np.testing.assert_array_equal(on["phi"], off.phi)
    np.testing.assert_array_equal(on["C"], off.C)
    np.testing.assert_array_equal(on["loss"], off.loss)
    # /roles: the window mean of C is a cumulative-sum difference offline and a plain sum of
    # the n_C values online (same formula, different rounding: ~1e-16 · K)
    for key in ("C_mean", "C_rate", "C_accel", "omega"):
        np.testing.assert_array_equal(np.isnan(on[key]), np.isnan(getattr(rr, key)))
        np.testing.assert_allclose(on[key], getattr(rr, key), rtol=0, atol=1e-9, equal_nan=True)
    np.testing.assert_array_equal(on["leader"], rr.leader)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 10_000),
    duration=st.floats(1.0, 12.0),
    rate_a=st.sampled_from([20.0, 50.0, 100.0, 33.0]),
    rate_b=st.sampled_from([10.0, 25.0, 100.0]),
    off_a=st.sampled_from([0.0, 0.013, 0.25]),
    off_b=st.sampled_from([0.0, 0.0305, 0.2]),
    nan_frac=st.sampled_from([0.0, 0.02, 0.2]),
    t_step=st.sampled_from([0.05, 0.1, 0.2]),
    critical=st.sampled_from(["true", "false"]),
    initial=st.sampled_from([0.0, 0.25, 0.7, 1.0]),
    c_min=st.sampled_from([0.0, 0.3]),
    c_thresh=st.sampled_from([0.15, 0.5, 0.62, 0.85]),
    hyst=st.sampled_from([0.0, 5.0]),
    dwell=st.sampled_from([0.0, 0.5]),
)
def test_sample_by_sample_equals_offline(seed, duration, rate_a, rate_b, off_a, off_b, nan_frac, t_step, critical,
                                         initial, c_min, c_thresh, hyst, dwell):
    spec = make_spec(t_step=t_step, critical=critical, initial=initial, c_min=c_min, t_h=4 * t_step,
                     c_thresh=c_thresh, hyst=hyst, dwell=dwell)
    log = make_log(seed, duration, rate_a, rate_b, off_a, off_b, nan_frac)
    off, rr = offline(spec, log)
    # a decision within rounding of the threshold could go either way; those cases say nothing
    finite = rr.omega[np.isfinite(rr.omega)]
    assume(np.all(np.abs(np.abs(finite) - hyst) > 1e-7))
    steps = feed(OnlineScorer(spec, loss=True), log)
    assert_matches(as_arrays(steps, off.components), off, rr)


def test_case_study_log_equals_offline(tmp_path):
    """A simulated role-change log, read from disk, replayed through the online scorer."""
    from robconf import read_log
    from robconf.io import write_log
    from robconf.simulation import simulate

    write_log(tmp_path / "rc.h5", simulate("role-change", seed=4, duration=40.0, operator="poor"))
    spec = read_spec("configs/role-change.yaml")
    with read_log(tmp_path / "rc.h5") as log:
        off, rr = offline(spec, log)
        steps = feed(OnlineScorer(spec, loss=True), log)
    assert len(steps) == len(off.time) > 100
    assert_matches(as_arrays(steps, off.components), off, rr)
    online_changes = [(s.time, s.leader) for s in steps if s.roles.changed]
    assert online_changes == [(float(rr.time[i]), int(rr.leader[i])) for i in rr.change_index]


def test_resample_mean_and_moving_windows_match_offline():
    """Windowed ops go through the same kernels; offline centres sums on the whole signal's
    mean, online on the buffer's, so values agree to rounding."""
    spec = read_spec("""
task: windows
t_step: 0.1
tau: 0.05
observations:
  m:  {signal: a/x, resample: mean}
  mm: {signal: a/x, op: moving_mean, window: 0.35}
  ms: {signal: b/y, op: moving_std, window: 1.0}
components:
  c:
    penalties: [{observe: ms, shape: linear, zero: 0.05, full: 0.5}]
    rewards: [{observe: mm, shape: linear, zero: 0.0, full: 1.0}, {observe: m, shape: step, at: 0.7}]
""")
    log = make_log(7, 20.0, 100.0, 25.0, 0.01, 0.13, 0.01)
    off, _ = offline(spec, log)
    obs = OnlineObservations(spec)
    got = []
    for t, sample in iter_samples(log, obs.signals):
        got += obs.update(t, sample)
    got += obs.finish()
    assert [s.time for s in got] == list(off.time)
    for name in ("m", "mm", "ms"):
        np.testing.assert_allclose([s.values[name] for s in got], off.observations.values[name], rtol=1e-9,
                                   atol=1e-12, equal_nan=True)


@settings(max_examples=60, deadline=None)
@given(
    C=st.lists(st.integers(0, 1024), min_size=1, max_size=120),
    n_c=st.integers(3, 12),
    c_thresh=st.sampled_from([0.3, 0.5, 0.71]),
    hyst=st.sampled_from([0.0, 3.0, 40.0]),
    dwell=st.sampled_from([0.0, 0.3, 1.0]),
)
def test_online_roles_exactly_offline(C, n_c, c_thresh, hyst, dwell):
    # dyadic confidences: window sums are exact both ways, so every value is bit-identical
    C = np.array(C, dtype=float) / 1024
    params = roles.RoleParams(t_step=0.125, t_horizon=n_c * 0.125, c_thresh=c_thresh, hysteresis=hyst, min_dwell=dwell)
    time = np.arange(len(C)) * 0.125
    rr = roles.compute_roles(time, C, params)
    online = OnlineRoles(params)
    got = [online.step(t, c) for t, c in zip(time, C)]
    for key in ("C_mean", "C_rate", "C_accel", "omega1", "omega2", "omega3", "omega"):
        np.testing.assert_array_equal([getattr(g, key) for g in got], getattr(rr, key))
    np.testing.assert_array_equal([g.leader for g in got], rr.leader)
    assert [t for t, _, _ in online.changes] == list(rr.change_time)


def test_step_api_and_errors():
    spec = make_spec()
    scorer = OnlineScorer(spec, roles=False)
    values = {"x": 0.9, "x_rate": 0.0, "speed": 0.1, "dev": 0.1, "dist": 0.0, "active": 1.0,
              "held": 0.0, "v_age": 0.0}
    first = scorer.step(values)
    assert first.phi == {"level": 1.0, "motion": 1.0, "steady": 1.0} and first.roles is None
    # hand-computed second step: level gets reward 0.02·(0.9−0.4)/(1−0.4) (already at 1: stays 1);
    # motion loses sigmoid(0.1) = 0.05/(1+e^{4.5}) and gains 0.01 (gaussian at 0): stays 1;
    # steady: band 0 inside, constant reward: stays 1
    second = scorer.step({**values, "speed": 3.0, "dist": 1.0})
    pen = 0.05 / (1 + math.exp(-(3.0 - 1.0) / 0.2))
    rew = 0.01 * math.exp(-0.5 * (1.0 / 0.3) ** 2)
    assert second.phi["motion"] == pytest.approx(1.0 - pen + rew, abs=1e-15)
    assert second.C == pytest.approx(1.0 * (0.2 + 0.8 * (2 * (1 - pen + rew) + 1) / 3), abs=1e-15)
    third = scorer.step({**values, "x": None})
    assert "level.penalties[0]" in third.dropouts and scorer.dropout_counts["level.rewards[0]"] == 1
    with pytest.raises(UsageError, match="missing observation"):
        scorer.step({"x": 1.0})
    feeder = OnlineScorer(spec)
    feeder.update(1.0, {"a/x": 0.5})
    for t in (0.5, 1.0):
        with pytest.raises(DataError, match="not after its previous"):
            feeder.update(t, {"a/x": 0.5})
    with pytest.raises(DataError, match="not a number"):
        feeder.update(2.0, {"b/y": "high"})
    feeder.update(1.0, {"a/v": [0.0, 0.0]})
    with pytest.raises(DataError, match="shape"):
        feeder.update(2.0, {"a/v": [0.0, 0.0, 1.0]})


def test_steps_wait_for_every_signal_unless_max_delay():
    spec = make_spec(t_step=0.1)
    scorer = OnlineScorer(spec)
    assert scorer.update(0.0, {"a/x": 0.5, "a/s": 0.5, "a/v": [0, 0]}) == []
    assert scorer.update(0.5, {"a/x": 0.5, "a/s": 0.5, "a/v": [0, 0]}) == []   # b not seen yet: no grid
    assert scorer.update(0.55, {"b/y": 0.5, "b/on": 1}) == []       # t_0 = 0.55
    assert scorer.update(0.8, {"a/x": 0.6, "a/s": 0.5, "a/v": [0, 0]}) == []    # b has not moved past t_0
    out = scorer.update(0.95, {"b/y": 0.5, "b/on": 1})              # every signal past 0.55 .. 0.75
    assert [s.k for s in out] == [0, 1, 2] and out[0].time == 0.55
    assert [s.observations["x"] for s in out] == [0.5, 0.5, 0.5]
    assert math.isnan(out[0].observations["x_rate"]) and out[2].observations["x_rate"] == 0.0
    out = scorer.update(0.9, {"a/x": 0.6, "a/s": 0.5, "a/v": [0, 0]})          # a past 0.85 too; x = 0.6 there
    assert [s.k for s in out] == [3] and out[0].observations["x_rate"] == pytest.approx(1.0)
    # a dead signal stalls the default scorer; max_delay lets the others carry on
    patient, hasty = OnlineScorer(spec), OnlineScorer(spec, max_delay=0.25)
    for sc in (patient, hasty):
        sc.update(0.0, {"a/x": 0.5, "a/s": 0.5, "a/v": [0, 0], "b/y": 0.5, "b/on": 1})
    for i in range(1, 11):
        patient_out = patient.update(i * 0.1, {"a/x": 0.5, "a/s": 0.5, "a/v": [0, 0]})
        hasty.update(i * 0.1, {"a/x": 0.5, "a/s": 0.5, "a/v": [0, 0]})
        assert patient_out == []
    assert hasty.k == 8  # steps t_k < 1.0 − 0.25
    with pytest.raises(DataError, match="was computed"):
        hasty.update(0.3, {"b/y": 0.5})
    with pytest.raises(UsageError, match="max_delay"):
        OnlineScorer(spec, max_delay=-1)


def _stream_lines(log, signals_used):
    lines = []
    for t, sample in iter_samples(log, signals_used):
        obj = {"t": t}
        for k, v in sample.items():
            v = np.asarray(v)
            obj[k] = [None if np.isnan(e) else float(e) for e in v] if v.ndim else (None if np.isnan(v) else float(v))
        lines.append(json.dumps(obj))
    return lines


def test_run_stream_skips_bad_lines_and_matches_offline():
    spec = make_spec()
    log = make_log(3, 4.0, 50.0, 25.0, 0.0, 0.02, 0.05)
    good = _stream_lines(log, OnlineObservations(spec).signals)
    bad = ["{not json", "[1, 2]", '{"a/x": 1.0}', '{"t": "soon", "a/x": 1}', '{"t": -5.0, "a/x": 1}',
           '{"t": 1e999}', '{"t": 2.0, "b/y": {"v": 1}}']
    mixed = good[:40] + bad[:5] + ["", "   "] + good[40:60] + bad[5:] + good[60:]
    out, err = io.StringIO(), io.StringIO()
    counts = run_stream(spec, iter(line + "\n" for line in mixed), out, err)
    messages = err.getvalue().splitlines()
    assert counts["skipped"] == len(bad) == len(messages)
    assert all(m.startswith("warning: line ") and m.endswith("; skipped") for m in messages)
    assert messages[0].startswith("warning: line 41: not valid JSON")
    assert "expected a JSON object" in messages[1] and 'no "t"' in messages[2]
    assert "finite number" in messages[3] and "not after its previous" in messages[4]
    rows = [json.loads(line) for line in out.getvalue().splitlines()]
    off, rr = offline(spec, log)
    assert [r["k"] for r in rows] == list(range(len(off.time)))
    np.testing.assert_array_equal([r["C"] for r in rows], off.C)
    np.testing.assert_array_equal([r["leader"] for r in rows], rr.leader)
    assert set(rows[-1]) >= {"t", "C", "phi", "loss", "omega", "omega1", "C_mean", "leader", "change"}
    assert rows[0]["omega"] is None  # NaN (window not full) is JSON null


def test_replay_equals_the_groups_score_and_roles_write(cli, tmp_path):
    """The /confidence and /roles groups written by the commands, against the online replay."""
    from robconf import read_log
    from robconf.io import write_log
    from robconf.simulation import simulate

    write_log(tmp_path / "rc.h5", simulate("role-change", seed=8, duration=30.0, rate=50.0, operator="poor"))
    task = "configs/role-change.yaml"
    assert cli("score", tmp_path / "rc.h5", "--task", task, "-o", tmp_path / "s.h5", "-q").exit_code == 0
    assert cli("roles", tmp_path / "s.h5", "-o", tmp_path / "r.h5", "-q").exit_code == 0
    with read_log(tmp_path / "r.h5") as log:
        conf = log.group("/confidence").datasets
        rol = log.group("/roles").datasets
        changes = log.table("/roles/changes")
        steps = feed(OnlineScorer(read_spec(task), loss=True), log)
    on = as_arrays(steps, list(read_spec(task).components))
    np.testing.assert_array_equal(on["time"], conf["time"])
    np.testing.assert_array_equal(on["phi"], conf["phi"])
    np.testing.assert_array_equal(on["C"], conf["C"])
    np.testing.assert_array_equal(on["loss"], conf["loss"])
    np.testing.assert_allclose(on["omega"], rol["omega"], rtol=0, atol=1e-9, equal_nan=True)
    np.testing.assert_array_equal(on["leader"], rol["leader"])
    assert [s.time for s in steps if s.roles.changed] == list(changes["time"])
    assert [("robot" if s.leader else "human") for s in steps if s.roles.changed] == list(changes["to"])


# --------------------------------------------------------------------------- float kernels == array kernels
# The online step runs the offline formulas on Python floats; each must give the array value bit for bit.
from registry_cases import draw_shape_params  # noqa: E402

from robconf.scoring.conditions import parse_condition  # noqa: E402
from robconf.scoring.shapes import SHAPES, bind_shape  # noqa: E402

_EDGE_X = [math.nan, -math.inf, math.inf, -1e300, 1e300, 0.0, -0.0, 1e-300]
_finite = st.floats(-50, 50, allow_nan=False)
_nonzero = _finite.filter(lambda v: abs(v) > 1e-6)


@st.composite
def _shape_case(draw):
    # every registered shape (a new shape class is covered without editing this test)
    shape = draw(st.sampled_from(list(SHAPES)))
    params = draw_shape_params(draw, shape, _finite)
    x = draw(st.lists(st.one_of(_finite, st.sampled_from(_EDGE_X)), min_size=1, max_size=30))
    return shape, draw(st.floats(1e-4, 1.0)), params, x


@settings(max_examples=300, deadline=None)
@given(_shape_case())
def test_bound_shape_on_a_float_equals_the_array_value(case):
    shape, m, params, x = case
    amount = bind_shape(shape, m, params)
    arr = amount(np.array(x))
    one = [amount(float(v)) for v in x]
    assert all(type(v) is float for v in one)
    np.testing.assert_array_equal(np.array(one), arr)  # NaN where x is NaN, identical elsewhere


_CONDITIONS = ["a < 0.5", "a >= b", "a != b", "a == 0.25", "not a", "-a > -0.5", "0 < a <= b < 0.9",
               "a > 0.5 and not (b < 0.2) or a != 0.1", "(a < b) == 1", "not (a > b) and (b or a)", "1", "0 > 1"]


@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(st.sampled_from([math.nan, 0.0, 0.1, 0.25, 0.5, 1.0]) | st.floats(-1, 2),
                          st.sampled_from([math.nan, 0.0, 0.2, 0.25, 0.9]) | st.floats(-1, 2)),
                min_size=1, max_size=20))
def test_compiled_condition_on_floats_equals_the_array_evaluation(rows):
    a = np.array([r[0] for r in rows])
    b = np.array([r[1] for r in rows])
    for text in _CONDITIONS:
        cond = parse_condition(text)
        arr = cond.evaluate({"a": a, "b": b}, len(rows))
        one = [cond.evaluate_step({"a": float(x), "b": float(y)}) for x, y in rows]
        assert all(type(v) is bool for v in one), text
        np.testing.assert_array_equal(one, arr, err_msg=text)


def test_compiled_condition_pickles():
    import pickle

    cond = parse_condition("a < 0.5 and not b")
    again = pickle.loads(pickle.dumps(cond))
    assert again == cond and again.evaluate_step({"a": 0.1, "b": 0.0}) is True


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**31 - 1), st.booleans(), st.sampled_from([0.0, 0.2, 0.35]), st.floats(0, 1))
def test_flow_plan_step_equals_arc_flows_and_confidence_step_equals_offline(seed, critical, c_min, p_nan):
    spec = make_spec(critical="true" if critical else "false", c_min=c_min)
    rng = np.random.default_rng(seed)
    n = 40
    values = {name: rng.uniform(-0.5, 2.5, n) for name in spec.observations}
    values["active"] = (rng.random(n) < 0.7).astype(float)
    for name in values:
        values[name][rng.random(n) < p_nan * 0.3] = np.nan
    plan = flows.flow_plan(spec)
    planned = flows.arc_flows(plan, values)
    np.testing.assert_array_equal(flows.arc_flows(spec, values).inflow, planned.inflow)
    initial, crit, weights = confidence._spec_vectors(spec)
    cw = confidence.confidence_weights(crit, weights, c_min)
    phi = [float(v) for v in initial]
    phis, Cs, losses = [], [], []
    for k in range(n):
        inflow, outflow, enabled, dropped = plan.step({name: float(v[k]) for name, v in values.items()})
        np.testing.assert_array_equal(inflow, planned.inflow[k])
        np.testing.assert_array_equal(outflow, planned.outflow[k])
        np.testing.assert_array_equal(enabled, planned.enabled[k])
        assert dropped == [key for key, miss in planned.dropouts.items() if miss[k]]
        phi = [confidence.phi_step(p, i, o, e) for p, i, o, e in zip(phi, inflow, outflow, enabled)]
        C, loss = confidence.confidence_step(phi, cw, loss=True)
        phis.append(phi)
        Cs.append(C)
        losses.append(loss)
    phi_off = confidence.advance_phi(initial, planned.inflow, planned.outflow, planned.enabled)
    np.testing.assert_array_equal(phis, phi_off)
    C_off = confidence.confidence_from_phi(phi_off, crit, weights, c_min)
    np.testing.assert_array_equal(Cs, C_off)
    np.testing.assert_array_equal(losses, confidence.loss_from_phi(phi_off, crit, weights, c_min, C_off))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(0, 1) | st.just(math.nan), min_size=1, max_size=60), st.integers(3, 12))
def test_window_state_and_float_omega_match_the_array_kernels(C, n_c):
    p = roles.RoleParams(t_step=0.1, t_horizon=n_c * 0.1, c_thresh=0.4)
    assert p.n_c == n_c
    m, r, a = roles.window_means(np.array(C), n_c, 0.1)
    state = roles.WindowState(n_c, 0.1)
    got = np.array([state.push(float(c)) for c in C]).reshape(len(C), 3)
    for col, off in zip(got.T, (m, r, a)):
        np.testing.assert_array_equal(np.isnan(col), np.isnan(off))
    np.testing.assert_array_equal(got[:, 1], r)  # the telescoped rate and acceleration: same formula, same values
    np.testing.assert_array_equal(got[:, 2], a)
    np.testing.assert_allclose(got[:, 0], m, rtol=0, atol=1e-12, equal_nan=True)  # sum vs cumulative-sum difference
    arr = roles.omega_terms(got[:, 0], got[:, 1], got[:, 2], p)
    one = np.array([roles.omega_terms(float(x), float(y), float(z), p) for x, y, z in got]).reshape(len(C), 4)
    for col, off in zip(one.T, arr):
        np.testing.assert_array_equal(col, off)


def test_step_does_not_read_the_spec_after_construction():
    # the per-step path uses the compiled plan only: a spec swapped out under the scorer changes nothing
    spec = make_spec()
    scorer = OnlineScorer(spec, loss=True)
    ref = OnlineScorer(make_spec(), loss=True)
    scorer.spec = None
    values = {"x": 0.3, "x_rate": 2.5, "speed": 1.1, "dev": 0.4, "dist": 0.1, "active": 1.0, "held": 1.5,
              "v_age": 0.1}
    for k in range(5):
        a, b = scorer.step(values, k * 0.1), ref.step(values, k * 0.1)
        assert (a.C, a.phi, a.loss, a.dropouts) == (b.C, b.phi, b.loss, b.dropouts)


def test_vector_samples_none_is_nan_and_bad_elements_are_refused():
    spec = make_spec()
    obs = OnlineObservations(spec)
    obs.update(0.0, {"a/v": [None, 0.5]})
    t, v = obs._buf["a/v"].arrays()
    assert math.isnan(v[0, 0]) and v[0, 1] == 0.5
    obs.update(0.1, {"a/v": np.array([0.25, 0.75])})
    assert obs._buf["a/v"].arrays()[1][1].tolist() == [0.25, 0.75]
    for bad in (["x", 1.0], [[1.0], 2.0], [{"a": 1}, 0.0]):
        with pytest.raises(DataError, match="not a number|shape"):
            obs.update(0.2, {"a/v": bad})
    assert len(obs._buf["a/v"].arrays()[0]) == 2  # nothing ingested from a refused sample


# --------------------------------------------------------------------------- every registered op
# Iterates the op registry: a new op class is covered here without editing this file.
import yaml  # noqa: E402

from robconf.scoring.observations import compute_observations  # noqa: E402
from robconf.scoring.ops import OPS  # noqa: E402


def _op_cases():
    for name, op in OPS.items():
        for resample in (["latest", "mean"] if op.resample and name != "age" else [None]):
            yield pytest.param(name, resample, id=f"{name}-{resample or 'raw'}")


@pytest.mark.parametrize("name, resample", list(_op_cases()))
@pytest.mark.parametrize("seed", [3, 11])
def test_every_registered_op_online_equals_offline(name, resample, seed):
    """Each op of the registry, its example parameters, fed sample by sample: the offline values.

    Ops on the grid values run the same kernel on the same numbers: bit for bit. Ops over raw
    sample windows centre their sums on the buffer instead of the whole signal: to rounding."""
    op = OPS[name]
    signal = "a/v" if op.element in ("vector", "points") else "a/x"
    obs = {"signal": signal, "op": name, **op.example}
    if resample is not None:
        obs["resample"] = resample
    text = yaml.safe_dump({"task": "op", "t_step": 0.1, "tau": 0.05, "observations": {"o": obs},
                           "components": {"c": {"penalties": [{"observe": "o", "shape": "constant"}]}}})
    spec = read_spec(text)
    log = make_log(seed, 6.0, 50.0, 20.0, 0.013, 0.03, 0.05)
    off = compute_observations(spec, log).values["o"]
    observer = OnlineObservations(spec)
    got = []
    for t, sample in iter_samples(log, observer.signals):
        got += observer.update(t, sample)
    got += observer.finish()
    on = np.array([s.values["o"] for s in got])
    assert len(on) == len(off) > 50
    if op.lookback(op.example) > 0:
        np.testing.assert_allclose(on, off, rtol=1e-9, atol=1e-12, equal_nan=True)
    else:
        np.testing.assert_array_equal(on, off)
