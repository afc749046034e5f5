"""robconf batch: pipelines over many logs, resumption, failures, the Dask path."""

from __future__ import annotations

import csv
import os
import time
from pathlib import Path

import numpy as np
import pytest

from robconf.batch import expand_logs, load_pipeline, parse_pipeline, run_batch
from robconf.exceptions import SpecError, UsageError
from robconf.pipeline import build_step

REPO = Path(__file__).resolve().parents[1]
TASK = REPO / "configs" / "role-change.yaml"


def make_logs(root: Path, n: int, duration: float = 20.0) -> list[Path]:
    """Small role-change logs in a two-level tree: root/S<i>/session<i>.h5."""
    from robconf.io import write_log
    from robconf.simulation import simulate

    paths = []
    for i in range(n):
        log = simulate("role-change", seed=i, duration=duration, rate=25.0, operator="poor" if i % 2 else "normal")
        log.meta.update(subject=f"S{i}", session=f"session{i}")
        path = root / f"S{i}" / f"session{i}.h5"
        path.parent.mkdir(parents=True, exist_ok=True)
        write_log(path, log)
        paths.append(path)
    return paths


def write_pipeline(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


@pytest.fixture
def tree(tmp_path):
    logs = make_logs(tmp_path / "logs", 2)
    out = tmp_path / "results"
    out.mkdir()
    pipe = write_pipeline(tmp_path / "pipe.yaml", f"steps:\n  - score: {{task: {TASK}}}\n  - roles: {{risk: moderate}}\n")
    return tmp_path, logs, out, pipe


def read_summary(path: Path) -> list[dict[str, str]]:
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def read_groups(path: Path) -> dict[str, np.ndarray]:
    from robconf.io import open_log

    with open_log(path) as reader:
        conf = reader.read_group("/confidence").datasets
        roles = reader.read_group("/roles").datasets
    return {"C": conf["C"], "phi": conf["phi"], "omega": roles["omega"], "leader": roles["leader"]}


# --------------------------------------------------------------------------- pipeline file
def test_pipeline_forms_and_steps(tmp_path):
    pipe = parse_pipeline({"name": "x", "steps": ["score", {"roles": {"risk": "high", "min-dwell": 0.5, "plot": True}}]},
                          base=str(tmp_path))
    assert [s.name for s in pipe.steps] == ["score", "roles"] and pipe.final_group == "/roles"
    assert pipe.steps[1].plot == "png"
    step = build_step(pipe.steps[1], pipe.base)
    assert type(step).__name__ == "Roles" and step.risk == "high" and step.min_dwell == 0.5
    spec_file = tmp_path / "t.yaml"
    spec_file.write_text(TASK.read_text())
    pipe = parse_pipeline({"steps": [{"score": {"task": "t.yaml"}}]}, base=str(tmp_path))
    assert build_step(pipe.steps[0], pipe.base).task == str(tmp_path / "t.yaml")  # relative to the pipeline file
    assert pipe.input_files() == [tmp_path / "t.yaml"]


@pytest.mark.parametrize(
    ("doc", "where", "what"),
    [
        ({"steps": ["score"], "jobs": 2}, "p.yaml:jobs", "unknown key"),
        ({"steps": ["scor"]}, "p.yaml:steps[0]", "unknown step 'scor'"),
        ({"steps": []}, "p.yaml:steps", "at least one step"),
        ({"steps": "score"}, "p.yaml:steps", "must be a list"),
        ({"steps": ["score", "import"]}, "p.yaml:steps", "import can only be the first step"),
        ({"steps": [{"score": {"output": "x.h5"}}]}, "p.yaml:steps[0].score.output", "set by robconf batch"),
        ({"steps": [{"score": {"task": "missing.yaml"}}]}, "p.yaml:steps[0].score.task", "file not found"),
        ({"steps": [{"roles": {"omega_max": {"a": 1}}}]}, "p.yaml:steps[0].roles.omega_max", "scalar"),
        ({"steps": [{"roles": {"plot": "gif"}}]}, "p.yaml:steps[0].plot", "png, svg or pdf"),
        ({"steps": ["score"], "timeout": -1}, "p.yaml:timeout", "positive"),
        ({"steps": [{"roles": {"c_thresh": 2}}]}, "p.yaml:steps[0].roles.c_thresh", "c_thresh must be a number in (0, 1)"),
        ({"steps": [{"roles": {"risk": "extreme"}}]}, "p.yaml:steps[0].roles.risk", "risk must be one of"),
        ({"steps": ["score", {"roles": {"sweep": ["c_thresh=0.2:0.8:0.1"]}}]}, "p.yaml:steps[1].roles.sweep",
         "a sweep is not run inside a batch pipeline"),
        ({"steps": [{"detect-reactions": {"k": -1}}]}, "p.yaml:steps[0].detect-reactions.k", "k must be"),
        ([1, 2], "p.yaml", "mapping"),
    ],
)
def test_pipeline_errors_name_the_place(tmp_path, doc, where, what):
    with pytest.raises(SpecError) as info:
        parse_pipeline(doc, where="p.yaml", base=str(tmp_path))
    assert info.value.where.startswith(where) and what in info.value.what


def test_expand_logs(tmp_path):
    logs = tmp_path / "logs"
    for rel in ("a.h5", "S1/b.h5", "S1/deep/c.h5", "S2/d.h5", "S2/notes.txt"):
        (logs / rel).parent.mkdir(parents=True, exist_ok=True)
        (logs / rel).write_bytes(b"x")
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "old.h5").write_bytes(b"x")
    got = expand_logs([str(logs / "**" / "*.h5")])
    assert [r.as_posix() for _, r in got] == ["S1/b.h5", "S1/deep/c.h5", "S2/d.h5", "a.h5"]
    assert [r.as_posix() for _, r in expand_logs([str(logs / "S1")])] == ["b.h5", "deep/c.h5"]
    assert [r.as_posix() for _, r in expand_logs([str(logs / "S2" / "d.h5"), str(logs / "S*" / "d.h5")])] == ["d.h5"]
    # the results folder is never an input, even when a pattern covers it
    assert all("out" not in str(p) for p, _ in expand_logs([str(tmp_path / "**" / "*.h5")], exclude=tmp_path / "out"))
    with pytest.raises(UsageError, match="no log matches"):
        expand_logs([str(logs / "**" / "*.mat")])
    with pytest.raises(UsageError, match="does not exist"):
        expand_logs([str(logs / "nope.h5")])
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "b.h5").write_bytes(b"x")
    with pytest.raises(UsageError, match="same result"):
        expand_logs([str(logs / "S1" / "b.h5"), str(tmp_path / "other" / "b.h5")])


