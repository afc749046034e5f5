"""robconf study (docs/method.md §12): statistics against scipy and plain references, the design
checks, bad input through the command line, and each metric against the steps' own summaries."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from robconf.studies.stats import cliffs_delta, hedges_g, hedges_gz, holm


# ----------------------------------------------------------------------------- plain references
def _holm_reference(p: list[float]) -> list[float]:
    """Holm by its textbook definition: for each p, the max over the smaller-or-equal ranks."""
    m = len(p)
    order = sorted(range(m), key=lambda i: (p[i], i))
    adj = [0.0] * m
    for rank, i in enumerate(order):
        adj[i] = max(min(1.0, (m - r) * p[order[r]]) for r in range(rank + 1))
    return adj


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(0, 1), min_size=1, max_size=12))
def test_holm_equals_the_plain_reference(p):
    assert np.allclose(holm(p), _holm_reference(p), rtol=0, atol=1e-12)


def test_holm_hand_computed_and_nan_left_out():
    # p = .01, .04, .03 (m = 3): .03, max(.06, .03)=.06, max(.04·1, .06) = .06
    assert np.allclose(holm([0.01, 0.04, 0.03]), [0.03, 0.06, 0.06])
    out = holm([0.02, math.nan, 0.5])  # m = 2
    assert out[0] == pytest.approx(0.04) and math.isnan(out[1]) and out[2] == pytest.approx(0.5)


def test_cliffs_delta_hand_computed():
    # a = [1, 2, 3], b = [2, 4]: pairs > : (3,2) = 1; < : (1,2),(1,4),(2,4),(3,4) = 4; ties 1 → (1-4)/6
    assert cliffs_delta(np.array([1, 2, 3]), np.array([2, 4])) == pytest.approx(-0.5)
    assert cliffs_delta(np.array([5, 6]), np.array([1, 2])) == 1.0


def test_hedges_g_hand_computed():
    # a = [1, 2, 3] (mean 2, var 1), b = [3, 4, 5, 6] (mean 4.5, var 5/3):
    # s_p² = (2·1 + 3·5/3)/5 = 1.4, d = −2.5/√1.4, J = 1 − 3/(4·7 − 9) = 1 − 3/19
    a, b = np.array([1.0, 2, 3]), np.array([3.0, 4, 5, 6])
    assert hedges_g(a, b) == pytest.approx((1 - 3 / 19) * -2.5 / math.sqrt(1.4))
    # paired: d = [1, 2, 3, 6] (mean 3, sd √(14/3)), J = 1 − 3/(4·3 − 1)
    d = np.array([1.0, 2, 3, 6])
    assert hedges_gz(d) == pytest.approx((1 - 3 / 11) * 3 / math.sqrt(14 / 3))
    assert math.isnan(hedges_g(np.array([1.0]), b))


# ----------------------------------------------------------------------------- a small study on disk
@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """3 normal and 3 poor role-change operators (independent) and 3 subjects × 2 (paired)."""
    from robconf.simulation.study import simulate_study

    root = tmp_path_factory.mktemp("study")
    ind = simulate_study(root / "ind", subjects=3, duration=20, rate=50)
    pair = simulate_study(root / "pair", subjects=3, duration=20, rate=50, design="paired", seed=100)
    return root, ind, pair


def test_statistics_equal_scipy_on_the_metrics_table(small):
    import robconf

    _, ind, _ = small
    s = robconf.study(ind[:-1], design=ind[-1], by="condition")
    comp = s.compare().set_index(["metric", "test"])
    m = s.metrics
    a, b = m[m.condition == "normal"]["mean_C"].to_numpy(), m[m.condition == "poor"]["mean_C"].to_numpy()
    row = comp.loc[("mean_C", "welch t")]
    t = stats.ttest_ind(a, b, equal_var=False)
    assert (row.n_a, row.n_b, row.design) == (3, 3, "independent")
    assert row.statistic == pytest.approx(t.statistic) and row.p == pytest.approx(t.pvalue)
    assert row.effect_size == pytest.approx(hedges_g(a, b))
    u = stats.mannwhitneyu(a, b, alternative="two-sided")
    row = comp.loc[("mean_C", "mann-whitney u")]
    assert row.statistic == pytest.approx(u.statistic) and row.p == pytest.approx(u.pvalue)
    assert row.effect_size == pytest.approx(cliffs_delta(a, b))
    welch = comp.xs("welch t", level="test")
    assert np.allclose(welch["p_holm"].to_numpy(), holm(welch["p"].to_numpy()), equal_nan=True)
    g = s.groups().set_index(["condition", "metric"]).loc[("poor", "mean_C")]
    assert (g.n, g["mean"], g.sd, g["median"]) == (3, pytest.approx(b.mean()), pytest.approx(b.std(ddof=1)),
                                                  pytest.approx(np.median(b)))
    assert g.q1 == pytest.approx(np.percentile(b, 25)) and g.q3 == pytest.approx(np.percentile(b, 75))


def test_paired_design_pairs_by_subject(small):
    import robconf

    _, _, pair = small
    s = robconf.study(pair[:-1], design=pair[-1])
    comp = s.compare().set_index(["metric", "test"])
    m = s.metrics.set_index(["subject", "condition"])["mean_C"].unstack()
    row = comp.loc[("mean_C", "paired t")]
    t = stats.ttest_rel(m["normal"], m["poor"])
    assert row.design == "paired" and row.n_a == 3
    assert row.statistic == pytest.approx(t.statistic) and row.p == pytest.approx(t.pvalue)
    assert row.effect_size == pytest.approx(hedges_gz((m["normal"] - m["poor"]).to_numpy()))
    w = stats.wilcoxon(m["normal"], m["poor"])
    assert comp.loc[("mean_C", "wilcoxon signed-rank")].p == pytest.approx(w.pvalue)
    # forced independent: Welch on the same logs
    assert set(robconf.study(pair[:-1], design=pair[-1], paired=False).compare()["test"]) == {
        "welch t", "mann-whitney u"}


def test_metrics_equal_the_steps_summaries(small, cli):
    """Each metric of a log is what robconf score / roles print for it (--json)."""
    import robconf

    _, ind, _ = small
    s = robconf.study(ind[:-1], design=ind[-1])
    for path in (ind[0], ind[-2]):  # a normal and a poor operator
        row = s.metrics.set_index("path").loc[str(path)]
        res = cli("score", path, "-o", str(path) + ".rescored.h5", "--json")
        assert res.exit_code == 0, res.output
        sc = json.loads(res.stdout)
        assert row.mean_C == pytest.approx(sc["mean_C"], abs=1e-9)
        assert row.min_C == pytest.approx(sc["min_C"], abs=1e-9)
        assert row.drops == len(sc["drops"])
        for thr, below in sc["below"].items():
            assert row[f"below_{thr}_s"] == pytest.approx(below["seconds"])
        ro = json.loads(cli("roles", str(path) + ".rescored.h5", "-o", str(path) + ".roles.h5", "--json").stdout)
        assert row.role_changes == len(ro["changes"])
        assert row.takeovers == sum(c["to"] == "robot" for c in ro["changes"])
        assert row.robot_time_s == pytest.approx(ro["robot_time_s"])
        assert len(row.sha256) == 64 and row.robconf_version == robconf.__version__


def test_reaction_metrics_equal_detect_reactions(tmp_path, cli):
    import robconf

    log = tmp_path / "r.h5"
    assert cli("simulate", "grasp-reaction", "-o", log, "--duration", "40", "--seed", "2").exit_code == 0
    out = tmp_path / "rx.h5"
    res = cli("detect-reactions", log, "-o", out, "--json")
    assert res.exit_code == 0, res.output
    summary = {r["kind"]: r for r in json.loads(res.stdout)["summary"]}
    s = robconf.study([out], by="scenario")
    row = s.metrics.iloc[0]
    for kind, r in summary.items():
        if kind == "release":
            continue
        assert row[f"reactions_{kind}"] == r["count"]
        for name in ("increase", "latency"):
            want, got = r[f"{name}_mean"], row[f"reactions_{kind}_{name}"]
            assert (want is None and math.isnan(got)) or got == pytest.approx(want)  # JSON writes NaN as null
    assert any("confidence: no /confidence" in n for n in s.notes)
    assert math.isnan(row.get("mean_C", math.nan))
    assert len(s.compare()) == 0 and any("no comparison" in n for n in s.notes)  # one group
    table = s.reactions()
    assert list(table["kind"]) == ["unexpected", "human_initiated", "unknown"]


# ----------------------------------------------------------------------------- the command line
def test_cli_writes_the_study_folder(small, cli, tmp_path):
    _, ind, _ = small
    out = tmp_path / "study"
    res = cli("study", *ind[:-1], "--design", ind[-1], "-o", out, "--json")
    assert res.exit_code == 0, res.output
    summary = json.loads(res.stdout)
    assert summary["logs"] == 6 and summary["groups"] == {"normal": 3, "poor": 3}
    for name in ("metrics.parquet", "metrics.csv", "groups.csv", "comparisons.csv", "study.json",
                 "figures/metrics.png", "figures/confidence.png"):
        assert (out / name).is_file(), name
    pq, csv = pd.read_parquet(out / "metrics.parquet"), pd.read_csv(out / "metrics.csv")
    assert list(pq.columns) == list(csv.columns) and len(pq) == 6
    assert np.allclose(pq["mean_C"], csv["mean_C"])
    comp = pd.read_csv(out / "comparisons.csv")
    assert {"n_a", "n_b", "p_holm", "effect_size"} <= set(comp.columns)
    # the same folder again: replaced, not refused
    assert cli("study", *ind[:-1], "--design", ind[-1], "-o", out, "-q").exit_code == 0


def _one_error(res, code: int, *words: str) -> None:
    assert res.exit_code == code, res.output
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), res.stderr
    assert "Traceback" not in res.output
    for w in words:
        assert w in lines[0], lines[0]


def test_bad_design_is_exit_3_naming_the_file(small, cli, tmp_path):
    _, ind, _ = small
    design = pd.read_csv(ind[-1])
    out = tmp_path / "out"
    # a design row for a file that does not exist
    extra = pd.concat([design, design.iloc[[0]].assign(file="ghost.h5")])
    extra.to_csv(ind[-1].parent / "extra.csv", index=False)
    _one_error(cli("study", *ind[:-1], "--design", ind[-1].parent / "extra.csv", "-o", out), 3, "ghost.h5",
               "missing file")
    # a log missing from the design
    design.iloc[1:].to_csv(ind[-1].parent / "short.csv", index=False)
    _one_error(cli("study", *ind[:-1], "--design", ind[-1].parent / "short.csv", "-o", out), 3,
               Path(ind[0]).name, "not in the design")
    # a duplicated row
    pd.concat([design, design.iloc[[0]]]).to_csv(ind[-1].parent / "dup.csv", index=False)
    _one_error(cli("study", *ind[:-1], "--design", ind[-1].parent / "dup.csv", "-o", out), 3, "more than once")
    # a log given twice
    _one_error(cli("study", ind[0], ind[0], "-o", out), 3, "twice")
    assert not out.exists()


def test_bad_usage_is_exit_2(small, cli, tmp_path):
    _, ind, _ = small
    _one_error(cli("study", *ind[:-1], "--by", "dose", "-o", tmp_path / "o"), 2, "dose")
    _one_error(cli("study", *ind[:-1], "-o", tmp_path / "no" / "such" / "o"), 2, "parent")
    _one_error(cli("study", *ind[:-1]), 2, "output")
    _one_error(cli("study", *ind[:-1], "--design", tmp_path / "none.csv", "-o", tmp_path / "o"), 2, "none.csv")
    not_hdf5 = tmp_path / "x.h5"
    not_hdf5.write_text("not a log")
    _one_error(cli("study", not_hdf5, "-o", tmp_path / "o"), 3, "x.h5")
    assert not (tmp_path / "o").exists()
    (tmp_path / "taken").mkdir()
    (tmp_path / "taken" / "keep.txt").write_text("mine")
    _one_error(cli("study", *ind[:-1], "-o", tmp_path / "taken"), 2, "not a study folder")
    assert (tmp_path / "taken" / "keep.txt").read_text() == "mine"


def test_simulate_study_cli(cli, tmp_path):
    out = tmp_path / "logs"
    res = cli("simulate", "study", "-o", out, "--subjects", "2", "--conditions", "normal,poor", "--duration", "20",
              "--set", "design=paired", "--json")
    assert res.exit_code == 0, res.output
    design = pd.read_csv(out / "design.csv")
    assert len(design) == 4 and sorted(design.subject) == ["S01", "S01", "S02", "S02"]
    _one_error(cli("simulate", "study", "-o", tmp_path / "l2", "--conditions", "normal,great"), 2, "great")


def test_metrics_in_the_pool_equal_in_process(small):
    import robconf

    _, ind, _ = small
    one = robconf.study(ind[:-1], design=ind[-1]).metrics
    two = robconf.study(ind[:-1], design=ind[-1], jobs=2, timeout=120).metrics
    pd.testing.assert_frame_equal(one, two)


def test_exact_difference_without_spread_is_p_zero_not_nan():
    from robconf.studies.stats import _tests

    welch = _tests(np.zeros(5), np.full(5, 2.0), paired=False)[0]
    assert welch["p"] == 0.0 and welch["statistic"] == -math.inf and "exact" in welch["note"]
    same = _tests(np.zeros(5), np.zeros(5), paired=False)[0]
    assert math.isnan(same["p"])
    paired = _tests(np.zeros(4), np.full(4, 1.0), paired=True)[0]
    assert paired["p"] == 0.0 and paired["statistic"] == -math.inf


def test_report_has_the_study_page_first(small, cli, tmp_path):
    _, ind, _ = small
    out = tmp_path / "study"
    assert cli("study", *ind[:-1], "--design", ind[-1], "-o", out, "-q").exit_code == 0
    html = tmp_path / "r.html"
    res = cli("report", ind[0], "--study", out, "-o", html)
    assert res.exit_code == 0, res.output
    text = html.read_text()
    assert text.index('id="study"') < text.index('id="log-')
    comp = pd.read_csv(out / "comparisons.csv")
    hits = comp[comp.p_holm < 0.05]
    assert ("Differences with Holm-corrected p &lt; 0.05" in text) == bool(len(hits))
    assert text.count("data:image/png;base64") >= 2
    _one_error(cli("report", ind[0], "--study", tmp_path, "-o", tmp_path / "r2.html"), 3, "study folder")
    assert not (tmp_path / "r2.html").exists()
