"""Reaction detection (docs/method.md §6): building blocks against plain references, hand-made
signals with known onsets and causes, the simulated grasp-reaction scenario, bad inputs."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robconf.exceptions import DataError, UsageError
from robconf.reactions import (
    COLUMNS,
    ReactionDetector,
    block_mean,
    despike,
    detect_reaction_events,
    lowpass,
    moving_baseline,
    robust_sd,
    score_reactions,
    summarize_reactions,
)
from robconf.simulation import simulate

FS = 100.0


def smooth(u):
    u = np.clip(u, 0.0, 1.0)
    return 0.5 - 0.5 * np.cos(np.pi * u)


def pulse(t, start, rise, hold, fall):
    return smooth((t - start) / rise) - smooth((t - (start + rise + hold)) / fall)


def grip(duration=12.0, base=10.0, noise=0.05, seed=0, fs=FS, events=()):
    """A grasp force: ``base`` + white noise + pulses ``(start, rise, hold, fall, amp)``."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration, 1.0 / fs)
    x = np.full(len(t), base) + rng.normal(0.0, noise, len(t))
    for start, rise, hold, fall, amp in events:
        x += amp * pulse(t, start, rise, hold, fall)
    return t, x


def step_signal(duration, at, amp, fs=250.0, rise=0.03, noise=0.02, seed=1, base=0.0):
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration, 1.0 / fs)
    x = base + rng.normal(0.0, noise, len(t))
    for a, d in zip(np.atleast_1d(at), np.atleast_1d(amp)):
        x += d * smooth((t - a) / rise)
    return t, x


