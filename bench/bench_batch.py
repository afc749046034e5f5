"""Batch throughput: 200 small simulated logs, `batch --jobs 2` against a shell loop of commands.

Each log is a `role-change` simulation (20 s at 25 Hz, ~30 kB); the pipeline is `score` then
`roles`. In the same run it times (1) the shell loop a user would write without batch,
``for f in logs; do robconf score f -o s.h5 && robconf roles s.h5 -o r.h5; done``, (2) `robconf
batch pipeline.yaml LOGS -o OUT --jobs 2` as a command, and (3) `run_batch` with 1 and 2
workers in-process; it prints wall times, logs per second, CPU seconds in the workers, the
load average (the machine may be shared), the batch/shell-loop speed-up (target >= 5x), and a
resumed run (everything up to date); with --dask, a Dask LocalCluster run.

Usage: .venv/bin/python bench/bench_batch.py [--logs 200] [--shell-logs N] [--steps score,roles] [--dask]
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def make_logs(root: Path, n: int) -> None:
    from robconf.io import write_log
    from robconf.simulation import simulate

    for i in range(n):
        log = simulate("role-change", seed=i, duration=20.0, rate=25.0, operator="poor" if i % 3 == 0 else "normal")
        log.meta.update(subject=f"S{i % 20:02d}", session=f"session{i // 20:02d}")
        path = root / f"S{i % 20:02d}" / f"session{i // 20:02d}.h5"
        path.parent.mkdir(parents=True, exist_ok=True)
        write_log(path, log)


def shell_loop(work: Path, n: int) -> dict[str, float]:
    """``robconf score`` then ``robconf roles`` as commands, one log after the other."""
    robconf = str(Path(sys.executable).with_name("robconf"))
    task = str(REPO / "configs" / "role-change.yaml")
    logs = sorted((work / "logs").rglob("*.h5"))[:n]
    out = work / "shell"
    out.mkdir()
    t0 = time.perf_counter()
    for i, log in enumerate(logs):
        scored, roles = out / f"{i}-scored.h5", out / f"{i}-roles.h5"
        subprocess.run([robconf, "score", str(log), "--task", task, "-o", str(scored), "--quiet"], check=True)
        subprocess.run([robconf, "roles", str(scored), "-o", str(roles), "--quiet"], check=True)
    wall = time.perf_counter() - t0
    return {"logs": len(logs), "wall": wall, "per_log": wall / len(logs)}


def run(pipeline, logs: str, out: Path, **kw) -> tuple[float, float, object]:
    from robconf.batch import run_batch

    if out.exists():
        shutil.rmtree(out)
    out.mkdir()
    t0 = time.perf_counter()
    res = run_batch(pipeline, [logs], out, **kw)
    return time.perf_counter() - t0, sum(r.get("cpu_s", 0.0) for r in res.rows), res


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--logs", type=int, default=200)
    ap.add_argument("--steps", default="score,roles")
    ap.add_argument("--dask", action="store_true")
    ap.add_argument("--shell-logs", type=int, default=0,
                    help="logs for the shell loop (default: all; it is the slow part, per-log time is compared)")
    args = ap.parse_args()
    from robconf.batch import parse_pipeline

    steps = []
    for name in args.steps.split(","):
        steps.append({"score": {"task": str(REPO / "configs" / "role-change.yaml")}} if name == "score" else name)
    pipeline = parse_pipeline({"steps": steps})
    work = Path(tempfile.mkdtemp(prefix="robconf-bench-batch-"))
    try:
        t0 = time.perf_counter()
        make_logs(work / "logs", args.logs)
        size = sum(p.stat().st_size for p in (work / "logs").rglob("*.h5"))
        print(f"{args.logs} logs ({size / 1e6:.1f} MB) made in {time.perf_counter() - t0:.1f} s; pipeline: {args.steps}; "
              f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}")
        pattern = str(work / "logs" / "**" / "*.h5")
        shell = shell_loop(work, args.shell_logs or args.logs)
        print(f"shell loop (robconf score + robconf roles per log), {shell['logs']} logs: {shell['wall']:.1f} s wall, "
              f"{shell['per_log']:.3f} s per log, load {os.getloadavg()[0]:.1f}")
        pipe_file = work / "pipeline.yaml"
        pipe_file.write_text(f"steps:\n  - score: {{task: {REPO / 'configs' / 'role-change.yaml'}}}\n  - roles\n")
        (work / "outcmd").mkdir()
        t0 = time.perf_counter()
        subprocess.run([str(Path(sys.executable).with_name("robconf")), "batch", str(pipe_file), pattern, "-o",
                        str(work / "outcmd"), "--jobs", "2", "--quiet"], check=True)
        cmd_wall = time.perf_counter() - t0
        print(f"robconf batch --jobs 2 (the command), {args.logs} logs: {cmd_wall:.1f} s wall, "
              f"{cmd_wall / args.logs:.3f} s per log, load {os.getloadavg()[0]:.1f}")
        print(f"speed-up of batch --jobs 2 over the shell loop: {shell['per_log'] / (cmd_wall / args.logs):.1f}x "
              f"(target >= 5x)")
        walls = {}
        for jobs in (1, 2):
            wall, cpu, res = run(pipeline, pattern, work / f"out{jobs}", jobs=jobs)
            walls[jobs] = wall
            print(f"jobs={jobs}: {wall:7.1f} s wall, {args.logs / wall:5.2f} logs/s, {cpu:7.1f} CPU s in steps "
                  f"({cpu / args.logs:.2f} CPU s per log), {res.counts}, load {os.getloadavg()[0]:.1f}")
        print(f"speed-up with 2 workers: {walls[1] / walls[2]:.2f}x")
        from robconf.batch import run_batch

        t0 = time.perf_counter()
        res = run_batch(pipeline, [pattern], work / "out2", jobs=2)
        print(f"resume (all up to date): {time.perf_counter() - t0:.1f} s, {res.counts}")
        if args.dask:
            from distributed import LocalCluster

            with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
                wall, cpu, res = run(pipeline, pattern, work / "outdask", scheduler=cluster.scheduler_address)
            print(f"dask LocalCluster 2 workers: {wall:.1f} s wall, {args.logs / wall:.2f} logs/s, {res.counts}")
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
