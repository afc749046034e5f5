"""Output piped to a file is never wrapped: file names stay whole, tables keep their natural width.

Each command runs as a user would run it (``robconf ... > out.txt``) in a folder whose name
is longer than a terminal, so a wrap at 80 columns would split every path it prints.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
ROBCONF = Path(sys.executable).with_name("robconf")


def _run(args: list[str], cwd: Path) -> str:
    env = {k: v for k, v in os.environ.items() if k not in ("COLUMNS", "LINES")}
    out = cwd / "out.txt"
    with open(out, "w") as fh:  # a file, as `> out.txt` gives: not a terminal
        proc = subprocess.run([str(ROBCONF), *args], stdout=fh, stderr=subprocess.STDOUT, cwd=cwd, env=env,
                              timeout=300)
    text = out.read_text()
    assert proc.returncode == 0, text
    return text


@pytest.fixture(scope="module")
def deep(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("o") / ("a-folder-name-long-enough-that-any-path-in-it-passes-80-columns-" * 2)
    folder.mkdir()
    return folder


def _check_unwrapped(text: str, paths: list[Path]) -> None:
    lines = text.splitlines()
    for p in paths:  # every path printed is printed whole, on one line
        name = p.name
        on = [line for line in lines if name in line]
        assert on, f"{name} not printed:\n{text}"
        assert all(str(p) in line or f" {name}" in line or line.startswith(name) for line in on), text
    assert "(continued)" not in text  # a table is one block, not split into column groups


def test_score_roles_reactions_report_output_to_a_file_is_not_wrapped(deep):
    sample = REPO / "sample_logs"
    scored, roles = deep / "teleop-poor-scored-with-a-long-name.h5", deep / "teleop-poor-roles-with-a-long-name.h5"
    text = _run(["score", str(sample / "teleop-poor.h5"), "-o", str(scored)], deep)
    _check_unwrapped(text, [scored])
    assert "time with C below 0.3: " in text  # the thresholds read as "threshold: seconds (share)"
    text = _run(["roles", str(scored), "-o", str(roles)], deep)
    _check_unwrapped(text, [roles])
    reactions = deep / "grasp-reaction-detected-with-a-long-name.h5"
    text = _run(["detect-reactions", str(sample / "grasp-reaction.h5"), "--score", "-o", str(reactions)], deep)
    _check_unwrapped(text, [reactions])
    text = _run(["inspect", str(roles)], deep)
    _check_unwrapped(text, [roles])
