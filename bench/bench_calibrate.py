"""Benchmark: apply a grip calibration to large raw logs, streaming (issue 3).

For each length in ``--gigabytes`` (default 0.5 and 2 GB of uint8 32x32 frames) writes a raw
log chunk by chunk in a temporary folder, then times ``robconf calibrate apply`` (full output,
and ``--no-pressure``) in a subprocess, end to end (copy of the input, calibration, writes,
fsync and atomic rename): MB/s of raw input, CPU, output size and the child's peak RSS (to
show memory is flat in the log's length). Then a breakdown on the first length (read + hash,
arithmetic, the write of the output alone), the disk's own sustained write speed
(``dd conv=fdatasync`` equivalent, fsync'd), and the ``--compression`` choices on
``--compression-gigabytes`` (time, size, values identical). Everything is deleted at the end.

    .venv/bin/python bench/bench_calibrate.py [--gigabytes 0.5,2] [--compression-gigabytes 0.2] [--dir D]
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
from collections.abc import Callable
from pathlib import Path

import numpy as np

from robconf.calibration import Calibration, LoadRecording, fit_calibration
from robconf.io import Provenance, write_log, write_result
from robconf.simulation import simulate
from robconf.simulation.sensor import SensorModel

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
        around = np.minimum(np.abs(cols - 8 * k), 32 - np.abs(cols - 8 * k))
        patch = np.exp(-((rows - 16) ** 2) / 40.0 - around ** 2 / 30.0)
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


def _apply(raw: Path, cal: Path, out: Path, extra: list[str], raw_mb: float, label: str) -> dict:
    """One ``calibrate apply`` subprocess, end to end; prints and returns its figures."""
    if out.exists():
        out.unlink()
    cmd = [sys.executable, "-m", "robconf_cli.main", "calibrate", "apply", str(raw), "--calibration", str(cal),
           "-o", str(out), "--quiet", *extra]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    wall, peak_mb, code, err = _run_measured(cmd)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if code != 0:
        raise SystemExit(f"{label} failed: {err}")
    user, system = after.ru_utime - before.ru_utime, after.ru_stime - before.ru_stime
    size = out.stat().st_size / 1e6
    print(f"  {label:<28} {wall:7.1f} s  {raw_mb / wall:5.0f} MB/s raw  CPU {user:6.1f} s user + {system:5.1f} s sys "
          f"({raw_mb / max(user + system, 1e-9):4.0f} MB/CPU-s)  output {size:6.0f} MB "
          f"({size / wall:4.0f} MB/s written)"
          f"  peak RSS {peak_mb:4.0f} MB", flush=True)
    return {"wall": wall, "rss": peak_mb, "size": size}


def disk_write_speed(folder: Path, nbytes: int) -> float:
    """Sustained write speed of the disk in MB/s: 8 MB blocks, then fsync (as dd conv=fdatasync)."""
    path = folder / "dd.bin"
    block = np.random.default_rng(1).integers(0, 256, 8 << 20, dtype=np.uint8).tobytes()
    t0 = time.perf_counter()
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    try:
        for _ in range(max(1, nbytes // len(block))):
            os.write(fd, block)
        os.fsync(fd)
    finally:
        os.close(fd)
    speed = path.stat().st_size / 1e6 / (time.perf_counter() - t0)
    path.unlink()
    return speed


def _timed(fn: Callable[[], None]) -> tuple[float, float]:
    t0, c0 = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - t0, time.process_time() - c0


def breakdown(raw: Path, cal_path: Path, folder: Path, raw_mb: float) -> None:
    """Where the time of one apply goes, in-process: each stage alone, end to end on the disk."""
    from robconf.io import open_log

    calib = Calibration.load(cal_path)
    chunk = 8192
    rows, cols = calib.shape

    def read_hash() -> None:
        with open_log(raw) as reader:
            for _ in reader.iter_signal("grip/pressure", chunk=chunk):
                pass

    with open_log(raw) as reader:  # a sample of real chunks for the arithmetic alone
        sample = [v for _, (_, v) in zip(range(8), reader.iter_signal("grip/pressure", chunk=chunk))]
    buf = np.empty((chunk, rows, cols), np.float32)
    frames = int(raw_mb * 1e6) // (rows * cols)

    def arithmetic() -> None:
        done = 0
        while done < frames:
            v = sample[(done // chunk) % len(sample)][: frames - done]
            calib.apply_frames(v, out=buf[: len(v)])
            done += len(v)

    def copy_only() -> None:
        with open_log(raw) as reader, write_result(reader, folder / "copy.h5"):
            pass

    def pressure_write() -> None:
        with write_result(None, folder / "press.h5") as out:
            ap = out.appender("calibrated/grip/pressure", "float32", (rows, cols), chunk_rows=256)
            done = 0
            while done < frames:
                m = min(chunk, frames - done)
                ap.append(buf[:m])
                done += m

    for label, fn in (("read + sha256", read_hash), ("calibration arithmetic", arithmetic),
                      ("copy of the input (+fsync)", copy_only), ("float32 pressure write (+fsync)", pressure_write)):
        wall, cpu = _timed(fn)
        print(f"  {label:<32} {wall:6.1f} s  {raw_mb / wall:5.0f} MB/s raw (wall)  "
              f"{raw_mb / max(cpu, 1e-9):5.0f} MB/CPU-s",
              flush=True)
    for name in ("copy.h5", "press.h5"):
        (folder / name).unlink(missing_ok=True)


def compression_table(folder: Path, cal: Path, gigabytes: float) -> None:
    """--compression none / gzip / lzf on one log: time, size, and values read back identical."""
    from robconf.io import open_log

    raw = folder / "raw_comp.h5"
    frames = make_raw_log(raw, int(gigabytes * 1e9))
    raw_mb = frames * 1024 / 1e6
    print(f"--compression on a {raw_mb:.0f} MB raw log:")
    outs = {}
    for comp in ("none", "gzip", "lzf"):
        outs[comp] = folder / f"out_{comp}.h5"
        _apply(raw, cal, outs[comp], ["--compression", comp], raw_mb, f"apply --compression {comp}")
    with open_log(outs["none"]) as ref:
        for comp in ("gzip", "lzf"):
            with open_log(outs[comp]) as other:
                same = all(np.array_equal(a, b) for (_, a), (_, b) in zip(
                    ref.iter_signal("/calibrated/grip/pressure"), other.iter_signal("/calibrated/grip/pressure")))
            print(f"  {comp}: pressure identical to none: {same}")
    for path in (raw, *outs.values()):
        path.unlink()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gigabytes", default="0.5,2", help="sizes of the raw pressure data, comma-separated")
    ap.add_argument("--compression-gigabytes", type=float, default=0.2,
                    help="log size for the compression table (0: skip)")
    ap.add_argument("--dir", default=None, help="folder for the temporary files (default: system temp)")
    args = ap.parse_args()
    sizes = [float(g) for g in args.gigabytes.split(",") if g.strip()]
    folder = Path(tempfile.mkdtemp(prefix="robconf-bench-cal-", dir=args.dir))
    try:
        cal = make_calibration(folder)
        print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}", flush=True)
        first = None
        for gb in sizes:
            raw = folder / "raw.h5"
            t0 = time.perf_counter()
            frames = make_raw_log(raw, int(gb * 1e9))
            raw_mb = frames * 1024 / 1e6
            print(f"raw log: {frames} frames of 32x32 uint8 = {raw_mb:.0f} MB of counts "
                  f"(file {raw.stat().st_size / 1e6:.0f} MB, made in {time.perf_counter() - t0:.1f} s)", flush=True)
            out = folder / "out.h5"
            _apply(raw, cal, out, [], raw_mb, "apply")
            _apply(raw, cal, out, ["--no-pressure"], raw_mb, "apply --no-pressure")
            out.unlink()
            if first is None:
                first = raw_mb
                print("breakdown (each stage alone, in-process):", flush=True)
                breakdown(raw, cal, folder, raw_mb)
            raw.unlink()
        dd_bytes = int(max(sizes) * 2e9)
        print(f"disk: sustained write {disk_write_speed(folder, dd_bytes):.0f} MB/s "
              f"({dd_bytes / 1e9:.1f} GB, fsync'd; the full apply writes about 5x the raw size)", flush=True)
        if args.compression_gigabytes > 0:
            compression_table(folder, cal, args.compression_gigabytes)
        print(f"machine load average at the end: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
