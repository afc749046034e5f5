"""Benchmark of ``robconf study`` (issue 25): 1000 logs, metrics in the pool, then the study step < 30 s.

The logs: ``--distinct`` simulated role-change runs (half normal, half poor operators, 20 s,
scored and role-changed by the library's steps), each copied until there are ``--logs`` files
(every copy is its own subject in the design CSV, so the tables and tests see 1000 rows).
Prints the time of the per-log metrics in the supervised pool (``--jobs``), then of the study
step itself: the group table, the comparisons, the Table 3.7 and curve tables, and saving the
folder with its figures.

Run: .venv/bin/python bench/bench_study.py [--logs 1000] [--distinct 40] [--jobs 2]
"""

from __future__ import annotations

import argparse
import csv
import shutil
import tempfile
import time
from pathlib import Path

import robconf
from robconf.simulation.study import simulate_study


def build(folder: Path, logs: int, distinct: int) -> Path:
    """``logs`` files and their design CSV in ``folder``."""
    written = simulate_study(folder / "src", subjects=distinct // 2, duration=20, rate=50)
    sources = written[:-1]
    with open(written[-1]) as f:
        conditions = {row["file"]: row["condition"] for row in csv.DictReader(f)}
    rows = []
    for i in range(logs):
        src = sources[i % len(sources)]
        dst = folder / f"log{i:04d}.h5"
        shutil.copyfile(src, dst)
        rows.append({"file": dst.name, "subject": f"S{i:04d}", "condition": conditions[src.name]})
    design = folder / "design.csv"
    with open(design, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["file", "subject", "condition"])
        w.writeheader()
        w.writerows(rows)
    return design


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--logs", type=int, default=1000)
    ap.add_argument("--distinct", type=int, default=40)
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        t0 = time.perf_counter()
        design = build(folder, args.logs, args.distinct)
        paths = sorted(folder.glob("log*.h5"))
        print(f"built {len(paths)} logs ({args.distinct} distinct) in {time.perf_counter() - t0:.1f} s")
        t0 = time.perf_counter()
        s = robconf.study(paths, design=design, jobs=args.jobs, timeout=300)
        t_metrics = time.perf_counter() - t0
        print(f"metrics of {len(paths)} logs in the pool ({args.jobs} workers): {t_metrics:.1f} s "
              f"({1000 * t_metrics / len(paths):.0f} ms per log)")
        t0 = time.perf_counter()
        groups, comp = s.groups(), s.compare()
        t_tables = time.perf_counter() - t0
        t0 = time.perf_counter()
        files = s.save(folder / "study")
        t_save = time.perf_counter() - t0
        print(f"groups ({len(groups)} rows) and comparisons ({len(comp)} rows): {t_tables:.2f} s")
        print(f"save (tables, Parquet, {sum(f.endswith('.png') for f in files)} figures): {t_save:.2f} s")
        print(f"study step (tables, tests, figures): {t_tables + t_save:.2f} s (goal < 30 s)")


if __name__ == "__main__":
    main()
