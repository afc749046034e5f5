"""This machine's I/O floor for a step that reads a log and writes a new one (docs/method.md §2, §8).

One definition for every bench (``bench_score.py``, ``bench_calibrate.py``): read the datasets
with h5py in bounded chunks along time, SHA-256 them, then copy the whole file with h5py to a
temporary file, fsync and rename it, as robconf's atomic writes do. The floor runs in a child
process of its own, so its start-up (Python, h5py) is counted as a command's is, and the two are
measured the same way by :func:`run_measured` (wall, CPU user+sys, peak RSS polled).

As a script: ``python bench/_floor.py SRC DEST copy|read [DATASET ...]``; it prints the seconds
of the read + hash part and of the copy part on stderr.
"""

from __future__ import annotations

import hashlib
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

#: bytes read per piece (bounded memory whatever the log's length)
PIECE_BYTES = 32 << 20


def io_floor(src: str | os.PathLike, dest: str | os.PathLike, copy: bool = True,
             datasets: list[str] | None = None) -> tuple[float, float]:
    """Read + SHA-256 ``datasets`` of ``src`` (None: every dataset), then copy it to ``dest``.

    Returns the seconds of the two parts. ``copy`` False: the read and hash alone.
    """
    import h5py  # lazy: the child's start-up is part of the floor, as a command's is

    t0 = time.perf_counter()
    with h5py.File(src, "r") as f:
        names: list[str] = []
        if datasets is None:
            f.visititems(lambda name, obj: names.append(name) if isinstance(obj, h5py.Dataset) else None)
        else:
            names = list(datasets)
        digest = hashlib.sha256()
        for name in names:
            ds = f[name]
            if ds.shape == () or ds.size == 0:  # attributes-like: hashed whole
                digest.update(repr(ds[()]).encode())
                continue
            row = max(1, ds.dtype.itemsize * (ds.size // ds.shape[0]))
            step = max(1, PIECE_BYTES // row)
            if ds.chunks:
                step = max(ds.chunks[0], step // ds.chunks[0] * ds.chunks[0])
            for i in range(0, ds.shape[0], step):
                digest.update(ds[i:i + step].tobytes())
        t1 = time.perf_counter()
        if copy:
            tmp = Path(dest).with_name(f".{Path(dest).name}.tmp")
            with h5py.File(tmp, "w") as out:
                for key, value in f.attrs.items():
                    out.attrs[key] = value
                for key in f:
                    f.copy(f[key], out, name=key)
            with open(tmp, "rb+") as fh:
                os.fsync(fh.fileno())
            os.replace(tmp, dest)
    return t1 - t0, time.perf_counter() - t1


def run_measured(cmd: list[str]) -> dict:
    """Run ``cmd``; wall seconds, CPU seconds (user + sys), peak RSS in MB (polled every 20 ms).

    The child's ``ru_maxrss`` is not used: after fork it counts the parent's pages too.
    """
    import psutil  # lazy: only the benches poll a child's memory

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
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
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd[:6])} ... failed: {err}")
    cpu = after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime
    return {"wall": wall, "cpu": cpu, "rss": peak / 2 ** 20, "stderr": err}


def floor(src: Path, dest: Path, copy: bool = True, datasets: list[str] | None = None) -> dict:
    """The floor in a child process: :func:`run_measured`'s figures plus ``read`` and ``copy`` seconds."""
    res = run_measured([sys.executable, __file__, str(src), str(dest), "copy" if copy else "read", *(datasets or [])])
    read_s, copy_s = (float(x) for x in res["stderr"].split()[-2:])
    Path(dest).unlink(missing_ok=True)
    return {**res, "read": read_s, "copy": copy_s}


def load() -> str:
    """The load averages, for every figure a bench prints."""
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.1f} {five:.1f} {fifteen:.1f} on {os.cpu_count()} CPUs"


if __name__ == "__main__":
    a, b = io_floor(sys.argv[1], sys.argv[2], sys.argv[3] == "copy", sys.argv[4:] or None)
    print(f"{a:.3f} {b:.3f}", file=sys.stderr)
