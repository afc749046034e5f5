"""Reactions on force recordings like real ones (issue 14): the noise estimate that ignores slow
task force, --noise/--threshold/--min-snr, slow-ramp onsets, peaks up to the end, docs/method.md §6's kind
rule, scoring against one's own CSV labels, the press-task scenario and the bad inputs."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robconf.exceptions import DataError, UsageError
from robconf.io import open_log, write_log
from robconf.reactions import (
    ReactionDetector,
    difference_noise,
    lowpass,
    moving_trend_sd,
    noise_gain,
    read_truth_csv,
    score_reactions,
)
from robconf.reactions.onsets import _hinge_onset
from robconf.simulation import simulate


def smooth(u):
    u = np.clip(u, 0.0, 1.0)
    return 0.5 - 0.5 * np.cos(np.pi * u)


def detect_press(log, **params):
    s = log.streams["ft"]
    return ReactionDetector(**params).detect(s.time, s.signals["Fz"])


def matched(res, truth, tol=0.25):
    """(detected row, true row) pairs one-to-one within ``tol`` (the scoring's matching)."""
    from robconf.reactions.table import _match

    return _match(np.asarray(res.table["onset"]), np.asarray(truth["onset"]), tol)


# --------------------------------------------------------------------------- building blocks
@settings(max_examples=30, deadline=None)
@given(st.integers(8, 120), st.integers(3, 30), st.integers(0, 5), st.integers(0, 10_000))
def test_moving_trend_sd_matches_per_step_reference(n, window, guard, seed):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=n).cumsum() + 0.3 * np.arange(n)
    got = moving_trend_sd(x, window, guard)
    for i in range(n):
        hi = min(max(i - guard, 0), n)
        seg = x[max(hi - window, 0):hi]
        if len(seg) < 3:
            assert math.isnan(got[i])
            continue
        k = np.arange(len(seg))
        r = seg - np.polyval(np.polyfit(k, seg, 1), k)
        # cumulative sums against a direct fit: equal to rounding (a few 1e-6 of the window's scale)
        assert got[i] == pytest.approx(math.sqrt(r @ r / (len(seg) - 2)), rel=1e-6, abs=1e-5)


def test_moving_trend_sd_ignores_a_ramp():
    x = 0.5 * np.arange(200.0)
    assert np.nanmax(moving_trend_sd(x, 50, 5)) < 1e-6


@pytest.mark.parametrize("sd", [0.05, 1.0])
def test_difference_noise_ignores_slow_force(sd):
    rng = np.random.default_rng(3)
    t = np.arange(0, 60, 1e-3)
    slow = 20 * smooth((t % 6) / 2.0) - 20 * smooth((t % 6 - 3.0) / 2.0) + 3 * np.sin(0.1 * t)  # 20 N presses
    x = slow + rng.normal(0, sd, len(t))
    assert difference_noise(x) == pytest.approx(sd, rel=0.05)
    assert float(np.std(x)) > 5.0  # the spread of the signal is the task, not the noise


def test_difference_noise_of_constant_and_noise_free_signals():
    assert difference_noise(np.full(100, 3.0)) == 0.0
    ramp = np.arange(100.0)  # every difference is 1: no spread, but not constant
    assert difference_noise(ramp) == 0.0
    steps = np.repeat([0.0, 1.0, 0.0, 1.0], 25)
    assert difference_noise(steps) > 0  # more than half the differences zero: the plain SD


def test_noise_gain_is_the_filters_impulse_energy():
    fs, fc = 250.0, 10.0
    gain = noise_gain(fs, lambda t, x: lowpass(x, fs, fc, 1, False)[0], n=50_000)
    impulse = np.zeros(2001)
    impulse[1000] = 1.0
    h = lowpass(impulse, fs, fc, 1, False)[0]
    assert gain == pytest.approx(math.sqrt(float(h @ h)), rel=0.03)


