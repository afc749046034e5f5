"""``robconf score`` and ``robconf spec check|fit`` from the command line (docs/method.md §4, §8)."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
from conftest import REPO, run_cli

CASES = ["anbot-blasting", "smart-hoist", "teleop"]
DURATION = 30.0


def _write(path: Path, name: str, operator: str, seed: int = 3, **meta) -> Path:
    from robconf.io import write_log
    from robconf.simulation import simulate

    log = simulate(name, seed=seed, duration=DURATION, operator=operator)
    log.meta.update(meta)
    write_log(path, log)
    return path


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("case_logs")
    return {(sc, op): _write(folder / f"{sc}-{op}.h5", sc, op) for sc in CASES for op in ("normal", "poor")}


def _digest(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _read_conf(path: Path):
    from robconf.io import open_log

    with open_log(path) as r:
        g = r.read_group("/confidence")
        q = r.read_table("/confidence/quality")
        o = r.read_group("/confidence/observations")
        truth = r.read_table("/truth/misbehaviour") if r.has("/truth/misbehaviour") else None
    return g, q, o, truth


@pytest.mark.parametrize("scenario", CASES)
def test_poor_operator_gets_clearly_lower_confidence(cli, logs, tmp_path, scenario):
    out = {}
    for op in ("normal", "poor"):
        dest = tmp_path / f"{op}.h5"
        res = cli("score", logs[scenario, op], "-o", dest, "--json")  # spec from the log's scenario
        assert res.exit_code == 0, res.output
        out[op] = json.loads(res.stdout)
        assert out[op]["spec"] == f"configs/{scenario}.yaml"
    normal, poor = out["normal"], out["poor"]
    # a normal operator's brief lapses dip confidence a little (issue 16: min C in [0.75, 0.98])
    assert 0.75 <= normal["min_C"] <= 0.98 and normal["mean_C"] > 0.95
    assert poor["mean_C"] < normal["mean_C"] - 0.1
    assert poor["min_C"] < 0.6
    assert poor["drops"], "the poor operator should cause at least one marked drop"
    # each marked drop starts while (or shortly after) the operator misbehaves
    g, q, o, truth = _read_conf(tmp_path / "poor.h5")
    for drop in poor["drops"]:
        assert any(s - 0.5 <= drop["start"] <= e + 3.0 for s, e in zip(truth["start"], truth["end"])), drop
        assert drop["component"] in poor["components"]


def test_confidence_group_contents_and_provenance(cli, logs, tmp_path):
    from robconf.io import open_log
    from robconf.scoring.spec import read_spec

    src = logs["anbot-blasting", "poor"]
    before = _digest(src)
    dest = tmp_path / "scored.h5"
    res = cli("score", src, "--task", REPO / "configs" / "anbot-blasting.yaml", "-o", dest)
    assert res.exit_code == 0, res.output
    assert _digest(src) == before
    g, q, o, _ = _read_conf(dest)
    d, attrs = g.datasets, g.attrs
    K = len(d["time"])
    assert K == int(DURATION / 0.1) + 1
    np.testing.assert_allclose(np.diff(d["time"]), 0.1, atol=1e-9)
    assert d["phi"].shape == (K, 5) and d["loss"].shape == (K, 5) and d["enabled"].shape == (K, 5)
    assert list(attrs["components"]) == ["manipulability", "operator_force", "blasting_angle", "path_variation",
                                         "force_sensing"]
    assert d["critical"].tolist() == [True, False, False, False, True]
    spec = read_spec(REPO / "configs" / "anbot-blasting.yaml")
    assert attrs["task_spec"] == spec.text
    assert json.loads(attrs["parameters"])["task"] == spec.task
    # C recomputed from phi by docs/method.md §4.3, loss by §4.4
    phi = d["phi"]
    c_min = float(attrs["c_min"])
    bracket = c_min + (1 - c_min) * phi[:, 1:4].mean(axis=1)
    np.testing.assert_allclose(d["C"], phi[:, 0] * phi[:, 4] * bracket, atol=1e-12)
    np.testing.assert_allclose(d["loss"][:, 0], phi[:, 4] * bracket - d["C"], atol=1e-12)
    assert set(q) >= {"component", "arc", "dropouts", "stale_s"}
    assert (q["stale_s"] == 0).all()  # a live force sensor; the button is exempt (health.ignore)
    assert set(o.datasets) >= {"mu", "force", "angle", "path_dev", "blasting"}
    # the human summary names the drop's component
    res = cli("score", src, "-o", tmp_path / "again.h5")
    assert "most responsible" in res.stdout and "manipulability" in res.stdout
    with open_log(tmp_path / "again.h5") as r:
        assert r.has("/streams/robot/manipulability")  # everything of the input is kept


def test_quality_counts_laser_dropouts(cli, logs, tmp_path):
    dest = tmp_path / "hoist.h5"
    res = cli("score", logs["smart-hoist", "normal"], "-o", dest, "--json")
    assert res.exit_code == 0
    g, q, o, _ = _read_conf(dest)
    rows = {(c, a): n for c, a, n in zip(q["component"], q["arc"], q["dropouts"])}
    nan_steps = int(np.isnan(o.datasets["clearance"][1:]).sum())
    assert nan_steps > 0 and rows["clearance", "penalties[0]"] == nan_steps
    assert json.loads(res.stdout)["quality"]["clearance.penalties[0]"] == nan_steps


def test_spec_from_meta_and_plot(cli, tmp_path):
    from robconf.scoring.spec import bundled_spec_text

    text = bundled_spec_text("teleop").replace("c_min: 0.0", "c_min: 0.5")
    log = _write(tmp_path / "t.h5", "teleop", "poor", scenario="no-spec-for-this", task_spec=text)
    fig = tmp_path / "conf.png"
    res = cli("score", log, "-o", tmp_path / "s.h5", "--plot", fig, "--json")
    assert res.exit_code == 0, res.output
    summary = json.loads(res.stdout)
    assert summary["spec"].endswith("attr task_spec") and fig.stat().st_size > 10_000
    g, *_ = _read_conf(tmp_path / "s.h5")
    assert g.attrs["c_min"] == 0.5 and g.attrs["task_spec"] == text
    for ext in (".svg", ".pdf"):
        res = cli("score", log, "-o", tmp_path / f"s{ext}.h5", "--plot", tmp_path / f"conf{ext}", "-q")
        assert res.exit_code == 0 and (tmp_path / f"conf{ext}").stat().st_size > 1000
        assert res.stdout == ""


def test_plot_function_returns_fig_axes(logs):
    import matplotlib.pyplot as plt

    import robconf
    from robconf.plotting.confidence import plot_confidence

    with robconf.read_log(logs["smart-hoist", "poor"]) as log:
        result = robconf.score(log)  # the spec of the log's scenario
    fig, axes = plot_confidence(result, result.spec, drop_below=0.4)
    assert len(axes) == 2 * 5 + 1
    plt.close(fig)
    fig, axes = result.plot()  # the figure of --plot: C last, with the marked-drop threshold
    assert len(axes) == 2 * 5 + 1
    np.testing.assert_array_equal(axes[-1].get_lines()[0].get_ydata(), result.C)
    assert axes[-1].get_lines()[1].get_ydata()[0] == result.drop_below == result.spec.roles.c_thresh
    plt.close(fig)


def test_pipe_through_stdin_and_stdout(logs, tmp_path):
    data = Path(logs["teleop", "normal"]).read_bytes()
    proc = run_cli("score", "-", "-o", "-", input=data)
    assert proc.returncode == 0, proc.stderr
    out = tmp_path / "piped.h5"
    out.write_bytes(proc.stdout)
    g, *_ = _read_conf(out)
    direct = tmp_path / "direct.h5"
    assert run_cli("score", logs["teleop", "normal"], "-o", direct, "-q").returncode == 0
    g2, *_ = _read_conf(direct)
    np.testing.assert_array_equal(g.datasets["C"], g2.datasets["C"])
    assert len(g.datasets["C"]) > 250


# --------------------------------------------------------------------------- bad input
def _spec_variant(tmp_path: Path, old: str, new: str) -> Path:
    text = (REPO / "configs" / "anbot-blasting.yaml").read_text()
    assert old in text, old
    p = tmp_path / "bad.yaml"
    p.write_text(text.replace(old, new, 1))
    return p


BAD_SPECS = [
    ("invalid YAML", "t_step: 0.1 ", "t_step: [0.1 ", 2, "invalid YAML"),
    ("unknown key", "    critical: true", "    critical: true\n    critcal: true", 2,
     "unknown key (components.manipulability.critcal"),
    ("missing parameter", "shape: linear, zero: 25.0, full: 45.0", "shape: linear, zero: 25.0", 2,
     "is required by shape linear (components.operator_force.penalties[0].full"),
    ("zero == full", "zero: 25.0, full: 45.0", "zero: 25.0, full: 25.0", 2,
     "components.operator_force.penalties[0].full"),
    ("negative t_step", "t_step: 0.1 ", "t_step: -0.1 ", 2, "must be > 0 (t_step"),
    ("zero t_step", "t_step: 0.1 ", "t_step: 0 ", 2, "must be > 0 (t_step"),
    ("tau <= 0", "tau: 0.02 ", "tau: 0 ", 2, "must be > 0 (tau"),
    ("negative weight", "  operator_force:\n    weight: 1.0", "  operator_force:\n    weight: -1.0", 2,
     "must be >= 0 (components.operator_force.weight"),
    ("all weights zero", None, None, 2, "weights of the non-critical components sum to zero"),
    ("unknown observation in condition", 'enabled_when: "blasting > 0.5"', 'enabled_when: "blastin > 0.5"', 2,
     "unknown observation 'blastin'"),
    ("__import__", 'enabled_when: "blasting > 0.5"', "enabled_when: \"__import__('os')\"", 2,
     "function calls are not allowed"),
    ("unknown signal", "signal: robot/blast_angle", "signal: robot/blast_angel", 3,
     "missing signal 'robot/blast_angel'"),
    ("vector op on a scalar", "mu: {signal: robot/manipulability}", "mu: {signal: robot/manipulability, op: norm}", 3,
     "op norm needs a vector signal"),
    ("scalar op on a vector", "angle: {signal: robot/blast_angle}", "angle: {signal: robot/operator_force}", 3,
     "op value needs a scalar signal"),
    ("unsorted table x", "{observe: angle, shape: linear, zero: 15.0, full: 30.0, max: 0.05}",
     "{observe: angle, shape: table, x: [15.0, 30.0, 20.0], y: [0, 1, 1]}", 2, "x must be strictly increasing"),
    ("initial outside [0, 1]", "initial: 1.0", "initial: 1.2", 2, "must be <= 1 (components.manipulability.initial"),
    ("unknown shape", "shape: linear, zero: 15.0", "shape: lineal, zero: 15.0", 2, "must be one of"),
    ("bad roles", "c_thresh: 0.6 ", "c_thresh: 1.6 ", 2, "roles.c_thresh"),
]


@pytest.mark.parametrize("label, old, new, code, needle", BAD_SPECS, ids=[b[0] for b in BAD_SPECS])
def test_bad_specs_one_line_error(cli, logs, tmp_path, label, old, new, code, needle):
    src = logs["anbot-blasting", "normal"]
    if old is None:  # all weights zero
        text = (REPO / "configs" / "anbot-blasting.yaml").read_text().replace("weight: 1.0", "weight: 0.0")
        spec = tmp_path / "bad.yaml"
        spec.write_text(text)
    else:
        spec = _spec_variant(tmp_path, old, new)
    before = _digest(src)
    dest = tmp_path / "out.h5"
    res = cli("score", src, "--task", spec, "-o", dest)
    lines = res.stderr.strip().splitlines()
    assert res.exit_code == code, res.output
    assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0], res.stderr
    assert "Traceback" not in res.output
    assert not dest.exists() and _digest(src) == before
    assert not list(tmp_path.glob("*.robconf-tmp"))
    # spec check says the same (with --log for the log-dependent ones)
    res = cli("spec", "check", spec, "--log", src)
    assert res.exit_code == code and needle in res.stderr


def test_bad_usage_and_bad_logs(cli, logs, tmp_path):
    src = logs["teleop", "normal"]
    cases = [
        (["score", src, "-o", tmp_path / "x.h5", "--plot", tmp_path / "f.gif"], 2, "unknown figure format"),
        (["score", src, "-o", tmp_path / "missing" / "x.h5"], 2, "output folder does not exist"),
        (["score", src, "-o", tmp_path / "x.h5", "--below", "2"], 2, "--below"),
        (["score", src, "-o", tmp_path / "x.h5", "--task", tmp_path / "nope.yaml"], 2, "task spec does not exist"),
        (["score", tmp_path / "nope.h5", "-o", tmp_path / "x.h5"], 2, "log does not exist"),
    ]
    cases.append((["score"], 2, "missing LOG"))
    cases.append((["score", src], 2, "missing output file"))
    junk = tmp_path / "junk.h5"
    junk.write_bytes(b"not an hdf5 file at all")
    cases.append((["score", junk, "-o", tmp_path / "x.h5"], 3, "not an HDF5 file"))
    no_spec = _write(tmp_path / "nospec.h5", "teleop", "normal", scenario="")
    cases.append((["score", no_spec, "-o", tmp_path / "x.h5"], 2, "no task spec"))
    for args, code, needle in cases:
        res = cli(*args)
        lines = res.stderr.strip().splitlines()
        assert res.exit_code == code, (args, res.output)
        assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0], (args, res.stderr)
        assert not (tmp_path / "x.h5").exists()


# --------------------------------------------------------------------------- spec check / fit
def test_spec_check_ok(cli, logs):
    for sc in CASES:
        res = cli("spec", "check", REPO / "configs" / f"{sc}.yaml", "--log", logs[sc, "normal"], "--json")
        assert res.exit_code == 0, res.output
        info = json.loads(res.stdout)
        assert info["valid"] and all("sample_shape" in o for o in info["observations"].values())
    res = cli("spec", "check", REPO / "configs" / "teleop.yaml")
    assert res.exit_code == 0 and "valid task spec" in res.stdout


def test_spec_fit_proposes_ranges_and_writes_a_valid_spec(cli, logs, tmp_path):
    from robconf.scoring.spec import read_spec

    fitted = tmp_path / "fitted.yaml"
    res = cli("spec", "fit", REPO / "configs" / "smart-hoist.yaml", logs["smart-hoist", "normal"], "-o", fitted,
              "--json")
    assert res.exit_code == 0, res.output
    info = json.loads(res.stdout)
    spec = read_spec(fitted)
    clearance = info["observations"]["clearance"]
    assert clearance["p_low"] < clearance["median"] < clearance["p_high"]
    pen = spec.components["clearance"].penalties[0]
    arc = next(a for a in info["arcs"] if a["where"] == "components.clearance.penalties[0]")
    # the penalty starts at the low edge of the expected range and keeps its direction
    assert pen.zero == pytest.approx(arc["p_low"], rel=1e-3) and pen.full < pen.zero
    rew = spec.components["clearance"].rewards[0]
    assert rew.zero == pytest.approx(arc["p_low"], rel=1e-3) and rew.full == pytest.approx(arc["median"], rel=1e-3)
    assert rew.max == 0.005  # maxima kept
    # the fitted spec still separates the operators
    res_n = cli("score", logs["smart-hoist", "normal"], "--task", fitted, "-o", tmp_path / "n.h5", "--json")
    res_p = cli("score", logs["smart-hoist", "poor"], "--task", fitted, "-o", tmp_path / "p.h5", "--json")
    n, p = json.loads(res_n.stdout), json.loads(res_p.stdout)
    assert n["mean_C"] > 0.9 and p["mean_C"] < n["mean_C"] - 0.1
    # human view prints what it chose; no -o writes nothing
    res = cli("spec", "fit", REPO / "configs" / "teleop.yaml", logs["teleop", "normal"])
    assert res.exit_code == 0 and "expected ranges" in res.stdout and "nothing written" in res.stdout


def test_spec_fit_bad_input(cli, logs, tmp_path):
    out = tmp_path / "f.yaml"
    for args, code, needle in [
        (["--percentiles", "90,10"], 2, "--percentiles"),
        (["--percentiles", "x"], 2, "--percentiles"),
    ]:
        res = cli("spec", "fit", REPO / "configs" / "teleop.yaml", logs["teleop", "normal"], "-o", out, *args)
        assert res.exit_code == code and needle in res.stderr and not out.exists()
    res = cli("spec", "fit", REPO / "configs" / "teleop.yaml", logs["smart-hoist", "normal"], "-o", out)
    assert res.exit_code == 3 and "no stream 'arm'" in res.stderr and not out.exists()


def test_in_place_and_output_is_input(cli, logs, tmp_path):
    import shutil

    log = tmp_path / "copy.h5"
    shutil.copy(logs["teleop", "poor"], log)
    before = _digest(log)
    res = cli("score", log, "-o", log)
    assert res.exit_code == 2 and "output is the input file" in res.stderr and _digest(log) == before
    res = cli("score", log, "-o", log, "--in-place", "-q")
    assert res.exit_code == 0, res.output
    g, *_ = _read_conf(log)
    assert g.attrs["task"] == "teleop-contact-task"
    # scoring again replaces /confidence (a different spec, a different grid)
    text = (REPO / "configs" / "teleop.yaml").read_text().replace("t_step: 0.1", "t_step: 0.2")
    (tmp_path / "t2.yaml").write_text(text)
    res = cli("score", log, "-o", log, "--in-place", "--task", tmp_path / "t2.yaml", "-q")
    assert res.exit_code == 0
    g, *_ = _read_conf(log)
    np.testing.assert_allclose(np.diff(g.datasets["time"]), 0.2, atol=1e-9)


def test_blasting_path_spec_of_chapter_5_separates_operators(cli, tmp_path):
    # configs/role-change.yaml (thesis ch. 5) on the role-change scenario, scored like the others
    means = {}
    for op in ("normal", "poor"):
        log = _write(tmp_path / f"rc-{op}.h5", "role-change", op)
        res = cli("score", log, "-o", tmp_path / f"rc-{op}-scored.h5", "--json")
        assert res.exit_code == 0, res.output
        means[op] = json.loads(res.stdout)["mean_C"]
    assert means["poor"] < means["normal"] - 0.1
