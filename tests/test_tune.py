"""`robconf tune` (docs/method.md §13): spec places, grids and samples, re-scoring, the chosen spec."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest

import robconf
from robconf.evaluation import evaluate
from robconf.exceptions import ParameterError
from robconf.scoring.spec import read_spec
from robconf.scoring.spec_paths import SpecPath, edit_spec_text, parse_path
from robconf.tuning import candidates, parse_objective, parse_vary, tune

REPO = Path(__file__).resolve().parents[1]
SPEC = REPO / "tests" / "data" / "specs" / "anbot-0.2.yaml"


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    from robconf.io import write_log
    from robconf.simulation import simulate

    folder = tmp_path_factory.mktemp("tune")
    out = []
    for operator in ("normal", "poor"):
        for seed in (1, 2):
            path = folder / f"{operator}-{seed}.h5"
            write_log(path, simulate("anbot-blasting", seed=seed, operator=operator))
            out.append(str(path))
    return out


# --------------------------------------------------------------------------- places and ranges
@pytest.mark.parametrize("text, name, score", [
    ("c_thresh", "roles.c_thresh", False),
    ("min_dwell", "roles.min_dwell", False),
    ("omega2_max", "roles.omega_max[1]", False),
    ("c_min", "confidence.c_min", True),
    ("tau", "tau", True),
    ("components.path_variation.penalties[0].zero", "components.path_variation.penalties[0].zero", True),
])
def test_places_are_read_with_their_short_names(text, name, score):
    path = parse_path(text)
    assert path.name == name and path.changes_score is score


@pytest.mark.parametrize("vary, needle", [
    ("components.pth.penalties[0].zero=0.01:0.03:0.01", "components.pth does not exist"),
    ("components.path_variation.penalties[4].zero=1,2", "penalties[4] does not exist"),
    ("components.path_variation.penalties[0].zeroo=1,2", "did you mean 'zero'"),
    ("components.path_variation.penalties[0].shape=1,2", "holds 'linear'"),
    ("c_thresh=0.5,1.5", "must be < 1 at roles.c_thresh"),
    ("x..y=1,2", "bad part ''"),
    ("c_thresh", "PLACE=a:b:step"),
    ("c_thresh=0.9:0.5:0.1", "end at or above its start"),
    ("c_thresh=0.5:0.9:0", "positive step"),
    ("c_thresh=0.5:0.9", "needs a sampled search"),
    ("c_thresh=a,b", "of numbers"),
])
def test_a_bad_place_or_range_is_one_error_naming_it(vary, needle):
    spec = read_spec(SPEC)
    with pytest.raises(ParameterError) as info:
        candidates(spec, [parse_vary(vary)])
    assert info.value.param == "vary" and needle in str(info.value)
    assert "\n" not in str(info.value)


def test_grid_list_and_samples():
    spec = read_spec(SPEC)
    grid = candidates(spec, [parse_vary("c_thresh=0.5:0.7:0.1"), parse_vary("c_min=0,0.3")])
    c, m = parse_path("c_thresh"), parse_path("c_min")
    assert grid[0] == {c: 0.6, m: 0.3}  # the spec as given first
    assert [(g[c], g[m]) for g in grid[1:]] == [(0.5, 0.0), (0.5, 0.3), (0.6, 0.0), (0.7, 0.0), (0.7, 0.3)]
    a = candidates(spec, [parse_vary("c_thresh=0.5:0.9"), parse_vary("tau=0.01,0.02,0.03")], samples=15, seed=3)
    b = candidates(spec, [parse_vary("c_thresh=0.5:0.9"), parse_vary("tau=0.01,0.02,0.03")], samples=15, seed=3)
    assert a == b and 2 <= len(a) <= 16
    assert all(0.5 <= x[c] <= 0.9 and x[parse_path("tau")] in (0.01, 0.02, 0.03) for x in a[1:])
    assert candidates(spec, [parse_vary("c_thresh=0.5:0.9")], samples=15, seed=4) != a


def test_objective_names_columns():
    assert parse_objective("false_takeovers, -caught") == ("false_takeovers", "-caught")
    with pytest.raises(ParameterError, match="columns of the candidates"):
        parse_objective("false_alarms")


def test_edited_text_keeps_comments_and_layout():
    text = SPEC.read_text()
    out = edit_spec_text(text, {parse_path("c_thresh"): 0.74,
                                SpecPath("", ("components", "path_variation", "penalties", 0, "zero")): 0.021})
    before, after = text.splitlines(), out.splitlines()
    assert len(before) == len(after)
    changed = [(x, y) for x, y in zip(before, after) if x != y]
    assert changed == [
        ("      - {observe: path_dev, shape: linear, zero: 0.03, full: 0.06}",
         "      - {observe: path_dev, shape: linear, zero: 0.021, full: 0.06}"),
        ("  c_thresh: 0.6     # grit-blasting is a high-risk task (thesis Table 5.1)",
         "  c_thresh: 0.74    # grit-blasting is a high-risk task (thesis Table 5.1)"),
    ]


# --------------------------------------------------------------------------- the search
def _reference_row(spec, logs, within=5.0):
    """Score, roles and evaluate each log as the commands do."""
    results = [robconf.roles(robconf.score(robconf.read_log(p), spec), spec) for p in logs]
    return evaluate(results, within=within).overall


def test_chosen_spec_scored_again_reproduces_its_row(logs, tmp_path):
    result = tune(SPEC, logs, vary=["c_thresh=0.6:0.8:0.1", "c_min=0,0.3",
                                    "components.path_variation.penalties[0].zero=0.02,0.03"], jobs=2)
    assert len(result.rows) == 1 + 3 * 2 * 2 - 1  # the spec as given is one grid point
    files = result.write(tmp_path / "tune")
    chosen = read_spec(Path(files["spec"]))
    row = result.rows[result.chosen]
    ref = _reference_row(chosen, logs)
    for key in ("episodes", "caught", "missed", "takeovers", "false_takeovers", "logs_with_false_takeovers"):
        assert row[key] == ref[key], key
    for key in ("latency_mean", "latency_max", "robot_time_in", "robot_time_out"):
        assert (math.isnan(row[key]) and math.isnan(ref[key])) or row[key] == pytest.approx(ref[key], abs=1e-9), key
    # and candidate 0 is the spec as given
    ref0 = _reference_row(read_spec(SPEC), logs)
    assert result.rows[0]["caught"] == ref0["caught"] and result.rows[0]["false_takeovers"] == ref0["false_takeovers"]
    # the chosen row is the best by the objective (lexicographic)
    key = [(r["false_takeovers"], r["missed"], r["latency_mean"]) for r in result.rows]
    assert key[result.chosen] == min(key, key=lambda k: (k[0], k[1], math.inf if math.isnan(k[2]) else k[2]))
    assert result.chosen in result.front
    text = Path(files["spec"]).read_text()
    assert text.startswith("# Tuned by `robconf tune` on 4 logs")
    assert "# grit-blasting is a high-risk task" in text  # comments kept
    with open(files["candidates"]) as fh:
        assert len(list(csv.DictReader(fh))) == len(result.rows)


def test_roles_only_candidates_reuse_the_scored_logs(logs, monkeypatch):
    import robconf.scoring.confidence as confidence

    calls = []
    real = confidence.compute_confidence

    def counting(*args, **kwargs):
        calls.append(kwargs.get("observations") is not None)
        return real(*args, **kwargs)

    monkeypatch.setattr(confidence, "compute_confidence", counting)
    result = tune(SPEC, logs[:2], vary=["c_thresh=0.5:0.9:0.1", "min_dwell=0,1"], jobs=1)
    assert len(result.rows) == 10 and len(calls) == 2  # one scoring per log
    calls.clear()
    import robconf.scoring.observations as observations

    obs_calls = []
    real_obs = observations.compute_observations
    monkeypatch.setattr(observations, "compute_observations", lambda *a, **k: obs_calls.append(1) or real_obs(*a, **k))
    tune(SPEC, logs[:2], vary=["c_thresh=0.5,0.7", "tau=0.01,0.02"], jobs=1)
    assert len(calls) == 2 * 2  # per log: one scoring per distinct tau (0.02 is the spec's)
    assert all(calls) and len(obs_calls) == 2  # the observations computed once per log and re-used


def test_a_log_without_truth_is_a_data_error_naming_it(tmp_path):
    import numpy as np
    from roles_helpers import log_of

    t = np.round(np.arange(600) * 0.1, 10)
    path = tmp_path / "no-truth.h5"
    log_of({"robot/manipulability": (t, np.full(600, 0.1)), "robot/operator_force": (t, np.ones((600, 3))),
            "robot/blast_angle": (t, np.zeros(600)), "robot/blast_point": (t, np.zeros((600, 2))),
            "robot/blast_button": (t, np.ones(600))}).save(path)
    with pytest.raises(robconf.exceptions.DataError, match="no /truth episodes"):
        tune(SPEC, [str(path)], vary=["c_thresh=0.5,0.7"])


def test_cli_tune(cli, logs, tmp_path):
    out = tmp_path / "t"
    res = cli("tune", SPEC, *logs, "--vary", "c_thresh=0.6,0.7", "--vary", "c_min=0,0.3", "-o", out, "--json")
    assert res.exit_code == 0, res.output
    info = json.loads(res.stdout)
    assert info["candidates"] == 4 and len(info["rows"]) == 4
    assert sorted(p.name for p in out.iterdir()) == ["anbot-0.2-tuned.yaml", "candidates.csv", "front.png", "logs.csv"]
    res = cli("tune", SPEC, *logs, "--vary", "c_thresh=0.6,0.7")
    assert res.exit_code == 0 and "chosen: candidate" in res.stdout and "nothing written" in res.stdout
    for args, needle in [
        (["--vary", "components.nope.penalties[0].zero=1,2"], "--vary"),
        (["--vary", "c_thresh=0.6,0.7", "--objective", "nope"], "--objective"),
        (["--vary", "c_thresh=0.6,0.7", "--samples", "0"], "--samples"),
        (["--vary", "c_thresh=0.6,0.7", "-o", tmp_path / "no" / "such"], "parent does not exist"),
    ]:
        res = cli("tune", SPEC, *logs, *args)
        assert res.exit_code == 2 and needle in res.stderr, res.output
        assert len(res.stderr.strip().splitlines()) == 1