def test_cli_bad_usage_writes_nothing(cli, tree):
    tmp_path, logs, out, pipe = tree
    bad_option = write_pipeline(tmp_path / "bad.yaml", f"steps:\n  - score: {{task: {TASK}, tsk: 1}}\n")
    flag = write_pipeline(tmp_path / "flag.yaml", "steps:\n  - score: {in-place: true}\n")
    before = {p: p.read_bytes() for p in logs}
    cases = [
        ([str(bad_option), str(logs[0]), "-o", str(out)], "unknown option (", "steps[0].score.tsk"),
        ([str(flag), str(logs[0]), "-o", str(out)], "set by robconf batch", "in-place"),
        ([str(pipe), str(logs[0]), "-o", str(tmp_path / "missing")], "output folder does not exist", ""),
        ([str(pipe), str(tmp_path / "nothing" / "*.h5"), "-o", str(out)], "no log matches", ""),
        ([str(pipe), str(logs[0]), "-o", str(out), "--jobs", "0"], "jobs must be", ""),
        ([str(pipe), str(logs[0]), "-o", str(out), "--scheduler", "localhost:8786"], "bad scheduler address", ""),
        ([str(pipe), str(logs[0]), "-o", str(out), "--scheduler", "tcp://127.0.0.1:9", "-j", "2"], "exclude each other", ""),
        ([str(tmp_path / "nope.yaml"), str(logs[0]), "-o", str(out)], "pipeline file does not exist", ""),
    ]
    for args, what, where in cases:
        result = cli("batch", *args)
        lines = result.stderr.strip().splitlines()
        assert result.exit_code == 2, (args, result.stderr)
        assert len(lines) == 1 and lines[0].startswith("error: ") and what in lines[0] and where in lines[0]
        assert "Traceback" not in result.output
    assert list(out.iterdir()) == []
    assert {p: p.read_bytes() for p in logs} == before
    (tmp_path / "yaml.yaml").write_text("steps: [score\n")
    result = cli("batch", str(tmp_path / "yaml.yaml"), str(logs[0]), "-o", str(out))
    assert result.exit_code == 2 and "not valid YAML" in result.stderr


