"""Sensor health (docs/method.md §4.1, issue 16): the ``age`` op, ``/confidence/health``, the stale warning,
simulated sensor faults, frozen/stuck signals in validate/inspect, and operators with lapses."""

from __future__ import annotations

import json
import logging

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from roles_helpers import log_of

import robconf
from robconf.exceptions import SpecError, UsageError
from robconf.scoring.observations import compute_observations
from robconf.scoring.online import OnlineScorer, iter_samples, run_stream
from robconf.scoring.spec import read_spec
from robconf.simulation import simulate

#: the force signal each scenario's bundled config watches with an age penalty
FORCE = {"anbot-blasting": "robot/operator_force", "smart-hoist": "handle/force", "teleop": "arm/contact_force",
         "role-change": "robot/operator_force"}
AGE_SPEC = """
task: age
t_step: {t_step}
tau: 0.1
observations:
  a: {{signal: s/x, op: age{tol}}}
components:
  c: {{penalties: [{{observe: a, shape: linear, zero: 1.0, full: 2.0}}]}}
roles: {{t_horizon: 4.0}}
"""


def age_of(t, x, t_step=1.0, tol=0.0):
    spec = read_spec(AGE_SPEC.format(t_step=t_step, tol=f", tol: {tol}" if tol else ""))
    obs = compute_observations(spec, log_of({"s/x": (np.asarray(t, float), np.asarray(x, float))}))
    return obs.time, obs.values["a"], obs.stale


# --------------------------------------------------------------------------- the age op
def test_age_hand_computed():
    t = np.arange(10.0)
    x = [1, 1, 2, 2, 2, np.nan, np.nan, 3, 3, 3.05]
    grid, age, _ = age_of(t, x)
    # changes at 0 (the first sample), 2, 5 (to NaN), 7 and 9; NaN runs do not change the signal
    np.testing.assert_array_equal(age, [0, 1, 0, 1, 2, 0, 1, 0, 1, 0])
    # with tol 0.1 the step of 0.05 at t = 9 is no change
    np.testing.assert_array_equal(age_of(t, x, tol=0.1)[1], [0, 1, 0, 1, 2, 0, 1, 0, 1, 2])
    # a deadband: steps of 0.3 under tol 0.5 add up to a change every second step
    _, age, _ = age_of(t, 0.3 * t, tol=0.5)
    np.testing.assert_array_equal(age, [0, 1, 0, 1, 0, 1, 0, 1, 0, 1])
    # between samples the age grows with the grid time (latest sample at or before t_k)
    grid, age, _ = age_of([0.0, 1.0, 3.0], [5.0, 6.0, 6.0], t_step=0.5)
    np.testing.assert_array_equal(age, [0, 0.5, 0, 0.5, 1.0, 1.5, 2.0])


def test_age_of_a_vector_needs_every_element_unchanged():
    t = np.arange(6.0)
    v = np.array([[0, 0], [0, 0], [0, 1], [0, 1], [0, 1], [2, 1]], dtype=float)
    spec = read_spec(AGE_SPEC.format(t_step=1.0, tol=""))
    obs = compute_observations(spec, log_of({"s/x": (t, v)}))
    np.testing.assert_array_equal(obs.values["a"], [0, 1, 0, 1, 2, 0])


def _reference_age(t, x, grid, tol):
    """The plain per-step rule: walk the samples up to the latest one at or before t_k."""
    out = []
    for tk in grid:
        last = max(i for i in range(len(t)) if t[i] <= tk)
        ref, t_ref = x[0], t[0]
        for i in range(1, last + 1):
            nan_x, nan_r = x[i] != x[i], ref != ref
            if nan_x != nan_r or (not nan_x and abs(x[i] - ref) > tol):
                ref, t_ref = x[i], t[i]
        out.append(tk - t_ref)
    return np.array(out)


@settings(max_examples=60, deadline=None)
@given(
    steps=st.lists(st.sampled_from([0.0, 0.25, 1.0, np.nan]), min_size=2, max_size=60),
    gaps=st.lists(st.sampled_from([0.05, 0.1, 0.3]), min_size=60, max_size=60),
    tol=st.sampled_from([0.0, 0.2, 0.5]),
    t_step=st.sampled_from([0.1, 0.25]),
)
def test_age_equals_the_plain_rule(steps, gaps, tol, t_step):
    x = np.cumsum(np.nan_to_num(steps)) * 0.5
    x[np.isnan(steps)] = np.nan
    if np.isnan(x[0]):
        x[0] = 0.0
    t = np.cumsum(gaps[: len(x)])
    grid, age, _ = age_of(t, x, t_step=t_step, tol=tol)
    np.testing.assert_array_equal(age, _reference_age(t, x, grid, tol))


