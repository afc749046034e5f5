"""Shapes, observation ops, the φ/C/loss recursion (docs/method.md §4.1-4.4).

Hand-computed cases, then hypothesis property tests against a plain per-step reference
scorer written from docs/method.md §4.1-4.4 below (scalar Python, bisect, math), on random specs and
random logs with streams at unrelated rates, jittered timestamps and NaN dropouts.
"""

from __future__ import annotations

import bisect
import math

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from registry_cases import draw_shape_params
from roles_helpers import log_of

from robconf.scoring.confidence import (
    advance_phi,
    compute_confidence,
    confidence_from_phi,
    loss_from_phi,
    reference_phi,
    score,
    summarize,
)
from robconf.scoring.flows import arc_flows
from robconf.scoring.observations import (
    compute_observations,
    distance_to_polyline,
    moving_stats,
    sample_latest,
    sample_mean,
    update_grid,
)
from robconf.scoring.ops import OPS
from robconf.scoring.shapes import SHAPES, evaluate_shape
from robconf.scoring.spec import read_spec

NAN = float("nan")


def spec_text(observations: dict, components: dict, **top) -> str:
    data = {"task": "t", "t_step": top.pop("t_step", 0.1), "tau": top.pop("tau", 0.02),
            "observations": observations, "components": components, **top}
    return yaml.safe_dump(data, sort_keys=False)


# --------------------------------------------------------------------------- shapes
@pytest.mark.parametrize(
    "shape, params, x, expected",
    [
        ("linear", {"zero": 0.05, "full": 0.02}, [0.06, 0.05, 0.035, 0.02, 0.0], [0, 0, 0.5, 1, 1]),
        ("linear", {"zero": 1.0, "full": 3.0}, [0.0, 2.0, 2.5, 4.0], [0, 0.5, 0.75, 1]),
        ("step", {"at": 2.0}, [1.9, 2.0, 3.0], [0, 1, 1]),
        ("step", {"at": 2.0, "above": False}, [1.9, 2.0, 3.0], [1, 1, 0]),
        ("exponential", {"zero": 1.0, "full": 2.0}, [0.5, 1.0, 2.0, 3.0],
         [0, 0, 1 - math.exp(-3), 1 - math.exp(-6)]),
        ("sigmoid", {"mid": 1.0, "width": 0.5}, [1.0, 1.5, 0.0], [0.5, 1 / (1 + math.exp(-1)), 1 / (1 + math.exp(2))]),
        ("sigmoid", {"mid": 0.0, "width": -1.0}, [2.0], [1 / (1 + math.exp(2))]),
        ("gaussian", {"center": 1.0, "sigma": 2.0}, [1.0, 3.0, -1.0], [1, math.exp(-0.5), math.exp(-0.5)]),
        ("band", {"low": 1.0, "high": 2.0, "margin": 0.5}, [1.5, 1.0, 0.75, 0.0, 2.25, 3.0], [0, 0, 0.5, 1, 0.5, 1]),
        ("table", {"x": [0.0, 1.0, 3.0], "y": [0.0, 1.0, 0.5]}, [-1.0, 0.5, 2.0, 5.0], [0, 0.5, 0.75, 0.5]),
        ("constant", {}, [5.0, -5.0], [1, 1]),
        ("triangle", {"left": 1.0, "peak": 2.0, "right": 5.0}, [0.0, 1.0, 1.5, 2.0, 3.5, 5.0, 6.0, -math.inf],
         [0, 0, 0.5, 1, 0.5, 0, 0, 0]),
    ],
)
def test_shapes_hand_computed(shape, params, x, expected):
    m = 0.02
    out = evaluate_shape(shape, np.array(x), m, params)
    np.testing.assert_allclose(out, m * np.array(expected, dtype=float), rtol=0, atol=1e-15)


@pytest.mark.parametrize("shape", list(SHAPES))  # every registered shape
@settings(max_examples=20, deadline=None)
@given(data=st.data())
def test_shapes_nan_in_nan_out_and_range(shape, data):
    params = data.draw(st.builds(dict) | st.just({})).copy()
    params.update(data.draw(st.composite(lambda draw: draw_shape_params(draw, shape, st.floats(-2, 2)))()))
    x = np.array([NAN, -1e6, -1.0, 0.0, 0.5, 1.0, 1e6])
    out = evaluate_shape(shape, x, 0.3, params)
    assert np.isnan(out[0])
    assert np.all((out[1:] >= 0) & (out[1:] <= 0.3))


