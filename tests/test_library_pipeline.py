"""The README's shell pipeline, in-process through the library alone, against the same commands.

``robconf simulate role-change ... && robconf score ... && robconf roles ... && robconf export ...``
is ``robconf.simulate`` -> ``robconf.score`` -> ``robconf.roles`` -> ``Log.with_results(...).save``
-> ``robconf.export.export_group``; every dataset the two write, and every exported row, must be
the same. Then the library's own promises (docs/method.md §10): a log in memory scores as the same log on
disk, DataFrames, the figure, and parameter errors that name the parameter (the flag on the CLI).
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest

import robconf
from robconf.export import export_group

SEED, OPERATOR, DURATION = 2, "poor", 40.0
#: provenance attributes that differ between two runs by design (argv, clock, input files)
RUN_ATTRS = {"command", "created", "inputs"}


@pytest.fixture(scope="module")
def both(tmp_path_factory):
    """The pipeline run by the CLI (files) and by the library (in memory, saved at the end)."""
    from typer.testing import CliRunner

    from robconf_cli.main import app

    folder = tmp_path_factory.mktemp("pipeline")
    cli = folder / "cli"
    lib = folder / "lib"
    cli.mkdir()
    lib.mkdir()
    runner = CliRunner()
    for args in (
        ["simulate", "role-change", "--operator", OPERATOR, "--seed", str(SEED), "--duration", str(DURATION),
         "-o", cli / "run.h5", "-q"],
        ["score", cli / "run.h5", "-o", cli / "scored.h5", "-q"],
        ["roles", cli / "scored.h5", "-o", cli / "roles.h5", "-q"],
        ["export", cli / "roles.h5", "--group", "roles/changes", "-o", cli / "changes.csv", "-q"],
        ["export", cli / "roles.h5", "--group", "confidence", "-o", cli / "confidence.csv", "-q"],
    ):
        res = runner.invoke(app, [str(a) for a in args])
        assert res.exit_code == 0, (args, res.output)

    log = robconf.simulate("role-change", seed=SEED, operator=OPERATOR, duration=DURATION)
    conf = robconf.score(log)
    roles = robconf.roles(conf)  # in memory: no file between the two steps
    log.with_results(conf, roles).save(lib / "roles.h5")
    export_group(lib / "roles.h5", "roles/changes", lib / "changes.csv")
    export_group(lib / "roles.h5", "confidence", lib / "confidence.csv")
    return {"cli": cli, "lib": lib, "conf": conf, "roles": roles, "log": log}


def _datasets(path: Path, group: str) -> dict[str, h5py.Dataset]:
    with h5py.File(path, "r") as f:
        out = {}
        f[group].visititems(lambda name, obj: out.__setitem__(name, obj[()]) if isinstance(obj, h5py.Dataset) else None)
        return out


def _attrs(path: Path, group: str) -> dict[str, dict]:
    with h5py.File(path, "r") as f:
        out = {"": {k: v for k, v in f[group].attrs.items() if k not in RUN_ATTRS}}
        f[group].visititems(lambda name, obj: out.__setitem__(
            name, {k: v for k, v in obj.attrs.items() if k not in RUN_ATTRS}))
        return out


def _rows(path: Path) -> list[str]:
    """The CSV's header and data rows (the comment lines name the source file)."""
    return [line for line in path.read_text().splitlines() if not line.startswith("#")]


@pytest.mark.parametrize("group", ["streams", "confidence", "roles"])
def test_every_dataset_equals_the_commands(both, group):
    lib = _datasets(both["lib"] / "roles.h5", group)
    cli = _datasets(both["cli"] / "roles.h5", group)
    assert sorted(lib) == sorted(cli) and len(lib) >= 3
    for name in cli:
        assert lib[name].dtype == cli[name].dtype, name
        np.testing.assert_array_equal(lib[name], cli[name], err_msg=f"/{group}/{name}")
    if group != "streams":  # the attributes too (task spec, parameters, components ...), but argv and clock
        lib_attrs, cli_attrs = _attrs(both["lib"] / "roles.h5", group), _attrs(both["cli"] / "roles.h5", group)
        assert lib_attrs.keys() == cli_attrs.keys()
        for name in cli_attrs:
            assert lib_attrs[name].keys() == cli_attrs[name].keys(), name
            for key, value in cli_attrs[name].items():
                np.testing.assert_array_equal(lib_attrs[name][key], value, err_msg=f"/{group}/{name} attr {key}")


