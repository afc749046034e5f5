"""robconf live latency at 10x replay, on the loopback interface only.

``robconf replay`` (a subprocess) publishes a simulated role-change log (100 Hz) at
``--speed``; a :class:`robconf.live.LiveSession` in this process scores it and publishes each
update step. Prints, in ms:

- ``arrival -> published``: from the poll that read the sample completing a step to that
  step's push on the outlet (the session's own ``latency``);
- ``sent -> published``: from the replay's push of that sample (its stamp mapped back to the
  sending time: T0 + (ts − T0)/speed) to the step's push, i.e. including LSL transport and the
  time the sample waited in the inlet's buffer.

Both over all steps and in steady state (after the first second: the first poll also reads the
samples queued while the inlet connected). Target: p99 < 5 ms. liblsl is kept on 127.0.0.1
(``LSLAPICFG`` points at :data:`robconf.live.LOOPBACK_CONFIG`, set before pylsl is imported).
Usage: .venv/bin/python bench/bench_live.py [--speed 10] [--duration 60]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import uuid
from pathlib import Path

import numpy as np

from robconf.live import write_loopback_config

TMP = Path(tempfile.mkdtemp(prefix="robconf-bench-live-"))
CFG = write_loopback_config(TMP / "lsl_api.cfg", session_id=f"robconf-bench-{uuid.uuid4().hex}")
os.environ["LSLAPICFG"] = str(CFG)  # before anything imports pylsl

from robconf.io import write_log  # noqa: E402
from robconf.live import LiveSession  # noqa: E402
from robconf.scoring.spec import read_spec  # noqa: E402
from robconf.simulation import simulate  # noqa: E402

SPEC = Path(__file__).resolve().parents[1] / "configs" / "role-change.yaml"


def percentiles(ms: np.ndarray) -> str:
    return f"p50 {np.percentile(ms, 50):6.3f}  p99 {np.percentile(ms, 99):6.3f}  max {ms.max():7.3f}  (n={len(ms)})"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speed", type=float, default=10.0)
    ap.add_argument("--duration", type=float, default=60.0, help="seconds of recording replayed")
    args = ap.parse_args()
    log_path = TMP / "run.h5"
    write_log(log_path, simulate("role-change", seed=1, duration=args.duration, operator="poor"))
    spec = read_spec(SPEC)
    session = LiveSession(spec, f"robconf-bench-{uuid.uuid4().hex[:6]}")
    rep = subprocess.Popen([sys.executable, "-m", "robconf_cli.main", "replay", str(log_path), "--lsl",
                            "--speed", str(args.speed), "--wait", "30", "-q"])
    session.open({"robot": "robot"}, timeout=30)
    session.run(stop=lambda: rep.poll() is not None)
    live = session.live_result()
    inlet = session.inlets[0]
    t = np.array(inlet.times)
    # the sample completing step k: the first one after t_k (the last step: completed at finish)
    idx = np.searchsorted(t, live.time, side="right")
    ok = idx < len(t)
    t0 = t[0]
    sent = t0 + (t[idx[ok]] - t0) / args.speed
    e2e = (live.published[ok] - sent) * 1e3
    lat = live.latency[ok] * 1e3
    steady = live.published[ok] > live.published[0] + 1.0
    print(f"robconf live, role-change log {args.duration:g} s at {args.speed:g}x: {len(live.time)} steps, "
          f"{len(t)} samples")
    print(f"  arrival -> published, all    : {percentiles(lat)}")
    print(f"  arrival -> published, steady : {percentiles(lat[steady])}")
    print(f"  sent    -> published, all    : {percentiles(e2e)}")
    print(f"  sent    -> published, steady : {percentiles(e2e[steady])}")
    print(f"  load average: {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} {os.getloadavg()[2]:.2f} "
          f"on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
