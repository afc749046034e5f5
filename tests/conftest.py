"""Shared fixtures: small logs, the CLI runners, and the real recordings of sample_logs/external."""

from __future__ import annotations

import faulthandler
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
EXTERNAL = REPO / "sample_logs" / "external"
#: Seconds past pytest-timeout's limit after which a stuck test's process is ended outright.
HARD_LIMIT_MARGIN = float(os.environ.get("ROBCONF_TEST_HARD_MARGIN", "60"))


def _timeout_of(item) -> float:
    """pytest-timeout's limit for ``item``: its marker, else ``--timeout``, else the ini option."""
    marker = item.get_closest_marker("timeout")
    if marker and marker.args:
        return float(marker.args[0])
    try:
        given = item.config.getoption("timeout", None)
        return float(given if given is not None else item.config.getini("timeout") or 0)
    except ValueError:  # pytest-timeout is not installed
        return 0.0


@pytest.hookimpl(wrapper=True)
def pytest_runtest_protocol(item, nextitem):
    """The last resort against a hang: pytest-timeout (``timeout`` in pyproject.toml) cannot
    interrupt C code that holds the GIL (HDF5 looping on a hostile file does), so faulthandler's
    own C thread dumps the stacks and ends this process ``HARD_LIMIT_MARGIN`` s later. Under
    xdist the worker is replaced and the run goes on, reporting the test as crashed."""
    limit = _timeout_of(item)
    if limit > 0:
        faulthandler.dump_traceback_later(limit + HARD_LIMIT_MARGIN, exit=True)
    try:
        return (yield)
    finally:
        if limit > 0:
            faulthandler.cancel_dump_traceback_later()


@pytest.fixture
def external_data() -> Path:
    """The real recordings shipped in sample_logs/external (never skipped: they are in the repository)."""
    assert EXTERNAL.is_dir(), f"real recordings missing from the checkout: {EXTERNAL}"
    return EXTERNAL


def run_cli(*args: str, input: bytes | None = None, cwd: Path | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    """Run ``robconf ARGS`` in a subprocess, as a user would; returns the completed process."""
    env = dict(os.environ, PYTHONUNBUFFERED="1", COLUMNS="200")
    return subprocess.run(
        [sys.executable, "-m", "robconf_cli.main", *map(str, args)],
        input=input,
        capture_output=True,
        cwd=cwd,
        env=env,
        timeout=timeout,
    )


@pytest.fixture
def cli():
    """``cli(*args)`` -> typer CliRunner result, in-process (fast)."""
    from typer.testing import CliRunner

    from robconf_cli.main import app

    runner = CliRunner()

    def invoke(*args: str, input: str | bytes | None = None):
        return runner.invoke(app, [str(a) for a in args], input=input)

    return invoke


def make_simple_log(path: Path, duration: float = 10.0, seed: int = 0) -> Path:
    """A small two-stream log: robot at 250 Hz (F_H (T,3), speed), grip at 100 Hz (32x32 counts)."""
    from robconf.io import write_log
    from robconf.logdata import LogData, Stream

    rng = np.random.default_rng(seed)
    t_robot = np.arange(0, duration, 1 / 250)
    t_grip = 0.002 + np.arange(0, duration, 1 / 100)
    robot = Stream(
        time=t_robot,
        signals={"F_H": rng.normal(0, 1, (len(t_robot), 3)), "speed": np.abs(rng.normal(0.2, 0.05, len(t_robot)))},
        units={"F_H": "N", "speed": "m/s"},
    )
    grip = Stream(
        time=t_grip,
        signals={"pressure": rng.integers(0, 128, (len(t_grip), 8, 16)).astype(np.uint8)},
        attrs={"cell_max": 127, "wrap_axis": 2},
    )
    write_log(path, LogData(streams={"robot": robot, "grip": grip}, meta={"subject": "S1", "scenario": "test"}))
    return path


@pytest.fixture
def simple_log(tmp_path: Path) -> Path:
    return make_simple_log(tmp_path / "simple.h5")
