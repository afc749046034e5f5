"""`spec fit` over many normal logs (docs/method.md §13): the steps of every log pooled.

The reference is plain: the observation's values on each log's grid (an op ``value`` on
samples that lie on the grid, so the grid values are the samples themselves), gated by the
arc's component and concatenated; percentiles by numpy; the documented placement rules.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from roles_helpers import log_of

from robconf.scoring.spec import read_spec
from robconf.scoring.spec_fit import fit_spec

SPEC = """\
# a spec whose comments must survive the fit
task: t
t_step: 0.1
tau: 0.02
observations:
  x: {signal: s/x}
  act: {signal: s/act}
components:
  c:
    enabled_when: "act > 0.5"   # only while on
    penalties:
      - {observe: x, shape: linear, zero: 5.0, full: 9.0}    # rising penalty
    rewards:
      - {observe: x, shape: linear, zero: 5.0, full: 1.0, max: 0.005}
roles: {c_thresh: 0.6}
"""


def _logs(seeds=(1, 2, 3)):
    out = []
    for seed in seeds:
        rng = np.random.default_rng(seed)
        n = 200 + 50 * seed  # logs of different lengths: pooling weights them by their steps
        t = np.round(np.arange(n) * 0.1, 10)
        x = rng.normal(2.0 + seed, 0.5 + 0.2 * seed, n)
        on = (rng.random(n) > 0.3).astype(float)
        out.append(((t, x, on), log_of({"s/x": (t, x), "s/act": (t, on)})))
    return out


def test_three_logs_pooled_equal_their_concatenated_observations():
    spec = read_spec(SPEC)
    logs = _logs()
    fit = fit_spec(spec, [log for _, log in logs], percentiles=(2.0, 98.0))
    # plain reference: each arc applies where the component is enabled (on > 0.5, every step on the grid)
    pooled = np.concatenate([x[on > 0.5] for (t, x, on), _ in logs])
    lo, med, hi = np.percentile(pooled, 2.0), np.median(pooled), np.percentile(pooled, 98.0)
    rows = {r["where"]: r for r in fit.arcs}
    pen, rew = rows["components.c.penalties[0]"], rows["components.c.rewards[0]"]
    assert pen["n"] == rew["n"] == len(pooled)
    assert (pen["p_low"], pen["median"], pen["p_high"]) == pytest.approx((lo, med, hi), rel=1e-12)
    s = hi - lo
    # rising penalty: zero at the high edge, full s/2 beyond; reward (falling): zero at the high edge, full the median
    assert pen["new"] == {"zero": pytest.approx(hi, rel=1e-3), "full": pytest.approx(hi + s / 2, rel=1e-3)}
    assert rew["new"] == {"zero": pytest.approx(hi, rel=1e-3), "full": pytest.approx(med, rel=1e-3)}
    # the observation table pools every step of every log (not gated by the arcs)
    every = np.concatenate([x for (t, x, on), _ in logs])
    assert fit.observations["x"]["n"] == len(every)
    assert fit.observations["x"]["p_high"] == pytest.approx(np.percentile(every, 98.0), rel=1e-12)
    # pooling is not averaging the per-log fits
    singles = [fit_spec(spec, log, percentiles=(2.0, 98.0)) for _, log in logs]
    mean_zero = np.mean([{r["where"]: r for r in f.arcs}["components.c.penalties[0]"]["new"]["zero"] for f in singles])
    assert abs(mean_zero - hi) > 0.05


def test_one_log_given_alone_or_in_a_list_fits_the_same():
    spec = read_spec(SPEC)
    (_, log), = _logs((2,))
    assert fit_spec(spec, log).arcs == fit_spec(spec, [log]).arcs


def test_fitted_text_keeps_comments_and_changes_only_fitted_numbers():
    spec = read_spec(SPEC)
    fit = fit_spec(spec, [log for _, log in _logs()])
    text = fit.text
    assert "# a spec whose comments must survive the fit" in text
    assert "# only while on" in text and "# rising penalty" in text
    assert '"act > 0.5"' in text  # quoting kept
    assert "roles: {c_thresh: 0.6}" in text  # untouched lines stay as written
    new = fit.spec.components["c"].penalties[0]
    assert new.zero == {r["where"]: r for r in fit.arcs}["components.c.penalties[0]"]["new"]["zero"]
    assert fit.spec.components["c"].rewards[0].max == 0.005


def test_no_log_is_refused():
    from robconf.exceptions import UsageError

    with pytest.raises(UsageError, match="no log"):
        fit_spec(read_spec(SPEC), [])


def test_cli_fits_many_logs_like_the_library(cli, tmp_path):
    spec = read_spec(SPEC)
    task = tmp_path / "t.yaml"
    task.write_text(SPEC)
    paths = []
    for i, (_, log) in enumerate(_logs()):
        paths.append(tmp_path / f"normal-{i}.h5")
        log.save(paths[-1])
    out = tmp_path / "fitted.yaml"
    res = cli("spec", "fit", task, *paths, "-o", out, "--json")
    assert res.exit_code == 0, res.output
    info = json.loads(res.stdout)
    assert info["normal_logs"] == [str(p) for p in paths]
    from robconf import read_log

    lib = fit_spec(spec, [read_log(p) for p in paths])
    assert [a["new"] for a in info["arcs"]] == [a["new"] for a in lib.arcs]
    assert read_spec(out).components["c"].penalties[0].zero == lib.spec.components["c"].penalties[0].zero
    assert "3 logs" in out.read_text().splitlines()[0]
    res = cli("spec", "fit", task, *paths)
    assert res.exit_code == 0 and "3 logs pooled" in res.stdout


def test_cli_refuses_stdin_twice_and_a_bad_log_among_many(cli, tmp_path):
    task = tmp_path / "t.yaml"
    task.write_text(SPEC)
    good = tmp_path / "good.h5"
    _logs((1,))[0][1].save(good)
    out = tmp_path / "fitted.yaml"
    res = cli("spec", "fit", task, "-", "-", "-o", out)
    assert res.exit_code == 2 and "stdin" in res.stderr and not out.exists()
    bad = tmp_path / "text.h5"
    bad.write_text("not hdf5")
    res = cli("spec", "fit", task, good, bad, "-o", out)
    assert res.exit_code == 3 and str(bad) in res.stderr and not out.exists()
    assert len(res.stderr.strip().splitlines()) == 1
