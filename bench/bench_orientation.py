"""Benchmark of hand-orientation identification (issue 4).

Prints:
- training plus full evaluation (every method x PCA on/off and the baseline, Scenario 1 and 2,
  hyper-parameters tuned inside every fold) on 10 simulated subjects x 2 recordings x 40 s,
  with 2 jobs (target: under 2 minutes on 2 cores), with the load average;
- predict-orientation frames/s on a one-hour 100 Hz 32x32 log with the default model
  (target: >= 20,000 frames/s), for the library call and for the whole command (which also
  copies the input into the output file), and the peak memory of each.

Usage: ``python bench/bench_orientation.py [--quick]`` (``--quick``: 6 minutes instead of an hour).
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import psutil


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _cpu_s() -> float:
    """CPU seconds of this process and of its finished children (joblib workers)."""
    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    own = me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime
    # Live loky workers are not reaped yet: add their CPU time too.
    for child in psutil.Process().children(recursive=True):
        try:
            t = child.cpu_times()
            own += t.user + t.system
        except psutil.Error:
            pass
    return own


def _long_log(path: Path, seconds: float) -> int:
    """A long LR recording of subject 9, simulated in 6-minute pieces (bounded memory)."""
    from robconf.io import write_log
    from robconf.logdata import LogData
    from robconf.simulation.grasp_orientation import simulate_grasp_orientation

    piece = min(360.0, seconds)
    raws, labels, streams = [], [], None
    for i in range(int(np.ceil(seconds / piece))):
        log = simulate_grasp_orientation(1000 + i, subject=9, recording="LR", duration=piece)
        g = log.streams["grip"]
        raws.append(g.signals["pressure"])
        labels.append(g.signals["orientation"])
        streams = g
    raw = np.concatenate(raws)
    n = len(raw)
    streams.time = (np.arange(n) + 0.5) / 100.0
    streams.signals = {"pressure": raw, "orientation": np.concatenate(labels)}
    write_log(path, LogData(streams={"grip": streams}, meta={"subject": "S9", "recording": "LR"}))
    return n


def main() -> None:
    quick = "--quick" in sys.argv
    from robconf.io import open_log
    from robconf.orientation import (
        configs_for,
        load_model,
        load_training_data,
        predict_log,
        save_model,
        train_orientation,
    )
    from robconf.simulation.grasp_orientation import write_orientation_set

    with tempfile.TemporaryDirectory(prefix="bench-orientation-") as tmp:
        tmp = Path(tmp)
        t0 = time.perf_counter()
        files = write_orientation_set(tmp, subjects=10, duration=40.0, seed=3)
        print(f"simulated 10 subjects x 2 recordings x 40 s in {time.perf_counter() - t0:.1f} s")

        t0 = time.perf_counter()
        cpu0 = _cpu_s()
        data = load_training_data([str(f) for f in files])
        t_load = time.perf_counter() - t0
        model = train_orientation(data, evaluate_configs=configs_for("all", "circular", None), n_jobs=2)
        save_model(model, str(tmp / "model.h5"))
        total = time.perf_counter() - t0
        cpu = _cpu_s() - cpu0
        print(f"train + full evaluation ({len(model.evaluation['configs'])} configurations, 2 jobs): "
              f"{total:.1f} s wall, {cpu:.1f} s CPU "
              f"incl. worker processes, i.e. about {cpu / 2:.0f} s on 2 free cores "
              f"(reading {t_load:.1f} s, {len(data.y)} training frames); target < 120 s; load average "
              f"{os.getloadavg()[0]:.1f}")
        s = model.evaluation["summary"]
        print(f"{'method':16s} {'Scen.1':>14s} {'Y->X':>14s} {'LOSO':>14s} {'LOSO err':>9s} {'s':>6s}")
        for i, c in enumerate(s["config"]):
            print(f"{c:16s} {s['scenario1_mean'][i]:7.3f}±{s['scenario1_sd'][i]:.3f} "
                  f"{s['pairs_mean'][i]:7.3f}±{s['pairs_sd'][i]:.3f} {s['loso_mean'][i]:7.3f}±{s['loso_sd'][i]:.3f} "
                  f"{s['loso_error_deg'][i]:8.1f}° {s['seconds'][i]:6.1f}")
        t0 = time.perf_counter()
        train_orientation(data, evaluate_configs=configs_for("method", "circular", None))
        print(f"train + evaluation of the default method only: {time.perf_counter() - t0:.1f} s")

        seconds = 360.0 if quick else 3600.0
        log = tmp / "long.h5"
        t0 = time.perf_counter()
        n = _long_log(log, seconds)
        print(f"wrote a {seconds / 60:.0f}-minute 100 Hz log ({n} frames, {log.stat().st_size / 1e6:.0f} MB) "
              f"in {time.perf_counter() - t0:.1f} s")
        del data
        fitted = load_model(str(tmp / "model.h5"))
        t0 = time.perf_counter()
        with open_log(log) as reader:
            result = predict_log(reader, fitted)
        dt = time.perf_counter() - t0
        print(f"predict_log ({fitted.name}): {n / dt:,.0f} frames/s ({dt:.1f} s, "
              f"{result.established.sum()} established frames); target >= 20,000 "
              f"(this process peaked at {_peak_mb():.0f} MB while simulating the log)")
        t0 = time.perf_counter()
        # ru_maxrss survives exec on Linux, so the child's peak is sampled with psutil instead.
        proc = subprocess.Popen([sys.executable, "-m", "robconf_cli.main", "predict-orientation", str(log),
                                 "--model", str(tmp / "model.h5"), "-o", str(tmp / "out.h5"), "-q"])
        watch = psutil.Process(proc.pid)
        peak = 0
        while proc.poll() is None:
            try:
                peak = max(peak, watch.memory_info().rss)
            except psutil.Error:
                break
            time.sleep(0.05)
        dt = time.perf_counter() - t0
        print(f"robconf predict-orientation (whole command, copies the {log.stat().st_size / 1e6:.0f} MB input): "
              f"{n / dt:,.0f} frames/s ({dt:.1f} s, exit {proc.returncode}, peak RSS {peak / 1e6:.0f} MB)")


if __name__ == "__main__":
    main()
