"""Health penalties (docs/method.md §4.1, ``health.penalize``): a dead sensor costs its component's φ.

Offline and online scoring run the same arcs (``TaskSpec.scoring_spec``) and agree bit for bit; the
penalty equals a plain per-step reference computed here from the raw samples; without the key the
spec is scored exactly as before.
"""

from __future__ import annotations

import numpy as np
import pytest
import yaml

import robconf
from robconf.scoring.online import OnlineScorer, iter_samples
from robconf.scoring.spec import read_spec
from robconf.simulation import simulate


def _spec(penalize="critical", penalty=None, ignore=("robot/blast_button",)):
    data = yaml.safe_load(open("configs/anbot-blasting.yaml"))
    data["health"] = {"stale_after": 2.0, "ignore": list(ignore), "penalize": penalize,
                      **({} if penalty is None else {"penalty": penalty})}
    return read_spec(yaml.safe_dump(data, sort_keys=False))


def _plain_stale(t_raw, x_raw, grid, stale_after):
    """Per grid step: seconds since the latest sample at or before t_k last differed from its predecessor."""
    out = np.zeros(len(grid))
    for k, tk in enumerate(grid):
        j = int(np.searchsorted(t_raw, tk, side="right")) - 1
        i = j
        while i > 0:
            a, b = x_raw[i], x_raw[i - 1]
            same = np.all((a == b) | (np.isnan(a) & np.isnan(b)))
            if not same:
                break
            i -= 1
        out[k] = tk - t_raw[i]
    return out >= stale_after


@pytest.mark.parametrize("fault", ["dropout", "frozen", "stuck"])
def test_offline_equals_online_and_a_plain_reference(fault):
    spec = _spec(penalty=0.05)
    data = simulate("anbot-blasting", seed=4, duration=30.0, rate=60.0,
                    faults=[f"{fault}=robot/manipulability@10:20"])
    log = robconf.Log.from_data(data)
    conf = robconf.score(log, spec)
    scorer = OnlineScorer(spec)
    steps = []
    for t, sample in iter_samples(log, scorer.observer.signals):
        steps += scorer.update(t, sample)
    steps += scorer.finish()
    np.testing.assert_array_equal([s.time for s in steps], conf.time)
    j = conf.components.index("manipulability")
    np.testing.assert_array_equal([s.phi["manipulability"] for s in steps], conf.phi[:, j])
    np.testing.assert_array_equal([s.C for s in steps], conf.C)
    # the plain reference: the spec's own arcs without the health watch, plus 0.05 per stale step
    plain = robconf.score(log, _spec(penalize=None))
    sig = log.signal("robot/manipulability")
    stale = _plain_stale(sig.time, sig.values, conf.time, 2.0)
    obs = plain.observations.values
    plan_spec = spec.scoring_spec()
    from robconf.scoring.flows import arc_flows

    base = arc_flows(_spec(penalize=None), obs)
    phi = [1.0]
    for k in range(1, len(conf.time)):
        out = base.outflow[k, j] + (0.05 if stale[k] else 0.0)
        phi.append(min(1.0, max(0.0, phi[-1] + (base.inflow[k, j] - out))))
    np.testing.assert_allclose(conf.phi[:, j], phi, rtol=0, atol=1e-12)
    assert stale.any() and conf.phi[:, j].min() == 0.0  # the dead sensor emptied φ
    assert "__health_1" in plan_spec.observations
    # recovery by the component's normal flows once the signal lives again
    after = conf.time > 25.0
    assert conf.phi[after, j][-1] > conf.phi[(conf.time > 20.0) & (conf.time < 20.5), j].min()


def test_without_the_key_nothing_changes():
    spec = _spec(penalize=None)
    assert spec.health_watches() == [] and spec.scoring_spec() is spec
    data = simulate("anbot-blasting", seed=2, duration=20.0, faults=["frozen=robot/manipulability@5:15"])
    without = yaml.safe_load(open("configs/anbot-blasting.yaml"))
    without.pop("health")
    plain = robconf.score(robconf.Log.from_data(data), read_spec(yaml.safe_dump(without, sort_keys=False)))
    again = robconf.score(robconf.Log.from_data(data), spec)
    np.testing.assert_array_equal(plain.phi, again.phi)


def test_watches_critical_or_all_and_respects_ignore():
    crit = _spec("critical").health_watches()
    assert crit == [("manipulability", "robot/manipulability"), ("force_sensing", "robot/operator_force")]
    every = dict.fromkeys(c for c, _ in _spec("all").health_watches())
    assert list(every) == ["manipulability", "operator_force", "blasting_angle", "path_variation", "force_sensing"]
    # blasting_angle reads the button through enabled_when; ignored, it is not watched
    assert ("blasting_angle", "robot/blast_button") not in _spec("all").health_watches()
    assert ("blasting_angle", "robot/blast_button") in _spec("all", ignore=()).health_watches()


def test_default_penalty_is_tau_and_spec_errors():
    spec = _spec()
    arc = spec.scoring_spec().components["manipulability"].penalties[-1]
    assert arc.max == spec.tau and arc.at == spec.health.stale_after
    with pytest.raises(robconf.exceptions.SpecError, match="health.penalize"):
        _spec(penalize="some")
    with pytest.raises(robconf.exceptions.SpecError, match="health.penalty"):
        _spec(penalty=0)


def test_take_over_is_blamed_on_the_stale_signal(tmp_path):
    spec = _spec(penalty=0.1)
    data = simulate("anbot-blasting", seed=4, duration=30.0, faults=["frozen=robot/manipulability@10:25"])
    log = robconf.Log.from_data(data)
    conf = robconf.score(log, spec)
    roles = robconf.roles(conf, spec)
    ch = roles.changes.to_frame()
    first = ch[ch["to"] == "robot"].iloc[0]
    assert 12.0 <= first["time"] <= 13.0 + 1e-9  # stale_after + 1 s
    assert first["component"] == "manipulability (robot/manipulability stale)"
    # the same through a file: roles reads /confidence/health back
    path = log.with_results(conf).save(tmp_path / "scored.h5")
    again = robconf.roles(path)
    assert again.changes.to_frame()["component"].tolist() == ch["component"].tolist()
