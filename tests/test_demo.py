"""The bundled sample logs and the demo that runs on them."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import REPO

from robconf.exceptions import UsageError
from robconf.io import open_log
from robconf.simulation import simulate
from robconf.simulation.samples import SAMPLES
from robconf_cli.demo import demo_steps, find_samples

SAMPLE_DIR = REPO / "sample_logs"


def test_every_sample_log_is_shipped_valid_and_small():
    shipped = {p.name for p in SAMPLE_DIR.glob("*.h5")}
    assert shipped == set(SAMPLES)
    assert sum((SAMPLE_DIR / n).stat().st_size for n in shipped) < 15e6
    for name in shipped:
        with open_log(SAMPLE_DIR / name) as r:
            assert r.meta["scenario"] == SAMPLES[name][0]


#: How far a re-simulated value may be from the shipped one, in units in the last place (ULP)
#: of the value's scale. The recipes evaluate fixed-length elementwise expressions per sample
#: (no sum over the log's length: the only recursion, the Ornstein-Uhlenbeck noise, runs in
#: scipy's scalar lfilter). numpy picks SIMD kernels for sin, cos, tanh, exp and power by the
#: CPU (AVX-512, AVX2, SSE), and these differ by up to a few ULP; the expressions chain about
#: ten of them through intermediates up to 4 times the output (role change: progress s <= 4
#: becomes a point on a 1 m path), so a value may move by ~10 x 4 ULP of its scale. 64 ULP
#: keeps a margin (measured: 20 ULP, 2.2e-15 m on an AMD EPYC) and is still ~1e-14 of the
#: value: any change to a recipe's parameters or random draws moves values far more.
RECIPE_ULPS = 64


def assert_recipe_equal(stored: np.ndarray, fresh: np.ndarray, what: str) -> None:
    """Integers exactly; floats within :data:`RECIPE_ULPS` of the signal's scale."""
    assert stored.shape == fresh.shape and stored.dtype == fresh.dtype, what
    if fresh.dtype.kind != "f":
        np.testing.assert_array_equal(stored, fresh, err_msg=what)
        return
    scale = max(float(np.nanmax(np.abs(fresh), initial=0.0)), 1.0)
    atol = RECIPE_ULPS * float(np.spacing(scale))
    np.testing.assert_array_equal(np.isnan(stored), np.isnan(fresh), err_msg=what)
    np.testing.assert_allclose(stored, fresh, rtol=0, atol=atol, equal_nan=True, err_msg=what)


@pytest.mark.parametrize("name", ["role-change-poor.h5", "sensor-zero.h5"])
def test_shipped_samples_match_their_recipe(name):
    """`make samples` would rebuild what is shipped (the recipes are not stale), on any CPU.

    The shipped files were simulated on another machine: compared within :data:`RECIPE_ULPS`,
    not bit for bit (see there).
    """
    scenario, seed, options = SAMPLES[name]
    fresh = simulate(scenario, seed=seed, **options)
    with open_log(SAMPLE_DIR / name) as r:
        assert sorted(r.streams) == sorted(fresh.streams)
        for stream, data in fresh.streams.items():
            assert_recipe_equal(r.stream_time(stream), data.time, f"{stream}/time")
            assert sorted(r.list_signals(stream)) == sorted(data.signals)
            for sig, values in data.signals.items():
                assert_recipe_equal(r.read_signal(f"{stream}/{sig}")[1], values, f"{stream}/{sig}")


def test_recipe_tolerance_still_catches_a_changed_recipe():
    """The tolerance is far below what any change of a recipe does: another seed fails."""
    scenario, seed, options = SAMPLES["role-change-poor.h5"]
    other = simulate(scenario, seed=seed + 1, **options)
    with open_log(SAMPLE_DIR / "role-change-poor.h5") as r, pytest.raises(AssertionError):
        assert_recipe_equal(r.read_signal("robot/blast_point")[1], other.streams["robot"].signals["blast_point"],
                            "robot/blast_point")


def test_demo_steps_use_only_shipped_samples(tmp_path):
    steps = demo_steps(SAMPLE_DIR, tmp_path)
    commands = {s.argv[0] for s in steps}
    assert {"calibrate", "train-orientation", "predict-orientation", "detect-reactions", "score", "roles",
            "spec", "export", "batch"} <= commands
    for step in steps:
        for arg in step.argv:
            if arg.startswith(str(SAMPLE_DIR)) and "*" not in arg:
                assert (SAMPLE_DIR / arg[len(str(SAMPLE_DIR)) + 1:]).exists(), arg


def test_missing_samples_is_usage_error(tmp_path, cli):
    with pytest.raises(UsageError, match="sample logs not found"):
        find_samples(tmp_path)
    result = cli("demo", "--samples", tmp_path / "none", "--out", tmp_path / "out")
    assert result.exit_code == 2 and result.stderr.startswith("error: sample logs not found")


def test_demo_runs_the_real_recordings_shipped_in_sample_logs(tmp_path, cli):
    """The real-data steps read sample_logs/external on every machine (no ../shared, no skip)."""
    from robconf_cli.demo import real_data_steps

    steps = real_data_steps(tmp_path, SAMPLE_DIR / "external")
    everything = demo_steps(SAMPLE_DIR, tmp_path)
    assert everything[-len(steps) - 1:-1] == steps  # then the report over every result closes the demo
    assert everything[-1].argv[0] == "report" and everything[-1].outputs == ["report.html"]
    assert steps[0].argv[:2] == ["import", "--list"]
    for arg in (a for s in steps for a in s.argv if "external" in a):
        assert arg.startswith(str(SAMPLE_DIR / "external")) and (SAMPLE_DIR / "external").joinpath(
            arg[len(str(SAMPLE_DIR / "external")) + 1:]).exists(), arg
    for step in steps:
        result = cli(*step.argv, "--quiet") if step.argv[:2] != ["import", "--list"] else cli(*step.argv)
        assert result.exit_code == 0, (step.argv, result.output)
        for name in step.outputs:
            assert (tmp_path / name).exists(), name
    assert "symbol_data: struct array of 6 records" in cli(*steps[0].argv).stdout
    with open_log(tmp_path / "handover.h5") as log:
        assert sorted(log.streams) == ["giver", "interaction", "taker"] and len(log.stream_time("taker")) == 801