def test_hinge_onset_finds_the_knee():
    i = np.arange(300, dtype=float)
    for knee, power in ((120, 1.0), (120, 1.5), (120, 2.0)):
        y = 5.0 + 0.01 * i + 0.02 * np.maximum(i - knee, 0) ** power
        top = knee + 60
        got = _hinge_onset(y, 0, top, 10)
        assert abs(got - knee) <= 0.2 * (top - knee), (power, got)
    y = np.r_[np.zeros(100), np.arange(1, 101.0)]
    assert _hinge_onset(y, 0, 130, 100) == 100  # never before `earliest`


# --------------------------------------------------------------------------- noise and levels
def test_noise_estimate_on_a_press_task_is_the_sensor_noise():
    for noise in (0.05, 0.5):
        log = simulate("press-task", seed=4, duration=60.0, noise=noise, offset=-5.0)
        res = detect_press(log)
        th = res.thresholds
        assert th["sensor_noise_sd"] == pytest.approx(noise, rel=0.1)
        assert th["noise_sd"] == pytest.approx(th["sensor_noise_sd"] * th["noise_gain"])
        assert "first differences" in th["noise_source"]
        assert th["threshold_used"] == pytest.approx(4.0 * th["noise_sd"])
        assert th["min_increase_used"] == pytest.approx(20.0 * th["noise_sd"])


def test_noise_threshold_and_min_increase_parameters_set_the_levels():
    log = simulate("press-task", seed=5, duration=60.0, noise=0.2, peak=(10.0, 20.0))
    res = detect_press(log, noise=0.5, threshold=2.0, min_increase=8.0)
    th = res.thresholds
    assert th["sensor_noise_sd"] == 0.5 and th["noise_source"] == "parameter noise"
    assert th["threshold_used"] == 2.0 and th["threshold_source"] == "parameter threshold"
    assert th["min_increase_used"] == 8.0
    assert len(res) and np.all(res.table["increase"] >= 8.0)
    # a minimum increase above every press: nothing, said with the levels used
    none = detect_press(log, min_increase=25.0)
    assert not none.found and none.notes[-1] == "no reaction found"


def test_clean_wiggles_are_not_presses_but_a_press_is():
    rng = np.random.default_rng(0)
    t = np.arange(0, 30, 1e-3)
    x = 0.1 * np.sin(2 * np.pi * 0.7 * t) + rng.normal(0, 0.05, len(t))  # 0.1 N wiggles on a clean sensor
    assert not ReactionDetector().detect(t, x).found
    x += 15.8 * (smooth((t - 12) / 1.5) - smooth((t - 16) / 0.5))
    res = ReactionDetector().detect(t, x)
    assert len(res) == 1
    assert res.table["peak"][0] == pytest.approx(15.8, rel=0.03)
    assert res.table["onset"][0] == pytest.approx(12.0, abs=0.25)


def test_peak_is_the_maximum_up_to_the_end():
    # a press that dips by 4 N (40 % of its increase, less than release_pct) half-way and then
    # goes higher: one event, peak 15.8 N
    t = np.arange(0, 20, 1e-3)
    rng = np.random.default_rng(1)
    x = (10 * smooth((t - 5) / 0.5) - 4 * smooth((t - 6.5) / 0.3) + 9.8 * smooth((t - 7.5) / 0.5)
         - 15.8 * smooth((t - 9.5) / 0.5)) + rng.normal(0, 0.05, len(t))
    res = ReactionDetector().detect(t, x)
    assert len(res) == 1
    assert res.table["peak"][0] == pytest.approx(15.8, abs=0.15)
    assert res.table["peak_time"][0] > 7.5
    # the end: fallen by 50 % of the increase (release_pct) on the last fall, smooth(u) = 0.5
    assert res.table["end"][0] == pytest.approx(9.5 + 0.5 * math.acos(1 - 2 * 0.5) / math.pi, abs=0.05)


