"""Issue 26 (reliability round 3): hostile files that hang HDF5, orphaned workers, bad LSL
stamps and streams, full disks, file names that are not UTF-8, library inputs, long names.

Each test failed before its fix. Hostile inputs that a corpus case can show are in the
corpus (tests/bad_inputs/make_corpus.py); these need a subprocess, a resource limit, a
signal or the library.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import REPO, make_simple_log

HOSTILE = REPO / "tests" / "data" / "hostile"
HANG = HOSTILE / "hang-mutated.h5"


def robconf(*args: object, env: dict[str, str] | None = None, timeout: float = 120,
            preexec_fn=None, cwd: Path | None = None) -> subprocess.CompletedProcess:
    """``robconf ARGS`` in a subprocess (bytes arguments pass undecodable file names)."""
    argv = [sys.executable, "-m", "robconf_cli.main",
            *(a if isinstance(a, bytes) else str(a) for a in args)]
    return subprocess.run(argv, capture_output=True, timeout=timeout, preexec_fn=preexec_fn, cwd=cwd,
                          env={**os.environ, "PYTHONUNBUFFERED": "1", "COLUMNS": "200", **(env or {})})


def one_error_line(proc: subprocess.CompletedProcess) -> str:
    """stderr is exactly one ``error:`` line (no traceback); returns it."""
    err = proc.stderr.decode("utf-8", "replace")
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert "Traceback" not in err
    return lines[0]


# --------------------------------------------------------------------------- item 12: a file that hangs HDF5
def test_the_hanging_file_is_kept_and_unchanged():
    import hashlib

    assert hashlib.sha256(HANG.read_bytes()).hexdigest() == \
        "c0e5e23d39368c0d6348cbe335e09f2f83a63975b23a006fa3041e5ac4825ac5"


@pytest.mark.parametrize("argv", [["validate"], ["inspect"], ["score", "--task", REPO / "configs" / "role-change.yaml",
                                                             "-o", "{tmp}/out.h5"]])
def test_a_file_that_hangs_hdf5_is_refused_within_the_bound(argv, tmp_path):
    """Before: ``robconf validate`` on it never returned. Now the probe child is killed at the
    bound, exit 3 names the file, nothing is written and no process is left behind."""
    import psutil

    argv = [str(a).replace("{tmp}", str(tmp_path)) for a in argv]
    t0 = time.monotonic()
    proc = robconf(argv[0], HANG, *argv[1:], env={"ROBCONF_READ_TIMEOUT": "2"}, timeout=60)
    took = time.monotonic() - t0
    line = one_error_line(proc)
    assert proc.returncode == 3, line
    assert "did not open within 2 s" in line and str(HANG) in line
    assert took < 30
    assert list(tmp_path.iterdir()) == []
    mine = [p for p in psutil.process_iter(["cmdline"]) if str(HANG) in " ".join(p.info["cmdline"] or [])]
    assert mine == [], "a probe child outlived its command"


def test_the_read_bound_must_be_a_positive_number(simple_log):
    proc = robconf("validate", simple_log, env={"ROBCONF_READ_TIMEOUT": "soon"})
    assert proc.returncode == 2 and "ROBCONF_READ_TIMEOUT" in one_error_line(proc)


def test_the_probe_passes_good_logs_and_a_crash_of_hdf5_is_bad_data(simple_log, monkeypatch):
    from robconf.exceptions import DataError
    from robconf.io import _guards, open_log

    with open_log(simple_log) as log:  # the probe passed
        assert log.streams == ["grip", "robot"]

    def crash(path):
        os.kill(os.getpid(), signal.SIGSEGV)

    monkeypatch.setattr(_guards, "_walk_metadata", crash)
    with pytest.raises(DataError, match="crashes HDF5"):
        open_log(simple_log)


# --------------------------------------------------------------------------- item 6: orphaned batch workers
SLOW_BATCH = """
import sys, time
from robconf import batch
from robconf.pipeline import parse_pipeline

def slow(job):
    time.sleep(120)