# --------------------------------------------------------------------------- sampling / ops
def test_grid_latest_start_earliest_end():
    assert np.allclose(update_grid(0.25, 0.65, 0.1), [0.25, 0.35, 0.45, 0.55, 0.65])
    assert len(update_grid(1.0, 0.5, 0.1)) == 0


def test_sample_latest_and_mean_hand_computed():
    t = np.array([0.0, 0.05, 0.1, 0.15, 0.2, 0.3])
    v = np.array([1.0, 2.0, 3.0, NAN, 5.0, 6.0])
    grid = np.array([0.1, 0.2, 0.3])
    np.testing.assert_array_equal(sample_latest(t, v, grid), [3.0, 5.0, 6.0])
    # (0.0, 0.1] -> 2, 3; (0.1, 0.2] -> NaN, 5 -> NaN; (0.2, 0.3] -> 6
    out = sample_mean(t, v, grid, 0.1)
    assert out[0] == pytest.approx(2.5) and np.isnan(out[1]) and out[2] == 6.0
    # an interval with no sample takes the latest sample at or before t_k
    out = sample_mean(np.array([0.0, 1.0]), np.array([4.0, 8.0]), np.array([1.0, 1.5, 2.0]), 0.5)
    np.testing.assert_allclose(out, [8.0, 8.0, 8.0])


def test_moving_stats_raw_samples_in_window():
    t = np.arange(10) * 0.1  # 0.0 .. 0.9
    v = np.array([0, 1, 2, 3, 4, 5, 6, 7, 8, 9], dtype=float)
    grid = np.array([0.9])
    # window 0.25 s: (0.65, 0.9] -> 7, 8, 9
    assert moving_stats(t, v, grid, 0.25, std=False)[0] == pytest.approx(8.0)
    assert moving_stats(t, v, grid, 0.25, std=True)[0] == pytest.approx(np.std([7, 8, 9]))
    v[8] = NAN
    assert np.isnan(moving_stats(t, v, grid, 0.25, std=True)[0])


def test_distance_to_polyline_hand_computed():
    path = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    pts = np.array([[0.5, 0.2], [-1.0, 0.0], [2.0, 0.5], [1.0, 2.0], [NAN, 0.0]])
    out = distance_to_polyline(pts, path)
    np.testing.assert_allclose(out[:4], [0.2, 1.0, 1.0, 1.0])
    assert np.isnan(out[4])


def test_every_op_on_a_small_log():
    t = np.array([0.0, 0.1, 0.2, 0.3, 0.4])
    x = np.array([1.0, 3.0, 2.0, 2.0, 6.0])
    vec = np.array([[3.0, 4.0], [0.0, 1.0], [1.0, 1.0], [NAN, 0.0], [0.0, 2.0]])
    obs = {
        "v": {"signal": "s/x"}, "a": {"signal": "s/x", "op": "abs"}, "n": {"signal": "s/p", "op": "norm"},
        "d": {"signal": "s/x", "op": "delta"}, "r": {"signal": "s/x", "op": "rate"},
        "dev": {"signal": "s/x", "op": "deviation", "expected": 2.5},
        "el": {"signal": "s/p[1]"},
        "dp": {"signal": "s/p", "op": "distance_to_path", "path": [[0.0, 0.0], [0.0, 10.0]]},
        "mm": {"signal": "s/x", "op": "moving_mean", "window": 0.25},
        "ms": {"signal": "s/x", "op": "moving_std", "window": 0.25},
    }
    spec = read_spec(spec_text(obs, {"c": {"penalties": [{"observe": "v", "shape": "constant"}]}}))
    res = compute_observations(spec, log_of({"s/x": (t, x), "s/p": (t, vec)}))
    V = res.values
    np.testing.assert_allclose(res.time, t)
    np.testing.assert_allclose(V["v"], x)
    np.testing.assert_allclose(V["a"], np.abs(x))
    np.testing.assert_allclose(V["n"], [5.0, 1.0, math.sqrt(2), NAN, 2.0])
    np.testing.assert_allclose(V["d"], [NAN, 2.0, -1.0, 0.0, 4.0])
    np.testing.assert_allclose(V["r"], [NAN, 20.0, -10.0, 0.0, 40.0])
    np.testing.assert_allclose(V["dev"], [1.5, 0.5, 0.5, 0.5, 3.5])
    np.testing.assert_allclose(V["el"], [4.0, 1.0, 1.0, 0.0, 2.0])
    np.testing.assert_allclose(V["dp"], [3.0, 0.0, 1.0, NAN, 0.0])
    # window 0.25 s at 0.4: (0.15, 0.4] -> 2, 2, 6; at 0.0: only sample 1
    np.testing.assert_allclose(V["mm"], [1.0, 2.0, 2.0, 7 / 3, 10 / 3])
    np.testing.assert_allclose(V["ms"][[0, 4]], [0.0, np.std([2.0, 2.0, 6.0])])
    assert res.nan_steps["n"] == 1 and res.nan_steps["d"] == 1


