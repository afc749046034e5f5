"""Benchmark of ``robconf score``: an 8-hour log, 4 components, robot stream at 100 Hz.

Scores at t_step = 0.1 s (288,000 steps) and 0.01 s (2.88 M steps) and prints seconds for

- ``score`` end to end, as the command runs it (:func:`robconf.run_step` with
  :class:`robconf.Score`: open and validate the log, read and hash the signals, sample, ops,
  flows, φ, C, loss, then write the output log atomically: copy, ``/confidence``, fsync, rename),
- this machine's I/O floor measured in the same run: reading the same file with h5py, hashing
  every dataset with SHA-256 and copying it to a new file (fsync, rename), and the ratio of the
  two (target: at most 1.5x),
- the computation alone on a log in memory (:meth:`robconf.Log.from_streams`),
- the φ kernel alone (:func:`robconf.scoring.confidence.advance_phi`, the blocked scan),

and the ratio to a plain per-step Python loop (one pass over the steps doing the sampling,
ops, shapes, conditions, φ, C and loss of docs/method.md §4 per step; at 2.88 M steps it is timed on
the first 10 % and scaled) (``--detail``).

By default it benches ``robconf score LOG -o OUT`` as a process (start-up included) on three specs
of different shape, each alternated with the I/O floor of :mod:`bench._floor` in the same run
(target: at most 1.5x): the bench's own (:data:`SPEC`), a 5-component spec using every op
(:data:`EVERY_OP`) and a vector-heavy one (:data:`VECTORS`: norms, ranges, paths, ages of
vector signals). ``--profile NAME`` prints the cProfile of one spec's run instead.
``--rss 1,8,24`` prints the peak RSS of ``score`` at those lengths instead.
Usage: ``python bench/bench_score.py [--hours 8] [--rounds 3] [--detail] [--profile every_op] [--rss 1,8,24]``.
"""

from __future__ import annotations

import argparse
import math
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _floor import floor, io_floor, load, run_measured  # noqa: E402

from robconf.base import run_step  # noqa: E402
from robconf.io import open_log, write_log  # noqa: E402
from robconf.log import Log  # noqa: E402
from robconf.logdata import LogData, Stream  # noqa: E402
from robconf.scoring.conditions import BoolOp, Name, Neg, Not, Num  # noqa: E402
from robconf.scoring.confidence import Score, advance_phi, compute_confidence, reference_phi  # noqa: E402
from robconf.scoring.spec import read_spec  # noqa: E402

SPEC = """
task: bench
t_step: {t_step}
tau: 0.02
observations:
  mu: {{signal: robot/manipulability}}
  force: {{signal: robot/operator_force, op: norm}}
  path_dev: {{signal: robot/blast_point, op: distance_to_path, path: [[0, 0], [1.2, 0], [1.2, 0.25], [0, 0.25]]}}
  angle: {{signal: robot/blast_angle}}
  blasting: {{signal: robot/blast_button}}
components:
  manipulability:
    critical: true
    penalties: [{{observe: mu, shape: linear, zero: 0.06, full: 0.03}}]
    rewards: [{{observe: mu, shape: linear, zero: 0.06, full: 0.08, max: 0.005}}]
  operator_force:
    penalties: [{{observe: force, shape: linear, zero: 25, full: 45}}]
    rewards: [{{observe: force, shape: linear, zero: 25, full: 18, max: 0.005}}]
  blasting_angle:
    enabled_when: "blasting > 0.5"
    penalties: [{{observe: angle, shape: band, low: 0, high: 15, margin: 15}}]
    rewards: [{{observe: angle, shape: gaussian, center: 5, sigma: 5, max: 0.005}}]
  path_variation:
    enabled_when: "blasting > 0.5"
    penalties: [{{observe: path_dev, shape: linear, zero: 0.03, full: 0.06}}]
    rewards: [{{observe: path_dev, shape: linear, zero: 0.03, full: 0.015, max: 0.005, when: "force < 30"}}]
confidence: {{c_min: 0.3}}
"""


