"""Done-when of issue 25: a simulated study of 20 normal and 20 poor operators per case study.

Every difference the simulator builds in is found (poor: lower mean C, more role changes,
Holm p < 0.01) and none it does not (two seed halves of the normal operators: no Holm p < 0.05
over the metrics), with independent and paired designs.
"""

from __future__ import annotations

import pandas as pd
import pytest

import robconf
from robconf.simulation.study import simulate_study
from robconf.studies import Study

N = 20
pytestmark = pytest.mark.slow  # 80 simulated, scored, role-changed logs (about 16 s of CPU)


@pytest.fixture(scope="module", params=[("role-change", {"rate": 50}), ("anbot-blasting", {"rate": 50})],
                ids=["role-change", "anbot-blasting"])
def simulated(request, tmp_path_factory):
    scenario, options = request.param
    folder = tmp_path_factory.mktemp(scenario)
    written = simulate_study(folder, subjects=N, scenario=scenario, duration=20, seed=7, **options)
    # the logs are read once; the other designs regroup the same metrics table
    return robconf.study(written[:-1], design=written[-1])


def _regrouped(s: Study, metrics: pd.DataFrame, by: str) -> Study:
    return Study(metrics=metrics.reset_index(drop=True), by=[by], curves=s.curves[: len(metrics)])


def _p(comp: pd.DataFrame, metric: str, test: str) -> float:
    return float(comp.set_index(["metric", "test"]).loc[(metric, test), "p_holm"])


def test_poor_operators_lose_confidence_and_control(simulated):
    s = simulated
    comp = s.compare()
    assert set(comp["design"]) == {"independent"}
    assert set(comp[comp.metric == "mean_C"]["n_a"]) == set(comp[comp.metric == "mean_C"]["n_b"]) == {N}
    m = s.metrics.groupby("condition")[["mean_C", "role_changes"]].mean()
    assert m.loc["poor", "mean_C"] < m.loc["normal", "mean_C"]
    assert m.loc["poor", "role_changes"] > m.loc["normal", "role_changes"]
    for test in ("welch t", "mann-whitney u"):
        assert _p(comp, "mean_C", test) < 0.01
        assert _p(comp, "role_changes", test) < 0.01


def test_paired_design_finds_the_same(simulated):
    """The same logs as a within-subject design: subject i is the i-th normal and the i-th poor log."""
    s = simulated
    paired = s.metrics.assign(subject=[f"P{i % N:02d}" for i in range(len(s.metrics))])
    comp = _regrouped(s, paired, "condition").compare()
    assert set(comp["design"]) == {"paired"} and set(comp[comp.metric == "mean_C"]["n_a"]) == {N}
    for test in ("paired t", "wilcoxon signed-rank"):
        assert _p(comp, "mean_C", test) < 0.01
        assert _p(comp, "role_changes", test) < 0.01


def test_two_halves_of_one_group_do_not_differ(simulated):
    s = simulated
    normal = s.metrics[s.metrics.condition == "normal"].reset_index(drop=True)
    normal.insert(list(normal.columns).index("duration_s"), "half",
                  ["a" if i < N // 2 else "b" for i in range(len(normal))])  # a design column
    comp = _regrouped(s, normal, "half").compare()
    assert len(comp) and set(comp[comp.metric == "mean_C"]["n_a"]) == {N // 2}
    assert not (comp["p_holm"] < 0.05).any(), comp[comp["p_holm"] < 0.05][["metric", "test", "p", "p_holm"]]