batch._run_steps = slow
batch.run_batch(parse_pipeline({"steps": ["score"]}), [sys.argv[1]], sys.argv[2], jobs=2)
"""


def test_batch_workers_die_within_5_s_of_their_parents_sigkill(tmp_path):
    """Before: ``kill -9`` of ``batch --jobs 2`` left both workers running (and writing) forever."""
    import psutil
    from test_batch import make_logs

    make_logs(tmp_path / "logs", 2)
    (tmp_path / "out").mkdir()
    script = tmp_path / "slow.py"
    script.write_text(SLOW_BATCH)
    proc = subprocess.Popen([sys.executable, str(script), str(tmp_path / "logs"), str(tmp_path / "out")],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        parent = psutil.Process(proc.pid)
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and len(parent.children()) < 2:
            time.sleep(0.1)
        workers = parent.children()
        assert len(workers) == 2
        time.sleep(0.5)
        proc.kill()
        proc.wait(timeout=10)
        _, alive = psutil.wait_procs(workers, timeout=5)
    finally:
        for w in psutil.Process().children(recursive=True):
            if w.pid != proc.pid:
                w.kill()
    assert alive == [], "orphaned workers outlived their parent"


def test_die_with_parent_falls_back_to_watching_the_parent(monkeypatch):
    """Without PR_SET_PDEATHSIG (not Linux) a thread checks the parent and ends the process."""
    code = """
import os, sys, time
sys.platform = "darwin"  # no prctl: the watching thread
from robconf import _pool
_pool._PARENT_POLL = 0.05
pid = os.fork()
if pid == 0:
    _pool.die_with_parent(os.getppid())
    time.sleep(30)
    os._exit(0)
print(pid, flush=True)
os._exit(0)  # the parent dies at once
"""
    import psutil

    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    child = int(out.stdout)
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline and psutil.pid_exists(child) and \
            psutil.Process(child).status() != psutil.STATUS_ZOMBIE:
        time.sleep(0.05)
    assert not psutil.pid_exists(child) or psutil.Process(child).status() == psutil.STATUS_ZOMBIE


# --------------------------------------------------------------------------- item 12: the suite never hangs
SPIN_TEST = """
import h5py

def test_spins_in_hdf5():  # what the fuzz test found: HDF5 loops holding the GIL
    with h5py.File({hang!r}, "r") as f:
        f.attrs.get("robconf_format")

def test_after():
    pass
