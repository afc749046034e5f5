"""The findings paragraphs that open a report, read back and checked against /truth and the results.

Every number a finding writes (take-over and hand-back times, robot-control seconds, the truth
episodes, the latency from each to the response) is recomputed here from the log's own
``/truth`` tables and the role-change series, independently of :mod:`robconf.report.findings`.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import robconf
from robconf.report import build_report
from robconf.report.findings import Episode, compare_with_truth, kind_label, names, seconds

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def roles_logs(tmp_path_factory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("findings")
    paths = {}
    for name in ("role-change-poor", "teleop-poor", "anbot-blasting-normal"):
        with robconf.read_log(REPO / "sample_logs" / f"{name}.h5") as log:
            conf = robconf.score(log)
            paths[name] = log.with_results(conf, robconf.roles(conf)).save(out / f"{name}-roles.h5")
    return paths


def _robot_spans(path: Path) -> tuple[list[tuple[float, float]], float]:
    """Take-over and hand-back times straight from the leader series, and the robot-control seconds."""
    with robconf.read_log(path) as log:
        g = log.group("/roles").datasets
        t, leader = np.asarray(g["time"]), np.asarray(g["leader"]) == 1
        step = float(np.median(np.diff(t)))
    edges = np.flatnonzero(np.diff(np.r_[False, leader, False].astype(int)))
    spans = [(float(t[a]), float(t[b]) if b < len(t) else float(t[-1]) + step) for a, b in zip(edges[::2], edges[1::2])]
    return spans, float(leader.sum()) * step


def _nums(pattern: str, text: str) -> list[float]:
    return [float(v) for v in re.findall(pattern, text)]


def test_role_change_findings_match_the_truth_and_the_series(roles_logs):
    path = roles_logs["role-change-poor"]
    report = build_report([path])
    text = report.findings[str(path)]
    assert f'data-log="{path.name}"' in report.html and text.split(".")[0] in report.html
    spans, robot_s = _robot_spans(path)
    assert len(spans) == 2
    assert _nums(r"took control at ([\d.]+) s", text) == [round(a, 1) for a, _ in spans]
    assert _nums(r"handed back at ([\d.]+) s", text) == [round(b, 1) for _, b in spans]
    assert _nums(r"([\d.]+) s of robot control", text) == [round(robot_s, 1)]
    with robconf.read_log(path) as log:
        stray = log.table("/truth/stray")
    starts, ends = [float(v) for v in stray["start"]], [float(v) for v in stray["end"]]
    truth_spans = re.findall(r"(\d+\.\d) s–(\d+\.\d) s", text)
    assert [(float(a), float(b)) for a, b in truth_spans] == [(round(a, 1), round(b, 1)) for a, b in zip(starts, ends)]
    assert _nums(r"([\d.]+) s in all", text) == [round(sum(e - s for s, e in zip(starts, ends)), 1)]
    latencies = _nums(r"took over ([\d.]+) s after", text)
    releases = _nums(r"ended ([\d.]+) s after it ended", text)
    for lat, rel, (a, b), s, e in zip(latencies, releases, spans, starts, ends, strict=True):
        assert lat == pytest.approx(a - s, abs=0.051)
        assert rel == pytest.approx(b - e, abs=0.051)
    assert "0 missed, no false alarm" in text
    # the reading of this log: 1.7 s to take over, 7.5 s and 16 s to hand back, 28.4 s in all
    assert latencies[0] == 1.7 and releases == [7.5, 16.0] and round(robot_s, 1) == 28.4


def test_misses_and_false_alarms_are_counted_from_the_truth(roles_logs):
    path = roles_logs["teleop-poor"]
    text = build_report([path]).findings[str(path)]
    spans, _ = _robot_spans(path)
    with robconf.read_log(path) as log:
        mis = log.table("/truth/misbehaviour")
    episodes = list(zip(mis["start"], mis["end"]))
    answered = [any(a <= e + 3.0 and b > s for a, b in spans) for s, e in episodes]
    assert _nums(r"(\d+) missed", text) == [answered.count(False)]
    alarms = [a for a, b in spans if not any(a <= e + 3.0 and b > s for s, e in episodes)]
    if alarms:
        assert f"{len(alarms)} false alarm" in text
        assert _nums(r"false alarms? \(at ([\d.]+) s", text)[0] == round(alarms[0], 1)
    else:
        assert "no false alarm" in text


def test_a_normal_operator_is_reported_as_keeping_control(roles_logs):
    path = roles_logs["anbot-blasting-normal"]
    text = build_report([path]).findings[str(path)]
    assert "The human kept control throughout" in text and "no false alarm" in text
    assert "simulated anbot-blasting (operator normal), 60.0 s." in text


def test_reaction_and_orientation_findings_against_truth(tmp_path):
    with robconf.read_log(REPO / "sample_logs" / "grasp-reaction.h5") as log:
        detected = log.with_results(robconf.detect_reactions(log, score=True)).save(tmp_path / "r.h5")
        n_true = len(log.table("/truth/reactions")["onset"])
    text = build_report([detected]).findings[str(detected)]
    found = re.search(r"(\d+) of (\d+) reactions found", text)
    assert found and int(found.group(2)) == n_true
    with robconf.read_log(detected) as log:
        onsets = [round(float(v), 1) for v in log.table("/reactions")["onset"]]
    assert _nums(r"(\d+\.\d) s", text.split("onsets at ")[1].split(";")[0]) == onsets[:8]


def test_compare_with_truth_by_hand():
    episodes = [Episode(0.5, 3.0, "a"), Episode(10.0, 12.0, "b")]
    cmp = compare_with_truth([(1.0, 5.0), (20.0, 22.0)], episodes)
    assert cmp.matched[0].latency == 0.5 and cmp.matched[0].release == 2.0
    assert cmp.misses == [episodes[1]] and cmp.false_alarms == [(20.0, 22.0)]
    # already in control when the episode begins: latency 0
    assert compare_with_truth([(0.0, 4.0)], episodes[:1]).matched[0].latency == 0.0
    # a response just after the grace is a false alarm and the episode a miss
    late = compare_with_truth([(15.1, 16.0)], episodes[1:], grace=3.0)
    assert late.misses and late.false_alarms == [(15.1, 16.0)]


def test_words():
    assert names(["a"]) == "a" and names(["a", "b"]) == "a and b" and names(["a", "b", "c"]) == "a, b and c"
    assert seconds(3.14159) == "3.1 s"
    assert kind_label("unexpected", "robot/F_R") == "unexpected"
    assert kind_label("unexpected", "giver/Fz") == "after giver/Fz"
    assert kind_label("human_initiated", "robot/F_R") == "human-initiated"
