"""``robconf score --stream``: JSON lines in, one JSON line per update step out, bad lines skipped."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
TASK = REPO / "configs" / "role-change.yaml"


def sample_lines(seed: int = 2) -> tuple[list[str], object]:
    from robconf.simulation import simulate

    log = simulate("role-change", seed=seed, duration=20.0, rate=25.0, operator="poor")
    robot = log.streams["robot"]
    lines = [json.dumps({"t": float(t), "robot/blast_point": robot.signals["blast_point"][i].tolist(),
                         "robot/blast_button": float(robot.signals["blast_button"][i]),
                         "robot/operator_force": robot.signals["operator_force"][i].tolist(), "robot/other": 1})
             for i, t in enumerate(robot.time)]
    return lines, log


def offline(log):
    import robconf

    res = robconf.score(robconf.Log.from_data(log), TASK)
    return res, robconf.roles(res).series


def test_stream_mode_matches_offline_and_skips_bad_lines(cli):
    lines, log = sample_lines()
    bad = ["this is not json", '{"t": null, "robot/blast_button": 1}', '{"t": 3.0, "robot/blast_point": [1, 2, 3]}',
           '{"t": 1.0, "robot/blast_button": 1}', '"just a string"']
    mixed = lines[:100] + bad + lines[100:]
    result = cli("score", "--stream", "--task", str(TASK), input="\n".join(mixed) + "\n")
    assert result.exit_code == 0, result.stderr
    warnings = [ln for ln in result.stderr.splitlines() if ln.startswith("warning: ")]
    assert [w.split(":")[1].strip() for w in warnings] == [f"line {n}" for n in range(101, 106)]
    assert all(w.endswith("; skipped") for w in warnings)
    assert "Traceback" not in result.stderr
    rows = [json.loads(line) for line in result.stdout.splitlines()]
    res, rr = offline(log)
    assert len(rows) == len(res.time)
    np.testing.assert_allclose([r["C"] for r in rows], res.C, rtol=1e-14, atol=1e-15)
    np.testing.assert_array_equal([r["leader"] for r in rows], rr.leader)
    changes = [(r["t"], r["change"]) for r in rows if r["change"]]
    assert changes == [(float(rr.time[i]), "robot" if rr.leader[i] else "human") for i in rr.change_index]
    assert len(changes) > 0


def test_stream_mode_bad_usage(cli, tmp_path):
    result = cli("score", "--stream", input="")
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: --stream needs --task")
    bad = tmp_path / "bad.yaml"
    bad.write_text("task: x\nt_step: 0.1\ntau: 0.02\nobservations: {a: {signal: r/a}}\ncomponents: {}\n")
    result = cli("score", "--stream", "--task", str(bad), input="")
    assert result.exit_code == 2 and result.stderr.strip().splitlines()[0].startswith("error: ")
    assert result.stdout == ""


def test_stream_mode_in_a_pipe():
    """As middleware would run it: a real process, lines written one by one."""
    from conftest import run_cli

    lines, log = sample_lines(seed=5)
    proc = run_cli("score", "--stream", "--task", TASK, "--quiet", input=("\n".join(lines) + "\n").encode())
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == b""
    rows = [json.loads(line) for line in proc.stdout.decode().splitlines()]
    res, _ = offline(log)
    assert [r["k"] for r in rows] == list(range(len(res.time)))


def test_stream_mode_refuses_log_options(cli, tmp_path):
    result = cli("score", "--stream", "--task", str(TASK), "-o", str(tmp_path / "x.h5"), input="")
    assert result.exit_code == 2 and "does not apply" in result.stderr and not (tmp_path / "x.h5").exists()
