"""Issue 20 (reliability round 2): output modes, stale temporary files, checked stdout,
spreadsheet-safe CSV, ±Inf in JSON, bounded grids and streams, large attributes, signal names.

The hostile inputs that must be refused are in the corpus (tests/bad_inputs/make_corpus.py);
these are the behaviours a corpus case cannot show (a file's mode, what is left beside it,
what a stream prints before it reads on).
"""

from __future__ import annotations

import csv
import io
import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import make_simple_log

SPEC = """task: t
t_step: 0.1
tau: 0.02
observations:
  speed: {signal: robot/speed}
components:
  motion:
    weight: 1.0
    penalties:
      - {observe: speed, shape: linear, zero: 0.3, full: 0.5}
"""


@pytest.fixture
def spec(tmp_path: Path) -> Path:
    path = tmp_path / "spec.yaml"
    path.write_text(SPEC)
    return path


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


# --------------------------------------------------------------------------- item 3: modes
def test_outputs_follow_the_umask_and_keep_a_replaced_files_mode(cli, tmp_path, simple_log, spec):
    old = os.umask(0o077)
    try:
        res = cli("score", simple_log, "--task", spec, "-o", tmp_path / "private.h5", "-q")
        assert res.exit_code == 0, res.output
        res = cli("export", tmp_path / "private.h5", "-g", "confidence", "-o", tmp_path / "private.csv")
        assert res.exit_code == 0, res.output
    finally:
        os.umask(old)
    assert _mode(tmp_path / "private.h5") == 0o600 and _mode(tmp_path / "private.csv") == 0o600
    old = os.umask(0o022)
    try:
        (tmp_path / "shared.h5").write_bytes(b"old")
        os.chmod(tmp_path / "shared.h5", 0o640)
        assert cli("score", simple_log, "--task", spec, "-o", tmp_path / "shared.h5", "-q").exit_code == 0
        assert cli("score", simple_log, "--task", spec, "-o", tmp_path / "new.h5", "-q").exit_code == 0
    finally:
        os.umask(old)
    assert _mode(tmp_path / "shared.h5") == 0o640  # the replaced file's mode is kept
    assert _mode(tmp_path / "new.h5") == 0o644


def test_batch_summary_follows_the_umask(tmp_path):
    from robconf.batch import write_summary_csv

    old = os.umask(0o022)
    try:
        write_summary_csv([{"log": "a.h5", "status": "ok"}], tmp_path / "summary.csv")
    finally:
        os.umask(old)
    assert _mode(tmp_path / "summary.csv") == 0o644  # was always 0600


# --------------------------------------------------------------------------- item 22: stale temporary files
def _dead_pid() -> int:
    proc = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    return int(proc.stdout)


def test_the_next_write_removes_temporary_files_of_killed_writers(cli, tmp_path, simple_log, spec):
    dead = tmp_path / f".out.h5.{_dead_pid()}-abcd1234.robconf-tmp"
    live = tmp_path / f".out.h5.{os.getppid()}-abcd1234.robconf-tmp"  # a running process's
    other = tmp_path / ".other.h5.1-x.robconf-tmp"  # another destination's
    for path in (dead, live, other):
        path.write_bytes(b"half a file")
    assert cli("score", simple_log, "--task", spec, "-o", tmp_path / "out.h5", "-q").exit_code == 0
    assert not dead.exists() and live.exists() and other.exists()
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.endswith(".robconf-tmp")) == sorted(
        [live.name, other.name])