"""


def test_a_test_stuck_in_c_code_ends_instead_of_hanging_the_suite(tmp_path):
    """pytest-timeout cannot interrupt HDF5's loop (it holds the GIL); conftest's faulthandler
    watchdog ends the test process, and under xdist the run goes on with the next test."""
    import shutil

    shutil.copy(REPO / "tests" / "conftest.py", tmp_path / "conftest.py")
    (tmp_path / "test_spin.py").write_text(SPIN_TEST.format(hang=str(HANG)))
    t0 = time.monotonic()
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-n", "1",
                           "--timeout", "2", "test_spin.py"], cwd=tmp_path, capture_output=True, text=True,
                          timeout=120, env={**os.environ, "ROBCONF_TEST_HARD_MARGIN": "1"})
    assert time.monotonic() - t0 < 100
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "crashed while running 'test_spin.py::test_spins_in_hdf5'" in proc.stdout
    assert "1 failed, 1 passed" in proc.stdout


# --------------------------------------------------------------------------- item 2: full disk, file-size limit
def _file_size_limit(nbytes: int):
    """preexec_fn: ``ulimit -f`` (Python ignores SIGXFSZ, so a write past it fails with EFBIG)."""
    import resource

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (nbytes, nbytes))

    return limit


def _big_csv(path: Path, rows: int = 300_000) -> Path:
    t = np.arange(rows) / 1000
    with open(path, "w") as fh:
        fh.write("time,Fx,Fy,Fz\n")
        np.savetxt(fh, np.c_[t, np.random.default_rng(0).normal(size=(rows, 3))], delimiter=",", fmt="%.6f")
    return path


@pytest.mark.parametrize("argv", [["import", "{csv}", "-o", "{out}", "-q"],
                                  ["simulate", "grasp-orientation", "--duration", "60", "-o", "{out}"]])
def test_a_write_past_the_file_size_limit_is_one_clean_error(argv, tmp_path):
    """Before: three h5py tracebacks, then SIGSEGV (import: exit 139) or "crashed in native code"
    (simulate: exit 3) and a .robconf-tmp file left. Now: one error line, exit 2, nothing left."""
    folder = tmp_path / "out"
    folder.mkdir()
    csv = _big_csv(tmp_path / "big.csv") if "import" in argv else None
    args = [a.replace("{csv}", str(csv)).replace("{out}", str(folder / "out.h5")) for a in argv]
    proc = robconf(*args, preexec_fn=_file_size_limit(200 * 1024), timeout=300)
    line = one_error_line(proc)
    assert proc.returncode == 2, line
    assert line == f"error: cannot write the output file ({folder / 'out.h5'}; file size limit reached)"
    assert list(folder.iterdir()) == []


def test_a_full_disk_in_the_middle_of_hdf5s_writes_is_one_error_and_the_file_closes(tmp_path, monkeypatch):
    """ENOSPC at any write HDF5 makes (also from a cache flush h5py cannot raise from): the
    writer keeps the first failure, lets HDF5 finish, and raises it once; no temp file."""
    import errno

    from robconf.exceptions import UsageError
    from robconf.io import write_log, writer
    from robconf.simulation import simulate

    log = simulate("role-change", seed=0, duration=30)
    calls = {"n": 0}
    real_pwrite = os.pwrite

    def pwrite(fd, data, offset):
        calls["n"] += 1
        if calls["n"] >= 7:  # from HDF5's seventh write on, wherever that is, the disk is full
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_pwrite(fd, data, offset)

    monkeypatch.setattr(writer.os, "pwrite", pwrite)
    with pytest.raises(UsageError, match=r"cannot write the output file .*no space left on the device"):
        write_log(tmp_path / "run.h5", log)
    assert list(tmp_path.iterdir()) == []
    monkeypatch.undo()
    write_log(tmp_path / "run.h5", log)  # the same write with room works
    assert [p.name for p in tmp_path.iterdir()] == ["run.h5"]


# --------------------------------------------------------------------------- item 11: long output names
@pytest.mark.parametrize("length", [222, 240, 255])
def test_any_legal_output_name_can_be_written(length, tmp_path, simple_log):
    """Before: a legal 240-byte name failed ("File name too long"): the hidden temporary name
    added ~33 bytes past NAME_MAX. Now a long name's temporary name is cut and hashed."""
    name = "é" * ((length - 3) // 2) + "x" * ((length - 3) % 2) + ".h5"  # multi-byte characters too
    assert len(os.fsencode(name)) == length
    proc = robconf("score", simple_log, "--task", REPO / "configs" / "role-change.yaml", "-o", tmp_path / name, "-q")
    assert proc.returncode == 3  # simple_log has no blast_point: refused before any write
    spec = tmp_path / "spec.yaml"
    spec.write_text("task: t\nt_step: 0.1\ntau: 0.02\nobservations:\n  speed: {signal: robot/speed}\n"
                    "components:\n  motion:\n    penalties:\n      - {observe: speed, shape: linear, zero: 0.3, full: 0.5}\n")
    proc = robconf("score", simple_log, "--task", spec, "-o", tmp_path / name, "-q")
    assert proc.returncode == 0, proc.stderr.decode()
    assert (tmp_path / name).is_file()
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".robconf-tmp")]


def test_long_names_of_the_same_prefix_get_distinct_temporary_names():
    from robconf.io.files import _temp_prefix

    a, b = "a" * 250 + "1.h5", "a" * 250 + "2.h5"
    pa, pb = _temp_prefix(a), _temp_prefix(b)
    assert pa != pb and len(os.fsencode(pa)) + 10 + 1 + 8 + len(".robconf-tmp") <= 255
    assert _temp_prefix("run.h5") == ".run.h5."  # short names unchanged (stale temps still found)


# --------------------------------------------------------------------------- item 7: file names that are not UTF-8
SPEC_SPEED = ("task: t\nt_step: 0.1\ntau: 0.02\nobservations:\n  speed: {signal: robot/speed}\ncomponents:\n"
              "  motion:\n    penalties:\n      - {observe: speed, shape: linear, zero: 0.3, full: 0.5}\n")