# --------------------------------------------------------------------------- running
def test_results_summary_and_resumption(cli, tree):
    from robconf.batch import is_complete, plan_jobs

    tmp_path, logs, out, _ = tree
    task = tmp_path / "specs" / "task.yaml"
    task.parent.mkdir()
    task.write_bytes(TASK.read_bytes())
    pipe = write_pipeline(tmp_path / "score.yaml", "steps:\n  - score: {task: specs/task.yaml}\n")  # relative to it
    result = cli("batch", str(pipe), str(tmp_path / "logs" / "**" / "*.h5"), "-o", str(out), "--quiet")
    assert result.exit_code == 0, result.stderr
    results = [out / "S0" / "session0.h5", out / "S1" / "session1.h5"]
    rows = read_summary(out / "summary.csv")
    assert [r["result"] for r in rows] == ["S0/session0.h5", "S1/session1.h5"]
    assert [r["status"] for r in rows] == ["ok", "ok"]
    assert [r["subject"] for r in rows] == ["S0", "S1"] and rows[1]["session"] == "session1"
    from robconf.io import open_log

    for row, path in zip(rows, results):  # the summary's figures are those of the result files
        with open_log(path) as reader:
            C = reader.read_group("/confidence").datasets["C"]
        assert float(row["C_mean"]) == pytest.approx(C.mean(), rel=1e-5)
        assert float(row["C_min"]) == pytest.approx(C.min(), rel=1e-5)
    stamps = {p: p.stat().st_mtime_ns for p in results}

    # second run: nothing to do, nothing rewritten
    result = cli("batch", str(pipe), str(tmp_path / "logs"), "-o", str(out), "--json")
    assert result.exit_code == 0
    assert [r["status"] for r in read_summary(out / "summary.csv")] == ["skipped", "skipped"]
    assert {p: p.stat().st_mtime_ns for p in results} == stamps

    # a result older than its log, a truncated result: both redone
    past = time.time() - 1000
    os.utime(results[0], (past, past))
    results[1].write_bytes(results[1].read_bytes()[:4000])
    cli("batch", str(pipe), str(tmp_path / "logs"), "-o", str(out), "--quiet")
    assert [r["status"] for r in read_summary(out / "summary.csv")] == ["ok", "ok"]
    # a newer file without the final step's group (here: the input itself) is redone
    results[1].write_bytes(logs[1].read_bytes())
    cli("batch", str(pipe), str(tmp_path / "logs"), "-o", str(out), "--quiet")
    assert [r["status"] for r in read_summary(out / "summary.csv")] == ["skipped", "ok"]
    # the pipeline file and the files its options name are inputs too
    jobs = plan_jobs(load_pipeline(pipe), expand_logs([str(tmp_path / "logs")]), out)
    assert all(is_complete(j) for j in jobs)
    os.utime(pipe)
    assert not any(is_complete(j) for j in jobs)
    os.utime(pipe, (past, past))
    os.utime(task)
    assert not any(is_complete(j) for j in jobs)
    # --force redoes complete results
    result = cli("batch", str(pipe), str(tmp_path / "logs"), "-o", str(out), "--quiet", "--force")
    assert [r["status"] for r in read_summary(out / "summary.csv")] == ["ok", "ok"]
    assert not [p for p in out.rglob(".robconf-batch-*")]  # no work folders left behind


