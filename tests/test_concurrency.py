"""Two robconf processes at once: both end cleanly and leave one complete file; locks are clear.

Each writer has its own temporary file and renames it over the destination, so concurrent
writers of one destination never interleave: the last rename wins and the file is always one
writer's complete result. A log that another program holds open for writing (HDF5 file
locking) is refused with one line, exit 3, instead of being read half-written.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import run_cli

from robconf.io import open_log


def _start(*args) -> subprocess.Popen:
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    return subprocess.Popen([sys.executable, "-m", "robconf_cli.main", *map(str, args)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)


def _finish(proc: subprocess.Popen) -> tuple[int, str]:
    _, err = proc.communicate(timeout=180)
    return proc.returncode, err.decode()


@pytest.fixture(scope="module")
def raw(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("conc") / "raw.h5"
    proc = run_cli("simulate", "anbot-blasting", "--duration", "20", "--seed", "1", "-o", path, "-q")
    assert proc.returncode == 0, proc.stderr
    return path


def _seed_of(path: Path) -> int:
    with open_log(path) as r:
        return json.loads(r.group_attrs("/streams")["parameters"])["seed"]


def _no_temps(folder: Path) -> None:
    assert not [p for p in folder.iterdir() if p.name.endswith(".robconf-tmp")]


def test_two_simulations_into_one_file(tmp_path):
    dest = tmp_path / "same.h5"
    procs = [_start("simulate", "anbot-blasting", "--duration", "20", "--seed", s, "-o", dest, "-q") for s in (4, 5)]
    results = [_finish(p) for p in procs]
    assert all(code == 0 for code, _ in results), results
    assert _seed_of(dest) in (4, 5)  # one writer's complete file, not a mix
    with open_log(dest) as r:
        assert r.has("/truth") and r.streams
    _no_temps(tmp_path)


def test_two_scores_into_one_file_and_two_in_place_updates(raw, tmp_path):
    dest = tmp_path / "scored.h5"
    procs = [_start("score", raw, "-o", dest, "-q") for _ in range(2)]
    results = [_finish(p) for p in procs]
    assert all(code == 0 for code, _ in results), results
    with open_log(dest) as r:
        assert r.has("/confidence") and r.streams
    same = tmp_path / "inplace.h5"
    same.write_bytes(raw.read_bytes())
    procs = [_start("score", same, "--in-place", "-o", same, "-q") for _ in range(2)]
    results = [_finish(p) for p in procs]
    assert all(code == 0 for code, _ in results), results
    with open_log(same) as r:
        assert r.has("/confidence") and r.has("/streams")
    _no_temps(tmp_path)


def test_readers_never_see_a_partial_file_while_it_is_replaced(raw, tmp_path):
    target = tmp_path / "busy.h5"
    target.write_bytes(raw.read_bytes())
    writer = _start("score", target, "--in-place", "-o", target, "-q")
    checks = []
    while writer.poll() is None or not checks:
        checks.append(run_cli("validate", target, "-q").returncode)
    code, err = _finish(writer)
    assert code == 0, err
    assert set(checks) == {0}, checks
    with open_log(target) as r:
        assert r.has("/confidence")


_HOLDER = r"""
import sys, time, h5py
f = h5py.File(sys.argv[1], "a")  # holds HDF5's write lock, as a logging program would
print("locked", flush=True)
sys.stdin.readline()
f.close()
"""


@pytest.mark.parametrize("command", [["validate"], ["inspect"], ["score", "-o", "{out}"], ["export", "-g", "robot",
                                                                                         "-o", "{out}"]])
def test_log_held_open_for_writing_is_a_clear_error(raw, tmp_path, command):
    log = tmp_path / "held.h5"
    log.write_bytes(raw.read_bytes())
    out = tmp_path / "out.h5"
    holder = subprocess.Popen([sys.executable, "-c", _HOLDER, str(log)], stdin=subprocess.PIPE, stdout=subprocess.PIPE)
    try:
        assert holder.stdout.readline().strip() == b"locked"
        before = log.read_bytes()
        argv = [command[0], log, *[a.replace("{out}", str(out)) for a in command[1:]]]
        proc = run_cli(*argv)
        err = proc.stderr.decode()
        lines = err.strip().splitlines()
        assert proc.returncode == 3, err
        assert len(lines) == 1 and lines[0].startswith("error: log is locked by another process"), lines
        assert str(log) in lines[0] and "Traceback" not in err
        assert not out.exists()
        assert log.read_bytes() == before
    finally:
        holder.communicate(b"\n", timeout=30)
    # once the other program is done, the same command works
    assert run_cli("validate", log).returncode == 0


def test_output_held_open_by_a_reader_is_still_replaced_atomically(raw, tmp_path):
    """A reader keeps its (old) file; the writer's rename gives later readers the new one."""
    dest = tmp_path / "read-while-written.h5"
    dest.write_bytes(raw.read_bytes())
    with open_log(dest) as reader:
        proc = run_cli("score", raw, "-o", dest, "-q")
        assert proc.returncode == 0, proc.stderr
        assert not reader.has("/confidence")  # the open reader still sees the old file, whole
        time.sleep(0)
    with open_log(dest) as r:
        assert r.has("/confidence")


def test_output_being_written_by_another_program_is_not_replaced(raw, tmp_path):
    """Renaming over a file another program is writing would silently lose that program's work."""
    dest = tmp_path / "being-written.h5"
    dest.write_bytes(raw.read_bytes())
    holder = subprocess.Popen([sys.executable, "-c", _HOLDER, str(dest)], stdin=subprocess.PIPE, stdout=subprocess.PIPE)
    try:
        assert holder.stdout.readline().strip() == b"locked"
        before = dest.stat().st_ino
        proc = run_cli("score", raw, "-o", dest)
        err = proc.stderr.decode()
        assert proc.returncode == 2, err
        assert err.strip().splitlines() == ["error: output file is being written by another program "
                                            f"({dest}; wait for it to finish, or choose another -o)"]
        assert dest.stat().st_ino == before
    finally:
        holder.communicate(b"\n", timeout=30)
    assert run_cli("score", raw, "-o", dest, "-q").returncode == 0  # free again: replaced