def test_age_spec_errors():
    base = "task: t\nt_step: 0.1\ntau: 0.1\nobservations:\n  a: {signal: s/x, op: age%s}\n" \
           "components:\n  c: {penalties: [{observe: a, shape: linear, zero: 1, full: 2}]}\n"
    for extra, where in ((", resample: mean", "observations.a.resample"), (", tol: -1", "observations.a.tol"),
                         (", window: 1", "observations.a.window")):
        with pytest.raises(SpecError) as err:
            read_spec(base % extra)
        assert err.value.where == where
    with pytest.raises(SpecError) as err:
        read_spec("task: t\nt_step: 0.1\ntau: 0.1\nobservations:\n  a: {signal: s/x, tol: 0.1}\n"
                  "components:\n  c: {penalties: [{observe: a, shape: linear, zero: 1, full: 2}]}\n")
    assert err.value.where == "observations.a.tol"
    for health, where in (("{stale_after: 0}", "health.stale_after"), ("{ignore: [s/y]}", "health.ignore[0]"),
                          ("{stale: 1}", "health.stale")):
        with pytest.raises(SpecError) as err:
            read_spec(base % "" + f"health: {health}\n")
        assert err.value.where == where


# --------------------------------------------------------------------------- /confidence/health
def test_health_table_quality_and_warning(caplog, tmp_path):
    spec = read_spec("""
task: t
t_step: 0.5
tau: 0.1
observations:
  x: {signal: s/x}
  pressed: {signal: s/button}
components:
  c: {penalties: [{observe: x, shape: linear, zero: 5, full: 6}], rewards: [{observe: pressed, shape: constant}]}
health: {stale_after: 1.5, ignore: [s/button]}
""")
    t = np.arange(0, 10.01, 0.5)
    x = np.sin(t)
    x[(t >= 2) & (t <= 5)] = x[3]  # 1.5 s .. 5 s unchanged: 3.5 s stale
    x[t >= 8.5] = np.nan  # 8.5 .. 10 NaN: exactly 1.5 s, not longer, so not stale
    with caplog.at_level(logging.WARNING, logger="robconf"):
        res = robconf.score(log_of({"s/x": (t, x), "s/button": (t, np.zeros_like(t))}), spec)
    assert res.health["signal"].tolist() == ["s/x"]
    np.testing.assert_array_equal(np.c_[res.health["start"], res.health["end"]], [[1.5, 5.0]])
    # the arcs reading s/x: steps k >= 1 with t_k in [1.5, 5]: 1.5, 2, ..., 5 (8 steps of 0.5 s)
    q = res.quality
    assert dict(zip(q["observation"], q["stale_s"])) == {"x": 4.0, "pressed": 0.0}
    assert [r.message for r in caplog.records] == [
        "<memory>: signal s/x did not change for more than 1.5 s over 1.50-5.00 s (a frozen or stuck sensor?)"]
    out = tmp_path / "scored.h5"
    res.log.with_results(res).save(out)
    from robconf.io import open_log

    with open_log(out) as r:
        table = r.read_table("/confidence/health")
        assert list(table) == ["signal", "start", "end"] and list(table["signal"]) == ["s/x"]
        assert r.read_table("/confidence/quality")["stale_s"].tolist() == [4.0, 0.0]


# --------------------------------------------------------------------------- faults: the Done-when
def _score(data):
    log = robconf.Log.from_data(data)
    conf = robconf.score(log)
    return conf, robconf.roles(conf)


@pytest.mark.parametrize("scenario", list(FORCE))
def test_dead_force_sensor_warns_and_the_robot_takes_over(scenario, caplog):
    signal, start, end = FORCE[scenario], 10.0, 18.0
    conf, roles = _score(simulate(scenario, seed=5, duration=30.0))
    assert len(conf.health["signal"]) == 0 and len(roles.changes.to_frame()) == 0  # healthy: nothing
    stale_after, t_step = conf.spec.health.stale_after, conf.spec.t_step
    for kind in ("frozen", "stuck"):
        caplog.clear()
        with caplog.at_level(logging.WARNING, logger="robconf"):
            data = simulate(scenario, seed=5, duration=30.0, faults=[f"{kind}={signal}@{start}:{end}"])
            conf, roles = _score(data)
        assert data.truth["faults"].columns["kind"].tolist() == [kind]
        assert any(f"signal {signal} did not change" in r.message for r in caplog.records), caplog.text
        h = conf.health
        rows = [(s, e) for sig, s, e in zip(h["signal"], h["start"], h["end"]) if sig == signal]
        assert len(rows) == 1
        assert abs(rows[0][0] - start) <= t_step and abs(rows[0][1] - end) <= t_step
        changes = roles.changes.to_frame()
        first = changes.iloc[0]
        assert first["to"] == "robot"
        assert start + stale_after <= first["time"] <= start + stale_after + 2.0
        k = int(np.searchsorted(conf.time, first["time"]))
        assert conf.C[k] < conf.C[int(np.searchsorted(conf.time, start))] - 0.1  # a real drop