def test_accel_is_the_second_difference_per_t_step_squared():
    # x 1, 3, 2, 2, 6 at t_step 0.1: deltas -, 2, -1, 0, 4; their differences -, -, -3, 1, 4 over 0.01
    t = np.array([0.0, 0.1, 0.2, 0.3, 0.4])
    x = np.array([1.0, 3.0, 2.0, 2.0, 6.0])
    obs = {"acc": {"signal": "s/x", "op": "accel"}, "v": {"signal": "s/x"}}
    spec = read_spec(spec_text(obs, {"c": {"penalties": [{"observe": "acc", "shape": "constant"}]}}))
    res = compute_observations(spec, log_of({"s/x": (t, x)}))
    np.testing.assert_allclose(res.values["acc"], [NAN, NAN, -300.0, 100.0, 400.0], rtol=1e-12)
    assert res.nan_steps["acc"] == 2
    x[2] = NAN  # a dropout spoils the three steps whose second difference reads it
    res = compute_observations(spec, log_of({"s/x": (t, x)}))
    assert np.isnan(res.values["acc"]).tolist() == [True, True, True, True, True]
    x[2], x[4] = 2.0, NAN
    res = compute_observations(spec, log_of({"s/x": (t, x)}))
    assert np.isnan(res.values["acc"]).tolist() == [True, True, False, False, True]


def test_accel_refuses_a_vector_signal_and_parameters():
    obs = {"acc": {"signal": "s/p", "op": "accel"}}
    spec = read_spec(spec_text(obs, {"c": {"penalties": [{"observe": "acc", "shape": "constant"}]}}))
    from robconf.exceptions import DataError

    t = np.array([0.0, 0.1, 0.2])
    with pytest.raises(DataError, match="op accel needs a scalar signal"):
        compute_observations(spec, log_of({"s/p": (t, np.zeros((3, 2)))}))
    from robconf.exceptions import SpecError

    with pytest.raises(SpecError, match="unknown key for op accel"):
        read_spec(spec_text({"acc": {"signal": "s/x", "op": "accel", "window": 1.0}},
                            {"c": {"penalties": [{"observe": "acc", "shape": "constant"}]}}))


# --------------------------------------------------------------------------- recursion
def test_phi_recursion_hand_computed():
    # one component, initial 0.5, tau 0.2: a constant penalty of 0.2 and a reward of 0.1 where x > 0
    obs = {"x": {"signal": "s/x"}}
    comps = {"c": {"critical": True, "initial": 0.5,
                   "penalties": [{"observe": "x", "shape": "step", "at": 5.0, "max": 0.2}],
                   "rewards": [{"observe": "x", "shape": "constant", "max": 0.1, "when": "x > 0"}]}}
    spec = read_spec(spec_text(obs, comps, tau=0.2))
    t = np.arange(7) * 0.1
    x = np.array([9.0, 9.0, 9.0, 9.0, 1.0, NAN, -1.0])
    r = compute_confidence(spec, log_of({"s/x": (t, x)}))
    # k1: 0.5 + 0.1 - 0.2 = 0.4; k2 0.3; k3 0.2; k4: +0.1 -> 0.3; k5 NaN: no flow 0.3; k6 x<0: no reward, no penalty
    np.testing.assert_allclose(r.phi[:, 0], [0.5, 0.4, 0.3, 0.2, 0.3, 0.3, 0.3], atol=1e-12)
    np.testing.assert_allclose(r.C, r.phi[:, 0])
    assert list(r.quality["dropouts"]) == [1, 1]


