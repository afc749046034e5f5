"""The role-change scenario end to end: simulate -> robconf score -> robconf roles."""

from __future__ import annotations

import json

import numpy as np
import pytest


def _pipeline(cli, tmp_path, op, seed, duration=40.0):
    sim = tmp_path / f"{op}{seed}.h5"
    scored = tmp_path / f"{op}{seed}-scored.h5"
    out = tmp_path / f"{op}{seed}-roles.h5"
    for args in (("simulate", "role-change", "-o", sim, "--seed", seed, "--operator", op, "--duration", duration, "-q"),
                 ("score", sim, "-o", scored, "-q"),
                 ("roles", scored, "-o", out, "--json")):
        res = cli(*args)
        assert res.exit_code == 0, (args, res.output)
    return out, json.loads(res.stdout)


@pytest.mark.parametrize("seed", [2, 5])
def test_poor_operator_robot_takes_control_during_each_stray(cli, tmp_path, seed):
    from robconf.io import open_log

    out, summary = _pipeline(cli, tmp_path, "poor", seed)
    with open_log(out) as r:
        stray = r.read_table("/truth/stray")
        changes = r.read_table("/roles/changes")
        leader = r.read_group("/roles").datasets["leader"]
        time = r.read_group("/roles").datasets["time"]
    assert len(stray["start"]) == 2
    to_robot = changes["time"][changes["to"] == "robot"]
    assert len(to_robot) >= 1
    for t in to_robot:  # every take-over answers a stray (within the 2 s window plus the drop)
        assert any(s <= t <= e + 4.0 for s, e in zip(stray["start"], stray["end"])), (t, stray)
    for s, e in zip(stray["start"], stray["end"]):  # and the robot is in control by the end of each stray
        k = np.searchsorted(time, e + 4.0)
        assert leader[min(k, len(leader) - 1)] == 1 or leader[np.searchsorted(time, s):k].any()
    assert summary["changes"][0]["component"] == "blasting_path_accuracy"
    # before the first stray the human leads
    assert not leader[time < stray["start"][0]].any()


@pytest.mark.parametrize("seed", [2, 5])
def test_normal_operator_no_change(cli, tmp_path, seed):
    out, summary = _pipeline(cli, tmp_path, "normal", seed)
    assert summary["changes"] == [] and summary["robot_time_s"] == 0.0


def test_shell_pipe_simulate_score_roles(tmp_path):
    """docs/method.md §8: steps chain with | as well as with files."""
    import subprocess
    import sys

    fig = tmp_path / "roles.png"
    out = tmp_path / "run.h5"
    py = sys.executable
    cmd = (f"{py} -m robconf_cli.main simulate role-change -o - --seed 1 --operator poor --duration 30 -q | "
           f"{py} -m robconf_cli.main score - -o - -q | "
           f"{py} -m robconf_cli.main roles - --plot {fig} -o {out} --json")
    proc = subprocess.run(["bash", "-o", "pipefail", "-c", cmd], capture_output=True, timeout=300)
    assert proc.returncode == 0, proc.stderr.decode()
    summary = json.loads(proc.stdout)
    assert any(c["to"] == "robot" for c in summary["changes"])
    assert fig.read_bytes()[:4] == b"\x89PNG" and (tmp_path / "roles-path.png").exists()