def test_failing_logs_do_not_stop_the_others(cli, tmp_path):
    logs = make_logs(tmp_path / "logs", 2)
    (tmp_path / "logs" / "broken.h5").write_bytes(b"not an hdf5 file at all")
    from robconf.io import write_log
    from robconf.logdata import LogData, Stream

    t = np.arange(0, 5, 0.01)
    write_log(tmp_path / "logs" / "other.h5", LogData(streams={"robot": Stream(t, {"speed": np.ones_like(t)})},
                                                       meta={"subject": "S9"}))
    out = tmp_path / "results"
    out.mkdir()
    pipe = write_pipeline(tmp_path / "pipe.yaml", f"steps:\n  - score: {{task: {TASK}}}\n  - roles\n")
    result = cli("batch", str(pipe), str(tmp_path / "logs" / "**" / "*.h5"), "-o", str(out), "--jobs", "2")
    assert result.exit_code == 3
    err = result.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: 2 of 4 logs failed")
    rows = {r["result"]: r for r in read_summary(out / "summary.csv")}
    assert rows["S0/session0.h5"]["status"] == rows["S1/session1.h5"]["status"] == "ok"
    assert rows["broken.h5"]["status"] == "failed" and rows["broken.h5"]["error"].startswith("score: ")
    assert "not an HDF5 file" in rows["broken.h5"]["error"] and "\n" not in rows["broken.h5"]["error"]
    assert rows["other.h5"]["status"] == "failed" and "blast_point" in rows["other.h5"]["error"]
    assert rows["other.h5"]["subject"] == "S9"
    assert (out / "S0" / "session0.h5").is_file() and not (out / "broken.h5").exists() and not (out / "other.h5").exists()
    assert "failed broken.h5" in result.stdout


def test_dask_cluster_gives_the_local_results(cli, tmp_path):
    import distributed  # a dependency of robconf (dask[distributed]): its absence is a failure, not a skip
    logs_dir = tmp_path / "logs"
    make_logs(logs_dir, 2)
    pipe = write_pipeline(tmp_path / "pipe.yaml", f"steps:\n  - score: {{task: {TASK}}}\n  - roles: {{c-thresh: 0.7}}\n")
    local, remote = tmp_path / "local", tmp_path / "dask"
    local.mkdir()
    remote.mkdir()
    pipeline = load_pipeline(pipe)
    run_batch(pipeline, [str(logs_dir)], local, jobs=1)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, protocol="tcp",
                                  dashboard_address=None) as cluster:
        assert cluster.scheduler_address.startswith("tcp://")
        result = cli("batch", str(pipe), str(logs_dir), "-o", str(remote), "--scheduler", cluster.scheduler_address,
                     "--json")
    assert result.exit_code == 0, result.stderr
    a, b = read_summary(local / "summary.csv"), read_summary(remote / "summary.csv")
    skip = {"seconds", "log"}
    assert [{k: v for k, v in r.items() if k not in skip} for r in a] == [{k: v for k, v in r.items() if k not in skip} for r in b]
    for row in a:
        ga, gb = read_groups(local / row["result"]), read_groups(remote / row["result"])
        for key in ga:
            np.testing.assert_array_equal(ga[key], gb[key])
        # role figures of the summary, from the result (leader held one 0.1 s step each)
        assert int(row["role_changes"]) == int(np.count_nonzero(np.diff(np.concatenate(([0], ga["leader"])))))
        assert float(row["robot_time_s"]) == pytest.approx(0.1 * np.count_nonzero(ga["leader"] == 1), abs=1e-6)
    assert any(int(r["role_changes"]) > 0 for r in a)


