"""The role-change scenario: the blasting path, the button, the strays of a poor operator."""

from __future__ import annotations

import numpy as np
import pytest
from roles_helpers import PATH, distance

from robconf.exceptions import UsageError
from robconf.simulation import simulate


def test_deterministic_and_same_course_for_both_operators():
    a = simulate("role-change", seed=4, duration=30.0)
    b = simulate("role-change", seed=4, duration=30.0)
    np.testing.assert_array_equal(a.streams["robot"].signals["blast_point"], b.streams["robot"].signals["blast_point"])
    poor = simulate("role-change", seed=4, duration=30.0, operator="poor")
    np.testing.assert_array_equal(a.streams["robot"].signals["blast_button"],
                                  poor.streams["robot"].signals["blast_button"])
    assert a.meta["scenario"] == "role-change" and a.meta["operator"] == "normal"


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_normal_operator_stays_within_error_boundary(seed):
    log = simulate("role-change", seed=seed, duration=40.0)
    r = log.streams["robot"]
    on = r.signals["blast_button"] > 0
    d = distance(r.signals["blast_point"])
    boundary = log.truth["error_boundary"]
    lapse = _in_spans(r.time, log.truth["lapses"])
    # outside its lapses the spot stays inside the error boundary ...
    assert d[on & ~lapse].max() < boundary
    assert len(log.truth["stray"]) == 0
    # ... and each lapse (one per section) is brief and mild: just past the boundary, under 6 cm
    lapses = log.truth["lapses"].columns
    assert len(lapses["start"]) == 4
    for start, end in zip(lapses["start"], lapses["end"]):
        inside = (r.time >= start) & (r.time <= end)
        assert 1.0 <= end - start <= 2.0
        assert boundary < d[inside].max() < 0.06
    # the four sections, pressed in order, each along its own edge of the path
    sec = log.truth["section"]
    assert set(np.unique(sec[on])) == {1, 2, 3, 4}
    assert (np.diff(sec[on]) >= 0).all()
    pts = r.signals["blast_point"]
    mid = [np.median(pts[sec == s], axis=0) for s in (1, 2, 3, 4)]
    edges = (PATH[:-1] + PATH[1:]) / 2
    np.testing.assert_allclose(mid, edges, atol=0.08)
    assert r.time[1] - r.time[0] == pytest.approx(0.01)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_poor_operator_strays_in_the_truth_intervals(seed):
    log = simulate("role-change", seed=seed, duration=40.0, operator="poor")
    r = log.streams["robot"]
    d = distance(r.signals["blast_point"])
    stray = log.truth["stray"].columns
    assert len(stray["start"]) == 2
    boundary = log.truth["error_boundary"]
    out = d > boundary
    for s, e, sec, peak in zip(stray["start"], stray["end"], stray["section"], stray["peak_deviation"]):
        inside = (r.time >= s) & (r.time <= e)
        assert e - s > 1.5 and peak > 0.05
        assert out[inside].mean() > 0.9
        assert set(np.unique(log.truth["section"][inside])) == {sec}
    # outside the stray intervals the poor operator is as accurate as the normal one
    in_any = np.zeros(len(r.time), bool)
    for s, e in zip(stray["start"], stray["end"]):
        in_any |= (r.time >= s - 0.05) & (r.time <= e + 0.05)
    assert not out[~(in_any | _in_spans(r.time, log.truth["lapses"]))].any()


def _in_spans(time, table):
    """Whether each time is inside one of the table's (start, end) rows."""
    inside = np.zeros(len(time), bool)
    for s, e in zip(table.columns["start"], table.columns["end"]):
        inside |= (time >= s) & (time <= e)
    return inside


def test_chosen_stray_sections_and_option_errors(cli, tmp_path):
    log = simulate("role-change", seed=1, duration=40.0, operator="poor", stray_sections=[1, 4])
    assert log.truth["stray"].columns["section"].tolist() == [1, 4]
    for bad in ({"duration": 5.0}, {"operator": "bad"}, {"stray_sections": [5]}, {"rate": 1.0},
                {"error_boundary": 0.0}):
        with pytest.raises(UsageError):
            simulate("role-change", seed=0, **bad)
    res = cli("simulate", "role-change", "-o", tmp_path / "x.h5", "--operator", "poor", "--duration", "25",
              "--set", "stray_sections=[2]", "-q")
    assert res.exit_code == 0, res.output
    res = cli("simulate", "role-change", "-o", tmp_path / "y.h5", "--duration", "5")
    assert res.exit_code == 2 and res.stderr.startswith("error: ") and not (tmp_path / "y.h5").exists()
