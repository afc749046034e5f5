"""Online scorer latency: median and p99 per update step for a 4-component spec.

Prints, in-process on this machine:

- ``step``: one update step from observation values (arc flows, φ, C, ω terms, Ω, leader);
- ``step+loss``: the same with the per-component attribution (what ``score --stream`` prints);
- ``update``: one raw sample fed (most samples only buffer; the sample that crosses a grid
  step also computes the observations and the step), and per grid step;
- ``stream``: ``run_stream`` throughput on JSON lines (parse, step, JSON out).

The thesis's robot updates every 100 ms; the target is median < 50 µs, p99 < 200 µs.
Usage: .venv/bin/python bench/bench_online.py [--steps 20000]
"""

from __future__ import annotations

import argparse
import gc
import io
import json
import os
import time

import numpy as np

from robconf.log import Log
from robconf.scoring.online import OnlineScorer, iter_samples, run_stream
from robconf.scoring.spec import read_spec

SPEC = """
task: bench-4
t_step: 0.1
tau: 0.02
observations:
  mu:       {signal: robot/mu}
  mu_rate:  {signal: robot/mu, op: rate}
  force:    {signal: robot/F_H, op: norm}
  dev:      {signal: robot/point, op: distance_to_path, path: [[0, 0], [0.5, 0], [0.5, 0.5]]}
  blasting: {signal: robot/button}
components:
  manipulability:
    critical: true
    enabled_when: "blasting > 0.5"
    penalties:
      - {observe: mu, shape: linear, zero: 0.05, full: 0.02}
      - {observe: mu_rate, shape: linear, zero: -0.01, full: -0.05, when: "mu < 0.08"}
    rewards:
      - {observe: mu, shape: linear, zero: 0.05, full: 0.10, max: 0.01}
  path:
    critical: true
    penalties: [{observe: dev, shape: linear, zero: 0.03, full: 0.06}]
    rewards: [{observe: dev, shape: linear, zero: 0.03, full: 0.01, max: 0.005}]
  operator_force:
    weight: 0.5
    penalties: [{observe: force, shape: sigmoid, mid: 40, width: 5}]
    rewards: [{observe: force, shape: band, low: 0, high: 30, margin: 10, max: 0.005}]
  steadiness:
    weight: 1.0
    penalties: [{observe: mu_rate, shape: gaussian, center: 0.2, sigma: 0.05}]
    rewards: [{observe: mu, shape: constant, max: 0.002}]
"""


def signals(seconds: float, rate: float = 100.0, seed: int = 0):
    rng = np.random.default_rng(seed)
    t = np.arange(0, seconds, 1 / rate)
    n = len(t)
    return {
        "robot/mu": (t, 0.08 + 0.03 * np.sin(t / 3) + rng.normal(0, 0.003, n)),
        "robot/F_H": (t, rng.normal(10, 8, (n, 3))),
        "robot/point": (t, np.cumsum(rng.normal(0, 0.002, (n, 2)), axis=0)),
        "robot/button": (t, (np.sin(t / 7) > -0.5).astype(float)),
    }


def stats(samples_s: list[float]) -> str:
    us = np.asarray(samples_s) * 1e6
    return f"median {np.median(us):7.1f} µs   p99 {np.percentile(us, 99):7.1f} µs   max {us.max():8.1f} µs"


def timed(fn, *args):
    """(wall seconds, CPU seconds of this thread, result): on a shared machine the thread's
    CPU time is what the step costs on a core of its own; wall time adds the waits for one."""
    w0, c0 = time.perf_counter(), time.thread_time()
    out = fn(*args)
    return time.perf_counter() - w0, time.thread_time() - c0, out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=20000)
    args = ap.parse_args()
    spec = read_spec(SPEC)
    seconds = args.steps * spec.t_step
    sig = signals(seconds)
    robot = {"time": sig["robot/mu"][0], **{k.split("/")[1]: v for k, (_, v) in sig.items()}}  # one stream
    feed = list(iter_samples(Log.from_streams({"robot": robot}), sorted(sig)))
    print(f"spec: {len(spec.components)} components, {sum(len(c.penalties) + len(c.rewards) for c in spec.components.values())} arcs, "
          f"{len(spec.observations)} observations; {args.steps} update steps; load average {os.getloadavg()[0]:.1f}")

    # observation values of every step, computed once (step() is what a controller calls per step)
    scorer = OnlineScorer(spec)
    obs = []
    for t, s in feed:
        obs += [r.observations for r in scorer.update(t, s)]
    gc.disable()
    for label, loss in (("step", False), ("step+loss", True)):
        sc = OnlineScorer(spec, loss=loss)
        wall, cpu = [], []
        for i, values in enumerate(obs):
            w, c, _ = timed(sc.step, values, i * spec.t_step)
            wall.append(w)
            cpu.append(c)
        print(f"{label:10s} wall {stats(wall[50:])}")
        print(f"{'':10s} CPU  {stats(cpu[50:])}")

    # where a step's time goes: the kernels it calls, each timed alone on the same steps
    from robconf.scoring import confidence as conf

    sc = OnlineScorer(spec, loss=True)
    plan, cw = sc._plan, sc._weights
    phi = list(sc._initial)
    parts: dict[str, list[float]] = {"flow plan": [], "phi_step": [], "C": [], "C + loss": [], "roles": []}
    roles = sc.roles
    for i, values in enumerate(obs):
        _, c, (inflow, outflow, enabled, _) = timed(plan.step, values)
        parts["flow plan"].append(c)
        _, c, phi = timed(lambda: [conf.phi_step(p, a, b, e) for p, a, b, e in zip(phi, inflow, outflow, enabled)])
        parts["phi_step"].append(c)
        _, c, (C, _) = timed(conf.confidence_step, phi, cw, False)
        parts["C"].append(c)
        _, c, _ = timed(conf.confidence_step, phi, cw, True)
        parts["C + loss"].append(c)
        _, c, _ = timed(roles.step, i * spec.t_step, C)
        parts["roles"].append(c)
    print("  breakdown (CPU median per step): " + ", ".join(
        f"{k} {np.median(np.asarray(v[50:])) * 1e6:.1f} µs" for k, v in parts.items()))

    sc = OnlineScorer(spec)
    wall, cpu, step_wall, step_cpu = [], [], [], []
    for t, s in feed:
        w, c, out = timed(sc.update, t, s)
        wall.append(w)
        cpu.append(c)
        if out:
            step_wall.append(w / len(out))
            step_cpu.append(c / len(out))
    print(f"{'update':10s} wall {stats(wall)}   (per raw sample, {len(feed)} samples at 100 Hz)")
    print(f"{'':10s} CPU  {stats(cpu)}")
    print(f"{'  crossing':10s} wall {stats(step_wall)}   (samples that complete a grid step, per step)")
    print(f"{'':10s} CPU  {stats(step_cpu)}")
    gc.enable()

    lines = []
    for t, s in feed[: min(len(feed), 20000)]:
        lines.append(json.dumps({"t": t, **{k: (v.tolist() if np.ndim(v) else float(v)) for k, v in s.items()}}) + "\n")
    out, err = io.StringIO(), io.StringIO()
    t0 = time.perf_counter()
    counts = run_stream(spec, lines, out, err)
    dt = time.perf_counter() - t0
    print(f"{'stream':10s} {len(lines) / dt:,.0f} lines/s, {counts['steps'] / dt:,.0f} steps/s "
          f"({dt / counts['steps'] * 1e6:.0f} µs per step incl. JSON in/out)")


if __name__ == "__main__":
    main()
