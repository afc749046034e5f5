"""Every broken or hostile input of the corpus, through the real command line.

Each case of ``tests/bad_inputs/make_corpus.py`` runs ``python -m robconf_cli.main ...`` in a
subprocess with an address-space and CPU limit and a wall-clock timeout, and must end with
the expected exit code (2 or 3), exactly one line on stderr, ``error: `` and a message naming
the problem, no traceback, nothing on stdout, no file written and every corpus file's bytes
unchanged.
"""

from __future__ import annotations

import hashlib
import os
import re
import resource
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bad_inputs.make_corpus import CASES, FILES, write_corpus

#: Address space a case may use: far less than the bombs declare (4 GB chunk, 5e14-byte signal).
MEMORY_LIMIT = 1536 * 1024 * 1024
CPU_SECONDS = 60
WALL_SECONDS = 60
#: A refusal must be quick: no case may take longer than this (seconds, wall clock).
MAX_CASE_SECONDS = 20


def _limits() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))
    resource.setrlimit(resource.RLIMIT_CPU, (CPU_SECONDS, CPU_SECONDS))
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))


def run_limited(argv: list[str], cwd: Path, stdin: bytes | None = None) -> tuple[subprocess.CompletedProcess, float]:
    """``robconf ARGV`` in a resource-limited subprocess; returns the process and its wall time."""
    env = dict(os.environ, PYTHONUNBUFFERED="1", COLUMNS="200", OPENBLAS_NUM_THREADS="1",
               OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    start = time.monotonic()
    proc = subprocess.run(
        [sys.executable, "-m", "robconf_cli.main", *argv],
        input=stdin if stdin is not None else b"",
        capture_output=True,
        cwd=cwd,
        env=env,
        timeout=WALL_SECONDS,
        preexec_fn=_limits,
    )
    return proc, time.monotonic() - start


def _snapshot(folder: Path) -> dict[str, str]:
    """Name -> SHA-256 (or kind) of everything in the corpus folder."""
    out = {}
    for path in sorted(folder.rglob("*")):
        rel = str(path.relative_to(folder))
        if path.is_fifo():
            out[rel] = "fifo"
        elif path.is_dir():
            out[rel] = "dir"
        else:
            out[rel] = hashlib.sha256(path.read_bytes()).hexdigest()
    return out


@pytest.fixture(scope="module")
def corpus(tmp_path_factory) -> tuple[Path, dict[str, str]]:
    folder = write_corpus(tmp_path_factory.mktemp("bad_inputs"))
    return folder, _snapshot(folder)


def test_corpus_is_large_and_covers_the_commands():
    assert len(CASES) >= 40
    assert len({c.id for c in CASES}) == len(CASES)
    from robconf_cli.main import app

    names = {c.name for c in app.registered_commands} | {g.name for g in app.registered_groups}
    covered = {c.command for c in CASES}
    # every command that reads or writes a file has cases (demo only runs the bundled samples)
    assert names - covered <= {"demo"}, sorted(names - covered)
    assert len(FILES) >= 40


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input_is_refused_cleanly(case, corpus):
    folder, before = corpus
    argv = [a.replace("{d}", str(folder)) for a in case.argv]
    stdin = (folder / case.stdin).read_bytes() if case.stdin else None
    try:
        proc, seconds = run_limited(argv, folder, stdin)
        err = proc.stderr.decode("utf-8", "replace")
        lines = err.strip().splitlines()
        assert "Traceback" not in err, err
        assert proc.returncode == case.code, (proc.returncode, err)
        assert len(lines) == 1 and lines[0].startswith("error: "), lines
        assert re.search(case.message, lines[0]), (case.message, lines[0])
        assert proc.stdout == b"", proc.stdout[:200]
        assert seconds < MAX_CASE_SECONDS, seconds
        for rel in case.absent:
            assert not (folder / rel.replace("{d}/", "")).exists(), rel
        after = _snapshot(folder)
        assert after == before, {k: (before.get(k), after.get(k)) for k in set(before) | set(after) if before.get(k) != after.get(k)}
    finally:
        _restore(folder, before)


def _restore(folder: Path, before: dict[str, str]) -> None:
    """Remove whatever a failing case left, so one failure does not spoil the next cases."""
    import shutil

    for path in sorted(folder.rglob("*"), reverse=True):
        rel = str(path.relative_to(folder))
        if rel not in before:
            if path.is_dir() and not path.is_symlink():
                shutil.rmtree(path, ignore_errors=True)
            else:
                path.unlink(missing_ok=True)
    for name, build in FILES.items():
        path = folder / name
        if before.get(name) not in (None, "dir", "fifo") and (
            not path.exists() or hashlib.sha256(path.read_bytes()).hexdigest() != before[name]
        ):
            path.unlink(missing_ok=True)
            build(path)