def test_phi_clips_and_enabling():
    obs = {"x": {"signal": "s/x"}, "on": {"signal": "s/on"}}
    comps = {"c": {"initial": 0.9, "enabled_when": "on > 0.5",
                   "rewards": [{"observe": "x", "shape": "constant", "max": 0.3}]}}
    spec = read_spec(spec_text(obs, comps))
    t = np.arange(5) * 0.1
    r = compute_confidence(spec, log_of({"s/x": (t, np.zeros(5)), "s/on": (t, np.array([1, 1, 0, 1, 1.0]))}))
    np.testing.assert_allclose(r.phi[:, 0], [0.9, 1.0, 1.0, 1.0, 1.0])
    comps["c"]["penalties"] = [{"observe": "x", "shape": "constant", "max": 0.5}]
    comps["c"]["rewards"] = []
    spec = read_spec(spec_text(obs, comps))
    r = compute_confidence(spec, log_of({"s/x": (t, np.zeros(5)), "s/on": (t, np.array([1, 1, 0, 1, 1.0]))}))
    np.testing.assert_allclose(r.phi[:, 0], [0.9, 0.4, 0.4, 0.0, 0.0], atol=1e-12)


def test_confidence_and_loss_hand_computed():
    phi = np.array([[0.5, 0.8, 0.2, 0.6]])
    critical = np.array([True, True, False, False])
    weights = np.array([1.0, 1.0, 1.0, 3.0])
    c_min = 0.2
    bracket = 0.2 + 0.8 * (0.25 * 0.2 + 0.75 * 0.6)
    C = 0.5 * 0.8 * bracket
    assert confidence_from_phi(phi, critical, weights, c_min)[0] == pytest.approx(C)
    loss = loss_from_phi(phi, critical, weights, c_min)[0]
    b2 = 0.2 + 0.8 * (0.25 * 1.0 + 0.75 * 0.6)
    b3 = 0.2 + 0.8 * (0.25 * 0.2 + 0.75 * 1.0)
    np.testing.assert_allclose(loss, [0.8 * bracket - C, 0.5 * bracket - C, 0.4 * b2 - C, 0.4 * b3 - C])
    # no critical component: product 1; no non-critical: bracket 1
    assert confidence_from_phi(np.array([[0.3, 0.7]]), np.array([False, False]), np.array([1.0, 1.0]), 0.5)[0] == \
        pytest.approx(0.5 + 0.5 * 0.5)
    assert confidence_from_phi(np.array([[0.3, 0.7]]), np.array([True, True]), np.array([1.0, 1.0]), 0.5)[0] == \
        pytest.approx(0.21)
    # every critical perfect, every non-critical zero -> C_min
    assert confidence_from_phi(np.array([[1.0, 0.0]]), np.array([True, False]), np.array([1.0, 1.0]), 0.3)[0] == \
        pytest.approx(0.3)


@pytest.mark.parametrize("n", [0, 1, 7, 511, 512, 513, 1000, 4099])
def test_advance_phi_matches_reference_and_chains(n):
    rng = np.random.default_rng(n)
    inflow = rng.uniform(0, 0.05, (n, 3)) * (rng.random((n, 3)) < 0.7)
    outflow = rng.uniform(0, 0.05, (n, 3))
    enabled = rng.random((n, 3)) < 0.8
    x0 = np.array([1.0, 0.3, 0.0])
    fast = advance_phi(x0, inflow, outflow, enabled)
    np.testing.assert_allclose(fast, reference_phi(x0, inflow, outflow, enabled), rtol=0, atol=1e-12)
    # online use: one step at a time with the state carried gives the same
    if 0 < n <= 600:
        x = x0
        rows = []
        for k in range(n):
            x = advance_phi(x, inflow[k:k + 1], outflow[k:k + 1], enabled[k:k + 1])[-1]
            rows.append(x)
        np.testing.assert_allclose(np.array(rows), fast, rtol=0, atol=1e-12)


def test_summary_drops_name_the_component():
    obs = {"x": {"signal": "s/x"}, "y": {"signal": "s/y"}}
    comps = {"a": {"critical": True, "penalties": [{"observe": "x", "shape": "linear", "zero": 0, "full": 1}]},
             "b": {"penalties": [{"observe": "y", "shape": "linear", "zero": 0, "full": 1}]}}
    spec = read_spec(spec_text(obs, comps, tau=0.1))
    t = np.arange(101) * 0.1
    x = np.where((t > 2) & (t < 4), 1.0, 0.0)
    y = np.where(t > 7, 1.0, 0.0)
    r = score(log_of({"s/x": (t, x), "s/y": (t, y)}), spec, thresholds=[0.5], drop_below=0.5)
    s = summarize(r, 0.1, [0.5], 0.5)
    assert [d["component"] for d in s["drops"]] == ["a"]
    assert s["min_C"] == pytest.approx(r.C.min())
    assert s["below"]["0.5"]["seconds"] == pytest.approx(0.1 * np.sum(r.C < 0.5))
    # the result's own summary is that, with the spec and the dropouts per arc around it
    # ... and the stale spans: x holds 0 over 0-2 s (not longer than 2 s), then 0 again from 4 s
    health = [["s/x", 4.0, 10.0], ["s/y", 0.0, 7.0], ["s/y", pytest.approx(7.1), 10.0]]
    assert r.summary() == {"task": "t", "spec": "spec", **s, "quality": {"a.penalties[0]": 0, "b.penalties[0]": 0},
                           "health": health}


