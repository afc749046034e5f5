"""Lint (ruff) and type checks (mypy) pass with the configuration in pyproject.toml, and the
project's metadata is written once (the version) and agrees with the pre-commit hooks."""

from __future__ import annotations

import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]


def _tool(*args: str) -> subprocess.CompletedProcess:
    """A tool of this venv (the test extras install ruff and mypy), run from the repository root."""
    return subprocess.run([sys.executable, "-m", *args], cwd=REPO, capture_output=True, text=True, timeout=900)


def test_ruff_is_clean():
    proc = _tool("ruff", "check", "robconf", "cli")
    assert proc.returncode == 0, proc.stdout[-6000:] + proc.stderr[-2000:]


@pytest.mark.xfail(strict=False, reason="until the issue-24 branches merge (then `ruff check --fix tests bench`)")
def test_ruff_is_clean_on_tests_and_bench():
    """Tests and benchmarks follow the same rules as the library (one [tool.ruff] for all)."""
    proc = _tool("ruff", "check", "tests", "bench")
    assert proc.returncode == 0, proc.stdout[-6000:] + proc.stderr[-2000:]


def test_ruff_configuration_covers_tests_and_bench():
    """No exclusion or per-file rule set hides tests/ or bench/ from the lint (the generated
    corpus files are data, not code)."""
    ruff = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["ruff"]
    excluded = ruff.get("exclude", []) + ruff.get("extend-exclude", [])
    assert all(e.startswith("tests/bad_inputs/corpus") for e in excluded), excluded
    assert not ruff["lint"].get("per-file-ignores"), ruff["lint"].get("per-file-ignores")
    proc = _tool("ruff", "check", "--show-files", "tests", "bench")
    listed = proc.stdout
    assert "tests/test_lint.py" in listed and "bench/bench_score.py" in listed, listed[-2000:]


def test_mypy_is_clean():
    proc = _tool("mypy")  # files and strictness from [tool.mypy]
    assert proc.returncode == 0, proc.stdout[-6000:] + proc.stderr[-2000:]


def test_pre_commit_hooks_run_the_same_checks():
    hooks = {h["id"]: h for repo in yaml.safe_load((REPO / ".pre-commit-config.yaml").read_text())["repos"]
             for h in repo["hooks"]}
    assert hooks["ruff"]["entry"] == ".venv/bin/ruff check" and hooks["mypy"]["entry"] == ".venv/bin/mypy"
    assert hooks["mypy"]["pass_filenames"] is False
    for hook in hooks.values():
        assert hook["language"] == "system"  # the installed tools: nothing downloaded
        pattern = re.compile(hook["files"])
        assert pattern.search("robconf/io/reader.py") and pattern.search("cli/main.py")
        assert not pattern.search("tests/test_io.py")


def test_version_is_written_once(cli):
    import robconf
    from robconf._version import __version__

    project = tomllib.loads((REPO / "pyproject.toml").read_text())
    assert "version" not in project["project"] and project["project"]["dynamic"] == ["version"]
    assert project["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "robconf._version.__version__"}
    assert robconf.__version__ == __version__ == "0.2.0.dev0"
    result = cli("--version")
    assert result.exit_code == 0 and result.stdout.strip() == __version__
    # the changelog's released versions are older than this one, and it has an Unreleased section
    changelog = (REPO / "CHANGELOG.md").read_text()
    heading = r"^## \[(\d+)\.(\d+)\.(\d+)\] - \d{4}-\d\d-\d\d$"
    released = [tuple(map(int, v)) for v in re.findall(heading, changelog, re.M)]
    assert released and max(released) < tuple(map(int, __version__.split(".")[:3]))
    assert re.search(r"^## \[Unreleased\]$", changelog, re.M)