# --------------------------------------------------------------------------- building blocks
@settings(max_examples=40, deadline=None)
@given(
    n=st.integers(5, 120),
    window=st.integers(2, 30),
    guard=st.integers(0, 10),
    seed=st.integers(0, 2**16),
)
def test_moving_baseline_matches_per_step_reference(n, window, guard, seed):
    x = np.random.default_rng(seed).normal(5.0, 2.0, n)
    min_count = max(2, window // 2)
    mean, sd, valid = moving_baseline(x, window, guard, min_count)
    for i in range(n):
        hi = max(0, i - guard)
        lo = max(0, hi - window)
        seg = x[lo:hi]
        assert valid[i] == (len(seg) >= min_count)
        if valid[i]:
            assert mean[i] == pytest.approx(seg.mean(), abs=1e-9)
            assert sd[i] == pytest.approx(seg.std(ddof=1), abs=1e-7)
        else:
            assert math.isnan(mean[i])


def test_moving_baseline_of_vectors_is_per_column():
    x = np.random.default_rng(3).normal(size=(50, 3))
    mean, sd, valid = moving_baseline(x, 8, 2, 4)
    for j in range(3):
        m1, s1, v1 = moving_baseline(x[:, j], 8, 2, 4)
        np.testing.assert_allclose(mean[:, j], m1, equal_nan=True)
        np.testing.assert_allclose(sd[:, j], s1, equal_nan=True)
        np.testing.assert_array_equal(valid, v1)


@settings(max_examples=30, deadline=None)
@given(n=st.integers(3, 200), seed=st.integers(0, 2**16))
def test_despike_three_is_a_running_median(n, seed):
    x = np.random.default_rng(seed).normal(size=n)
    y = despike(x, 3)
    ref = np.array([x[0]] + [np.median(x[i - 1:i + 2]) for i in range(1, n - 1)] + [x[-1]]) if n >= 3 else x
    np.testing.assert_allclose(y, ref)


def test_causal_despike_uses_only_past_samples():
    x = np.random.default_rng(1).normal(size=60)
    y = despike(x, 3, causal=True)
    for i in range(2, 60):
        assert y[i] == pytest.approx(np.median(x[i - 2:i + 1]))


@settings(max_examples=40, deadline=None)
@given(bits=st.lists(st.booleans(), min_size=0, max_size=60), gap=st.integers(0, 4))
def test_runs_and_run_max_match_reference(bits, gap):
    from robconf._util import true_runs
    from robconf.reactions.detector import _run_max

    mask = np.array(bits, dtype=bool)
    starts, stops = true_runs(mask, gap)
    ref = []  # plain scan: runs of True, merged when fewer than gap+1 False between them
    i = 0
    while i < len(mask):
        if mask[i]:
            j = i
            while j < len(mask) and mask[j]:
                j += 1
            if ref and i - ref[-1][1] <= gap:
                ref[-1][1] = j
            else:
                ref.append([i, j])
            i = j
        else:
            i += 1
    assert [list(r) for r in zip(starts.tolist(), stops.tolist())] == ref
    x = np.random.default_rng(len(bits)).normal(size=len(mask))
    if len(starts):
        np.testing.assert_allclose(_run_max(x, starts, stops), [x[a:b].max() for a, b in ref])


def test_despike_removes_a_single_sample_spike_and_keeps_a_step():
    x = np.r_[np.zeros(10), 5.0, np.zeros(10), np.ones(10) * 3]
    y = despike(x, 3)
    assert y[10] == 0.0
    np.testing.assert_array_equal(y[21:], 3.0)


@settings(max_examples=30, deadline=None)
@given(n=st.integers(1, 100), m=st.integers(1, 7), causal=st.booleans())
def test_block_mean_matches_reference(n, m, causal):
    t = np.arange(n) * 0.001
    x = np.random.default_rng(n).normal(size=n)
    tb, xb = block_mean(t, x, m, causal)
    starts = list(range(0, n, m)) if m > 1 else list(range(n))
    assert len(tb) == len(starts)
    for i, a in enumerate(starts):
        seg = slice(a, min(n, a + m)) if m > 1 else slice(a, a + 1)
        assert xb[i] == pytest.approx(x[seg].mean())
        assert tb[i] == pytest.approx(t[seg][-1] if causal and m > 1 else t[seg].mean())


def test_robust_sd_of_gaussian_noise_is_its_sd():
    x = np.random.default_rng(0).normal(3.0, 0.7, 200_000)
    assert robust_sd(x) == pytest.approx(0.7, rel=0.02)
    assert math.isnan(robust_sd(np.array([np.nan])))


def test_lowpass_zero_phase_keeps_timing_and_causal_delays():
    t = np.arange(0, 4, 0.01)
    x = np.exp(-0.5 * ((t - 2.0) / 0.1) ** 2)
    y0, fc = lowpass(x, 100.0, 5.0)
    y1, _ = lowpass(x, 100.0, 5.0, causal=True)
    assert fc == 5.0
    assert t[np.argmax(y0)] == pytest.approx(2.0, abs=0.011)
    assert t[np.argmax(y1)] > 2.03
    # the causal filter starts at the first sample's steady state: no start-up transient
    y2, _ = lowpass(np.full(50, 7.0), 100.0, 5.0, causal=True)
    np.testing.assert_allclose(y2, 7.0)
    # cutoff above Nyquist is limited
    assert lowpass(x, 100.0, 80.0)[1] == pytest.approx(45.0)


# --------------------------------------------------------------------------- hand-made events
def test_single_reaction_values_match_the_known_shape():
    start, rise, hold, fall, amp = 5.0, 0.12, 1.0, 0.3, 5.0
    t, x = grip(events=[(start, rise, hold, fall, amp)])
    res = ReactionDetector().detect(t, x)
    assert len(res) == 1
    row = {c: res.table[c][0] for c in COLUMNS}
    assert row["direction"] == "rise" and row["kind"] == "unknown"
    assert row["onset"] == pytest.approx(start, abs=0.03)
    assert row["baseline"] == pytest.approx(10.0, abs=0.05)
    assert row["peak"] == pytest.approx(15.0, abs=0.1)
    assert row["increase"] == pytest.approx(5.0, abs=0.1)
    assert row["increase_pct"] == pytest.approx(50.0, abs=1.0)
    # the end: fallen by release_pct (50 %) of the increase, i.e. smooth(u) = 0.5 on the fall
    u_end = math.acos(1 - 2 * 0.5) / math.pi
    assert row["end"] == pytest.approx(start + rise + hold + u_end * fall, abs=0.03)
    # 10-90 % rise time of a raised cosine of length `rise`
    u10, u90 = math.acos(1 - 0.2) / math.pi, math.acos(1 - 1.8) / math.pi
    assert row["rise_time"] == pytest.approx((u90 - u10) * rise, abs=0.025)
    assert start + 0.5 * rise < row["peak_time"] <= start + rise + 0.05
    assert math.isnan(row["latency"])
    assert res.thresholds["noise_sd"] > 0
    assert res.thresholds["min_increase_used"] == pytest.approx(20.0 * res.thresholds["noise_sd"])  # min_snr x noise


def test_kind_from_the_order_of_robot_and_human_changes():
    # three reactions: robot jump first; human change first; no cause at all
    t, x = grip(duration=30.0, events=[(5.2, 0.1, 0.8, 0.3, 5.0), (15.25, 0.1, 0.8, 0.3, 5.0),
                                        (25.0, 0.1, 0.8, 0.3, 5.0)])
    t_r, f_r = step_signal(30.0, [5.0, 15.45], [10.0, 8.0])          # robot: at 5.0, and after the human at 15.45
    t_h, f_h = step_signal(30.0, [5.05, 15.1], [-4.0, 9.0], base=12.0, seed=2)  # human: follows at 5.05, leads at 15.1
    res = ReactionDetector().detect(t, x, human=(t_h, f_h), robot=(t_r, f_r))
    assert list(res.table["kind"]) == ["unexpected", "human_initiated", "unknown"]
    assert res.table["latency"][0] == pytest.approx(0.2, abs=0.04)
    assert res.table["robot_event"][0] == pytest.approx(5.0, abs=0.03)  # zero-phase: a few ms early
    assert res.table["human_event"][1] == pytest.approx(15.1, abs=0.03)
    assert math.isnan(res.table["latency"][1])  # the robot answered only after the onset
    assert res.table["human_latency"][1] == pytest.approx(0.15, abs=0.04)
    assert np.all(np.abs(res.robot_events[:, None] - np.array([5.0, 15.45])[None, :]).min(axis=0) < 0.03)


def test_robot_change_too_early_is_not_the_cause():
    t, x = grip(duration=12.0, events=[(6.0, 0.1, 0.8, 0.3, 5.0)])
    t_r, f_r = step_signal(12.0, [5.0], [10.0])
    res = ReactionDetector(max_latency=0.5).detect(t, x, robot=(t_r, f_r))
    assert list(res.table["kind"]) == ["unknown"]
    res = ReactionDetector(max_latency=1.2).detect(t, x, robot=(t_r, f_r))
    assert list(res.table["kind"]) == ["unexpected"]
    assert res.table["latency"][0] == pytest.approx(1.0, abs=0.04)


def test_vector_robot_force_change_in_any_component():
    t, x = grip(duration=12.0, events=[(6.2, 0.1, 0.8, 0.3, 5.0)])
    t_r, f0 = step_signal(12.0, [], [])
    _, f1 = step_signal(12.0, [6.0], [-7.0], seed=5)
    res = ReactionDetector().detect(t, x, robot=(t_r, np.column_stack([f0, f1, f0 + 1.0])))
    assert list(res.table["kind"]) == ["unexpected"]


def test_releases_are_falls_with_negative_increase():
    t, x = grip(duration=12.0, base=2.0, events=[(3.0, 0.2, 4.0, 0.3, 18.0)])  # grasp at 3.0, release at 7.2
    res = ReactionDetector(releases=True).detect(t, x)
    assert list(res.table["direction"]) == ["rise", "fall"]
    assert res.table["onset"][0] == pytest.approx(3.0, abs=0.04)
    assert res.table["onset"][1] == pytest.approx(7.2, abs=0.04)
    assert res.table["increase"][1] == pytest.approx(-18.0, abs=0.3)
    assert res.table["increase_pct"][1] == pytest.approx(-90.0, abs=2.0)
    assert [s["kind"] for s in res.summary] == ["unexpected", "human_initiated", "unknown", "release"]
    assert ReactionDetector().detect(t, x).table["direction"].tolist() == ["rise"]


def test_small_and_short_changes_are_not_reactions():
    # 8 % rise (below 15 %), and a 0.1 s twitch (below min_duration)
    t, x = grip(duration=14.0, events=[(4.0, 0.1, 1.0, 0.3, 0.8), (9.0, 0.03, 0.0, 0.05, 5.0)])
    res = ReactionDetector().detect(t, x)
    assert not res.found and "no reaction found" in res.notes
    assert len(ReactionDetector(min_increase_pct=5.0).detect(t, x)) == 1
    assert len(ReactionDetector(min_increase_pct=5.0, min_duration=0.0).detect(t, x)) == 2


def test_causal_filter_still_finds_onsets_close():
    t, x = grip(events=[(5.0, 0.12, 1.0, 0.3, 5.0)])
    res = ReactionDetector(causal=True).detect(t, x)
    assert len(res) == 1
    assert 4.98 < res.table["onset"][0] < 5.08


def test_fast_signal_is_block_averaged_to_the_working_rate():
    t, x = grip(events=[(5.0, 0.12, 1.0, 0.3, 5.0)], fs=1000.0)
    res = ReactionDetector().detect(t, x)
    assert res.thresholds["rate_hz"] == pytest.approx(1000.0)
    assert res.thresholds["working_rate_hz"] == pytest.approx(250.0)
    assert len(res.filtered) == len(res.filtered_time) == 3000
    assert res.table["onset"][0] == pytest.approx(5.0, abs=0.03)


def test_nan_samples_are_bridged_and_reported():
    t, x = grip(events=[(5.0, 0.12, 1.0, 0.3, 5.0)])
    x[100:110] = np.nan
    res = ReactionDetector().detect(t, x)
    assert len(res) == 1
    assert any("10 non-finite samples" in n for n in res.notes)


# --------------------------------------------------------------------------- empty results and bad input
def test_noise_only_gives_an_explicit_empty_result():
    t, x = grip()
    res = detect_reaction_events(t, x)
    assert not res.found and res.notes == ["no reaction found"]
    assert all(len(v) == 0 for v in res.table.values())
    assert set(res.table) == set(COLUMNS)
    assert [s["count"] for s in res.summary] == [0, 0, 0]


def test_constant_signal_gives_an_empty_result_with_a_note():
    t = np.arange(0, 10, 0.01)
    res = ReactionDetector().detect(t, np.full(len(t), 4.0))
    assert not res.found
    assert any("constant" in n for n in res.notes)


def test_all_nan_signal_is_a_data_error():
    t = np.arange(0, 10, 0.01)
    with pytest.raises(DataError, match="every sample is NaN"):
        ReactionDetector().detect(t, np.full(len(t), np.nan))


def test_record_shorter_than_the_baseline_window_is_a_data_error():
    t = np.arange(0, 0.8, 0.01)
    with pytest.raises(DataError, match="shorter than the baseline window"):
        ReactionDetector().detect(t, np.ones(len(t)))
    assert not ReactionDetector(baseline_window=0.3).detect(t, np.ones(len(t))).found


def test_two_dimensional_grasp_force_is_a_data_error():
    t = np.arange(0, 5, 0.01)
    with pytest.raises(DataError, match="one value per sample"):
        ReactionDetector().detect(t, np.ones((len(t), 2)))


@pytest.mark.parametrize("param,value", [
    ("k", -1.0), ("k", 0.0), ("min_increase", -0.5), ("min_increase_pct", -1), ("max_latency", 0),
    ("baseline_window", -1), ("cutoff", 0), ("order", 1.5), ("release_pct", 0.0), ("k", float("nan")),
    ("k", "abc"), ("max_rate", 5), ("min_duration", -1),
])
def test_bad_parameters_are_usage_errors(param, value):
    t, x = grip()
    with pytest.raises(UsageError, match=param):
        ReactionDetector(**{param: value}).detect(t, x)


# --------------------------------------------------------------------------- summary and score
def test_summary_by_kind_hand_computed():
    table = {
        "kind": np.array(["unexpected", "unexpected", "human_initiated"], dtype=object),
        "direction": np.array(["rise"] * 3, dtype=object),
        "increase": np.array([2.0, 4.0, 3.0]),
        "increase_pct": np.array([20.0, 40.0, 30.0]),
        "latency": np.array([0.1, 0.3, np.nan]),
        "human_latency": np.array([0.05, 0.2, 0.1]),
        "rise_time": np.array([0.1, 0.1, 0.2]),
    }
    rows = {r["kind"]: r for r in summarize_reactions(table)}
    u = rows["unexpected"]
    assert u["count"] == 2
    assert u["increase_mean"] == pytest.approx(3.0) and u["increase_sd"] == pytest.approx(math.sqrt(2.0))
    assert u["increase_pct_mean"] == pytest.approx(30.0)
    assert u["latency_mean"] == pytest.approx(0.2) and u["latency_sd"] == pytest.approx(math.sqrt(0.02))
    h = rows["human_initiated"]
    assert h["count"] == 1 and h["increase_mean"] == 3.0 and math.isnan(h["increase_sd"])
    assert math.isnan(h["latency_mean"])
    assert rows["unknown"]["count"] == 0


def test_score_hand_computed():
    truth = {"onset": np.array([1.0, 5.0, 9.0, 13.0]),
             "kind": np.array(["unexpected", "unexpected", "human_initiated", "unexpected"])}
    table = {"onset": np.array([1.05, 5.3, 9.02, 13.0, 20.0]),
             "kind": np.array(["unexpected", "unexpected", "unexpected", "unexpected", "unknown"], dtype=object),
             "direction": np.array(["rise"] * 5, dtype=object)}
    sc = score_reactions(table, truth, tolerance=0.1)
    assert sc["matched"] == 3 and sc["detected"] == 5 and sc["true"] == 4
    assert sc["precision"] == pytest.approx(3 / 5) and sc["recall"] == pytest.approx(3 / 4)
    assert sc["onset_error_mean_s"] == pytest.approx((0.05 + 0.02 + 0.0) / 3)
    assert sc["onset_error_abs_max_s"] == pytest.approx(0.05)
    assert sc["kind_accuracy"] == pytest.approx(2 / 3)
    u = sc["per_kind"]["unexpected"]
    assert u["recall"] == pytest.approx(2 / 3) and u["precision"] == pytest.approx(2 / 4)
    assert sc["per_kind"]["human_initiated"]["recall"] == 1.0
    assert math.isnan(sc["per_kind"]["human_initiated"]["precision"])
    with pytest.raises(UsageError):
        score_reactions(table, truth, tolerance=0)


# --------------------------------------------------------------------------- the simulated scenario
CONFIGS = [(0.05, 0.0), (0.15, 1.0), (0.3, 2.0)]
SEEDS = [0, 1, 2, 3]


def _run(seed, noise, drift, causal=False):
    log = simulate("grasp-reaction", seed=seed, duration=120.0, noise=noise, drift=drift)
    g, r = log.streams["grip"], log.streams["robot"]
    res = ReactionDetector(causal=causal).detect(g.time, g.signals["force"], human=(r.time, r.signals["F_H"]),
                                                 robot=(r.time, r.signals["F_R"]))
    return score_reactions(res.table, log.truth["reactions"].columns, tolerance=0.1)


@pytest.mark.parametrize("noise,drift", CONFIGS)
@pytest.mark.parametrize("causal", [False, True])
def test_simulated_unexpected_events_found_and_classified(noise, drift, causal):
    """Issue 7's acceptance: recall >= 0.95, precision >= 0.9 for unexpected events within
    100 ms onset error, kind correct for >= 90 % of matched events (fixed seeds)."""
    true_u = found_u = det_u = right_u = matched = kind_ok = 0
    for seed in SEEDS:
        sc = _run(seed, noise, drift, causal)
        u = sc["per_kind"]["unexpected"]
        true_u += u["true"]
        found_u += round(u["recall"] * u["true"])
        det_u += u["detected"]
        right_u += round(u["precision"] * u["detected"]) if u["detected"] else 0
        matched += sc["matched"]
        kind_ok += round(sc["kind_accuracy"] * sc["matched"]) if sc["matched"] else 0
        assert sc["onset_error_abs_max_s"] <= 0.1
    assert true_u >= 30
    assert found_u / true_u >= 0.95
    assert right_u / det_u >= 0.9
    assert kind_ok / matched >= 0.9


def test_simulated_onset_error_is_small_on_average():
    sc = _run(5, 0.15, 1.0)
    assert abs(sc["onset_error_mean_s"]) < 0.03
    assert sc["recall"] >= 0.9 and sc["precision"] >= 0.9


def test_simulator_is_deterministic_and_has_truth():
    a = simulate("grasp-reaction", seed=4, duration=30.0)
    b = simulate("grasp-reaction", seed=4, duration=30.0)
    c = simulate("grasp-reaction", seed=5, duration=30.0)
    np.testing.assert_array_equal(a.streams["grip"].signals["force"], b.streams["grip"].signals["force"])
    assert not np.array_equal(a.streams["grip"].signals["force"], c.streams["grip"].signals["force"])
    tr = a.truth["reactions"].columns
    assert {"time", "kind", "onset", "peak_time", "increase", "increase_pct", "latency"} <= set(tr)
    assert set(tr["kind"]) <= {"unexpected", "human_initiated"}
    assert np.all(np.diff(tr["time"]) >= 4.0)
    u = tr["kind"] == "unexpected"
    assert np.all((tr["latency"][u] >= 0.1) & (tr["latency"][u] <= 0.3))
    assert np.all(tr["onset"] > tr["time"])
    assert a.meta["grasp_force_signal"] == "grip/force"
    assert a.meta["robot_force_signal"] == "robot/F_R" and a.meta["human_force_signal"] == "robot/F_H"
    assert a.streams["grip"].units["force"] == "N"
    assert np.all(np.diff(a.streams["robot"].time) > 0)


@pytest.mark.parametrize("option,value", [("duration", 5.0), ("noise", -1.0), ("spacing", 1.0),
                                          ("human_fraction", 2.0)])
def test_simulator_rejects_bad_options(option, value):
    with pytest.raises(UsageError, match=option):
        simulate("grasp-reaction", seed=0, **{option: value})


# --------------------------------------------------------------------------- invariances
@pytest.mark.parametrize("scale", [0.01, 250.0])
def test_units_do_not_matter(scale):
    """F_G in mV (thesis Fig 3.14) or N: thresholds follow the measured noise, so a scaled
    signal gives the same events with scaled levels."""
    log = simulate("grasp-reaction", seed=6, duration=60.0)
    g, r = log.streams["grip"], log.streams["robot"]
    kw = dict(human=(r.time, r.signals["F_H"]), robot=(r.time, r.signals["F_R"]))
    a = ReactionDetector().detect(g.time, g.signals["force"], **kw)
    b = ReactionDetector().detect(g.time, scale * g.signals["force"], **kw)
    np.testing.assert_allclose(b.table["onset"], a.table["onset"])
    np.testing.assert_allclose(b.table["increase"], scale * a.table["increase"], rtol=1e-9)
    np.testing.assert_allclose(b.table["increase_pct"], a.table["increase_pct"], rtol=1e-9)
    assert list(b.table["kind"]) == list(a.table["kind"])
    assert b.thresholds["noise_sd"] == pytest.approx(scale * a.thresholds["noise_sd"])


def test_time_origin_does_not_matter():
    log = simulate("grasp-reaction", seed=7, duration=60.0)
    g, r = log.streams["grip"], log.streams["robot"]
    a = ReactionDetector().detect(g.time, g.signals["force"], robot=(r.time, r.signals["F_R"]))
    b = ReactionDetector().detect(g.time + 1000.0, g.signals["force"], robot=(r.time + 1000.0, r.signals["F_R"]))
    np.testing.assert_allclose(b.table["onset"], a.table["onset"] + 1000.0, atol=1e-6)
    np.testing.assert_allclose(b.table["latency"], a.table["latency"], atol=1e-6)


def test_constant_or_missing_robot_signal_leaves_kinds_unknown():
    t, x = grip(events=[(5.0, 0.12, 1.0, 0.3, 5.0)])
    t_r = np.arange(0, 12, 0.004)
    res = ReactionDetector().detect(t, x, robot=(t_r, np.zeros(len(t_r))))
    assert list(res.table["kind"]) == ["unknown"] and len(res.robot_events) == 0
    with pytest.raises(DataError, match="every sample is NaN"):
        ReactionDetector().detect(t, x, robot=(t_r, np.full(len(t_r), np.nan)), robot_name="robot/F_R")


def test_refine_onset_finds_the_knee_of_a_ramp():
    from robconf.reactions.detector import _refine_onset

    # flat with a gentle wander (slope 0.05 per sample), then a ramp of slope 1 from index 40
    y = np.r_[0.05 * np.arange(40), 2.0 + np.arange(1, 31, dtype=float)]
    assert _refine_onset(y, 50, 0, 70, 0.1) == 39  # the last sample before the ramp rises
    assert _refine_onset(y, 50, 45, 70, 0.1) == 45  # never below lo
    assert _refine_onset(y, 10, 0, 20, 0.1) <= 10
