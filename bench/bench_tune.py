"""Benchmark of ``robconf tune`` (issue 30): 20 logs × 50 candidates in under 2 minutes on 2 cores.

Simulates 10 normal and 10 poor anbot-blasting operators (seeds 1-10, 60 s each), then tunes
the 0.2 anbot spec over 50 candidates of which every one has its own score numbers (so every log
is scored again for each: the worst case; a roles-only candidate re-uses the scored log), with
2 workers. Prints the wall time, a worker's time per (log, candidate), and the chosen candidate.

Run: .venv/bin/python bench/bench_tune.py [--jobs 2]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from robconf.io import write_log
from robconf.simulation import simulate
from robconf.tuning import tune

SPEC = Path(__file__).resolve().parents[1] / "tests" / "data" / "specs" / "anbot-0.2.yaml"


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--logs", type=int, default=20)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        logs = []
        for i in range(args.logs):
            operator, seed = ("normal", "poor")[i % 2], i // 2 + 1
            path = Path(folder) / f"{operator}-{seed}.h5"
            write_log(path, simulate("anbot-blasting", seed=seed, operator=operator))
            logs.append(str(path))
        # 5 x 5 x 2 = 50 grid points, each with its own score numbers (the worst case: no candidate re-uses
        # another's scored logs), plus the spec as given
        vary = ["components.path_variation.penalties[0].zero=0.015:0.035:0.005", "c_min=0:0.2:0.05",
                "tau=0.025,0.03"]
        t0 = time.perf_counter()
        result = tune(SPEC, logs, vary=vary, jobs=args.jobs)
        wall = time.perf_counter() - t0
        n = len(result.rows)
        row = result.rows[result.chosen]
        print(f"logs                 {len(logs)} (anbot-blasting, 60 s each, 10 normal + 10 poor)")
        print(f"candidates           {n} (every one re-scores every log)")
        print(f"tune                 {wall:.1f} s wall on {args.jobs} workers  [target < 120 s]")
        print(f"per (log, candidate) {1000 * wall * args.jobs / (n * len(logs)):.0f} ms of a worker")
        print(f"chosen               candidate {result.chosen}: {result.chosen_values}")
        print(f"                     {row['caught']}/{row['episodes']} caught, {row['false_takeovers']} false "
              f"take-overs, latency mean {row['latency_mean']:.2f} s")


if __name__ == "__main__":
    main()