def test_online_and_stream_equal_offline_on_a_faulted_log():
    data = simulate("role-change", seed=2, duration=25.0, rate=50.0, faults=["frozen=robot/operator_force@8:15"])
    log = robconf.Log.from_data(data)
    conf = robconf.score(log)
    roles = robconf.roles(conf)
    scorer = OnlineScorer(conf.spec)
    steps = []
    for t, sample in iter_samples(log, scorer.observer.signals):
        steps += scorer.update(t, sample)
    steps += scorer.finish()
    np.testing.assert_array_equal([s.time for s in steps], conf.time)
    np.testing.assert_array_equal([s.observations["force_age"] for s in steps],
                                  conf.observations.values["force_age"])
    np.testing.assert_array_equal([s.C for s in steps], conf.C)
    assert [s.time for s in steps if s.roles.changed] == roles.changes.to_frame()["time"].tolist()
    # score --stream: JSON lines of the same samples
    import io

    lines = [json.dumps({"t": t, **{k: np.asarray(v).tolist() for k, v in sample.items()}})
             for t, sample in iter_samples(log, scorer.observer.signals)]
    out, err = io.StringIO(), io.StringIO()
    run_stream(conf.spec, lines, out, err)
    rows = [json.loads(line) for line in out.getvalue().splitlines()]
    assert err.getvalue() == ""
    np.testing.assert_array_equal([r["C"] for r in rows], conf.C)
    assert [r["t"] for r in rows if r["change"]] == roles.changes.to_frame()["time"].tolist()


def test_faults_dropout_drift_and_errors(cli, tmp_path):
    base = simulate("smart-hoist", seed=1, duration=20.0)
    data = simulate("smart-hoist", seed=1, duration=20.0, faults=["dropout=handle/force@5:6", "drift=laser:0.01"])
    t = data.streams["handle"].time
    span = (t >= 5) & (t <= 6)
    assert np.isnan(data.streams["handle"].signals["force"][span]).all()
    np.testing.assert_array_equal(data.streams["handle"].signals["force"][~span],
                                  base.streams["handle"].signals["force"][~span])
    t0 = base.streams["laser"].time
    np.testing.assert_allclose(data.streams["laser"].time, t0 + 0.01 * (t0 - t0[0]), rtol=0, atol=1e-12)
    faults = data.truth["faults"].columns
    assert faults["kind"].tolist() == ["dropout", "drift"] and faults["signal"].tolist() == ["handle/force", "laser"]
    np.testing.assert_array_equal(faults["start"], [5.0, np.nan])
    np.testing.assert_array_equal(faults["rate"], [np.nan, 0.01])
    # frozen repeats the last sample before the span
    frozen = simulate("teleop", seed=1, duration=20.0, faults=["frozen=arm/contact_force@4:5"])
    ta, f = frozen.streams["arm"].time, frozen.streams["arm"].signals["contact_force"]
    i = np.flatnonzero(ta >= 4)[0]
    assert (f[(ta >= 4) & (ta <= 5)] == f[i - 1]).all() and f[i - 1] != f[i - 2]
    out = tmp_path / "f.h5"
    res = cli("simulate", "role-change", "-o", out, "--duration", "20", "--fault", "stuck=robot/operator_force@3:9",
              "--fault", "drift=robot/blast_point:-0.001", "--json")
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["faults"] == ["stuck=robot/operator_force@3:9", "drift=robot/blast_point:-0.001"]
    from robconf.io import open_log

    with open_log(out) as r:
        assert r.read_table("/truth/faults")["kind"].tolist() == ["stuck", "drift"]
    # the command line prints the stale warning and writes the health table
    res = cli("score", out, "-o", tmp_path / "scored.h5", "--json")
    assert res.exit_code == 0, res.output
    warnings = [ln for ln in res.stderr.splitlines() if ln.startswith("warning: ")]
    assert len(warnings) == 1 and "signal robot/operator_force did not change for more than 2 s" in warnings[0]
    (sig, start, end), = json.loads(res.stdout)["health"]
    assert sig == "robot/operator_force" and abs(start - 3) <= 0.1 and abs(end - 9) <= 0.1
    for bad in ("melted=robot/operator_force@1:2", "frozen=robot/nothing@1:2", "frozen=robot/operator_force@5:2",
                "frozen=robot/operator_force@100:200", "dropout=robot/blast_button@1:2", "drift=robot:2",
                "frozen=robot/operator_force"):
        dest = tmp_path / "bad.h5"
        res = cli("simulate", "role-change", "-o", dest, "--duration", "20", "--fault", bad)
        assert res.exit_code == 2, (bad, res.output)
        assert res.stderr.startswith("error: ") and len(res.stderr.strip().splitlines()) == 1
        assert not dest.exists()
    with pytest.raises(UsageError, match="no stream"):
        simulate("teleop", seed=1, duration=20.0, faults=["drift=nowhere:0.1"])


