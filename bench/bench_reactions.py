"""Benchmark of ``robconf detect-reactions`` (issue 7): a one-hour 1 kHz force log in under 2 s.

Simulates one hour of collaborative blasting with the grasp force F_G, the human force F_H
and the robot force F_R all at 1 kHz (3.6 M samples each), then times

1. the detection alone (``ReactionDetector.detect`` on arrays: filter, baseline, noise,
   candidates, onsets, and the change detection of F_H and F_R), zero-phase and causal;
2. the whole step from a log file (``run_step(DetectReactions(), ...)``: open, read the
   three signals, detect, write the output log with the /reactions table),

and prints seconds, samples per second, peak memory (RSS high-water mark) and the score
against the simulator's truth; then the detection on one hour of a ``press-task`` F/T
recording (slow ramps, drifting negative baseline, issue 14).

Run: .venv/bin/python bench/bench_reactions.py [--minutes 60] [--rate 1000]
"""

from __future__ import annotations

import argparse
import resource
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=60.0)
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()


    from robconf.base import run_step
    from robconf.io import Provenance, write_log
    from robconf.reactions import DetectReactions, ReactionDetector, score_reactions
    from robconf.simulation import simulate

    duration = args.minutes * 60.0
    t0 = time.perf_counter()
    log = simulate("grasp-reaction", seed=7, duration=duration, rate=args.rate, robot_rate=args.rate)
    t_sim = time.perf_counter() - t0
    g, r = log.streams["grip"], log.streams["robot"]
    n = len(g.time)
    print(f"simulated {duration / 60:.0f} min at {args.rate:g} Hz: {n:,} samples per signal, "
          f"{len(log.truth['reactions'])} events ({t_sim:.1f} s)")
    print(f"rss after simulation: {peak_rss_mb():.0f} MB")

    for causal in (False, True):
        det = ReactionDetector(causal=causal)
        best = cpu = float("inf")
        for _ in range(args.repeat):
            t0, c0 = time.perf_counter(), time.process_time()
            res = det.detect(g.time, g.signals["force"], human=(r.time, r.signals["F_H"]),
                             robot=(r.time, r.signals["F_R"]))
            best = min(best, time.perf_counter() - t0)
            cpu = min(cpu, time.process_time() - c0)
        sc = score_reactions(res.table, log.truth["reactions"].columns)
        u = sc["per_kind"]["unexpected"]
        print(f"detect ({'causal' if causal else 'zero-phase'}, F_G + F_H + F_R): {best:.2f} s wall / "
              f"{cpu:.2f} s CPU, best of {args.repeat} "
              f"({3 * n / best / 1e6:.1f} M samples/s); {len(res)} events, precision {sc['precision']:.3f}, "
              f"recall {sc['recall']:.3f}, unexpected P/R {u['precision']:.3f}/{u['recall']:.3f}, "
              f"kind accuracy {sc['kind_accuracy']:.3f}, "
              f"mean |onset error| {sc['onset_error_abs_mean_s'] * 1000:.1f} ms")

    det = ReactionDetector()
    t0, c0 = time.perf_counter(), time.process_time()
    res = det.detect(g.time, g.signals["force"])
    print(f"detect (F_G only): {time.perf_counter() - t0:.2f} s wall / {time.process_time() - c0:.2f} s CPU")
    print(f"peak rss after detection: {peak_rss_mb():.0f} MB")

    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "hour.h5"
        dst = Path(tmp) / "out.h5"
        write_log(src, log, provenance=Provenance(parameters={"bench": "reactions"}))
        del log, g, r
        size_mb = src.stat().st_size / 1e6
        t0, c0 = time.perf_counter(), time.process_time()
        detected = run_step(DetectReactions(), src, None)
        t_det = time.perf_counter() - t0
        t0, c0 = time.perf_counter(), time.process_time()
        detected = run_step(DetectReactions(), src, dst)
        total, total_cpu = time.perf_counter() - t0, time.process_time() - c0
        print(f"from the log file ({size_mb:.0f} MB): open+validate+read+detect {t_det:.2f} s, "
              f"with writing the output {total:.2f} s wall / {total_cpu:.2f} s CPU ({size_mb / total:.0f} MB/s); "
              f"{len(detected)} events")
    # issue 14: an hour of a press/wipe/peel F/T recording (slow ramps, negative drifting baseline)
    press = simulate("press-task", seed=7, duration=duration, rate=args.rate, noise=0.5, offset=-6.0, drift=3.0)
    ft = press.streams["ft"]
    best = cpu = float("inf")
    for _ in range(args.repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        res = ReactionDetector().detect(ft.time, ft.signals["Fz"])
        best, cpu = min(best, time.perf_counter() - t0), min(cpu, time.process_time() - c0)
    sc = score_reactions(res.table, press.truth["reactions"].columns, tolerance=0.25)
    print(f"detect press-task ({len(ft.time):,} samples of F/T Fz): {best:.2f} s wall / {cpu:.2f} s CPU, "
          f"best of {args.repeat}; {len(res)} events, precision {sc['precision']:.3f}, recall {sc['recall']:.3f}, "
          f"max |onset error| {sc['onset_error_abs_max_s']:.3f} s")
    print("(wall times include waiting for a shared CPU; on an idle machine wall is about CPU)")
    print(f"peak rss: {peak_rss_mb():.0f} MB")


if __name__ == "__main__":
    main()
