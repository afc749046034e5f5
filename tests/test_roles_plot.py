"""The role-change figures: rendered, then inspected for their axes, lines, spans and markers."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.colors import to_hex
from roles_helpers import PATH, score_role_change

from robconf.plotting.roles import nearest_segment, plot_path, plot_roles, run_sections, spans
from robconf.role_change import RoleParams, compute_roles


def _gid_lines(ax, gid):
    return [ln for ln in ax.get_lines() if ln.get_gid() == gid]


def _gid_collections(ax, gid):
    return [c for c in ax.collections if c.get_gid() == gid]


def _gid_patches(ax, gid):
    return [p for p in ax.patches if p.get_gid() == gid]


def _span_x(patch):
    """(start, end) in data x of an axvspan (a Rectangle in data x, axes y)."""
    return patch.get_x(), patch.get_x() + patch.get_width()


@pytest.fixture(scope="module")
def drop_result():
    t = np.arange(300) * 0.1
    C = np.ones(300)
    C[100:150] = np.linspace(1, 0.1, 50)
    C[150:200] = 0.1
    C[200:260] = np.linspace(0.1, 1.0, 60)
    C[260:] = 1.0
    phi = np.stack([C, np.clip(C + 0.2, 0, 1)], axis=1)
    enabled = (t > 5) & (t < 25)
    return compute_roles(t, C, RoleParams(hysteresis=3.0)), phi, C, enabled


def test_plot_roles_panels_lines_and_spans(drop_result):
    import matplotlib.pyplot as plt

    res, phi, C, enabled = drop_result
    fig, axes = plot_roles(res, phi=phi, components=["accuracy", "speed"], C=C, enabled=enabled)
    fig.canvas.draw()
    assert len(axes) == 5
    assert axes[0].get_ylabel() == "control value Ω"
    assert [a.get_ylabel() for a in axes[1:4]] == ["mean confidence C̄"] * 3
    assert [tw.get_ylabel() for tw in fig.roles_twin_axes] == [
        "ω1 (acceleration term)", "ω2 (rate term)", "ω3 (confidence term)"]
    assert axes[4].get_ylabel() == "performance φ" and axes[-1].get_xlabel() == "time (s)"
    # the data drawn is the result's
    np.testing.assert_array_equal(_gid_lines(axes[0], "omega")[0].get_ydata(), res.omega)
    for tw, key in zip(fig.roles_twin_axes, ("omega1", "omega2", "omega3")):
        np.testing.assert_array_equal(_gid_lines(tw, key)[0].get_ydata(), getattr(res, key))
    assert {ln.get_gid() for ln in axes[4].get_lines()} >= {"phi:accuracy", "phi:speed", "C"}
    # hysteresis band and threshold
    assert len(_gid_lines(axes[0], "hysteresis")) == 2
    assert _gid_lines(axes[3], "c_thresh")[0].get_ydata()[0] == pytest.approx(0.5)
    # change lines: red at the take-over, blue at the hand-back, on every panel
    t_robot = res.change_time[res.change_to == "robot"]
    t_human = res.change_time[res.change_to == "human"]
    assert len(t_robot) == 1 and len(t_human) == 1
    for ax in axes:
        (red,) = _gid_collections(ax, "change-robot")
        (blue,) = _gid_collections(ax, "change-human")
        assert [seg[0][0] for seg in red.get_segments()] == pytest.approx(list(t_robot))
        assert [seg[0][0] for seg in blue.get_segments()] == pytest.approx(list(t_human))
        assert to_hex(red.get_color()[0]) == "#ff0000" and to_hex(blue.get_color()[0]) == "#0000ff"
        # one shaded span from 5.1 s to 24.9 s + one step
        (span,) = _gid_patches(ax, "enabled")
        x0, x1 = _span_x(span)
        assert x0 == pytest.approx(5.1) and x1 == pytest.approx(25.0)
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "robot takes control" in legend and "robot gives control back" in legend
    assert any("enabling signal" in s for s in legend)
    plt.close(fig)


def test_plot_roles_without_phi_has_four_panels(drop_result):
    import matplotlib.pyplot as plt

    res, _, _, _ = drop_result
    fig, axes = plot_roles(res)
    assert len(axes) == 4 and axes[-1].get_xlabel() == "time (s)"
    assert not _gid_patches(axes[0], "enabled")
    plt.close(fig)


def test_plot_path_markers_and_sections():
    import matplotlib.pyplot as plt

    t = np.linspace(0, 1, 200)
    pts = np.stack([0.8 * t, np.full_like(t, 0.5) + 0.01 * np.sin(20 * t)], axis=1)
    sections = np.where(t < 0.5, 0, 1)
    cp = pts[[50, 150]]
    fig, ax = plot_path(pts, path=PATH, change_points=cp, change_to=["robot", "human"], sections=sections)
    (red,) = _gid_lines(ax, "change-robot")
    (blue,) = _gid_lines(ax, "change-human")
    assert red.get_marker() == "o" and red.get_color() == "red" and blue.get_color() == "blue"
    np.testing.assert_allclose(np.c_[red.get_xdata(), red.get_ydata()], cp[:1])
    np.testing.assert_allclose(np.c_[blue.get_xdata(), blue.get_ydata()], cp[1:])
    assert _gid_lines(ax, "reference-path") and _gid_lines(ax, "trace:0") and _gid_lines(ax, "trace:1")
    assert ax.get_xlabel() == "x on the wall (m)" and ax.get_ylabel() == "y on the wall (m)"
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "actual path, section 1" in labels and "robot takes control" in labels
    plt.close(fig)


def test_spans_and_sections_helpers():
    t = np.arange(10) * 0.1
    mask = np.array([0, 1, 1, 0, 1, 1, 1, 0, 0, 1], bool)
    assert spans(t, mask) == [(pytest.approx(0.1), pytest.approx(0.3), None),
                              (pytest.approx(0.4), pytest.approx(0.7), None),
                              (pytest.approx(0.9), pytest.approx(1.0), None)]
    assert spans(t, np.zeros(10, bool)) == []
    seg = np.array([3, 0, 0, 0, 1, 0, 1, 1, 2, 2])
    np.testing.assert_array_equal(run_sections(mask, seg), [-1, 0, 0, -1, 1, 1, 1, -1, -1, 2])
    pts = np.array([[0.4, 0.52], [0.82, 0.25], [0.4, -0.01], [-0.02, 0.3], [np.nan, 0.0]])
    np.testing.assert_array_equal(nearest_segment(pts, PATH), [0, 1, 2, 3, -1])


@pytest.fixture(scope="module")
def poor_scored(tmp_path_factory):
    from robconf.io import write_log
    from robconf.simulation import simulate

    folder = tmp_path_factory.mktemp("plots")
    sim = folder / "poor.h5"
    write_log(sim, simulate("role-change", seed=2, operator="poor", duration=40.0))
    return score_role_change(sim, folder / "poor-scored.h5")


@pytest.mark.parametrize("ext, magic", [(".png", b"\x89PNG"), (".svg", b"<?xml"), (".pdf", b"%PDF")])
def test_cli_plot_writes_both_figures_by_extension(cli, poor_scored, tmp_path, ext, magic):
    fig = tmp_path / f"roles{ext}"
    res = cli("roles", poor_scored, "-o", tmp_path / "out.h5", "--plot", fig)
    assert res.exit_code == 0, res.output
    path_fig = tmp_path / f"roles-path{ext}"
    for f in (fig, path_fig):
        assert f.read_bytes()[:len(magic)] == magic
    if ext == ".svg":
        text = fig.read_text()
        assert "robot takes control" in text and "time (s)" in text
        assert "x on the wall (m)" in path_fig.read_text()


def test_cli_figure_content_from_log(poor_scored, tmp_path):
    """The figure the command draws: shaded blasting sections coloured per section, changes on the path."""
    import matplotlib.pyplot as plt

    from robconf.io import open_log
    from robconf.role_change import compute_roles, role_params
    from robconf.role_change.results import figure_context, read_confidence
    from robconf.scoring.spec import read_spec

    with open_log(poor_scored) as reader:
        conf = read_confidence(reader)
        spec = read_spec(conf.task_spec)
        ctx = figure_context(reader, spec, conf)
        _, button = reader.read_signal("robot/blast_button")
        sections_truth = reader.read_table("/truth/sections")
    assert ctx["enabled"].any() and ctx["path"] is not None and ctx["path"]["points"].shape[1] == 2
    result = compute_roles(conf.time, conf.C, role_params(spec.roles, spec.t_step))
    seg = nearest_segment(ctx["path"]["grid_points"], ctx["path"]["polyline"])
    secs = run_sections(ctx["enabled"], seg)
    fig, axes = plot_roles(result, phi=conf.phi, components=conf.components, C=conf.C,
                           enabled=ctx["enabled"], sections=secs)
    shaded = _gid_patches(axes[0], "enabled")
    assert len(shaded) == 4  # four blasting sections, one span each
    starts = sorted(_span_x(p)[0] for p in shaded)
    np.testing.assert_allclose(starts, sections_truth["start"], atol=0.11)
    colours = {tuple(np.round(p.get_facecolor()[:3], 3)) for p in shaded}
    assert len(colours) == 4
    plt.close(fig)
