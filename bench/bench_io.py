"""Write and read a one-hour 100 Hz grip log (32x32 cells), printing MB/s and peak memory.

Each phase runs in its own process so its peak resident memory is its own; the half-hour run
beside the one-hour run shows that memory does not grow with the log's length.
Usage: python bench/bench_io.py [--minutes 60]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

PHASE = r"""
import json, resource, sys, time
import numpy as np
from robconf.io import open_log, write_result
phase, path, frames = sys.argv[1], sys.argv[2], int(sys.argv[3])
t0 = time.perf_counter()
nbytes = 0
if phase == "write":
    rng = np.random.default_rng(0)
    block = rng.integers(0, 128, (4000, 32, 32)).astype(np.uint8)
    with write_result(None, path) as out:
        p = out.appender("streams/grip/pressure", "uint8", (32, 32))
        t = out.appender("streams/grip/time", "float64")
        for start in range(0, frames, len(block)):
            n = min(len(block), frames - start)
            p.append(block[:n])
            t.append((start + np.arange(n)) / 100.0)
            nbytes += block[:n].nbytes + 8 * n
else:
    with open_log(path) as r:
        for tc, vc in r.iter_signal("grip/pressure"):
            nbytes += vc.nbytes + tc.nbytes
elapsed = time.perf_counter() - t0
print(json.dumps({"seconds": elapsed, "bytes": nbytes, "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def run_phase(phase: str, path: Path, frames: int) -> dict:
    out = subprocess.run([sys.executable, "-c", PHASE, phase, str(path), str(frames)], capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--minutes", type=float, default=60.0)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(dir=".") as tmp:
        for minutes in (args.minutes / 2, args.minutes):
            frames = int(minutes * 60 * 100)
            path = Path(tmp) / f"grip-{minutes:g}min.h5"
            w = run_phase("write", path, frames)
            r = run_phase("read", path, frames)
            size_mb = path.stat().st_size / 1e6
            print(
                f"{minutes:5.1f} min grip log ({frames} frames, 32x32 uint8, {size_mb:.0f} MB): "
                f"write {w['bytes'] / 1e6 / w['seconds']:.0f} MB/s (peak {w['peak_rss_mb']:.0f} MB), "
                f"read {r['bytes'] / 1e6 / r['seconds']:.0f} MB/s (peak {r['peak_rss_mb']:.0f} MB)"
            )
            path.unlink()


if __name__ == "__main__":
    main()
