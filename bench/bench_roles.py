"""Benchmark of the role-change step (issue 6): 2.88 M confidence samples in under 1 s.

2.88 M samples is 8 hours of confidence at the thesis's 10 Hz update (t_step 0.1 s).
Prints the time of the windows, the ω terms and the leader decision (the whole of
``robconf.role_change.compute_roles``), its throughput, the number of changes, the time of a
7-value ``c_thresh`` sweep and the peak memory of the process.

Run: .venv/bin/python bench/bench_roles.py
"""

from __future__ import annotations

import resource
import time

import numpy as np

from robconf.role_change import RoleParams, compute_roles
from robconf.role_change.sweep import sweep


def confidence_trace(n: int, seed: int = 0) -> np.ndarray:
    """A long confidence trace: mostly high, with drops and recoveries like a poor operator's."""
    rng = np.random.default_rng(seed)
    steps = rng.normal(0.0, 0.01, n)
    steps[rng.random(n) < 0.002] -= 0.3  # occasional sharp drops
    C = np.empty(n)
    c = 1.0
    # a bounded random walk that recovers: done in blocks with cumsum + clip (approximate, fast)
    block = 4096
    for start in range(0, n, block):
        walk = c + np.cumsum(steps[start:start + block] + 0.002)
        walk = np.clip(walk, 0.0, 1.0)
        C[start:start + block] = walk
        c = walk[-1]
    return C


def main() -> None:
    n = 2_880_000
    t = np.arange(n) * 0.1
    C = confidence_trace(n)
    p = RoleParams()
    compute_roles(t[:10_000], C[:10_000], p)  # warm-up (imports, allocation)
    best, best_cpu = np.inf, np.inf
    for _ in range(5):  # best of 5: the machine is shared, the best run is the code's own cost
        t0, c0 = time.perf_counter(), time.process_time()
        res = compute_roles(t, C, p)
        best = min(best, time.perf_counter() - t0)
        best_cpu = min(best_cpu, time.process_time() - c0)
    print(f"samples              {n:,} (8 h at 10 Hz)")
    print(f"compute_roles        {best:.3f} s wall, {best_cpu:.3f} s CPU  "
          f"({n / best / 1e6:.1f} M samples/s)  [target < 1 s]")
    print(f"changes              {len(res.change_index):,} "
          f"({int(np.sum(res.leader[res.change_index] == 1)):,} to robot)")
    pd = RoleParams(min_dwell=5.0, hysteresis=10.0)
    c0 = time.process_time()
    res_d = compute_roles(t, C, pd)
    print(f"with h=10, dwell 5 s {time.process_time() - c0:.3f} s CPU  ({len(res_d.change_index):,} changes)")
    plist = [RoleParams(c_thresh=c) for c in np.arange(0.2, 0.81, 0.1)]
    c0 = time.process_time()
    rows = sweep(t, C, plist)
    print(f"sweep c_thresh x7    {time.process_time() - c0:.3f} s CPU  "
          f"(changes {[r['changes'] for r in rows]})")
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak memory          {peak_mb:.0f} MB (process, includes the {C.nbytes * 2 / 1e6:.0f} MB of input)")


if __name__ == "__main__":
    main()
