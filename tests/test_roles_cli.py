"""`robconf roles` from the command line: outputs, options, sweep, bad input."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
from roles_helpers import SPEC_TEXT, score_role_change, write_scored

from robconf.role_change import RoleParams, compute_roles


@pytest.fixture(scope="module")
def role_logs(tmp_path_factory):
    """Simulated role-change runs (normal and poor), scored by a plain re-implementation of the spec."""
    from robconf.io import write_log
    from robconf.simulation import simulate

    folder = tmp_path_factory.mktemp("roles")
    out = {}
    for op in ("normal", "poor"):
        sim = folder / f"{op}.h5"
        write_log(sim, simulate("role-change", seed=2, operator=op, duration=40.0))
        out[op] = score_role_change(sim, folder / f"{op}-scored.h5")
        out[op + "-sim"] = sim
    return out


def ramp_log(path: Path, spec_text=SPEC_TEXT) -> Path:
    t = np.arange(300) * 0.1
    C = np.ones(300)
    C[100:150] = np.linspace(1, 0.1, 50)
    C[150:200] = 0.1
    C[200:260] = np.linspace(0.1, 1.0, 60)
    C[260:] = 1.0
    return write_scored(path, t, C, spec_text=spec_text)


def read_roles(path):
    from robconf.io import open_log

    with open_log(path) as r:
        g = r.read_group("/roles")
        changes = r.read_table("/roles/changes")
        conf = r.read_group("/confidence").datasets
        attrs = r.group_attrs("/roles")
    return g.datasets, changes, conf, attrs


def digest(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


# --------------------------------------------------------------------------- outputs
def test_poor_operator_changes_where_they_stray(cli, role_logs, tmp_path):
    from robconf.io import open_log

    out = tmp_path / "poor-roles.h5"
    res = cli("roles", role_logs["poor"], "-o", out)
    assert res.exit_code == 0, res.output
    data, changes, conf, attrs = read_roles(out)
    for key in ("time", "C_mean", "C_rate", "C_accel", "omega1", "omega2", "omega3", "omega", "leader"):
        assert data[key].shape == conf["C"].shape, key
    assert list(changes) == ["time", "to", "omega", "dominant", "component"]
    with open_log(role_logs["poor-sim"]) as r:
        stray = r.read_table("/truth/stray")
    to_robot = changes["time"][changes["to"] == "robot"]
    assert len(to_robot) >= 1
    # every take-over follows a stray within a few seconds (the window must fill with the drop)
    for t in to_robot:
        assert any(s <= t <= e + 4.0 for s, e in zip(stray["start"], stray["end"])), (t, stray)
    # and the first stray is answered
    assert to_robot[0] <= stray["end"][0] + 4.0
    assert set(changes["component"]) <= {"blasting_path_accuracy"}
    # the stored series are what the library computes from /confidence with the spec's roles
    ref = compute_roles(conf["time"], conf["C"], RoleParams())
    np.testing.assert_allclose(data["omega"], ref.omega, equal_nan=True)
    assert data["leader"].tolist() == ref.leader.tolist()
    assert attrs["n_c"] == 20 and "task_spec" in attrs and "blasting-path-accuracy" in attrs["task_spec"]
    assert "role changes" in res.output and "robot" in res.output


def test_normal_operator_no_change(cli, role_logs, tmp_path):
    out = tmp_path / "normal-roles.h5"
    res = cli("roles", role_logs["normal"], "-o", out, "--json")
    assert res.exit_code == 0, res.output
    summary = json.loads(res.stdout)
    assert summary["changes"] == [] and summary["robot_time_s"] == 0
    data, changes, _, _ = read_roles(out)
    assert len(changes["time"]) == 0 and not data["leader"].any()


def test_json_summary_and_overrides(cli, tmp_path):
    log = ramp_log(tmp_path / "ramp.h5")
    res = cli("roles", log, "-o", tmp_path / "o.h5", "--json", "--risk", "high", "--omega-max", "50,60,70",
              "--sensitivity-rate", "0.3", "--sensitivity-accel", "2", "--hysteresis", "5", "--min-dwell", "1",
              "--t-horizon", "1.5")
    assert res.exit_code == 0, res.output
    s = json.loads(res.stdout)
    p = s["parameters"]
    assert p["c_thresh"] == 0.6 and p["omega_max"] == [50, 60, 70] and p["sensitivity_rate"] == 0.3
    assert p["sensitivity_accel"] == 2 and p["hysteresis"] == 5 and p["min_dwell"] == 1 and p["n_c"] == 15
    assert [c["to"] for c in s["changes"]] == ["robot", "human"]
    ref = compute_roles(np.arange(300) * 0.1, read_roles(tmp_path / "o.h5")[2]["C"],
                        RoleParams(t_horizon=1.5, c_thresh=0.6, omega_max=(50, 60, 70), sensitivity_rate=0.3,
                                   sensitivity_accel=2, hysteresis=5, min_dwell=1))
    np.testing.assert_allclose([c["time"] for c in s["changes"]], ref.change_time)
    assert all(c["dominant"] in ("omega1", "omega2", "omega3") for c in s["changes"])


@pytest.mark.parametrize("risk, expected", [("low", 0.2), ("moderate", 0.4), ("high", 0.6), ("severe", 0.8)])
def test_risk_presets(cli, tmp_path, risk, expected):
    log = ramp_log(tmp_path / "ramp.h5")
    res = cli("roles", log, "-o", tmp_path / "o.h5", "--json", "--risk", risk)
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["parameters"]["c_thresh"] == expected


def test_task_option_overrides_recorded_spec(cli, tmp_path):
    log = ramp_log(tmp_path / "ramp.h5")
    task = tmp_path / "task.yaml"
    task.write_text(SPEC_TEXT.replace("c_thresh: 0.5", "c_thresh: 0.3"))
    res = cli("roles", log, "-o", tmp_path / "o.h5", "--json", "--task", task)
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["parameters"]["c_thresh"] == 0.3


def test_log_without_spec_uses_defaults_and_grid_step(cli, tmp_path):
    t = np.arange(200) * 0.05
    C = np.clip(1 - 0.1 * np.maximum(t - 3, 0), 0, 1)
    log = write_scored(tmp_path / "nospec.h5", t, C, spec_text=None)
    res = cli("roles", log, "-o", tmp_path / "o.h5", "--json")
    assert res.exit_code == 0, res.output
    s = json.loads(res.stdout)
    assert s["parameters"]["t_step"] == pytest.approx(0.05) and s["parameters"]["n_c"] == 40
    assert s["spec"].startswith("defaults")


def test_rerun_replaces_roles_group_only(cli, tmp_path):
    log = ramp_log(tmp_path / "ramp.h5")
    first = tmp_path / "a.h5"
    assert cli("roles", log, "-o", first).exit_code == 0
    second = tmp_path / "b.h5"
    res = cli("roles", first, "-o", second, "--c-thresh", "0.2", "--json")
    assert res.exit_code == 0, res.output
    data, _, conf, attrs = read_roles(second)
    assert attrs["c_thresh"] == 0.2
    assert "C" in conf


def test_output_to_stdout_pipe(tmp_path):
    from conftest import run_cli

    log = ramp_log(tmp_path / "ramp.h5")
    proc = run_cli("roles", log, "-o", "-", "--quiet")
    assert proc.returncode == 0, proc.stderr
    out = tmp_path / "piped.h5"
    out.write_bytes(proc.stdout)
    data, changes, _, _ = read_roles(out)
    assert changes["to"].tolist() == ["robot", "human"]


# --------------------------------------------------------------------------- sweep
def test_sweep_table_and_json(cli, tmp_path):
    log = ramp_log(tmp_path / "ramp.h5")
    before = digest(log)
    res = cli("roles", log, "--sweep", "c_thresh=0.2:0.8:0.1", "--json")
    assert res.exit_code == 0, res.output
    rows = json.loads(res.stdout)["sweep"]
    assert [r["value"] for r in rows] == pytest.approx([0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8])
    C = read_roles_conf(log)
    for r in rows:
        ref = compute_roles(np.arange(300) * 0.1, C, RoleParams(c_thresh=r["value"]))
        assert r["changes"] == len(ref.change_index)
        assert r["robot_time_s"] == pytest.approx(float(ref.leader.sum()) * 0.1)
    assert digest(log) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ramp.base.h5", "ramp.h5"]
    text = cli("roles", log, "--sweep", "min_dwell=0:2:1", "--sweep", "omega2_max=50:100:50")
    assert text.exit_code == 0, text.output
    assert "sweep of min_dwell × omega2_max" in text.output  # one grid, not two 1-D tables
    assert "…" not in text.output  # nothing truncated at 80 columns
    grid = json.loads(cli("roles", log, "--sweep", "min_dwell=0:2:1", "--sweep", "omega2_max=50:100:50",
                          "--json").stdout)["sweep"]
    assert [tuple(r["values"].values()) for r in grid] == [(d, w) for d in (0, 1, 2) for w in (50, 100)]
    for r in grid:
        ref = compute_roles(np.arange(300) * 0.1, C, RoleParams(min_dwell=r["values"]["min_dwell"],
                                                                 omega_max=(100.0, r["values"]["omega2_max"], 100.0)))
        assert r["changes"] == len(ref.change_index)


def test_sweep_over_many_logs_sums_each_grid_point(cli, tmp_path):
    a, b = ramp_log(tmp_path / "a.h5"), ramp_log(tmp_path / "b.h5")
    res = cli("roles", a, b, "--sweep", "c_thresh=0.3:0.7:0.2", "--sweep", "hysteresis=0:1:1", "--json")
    assert res.exit_code == 0, res.output
    rows = json.loads(res.stdout)["sweep"]
    single = json.loads(cli("roles", a, "--sweep", "c_thresh=0.3:0.7:0.2", "--sweep", "hysteresis=0:1:1",
                            "--json").stdout)["sweep"]
    assert len(rows) == len(single) == 6
    for r, s in zip(rows, single):
        assert r["values"] == s["values"] and r["logs"] == 2
        assert r["changes"] == 2 * s["changes"] and r["robot_time_s"] == pytest.approx(2 * s["robot_time_s"])
    res = cli("roles", a, b)
    assert res.exit_code == 2 and "several logs need --sweep" in res.stderr
    res = cli("roles", a, b, "--sweep", "c_thresh=0.3:0.7:0.2", "-o", tmp_path / "o.h5")
    assert res.exit_code == 2 and not (tmp_path / "o.h5").exists()


def read_roles_conf(path):
    from robconf.io import open_log

    with open_log(path) as r:
        return r.read_group("/confidence").datasets["C"]


def test_sweep_value_errors_are_checked_first(cli, tmp_path):
    log = ramp_log(tmp_path / "ramp.h5")
    res = cli("roles", log, "--sweep", "c_thresh=0.5:1.2:0.1", "-o", tmp_path / "o.h5")
    assert res.exit_code == 2
    assert res.stderr.startswith("error: ") and "c_thresh" in res.stderr
    assert not (tmp_path / "o.h5").exists()


# --------------------------------------------------------------------------- bad input
# a bad parameter is named by its flag (the library's ParameterError, renamed by the CLI)
BAD_OPTIONS = [
    (["--t-horizon", "0.2"], "--t-horizon must be at least 3·t_step = 0.3 s"),
    (["--c-thresh", "1.5"], "--c-thresh"),
    (["--c-thresh", "0"], "--c-thresh"),
    (["--c-thresh", "1"], "--c-thresh"),
    (["--sensitivity-rate", "0"], "--sensitivity-rate"),
    (["--sensitivity-rate", "-0.1"], "--sensitivity-rate"),
    (["--sensitivity-accel", "0"], "--sensitivity-accel"),
    (["--omega-max", "100,0,100"], "--omega-max"),
    (["--omega-max", "100,100"], "--omega-max"),
    (["--omega-max", "a,b,c"], "--omega-max"),
    (["--hysteresis", "-1"], "--hysteresis"),
    (["--min-dwell", "-0.5"], "--min-dwell"),
    (["--risk", "extreme"], "--risk"),
    (["--risk", "high", "--c-thresh", "0.3"], "--risk"),
    (["--plot", "FIG.jpg"], "figure format"),
    (["--plot", "FIG"], "figure format"),
    (["--plot", "nodir/fig.png"], "folder"),
    (["--sweep", "bogus=0:1:0.1"], "bogus"),
    (["--sweep", "c_thresh=0:1"], "--sweep"),
]


@pytest.mark.parametrize("extra, needle", BAD_OPTIONS)
def test_bad_options_exit_2_nothing_written(cli, tmp_path, extra, needle):
    log = ramp_log(tmp_path / "ramp.h5")
    before = digest(log)
    out = tmp_path / "out.h5"
    extra = [str(tmp_path / e) if e.startswith(("FIG", "nodir")) else e for e in extra]
    res = cli("roles", log, "-o", out, *extra)
    assert res.exit_code == 2, res.output
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0], res.stderr
    assert "Traceback" not in res.output
    assert not out.exists()
    assert digest(log) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ramp.base.h5", "ramp.h5"]


def test_log_without_confidence_exit_3(cli, tmp_path, simple_log):
    before = digest(simple_log)
    out = tmp_path / "out.h5"
    res = cli("roles", simple_log, "-o", out, "--plot", tmp_path / "f.png")
    assert res.exit_code == 3
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "/confidence" in lines[0]
    assert "robconf score" in lines[0]
    assert not out.exists() and not (tmp_path / "f.png").exists()
    assert digest(simple_log) == before


def test_mismatched_task_t_step_exit_3(cli, tmp_path):
    log = ramp_log(tmp_path / "ramp.h5")
    task = tmp_path / "task.yaml"
    task.write_text(SPEC_TEXT.replace("t_step: 0.1 ", "t_step: 0.2 "))
    res = cli("roles", log, "-o", tmp_path / "o.h5", "--task", task)
    assert res.exit_code == 3 and "t_step" in res.stderr
    assert not (tmp_path / "o.h5").exists()


def test_missing_output_and_not_hdf5(cli, tmp_path):
    log = ramp_log(tmp_path / "ramp.h5")
    res = cli("roles", log)
    assert res.exit_code == 2 and "output" in res.stderr
    junk = tmp_path / "junk.h5"
    junk.write_bytes(b"not hdf5 at all")
    res = cli("roles", junk, "-o", tmp_path / "o.h5")
    assert res.exit_code == 3 and res.stderr.startswith("error: ")
    res = cli("roles", log, "-o", tmp_path / "missing" / "o.h5")
    assert res.exit_code == 2 and "folder" in res.stderr


def test_invalid_spec_in_log_exit_2(cli, tmp_path):
    log = ramp_log(tmp_path / "ramp.h5", spec_text=SPEC_TEXT.replace("c_thresh: 0.5", "c_thresh: 2.0"))
    res = cli("roles", log, "-o", tmp_path / "o.h5")
    assert res.exit_code == 2 and "roles.c_thresh" in res.stderr
    assert not (tmp_path / "o.h5").exists()


def test_plot_without_path_signal_draws_main_figure_only(cli, tmp_path):
    import matplotlib.image as mpimg

    log = ramp_log(tmp_path / "ramp.h5")  # the spec observes robot/blast_point, this log has none
    fig = tmp_path / "fig.png"
    res = cli("roles", log, "-o", tmp_path / "o.h5", "--plot", fig, "--json")
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["figures"] == [str(fig)]
    img = mpimg.imread(fig)
    assert img.shape[0] > 1000 and img.shape[1] > 1000
    assert not (tmp_path / "fig-path.png").exists()


def test_bad_override_with_task_is_reported_before_the_log_is_read(cli, tmp_path, simple_log):
    task = tmp_path / "task.yaml"
    task.write_text(SPEC_TEXT)
    # simple_log has no /confidence (exit 3), but the option error comes first (exit 2)
    res = cli("roles", simple_log, "-o", tmp_path / "o.h5", "--task", task, "--c-thresh", "2")
    assert res.exit_code == 2 and "--c-thresh" in res.stderr
    # and so is one that needs the spec's t_step (0.1 s: the window must be at least 0.3 s)
    res = cli("roles", simple_log, "-o", tmp_path / "o.h5", "--task", task, "--t-horizon", "0.25")
    assert res.exit_code == 2 and "--t-horizon must be at least 3·t_step = 0.3 s" in res.stderr