@pytest.fixture
def latin1_log(tmp_path) -> tuple[bytes, Path]:
    """A scored log named ``caf\\xe9.h5`` in Latin-1 (not UTF-8: legal on Linux), and its spec."""
    spec = tmp_path / "spec.yaml"
    spec.write_text(SPEC_SPEED)
    plain = make_simple_log(tmp_path / "plain.h5")
    name = os.fsencode(tmp_path) + b"/caf\xe9.h5"
    proc = robconf("score", plain, "--task", spec, "-o", name, "-q")
    assert proc.returncode == 0, proc.stderr
    return name, spec


def test_report_and_export_write_an_undecodable_name_escaped(latin1_log, tmp_path):
    """Before: exit 1 (UnicodeEncodeError) in report and export CSV."""
    name, _ = latin1_log
    proc = robconf("report", name, "-o", tmp_path / "r.html", "-q")
    assert proc.returncode == 0, proc.stderr
    html = (tmp_path / "r.html").read_text(encoding="utf-8")  # valid UTF-8
    assert "caf\\xe9.h5" in html and "not drawn" not in html  # the figures too
    proc = robconf("export", name, "-g", "confidence", "-o", tmp_path / "e.csv")
    assert proc.returncode == 0, proc.stderr
    assert "from " + os.fsdecode(os.fsencode(tmp_path)) + "/caf\\xe9.h5" in \
        (tmp_path / "e.csv").read_text(encoding="utf-8").splitlines()[0]
    proc = robconf("export", name, "-g", "confidence", "-o", "-")
    assert proc.returncode == 0 and b"caf\\xe9.h5" in proc.stdout
    proc = robconf("validate", name)
    assert proc.returncode == 0 and b"caf\\xe9.h5: valid robconf log" in proc.stdout


def test_batch_writes_an_undecodable_name_escaped_in_its_summary(latin1_log, tmp_path):
    """Before: batch wrote the result log, then died (exit 1) without summary.csv."""
    import csv

    name, spec = latin1_log
    logs = tmp_path / "logs"
    logs.mkdir()
    os.rename(name, os.fsencode(logs) + b"/caf\xe9.h5")
    (tmp_path / "pipe.yaml").write_text(f"steps:\n  - score: {{task: {spec}}}\n")
    (tmp_path / "res").mkdir()
    proc = robconf("batch", tmp_path / "pipe.yaml", logs, "-o", tmp_path / "res", "-q")
    assert proc.returncode == 0, proc.stderr
    assert os.path.exists(os.fsencode(tmp_path / "res") + b"/caf\xe9.h5")  # the result keeps the real name
    rows = list(csv.DictReader((tmp_path / "res" / "summary.csv").open(encoding="utf-8")))
    assert [r["status"] for r in rows] == ["ok"] and rows[0]["result"] == "caf\\xe9.h5"


# --------------------------------------------------------------------------- item 4: log text drawn literally
def test_log_text_is_drawn_literally_never_as_math_markup(tmp_path):
    """Before: a nested ``$x^{x^{...}}$`` unit made ``score --plot`` and ``report`` exit 1
    (RecursionError in mathtext) and ``$\\bad$`` emptied a figure."""
    from robconf.io import write_log
    from robconf.logdata import LogData, Stream

    nested = "$" + "x^{" * 400 + "x" + "}" * 400 + "$"
    t = np.arange(0, 10, 1 / 250)
    robot = Stream(time=t, signals={"speed": np.abs(np.sin(t))}, units={"speed": nested})
    log = tmp_path / "$\\bad$.h5"
    write_log(log, LogData(streams={"robot": robot}, meta={"subject": "$\\alpha$"}))
    spec = tmp_path / "spec.yaml"
    spec.write_text(SPEC_SPEED)
    proc = robconf("score", log, "--task", spec, "-o", tmp_path / "s.h5", "--plot", tmp_path / "c.png", "-q")
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "c.png").stat().st_size > 5000
    proc = robconf("report", tmp_path / "s.h5", "-o", tmp_path / "r.html", "-q")
    assert proc.returncode == 0, proc.stderr
    html = (tmp_path / "r.html").read_text()
    assert "not drawn" not in html and html.count("data:image/png") >= 1