def test_a_re_press_after_a_partial_release_is_a_new_event_from_the_lowest_point():
    # up to 23 N, down to 4 N (a fall by 83 % of the increase), up again to 21 N: two events,
    # the second from 4 N with its onset where it leaves 4 N (issue 27: 2.2 s late, 3.9 N before)
    t = np.arange(0, 30, 1e-3)
    rng = np.random.default_rng(2)
    x = (23 * smooth((t - 5) / 1.0) - 19 * smooth((t - 9) / 1.0) + 17 * smooth((t - 10.2) / 1.0)
         - 21 * smooth((t - 15) / 1.0)) + rng.normal(0, 0.05, len(t))
    res = ReactionDetector().detect(t, x)
    assert len(res) == 2
    assert res.table["onset"][1] == pytest.approx(10.2, abs=0.15)  # the re-press starts at 10.2 s
    assert res.table["baseline"][1] == pytest.approx(4.0, abs=0.5)  # the level it rests at down there
    assert res.table["increase"][1] == pytest.approx(17.0, abs=0.5)
    assert res.table["end"][0] < res.table["onset"][1]
    # a release_pct above the fall's share keeps it one event
    one = ReactionDetector(release_pct=90.0).detect(t, x)
    assert len(one) == 1 and one.table["peak"][0] == pytest.approx(23.0, abs=0.3)


def test_negative_baseline_gives_positive_increases_and_no_invert_hint():
    log = simulate("press-task", seed=6, duration=60.0, offset=-12.0, noise=0.3)
    res = detect_press(log)
    assert len(res) >= 5
    assert np.all(res.table["increase"] > 0) and np.all(res.table["baseline"] < 0)
    assert np.all(np.isnan(res.table["increase_pct"]))  # no relative test from below zero
    assert not any("invert" in n for n in res.notes)


def test_constant_signal_is_an_explicit_empty_result():
    t = np.arange(0, 10, 0.01)
    res = ReactionDetector().detect(t, np.full(len(t), -4.0))
    assert not res.found and any("constant" in n for n in res.notes)
    assert res.thresholds["noise_sd"] == 0.0


@pytest.mark.parametrize("param,value", [("noise", 0.0), ("noise", -1.0), ("threshold", 0.0),
                                         ("threshold", -2.0), ("min_snr", 0.0), ("min_increase", -1.0)])
def test_bad_levels_are_usage_errors(param, value):
    t = np.arange(0, 10, 0.01)
    with pytest.raises(UsageError, match=param):
        ReactionDetector(**{param: value}).detect(t, np.sin(t))


# --------------------------------------------------------------------------- the kind rule (docs/method.md §6)
def test_first_change_in_the_window_decides():
    # robot jumps at 9.6 and 9.9 s, the human changes at 9.75 s, the grip rises at 10.0 s
    fs = 250.0
    t = np.arange(0, 16, 1 / fs)
    rng = np.random.default_rng(2)
    grip = 10 + rng.normal(0, 0.05, len(t)) + 5 * (smooth((t - 10.0) / 0.1) - smooth((t - 11.0) / 0.3))
    robot = rng.normal(0, 0.02, len(t)) + 8 * smooth((t - 9.6) / 0.03) + 8 * smooth((t - 9.9) / 0.03)
    human = 12 + rng.normal(0, 0.02, len(t)) + 6 * smooth((t - 9.75) / 0.03)
    res = ReactionDetector().detect(t, grip, human=(t, human), robot=(t, robot))
    assert list(res.table["kind"]) == ["unexpected"]
    assert res.table["latency"][0] == pytest.approx(0.4, abs=0.04)
    assert res.table["robot_event"][0] == pytest.approx(9.6, abs=0.03)
    # the human first in the window: human_initiated, and no robot latency
    res = ReactionDetector(max_latency=0.3).detect(t, grip, human=(t, human), robot=(t, robot))
    assert list(res.table["kind"]) == ["human_initiated"] and math.isnan(res.table["latency"][0])


