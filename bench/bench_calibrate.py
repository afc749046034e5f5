"""Benchmark: ``calibrate apply`` against this machine's own I/O floor, measured in the same run (issue 18).

For each length in ``--gigabytes`` (default 0.5 and 2 GB of uint8 32x32 frames) writes a raw
log chunk by chunk in a temporary folder, then times, each in a subprocess, end to end:

- the **floor** (:mod:`bench._floor`, shared with ``bench_score.py``): plain h5py reading the
  raw counts in chunks with SHA-256, then copying the
  file with h5py into a temporary file, fsync and rename (what an apply to a new file cannot
  avoid);
- ``robconf calibrate apply LOG -o OUT`` (features and the calibration; target <= 1.25x the floor);
- ``robconf calibrate apply COPY --in-place`` on a copy of the log (an atomic rewrite like
  ``-o``, docs/method.md §2: target <= 1.25x the same floor);

with the child's CPU time and peak RSS (polled; target < 300 MB), and the load average.
``--cube`` adds ``--pressure float32`` and ``float16`` runs; ``--compression-gigabytes`` the
``--compression`` table of the cube. Everything is deleted at the end.

    .venv/bin/python bench/bench_calibrate.py [--gigabytes 0.5,2] [--cube] [--compression-gigabytes 0.2] [--dir D]
"""
from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _floor  # noqa: E402
from _floor import run_measured  # noqa: E402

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


def floor(raw: Path, dest: Path, copy: bool) -> dict:
    """The I/O floor of :mod:`bench._floor` on the raw counts (read + SHA-256, with ``copy`` the copy too)."""
    return _floor.floor(raw, dest, copy, datasets=["streams/grip/pressure"])


def apply(raw: Path, cal: Path, out: Path | None, extra: list[str]) -> dict:
    """One ``calibrate apply`` subprocess (``out`` None: ``--in-place`` on ``raw``)."""
    target = ["--in-place"] if out is None else ["-o", str(out)]
    cmd = [sys.executable, "-m", "robconf_cli.main", "calibrate", "apply", str(raw), "--calibration", str(cal),
           *target, "--quiet", *extra]
    res = run_measured(cmd)
    res["size"] = (out or raw).stat().st_size / 1e6
    if out is not None:
        out.unlink()
    return res


def _line(label: str, res: dict, raw_mb: float, ref: float | None = None, ref_label: str = "") -> str:
    ratio = f"  {res['wall'] / ref:4.2f}x {ref_label}" if ref else ""
    return (f"  {label:<34} {res['wall']:7.2f} s  {raw_mb / res['wall']:5.0f} MB/s raw  CPU {res['cpu']:6.2f} s  "
            f"peak RSS {res['rss']:4.0f} MB{ratio}")


def bench_size(folder: Path, cal: Path, gigabytes: float, cube: bool) -> dict:
    """Floor, apply, in-place (and the cube) on one raw log; returns the figures."""
    raw = folder / "raw.h5"
    t0 = time.perf_counter()
    frames = make_raw_log(raw, int(gigabytes * 1e9))
    raw_mb = frames * 1024 / 1e6
    print(f"raw log: {frames} frames of 32x32 uint8 = {raw_mb:.0f} MB of counts "
          f"(file {raw.stat().st_size / 1e6:.0f} MB, made in {time.perf_counter() - t0:.1f} s), "
          f"load average {os.getloadavg()[0]:.1f}", flush=True)
    out = folder / "out.h5"
    fl = floor(raw, folder / "floor.h5", copy=True)
    print(_line("floor: read + SHA-256 + copy + fsync", fl, raw_mb)
          + f"  (read + SHA-256 {fl['read']:.2f} s, copy + fsync + rename {fl['copy']:.2f} s)", flush=True)
    ap = apply(raw, cal, out, [])
    print(_line("apply -o OUT", ap, raw_mb, fl["wall"], "the floor"), flush=True)
    rh = floor(raw, folder / "floor.h5", copy=False)
    print(_line("floor: read + SHA-256 alone", rh, raw_mb), flush=True)
    copy = folder / "inplace.h5"
    shutil.copyfile(raw, copy)
    with open(copy, "rb+") as fh:  # on the disk before the timing, as the raw log is
        os.fsync(fh.fileno())
    ip = apply(copy, cal, None, [])
    # docs/method.md §2: --in-place is an atomic rewrite, so its floor is the copying one too
    print(_line("apply --in-place", ip, raw_mb, fl["wall"], "the floor"), flush=True)
    copy.unlink()
    figures = {"raw_mb": raw_mb, "floor": fl, "apply": ap, "read_hash": rh, "in_place": ip}
    if cube:
        for dtype in ("float32", "float16"):
            res = apply(raw, cal, out, ["--pressure", dtype])
            print(_line(f"apply --pressure {dtype}", res, raw_mb, fl["wall"], "the floor")
                  + f"  output {res['size']:.0f} MB", flush=True)
            figures[dtype] = res
    raw.unlink()
    return figures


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
        cmd = [sys.executable, "-m", "robconf_cli.main", "calibrate", "apply", str(raw), "--calibration", str(cal),
               "-o", str(outs[comp]), "--quiet", "--pressure", "float32", "--compression", comp]
        res = run_measured(cmd)
        print(_line(f"apply --compression {comp}", res, raw_mb)
              + f"  output {outs[comp].stat().st_size / 1e6:.0f} MB", flush=True)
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
    ap.add_argument("--cube", action="store_true", help="also time --pressure float32 and float16")
    ap.add_argument("--compression-gigabytes", type=float, default=0.0,
                    help="log size for the --compression table of the cube (0: skip)")
    ap.add_argument("--dir", default=None, help="folder for the temporary files (default: system temp)")
    args = ap.parse_args()
    sizes = [float(g) for g in args.gigabytes.split(",") if g.strip()]
    folder = Path(tempfile.mkdtemp(prefix="robconf-bench-cal-", dir=args.dir))
    try:
        cal = make_calibration(folder)
        print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}", flush=True)
        results = {gb: bench_size(folder, cal, gb, args.cube) for gb in sizes}
        print("targets: apply and --in-place <= 1.25x the floor (read + SHA-256 + copy), peak RSS < 300 MB")
        for gb, r in results.items():
            print(f"  {gb:g} GB: apply {r['apply']['wall'] / r['floor']['wall']:.2f}x, in place "
                  f"{r['in_place']['wall'] / r['floor']['wall']:.2f}x "
                  f"(CPU {r['apply']['cpu'] / r['floor']['cpu']:.2f}x, "
                  f"{r['in_place']['cpu'] / r['floor']['cpu']:.2f}x), peak RSS "
                  f"{max(r['apply']['rss'], r['in_place']['rss']):.0f} MB")
        if args.compression_gigabytes > 0:
            compression_table(folder, cal, args.compression_gigabytes)
        print(f"machine load average at the end: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
