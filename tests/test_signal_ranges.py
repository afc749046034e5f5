"""Spec signal ranges ``stream/signal[a:b]`` (docs/method.md §4.1): a vector of those elements.

The oracle is the same log with the elements stored as their own signal: ``X[7:10]`` must
score exactly as a signal ``F`` holding rows 7-9 of ``X`` (same arithmetic, so bit for bit),
offline, through ``score --stream`` and through the live channel check.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import robconf
from robconf._util import parse_address
from robconf.exceptions import DataError, SpecError, UsageError

SPEC = """
task: ranges
t_step: 0.1
tau: 0.02
observations:
  force: {{signal: "robot/{F}", op: norm}}
  path_dev: {{signal: "robot/{F}", op: distance_to_path, path: [[0, 0, 0], [1, 1, 0], [1, 2, 2]]}}
  frozen: {{signal: "robot/{F}", op: age, tol: 0.5}}
  grip: {{signal: robot/s}}
components:
  force:
    penalties: [{{observe: force, shape: linear, zero: 1.0, full: 3.0}}]
    rewards: [{{observe: force, shape: linear, zero: 1.0, full: 0.2}}]
  path:
    weight: 0.5
    penalties: [{{observe: path_dev, shape: sigmoid, mid: 1.0, width: 0.3}},
                {{observe: frozen, shape: step, at: 0.3}}]
    rewards: [{{observe: grip, shape: band, low: -0.5, high: 0.5, margin: 0.2}}]
"""


def _log(n: int = 457, seed: int = 3):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 0.01 + 0.003
    X = rng.normal(size=(n, 13)).cumsum(axis=0) * 0.1
    X[n // 3:n // 3 + 60, 7:10] = X[n // 3 - 1, 7:10]  # a frozen stretch, so age grows
    s = rng.normal(size=n)
    return robconf.Log.from_streams({"robot": {"time": t, "X": X, "F": X[:, 7:10].copy(), "s": s}}), t, X, s


def _spec(signal: str):
    return robconf.read_spec(SPEC.format(F=signal))


def test_parse_address_reads_ranges_with_the_import_syntax():
    assert parse_address("robot/X[7:10]") == ("robot/X", (slice(7, 10),))
    assert parse_address("robot/X[ 1 , 0:2 ]") == ("robot/X", (1, slice(0, 2)))
    for bad in ("robot/X[:3]", "robot/X[3:]", "robot/X[1:2:1]", "robot/X[,]", "robot/X[-1:2]"):
        with pytest.raises(UsageError):
            parse_address(bad)


def test_range_scores_exactly_as_the_signal_holding_those_elements():
    log = _log()[0]
    ranged = robconf.score(log, _spec("X[7:10]"))
    plain = robconf.score(log, _spec("F"))
    for name in ("force", "path_dev", "frozen", "grip"):
        np.testing.assert_array_equal(ranged.observations.values[name], plain.observations.values[name])
    np.testing.assert_array_equal(ranged.C, plain.C)
    assert np.nanmax(ranged.observations.values["frozen"]) > 0.5  # the frozen stretch is seen


def test_stream_mode_equals_offline_for_a_range_signal(cli):
    log, time, X, s = _log(n=301)
    lines = [json.dumps({"t": float(t), "robot/X": X[i].tolist(), "robot/s": float(s[i])}) for i, t in enumerate(time)]
    spec = SPEC.format(F="X[7:10]")
    offline = robconf.score(log, robconf.read_spec(spec))
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "ranges.yaml"
        path.write_text(spec)
        result = cli("score", "--stream", "--task", str(path), input="\n".join(lines) + "\n")
    assert result.exit_code == 0, result.stderr
    rows = [json.loads(line) for line in result.stdout.splitlines()]
    assert len(rows) == len(offline.time)
    np.testing.assert_array_equal([r["C"] for r in rows], offline.C)


@pytest.mark.parametrize("signal, error, where", [
    ("X[10:14]", DataError, "range 10:14 out of range for axis 1 of size 13"),
    ("s[0:2]", DataError, "needs a signal with 2 axes"),
])
def test_range_past_the_signal_or_on_a_scalar_is_bad_data_naming_the_place(signal, error, where):
    log = _log(n=50)[0]
    with pytest.raises(error) as exc:
        robconf.score(log, _spec(signal))
    assert where in str(exc.value)
    assert "observations.force" in str(exc.value) or f"robot/{signal.split('[')[0]}" in str(exc.value)


@pytest.mark.parametrize("signal", ["X[7:7]", "X[9:7]", "X[7:]"])
def test_empty_or_open_range_is_a_spec_error_at_its_place(signal):
    with pytest.raises(SpecError) as exc:
        _spec(signal)
    assert "observations.force.signal" in str(exc.value)


def test_live_channel_check_counts_the_range_end():
    from robconf.live.inlets import check_channels

    spec = _spec("X[7:10]")
    check_channels(spec, "robot", {"X": list(range(10)), "s": [0]}, "lsl")
    with pytest.raises(DataError, match="needs at least 10 channels"):
        check_channels(spec, "robot", {"X": list(range(9)), "s": [0]}, "lsl")
