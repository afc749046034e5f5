"""Every broken or hostile input of the corpus, through the real command line.

Each case of ``tests/bad_inputs/cases/`` (one module per command; the files are built by
``tests/bad_inputs/files.py``) runs ``robconf ...`` in its own child process (forked from
``bad_inputs/runner.py``, which has the libraries imported already, so a few hundred cases stay
fast) with an address-space and CPU limit and a wall-clock timeout, and must end with the
expected exit code (2 or 3) and robconf exception class, exactly one line on stderr, ``error: ``
and a message naming what the case says it names (the file, the dataset, the option ...; the
wording around them is free), no traceback, nothing on stdout, no file written and every corpus
file's bytes unchanged.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from bad_inputs.make_corpus import CASES, FILES, write_corpus

#: A refusal must be quick: no case may take longer than this (seconds, wall clock).
MAX_CASE_SECONDS = 20
#: ... nor use more than this much memory beyond the loaded libraries (the bombs declare TBs).
MAX_EXTRA_RSS_MB = 1024
RUNNER = Path(__file__).parent / "bad_inputs" / "runner.py"


class Runner:
    """The forking runner of bad_inputs/runner.py: one limited child process per command line."""

    def __init__(self):
        env = dict(os.environ, PYTHONUNBUFFERED="1", COLUMNS="200")
        self.proc = subprocess.Popen([sys.executable, str(RUNNER)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     env=env, text=True)
        assert json.loads(self.proc.stdout.readline()) == {"ready": True}

    def __call__(self, argv: list[str], cwd: Path, stdin: Path | None = None, timeout: float = 60) -> dict:
        self.proc.stdin.write(json.dumps({"argv": argv, "cwd": str(cwd), "stdin": str(stdin) if stdin else None,
                                          "timeout": timeout}) + "\n")
        self.proc.stdin.flush()
        return json.loads(self.proc.stdout.readline())

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait(timeout=30)


@pytest.fixture(scope="module")
def runner():
    r = Runner()
    yield r
    r.close()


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
    # every case checks what its message names, and every case of the 0.2 corpus is kept
    assert all(c.names for c in CASES), [c.id for c in CASES if not c.names]
    assert len(CASES) >= 272


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input_is_refused_cleanly(case, corpus, runner):
    folder, before = corpus
    argv = [a.replace("{d}", str(folder)) for a in case.argv]
    try:
        res = runner(argv, folder, folder / case.stdin if case.stdin else None)
        err = res["stderr"]
        lines = err.strip().splitlines()
        assert not res["timed_out"], f"still running after {res['seconds']:.0f} s"
        assert res["signal"] is None, f"killed by signal {res['signal']}"
        assert "Traceback" not in err, err
        assert res["code"] == case.code, (res["code"], err)
        assert len(lines) == 1 and lines[0].startswith("error: "), lines
        classes = (res["error_class"] or "").split(",")
        if case.error is None:
            assert res["error_class"] is None, (res["error_class"], err)
        else:
            assert case.error in classes, (case.error, res["error_class"], err)
        message = lines[0].replace(str(folder), "{d}")
        unnamed = [name for name in case.names if name not in message]
        assert not unnamed, f"the message does not name {unnamed}: {message}"
        assert res["stdout"] == "", res["stdout"][:200]
        assert res["seconds"] < MAX_CASE_SECONDS, res["seconds"]
        assert res["max_rss_mb"] - res["baseline_rss_mb"] < MAX_EXTRA_RSS_MB, res["max_rss_mb"]
        for rel in case.absent:
            assert not (folder / rel).exists(), rel
        after = _snapshot(folder)
        changed = {k: (before.get(k), after.get(k)) for k in set(before) | set(after) if before.get(k) != after.get(k)}
        assert after == before, changed
    finally:
        _restore(folder, before)


@pytest.mark.parametrize("case_id", ["validate-trunc-half.h5", "inspect-stdin-garbage", "score-spec-import"])
def test_runner_answers_like_a_real_robconf_process(case_id, corpus, runner):
    """The forking runner is faithful: a real ``python -m robconf_cli.main`` gives the same answer."""
    folder, _ = corpus
    case = next(c for c in CASES if c.id == case_id)
    argv = [a.replace("{d}", str(folder)) for a in case.argv]
    stdin = (folder / case.stdin).read_bytes() if case.stdin else b""
    env = dict(os.environ, COLUMNS="200")
    real = subprocess.run([sys.executable, "-m", "robconf_cli.main", *argv], input=stdin, capture_output=True,
                          cwd=folder, env=env, timeout=120)
    forked = runner(argv, folder, folder / case.stdin if case.stdin else None)
    assert real.returncode == forked["code"] == case.code
    strip = lambda text: re.sub(r"robconf-stdin-\w+", "", text)  # noqa: E731
    assert strip(real.stderr.decode()) == strip(forked["stderr"])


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


# --------------------------------------------------------------------------- hostile but valid
def test_hostile_text_in_a_valid_log_is_shown_never_interpreted(corpus, runner):
    """Markup and terminal escapes in names and metadata are printed inert, and nothing runs."""
    folder, _ = corpus
    res = runner(["inspect", str(folder / "hostile-names.h5")], folder)
    assert res["code"] == 0, res["stderr"]
    out = res["stdout"]
    assert "[/bold]" in out and "[link=file:///etc/passwd]" in out  # rich markup shown as text
    assert "\x1b" not in out and "\x07" not in out, repr(out)  # no terminal control sequences
    assert not (folder / "pwned").exists()


def test_declared_but_unread_huge_signal_is_described_in_bounded_memory(corpus, runner):
    """inspect and validate read no signal data: a 5e14-byte declared signal is just reported."""
    folder, _ = corpus
    for command in ("inspect", "validate"):
        res = runner([command, str(folder / "huge-shape-signal.h5"), "--json"], folder)
        assert res["code"] == 0, res["stderr"]
        assert res["seconds"] < MAX_CASE_SECONDS


def test_inf_values_in_signals_are_scored_to_finite_confidence(corpus, runner, tmp_path):
    """Inf in an observed signal is beyond any threshold: full penalty, never NaN or a crash."""
    folder, _ = corpus
    out = tmp_path / "scored.h5"
    argv = ["score", str(folder / "values-inf.h5"), "--task", str(folder / "good.yaml"), "-o", str(out)]
    res = runner(argv, tmp_path)
    assert res["code"] == 0, res["stderr"]
    import numpy as np

    from robconf.io import open_log

    with open_log(out) as r:
        conf = r.read_group("/confidence").datasets
    assert np.isfinite(conf["C"]).all() and ((conf["C"] >= 0) & (conf["C"] <= 1)).all()


def test_awkward_attribute_types_are_reported_not_fatal(corpus, runner):
    """Compound, reference, empty, NaN, 2**64-1 and non-UTF-8 attributes: inspect --json works."""
    folder, _ = corpus
    res = runner(["inspect", "--json", str(folder / "weird-attrs.h5")], folder)
    assert res["code"] == 0, res["stderr"]
    meta = json.loads(res["stdout"])["meta"]
    assert meta["compound"] == [1, 2.5] and meta["empty"] is None and meta["nan"] is None
    assert meta["huge"] == 2**64 - 1 and isinstance(meta["reference"], str)
    assert runner(["validate", str(folder / "weird-attrs.h5")], folder)["code"] == 0


def test_output_never_replaces_a_model_or_calibration_the_command_read(tmp_path):
    """A command's output over its model/calibration/spec file is refused, not written."""
    import numpy as np
    import pytest as _pytest
    from conftest import make_simple_log

    from robconf import _inputs
    from robconf.exceptions import UsageError
    from robconf.io import open_log, read_tree_file, write_result, write_tree_file

    log = make_simple_log(tmp_path / "log.h5", duration=0.5)
    model = tmp_path / "model.h5"
    write_tree_file(model, "orientation_model", {"w": np.arange(3.0)})
    before = model.read_bytes()
    _inputs.start()
    try:
        read_tree_file(model, "orientation_model", "model file")
        with open_log(log) as reader:
            with _pytest.raises(UsageError, match="one of the command's input files"):
                with write_result(reader, model) as out:
                    out.write_group("orientation", {"time": np.arange(2.0)})
            with write_result(reader, log, in_place=True) as out:  # the log itself: --in-place is allowed
                out.write_group("orientation", {"time": np.arange(2.0)})
    finally:
        _inputs.stop()
    assert model.read_bytes() == before
    with open_log(log) as r:
        assert r.has("/orientation")


def test_binary_output_is_not_written_to_a_terminal(corpus, tmp_path):
    """``-o -`` with stdout on a terminal is bad usage: HDF5 bytes would garble the screen."""
    import pty

    folder, _ = corpus
    primary, secondary = pty.openpty()
    try:
        proc = subprocess.run([sys.executable, "-m", "robconf_cli.main", "score", str(folder / "good.h5"), "--task",
                               str(folder / "good.yaml"), "-o", "-"], stdout=secondary, stderr=subprocess.PIPE,
                              timeout=120)
    finally:
        os.close(secondary)
        os.close(primary)
    err = proc.stderr.decode()
    assert proc.returncode == 2, err
    assert err.strip().splitlines() == [err.strip()] and "binary HDF5 file to the terminal" in err