def test_summary_figures_of_a_result(tmp_path):
    """summarise_result on a hand-made result: mean/min C, changes, robot time, reactions per kind."""
    from robconf.batch import summarise_result, write_summary_csv
    from robconf.io import Provenance, open_log, write_log, write_result
    from robconf.logdata import LogData, Stream

    t = np.arange(0, 2, 0.01)
    write_log(tmp_path / "in.h5", LogData(streams={"robot": Stream(t, {"x": t})}, meta={"subject": "S3", "session": 2}))
    grid = np.arange(10) * 0.1
    C = np.array([1, 1, 0.8, 0.5, np.nan, 0.2, 0.4, 0.9, 1, 1])
    leader = np.array([0, 0, 0, 1, 1, 1, 0, 0, 1, 1], dtype=np.int8)
    with open_log(tmp_path / "in.h5") as reader, write_result(reader, tmp_path / "out.h5", provenance=Provenance()) as out:
        out.write_group("confidence", {"time": grid, "C": C})
        out.write_group("roles", {"time": grid, "leader": leader})
        out.write_table("roles/changes", {"time": np.array([0.3, 0.6, 0.8]), "to": np.array(["robot", "human", "robot"], dtype=object),
                                          "omega": np.array([-1.0, 2.0, -3.0])})
        out.write_table("reactions", {"onset": np.array([0.1, 0.5, 0.9]),
                                      "kind": np.array(["unexpected", "unknown", "unexpected"], dtype=object)})
    row = summarise_result(tmp_path / "out.h5")
    assert row["subject"] == "S3" and row["session"] == "2"
    assert row["C_mean"] == pytest.approx((1 + 1 + 0.8 + 0.5 + 0.2 + 0.4 + 0.9 + 1 + 1) / 9)
    assert row["C_min"] == pytest.approx(0.2)
    assert row["role_changes"] == 3
    assert row["robot_time_s"] == pytest.approx(0.5) and row["robot_time_frac"] == pytest.approx(0.5)
    assert (row["reactions_unexpected"], row["reactions_human_initiated"], row["reactions_unknown"]) == (2, 0, 1)
    write_summary_csv([{**row, "status": "ok", "log": "in.h5"}], tmp_path / "summary.csv")
    (back,) = read_summary(tmp_path / "summary.csv")
    assert back["reactions_unexpected"] == "2" and float(back["C_min"]) == pytest.approx(0.2) and back["error"] == ""


def test_batch_provenance_names_the_real_log_and_summary_has_evaluate_columns(tmp_path):
    """Every result group's provenance names the log given (never a work file of the batch), the
    figures are drawn from it, and a simulated log's summary row carries evaluate's counts."""
    import json

    from robconf.batch import parse_pipeline, run_batch
    from robconf.evaluation import evaluate
    from robconf.io import open_log, write_log
    from robconf.simulation import simulate

    logs = tmp_path / "logs"
    logs.mkdir()
    write_log(logs / "poor-3.h5", simulate("anbot-blasting", seed=3, operator="poor"))
    out = tmp_path / "out"
    out.mkdir()
    pipe = parse_pipeline({"steps": ["score", {"roles": {"plot": "png", "c_thresh": 0.75}}]}, base=str(tmp_path))
    result = run_batch(pipe, [str(logs)], out)
    assert result.counts["ok"] == 1, result.rows
    with open_log(out / "poor-3.h5") as reader:
        for group in ("/confidence", "/roles"):
            attrs = reader.read_group(group).attrs
            inputs = json.loads(attrs["inputs"])
            assert [Path(i["file"]).name for i in inputs] == ["poor-3.h5"], group
            assert ".robconf-batch" not in json.dumps({k: str(v) for k, v in attrs.items()})
    assert (out / "poor-3.roles.png").is_file()
    (row,) = read_summary(out / "summary.csv")
    ref = evaluate([out / "poor-3.h5"]).logs[0]
    for column in ("episodes", "caught", "missed", "false_takeovers"):
        assert row[column] == str(ref[column]), column
    assert int(row["episodes"]) == 4


# --------------------------------------------------------------------------- supervision
def _misbehave(job):
    """Stand-in for the steps of one log (forked workers inherit it): hang, crash, or run."""
    import signal as _signal

    from robconf import batch

    name = Path(job.log).stem
    if name == "session0":
        time.sleep(60)
    elif name == "session1":
        import faulthandler

        faulthandler.disable()  # pytest's dump of the deliberate crash is noise here
        os.kill(os.getpid(), _signal.SIGSEGV)
    else:
        batch._real_run_steps(job)