#: five components reading every op (value, abs, norm, delta, rate, accel, deviation,
#: distance_to_path, moving_mean, moving_std, age), conditions on several of them
EVERY_OP = """
task: bench-every-op
t_step: 0.1
tau: 0.02
observations:
  mu: {signal: robot/manipulability}
  mu_rate: {signal: robot/manipulability, op: rate}
  mu_delta: {signal: robot/manipulability, op: delta}
  mu_accel: {signal: robot/manipulability, op: accel}
  mu_std: {signal: robot/manipulability, op: moving_std, window: 2.0}
  force: {signal: robot/operator_force, op: norm}
  force_age: {signal: robot/operator_force, op: age, tol: 0.01}
  path_dev: {signal: robot/blast_point, op: distance_to_path, path: [[0, 0], [1.2, 0], [1.2, 0.25], [0, 0.25]]}
  angle_dev: {signal: robot/blast_angle, op: deviation, expected: 5}
  angle_abs: {signal: robot/blast_angle, op: abs}
  angle_mean: {signal: robot/blast_angle, op: moving_mean, window: 1.0}
  blasting: {signal: robot/blast_button}
components:
  manipulability:
    critical: true
    penalties: [{observe: mu, shape: linear, zero: 0.06, full: 0.03},
                {observe: mu_rate, shape: linear, zero: -0.01, full: -0.05, when: "mu < 0.08"}]
    rewards: [{observe: mu, shape: linear, zero: 0.06, full: 0.08, max: 0.005}]
  smoothness:
    penalties: [{observe: mu_std, shape: exponential, zero: 0.002, full: 0.01},
                {observe: mu_accel, shape: band, low: -1, high: 1, margin: 2}]
    rewards: [{observe: mu_delta, shape: gaussian, center: 0, sigma: 0.001, max: 0.002}]
  operator_force:
    penalties: [{observe: force, shape: sigmoid, mid: 35, width: 5},
                {observe: force_age, shape: step, at: 1.0}]
    rewards: [{observe: force, shape: linear, zero: 25, full: 18, max: 0.005}]
  blasting_angle:
    enabled_when: "blasting > 0.5"
    penalties: [{observe: angle_dev, shape: table, x: [0, 5, 10, 20], y: [0, 0.1, 0.5, 1]}]
    rewards: [{observe: angle_mean, shape: gaussian, center: 5, sigma: 5, max: 0.005},
              {observe: angle_abs, shape: constant, max: 0.0001, when: "angle_abs < 10"}]
  path_variation:
    enabled_when: "blasting > 0.5 and force < 40"
    penalties: [{observe: path_dev, shape: linear, zero: 0.03, full: 0.06}]
    rewards: [{observe: path_dev, shape: linear, zero: 0.03, full: 0.015, max: 0.005, when: "force < 30"}]
confidence: {c_min: 0.3}
"""

#: vector signals: norms of whole vectors and of ranges, paths of ranges, ages of vectors
VECTORS = """
task: bench-vectors
t_step: 0.1
tau: 0.02
observations:
  force: {signal: robot/operator_force, op: norm}
  force_xy: {signal: "robot/operator_force[0:2]", op: norm}
  force_z: {signal: "robot/operator_force[2]"}
  force_age: {signal: robot/operator_force, op: age, tol: 0.01}
  point_age: {signal: robot/blast_point, op: age, tol: 0.001}
  path_dev: {signal: robot/blast_point, op: distance_to_path, path: [[0, 0], [1.2, 0], [1.2, 0.25], [0, 0.25]]}
  x_dev: {signal: "robot/blast_point[0:1]", op: distance_to_path, path: [[0], [1.2]]}
  point: {signal: robot/blast_point, op: norm}
components:
  force:
    penalties: [{observe: force, shape: linear, zero: 25, full: 45},
                {observe: force_xy, shape: linear, zero: 20, full: 40}]
    rewards: [{observe: force_z, shape: band, low: 2, high: 6, margin: 2, max: 0.005}]
  sensors:
    critical: true
    penalties: [{observe: force_age, shape: step, at: 1.0}, {observe: point_age, shape: step, at: 1.0}]
    rewards: [{observe: force_age, shape: step, at: 0.5, above: false, max: 0.005}]
  path:
    penalties: [{observe: path_dev, shape: linear, zero: 0.03, full: 0.06},
                {observe: x_dev, shape: linear, zero: 0.05, full: 0.1}]
    rewards: [{observe: point, shape: linear, zero: 0.5, full: 1.0, max: 0.005}]
confidence: {c_min: 0.3}
"""


