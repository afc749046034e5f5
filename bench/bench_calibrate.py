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
            t0 = time.perf_counter()
            res = subprocess.run(base + extra, capture_output=True, text=True)
            wall = time.perf_counter() - t0
            if res.returncode != 0:
                print(res.stderr, file=sys.stderr)
                return 1
            # ru_maxrss of the largest child so far (KiB on Linux): run the full apply first.
            peak_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
            print(f"{label}: {wall:.1f} s, {raw_mb / wall:.0f} MB/s of raw counts, output {out.stat().st_size / 1e6:.0f} MB, "
                  f"peak RSS {peak_mb:.0f} MB")
        # Where the time goes, in-process: read + hash alone, and the calibration arithmetic alone.
        from robconf.io import open_log

        calib = Calibration.load(cal)
        t_read = t_cal = 0.0
        with open_log(raw) as reader:
            t0 = time.perf_counter()
            buf = None
            for _, chunk in reader.iter_signal("grip/pressure", chunk=8192):
                t1 = time.perf_counter()
                t_read += t1 - t0
                if buf is None:
                    buf = np.empty((len(chunk), 32, 32), np.float32)
                calib.apply_frames(chunk, out=buf[: len(chunk)])
                t0 = time.perf_counter()
                t_cal += t0 - t1
        print(f"breakdown: read + sha256 {raw_mb / t_read:.0f} MB/s, calibration arithmetic {raw_mb / t_cal:.0f} MB/s "
              f"(the rest is writing the output file)")
        print(f"machine load average: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