# --------------------------------------------------------------------------- item 5 and 21: stdout and full disks
class _ShortStdout:
    """A stdout whose binary layer takes half of each write (unbuffered, nearly full disk), then nothing."""

    def __init__(self, room: int):
        self.room = room
        self.buffer = self
        self.got = bytearray()

    def write(self, data):
        n = min(len(data), max(0, self.room - len(self.got)), max(1, len(data) // 2))
        n = n if self.room > len(self.got) else 0
        self.got += bytes(data[:n])
        return n

    def flush(self):
        pass

    def isatty(self):
        return False


def test_a_short_write_to_stdout_is_an_error_not_a_truncated_file(monkeypatch, simple_log):
    from robconf.exceptions import UsageError
    from robconf.io import open_log, write_result

    fake = _ShortStdout(room=50_000)
    monkeypatch.setattr(sys, "stdout", fake)
    with pytest.raises(UsageError, match=r"cannot write the output to stdout \(-; stdout took no more bytes"):
        with open_log(simple_log) as reader, write_result(reader, "-"):
            pass
    assert 0 < len(fake.got) <= 50_000
    roomy = _ShortStdout(room=1 << 30)  # short writes, but room for all: everything arrives
    monkeypatch.setattr(sys, "stdout", roomy)
    with open_log(simple_log) as reader, write_result(reader, "-"):
        pass
    assert bytes(roomy.got[:8]) == b"\x89HDF\r\n\x1a\n" and len(roomy.got) > 50_000


def _limited(nbytes: int):
    def limit() -> None:
        import resource

        resource.setrlimit(resource.RLIMIT_FSIZE, (nbytes, nbytes))

    return limit


def test_export_on_a_full_disk_names_the_path(tmp_path, simple_log):
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    dest = tmp_path / "out.csv"
    proc = subprocess.run([sys.executable, "-m", "robconf_cli.main", "export", str(simple_log), "-g", "robot",
                           "-o", str(dest)], capture_output=True, text=True, env=env, preexec_fn=_limited(20_000))
    assert proc.returncode == 2
    assert proc.stderr.strip() == f"error: cannot write the output file ({dest}; file size limit reached)"
    assert not dest.exists() and not list(tmp_path.glob(".*robconf-tmp"))


def test_stdin_spool_on_a_full_temporary_folder(tmp_path, simple_log):
    spool = tmp_path / "tmp"
    spool.mkdir()
    env = dict(os.environ, TMPDIR=str(spool))
    proc = subprocess.run([sys.executable, "-m", "robconf_cli.main", "validate", "-"], stdin=open(simple_log, "rb"),
                          capture_output=True, text=True, env=env, preexec_fn=_limited(20_000))
    assert proc.returncode == 2
    assert proc.stderr.startswith(f"error: cannot copy stdin to a temporary file ({spool}; file size limit reached")
    assert list(spool.iterdir()) == []  # the partial spool is gone


# --------------------------------------------------------------------------- item 2 and 18: CSV and JSON
def _table_log(path: Path) -> Path:
    from robconf.io import open_log, write_log, write_result
    from robconf.logdata import LogData, Stream

    base = path.with_name("base.h5")
    write_log(base, LogData(streams={"robot": Stream(time=np.arange(3.0), signals={"speed": np.zeros(3)})}))
    with open_log(base) as reader, write_result(reader, path) as out:
        out.write_table("notes", {"t": np.array([0.0, 1.0, 2.0]), "x": np.array([-1.5, np.inf, -np.inf]),
                                  "text": np.array(["=HYPERLINK(\"http://x\")", "@SUM(A1)", "-2+3+cmd|' /C calc'!A0"],
                                                   dtype=object)},
                        attrs={"origin": "lab, =cmd|' /C calc'!A0"})
    return path


def test_csv_cells_cannot_start_a_formula(tmp_path):
    from robconf.export import export_group

    export_group(_table_log(tmp_path / "t.h5"), "notes", tmp_path / "t.csv")
    text = (tmp_path / "t.csv").read_text()
    rows = list(csv.reader(line for line in text.splitlines() if not line.startswith("#")))
    assert rows[0] == ["t", "x", "text"]
    assert [r[2] for r in rows[1:]] == ["'=HYPERLINK(\"http://x\")", "'@SUM(A1)", "'-2+3+cmd|' /C calc'!A0"]
    assert [r[1] for r in rows[1:]] == ["-1.5", "inf", "-inf"]  # numbers stay numbers
    comment = next(line for line in text.splitlines() if "attr origin" in line)
    assert comment == "# attr origin: lab, '=cmd|' /C calc'!A0"


def test_batch_summary_cells_cannot_start_a_formula(tmp_path):
    from robconf.batch import write_summary_csv

    write_summary_csv([{"log": "=cmd|' /C calc'!A0", "status": "ok", "subject": "+S1"}], tmp_path / "s.csv")
    (row,) = list(csv.DictReader(open(tmp_path / "s.csv", newline="")))
    assert row["log"] == "'=cmd|' /C calc'!A0" and row["subject"] == "'+S1"


def test_json_keeps_infinities_apart_from_missing(tmp_path):
    from robconf.export import export_group

    export_group(_table_log(tmp_path / "t.h5"), "notes", tmp_path / "t.json")
    doc = json.loads((tmp_path / "t.json").read_text())
    assert [r["x"] for r in doc["rows"]] == [-1.5, "Infinity", "-Infinity"]


# --------------------------------------------------------------------------- item 8: the grid bound can be raised
def test_grid_bound_names_the_size_and_max_steps_raises_it(tmp_path, spec):
    from robconf import Score
    from robconf.exceptions import DataError
    from robconf.io import write_log
    from robconf.logdata import LogData, Stream
    from robconf.scoring.observations import grid_steps

    write_log(tmp_path / "long.h5", LogData(streams={"robot": Stream(
        time=np.array([0.0, 2000.0]), signals={"speed": np.array([0.2, 0.2])})}))
    with pytest.raises(DataError, match=r"update grid too large: 2e\+04 steps of 0.1 s over 2000 s \(limit 1e\+04"):
        Score(task=spec, max_steps=10_000).compute(tmp_path / "long.h5")
    conf = Score(task=spec, max_steps=30_000).compute(tmp_path / "long.h5")
    assert len(conf.time) == 20_001
    assert grid_steps(0.0, 1e7, 0.1, max_steps=None) == 100_000_001


# --------------------------------------------------------------------------- item 9: the stream
def _stream_spec():
    from robconf.scoring.spec import read_spec

    return read_spec(SPEC.replace("robot/speed", "a/x"))


def test_stream_restarts_after_a_jump_beyond_max_gap_and_emits_each_step_at_once():
    from robconf.scoring.online import run_stream

    out, err = io.StringIO(), io.StringIO()
    seen_before_line: dict[int, int] = {}

    def lines():
        samples = [(k * 0.1, 0.2) for k in range(5)] + [(1e6, 0.2), (1e6 + 0.35, 0.2)]
        for i, (t, x) in enumerate(samples):
            seen_before_line[i] = out.getvalue().count("\n")
            yield json.dumps({"t": t, "a/x": x})

    counts = run_stream(_stream_spec(), lines(), out, err)
    steps = [json.loads(line) for line in out.getvalue().splitlines()]
    assert [(s["k"], round(s["t"], 6)) for s in steps] == [
        (0, 0.0), (1, 0.1), (2, 0.2), (3, 0.3), (4, 0.4),  # the first recording, finished at the jump
        (0, 1e6), (1, 1e6 + 0.1), (2, 1e6 + 0.2), (3, 1e6 + 0.3)]  # then a new one
    assert counts == {"lines": 7, "skipped": 0, "steps": 9, "restarts": 1}
    assert err.getvalue() == ("warning: line 6: time jumps 1e+06 s past the latest sample (max_gap 60 s); "
                              "scoring restarts at t = 1e+06 s\n")
    assert seen_before_line[6] == 5  # the finished steps were out before the next line was read


def test_stream_bad_lines_are_warnings():
    from robconf.scoring.online import run_stream

    lines = [json.dumps({"t": 0.0, "a/x": [0.1, 0.2]}),  # a vector for a scalar observation
             '{"t": 0.1, "a/x": ' + "1" * 400 + "}",
             '{"t": ' + "1" * 400 + ', "a/x": 1}',
             "[" * 100_000,
             json.dumps({"t": 0.2, "a/x": 0.2}), json.dumps({"t": 0.3, "a/x": 0.2})]
    out, err = io.StringIO(), io.StringIO()
    counts = run_stream(_stream_spec(), lines, out, err)
    warnings = err.getvalue().splitlines()
    assert counts["skipped"] == 4 and len(warnings) == 4
    assert warnings[0].startswith("warning: line 1: op value needs a scalar signal, got samples of shape (2,)")
    assert warnings[1].startswith("warning: line 2: signal 'a/x' sample is not a number")
    assert warnings[2].startswith('warning: line 3: "t" must be a finite number')
    assert warnings[3] == "warning: line 4: JSON nested too deeply; skipped"
    assert [json.loads(s)["t"] for s in out.getvalue().splitlines()] == [0.2, pytest.approx(0.3)]


# --------------------------------------------------------------------------- items 19, 20, 21: names and sizes
def test_an_attribute_of_5000_names_is_written(tmp_path):
    from robconf.io import open_log, write_result

    names = [f"component_{i}" for i in range(5000)]  # 5000 strings overflow HDF5's 64 KB attribute header
    with write_result(open_log(make_simple_log(tmp_path / "base.h5")), tmp_path / "big.h5") as out:
        out.write_group("confidence", {"time": np.arange(3.0)}, attrs={"components": names})
    with open_log(tmp_path / "big.h5") as reader:
        assert list(reader.read_group("/confidence").attrs["components"]) == names


def test_a_signal_named_with_brackets_is_a_signal(cli, tmp_path):
    from robconf.io import open_log, write_log
    from robconf.logdata import LogData, Stream

    write_log(tmp_path / "n.h5", LogData(streams={"robot": Stream(
        time=np.arange(4.0), signals={"force [N]": np.arange(4.0), "F": np.ones((4, 3))})}))
    res = cli("validate", tmp_path / "n.h5")
    assert res.exit_code == 0 and "valid robconf log" in res.output
    res = cli("inspect", tmp_path / "n.h5")
    assert res.exit_code == 0 and "force [N]: (4,) float64" in res.output
    with open_log(tmp_path / "n.h5") as reader:
        assert reader.signal_info("robot/force [N]").index == ()
        assert reader.signal_info("robot/F[2]").index == (2,)  # an index is still an index


def test_missing_signal_lists_the_nearest_few(tmp_path):
    from robconf.exceptions import DataError
    from robconf.io import open_log, write_log
    from robconf.logdata import LogData, Stream

    signals = {f"joint_{i:03d}": np.zeros(3) for i in range(300)}
    write_log(tmp_path / "many.h5", LogData(streams={"robot": Stream(time=np.arange(3.0), signals=signals)}))
    with open_log(tmp_path / "many.h5") as reader, pytest.raises(DataError) as info:
        reader.signal_info("robot/Joint_012")
    hint = info.value.hint
    assert hint.startswith("nearest of 300 signals: ") and len(hint.split(": ")[1].split(", ")) == 5
    assert hint.split(": ")[1].split(", ")[0] == "joint_012"


def test_score_and_roles_in_place(cli, tmp_path, spec):
    log = make_simple_log(tmp_path / "run.h5")
    res = cli("score", log, "--task", spec, "--in-place", "-q")
    assert res.exit_code == 0, res.output
    res = cli("roles", log, "--in-place", "-q")
    assert res.exit_code == 0, res.output
    res = cli("inspect", "--json", log)
    groups = json.loads(res.output)["groups"]
    assert "/confidence" in groups and "/roles" in groups
    res = cli("score", log, "--task", spec)
    assert "error: missing output file (robconf score; give -o OUT ('-' writes to stdout) or --in-place)" in res.output


# --------------------------------------------------------------------------- item 13: many role changes
def test_roles_figure_with_many_changes_is_decimated():
    from robconf.plotting.roles import MAX_CHANGE_LINES, MAX_LINE_POINTS, plot_roles
    from robconf.role_change import RoleParams, compute_roles

    t = np.arange(60_000) * 0.1
    C = 0.5 + 0.45 * np.sign(np.sin(2 * np.pi * t / 1.2))
    res = compute_roles(t, C, RoleParams(t_step=0.1, t_horizon=0.3, hysteresis=0.0, min_dwell=0.0))
    assert len(res.change_time) > 9000
    fig, axes = plot_roles(res, phi=C[:, None], components=["a"], C=C)
    for ax in fig.axes:
        changes = [c for c in ax.collections if str(c.get_gid()).startswith("change-")]
        assert len(changes) <= 2 and all(len(c.get_segments()) <= MAX_CHANGE_LINES for c in changes)
        assert all(len(ln.get_xdata()) <= MAX_LINE_POINTS for ln in ax.get_lines())
    omega = [ln for ln in axes[0].get_lines() if ln.get_gid() == "omega"][0]
    assert np.nanmax(omega.get_ydata()) == np.nanmax(res.omega)  # extremes are kept
    assert np.nanmin(omega.get_ydata()) == np.nanmin(res.omega)
    import matplotlib.pyplot as plt

    plt.close(fig)


# --------------------------------------------------------------------------- item 14: batch on SIGTERM, via the command
SLOW_CLI = """
import sys, time
from robconf import batch

def slow(job):
    time.sleep(60)

batch._run_steps = slow
sys.argv = ["robconf", *sys.argv[1:]]
from robconf_cli.main import main
main()
"""


def test_batch_command_on_sigterm_exits_143_cleanly_and_a_later_run_removes_stale_work(tmp_path):
    from test_batch import make_logs, read_summary, sigterm_once_two_workers_run

    make_logs(tmp_path / "logs", 3)
    out = tmp_path / "results"
    stale = out / "S0" / f".robconf-batch-{_dead_pid()}-session0"  # left by an earlier killed run
    stale.mkdir(parents=True)
    (stale / "step0.h5").write_bytes(b"partial")
    (tmp_path / "pipe.yaml").write_text("steps:\n  - score\n")
    (tmp_path / "slow.py").write_text(SLOW_CLI)
    code, err, alive = sigterm_once_two_workers_run(
        [sys.executable, str(tmp_path / "slow.py"), "batch", str(tmp_path / "pipe.yaml"), str(tmp_path / "logs"),
         "-o", str(out), "--jobs", "2"])
    assert code == 143
    assert err.startswith("error: interrupted by SIGTERM"), err
    assert "resource_tracker" not in err and "Traceback" not in err and "leaked" not in err
    assert not alive  # no orphaned worker goes on writing
    assert [r["status"] for r in read_summary(out / "summary.csv")] == ["interrupted"] * 3
    assert not list(out.rglob(".robconf-batch-*"))  # the stale folder of the earlier run too


# --------------------------------------------------------------------------- item 10: a model that does not fit its sensor
def test_a_model_pipeline_of_the_wrong_shape_is_a_model_error():
    from sklearn.linear_model import LogisticRegression
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    from robconf.exceptions import ModelError
    from robconf.orientation.model import _probe

    rng = np.random.default_rng(0)
    pipe = make_pipeline(StandardScaler(), LogisticRegression()).fit(rng.random((20, 5)), [0, 1] * 10)
    with pytest.raises(ModelError, match=r"model pipeline does not fit its 8x16 sensor \(ValueError: ") as info:
        _probe(pipe, (8, 16), "m.h5:/orientation_model/pipeline")
    assert info.value.exit_code == 3
    fitting = make_pipeline(StandardScaler(), LogisticRegression()).fit(rng.random((20, 128)), [0, 1] * 10)
    _probe(fitting, (8, 16), "m.h5:/orientation_model/pipeline")  # one frame of its sensor predicts