def test_exported_rows_equal_the_commands(both):
    for name in ("changes.csv", "confidence.csv"):
        lib, cli = _rows(both["lib"] / name), _rows(both["cli"] / name)
        assert lib == cli, name
    changes = _rows(both["lib"] / "changes.csv")
    assert changes[0] == "time,to,omega,dominant,component" and len(changes) > 1  # the poor operator strays


def test_results_hold_what_was_written(both):
    conf, roles = both["conf"], both["roles"]
    with robconf.read_log(both["cli"] / "roles.h5") as log:
        np.testing.assert_array_equal(conf.C, log.group("/confidence").datasets["C"])
        omega = log.group("/roles").datasets["omega"]
        changes = log.table("/roles/changes")
    np.testing.assert_array_equal(roles.series.omega, omega)
    assert roles.summary()["changes"] == [
        {"time": float(t), "to": str(to), "omega": float(om), "dominant": str(d), "component": str(c) or None}
        for t, to, om, d, c in zip(*changes.values())]
    assert conf.summary()["spec"] == "configs/role-change.yaml" and roles.summary()["spec"] == "the spec score recorded"


def test_in_memory_log_scores_as_the_same_log_on_disk(tmp_path):
    t = np.arange(0.0, 30.0, 0.02)
    point = np.stack([0.4 + 0.3 * np.sin(t / 5), 0.5 + 0.02 * np.sin(3 * t)], axis=1)
    point[(t > 12) & (t < 15)] += [0.0, 0.12]  # a stray from the path
    point[::97] = np.nan  # dropouts
    button = (np.sin(t / 4) > -0.6).astype(np.uint8)
    force = np.random.default_rng(0).normal(0, 1, (len(t), 3))  # the handlebar force (configs/role-change.yaml)
    memory = robconf.Log.from_streams({"robot": {"time": t, "blast_point": point, "blast_button": button,
                                                 "operator_force": force}},
                                      meta={"scenario": "role-change"}, units={"robot/blast_point": "m"})
    in_memory = robconf.score(memory)
    memory.save(tmp_path / "saved.h5")
    with robconf.read_log(tmp_path / "saved.h5") as disk:
        on_disk = robconf.score(disk)
    for key in ("time", "C", "phi", "loss", "enabled", "critical"):
        np.testing.assert_array_equal(getattr(in_memory, key), getattr(on_disk, key), err_msg=key)
    assert in_memory.observations.values.keys() == on_disk.observations.values.keys()
    for name, values in in_memory.observations.values.items():
        np.testing.assert_array_equal(values, on_disk.observations.values[name], err_msg=name)
    assert in_memory.quality["dropouts"].sum() > 0  # the NaN rows were counted
    assert in_memory.summary() == on_disk.summary()
    assert in_memory.C.min() < 0.5  # the stray cost confidence