def make_signals(hours: float, rate: float = 100.0, seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    n = int(hours * 3600 * rate)
    t = np.arange(n) / rate + rng.uniform(-0.1, 0.1, n) / rate
    walk = lambda sd: np.cumsum(rng.normal(0, sd, n))  # noqa: E731
    mu = 0.09 + 0.03 * np.sin(t / 40) + 0.002 * rng.standard_normal(n)
    force = np.c_[12 + 10 * np.sin(t / 13), rng.normal(0, 3, n), rng.normal(4, 1, n)]
    s = (t * 0.05) % 2.9
    point = np.c_[np.minimum(s, 1.2), np.clip(s - 1.2, 0, 0.25)] + rng.normal(0, 0.01, (n, 2))
    angle = np.abs(5 + 8 * np.sin(t / 17) + rng.normal(0, 1, n))
    button = ((t % 60) < 45).astype(np.uint8)
    mu[rng.random(n) < 0.001] = np.nan
    del walk
    return {"robot/manipulability": (t, mu), "robot/operator_force": (t, force), "robot/blast_point": (t, point),
            "robot/blast_angle": (t, angle), "robot/blast_button": (t, button)}


# --------------------------------------------------------------------------- plain per-step loop
def _truth(node, env) -> bool:
    if isinstance(node, (Num, Name, Neg)):
        v = _val(node, env)
        return v == v and v != 0
    if isinstance(node, Not):
        return not _truth(node.operand, env)
    if isinstance(node, BoolOp):
        if node.op == "and":
            return all(_truth(c, env) for c in node.operands)
        return any(_truth(c, env) for c in node.operands)
    vals = [_val(c, env) for c in node.operands]
    for a, op, b in zip(vals[:-1], node.ops, vals[1:]):
        if a != a or b != b:
            return False
        ok = {"<": a < b, "<=": a <= b, ">": a > b, ">=": a >= b, "==": a == b, "!=": a != b}[op]
        if not ok:
            return False
    return True


def _val(node, env) -> float:
    if isinstance(node, Num):
        return node.value
    if isinstance(node, Name):
        return env[node.name]
    if isinstance(node, Neg):
        return -_val(node.operand, env)
    return 1.0 if _truth(node, env) else 0.0


def _shape(shape, x, m, p):
    if x != x:
        return math.nan
    if shape == "linear":
        return m * min(max((x - p["zero"]) / (p["full"] - p["zero"]), 0.0), 1.0)
    if shape == "band":
        d = p["low"] - x if x < p["low"] else (x - p["high"] if x > p["high"] else 0.0)
        return m * min(d / p["margin"], 1.0)
    if shape == "gaussian":
        return m * math.exp(-0.5 * ((x - p["center"]) / p["sigma"]) ** 2)
    raise ValueError(shape)


def plain_loop(spec, signals: dict, max_steps: int | None = None) -> np.ndarray:
    """A straightforward per-step implementation of docs/method.md §4 (latest-sample ops used by the bench spec)."""
    obs = spec.observations
    # plain Python lists: the loop should not pay numpy's per-element overhead
    signals = {o.signal: (signals[o.signal][0].tolist(), signals[o.signal][1].tolist()) for o in obs.values()}
    times = {o.signal: signals[o.signal][0] for o in obs.values()}
    t0 = max(t[0] for t in times.values())
    t_end = min(t[-1] for t in times.values())
    K = int(math.floor((t_end - t0) / spec.t_step + 1e-9)) + 1
    if max_steps:
        K = min(K, max_steps)
    comps = list(spec.components.values())
    phi = [c.initial for c in comps]
    crit = [c.critical for c in comps]
    wsum = sum(c.weight for c in comps if not c.critical)
    c_min = spec.confidence.c_min
    ptr = {a: 0 for a in times}
    out = np.empty(K)

    def conf(ph):
        prod, br = 1.0, 0.0
        for j, c in enumerate(comps):
            if crit[j]:
                prod *= ph[j]
            else:
                br += c.weight / wsum * ph[j]
        return prod * (c_min + (1 - c_min) * br) if wsum else prod

    for k in range(K):
        tk = t0 + k * spec.t_step
        env = {}
        for name, o in obs.items():
            t, v = signals[o.signal]
            i = ptr[o.signal]
            while i + 1 < len(t) and t[i + 1] <= tk:
                i += 1
            ptr[o.signal] = i
            x = v[i]
            if o.op == "norm":
                x = math.sqrt(sum(float(c) * float(c) for c in x))
            elif o.op == "distance_to_path":
                px, py = float(x[0]), float(x[1])
                best = math.inf
                path = o.path
                for a, b in zip(path[:-1], path[1:]):
                    abx, aby = b[0] - a[0], b[1] - a[1]
                    L = abx * abx + aby * aby
                    u = min(max(((px - a[0]) * abx + (py - a[1]) * aby) / L, 0.0), 1.0)
                    dx, dy = px - a[0] - u * abx, py - a[1] - u * aby
                    best = min(best, math.sqrt(dx * dx + dy * dy))
                x = best if px == px and py == py else math.nan
            env[name] = float(x)
        if k > 0:
            for j, c in enumerate(comps):
                if c.enabled is not None and not _truth(c.enabled.tree, env):
                    continue
                flow = 0.0
                for kind, _, arc in c.arcs():
                    if arc.condition is not None and not _truth(arc.condition.tree, env):
                        continue
                    a = _shape(arc.shape, env[arc.observe], spec.arc_max(arc), arc.params())
                    if a == a:
                        flow += a if kind == "rewards" else -a
                phi[j] = min(max(phi[j] + flow, 0.0), 1.0)
        C = conf(phi)
        for j in range(len(comps)):  # loss, as score computes it
            saved = phi[j]
            phi[j] = 1.0
            conf(phi)
            phi[j] = saved
        out[k] = C
    return out


#: runs of the floor and of score end to end, alternately; the best of each is compared
ROUNDS = 3


def peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def read_signals(path: Path, spec) -> None:
    """What score reads of the log, through the validated, hashing reader."""
    with open_log(path) as reader:
        for address in {o.signal for o in spec.observations.values()}:
            reader.read_signal(address)


def timed(fn, *args, **kwargs):
    """(wall seconds, CPU seconds, result)."""
    t, c = time.perf_counter(), time.process_time()
    out = fn(*args, **kwargs)
    return time.perf_counter() - t, time.process_time() - c, out


def write_bench_log(path: Path, hours: float) -> dict:
    signals = make_signals(hours)
    robot = Stream(signals["robot/manipulability"][0], {k.split("/")[1]: v for k, (_, v) in signals.items()})
    write_log(path, LogData({"robot": robot}, {"scenario": "bench"}))
    os.sync()  # the log just written is not flushed while the floor and score are timed
    return signals


#: the three specs benched against the floor
SPECS = {"bench": SPEC.format(t_step=0.1), "every_op": EVERY_OP, "vectors": VECTORS}


def score_cmd(path: Path, spec_file: Path, out: Path) -> list[str]:
    return [sys.executable, "-m", "robconf_cli.main", "score", str(path), "--task", str(spec_file), "-o", str(out),
            "--quiet"]


def against_floor(hours: float, rounds: int, names: list[str]) -> None:
    """``robconf score`` as a process on each spec, alternated with the floor, best of ``rounds``."""
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        path, out, copy = folder / "bench.h5", folder / "scored.h5", folder / "copy.h5"
        t = time.perf_counter()
        write_bench_log(path, hours)
        print(f"log: {hours:g} h at 100 Hz, 5 signals, {path.stat().st_size / 1e6:.0f} MB "
              f"({time.perf_counter() - t:.0f} s to write); {load()}", flush=True)
        print(f"{'spec':10s} {'score wall':>10s} {'CPU':>7s} {'RSS MB':>7s} | {'floor wall':>10s} {'CPU':>7s} | "
              f"{'ratio wall':>10s} {'CPU':>6s} | load")
        for name in names:
            spec_file = folder / f"{name}.yaml"
            spec_file.write_text(SPECS[name])
            floors, scores = [], []
            for _ in range(rounds):
                floors.append(floor(path, copy))
                scores.append(run_measured(score_cmd(path, spec_file, out)))
                out.unlink(missing_ok=True)
            fw, fc = min(f["wall"] for f in floors), min(f["cpu"] for f in floors)
            sw, sc = min(r["wall"] for r in scores), min(r["cpu"] for r in scores)
            rss = max(r["rss"] for r in scores)
            print(f"{name:10s} {sw:9.2f}s {sc:6.2f}s {rss:7.0f} | {fw:9.2f}s {fc:6.2f}s | {sw / fw:9.2f}x "
                  f"{sc / fc:5.2f}x | {os.getloadavg()[0]:.1f}", flush=True)
        print(f"(best of {rounds} runs each, alternated; target <= 1.5x the floor)")


def rss_table(hours_list: list[float], names: list[str]) -> None:
    """Peak RSS of ``robconf score`` (a process) on logs of each length (docs/method.md §8: flat)."""
    print(f"peak RSS of robconf score, 100 Hz, 5 signals; {load()}")
    print(f"{'hours':>6s} {'log MB':>7s} " + " ".join(f"{n:>10s}" for n in names))
    for hours in hours_list:
        with tempfile.TemporaryDirectory() as tmp:
            folder = Path(tmp)
            path, out = folder / "bench.h5", folder / "scored.h5"
            write_bench_log(path, hours)
            cells = []
            for name in names:
                spec_file = folder / f"{name}.yaml"
                spec_file.write_text(SPECS[name])
                cells.append(run_measured(score_cmd(path, spec_file, out))["rss"])
                out.unlink(missing_ok=True)
            print(f"{hours:6g} {path.stat().st_size / 1e6:7.0f} " + " ".join(f"{c:8.0f}MB" for c in cells), flush=True)


def profile(hours: float, name: str) -> None:
    """cProfile of score on one spec, in this process (the imports counted once)."""
    import cProfile
    import pstats

    with tempfile.TemporaryDirectory() as tmp:
        path, out = Path(tmp) / "bench.h5", Path(tmp) / "scored.h5"
        write_bench_log(path, hours)
        spec = read_spec(SPECS[name])
        prof = cProfile.Profile()
        prof.enable()
        run_step(Score(task=spec), path, out)
        prof.disable()
        pstats.Stats(prof).sort_stats("tottime").print_stats(25)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--hours", type=float, default=8.0)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--spec", action="append", choices=list(SPECS), help="bench only these (default: all three)")
    ap.add_argument("--detail", action="store_true", help="the in-process breakdown on the bench's own spec")
    ap.add_argument("--profile", choices=list(SPECS), help="print the cProfile of one spec's run")
    ap.add_argument("--rss", default=None, help="peak-RSS table at these lengths in hours, e.g. 1,8,24")
    args = ap.parse_args()
    if args.rss:
        rss_table([float(h) for h in args.rss.split(",")], args.spec or list(SPECS))
    elif args.profile:
        profile(args.hours, args.profile)
    elif args.detail:
        detail(args.hours)
    else:
        against_floor(args.hours, args.rounds, args.spec or list(SPECS))