# --------------------------------------------------------------------------- press-task, Done-when figures
PRESS_CONFIGS = [  # (noise, offset, drift): clean to noisy, positive, zero, negative and drifting baselines
    (0.05, 0.0, 0.5), (0.05, -8.0, 3.0), (0.3, 4.0, 1.0), (0.3, -15.0, 3.0), (1.0, 0.0, 1.0), (1.0, -6.0, 3.0),
]


@pytest.mark.parametrize("noise,offset,drift", PRESS_CONFIGS)
def test_press_task_with_default_options(noise, offset, drift):
    """Issue 14's Done-when over ramps 0.3-3 s, peaks 3-40 N, noise 0.05-1 N: recall and
    precision >= 0.95, every matched increase within 10 % of the true one, onsets within 0.25 s."""
    n_true = n_det = n_match = 0
    for seed in (0, 1):
        log = simulate("press-task", seed=seed, duration=120.0, noise=noise, offset=offset, drift=drift)
        truth = log.truth["reactions"].columns
        res = detect_press(log)
        pairs = matched(res, truth)
        n_true, n_det, n_match = n_true + len(truth["onset"]), n_det + len(res), n_match + len(pairs)
        for i, j in pairs:
            assert abs(res.table["onset"][i] - truth["onset"][j]) <= 0.25
            assert res.table["increase"][i] == pytest.approx(truth["increase"][j], rel=0.10), (seed, j)
        assert np.all(res.table["increase"] > 0)
    assert n_true >= 25
    assert n_match / n_true >= 0.95 and n_match / n_det >= 0.95


def test_grasp_reaction_figures_hold():
    """The thesis-style fast reactions: precision and recall >= 0.99, kind accuracy 1.0."""
    det = true = match = kind_ok = 0
    for seed in (0, 1, 2):
        log = simulate("grasp-reaction", seed=seed, duration=120.0)
        g, r = log.streams["grip"], log.streams["robot"]
        res = ReactionDetector().detect(g.time, g.signals["force"], human=(r.time, r.signals["F_H"]),
                                        robot=(r.time, r.signals["F_R"]))
        sc = score_reactions(res.table, log.truth["reactions"].columns, 0.1)
        det, true, match = det + sc["detected"], true + sc["true"], match + sc["matched"]
        kind_ok += round(sc["kind_accuracy"] * sc["matched"])
    assert match / det >= 0.99 and match / true >= 0.99
    assert kind_ok == match


# --------------------------------------------------------------------------- the press-task scenario
def test_press_task_scenario_truth_and_determinism():
    a = simulate("press-task", seed=3, duration=40.0, offset=-5.0)
    b = simulate("press-task", seed=3, duration=40.0, offset=-5.0)
    fa, fb = a.streams["ft"].signals["Fz"], b.streams["ft"].signals["Fz"]
    assert np.array_equal(fa, fb)
    truth = a.truth["reactions"].columns
    for col in ("onset", "peak_time", "peak", "baseline", "increase", "end", "ramp", "task", "kind"):
        assert col in truth
    assert np.all(truth["onset"] < truth["peak_time"]) and np.all(truth["peak_time"] < truth["end"])
    assert np.all(truth["end"][:-1] < truth["onset"][1:])  # events never overlap
    assert np.all((truth["ramp"] >= 0.3) & (truth["ramp"] <= 3.0))
    assert np.all((truth["increase"] >= 3.0 * 0.9) & (truth["increase"] <= 40.0 * 1.15 + 0.5))
    assert set(truth["task"]) <= {"press", "wipe", "peel"}
    assert a.meta["grasp_force_signal"] == "ft/Fz"
    t = a.streams["ft"].time
    rest = np.ones(len(t), dtype=bool)
    for on, end in zip(truth["onset"], truth["end"]):
        rest &= ~((t >= on) & (t <= end))
    assert np.median(fa[rest]) < -3.0  # the baseline sits below zero


