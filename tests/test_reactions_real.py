"""Reactions on real force and on the real shapes (issue 27, docs/method.md §6): the LASA rim-wiping
record's five presses, the press-task shapes (dips, two-step rises, drifts, re-presses, touches,
smoothed signals), the task-scale minimum increase, increase_pct from rest, the invert note, and
grasp reactions in a log with release periods.

The rim record is read with scipy directly from ``tests/data/lasa-rim-wiping`` (SimPL-2.0, see its
README and licence there) and written as a robconf log, so the test does not depend on the importer.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from robconf.io import write_log
from robconf.logdata import LogData, Stream
from robconf.reactions import ReactionDetector, score_reactions
from robconf.reactions.table import _match
from robconf.simulation import simulate

RIM = Path(__file__).parent / "data" / "lasa-rim-wiping" / "demos_rim_processed_data.mat"

# Record 5's presses from the folder's README: (rise start by eye, 50 % crossing computed).
# Press 1 climbs out of a dip whose trough is at 1.35 s: its window opens 0.1 s before the trough.
RIM_PRESSES = [(2.0, 3.14), (13.6, 14.88), (25.8, 27.03), (34.2, 35.19), (44.0, 45.10)]
RIM_WINDOWS = [(1.35 - 0.1 if i == 0 else start - 0.5, half + 0.1) for i, (start, half) in enumerate(RIM_PRESSES)]


def rim_record(index: int = 5) -> tuple[np.ndarray, np.ndarray]:
    """Time (k·dt) and f_z (row 9 of X, N) of one record of the rim file."""
    from scipy.io import loadmat

    rec = loadmat(RIM)["proc_data"][0, index]
    x = np.asarray(rec["X"][0, 0], dtype=np.float64)
    dt = float(np.asarray(rec["dt"][0, 0]).ravel()[0])
    return np.arange(x.shape[1]) * dt, x[9]


@pytest.fixture(scope="module")
def rim_log(tmp_path_factory) -> Path:
    t, fz = rim_record()
    path = tmp_path_factory.mktemp("rim") / "rim5.h5"
    write_log(path, LogData(streams={"ft": Stream(time=t, signals={"f_z": fz}, units={"f_z": "N"})},
                            meta={"grasp_force_signal": "ft/f_z", "notes": "LASA rim wiping, record 5"}))
    return path


def test_rim_record_5_gives_exactly_the_five_presses(cli, rim_log, tmp_path):
    """Done-when: default options with --invert only: the five presses, each onset between 0.5 s
    before its rise start (press 1: 0.1 s before the trough) and 0.1 s after its half crossing."""
    res = cli("detect-reactions", rim_log, "--invert", "-o", tmp_path / "o.h5", "--json")
    assert res.exit_code == 0, res.output
    summary = json.loads(res.stdout)
    onsets = [e["onset"] for e in summary["events"]]
    assert len(onsets) == 5, onsets
    for onset, (lo, hi) in zip(onsets, RIM_WINDOWS):
        assert lo <= onset <= hi, (onset, lo, hi)
    assert all(e["direction"] == "rise" and e["increase"] > 15.0 for e in summary["events"])
    # the re-press (4) starts from the partial release's 4 N, so its percentage means something
    assert summary["events"][3]["baseline"] == pytest.approx(4.2, abs=0.5)
    assert math.isfinite(summary["events"][3]["increase_pct"])
    assert not any("invert" in n for n in summary["notes"])  # never when --invert is given
    th = summary["thresholds"]
    assert th["task_scale_bound"] == pytest.approx(0.1 * th["robust_range"])
    assert th["bounds_used"]["task scale"] == 4 and th["bounds_used"]["relative"] == 1
    assert any("10 % of the robust range" in n for n in summary["notes"])
    assert any(n.startswith("increase_pct is NaN for 4 of 5") for n in summary["notes"])


def test_rim_record_without_invert_says_the_events_are_falls(cli, rim_log, tmp_path):
    res = cli("detect-reactions", rim_log, "-o", tmp_path / "o.h5", "--json")
    summary = json.loads(res.stdout)
    assert summary["count"] >= 3
    assert any("invert=True analyses them" in n for n in summary["notes"])


def test_rim_small_bumps_below_the_task_scale_are_not_events():
    """The record's own bumps under 10 % of its range never become events, whatever the noise
    estimate (a smoothed record: sensor noise of a few mN)."""
    t, fz = rim_record()
    res = ReactionDetector().detect(t, -fz, inverted=True)
    assert res.thresholds["noise_sd"] < 0.05
    assert np.all(res.table["increase"] >= res.thresholds["task_scale_bound"])
    # --min-increase replaces the whole bound: from rest the events are held to it alone
    low = ReactionDetector(min_increase=0.05).detect(t, -fz, inverted=True)
    assert low.thresholds["min_increase_source"] == "parameter min_increase"
    assert len(low) >= 5 and low.thresholds["bounds_used"]["task scale"] == 0


# --------------------------------------------------------------------------- press-task with the real shapes
SHAPES = "dip,two-step,drift,re-press,touch"
# (noise N, peak range N, offset N, drift N, smooth Hz): SNR (peak / noise) from 5 to 100, raw and smoothed
SHAPE_CONFIGS = [
    (1.0, (5.0, 20.0), 0.0, 1.0, 0.0), (1.0, (5.0, 20.0), -6.0, 2.0, 0.0),
    (0.3, (5.0, 30.0), 0.0, 0.5, 0.0), (0.3, (5.0, 30.0), -10.0, 3.0, 0.0),
    (0.05, (2.0, 5.0), 0.0, 0.3, 0.0), (0.05, (2.0, 5.0), 3.0, 0.5, 0.0),
    (0.3, (5.0, 30.0), -1.0, 1.0, 3.0), (1.0, (8.0, 25.0), 0.0, 1.0, 2.0),
]


def test_press_task_with_every_real_shape():
    """Done-when: 16 logs with every new shape, SNR 5-100: precision = recall = 1.0, every onset
    within max(0.15 s, 10 % of its rise), no touch reported."""
    n_true = n_det = n_match = 0
    shapes_seen: set[str] = set()
    for i, (noise, peak, offset, drift, sm) in enumerate(SHAPE_CONFIGS):
        for seed in (0, 1):
            log = simulate("press-task", seed=seed, duration=120.0, noise=noise, peak=peak, offset=offset,
                           drift=drift, smooth=sm, shapes=SHAPES)
            truth = log.truth["reactions"].columns
            s = log.streams["ft"]
            res = ReactionDetector().detect(s.time, s.signals["Fz"])
            pairs = _match(np.asarray(res.table["onset"]), np.asarray(truth["onset"]), 0.6)
            n_true, n_det, n_match = n_true + len(truth["onset"]), n_det + len(res), n_match + len(pairs)
            for a, b in pairs:
                limit = max(0.15, 0.1 * truth["ramp"][b])
                assert abs(res.table["onset"][a] - truth["onset"][b]) <= limit, (i, seed, truth["shape"][b])
                shapes_seen.add(str(truth["shape"][b]))
            for on in log.truth["touches"].columns["onset"]:
                assert not np.any(np.abs(res.table["onset"] - on) < 0.5), ("touch reported", i, seed, on)
    assert shapes_seen == {"plain", "dip", "two-step", "drift", "re-press"}
    assert n_true >= 200 and n_match == n_true == n_det


def test_press_task_snr_3_slow_corner_is_measured():
    """The noise limit (no target, issue 27): 2.5-3 s ramps to 3-4 N under 1 N of noise. Every
    press is found within 1 s and none is extra; within 0.25 s 22 of 27 (0.81; the rest up to
    0.4 s late: the first few hundred ms of such a ramp rise by less than the noise) — this test
    keeps it from getting worse."""
    n_true = n_det = n_near = found = 0
    for seed in (7, 8):
        log = simulate("press-task", seed=seed, duration=120.0, noise=1.0, offset=-3.0, drift=3.0,
                       ramp=(2.5, 3.0), peak=(3.0, 4.0))
        truth = log.truth["reactions"].columns
        s = log.streams["ft"]
        res = ReactionDetector().detect(s.time, s.signals["Fz"])
        n_true, n_det = n_true + len(truth["onset"]), n_det + len(res)
        n_near += len(_match(np.asarray(res.table["onset"]), np.asarray(truth["onset"]), 0.25))
        found += len(_match(np.asarray(res.table["onset"]), np.asarray(truth["onset"]), 1.0))
    assert found == n_true == n_det
    assert n_near / n_true >= 0.8


def test_press_task_shapes_truth():
    log = simulate("press-task", seed=4, duration=90.0, shapes=SHAPES, noise=0.1)
    truth = log.truth["reactions"].columns
    assert set(truth["shape"]) <= {"plain", "dip", "two-step", "drift", "re-press"}
    assert np.all(np.diff(truth["onset"]) > 0) and np.all(truth["ramp"] > 0)
    re = np.flatnonzero(truth["shape"] == "re-press")
    assert len(re) and len(re) % 2 == 0  # a press and its re-press
    first, second = re[0], re[1]
    assert truth["end"][first] == pytest.approx(truth["onset"][second])  # the first ends where the re-press starts
    assert truth["baseline"][second] > truth["baseline"][first]  # measured from the partial release's level
    touches = log.truth["touches"].columns
    assert len(touches["onset"]) and np.all(touches["amplitude"] < 0.06 * np.max(truth["increase"]))
    sm = simulate("press-task", seed=3, duration=30.0, noise=0.3, smooth=3.0)
    raw = simulate("press-task", seed=3, duration=30.0, noise=0.3)
    assert np.std(np.diff(sm.streams["ft"].signals["Fz"])) < 0.05 * np.std(np.diff(raw.streams["ft"].signals["Fz"]))


@pytest.mark.parametrize("option,value", [("shapes", "dip,hop"), ("smooth", 0.1), ("smooth", 400.0)])
def test_press_task_rejects_bad_shape_options(option, value):
    from robconf.exceptions import UsageError

    with pytest.raises(UsageError, match=option):
        simulate("press-task", seed=0, **{option: value})


# --------------------------------------------------------------------------- levels and notes
def test_task_scale_bound_and_increase_pct_from_rest():
    # presses of 20 N from a 0 N rest, bumps of 0.4 N between them on a clean smooth sensor
    t = np.arange(0, 40, 1e-2)
    x = sum(20 * (smooth_step(t - a, 1.0) - smooth_step(t - a - 4, 1.0)) for a in (5, 15, 25))
    x = x + sum(0.4 * (smooth_step(t - a, 0.3) - smooth_step(t - a - 0.5, 0.3)) for a in (11, 21, 31))
    res = ReactionDetector().detect(t, x + np.random.default_rng(0).normal(0, 0.002, len(t)))
    assert len(res) == 3  # the bumps are 2 % of the 20 N range: under the 10 % bound
    assert np.all(np.isnan(res.table["increase_pct"]))  # from rest: no percentage
    assert res.thresholds["task_scale_bound"] == pytest.approx(2.0, rel=0.05)
    # a rise from a held force keeps its percentage and the relative bound
    held = 10.0 + 2.0 * (smooth_step(t - 20, 0.1) - smooth_step(t - 21, 0.3))
    res = ReactionDetector().detect(t, held + np.random.default_rng(1).normal(0, 0.02, len(t)))
    assert len(res) == 1 and res.table["increase_pct"][0] == pytest.approx(20.0, abs=1.5)
    assert res.thresholds["bounds_used"]["relative"] == 1


def smooth_step(u, width):
    u = np.clip(np.asarray(u) / width, 0.0, 1.0)
    return 0.5 - 0.5 * np.cos(np.pi * u)


def test_invert_note_only_for_returns_and_never_when_inverted():
    t = np.arange(0, 30, 1e-2)
    press = sum(15 * (smooth_step(t - a, 0.8) - smooth_step(t - a - 3, 0.8)) for a in (5, 15))
    noise = np.random.default_rng(3).normal(0, 0.05, len(t))
    negative = ReactionDetector().detect(t, -press + noise)  # presses read negative: rises are releases
    assert negative.thresholds["returns_from_falls"] == len(negative) >= 1
    assert any("invert=True" in n for n in negative.notes)
    assert not any("invert" in n for n in ReactionDetector().detect(t, -press + noise, inverted=True).notes)
    positive = ReactionDetector().detect(t, press + noise - 8.0)  # a sensor offset below zero, presses up
    assert len(positive) == 2 and not any("invert" in n for n in positive.notes)


# --------------------------------------------------------------------------- grasps with release periods
def test_grasp_reactions_with_release_periods():
    """Grasps from rest (force back to 0 between them, 25-40 N) and reactions of 10-12 % of the grasp
    force while holding it: every grasp and reaction found, kinds right. The relative bound must
    be under 10 % for such reactions (min_increase_pct=8; the default 15 % is for the thesis's
    30-100 % reactions), and grip adjustments of 1 % (at the default 2.5 % they are as large as a
    10 % reaction)."""
    det = true = match = kind_ok = 0
    for seed in (0, 1, 2):
        log = simulate("grasp-reaction", seed=seed, duration=240.0, release_periods=True, spacing=14.0,
                       grasp=(25.0, 40.0), reaction_pct=(10.0, 12.0), fluctuation=0.01)
        g, r = log.streams["grip"], log.streams["robot"]
        res = ReactionDetector(min_increase_pct=8.0).detect(
            g.time, g.signals["force"], human=(r.time, r.signals["F_H"]), robot=(r.time, r.signals["F_R"]))
        sc = score_reactions(res.table, log.truth["reactions"].columns, 0.1)
        det, true, match = det + sc["detected"], true + sc["true"], match + sc["matched"]
        kind_ok += round(sc["kind_accuracy"] * sc["matched"])
    assert true >= 90
    assert match / true >= 0.98 and match / det >= 0.98 and kind_ok == match