# --------------------------------------------------------------------------- validate / inspect
def test_validate_and_inspect_warn_about_frozen_and_stuck_signals(cli, tmp_path):
    from robconf.io import write_log

    data = simulate("teleop", seed=1, duration=20.0, faults=["frozen=arm/contact_force@0:100"])
    progress = data.streams["arm"].signals["progress"]
    data.streams["arm"].signals["progress"] = np.round(progress * 20) / 20  # a few levels: stuck
    path = tmp_path / "dead.h5"
    write_log(path, data)
    res = cli("validate", path)
    assert res.exit_code == 0, res.output
    warnings = [ln for ln in res.stderr.splitlines() if ln.startswith("warning: ")]
    assert len(warnings) == 2
    assert "arm/contact_force is frozen: all 2001 samples are the same" in warnings[0]
    assert f"arm/progress is stuck: {len(np.unique(np.round(progress * 20)))} distinct values" in warnings[1]
    assert "valid robconf log" in res.stdout and "2 signal warning(s)" in res.stdout
    res = cli("inspect", path, "--json")
    assert res.exit_code == 0
    got = [(w["signal"], w["kind"]) for w in json.loads(res.stdout)["warnings"]]
    assert got == [("arm/contact_force", "frozen"), ("arm/progress", "stuck")]
    # a healthy log, with a 0/1 button (discrete by design: never called stuck)
    write_log(tmp_path / "ok.h5", simulate("anbot-blasting", seed=1, duration=20.0))
    res = cli("validate", tmp_path / "ok.h5", "--json")
    assert res.exit_code == 0 and json.loads(res.stdout)["warnings"] == [] and "warning" not in res.stderr


# --------------------------------------------------------------------------- human operators
@pytest.mark.parametrize("scenario", list(FORCE))
def test_normal_operators_lapse_mildly_and_poor_ones_are_worse(scenario):
    from robconf.role_change import compute_roles, role_params

    for seed in range(1, 21):
        mean = {}
        for operator in ("normal", "poor"):
            # the bundled config of the log's scenario
            conf = robconf.score(robconf.Log.from_data(simulate(scenario, seed=seed, operator=operator)))
            mean[operator] = float(np.mean(conf.C))
            if operator == "normal":
                # visible dips, never below the threshold of a take-over (the 0.3 configs, c_min 0)
                assert conf.spec.roles.c_thresh < conf.C.min() <= 0.98, (seed, conf.C.min())
                rr = compute_roles(conf.time, conf.C, role_params(conf.spec.roles, conf.spec.t_step))
                assert len(rr.change_index) == 0, seed
        assert mean["poor"] <= mean["normal"] - 0.1, (seed, mean)


# --------------------------------------------------------------------------- the second path
def test_role_change_path_2_is_scored_and_drawn_on_its_own_path(tmp_path):
    import matplotlib.pyplot as plt

    from robconf.simulation.role_change import PATHS

    data = simulate("role-change", seed=3, duration=40.0, path=2)
    conf = robconf.score(robconf.Log.from_data(data))
    assert conf.spec.source.endswith("attr task_spec")
    np.testing.assert_array_equal(conf.spec.observations["path_dev"].path, PATHS[2].tolist())
    assert 0.75 <= conf.C.min() <= 0.98  # followed well: scored against the path followed
    np.testing.assert_array_equal(data.truth["path"], PATHS[2])
    roles = robconf.roles(conf)
    assert roles.save_figures(tmp_path / "roles.png") == [str(tmp_path / "roles.png"), str(tmp_path / "roles-path.png")]
    from robconf.plotting.roles import plot_role_path

    fig, ax = plot_role_path(roles.series, conf, roles._figure_context())
    ref = [ln for ln in ax.get_lines() if ln.get_gid() == "reference-path"]
    assert len(ref) == 1
    np.testing.assert_array_equal(np.c_[ref[0].get_xdata(), ref[0].get_ydata()], PATHS[2])
    plt.close("all")
    with pytest.raises(UsageError, match="path must be 1 or 2"):
        simulate("role-change", seed=3, path=3)
