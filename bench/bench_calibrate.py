"""Benchmark: apply a grip calibration to a large raw log, streaming (issue 3).

Writes a raw log of ``--gigabytes`` (default 2 GB of uint8 32x32 frames) chunk by chunk with
the io appender in a temporary folder, fits a calibration on small simulated recordings of
the same sensor, then times ``robconf calibrate apply`` in a subprocess and prints the raw
input throughput (MB/s) and the apply process's peak RSS. Everything is deleted at the end.

    .venv/bin/python bench/bench_calibrate.py [--gigabytes 2] [--keep-output]
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from robconf.calibration import Calibration, LoadRecording, fit_calibration
from robconf.io import Provenance, write_log, write_result
from robconf.simulate import simulate
from robconf.simulate.sensor import SensorModel

SENSOR_SEED = 21


def make_raw_log(path: Path, nbytes: int, rate: float = 100.0) -> int:
    """A raw grip log of about ``nbytes`` of counts, written in chunks (flat memory)."""
    sensor = SensorModel(seed=SENSOR_SEED)
    frame_bytes = sensor.rows * sensor.cols
    n = nbytes // frame_bytes
    block = 16384
    rng = np.random.default_rng(0)
    # A few distinct grasp blocks, cycled with a shift around the bar so the data vary.
    rows = np.arange(sensor.rows)[:, None]
    cols = np.arange(sensor.cols)[None, :]
    patterns = []
    for k in range(4):
        t = np.linspace(0, 1, block, dtype=np.float32)[:, None, None]
        level = 30.0 * (0.5 + 0.5 * np.sin(2 * np.pi * (k + 1) * t))
        patch = np.exp(-((rows - 16) ** 2) / 40.0 - (np.minimum(np.abs(cols - 8 * k), 32 - np.abs(cols - 8 * k)) ** 2) / 30.0)
        patterns.append(sensor.raw_counts(level * patch.astype(np.float32), rng))
    with write_result(None, path, provenance=Provenance(command=["bench_calibrate"])) as out:
        t_ap = out.appender("streams/grip/time", "float64", unit="s")
        p_ap = out.appender("streams/grip/pressure", "uint8", (sensor.rows, sensor.cols), unit="count")
        out.set_attrs("streams/grip", sensor.stream_attrs())
        out.set_attrs("meta", {"scenario": "bench-calibrate"})
        done = 0
        i = 0
        while done < n:
            m = min(block, n - done)
            t_ap.append((done + np.arange(m)) / rate)
            p_ap.append(np.roll(patterns[i % 4][:m], i % 32, axis=2))
            done += m
            i += 1
    return n


def make_calibration(folder: Path) -> Path:
    zero, equil, load = folder / "zero.h5", folder / "equil.h5", folder / "load.h5"
    write_log(zero, simulate("sensor-zero", seed=1, sensor_seed=SENSOR_SEED, duration=5.0))
    write_log(equil, simulate("sensor-equilibration", seed=2, sensor_seed=SENSOR_SEED, duration=10.0))
    write_log(load, simulate("sensor-load", seed=3, sensor_seed=SENSOR_SEED, duration=15.0))
    cal, _ = fit_calibration(str(zero), str(equil), [LoadRecording(str(load), signal="robot/F_H")])
    path = folder / "cal.h5"
    cal.save(path)
    Calibration.load(path)
    return path


def _run_measured(cmd: list[str]) -> tuple[float, float, int, str]:
    """Run ``cmd``; wall seconds, peak RSS in MB (polled every 20 ms), exit code, stderr.

    The child's ``ru_maxrss`` is not used: after fork it counts the parent's pages too.
    """
    import psutil

    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    ps = psutil.Process(proc.pid)
    peak = 0
    while proc.poll() is None:
        try:
            peak = max(peak, ps.memory_info().rss)
        except psutil.Error:
            break
        time.sleep(0.02)
    err = proc.stderr.read() if proc.stderr else ""
    proc.wait()
    return time.perf_counter() - t0, peak / 2 ** 20, proc.returncode, err


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gigabytes", type=float, default=2.0, help="size of the raw pressure data")
    ap.add_argument("--dir", default=None, help="folder for the temporary files (default: system temp)")
    args = ap.parse_args()
    folder = Path(tempfile.mkdtemp(prefix="robconf-bench-cal-", dir=args.dir))
    try:
        t0 = time.perf_counter()
        raw = folder / "raw.h5"
        frames = make_raw_log(raw, int(args.gigabytes * 1e9))
        gen_s = time.perf_counter() - t0
        cal = make_calibration(folder)
        raw_mb = frames * 1024 / 1e6
        print(f"raw log: {frames} frames of 32x32 uint8 = {raw_mb:.0f} MB of counts "
              f"(file {raw.stat().st_size / 1e6:.0f} MB, written in {gen_s:.1f} s)")
        out = folder / "out.h5"
        base = [sys.executable, "-m", "robconf_cli.main", "calibrate", "apply", str(raw), "--calibration", str(cal),
                "-o", str(out), "--quiet"]
        for label, extra in (("apply", []), ("apply --no-pressure", ["--no-pressure"])):
            if out.exists():
                out.unlink()
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            wall, peak_mb, code, err = _run_measured(base + extra)
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            user = after.ru_utime - before.ru_utime
            system = after.ru_stime - before.ru_stime
            if code != 0:
                print(err, file=sys.stderr)
                return 1
            print(f"{label}: {wall:.1f} s wall, {raw_mb / wall:.0f} MB/s of raw counts; CPU {user:.1f} s user + "
                  f"{system:.1f} s system = {raw_mb / max(user + system, 1e-9):.0f} MB per CPU-second; "
                  f"output {out.stat().st_size / 1e6:.0f} MB; peak RSS {peak_mb:.0f} MB")
        # Where the time goes, in-process: read + hash alone, and the calibration arithmetic alone.
        from robconf.io import open_log

        calib = Calibration.load(cal)
        t_read = t_cal = c_read = c_cal = 0.0
        with open_log(raw) as reader:
            t0, c0 = time.perf_counter(), time.process_time()
            buf = None
            for _, chunk in reader.iter_signal("grip/pressure", chunk=8192):
                t1, c1 = time.perf_counter(), time.process_time()
                t_read += t1 - t0
                c_read += c1 - c0
                if buf is None:
                    buf = np.empty((len(chunk), 32, 32), np.float32)
                calib.apply_frames(chunk, out=buf[: len(chunk)])
                t0, c0 = time.perf_counter(), time.process_time()
                t_cal += t0 - t1
                c_cal += c0 - c1
        print(f"breakdown (wall / per CPU-second): read + sha256 {raw_mb / t_read:.0f} / {raw_mb / c_read:.0f} MB/s, "
              f"calibration arithmetic {raw_mb / t_cal:.0f} / {raw_mb / c_cal:.0f} MB/s; the rest is writing the output")
        print(f"machine load average: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