# --------------------------------------------------------------------------- reference scorer
def _ref_shape(shape: str, x: float, m: float, p: dict) -> float:
    """docs/method.md §4.1 shapes, scalar math."""
    if math.isnan(x):
        return NAN
    if shape == "linear":
        u = (x - p["zero"]) / (p["full"] - p["zero"])
        return m * min(max(u, 0.0), 1.0)
    if shape == "step":
        above = p.get("above", True)
        return m if ((x >= p["at"]) if above else (x <= p["at"])) else 0.0
    if shape == "exponential":
        u = (x - p["zero"]) / (p["full"] - p["zero"])
        return m * (1 - math.exp(-3 * u)) if u >= 0 else 0.0
    if shape == "sigmoid":
        z = -(x - p["mid"]) / p["width"]
        return m / (1 + math.exp(z)) if z < 700 else 0.0
    if shape == "gaussian":
        return m * math.exp(-0.5 * ((x - p["center"]) / p["sigma"]) ** 2)
    if shape == "band":
        if p["low"] <= x <= p["high"]:
            return 0.0
        d = p["low"] - x if x < p["low"] else x - p["high"]
        return m * min(d / p["margin"], 1.0)
    if shape == "table":
        xs, ys = p["x"], p["y"]
        if x <= xs[0]:
            return m * ys[0]
        if x >= xs[-1]:
            return m * ys[-1]
        i = bisect.bisect_right(xs, x) - 1
        return m * (ys[i] + (ys[i + 1] - ys[i]) * (x - xs[i]) / (xs[i + 1] - xs[i]))
    if shape == "triangle":
        if x <= p["left"] or x >= p["right"]:
            return 0.0
        if x <= p["peak"]:
            return m * (x - p["left"]) / (p["peak"] - p["left"])
        return m * (p["right"] - x) / (p["right"] - p["peak"])
    return m


def _ref_cond(cond, env: dict) -> bool:
    """cond: ("cmp", name, op, number) | ("and"|"or", c1, c2) | ("not", c) | ("name", name)."""
    kind = cond[0]
    if kind == "cmp":
        a, op, b = env[cond[1]], cond[2], cond[3]
        if math.isnan(a):
            return False
        return {"<": a < b, "<=": a <= b, ">": a > b, ">=": a >= b, "==": a == b, "!=": a != b}[op]
    if kind == "name":
        v = env[cond[1]]
        return (not math.isnan(v)) and v != 0
    if kind == "not":
        return not _ref_cond(cond[1], env)
    if kind == "and":
        return _ref_cond(cond[1], env) and _ref_cond(cond[2], env)
    return _ref_cond(cond[1], env) or _ref_cond(cond[2], env)


def _cond_text(cond) -> str:
    kind = cond[0]
    if kind == "cmp":
        return f"{cond[1]} {cond[2]} {cond[3]!r}"
    if kind == "name":
        return cond[1]
    if kind == "not":
        return f"not ({_cond_text(cond[1])})"
    return f"({_cond_text(cond[1])}) {kind} ({_cond_text(cond[2])})"


def _ref_value(t, v, tk, tprev, op, resample, window):
    """One observation's raw value at step k (before the op), scalar or tuple."""
    if op in ("moving_mean", "moving_std"):
        lo_t = tk - window
        idx = [i for i in range(len(t)) if lo_t < t[i] <= tk]
        if not idx:
            i = bisect.bisect_right(list(t), tk) - 1
            x = float(v[i])
            return NAN if math.isnan(x) else (x if op == "moving_mean" else 0.0)
        xs = [float(v[i]) for i in idx]
        if any(math.isnan(x) for x in xs):
            return NAN
        mean = sum(xs) / len(xs)
        if op == "moving_mean":
            return mean
        return math.sqrt(sum((x - mean) ** 2 for x in xs) / len(xs))
    i = bisect.bisect_right(list(t), tk) - 1
    if resample == "mean":
        idx = [j for j in range(len(t)) if tprev < t[j] <= tk]
        if idx:
            rows = np.asarray([v[j] for j in idx], dtype=float)
            return tuple(rows.mean(axis=0).reshape(-1)) if rows.ndim > 1 else float(rows.mean())
    row = np.asarray(v[i], dtype=float)
    return tuple(row.reshape(-1)) if row.ndim else float(row)


