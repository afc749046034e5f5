"""robconf simulate: every scenario is deterministic for a seed, has ground truth, and refuses bad options."""

from __future__ import annotations

import json

import numpy as np
import pytest

from robconf.exceptions import UsageError
from robconf.io import open_log
from robconf.simulation import SCENARIOS, scenario_options, simulate

# Short but valid options per scenario (keeps the suite fast).
SHORT = {
    "grasp-orientation": {"duration": 10.0},
    "sensor-zero": {"duration": 2.0},
    "sensor-equilibration": {"duration": 8.0},
    "sensor-load": {"duration": 10.0},
    "grasp-reaction": {"duration": 20.0},
    "anbot-blasting": {"duration": 20.0},
    "smart-hoist": {"duration": 20.0},
    "teleop": {"duration": 20.0},
    "role-change": {"duration": 20.0},
    "press-task": {"duration": 20.0},
}


def _arrays(log):
    out = {}
    for name, stream in log.streams.items():
        out[f"{name}/time"] = stream.time
        for sig, values in stream.signals.items():
            out[f"{name}/{sig}"] = values
    return out


def test_every_scenario_is_covered():
    assert set(SHORT) == set(SCENARIOS)


@pytest.mark.parametrize("scenario", sorted(SCENARIOS))
def test_deterministic_for_a_seed_and_has_truth(scenario):
    a = simulate(scenario, seed=3, **SHORT[scenario])
    b = simulate(scenario, seed=3, **SHORT[scenario])
    c = simulate(scenario, seed=4, **SHORT[scenario])
    arrays_a, arrays_b, arrays_c = _arrays(a), _arrays(b), _arrays(c)
    assert arrays_a.keys() == arrays_b.keys()
    for key in arrays_a:
        np.testing.assert_array_equal(arrays_a[key], arrays_b[key], err_msg=key)
    assert any(
        arrays_a[k].shape != arrays_c[k].shape or not np.array_equal(arrays_a[k], arrays_c[k], equal_nan=True)
        for k in arrays_a if not k.endswith("/time")
    ), "another seed gives the same signals"
    assert a.truth, "no ground truth"
    assert a.meta["scenario"] == scenario and a.meta["seed"] == 3
    for name, stream in a.streams.items():
        assert np.all(np.diff(stream.time) > 0), name
        duration = stream.time[-1] - stream.time[0]
        assert duration == pytest.approx(SHORT[scenario]["duration"], rel=0.05), name


def test_cli_writes_a_valid_log_with_truth(tmp_path, cli):
    out = tmp_path / "r.h5"
    result = cli("simulate", "role-change", "-o", out, "--seed", "5", "--duration", "20", "--operator", "poor", "--json")
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary["scenario"] == "role-change" and summary["seed"] == 5
    with open_log(out) as r:
        assert r.has("/truth") and r.meta["scenario"] == "role-change"
        assert r.streams == sorted(summary["streams"])
    assert cli("validate", out).exit_code == 0


def test_list_shows_every_scenario_with_options(cli):
    result = cli("simulate", "--list", "--json")
    assert result.exit_code == 0
    listing = json.loads(result.stdout)
    assert set(listing) == set(SCENARIOS)
    assert "duration" in listing["anbot-blasting"]


@pytest.mark.parametrize(
    "args, message",
    [
        (["nope"], "unknown scenario 'nope'"),
        (["teleop", "--set", "bogus=1"], "has no option 'bogus'"),
        (["teleop", "--set", "duration=abc"], "option duration must be a number"),
        (["teleop", "--set", "duration"], "--set expects KEY=VALUE"),
        (["teleop", "--set", "duration=!!python/object/apply:os.system [true]"], "is not a plain value"),
        (["teleop", "--duration", "-5"], "duration"),
    ],
)
def test_bad_options_are_usage_errors(tmp_path, cli, args, message):
    out = tmp_path / "x.h5"
    result = cli("simulate", *args, "-o", out)
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0]
    assert not out.exists()


def test_missing_output_folder_is_usage_error(tmp_path, cli):
    result = cli("simulate", "teleop", "-o", tmp_path / "no" / "x.h5")
    assert result.exit_code == 2 and "output folder does not exist" in result.stderr


def test_library_refuses_unknown_option():
    with pytest.raises(UsageError, match="has no option 'speed'"):
        simulate("teleop", seed=0, speed=3)
    assert "operator" in scenario_options("teleop")