def detail(hours: float) -> None:
    print(f"machine: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f} (wall times scale with the load)")
    args = argparse.Namespace(hours=hours)
    t = time.perf_counter()
    signals = make_signals(args.hours)
    n = len(signals["robot/manipulability"][0])
    print(f"log: {args.hours:g} h, robot stream at 100 Hz ({n:,} samples; 5 signals), 4 components "
          f"({time.perf_counter() - t:.1f} s to generate)")
    robot = Stream(signals["robot/manipulability"][0], {k.split("/")[1]: v for k, (_, v) in signals.items()})
    memory = Log.from_streams({"robot": robot})
    with tempfile.TemporaryDirectory() as tmp:
        path, out, copy = Path(tmp) / "bench.h5", Path(tmp) / "scored.h5", Path(tmp) / "copy.h5"
        write_log(path, LogData({"robot": robot}, {"scenario": "bench"}))
        os.sync()  # the log just written is not flushed while the floor and score are timed
        print(f"HDF5 log: {path.stat().st_size / 1e6:.0f} MB in {tmp}")
        for t_step in (0.1, 0.01):
            spec = read_spec(SPEC.format(t_step=t_step))
            floors, scores = [], []
            for _ in range(ROUNDS):  # alternately, best of each: the disk's own noise is large
                floors.append(timed(io_floor, path, copy)[:2])
                t_file, c_file, res = timed(run_step, Score(task=spec), path, out)
                scores.append((t_file, c_file))
            (t_floor, c_floor), (t_file, c_file) = min(floors), min(scores)
            K = len(res.time)
            out_mb = out.stat().st_size / 1e6
            t_io, c_io, _ = timed(read_signals, path, spec)
            t_mem, c_mem, res2 = timed(compute_confidence, spec, memory)
            d_in, d_out, en = np.zeros((K - 1, 4)), np.zeros((K - 1, 4)), np.ones((K - 1, 4), bool)
            rng = np.random.default_rng(1)
            d_in[:] = rng.uniform(0, 0.02, d_in.shape)
            d_out[:] = rng.uniform(0, 0.02, d_out.shape)
            _, t_kernel, _ = timed(advance_phi, np.ones(4), d_in, d_out, en)
            sub = K if K <= 300_000 else K // 10
            t_loop, c_loop, loop_C = timed(plain_loop, spec, signals, max_steps=sub)
            t_loop, c_loop = t_loop * (K / sub), c_loop * (K / sub)
            assert np.allclose(loop_C, res2.C[:sub], atol=1e-9), "plain loop and score disagree"
            np.testing.assert_array_equal(res.C, res2.C)  # the log on disk and in memory score alike
            _, t_ref_kernel, _ = timed(reference_phi, np.ones(4), d_in[:sub], d_out[:sub], en[:sub])
            t_ref_kernel *= K / sub
            scaled = "" if sub == K else f" (timed on {sub:,} steps, scaled)"
            print(f"\nt_step {t_step:g} s: {K:,} steps, output log {out_mb:.0f} MB")
            print(f"  (best of {ROUNDS} runs each)")
            print(f"  score end to end (read, compute, write): {t_file:7.3f} s wall, {c_file:6.3f} s CPU "
                  f"({c_loop / c_file:6.1f}x less CPU than the plain loop)")
            print(f"  I/O floor: h5py read + SHA-256 + copy  : {t_floor:7.3f} s wall, {c_floor:6.3f} s CPU "
                  "(fsync, rename)")
            print(f"  ratio to the floor                     : {t_file / t_floor:7.2f}x wall (target <= 1.5x), "
                  f"{c_file / c_floor:.2f}x CPU")
            print(f"    reading the signals (read + SHA-256)  : {t_io:7.3f} s wall, {c_io:6.3f} s CPU")
            print(f"  compute on a log in memory             : {t_mem:7.3f} s wall, {c_mem:6.3f} s CPU "
                  f"({c_loop / c_mem:6.1f}x)")
            print(f"  plain per-step loop                    : {t_loop:7.3f} s wall, {c_loop:6.3f} s CPU{scaled}")
            print(f"  φ kernel advance_phi                   : {t_kernel:7.3f} s CPU vs per-step φ loop "
                  f"{t_ref_kernel:.3f} s ({t_ref_kernel / t_kernel:.1f}x){scaled}")
            print(f"  C agrees with the plain loop to 1e-9; peak RSS so far {peak_mb():.0f} MB")
            del res, res2


if __name__ == "__main__":
    main()
