"""Benchmark ``robconf import`` of a large CSV, ROS 2 bag or MATLAB v7.3 file: MB/s and peak memory (issues 8, 15, 31).

Generates a source of about ``--size-mb`` MB (default 1024: a 1 GB file) in a temporary
folder, imports it in a fresh process (so the peak RSS is the import's alone), prints
throughput, peak RSS and the output size, then deletes everything. ``--format csv``: 8
columns of a 1 kHz force/position recording; ``--format bag``: a ROS 2 MCAP bag of
``std_msgs/Float64MultiArray`` messages of 1000 values (a 1 kHz, 1000-channel sensor), which
must import with a peak RSS under 500 MB (the values are read in batches, not whole).
``--format mat73``: a MATLAB v7.3 file (HDF5, written here with h5py as MATLAB lays it out:
user block with the text header, a struct ``rec`` with ``t`` 1xT and ``X`` 30xT stored
transposed), which must import with a peak RSS under 500 MB at 2 GB (issue 31: the arrays
are read along time in bounded pieces).

    .venv/bin/python bench/bench_import.py            # 1 GB CSV
    .venv/bin/python bench/bench_import.py --size-mb 221   # the 221 MB CSV of issue 31
    .venv/bin/python bench/bench_import.py --format bag --size-mb 1024
    .venv/bin/python bench/bench_import.py --format mat73 --size-mb 2048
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

HEADER = "time,Fx,Fy,Fz,x,y,z,grip\n"
CHILD = """
import sys, time
from robconf.importers import ImportOptions, import_sources
t0, c0 = time.perf_counter(), time.process_time()
options = ImportOptions(streams=["robot"], units={"Fz": "N"} if sys.argv[1].endswith(".csv") else {})
summary = import_sources([sys.argv[1]], sys.argv[2], options)
print(time.perf_counter() - t0, time.process_time() - c0, summary["streams"]["robot"]["samples"])
"""
BAG_VALUES = 1000


def generate_bag(path: Path, size_mb: float, seed: int = 0) -> int:
    """Write a ROS 2 MCAP bag of about ``size_mb`` MB; returns the number of messages."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    types = store.types
    msgtype = "std_msgs/msg/Float64MultiArray"
    layout = types["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0)
    rng = np.random.default_rng(seed)
    count = int(size_mb * 1024 * 1024 / (BAG_VALUES * 8))
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection("/sensor", msgtype, typestore=store)
        block = rng.normal(size=(100, BAG_VALUES))
        for k in range(count):
            msg = types[msgtype](layout=layout, data=block[k % 100])
            writer.write(conn, 10**18 + k * 1_000_000, store.serialize_cdr(msg, msgtype))
    return count


MAT_CHANNELS = 30


def generate_mat73(path: Path, size_mb: float, seed: int = 0) -> int:
    """Write a MATLAB v7.3 file of about ``size_mb`` MB in blocks; returns the number of samples."""
    import h5py

    count = int(size_mb * 1024 * 1024 / ((MAT_CHANNELS + 1) * 8))
    rng = np.random.default_rng(seed)
    block = rng.normal(size=(100_000, MAT_CHANNELS))
    with h5py.File(path, "w", userblock_size=512) as h5:
        rec = h5.create_group("rec")
        rec.attrs["MATLAB_class"] = np.bytes_("struct")
        # MATLAB is column-major: a 1xT vector is a (T, 1) dataset, a 30xT matrix (T, 30)
        t = rec.create_dataset("t", shape=(count, 1), dtype="f8", chunks=(65536, 1))
        x = rec.create_dataset("X", shape=(count, MAT_CHANNELS), dtype="f8", chunks=(8192, MAT_CHANNELS))
        for ds in (t, x):
            ds.attrs["MATLAB_class"] = np.bytes_("double")
        for start in range(0, count, len(block)):
            stop = min(count, start + len(block))
            t[start:stop, 0] = np.arange(start, stop) * 0.001
            x[start:stop] = block[: stop - start]
    with open(path, "r+b") as fh:  # the text header MATLAB writes in the user block
        fh.write(b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: bench HDF5 schema 1.00 .".ljust(116, b" "))
        fh.write(b"\x00" * 8 + b"\x00\x02IM")
    return count


def generate(path: Path, size_mb: float, seed: int = 0) -> int:
    """Write a CSV of about ``size_mb`` MB in blocks; returns the number of rows."""
    rng = np.random.default_rng(seed)
    target = size_mb * 1024 * 1024
    rows = 0
    block = 200_000
    with open(path, "w") as fh:
        fh.write(HEADER)
        while fh.tell() < target:
            t = (rows + np.arange(block)) * 0.001
            data = np.column_stack([t, rng.normal(0, 5, (block, 3)), rng.normal(0, 0.3, (block, 3)), rng.uniform(0, 40, block)])
            np.savetxt(fh, data, fmt=["%.3f"] + ["%.9g"] * 7, delimiter=",")
            rows += block
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size-mb", type=float, default=1024.0)
    parser.add_argument("--format", choices=["csv", "bag", "mat73"], default="csv")
    args = parser.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="robconf-bench-import-"))
    try:
        src = tmp / {"csv": "big.csv", "bag": "big_bag", "mat73": "big.mat"}[args.format]
        dest = tmp / "big.h5"
        t0 = time.perf_counter()
        rows = {"csv": generate, "bag": generate_bag, "mat73": generate_mat73}[args.format](src, args.size_mb)
        size = sum(f.stat().st_size for f in src.rglob("*")) if src.is_dir() else src.stat().st_size
        print(f"generated {size / 1e6:.0f} MB, {rows} rows, in {time.perf_counter() - t0:.1f} s")
        start = time.perf_counter()
        proc = subprocess.run([sys.executable, "-c", CHILD, str(src), str(dest)], capture_output=True, text=True)
        wall = time.perf_counter() - start
        if proc.returncode:
            sys.exit(f"import failed: {proc.stderr.strip()}")
        seconds, cpu, samples = proc.stdout.split()
        seconds, cpu = float(seconds), float(cpu)
        peak_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024  # KiB on Linux
        print(f"imported {int(samples)} samples in {seconds:.1f} s ({wall:.1f} s with interpreter start)")
        print(f"throughput: {size / 1e6 / seconds:.1f} MB/s of {args.format} (wall clock), "
              f"{size / 1e6 / cpu:.1f} MB/s per CPU second ({cpu:.1f} s CPU; the difference is other load)")
        print(f"load average during the run: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
        print(f"peak RSS of the import process: {peak_mb:.0f} MB ({args.format} {size / 1e6:.0f} MB)")
        print(f"output log: {dest.stat().st_size / 1e6:.0f} MB")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    os.environ.setdefault("PYTHONHASHSEED", "0")
    main()
