"""``robconf evaluate`` / :func:`robconf.evaluation.evaluate` (docs/method.md §13).

The counts are checked against a plain reference written here from ``/truth`` and
``/roles/changes`` (loops over episodes and changes, nothing shared with the module).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import robconf
from robconf.evaluation import evaluate, read_labels_csv, truth_episodes
from robconf.exceptions import DataError

WITHIN = 5.0


def _roles_log(tmp_path, scenario, seed, operator, faults=(), c_thresh=None):
    log = robconf.simulate(scenario, seed=seed, duration=60.0, operator=operator, faults=list(faults))
    spec = robconf.read_spec(f"configs/{scenario}.yaml")
    conf = robconf.score(log, spec)
    roles = robconf.roles(conf, spec, **({} if c_thresh is None else {"c_thresh": c_thresh}))
    return str(log.with_results(conf, roles).save(tmp_path / f"{scenario}-{operator}-{seed}.h5"))


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("evaluate")
    return [
        _roles_log(tmp, "anbot-blasting", 3, "poor"),
        _roles_log(tmp, "anbot-blasting", 4, "normal", c_thresh=0.9),  # strict: false take-overs
        _roles_log(tmp, "role-change", 2, "poor", faults=["frozen=robot/blast_point@20:30"]),
    ]


def _reference(path, within=WITHIN):
    """Plain per-episode and per-change loops over /truth and /roles/changes."""
    with robconf.read_log(path) as log:
        episodes = []
        for name in ("misbehaviour", "stray", "faults"):
            if log.has(f"/truth/{name}"):
                t = log.table(f"/truth/{name}")
                for i in range(len(t["start"])):
                    if math.isfinite(t["start"][i]):
                        episodes.append((float(t["start"][i]), float(t["end"][i])))
        ch = log.table("/roles/changes")
        changes = [(float(ch["time"][i]), str(ch["to"][i])) for i in range(len(ch["time"]))]
        d = log.group("/roles").datasets
        time, leader = np.asarray(d["time"]), np.asarray(d["leader"])
    caught, latencies = 0, []
    for start, _end in episodes:
        leader_at_start = "human"
        for t, to in changes:
            if t <= start:
                leader_at_start = to
        if leader_at_start == "robot":
            caught += 1
            latencies.append(0.0)
            continue
        for t, to in changes:
            if to == "robot" and start <= t <= start + within:
                caught += 1
                latencies.append(t - start)
                break
    false = 0
    for t, to in changes:
        if to == "robot" and not any(s <= t <= max(e, s + within) for s, e in episodes):
            false += 1
    step = time[1] - time[0]
    robot_in = robot_out = 0.0
    for k in range(len(time)):
        dt = (time[k + 1] - time[k]) if k + 1 < len(time) else step
        if leader[k] == 1:
            if any(s <= time[k] < e for s, e in episodes):
                robot_in += dt
            else:
                robot_out += dt
    return {"episodes": len(episodes), "caught": caught, "false_takeovers": false,
            "takeovers": sum(to == "robot" for _, to in changes), "latencies": latencies,
            "robot_time_in": robot_in, "robot_time_out": robot_out}


def test_counts_equal_a_plain_reference(logs):
    result = evaluate(logs)
    assert [row["log"] for row in result.logs] == logs
    total_false = 0
    for path, row in zip(logs, result.logs, strict=True):
        ref = _reference(path)
        for key in ("episodes", "caught", "false_takeovers", "takeovers"):
            assert row[key] == ref[key], (path, key)
        assert row["missed"] == ref["episodes"] - ref["caught"]
        assert row["robot_time_in"] == pytest.approx(ref["robot_time_in"], abs=1e-9)
        assert row["robot_time_out"] == pytest.approx(ref["robot_time_out"], abs=1e-9)
        mine = [e["latency"] for e in result.episodes if e["log"] == path and e["caught"]]
        assert sorted(mine) == pytest.approx(sorted(ref["latencies"]))
        total_false += ref["false_takeovers"]
    assert result.overall["false_takeovers"] == total_false
    assert result.overall["episodes"] == sum(row["episodes"] for row in result.logs)
    # the cases exercise what they should: episodes caught and missed, and false take-overs
    assert result.overall["caught"] > 0 and result.overall["false_takeovers"] > 0


def test_within_changes_what_counts_as_caught(logs):
    wide, narrow = evaluate(logs, within=30.0), evaluate(logs, within=0.5)
    assert narrow.overall["caught"] <= evaluate(logs).overall["caught"] <= wide.overall["caught"]
    for path, row in zip(logs, narrow.logs, strict=True):
        assert row["caught"] == _reference(path, within=0.5)["caught"]


def test_truth_episodes_read_every_simulator(logs):
    with robconf.read_log(logs[2]) as log:
        ep = truth_episodes(log)
        stray = log.table("/truth/stray")
    assert set(ep.source) == {"stray", "faults"}
    assert len(ep) == len(stray["start"]) + 1
    assert "frozen robot/blast_point" in list(ep.kind)
    assert list(ep.start) == sorted(ep.start)


def test_labels_csv_replace_the_truth(logs, tmp_path):
    csv = tmp_path / "labels.csv"
    name = logs[0].rsplit("/", 1)[-1]
    csv.write_text(f"log,start,end,kind\n{name},0.0,60.0,everything\n")
    result = evaluate(logs[:2], truth=csv)
    first, second = result.logs
    assert first["episodes"] == 1 and first["false_takeovers"] == 0
    assert second["episodes"] == 0 and second["false_takeovers"] == second["takeovers"]
    assert read_labels_csv(csv)[name].kind.tolist() == ["everything"]


def test_frames_csv_and_figure(logs, tmp_path):
    result = evaluate(logs)
    frame = result.to_frame()
    assert frame["caught"].tolist() == [row["caught"] for row in result.logs]
    assert len(result.to_frame(per="episode")) == result.overall["episodes"]
    fig, ax = result.plot()
    gids = {a.get_gid() for a in ax.get_children()} | {line.get_gid() for line in ax.lines}
    assert {"takeover", "false-takeover", "robot"} <= gids
    import matplotlib.pyplot as plt

    plt.close(fig)


def test_cli_table_csv_json_and_plot(cli, logs, tmp_path):
    out, fig = tmp_path / "eval.csv", tmp_path / "eval.png"
    r = cli("evaluate", *logs, "-o", out, "--plot", fig, "--json")
    assert r.exit_code == 0, r.output
    summary = json.loads(r.stdout)
    assert summary["overall"]["caught"] == evaluate(logs).overall["caught"]
    lines = out.read_text().splitlines()
    assert lines[0].startswith("log,subject,episodes,caught") and len(lines) == 1 + len(logs)
    assert fig.stat().st_size > 0
    r = cli("evaluate", logs[0])
    assert r.exit_code == 0 and "episodes caught" in r.stdout


def _one_line_error(r, code, text):
    assert r.exit_code == code, r.output
    lines = [line for line in r.output.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:") and text in lines[0], r.output
    assert "Traceback" not in r.output


def test_bad_inputs(cli, logs, tmp_path):
    scored = tmp_path / "scored.h5"
    log = robconf.simulate("anbot-blasting", seed=1, duration=20.0)
    log.with_results(robconf.score(log, robconf.read_spec("configs/anbot-blasting.yaml"))).save(scored)
    _one_line_error(cli("evaluate", scored), 3, "no /roles")
    bad = tmp_path / "bad.csv"
    bad.write_text("log,begin,end\nx.h5,1,2\n")
    _one_line_error(cli("evaluate", logs[0], "--truth", bad), 3, "no 'start' column")
    bad.write_text("log,start,end\nx.h5,abc,2\n")
    _one_line_error(cli("evaluate", logs[0], "--truth", bad), 3, "line 2: start 'abc'")
    bad.write_text("log,start,end\nx.h5,3,2\n")
    _one_line_error(cli("evaluate", logs[0], "--truth", bad), 3, "before start")
    bad.write_text("log,start,end\nnot-a-log.h5,1,2\n")
    _one_line_error(cli("evaluate", logs[0], "--truth", bad), 3, "labels name none of the logs")
    _one_line_error(cli("evaluate", logs[0], "--truth", tmp_path / "missing.csv"), 2, "does not exist")
    _one_line_error(cli("evaluate", logs[0], "--within", "0"), 2, "within")
    out = tmp_path / "never.csv"
    _one_line_error(cli("evaluate", logs[0], "-o", logs[0]), 2, "")
    assert not out.exists()
    with robconf.read_log(logs[0]) as log:
        assert log.has("/roles")  # the input is untouched


def test_a_log_without_truth_needs_labels(tmp_path):
    log = robconf.simulate("grasp-reaction", seed=1, duration=10.0)
    with pytest.raises(DataError, match="no /truth episodes"):
        truth_episodes(log)


def test_simulate_seeds_writes_one_log_per_seed_with_its_seed_and_subject(cli, tmp_path):
    r = cli("simulate", "anbot-blasting", "--seeds", "2-3,7", "--operator", "poor", "--duration", "20",
            "-o", str(tmp_path / "{operator}-{seed}.h5"), "--json")
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["seeds"] == [2, 3, 7]
    subjects = set()
    for seed in (2, 3, 7):
        with robconf.read_log(tmp_path / f"poor-{seed}.h5") as log:
            assert log.meta["seed"] == seed
            subjects.add(log.meta["subject"])
            # the same log as --seed N writes
            one = robconf.simulate("anbot-blasting", seed=seed, operator="poor", duration=20.0)
            np.testing.assert_array_equal(log.signal("robot/manipulability").values,
                                          one.signal("robot/manipulability").values)
    assert subjects == {"poor-operator-s2", "poor-operator-s3", "poor-operator-s7"}


@pytest.mark.parametrize(("args", "text"), [
    (["--seeds", "1-3", "-o", "{d}/same.h5"], "has no {seed}"),
    (["--seeds", "3-1", "-o", "{d}/{seed}.h5"], "runs backwards"),
    (["--seeds", "1,1", "-o", "{d}/{seed}.h5"], "twice"),
    (["--seeds", "x", "-o", "{d}/{seed}.h5"], "'x' is not a seed"),
    (["--seeds", "1-2", "-o", "{d}/{nope}-{seed}.h5"], "unknown placeholder {nope}"),
    (["--seeds", "1-2", "-o", "-"], "stdout"),
    (["--seeds", "1-2", "--seed", "4", "-o", "{d}/{seed}.h5"], "--seed and --seeds"),
])
def test_simulate_seeds_bad_usage(cli, tmp_path, args, text):
    r = cli("simulate", "anbot-blasting", "--duration", "20", *[a.replace("{d}", str(tmp_path)) for a in args])
    _one_line_error(r, 2, text)
    assert not list(tmp_path.iterdir())
