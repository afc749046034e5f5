"""The figures of issue 17 (what each draws, read back from its artists) and the two fixes."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from conftest import REPO
from roles_helpers import log_of

from robconf.plotting.grip import plot_grip_activity, plot_pressure_map
from robconf.plotting.orientation import plot_pca_components, plot_posterior
from robconf.plotting.reactions import plot_force_relation
from robconf.plotting.spec import plot_omega_curves, plot_spec_shapes
from robconf.role_change import RoleParams, omega_terms
from robconf.scoring.confidence import score, summarize
from robconf.scoring.shapes import SHAPES
from robconf.scoring.spec import read_spec


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    import matplotlib.pyplot as plt

    plt.close("all")


def _lines(ax, prefix):
    return {ln.get_gid(): ln for ln in ax.get_lines() if str(ln.get_gid()).startswith(prefix)}


def _spans(ax, gid):
    return sorted((p.get_x(), p.get_x() + p.get_width()) for p in ax.patches if p.get_gid() == gid)


SPEC = {
    "task": "t", "t_step": 0.1, "tau": 0.05,
    "observations": {"x": {"signal": "s/x"}, "y": {"signal": "s/y"}},
    "components": {
        "a": {"critical": True, "penalties": [{"observe": "x", "shape": "linear", "zero": 1, "full": 3}],
              "rewards": [{"observe": "x", "shape": "step", "at": 0.5, "above": False, "max": 0.01}]},
        "b": {"rewards": [{"observe": "y", "shape": "gaussian", "center": 2.0, "sigma": 0.5}]},
    },
}


def test_spec_shapes_draw_every_arc_with_its_values():
    spec = read_spec(yaml.safe_dump(SPEC))
    fig, axes = plot_spec_shapes(spec)
    assert [ax.get_title(loc="left") for ax in axes] == ["a (critical)", "b"]
    a = _lines(axes[0], "arc:")
    assert set(a) == {"arc:a:penalties:0", "arc:a:rewards:0"}
    x, y = a["arc:a:penalties:0"].get_data()
    np.testing.assert_allclose(y, 0.05 * np.clip((x - 1) / 2, 0, 1))  # linear 1 -> 3, max τ
    x, y = a["arc:a:rewards:0"].get_data()
    np.testing.assert_allclose(y, np.where(x <= 0.5, 0.01, 0.0))  # step below 0.5, its own max
    assert x.min() < 0.5 < 3 < x.max()  # one range for both arcs of one observation
    x, y = _lines(axes[1], "arc:")["arc:b:rewards:0"].get_data()
    np.testing.assert_allclose(y, 0.05 * np.exp(-0.5 * ((x - 2) / 0.5) ** 2), atol=1e-12)
    assert x.min() <= 0.0 and x.max() >= 4.0  # ±4σ


def test_shape_range_covers_the_parameters():
    assert SHAPES["linear"].plot_range({"zero": 1.0, "full": 3.0}) == (0.5, 3.5)
    lo, hi = SHAPES["band"].plot_range({"low": 1.0, "high": 2.0, "margin": 0.5})
    assert lo < 0.0 and hi > 3.0
    assert SHAPES["constant"].plot_range({}) == (0.0, 1.0)


def test_omega_curves_follow_the_parameters():
    p = RoleParams(c_thresh=0.6, omega_max=(10.0, 20.0, 30.0), sensitivity_rate=0.2, sensitivity_accel=2.0)
    fig, (a3, a2, a1) = plot_omega_curves(p, omega_terms)
    c, w3 = _lines(a3, "omega3")["omega3"].get_data()
    np.testing.assert_allclose(np.interp([0.0, 0.6, 1.0], c, w3), [-30.0, 0.0, 30.0], atol=1e-9)
    r, w2 = _lines(a2, "omega2")["omega2"].get_data()
    assert np.interp(0.2, r, w2) == pytest.approx(10.0, rel=1e-3)  # half of ω2,max at λ_Ċ
    assert w2.max() < 20.0 and w2.min() > -20.0
    acc, w1 = _lines(a1, "omega1")["omega1"].get_data()
    assert np.interp(2.0, acc, w1) == pytest.approx(5.0, rel=1e-3)


def test_pressure_map_draws_each_frame_on_one_scale():
    f1 = np.arange(32 * 16, dtype=float).reshape(32, 16)
    f2 = np.zeros((32, 16))
    f2[3, 5] = 7.0
    fig, axes = plot_pressure_map([f1, f2], ["S1 P1", "S2 P3"], unit="kPa")
    images = [next(im for im in ax.get_images() if im.get_gid() == "pressure") for ax in axes]
    np.testing.assert_array_equal(images[0].get_array(), f1)
    np.testing.assert_array_equal(images[1].get_array(), f2)
    assert images[0].get_extent() == [0, 360, 0, 32]  # unrolled around the bar
    assert images[0].get_clim() == images[1].get_clim() == (0, f1.max())
    assert [ax.get_title() for ax in axes] == ["S1 P1", "S2 P3"]


def test_grip_activity_shades_the_established_grasps():
    t = np.arange(100) / 10
    total, active = np.sin(t) + 2, (t * 3).astype(int)
    fig, (ax_t, ax_a) = plot_grip_activity(t, total, active, [(1.0, 2.5), (6.0, 8.0)])
    np.testing.assert_array_equal(_lines(ax_t, "total")["total"].get_ydata(), total)
    np.testing.assert_array_equal(_lines(ax_a, "active")["active"].get_ydata(), active)
    for ax in (ax_t, ax_a):
        np.testing.assert_allclose(_spans(ax, "established"), [(1.0, 2.5), (6.0, 8.0)])


def test_posterior_lines_per_position_and_grasp_spans():
    t = np.arange(10) / 10
    p = np.full((10, 3), np.nan)
    p[2:6] = [0.2, 0.7, 0.1]
    est = np.zeros(10, bool)
    est[2:6] = True
    fig, ax = plot_posterior(t, p, ["P1", "P2", "P3"], est)
    lines = _lines(ax, "posterior:")
    assert set(lines) == {"posterior:P1", "posterior:P2", "posterior:P3"}
    np.testing.assert_array_equal(lines["posterior:P2"].get_ydata(), p[:, 1])
    np.testing.assert_allclose(_spans(ax, "established"), [(0.2, 0.6)])


def test_pca_components_line_is_the_mean_over_repeats():
    fig, ax = plot_pca_components([10, 100], [[3, 5], [8, 8]])
    line = _lines(ax, "components")["components"]
    np.testing.assert_array_equal(line.get_xdata(), [10, 100])
    np.testing.assert_array_equal(line.get_ydata(), [4, 8])


def test_components_by_size_counts_the_rank():
    from robconf.orientation.pca_sizes import components_by_size, find_components_by_size

    rng = np.random.default_rng(0)
    X = rng.normal(size=(200, 3)) @ rng.normal(size=(3, 40))  # rank 3: 3 components keep everything
    sizes, comps = components_by_size(X, [10, 50, 200], variance=0.999999, repeats=2)
    np.testing.assert_array_equal(sizes, [10, 50, 200])
    assert (comps <= 3).all() and (comps[-1] == 3).all()
    tree = {"evaluation": {"pca": {"training_sizes": [10, 20], "components_95": [4, 6]}}}
    s, c = find_components_by_size(tree)
    np.testing.assert_array_equal(s, [10, 20]) and np.testing.assert_array_equal(c, [4, 6])
    assert find_components_by_size({"evaluation": {"svm": {"accuracy": 0.9}}}) is None


def test_force_relation_points_are_fh_against_fg():
    t = np.arange(0, 10, 0.01)
    fg = 2 * t + 1
    th = np.arange(0, 10, 0.05)
    fh = np.stack([3 * th, 4 * th, 0 * th], axis=1)  # |F_H| = 5 t
    fig, ax = plot_force_relation(t, fg, (th, fh), labels=("robot/F_H", "grip/force"))
    points = next(c for c in ax.collections if c.get_gid() == "fg-fh")
    xy = points.get_offsets()
    keep = t <= th[-1]
    np.testing.assert_allclose(xy[:, 0], 5 * t[keep], atol=1e-9)
    np.testing.assert_allclose(xy[:, 1], fg[keep])
    assert ax.get_xlabel() == "robot/F_H (N)" and ax.get_ylabel() == "grip/force (N)"


# --------------------------------------------------------------------------- the fixes
def _enabled_spec(with_condition: bool) -> str:
    spec = {
        "task": "t", "t_step": 0.1, "tau": 0.05,
        "observations": {"x": {"signal": "s/x"}, "on": {"signal": "s/on"}},
        "components": {
            "cond": {"penalties": [{"observe": "x", "shape": "linear", "zero": 0, "full": 1}]},
            "always": {"penalties": [{"observe": "x", "shape": "linear", "zero": 0, "full": 1}]},
        },
    }
    if with_condition:
        spec["components"]["cond"]["enabled_when"] = "on > 0.5"
    return yaml.safe_dump(spec)


@pytest.mark.parametrize("with_condition", [True, False])
def test_roles_shade_only_each_components_own_enabled_spans(with_condition):
    from robconf.plotting.roles import plot_role_change
    from robconf.role_change import compute_roles
    from robconf.role_change.results import ConfidenceData, figure_context

    t = np.arange(100) / 10
    on = ((t >= 2) & (t < 5)).astype(float)
    spec = read_spec(_enabled_spec(with_condition))
    result = score(log_of({"s/x": (t, 0.1 * np.ones_like(t)), "s/on": (t, on)}), spec)
    conf = ConfidenceData.from_result(result)
    assert conf.enabled is not None and conf.enabled[:, conf.components.index("always")].all()
    ctx = figure_context(None, spec, conf)
    series = compute_roles(conf.time, conf.C, RoleParams())
    fig, axes = plot_role_change(series, conf, ctx)
    shaded = _spans(axes[0], "enabled")
    if with_condition:
        np.testing.assert_array_equal(ctx["enabled"], on[:len(conf.time)] > 0.5)
        assert set(ctx["enabled_by"]) == {"cond"}
        assert len(shaded) == 1 and shaded[0][0] == pytest.approx(2.0) and shaded[0][1] == pytest.approx(5.0)
    else:
        assert ctx["enabled"] is None and shaded == []  # nothing to shade: every component is always enabled


def test_drop_names_every_critical_component_at_its_floor():
    obs = {"x": {"signal": "s/x"}, "y": {"signal": "s/y"}}
    comps = {"a": {"critical": True, "penalties": [{"observe": "x", "shape": "linear", "zero": 0, "full": 1}]},
             "b": {"critical": True, "penalties": [{"observe": "y", "shape": "linear", "zero": 0, "full": 1}]},
             "c": {"penalties": [{"observe": "y", "shape": "constant", "max": 0.0}]}}
    spec = read_spec(yaml.safe_dump({"task": "t", "t_step": 0.1, "tau": 0.2, "observations": obs,
                                      "components": comps}))
    t = np.arange(101) * 0.1
    both = np.where((t > 2) & (t < 6), 1.0, 0.0)  # a and b fail together and reach φ = 0
    r = score(log_of({"s/x": (t, both), "s/y": (t, both)}), spec)
    k = int(np.argmin(r.C))
    assert r.C[k] == 0 and (r.loss[k] <= 0).all()  # each alone leaves C at 0: every loss is 0
    (drop,) = summarize(r, 0.1, [0.5], 0.5)["drops"]
    assert drop["components"] == ["a", "b"] and drop["component"] == "a + b"


def test_drop_with_one_culprit_names_it_alone():
    obs = {"x": {"signal": "s/x"}}
    comps = {"a": {"critical": True, "penalties": [{"observe": "x", "shape": "linear", "zero": 0, "full": 1}]},
             "b": {"penalties": [{"observe": "x", "shape": "constant", "max": 0.0}]}}
    spec = read_spec(yaml.safe_dump({"task": "t", "t_step": 0.1, "tau": 0.1, "observations": obs,
                                      "components": comps}))
    t = np.arange(101) * 0.1
    r = score(log_of({"s/x": (t, np.where((t > 2) & (t < 4), 1.0, 0.0))}), spec)
    (drop,) = summarize(r, 0.1, [0.5], 0.5)["drops"]
    assert drop["components"] == ["a"] and drop["component"] == "a"


def test_tables_continue_below_instead_of_cutting():
    from rich.console import Console

    from robconf_cli.output import table

    cols = ["result", "subject", "session", "status", "mean C", "min C", "changes", "robot s", "unexpected",
            "human-init.", "unknown"]
    row = ["anbot-blasting-normal-roles.h5", "S1", "LF-S1", "ok", 0.98765, 0.5, 3, 12.5, 11, 22, 33]
    console = Console(width=80, record=True)
    console.print(table("t", cols, [row]))
    text = console.export_text()
    assert max(len(line) for line in text.splitlines()) <= 80
    for value in ["anbot-blasting-normal-roles.h5", "0.9877", "12.5", "11", "22", "33", *cols]:
        assert value in text, value
    assert "…" not in text and "t (continued)" in text
    wide = Console(width=200, record=True)
    wide.print(table("t", cols, [row]))
    assert "continued" not in wide.export_text()


# --------------------------------------------------------------------------- commands
def test_spec_plot_writes_shapes_and_omega(cli, tmp_path):
    out = tmp_path / "shapes.png"
    result = cli("spec", "plot", REPO / "configs" / "anbot-blasting.yaml", "-o", out)
    assert result.exit_code == 0, result.output
    assert out.read_bytes()[:4] == b"\x89PNG" and (tmp_path / "shapes-omega.png").read_bytes()[:4] == b"\x89PNG"
    bad = cli("spec", "plot", REPO / "configs" / "anbot-blasting.yaml", "-o", tmp_path / "x.gif")
    assert bad.exit_code == 2 and "unknown figure format" in bad.stderr


def test_detect_reactions_plot_adds_fg_against_fh(cli, tmp_path):
    fig = tmp_path / "r.png"
    result = cli("detect-reactions", REPO / "sample_logs" / "grasp-reaction.h5", "-o", tmp_path / "o.h5",
                 "--plot", fig, "--json")
    assert result.exit_code == 0, result.output
    assert (tmp_path / "r-fg-fh.png").read_bytes()[:4] == b"\x89PNG"


def test_peak_frames_pick_the_highest_total_of_each_span():
    from robconf.plotting.grip import peak_frames

    t = np.arange(10.0)
    total = np.array([0, 5, 9, 4, 0, 0, 3, 8, 1, 0], dtype=float)
    assert peak_frames(t, total, [(1, 3), (6, 8)]) == ([2, 7], ["grasp 1 at 2.0 s", "grasp 2 at 7.0 s"])
    assert peak_frames(t, total, []) == ([2], ["peak frame at 2.0 s"])
    assert peak_frames(t, total, [(1, 3)] * 9, max_panels=2)[0] == [2, 2]


def test_calibrate_apply_plot_draws_the_peak_frames(cli, tmp_path):
    from robconf.io import open_log

    samples = REPO / "sample_logs"
    cal = tmp_path / "cal.h5"
    assert cli("calibrate", "fit", "--zero", samples / "sensor-zero.h5", "--equilibration",
               samples / "sensor-equilibration.h5", "-o", cal, "-q").exit_code == 0
    fig = tmp_path / "c.png"
    out = tmp_path / "o.h5"
    result = cli("calibrate", "apply", samples / "grasp-S1-LF.h5", "--calibration", cal, "-o", out, "--plot", fig, "-q")
    assert result.exit_code == 0, result.output
    for name in ("c.png", "c-map.png", "c-grip.png"):
        assert (tmp_path / name).read_bytes()[:4] == b"\x89PNG"
    with open_log(out) as r:
        grasps = r.read_table("/truth/orientation/grasps")
        _, total = r.read_signal("/calibrated/grip/total")
    assert total.max() > 0 and len(grasps["start"]) >= 8  # eight grasps: the map has a panel for each
