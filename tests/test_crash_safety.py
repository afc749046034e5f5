"""kill -9 at random moments: a destination is absent, its old self, or complete; never half.

Every writing command is started as a real subprocess and killed with SIGKILL at a random
moment: most trials wait until the command's temporary file appears beside the destination
(the command is writing) and kill it a random few milliseconds later; the others kill at a
random time after start. Afterwards the destination must be absent (a new file), byte-for-byte
the file it replaced, or a complete valid result; with ``--in-place`` the original is intact or
fully updated. A killed process cannot remove its hidden ``.NAME.*.robconf-tmp`` file; such a
leftover never carries the destination's name and is removed between trials.
"""

from __future__ import annotations

import csv
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import run_cli

from robconf.io import open_log

TRIALS = 2  # per writer; 7 writers


@pytest.fixture(scope="module")
def logs(tmp_path_factory) -> dict[str, Path]:
    """A simulated log, the same log scored, and a CSV, made once."""
    d = tmp_path_factory.mktemp("crash")
    raw, scored = d / "raw.h5", d / "scored.h5"
    for args in (["simulate", "anbot-blasting", "--duration", "20", "--seed", "1", "-o", raw, "-q"],
                 ["score", raw, "-o", scored, "-q"]):
        proc = run_cli(*args)
        assert proc.returncode == 0, proc.stderr
    table = d / "table.csv"
    with open(table, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["time", "force", "speed"])
        for i in range(20000):
            w.writerow([i / 100, (i % 97) * 0.5, (i % 13) * 0.1])
    return {"raw": raw, "scored": scored, "csv": table}


def _complete_log(*groups: str):
    def check(path: Path) -> bool:
        with open_log(path) as r:
            return all(r.has(g) for g in groups)

    return check


def _complete_text(reference: Path):
    """Same lines as a run that was not killed (the export's header comments included)."""
    lines = reference.read_bytes().count(b"\n")

    def check(path: Path) -> bool:
        data = path.read_bytes()
        return data.endswith(b"\n") and data.count(b"\n") == lines

    return check


def _temps(folder: Path) -> list[Path]:
    return [p for p in folder.iterdir() if p.name.endswith(".robconf-tmp")]


def _kill_trial(argv: list[str], dest: Path, rng: random.Random) -> tuple[bool, int | None]:
    """Run ``robconf ARGV``, SIGKILL it; returns (killed while its temp file existed, exit code)."""
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    proc = subprocess.Popen([sys.executable, "-m", "robconf_cli.main", *map(str, argv)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    writing = False
    if rng.random() < 0.75:  # wait for the write to begin, then a random moment into it
        deadline = time.monotonic() + 60
        while proc.poll() is None and not _temps(dest.parent) and time.monotonic() < deadline:
            time.sleep(0.001)
        time.sleep(rng.uniform(0, 0.02))
    else:
        time.sleep(rng.uniform(0.2, 2.5))
    writing = bool(_temps(dest.parent)) and proc.poll() is None
    if proc.poll() is None:
        os.kill(proc.pid, signal.SIGKILL)
    code = proc.wait()
    return writing, code


def _writers(logs: dict[str, Path], d: Path):
    """(name, argv, destination, previous file to put there or None, in_place, completeness check)."""
    raw, scored, table = logs["raw"], logs["scored"], logs["csv"]
    return [
        ("simulate-new", ["simulate", "anbot-blasting", "--duration", "20", "--seed", "2", "-o", d / "sim.h5", "-q"],
         d / "sim.h5", None, False, _complete_log("/streams", "/truth")),
        ("simulate-over", ["simulate", "role-change", "--duration", "20", "--seed", "3", "-o", d / "old.h5", "-q"],
         d / "old.h5", raw, False, _complete_log("/streams", "/truth")),
        ("score-new", ["score", raw, "-o", d / "s.h5", "-q"], d / "s.h5", None, False, _complete_log("/confidence")),
        ("score-in-place", ["score", d / "inplace.h5", "--in-place", "-o", d / "inplace.h5", "-q"],
         d / "inplace.h5", raw, True, _complete_log("/streams", "/confidence")),
        ("roles-over", ["roles", scored, "-o", d / "r.h5", "-q"], d / "r.h5", raw, False, _complete_log("/roles")),
        ("export-csv", ["export", scored, "-g", "confidence", "-o", d / "c.csv", "-q"], d / "c.csv", None, False,
         None),
        ("import-csv", ["import", table, "-o", d / "imp.h5", "-q"], d / "imp.h5", None, False,
         _complete_log("/streams")),
    ]


def test_sigkill_at_random_moments_never_leaves_half_a_file(logs, tmp_path):
    rng = random.Random(20261213)
    writers = _writers(logs, tmp_path)
    # the export's row count, from a run that is not killed
    ref = tmp_path / "ref.csv"
    proc = run_cli("export", logs["scored"], "-g", "confidence", "-o", ref, "-q")
    assert proc.returncode == 0, proc.stderr
    killed_writing = trials = 0
    for name, argv, dest, previous, in_place, complete in writers:
        complete = complete or _complete_text(ref)
        for _ in range(TRIALS):
            dest.unlink(missing_ok=True)
            if previous is not None:
                shutil.copyfile(previous, dest)
            before = dest.read_bytes() if dest.exists() else None
            writing, code = _kill_trial(argv, dest, rng)
            trials += 1
            killed_writing += writing
            if code == 0:  # finished before the kill: must be complete
                assert complete(dest), name
            elif not dest.exists():
                assert before is None, f"{name}: the previous file vanished"
            elif dest.read_bytes() != before:
                assert complete(dest), f"{name}: destination changed but is not a complete result"
            if in_place and dest.exists():
                assert dest.read_bytes() == before or complete(dest), f"{name}: original neither intact nor updated"
            for leftover in _temps(tmp_path):
                assert leftover.name.startswith("."), leftover
                leftover.unlink()
    # the test means something only if many kills landed while a file was being written
    assert killed_writing >= trials // 3, (killed_writing, trials)


def _file_size_limit(nbytes: int):
    def limit() -> None:
        import resource

        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # write() fails with EFBIG instead of killing
        resource.setrlimit(resource.RLIMIT_FSIZE, (nbytes, nbytes))

    return limit


# (simulate is left out: HDF5 2.0 can crash (SIGSEGV) closing a gzip-compressed file whose
# writes failed; the destination is still untouched, see docs/safety.md)
@pytest.mark.parametrize("step", ["score", "export"])
def test_disk_full_mid_write_is_one_clean_error(logs, tmp_path, step):
    """A write that fails half-way (here a file-size limit, as on a full disk) leaves nothing."""
    dest = tmp_path / ("out.csv" if step == "export" else "out.h5")
    argv = {
        "score": ["score", logs["raw"], "-o", dest],
        "export": ["export", logs["scored"], "-g", "streams/robot", "-o", dest],
    }[step]
    proc = subprocess.run([sys.executable, "-m", "robconf_cli.main", *map(str, argv)], capture_output=True,
                          preexec_fn=_file_size_limit(64 * 1024), timeout=120)
    err = proc.stderr.decode()
    assert proc.returncode == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: cannot write the output file"), lines
    assert "Traceback" not in err
    assert not dest.exists() and not _temps(tmp_path)