@pytest.mark.parametrize("option,value", [("ramp", (0.01, 1.0)), ("peak", (0.0, 3.0)), ("noise", -1.0),
                                          ("tasks", "press,jump"), ("duration", 5.0), ("rest", (3.0, 1.0))])
def test_press_task_rejects_bad_options(option, value):
    with pytest.raises(UsageError, match=option):
        simulate("press-task", seed=0, **{option: value})


# --------------------------------------------------------------------------- one's own labels (--truth)
def test_read_truth_csv(tmp_path):
    p = tmp_path / "labels.csv"
    p.write_text("onset,kind,comment\n1.5,unexpected,first\n 4.25 ,human_initiated,\n")
    got = read_truth_csv(p)
    assert got["onset"].tolist() == [1.5, 4.25] and got["kind"].tolist() == ["unexpected", "human_initiated"]
    p.write_text("onset\n")
    assert read_truth_csv(p)["onset"].tolist() == [] and "kind" not in read_truth_csv(p)


@pytest.mark.parametrize("text,needle", [("time,kind\n1,unknown\n", "no 'onset' column"),
                                         ("onset\n1.0\nabc\n", "line 3: onset 'abc'"),
                                         ("onset\n1.0\n\n2\n", None),
                                         ("onset\nnan\n", "not a number"),
                                         ("onset,kind\n1.0,surprised\n", "unknown kind 'surprised'")])
def test_bad_truth_csv_is_a_data_error(tmp_path, text, needle):
    p = tmp_path / "labels.csv"
    p.write_text(text)
    if needle is None:  # a blank line is no row (csv skips it)
        assert read_truth_csv(p)["onset"].tolist() == [1.0, 2.0]
        return
    with pytest.raises(DataError, match=needle):
        read_truth_csv(p)


def test_score_without_kind_labels_scores_onsets_only():
    table = {"onset": np.array([1.0, 5.02, 9.0]), "kind": np.array(["unknown"] * 3, dtype=object),
             "direction": np.array(["rise"] * 3, dtype=object)}
    sc = score_reactions(table, {"onset": np.array([1.05, 5.0])}, 0.1)
    assert (sc["matched"], sc["precision"], sc["recall"]) == (2, 2 / 3, 1.0)
    assert sc["onset_error_mean_s"] == pytest.approx((-0.05 + 0.02) / 2)
    assert math.isnan(sc["kind_accuracy"]) and sc["per_kind"] == {}


@pytest.fixture
def press_log(tmp_path):
    path = tmp_path / "press.h5"
    write_log(path, simulate("press-task", seed=2, duration=60.0, noise=0.3, offset=-4.0))
    return path


def test_cli_truth_csv_scores_like_score(cli, press_log, tmp_path):
    with open_log(press_log) as r:
        truth = r.read_table("/truth/reactions")
    labels = tmp_path / "labels.csv"
    labels.write_text("onset,kind\n" + "".join(f"{float(o)!r},{k}\n" for o, k in zip(truth["onset"], truth["kind"])))
    a = cli("detect-reactions", press_log, "-o", tmp_path / "a.h5", "--truth", labels, "--tolerance", "0.25",
            "--json")
    b = cli("detect-reactions", press_log, "-o", tmp_path / "b.h5", "--score", "--tolerance", "0.25", "--json")
    assert a.exit_code == 0 and b.exit_code == 0, a.output + b.output
    sa, sb = json.loads(a.stdout)["score"], json.loads(b.stdout)["score"]
    assert sa == sb and sa["recall"] >= 0.95 and sa["precision"] >= 0.95
    human = cli("detect-reactions", press_log, "-o", tmp_path / "c.h5", "--truth", labels)
    assert f"score vs {labels}" in human.output
    with open_log(tmp_path / "a.h5") as r:
        attrs = r.group_attrs("/reactions")
    assert json.loads(attrs["score"]) == sa