def test_a_hanging_or_crashing_log_fails_alone(tmp_path, monkeypatch):
    from robconf import batch

    logs = make_logs(tmp_path / "logs", 3)
    out = tmp_path / "results"
    out.mkdir()
    pipeline = parse_pipeline({"steps": [{"score": {"task": str(TASK)}}], "timeout": 3})
    monkeypatch.setattr(batch, "_real_run_steps", batch._run_steps, raising=False)
    monkeypatch.setattr(batch, "_run_steps", _misbehave)
    t0 = time.perf_counter()
    res = run_batch(pipeline, [str(tmp_path / "logs")], out, jobs=2)
    rows = {r["result"]: r for r in res.rows}
    assert rows["S0/session0.h5"]["status"] == "failed" and "timed out after 3 s" in rows["S0/session0.h5"]["error"]
    assert rows["S1/session1.h5"]["status"] == "failed" and "crashed (signal 11)" in rows["S1/session1.h5"]["error"]
    assert rows["S2/session2.h5"]["status"] == "ok" and (out / "S2" / "session2.h5").is_file()
    assert rows["S0/session0.h5"]["subject"] == "S0"  # the failed log's metadata still fills its row
    assert time.perf_counter() - t0 < 30
    assert not list(out.rglob(".robconf-batch-*"))
    assert len(logs) == 3


def test_stale_work_folders_of_dead_runs_are_removed(tmp_path):
    import subprocess
    import sys

    from robconf.batch import remove_stale_work

    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    stale = tmp_path / "S0" / f".robconf-batch-{int(dead.stdout)}-session0"
    live = tmp_path / f".robconf-batch-{os.getpid()}-session1"
    for folder in (stale, live):
        folder.mkdir(parents=True)
        (folder / "step0.h5").write_bytes(b"partial")
    assert remove_stale_work(tmp_path) == [stale]
    assert not stale.exists() and live.exists()


SLOW_BATCH = """
import sys, time
from robconf import batch
from robconf.pipeline import parse_pipeline

def slow(job):
    time.sleep(60)

batch._run_steps = slow
pipe = parse_pipeline({"steps": ["score"]})
batch.run_batch(pipe, [sys.argv[1]], sys.argv[2], jobs=2)
"""


def sigterm_once_two_workers_run(argv: list[str], timeout: float = 30) -> tuple[int, str, list]:
    """Start ``argv``, send SIGTERM once it runs two workers; its exit code, stderr and surviving workers."""
    import signal
    import subprocess

    import psutil

    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    parent = psutil.Process(proc.pid)
    deadline = time.time() + timeout
    while time.time() < deadline and len(parent.children()) < 2:
        time.sleep(0.1)
    workers = parent.children()
    assert len(workers) == 2
    time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=timeout)
    _, alive = psutil.wait_procs(workers, timeout=5)
    return proc.returncode, err, alive


def test_sigterm_stops_workers_cleans_up_and_writes_the_summary(tmp_path):
    import sys

    make_logs(tmp_path / "logs", 3)
    out = tmp_path / "results"
    out.mkdir()
    script = tmp_path / "slow.py"
    script.write_text(SLOW_BATCH)
    _, err, alive = sigterm_once_two_workers_run([sys.executable, str(script), str(tmp_path / "logs"), str(out)])
    assert "interrupted by SIGTERM" in err
    assert not alive  # no orphan goes on writing results
    rows = read_summary(out / "summary.csv")
    assert [r["status"] for r in rows] == ["interrupted"] * 3
    assert not list(out.rglob(".robconf-batch-*"))


def test_batch_command_exit_code_on_sigterm(tmp_path):
    from robconf.batch import BatchInterrupted

    assert BatchInterrupted(15, "s.csv").exit_code == 143 and BatchInterrupted(2, "s.csv").exit_code == 130
    assert str(BatchInterrupted(15, "out/summary.csv")).startswith("interrupted by SIGTERM (out/summary.csv;")