def test_frames(both):
    conf, roles = both["conf"], both["roles"]
    frame = conf.to_frame()
    assert list(frame.columns) == ["C", "blasting_path_accuracy", "force_sensing", "loss[blasting_path_accuracy]",
                                   "loss[force_sensing]"]
    np.testing.assert_array_equal(frame["force_sensing"].to_numpy(), 1.0)  # a live force sensor
    assert frame.index.name == "time"
    np.testing.assert_array_equal(frame.index.to_numpy(), conf.time)
    np.testing.assert_array_equal(frame["C"].to_numpy(), conf.C)
    np.testing.assert_array_equal(frame["blasting_path_accuracy"].to_numpy(), conf.phi[:, 0])
    np.testing.assert_array_equal(frame["loss[blasting_path_accuracy]"].to_numpy(), conf.loss[:, 0])
    # the force sensor is healthy: C is the accuracy φ and the loss is what it cost
    np.testing.assert_allclose(frame["loss[blasting_path_accuracy]"], 1.0 - frame["C"], atol=1e-15)

    changes = roles.changes.to_frame()
    assert list(changes.columns) == ["time", "to", "omega", "dominant", "component"]
    assert len(changes) == len(roles.series.change_index) > 0
    np.testing.assert_array_equal(changes["time"].to_numpy(), roles.series.time[roles.series.change_index])
    np.testing.assert_array_equal(changes["omega"].to_numpy(), roles.series.omega[roles.series.change_index])
    # the leader alternates: robot, human, robot ... and each change crossed the threshold its way
    assert list(changes["to"]) == ["robot", "human"] * (len(changes) // 2) + ["robot"] * (len(changes) % 2)
    assert all((om < 0) == (to == "robot") for om, to in zip(changes["omega"], changes["to"]))

    series = roles.to_frame()
    assert series.index.name == "time" and list(series.columns) == [
        "C_mean", "C_rate", "C_accel", "omega1", "omega2", "omega3", "omega", "leader"]
    np.testing.assert_array_equal(series["omega"].to_numpy(), roles.series.omega)


def test_plot_draws_what_was_written(both, tmp_path):
    import matplotlib.pyplot as plt

    roles = both["roles"]
    fig, axes = roles.plot()
    with robconf.read_log(both["cli"] / "roles.h5") as log:
        omega = log.group("/roles").datasets["omega"]
    (line,) = [ln for ln in axes[0].get_lines() if ln.get_gid() == "omega"]
    np.testing.assert_array_equal(line.get_ydata(), omega)
    np.testing.assert_array_equal(line.get_xdata(), roles.series.time)
    assert len(axes) == 5  # Ω, C̄ with ω1, ω2, ω3, and φ with C
    plt.close(fig)
    written = roles.save_figures(tmp_path / "roles.png")  # and the path figure, as --plot does
    assert written == [str(tmp_path / "roles.png"), str(tmp_path / "roles-path.png")]
    assert all(Path(p).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in written)


def test_parameter_errors_name_the_parameter_or_the_flag(both, cli, tmp_path):
    with pytest.raises(robconf.ParameterError) as err:
        robconf.roles(both["conf"], c_thresh=2)
    assert err.value.param == "c_thresh" and "parameter c_thresh of roles" in str(err.value)
    assert "--" not in str(err.value)
    with pytest.raises(robconf.ParameterError) as err:
        robconf.score(both["log"], thresholds=[0.5, 2.0])
    assert err.value.param == "thresholds" and "parameter thresholds of score" in str(err.value)
    with pytest.raises(robconf.ParameterError) as err:
        robconf.roles(both["conf"], t_horizon=0.2)  # needs the spec's t_step (0.1 s)
    assert err.value.param == "t_horizon" and "3·t_step = 0.3 s" in str(err.value)

    scored = both["cli"] / "scored.h5"
    for args, flag in ((["roles", scored, "--c-thresh", "2"], "--c-thresh"),
                       (["roles", scored, "--t-horizon", "0.2"], "--t-horizon"),
                       (["score", both["cli"] / "run.h5", "--below", "0.5,2"], "--below"),
                       (["score", both["cli"] / "run.h5", "--drop-below", "0"], "--drop-below")):
        res = cli(*args, "-o", tmp_path / "out.h5")
        assert res.exit_code == 2, res.output
        lines = res.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"error: {flag} must be "), res.stderr
        assert not (tmp_path / "out.h5").exists()


def test_top_level_names():
    from robconf.role_change import Roles, roles
    from robconf.scoring.confidence import Score, score

    assert (robconf.Score, robconf.Roles, robconf.score, robconf.roles) == (Score, Roles, score, roles)
    assert Score().get_params() == {"task": None, "thresholds": None, "drop_below": None, "max_steps": None}
    assert set(Roles().get_params()) == {"task", "t_horizon", "c_thresh", "risk", "omega_max", "sensitivity_rate",
                                         "sensitivity_accel", "hysteresis", "min_dwell", "sweep"}
    from robconf.base import step_class

    assert step_class("score") is Score and step_class("roles") is Roles