def _seg_dist(p, a, b):
    ab = [b[i] - a[i] for i in range(len(a))]
    ap = [p[i] - a[i] for i in range(len(a))]
    L = sum(c * c for c in ab)
    u = 0.0 if L == 0 else min(max(sum(ap[i] * ab[i] for i in range(len(a))) / L, 0.0), 1.0)
    return math.sqrt(sum((ap[i] - u * ab[i]) ** 2 for i in range(len(a))))


def reference_score(spec_dict: dict, conds: dict, signals: dict):
    """A plain per-step scorer written from docs/method.md §4.1-4.4 (no numpy on the hot path)."""
    t_step = spec_dict["t_step"]
    obs = spec_dict["observations"]
    t0 = max(signals[o["signal"].split("[")[0]][0][0] for o in obs.values())
    t_end = min(signals[o["signal"].split("[")[0]][0][-1] for o in obs.values())
    K = int(math.floor((t_end - t0) / t_step + 1e-9)) + 1
    comps = spec_dict["components"]
    phi = {c: comps[c].get("initial", 1.0) for c in comps}
    prev_raw: dict = {}
    prev2_raw: dict = {}
    out_phi, out_C, out_loss = [], [], []
    for k in range(K):
        tk = t0 + k * t_step
        tprev = tk - t_step if k == 0 else t0 + (k - 1) * t_step
        env = {}
        for name, o in obs.items():
            addr = o["signal"]
            base = addr.split("[")[0]
            t, v = signals[base]
            if "[" in addr:
                v = v[:, int(addr.split("[")[1].rstrip("]"))]
            op = o.get("op", "value")
            raw = _ref_value(t, v, tk, tprev, op, o.get("resample", "latest"), o.get("window"))
            if op == "norm":
                x = math.sqrt(sum(c * c for c in raw))
            elif op == "abs":
                x = abs(raw)
            elif op in ("delta", "rate"):
                x = NAN if k == 0 else raw - prev_raw[name]
                if op == "rate":
                    x = x / t_step
            elif op == "accel":
                x = NAN if k < 2 else ((raw - prev_raw[name]) - (prev_raw[name] - prev2_raw[name])) / (t_step * t_step)
            elif op == "deviation":
                x = abs(raw - o["expected"])
            elif op == "distance_to_path":
                path = o["path"]
                x = NAN if any(math.isnan(c) for c in raw) else min(
                    _seg_dist(raw, path[i], path[i + 1]) for i in range(len(path) - 1))
            else:
                x = raw
            prev2_raw[name] = prev_raw.get(name)
            prev_raw[name] = raw
            env[name] = x
        if k > 0:
            for cname, comp in comps.items():
                if cname in conds and conds[cname] is not None and not _ref_cond(conds[cname], env):
                    continue
                flow = 0.0
                for kind, sign in (("rewards", 1.0), ("penalties", -1.0)):
                    for j, arc in enumerate(comp.get(kind, [])):
                        gate = conds.get(f"{cname}.{kind}[{j}]")
                        if gate is not None and not _ref_cond(gate, env):
                            continue
                        m = arc.get("max", spec_dict["tau"])
                        p = {kk: vv for kk, vv in arc.items() if kk not in ("observe", "shape", "max", "when")}
                        amount = _ref_shape(arc["shape"], env[arc["observe"]], m, p)
                        if not math.isnan(amount):
                            flow += sign * amount
                phi[cname] = min(max(phi[cname] + flow, 0.0), 1.0)

        def conf(ph):
            crit = [c for c in comps if comps[c].get("critical", False)]
            non = [c for c in comps if not comps[c].get("critical", False)]
            prod = 1.0
            for c in crit:
                prod *= ph[c]
            if not non:
                return prod
            wsum = sum(comps[c].get("weight", 1.0) for c in non)
            c_min = spec_dict.get("confidence", {}).get("c_min", 0.0)
            return prod * (c_min + (1 - c_min) * sum(comps[c].get("weight", 1.0) / wsum * ph[c] for c in non))

        C = conf(phi)
        out_phi.append([phi[c] for c in comps])
        out_C.append(C)
        out_loss.append([conf({**phi, c: 1.0}) - C for c in comps])
    return np.array(out_phi), np.array(out_C), np.array(out_loss)