@pytest.mark.parametrize("text,code,needle", [("time\n1.0\n", 3, "no 'onset' column"),
                                              ("onset\n1.0\nsoon\n", 3, "'soon' is not a number")])
def test_cli_bad_truth_csv(cli, press_log, tmp_path, text, code, needle):
    labels = tmp_path / "labels.csv"
    labels.write_text(text)
    out = tmp_path / "o.h5"
    res = cli("detect-reactions", press_log, "-o", out, "--truth", labels)
    assert res.exit_code == code and needle in res.output and not out.exists()
    assert res.output.count("\n") == 1 and res.output.startswith("error: ")


def test_cli_truth_file_missing(cli, press_log, tmp_path):
    res = cli("detect-reactions", press_log, "-o", tmp_path / "o.h5", "--truth", tmp_path / "none.csv")
    assert res.exit_code == 2 and "truth CSV does not exist" in res.output and "none.csv" in res.output


@pytest.mark.parametrize("args,needle", [(["--noise", "0"], "--noise"), (["--threshold", "-1"], "--threshold"),
                                         (["--min-increase", "-0.5"], "--min-increase"),
                                         (["--min-snr", "0"], "--min-snr")])
def test_cli_bad_levels(cli, press_log, tmp_path, args, needle):
    out = tmp_path / "o.h5"
    res = cli("detect-reactions", press_log, "-o", out, *args)
    assert res.exit_code == 2 and needle in res.output and not out.exists()


def test_cli_nothing_found_names_levels_and_options(cli, press_log, tmp_path):
    res = cli("detect-reactions", press_log, "-o", tmp_path / "o.h5", "--min-increase", "500")
    assert res.exit_code == 0, res.output
    line = next(x for x in res.output.splitlines() if x.startswith("no reaction found"))
    for needle in ("noise SD", "sensor noise", "first differences", "--noise", "threshold", "--threshold", "--k",
                   "minimum increase 500", "--min-increase", "--min-snr"):
        assert needle in line, needle
    summary = json.loads(cli("detect-reactions", press_log, "-o", tmp_path / "p.h5", "--min-increase", "500",
                             "--json").stdout)
    assert summary["count"] == 0 and summary["nothing_found"].startswith("no reaction found: noise SD")
    assert "min_increase" in summary["nothing_found"]  # the library names parameters, not flags


def test_cli_noise_option_sets_the_level(cli, press_log, tmp_path):
    res = cli("detect-reactions", press_log, "-o", tmp_path / "o.h5", "--noise", "0.3", "--json", "--verbose")
    th = json.loads(res.stdout)["thresholds"]
    assert th["sensor_noise_sd"] == 0.3 and th["noise_sd"] == pytest.approx(0.3 * th["noise_gain"])


def test_simulate_press_task_cli(cli, tmp_path):
    out = tmp_path / "p.h5"
    res = cli("simulate", "press-task", "-o", out, "--seed", "1", "--set", "duration=30", "--set", "offset=-2")
    assert res.exit_code == 0, res.output
    with open_log(out) as r:
        truth = r.read_table("/truth/reactions")
        assert r.meta["grasp_force_signal"] == "ft/Fz"
    assert {"onset", "peak", "end", "increase"} <= set(truth) and len(truth["onset"]) >= 2


def test_press_figure_legend_never_covers_the_data(tmp_path):
    import robconf

    res = robconf.detect_reactions(robconf.simulate("press-task", seed=3, duration=40.0), score=True)
    fig, axes = res.plot()
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    for ax in axes:
        legend = ax.get_legend()
        assert legend is not None
        box, area = legend.get_window_extent(renderer), ax.get_window_extent(renderer)
        assert box.x0 >= area.x1  # right of the panel, outside the data area
    import matplotlib.pyplot as plt

    plt.close(fig)