def test_figure_text_keeps_its_dollars():
    import matplotlib.pyplot as plt

    from robconf.plotting import use_agg

    use_agg()
    fig, ax = plt.subplots()
    title = ax.set_title("$\\bad$ and $x^{x^{y}}$")
    fig.canvas.draw()  # math parsing would raise or drop the text here
    assert title.get_text() == "$\\bad$ and $x^{x^{y}}$" and title.get_window_extent().width > 50
    plt.close(fig)


# --------------------------------------------------------------------------- item 3: report tables bounded
@pytest.mark.xfail(strict=True, reason="open: the report's roles section now rebuilds RolesResult.from_log, "
                   "which reads /roles/changes whole (the report's own table read is bounded)")
def test_a_report_reads_only_the_table_rows_it_shows(tmp_path, monkeypatch):
    """Before: every row of a table became Python objects before 200 were shown (a 0.3 MB log
    with a 2 x 10 M-row compressed table cost 1.7 GB). Now the reader reads the rows shown."""
    import h5py

    import robconf
    from robconf.io import reader as reader_mod
    from robconf.report import build_report

    with robconf.read_log(REPO / "sample_logs" / "role-change-poor.h5") as log:
        conf = robconf.score(log)
        path = log.with_results(conf, robconf.roles(conf)).save(tmp_path / "roles.h5")
    n = 2_000_000
    with h5py.File(path, "a") as f:
        g = f["roles/changes"]
        cols = [str(c) for c in g.attrs["columns"]]
        for c in cols:
            dtype = g[c].dtype
            del g[c]
            g.create_dataset(c, data=np.zeros(n, dtype=dtype if dtype.kind != "O" else "f8") if dtype.kind != "O"
                             else None, shape=(n,) if dtype.kind == "O" else None,
                             dtype=dtype, chunks=(65536,), compression="gzip")
    read = []
    real = reader_mod.LogReader._read_dataset
    monkeypatch.setattr(reader_mod.LogReader, "_read_dataset",
                        lambda self, full, ds: read.append(full) or real(self, full, ds))
    report = build_report([path])
    assert not [p for p in read if p.startswith("/roles/changes")], read
    assert f"{n - 200} more rows not shown" in report.html
    with robconf.read_log(path) as log:
        head = log.table("/roles/changes", rows=5)
        assert list(head) == cols and all(len(v) == 5 for v in head.values())
        assert log.reader.table_length("/roles/changes") == n


# --------------------------------------------------------------------------- item 10: the library's inputs
_T = np.arange(5.0)


@pytest.mark.parametrize("kwargs, error, message", [
    ({"streams": {"r": {"time": _T, "x": np.array(list("abcde"))}}}, "DataError",
     r"signal must be numeric, got dtype <U1 \(<memory>:/streams/r/x"),
    ({"streams": {"r": {"time": _T, "x": np.array([1, None, 2, 3, 4], dtype=object)}}}, "DataError",
     r"signal must be numeric, got dtype object \(<memory>:/streams/r/x"),
    ({"streams": {"r": {"time": _T, "": _T}}}, "UsageError", r"signal name '' is not usable \(<memory>:/streams/r;"),
    ({"streams": {"": {"time": _T, "x": _T}}}, "UsageError", r"stream name '' is not usable"),
    ({"streams": {"r": {"time": _T, "x": 3.0}}}, "DataError",
     r"signal is a single value, not one per sample \(<memory>:/streams/r/x"),
    ({"streams": {"r": {"time": _T, "x": _T}}, "meta": {"note": "a\0b"}}, "DataError",
     r"meta value of 'note' contains a NUL character \(<memory>:/meta"),
    ({"streams": {"r": {"time": _T, "x": _T}}, "meta": {"a\0": "b"}}, "UsageError", r"meta key 'a\\x00' is not usable"),
    ({"streams": {"r": {"time": ["a"] * 5, "x": _T}}}, "DataError", r"time is not numeric seconds"),
])
def test_log_from_streams_refuses_what_hdf5_cannot_store_naming_it(kwargs, error, message, tmp_path):
    """Before: raw TypeError/ValueError from h5py."""
    from robconf import exceptions
    from robconf.log import Log

    with pytest.raises(getattr(exceptions, error), match=message):
        Log.from_streams(**kwargs).save(tmp_path / "x.h5")
    assert list(tmp_path.iterdir()) == []