# --------------------------------------------------------------------------- hypothesis
def _stream(draw, rng, rate_choices, dim, duration):
    rate = draw(st.sampled_from(rate_choices))
    start = draw(st.floats(0.0, 0.3))
    n = int(duration * rate)
    t = start + np.arange(n) / rate + rng.uniform(-0.3, 0.3, n) / rate  # jitter < half a period: still increasing
    v = rng.normal(0, 1, (n, dim)) if dim else rng.normal(0, 1, n)
    v = np.cumsum(v, axis=0) * 0.2
    drop = rng.random(n) < draw(st.sampled_from([0.0, 0.03, 0.15]))
    if dim:
        v[drop, rng.integers(0, dim)] = np.nan
    else:
        v[drop] = np.nan
    return t, v


@st.composite
def random_case(draw):
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    duration = draw(st.floats(1.5, 4.0))
    signals = {
        "a/x": _stream(draw, rng, [37.0, 50.0, 113.0], 0, duration),
        "b/y": _stream(draw, rng, [9.0, 23.0, 61.0], 0, duration),
        "c/p": _stream(draw, rng, [17.0, 71.0], 2, duration),
    }
    # every registered scalar op with its example parameters, resampled both ways where that applies
    scalar_ops = [{"op": name, **op.example, **r} for name, op in OPS.items() if op.element == "scalar"
                  for r in ([{}, {"resample": "mean"}] if op.resample else [{}])]
    obs = {}
    for i in range(draw(st.integers(2, 4))):
        kind = draw(st.sampled_from(["x", "y", "p_norm", "p_el", "p_path"]))
        if kind in ("x", "y"):
            o = {"signal": "a/x" if kind == "x" else "b/y", **draw(st.sampled_from(scalar_ops))}
        elif kind == "p_norm":
            o = {"signal": "c/p", "op": "norm", **draw(st.sampled_from([{}, {"resample": "mean"}]))}
        elif kind == "p_el":
            o = {"signal": f"c/p[{draw(st.integers(0, 1))}]", **draw(st.sampled_from(scalar_ops))}
        else:
            o = {"signal": "c/p", "op": "distance_to_path", "path": [[0.0, 0.0], [1.0, 0.5], [1.0, -1.0]]}
        obs[f"o{i}"] = o
    names = list(obs)
    t_step = draw(st.sampled_from([0.05, 0.1, 0.13]))

    def cond(depth=0):
        kind = draw(st.sampled_from(["cmp", "cmp", "name", "not", "and", "or"] if depth < 2 else ["cmp"]))
        if kind == "cmp":
            return ("cmp", draw(st.sampled_from(names)), draw(st.sampled_from(["<", "<=", ">", ">=", "!="])),
                    draw(st.sampled_from([-0.5, 0.0, 0.2, 1.0])))
        if kind == "name":
            return ("name", draw(st.sampled_from(names)))
        if kind == "not":
            return ("not", cond(depth + 1))
        return (kind, cond(depth + 1), cond(depth + 1))

    comps = {}
    conds = {}
    for c in range(draw(st.integers(1, 4))):
        cname = f"c{c}"
        comp = {"critical": draw(st.booleans()), "initial": draw(st.sampled_from([0.0, 0.35, 0.6, 0.9, 1.0])),
                "weight": draw(st.floats(0.1, 3))}
        if draw(st.booleans()):
            conds[cname] = cond()
            comp["enabled_when"] = _cond_text(conds[cname])
        for kind in ("penalties", "rewards"):
            arcs = []
            for j in range(draw(st.integers(1 if kind == "penalties" else 0, 2))):
                shape = draw(st.sampled_from(list(SHAPES)))
                # a grid of values in [-2, 2]: no tiny widths the scalar reference would overflow on
                params = draw_shape_params(draw, shape, st.integers(-40, 40).map(lambda i: i / 20))
                arc = {"observe": draw(st.sampled_from(names)), "shape": shape, **params}
                if draw(st.booleans()):
                    arc["max"] = draw(st.floats(0.0, 0.2))
                if draw(st.integers(0, 3)) == 0:
                    g = cond(1)
                    conds[f"{cname}.{kind}[{j}]"] = g
                    arc["when"] = _cond_text(g)
                arcs.append(arc)
            comp[kind] = arcs
        comps[cname] = comp
    if all(comps[c]["critical"] for c in comps) is False and sum(
            comps[c]["weight"] for c in comps if not comps[c]["critical"]) <= 0:
        comps[next(iter(comps))]["weight"] = 1.0
    spec = {"task": "random", "t_step": t_step, "tau": draw(st.floats(0.01, 0.3)), "observations": obs,
            "components": comps, "confidence": {"c_min": draw(st.floats(0, 1))},
            "roles": {"t_horizon": 1.0}}
    return spec, conds, signals


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(random_case())
def test_score_matches_plain_reference_loop(case):
    spec_dict, conds, signals = case
    from robconf.exceptions import DataError

    spec = read_spec(yaml.safe_dump(spec_dict, sort_keys=False))
    try:
        result = compute_confidence(spec, log_of(signals))
    except DataError as exc:
        # An observation that is NaN at every step is bad input by design (nothing to observe),
        # outside the formula's domain: such a draw says nothing about the recursion.
        assert "NaN at every update step" in str(exc)
        assume(False)
    phi, C, loss = reference_score(spec_dict, conds, signals)
    assert result.phi.shape == phi.shape
    np.testing.assert_allclose(result.phi, phi, rtol=0, atol=1e-9)
    np.testing.assert_allclose(result.C, C, rtol=0, atol=1e-9)
    np.testing.assert_allclose(result.loss, loss, rtol=0, atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 3000), st.floats(0.0, 1.0))
