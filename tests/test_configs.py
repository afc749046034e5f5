"""The bundled configs do what their validation tables promise (docs/method.md §13, docs/validation/).

On a few held-out seeds per case (the full 20-seed tables come from bench/validate_configs.py):
no take-over from a normal operator, at least 90 % of the poor operators' episodes caught within
5 s of their start, and every fault (frozen, stuck, dropout) on every signal a critical component
reads followed by a take-over within ``health.stale_after`` + 1 s.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

import robconf

REPO = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("validate_configs", REPO / "bench" / "validate_configs.py")
assert _spec is not None and _spec.loader is not None
validate_configs = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(validate_configs)

SEEDS = [21, 22, 23, 24]


@pytest.mark.parametrize("case", validate_configs.CASES)
def test_bundled_config_catches_poor_operators_and_dead_sensors_and_no_normal_one(case):
    spec = robconf.read_spec(REPO / "configs" / f"{case}.yaml")
    assert spec.health.penalize == "critical"
    result = validate_configs.validate(case, SEEDS, spec=spec, fault_seeds=SEEDS[:1])
    normal, poor, faults = (result[k].overall for k in ("normal", "poor", "faults"))
    assert normal["takeovers"] == 0, result["normal"].logs
    assert poor["episodes"] > 0 and poor["caught"] >= 0.9 * poor["episodes"], result["poor"].episodes
    critical = {a for c, a in spec.health_watches() if spec.components[c].critical}
    assert {f.split("=", 1)[1].split("@", 1)[0] for f in result["fault_list"]} == critical
    assert faults["episodes"] == len(result["fault_list"]) and faults["missed"] == 0, result["faults"].episodes


def test_validation_tables_ship_beside_the_configs():
    for case in validate_configs.CASES:
        text = (REPO / "docs" / "validation" / f"{case}.md").read_text()
        assert "python bench/validate_configs.py --seeds 21-40" in text
        assert "| normal operators | 21–40 | 20 |" in text