def test_advance_phi_property(seed, n, p_enabled):
    rng = np.random.default_rng(seed)
    c = int(rng.integers(1, 5))
    inflow = rng.uniform(0, 0.1, (n, c))
    outflow = rng.uniform(0, 0.1, (n, c))
    enabled = rng.random((n, c)) < p_enabled
    x0 = rng.uniform(0, 1, c)
    np.testing.assert_allclose(advance_phi(x0, inflow, outflow, enabled), reference_phi(x0, inflow, outflow, enabled),
                               rtol=0, atol=1e-9)


def test_arc_flows_work_on_one_step():
    obs = {"x": {"signal": "s/x"}}
    comps = {"c": {"penalties": [{"observe": "x", "shape": "linear", "zero": 0, "full": 1}], "enabled_when": "x < 5"}}
    spec = read_spec(spec_text(obs, comps))
    f = arc_flows(spec, {"x": np.array([0.5])})
    assert f.outflow.shape == (1, 1) and f.outflow[0, 0] == pytest.approx(0.01) and f.enabled[0, 0]


def test_distance_to_path_from_a_signal_and_nan_everywhere_is_a_data_error():
    from robconf.exceptions import DataError

    obs = {"d": {"signal": "s/p", "op": "distance_to_path", "path": "w/vertices"}}
    spec = read_spec(spec_text(obs, {"c": {"penalties": [{"observe": "d", "shape": "constant"}]}}))
    t = np.arange(3) * 0.1
    pts = np.array([[0.5, 1.0], [2.0, 0.0], [0.0, -2.0]])
    # the path signal's rows are the vertices; its own (short) time does not shape the grid
    vertices = (np.array([100.0, 101.0]), np.array([[0.0, 0.0], [1.0, 0.0]]))
    res = compute_observations(spec, log_of({"s/p": (t, pts), "w/vertices": vertices}))
    np.testing.assert_allclose(res.time, t)
    np.testing.assert_allclose(res.values["d"], [1.0, 1.0, 2.0])
    spec = read_spec(spec_text({"x": {"signal": "s/x"}}, {"c": {"penalties": [{"observe": "x", "shape": "constant"}]}}))
    with pytest.raises(DataError, match="NaN at every update step"):
        compute_observations(spec, log_of({"s/x": (t, np.full(3, NAN))}))
    with pytest.raises(DataError, match="do not overlap"):
        spec2 = read_spec(spec_text({"x": {"signal": "s/x"}, "y": {"signal": "u/y"}},
                                    {"c": {"penalties": [{"observe": "x", "shape": "constant"}]}}))
        compute_observations(spec2, log_of({"s/x": (t, np.zeros(3)), "u/y": (t + 5, np.zeros(3))}))
