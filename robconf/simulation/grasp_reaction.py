"""Simulated ``grasp-reaction`` logs: collaborative blasting with reactions in the grasp force.

The scene of thesis ch. 3.3 (Experiment 1 and 2): a person guides the blasting robot by a
handlebar. A load cell measures the force the human applies, ``robot/F_H`` (N); the robot
adds a virtual guidance force ``robot/F_R`` (N) that keeps the blast point on its path; the
grip sensor gives the grasp force ``grip/force`` (N, already converted from the sensor's
counts). Two kinds of event happen at known times:

``unexpected`` (Experiment 1, robot misbehaviour)
    ``F_R`` jumps by several newtons within a few tens of ms. The handlebar pushes on the
    hand, so ``F_H`` follows 30–80 ms later (the human's arm resists), and 100–300 ms after
    the jump the human tightens the grip sharply: ``F_G`` rises by 30–100 % in 60–200 ms,
    stays up for a fraction of a second to about two seconds and relaxes.
``human_initiated`` (Experiment 2, the human changes the task)
    The human starts pushing the robot somewhere else: ``F_H`` changes first (ramp of
    0.15–0.4 s), the grip tightens 50–200 ms later (20–60 %), and the guidance force ``F_R``
    answers the deviation from the path only afterwards (0.3–0.6 s after ``F_H``).

Between events the signals are what such a recording looks like: a grasp baseline of 8–15 N
with a slow drift, small physiological grip fluctuations and white sensor noise; ``F_H``
wanders slowly around the pushing force; ``F_R`` makes small smooth guidance corrections.

The ground truth is the table ``/truth/reactions`` with one row per event: ``time`` (the
cause: the robot's jump or the human's change), ``kind``, ``onset`` (start of the grip rise),
``peak_time``, ``increase`` (N), ``increase_pct``, ``latency`` (onset minus the robot's jump,
NaN for human-initiated changes) and ``human_latency`` (onset minus the change of F_H).
"""

from __future__ import annotations

import numpy as np

from ..exceptions import UsageError
from ..logdata import LogData, Stream, Table

__all__ = ["simulate_grasp_reaction"]

KINDS = ("unexpected", "human_initiated")


def _smoothstep(u: np.ndarray) -> np.ndarray:
    """0 before 0, 1 after 1, a raised cosine in between (a smooth rise)."""
    u = np.clip(u, 0.0, 1.0)
    return 0.5 - 0.5 * np.cos(np.pi * u)


def _pulse(t: np.ndarray, start: float, rise: float, hold: float, fall: float) -> np.ndarray:
    """A smooth trapezoid of height 1: rises from ``start`` over ``rise``, holds, falls over ``fall``."""
    up = _smoothstep((t - start) / rise)
    down = _smoothstep((t - (start + rise + hold)) / fall)
    return up - down


def _add_pulse(x: np.ndarray, t: np.ndarray, amp: float, start: float, rise: float, hold: float, fall: float) -> None:
    """``x += amp · _pulse(...)`` on the samples the pulse touches only (long logs stay fast)."""
    a, b = np.searchsorted(t, [start, start + rise + hold + fall])
    x[a:b] += amp * _pulse(t[a:b], start, rise, hold, fall)


def _slow_noise(
    rng: np.random.Generator, t: np.ndarray, sd: float, f_lo: float, f_hi: float, n: int = 12
) -> np.ndarray:
    """A band-limited random signal of about ``sd``: a sum of sinusoids with random phases."""
    if sd == 0:
        return np.zeros_like(t)
    freqs = rng.uniform(f_lo, f_hi, n)
    phases = rng.uniform(0, 2 * np.pi, n)
    amps = rng.uniform(0.5, 1.0, n)
    out = np.zeros_like(t)
    for a, f, p in zip(amps, freqs, phases):  # per component (12), not per sample: memory stays at one signal
        out += a * np.sin(2 * np.pi * f * t + p)
    return out * (sd / np.sqrt(0.5 * np.sum(amps**2)))


def _event_times(rng: np.random.Generator, duration: float, spacing: float, lead: float) -> np.ndarray:
    """Event times from ``lead`` to ``duration - lead``, at least ``spacing`` apart (jittered grid)."""
    usable = duration - 2 * lead
    n = int(usable // spacing)
    if n < 1 and usable > 0:
        n = 1  # a short recording still gets one event
    if n < 1:
        return np.zeros(0)
    slots = lead + spacing * np.arange(n)
    jitter = min(0.4 * spacing, max(0.0, usable - spacing * (n - 1)))
    return slots + rng.uniform(0.0, jitter, n)


def _release_periods(rng: np.random.Generator, t: np.ndarray, force: np.ndarray, base: float, times: np.ndarray,
                     busy: list[tuple[float, float]], duration: float, rows: dict[str, list]) -> None:
    """Let go between events and grasp again (in place on ``force``), adding each grasp to ``rows``."""
    starts = [b for _, b in busy]
    nexts = [float(v) for v in times[1:]] + [duration - 1.0]
    for free, until in zip(starts, nexts):
        fall, rest, grip = rng.uniform(0.2, 0.4), rng.uniform(0.8, 2.0), rng.uniform(0.2, 0.4)
        let_go = free + 0.5
        onset = let_go + fall + rest
        if onset + grip + 2.0 > until:  # the next event needs a held grasp for its baseline
            continue
        a, b = np.searchsorted(t, [let_go, onset + grip])
        held = force[a:b].copy()
        rest_level = rng.uniform(0.0, 0.5)
        # the hand lets go to rest_level and comes back to the grasp it had (its wander goes on)
        out = _smoothstep((t[a:b] - let_go) / fall) - _smoothstep((t[a:b] - onset) / grip)
        force[a:b] = held + (rest_level - held) * out
        level = float(np.interp(onset + grip, t, force))
        rows["time"].append(onset)
        rows["kind"].append("unknown")
        rows["onset"].append(onset)
        rows["peak_time"].append(onset + grip)
        rows["increase"].append(level - rest_level)
        rows["increase_pct"].append(np.nan)
        rows["latency"].append(np.nan)
        rows["human_latency"].append(np.nan)


def simulate_grasp_reaction(
    *,
    seed: int,
    duration: float = 120.0,
    noise: float = 0.15,
    drift: float = 1.0,
    rate: float = 100.0,
    robot_rate: float = 250.0,
    spacing: float = 7.0,
    human_fraction: float = 0.35,
    grasp: tuple = (8.0, 15.0),
    reaction_pct: tuple | None = None,
    release_periods: bool = False,
    fluctuation: float = 0.025,
) -> LogData:
    """Simulate a blasting session with robot misbehaviours and human-initiated changes.

    Parameters
    ----------
    seed : int
        Random seed; same seed and options, same log.
    duration : float
        Length of the recording in seconds (at least 10).
    noise : float
        SD of the grip sensor's white noise in N.
    drift : float
        Size of the slow drift of the grasp baseline in N (SD of a 0.005–0.03 Hz wander
        plus a linear trend of up to this much over the recording).
    rate : float
        Sampling rate of the grip stream in Hz.
    robot_rate : float
        Sampling rate of the robot stream (F_H, F_R) in Hz.
    spacing : float
        Mean time between events in seconds (at least 4).
    human_fraction : float
        Fraction of the events that are human-initiated changes (the others are robot
        misbehaviours), in [0, 1].
    grasp : (lo, hi)
        Range of the grasp baseline, N (0 < lo <= hi).
    reaction_pct : (lo, hi), optional
        Range of every reaction's increase, % of the grasp force (default 30–100 for
        unexpected, 20–60 for human-initiated events).
    fluctuation : float
        SD of the small grip adjustments (0.2–1 Hz), as a fraction of the grasp force (>= 0).
    release_periods : bool
        Between events, where there is room (the robot and the human quiet for 1 s on either
        side), the hand lets go: the force falls to 0–0.5 N over 0.2–0.4 s, rests for 0.8–2 s
        and grasps again over 0.2–0.4 s. Each grasp is a rise from rest in ``/truth/reactions``
        (kind ``unknown``: nothing robotic causes it).

    Returns
    -------
    LogData
        Streams ``grip`` (``force``) and ``robot`` (``F_H``, ``F_R``), ``/meta`` naming the
        signals (``grasp_force_signal``, ``human_force_signal``, ``robot_force_signal``)
        and ``/truth/reactions``.

    Raises
    ------
    UsageError
        An option out of range.
    """
    checks = [
        (duration >= 10, "duration", "at least 10 s"),
        (noise >= 0, "noise", "non-negative (N)"),
        (drift >= 0, "drift", "non-negative (N)"),
        (rate >= 20, "rate", "at least 20 Hz"),
        (robot_rate >= 20, "robot_rate", "at least 20 Hz"),
        (spacing >= 4, "spacing", "at least 4 s"),
        (0 <= human_fraction <= 1, "human_fraction", "in [0, 1]"),
        (len(grasp) == 2 and 0 < grasp[0] <= grasp[1], "grasp", "[lo, hi] with 0 < lo <= hi (N)"),
        (fluctuation >= 0, "fluctuation", "non-negative (a fraction of the grasp force)"),
        (reaction_pct is None or (len(reaction_pct) == 2 and 0 < reaction_pct[0] <= reaction_pct[1]),
         "reaction_pct", "[lo, hi] with 0 < lo <= hi (%)"),
    ]
    for ok, name, hint in checks:
        if not ok:
            raise UsageError(f"grasp-reaction option {name} out of range", "robconf simulate", hint)
    rng = np.random.default_rng(seed)
    t_g = np.arange(0.0, duration, 1.0 / rate)
    t_r = 0.0013 + np.arange(0.0, duration - 0.0013, 1.0 / robot_rate)  # a second device clock

    base = rng.uniform(*grasp)
    push = rng.uniform(10.0, 18.0)
    F_G = (
        base
        + _slow_noise(rng, t_g, drift, 0.005, 0.03)
        + drift * rng.uniform(-1, 1) * (t_g / duration)
        + _slow_noise(rng, t_g, fluctuation * base, 0.2, 1.0)  # small grip adjustments, well under 10 %
    )
    F_H = push + _slow_noise(rng, t_r, 0.8, 0.05, 0.3)
    F_R = _slow_noise(rng, t_r, 0.4, 0.05, 0.4)

    times = _event_times(rng, duration, spacing, lead=3.0)
    kinds = np.where(rng.uniform(size=len(times)) < human_fraction, KINDS[1], KINDS[0])
    rows: dict[str, list] = {k: [] for k in (
        "time", "kind", "onset", "peak_time", "increase", "increase_pct", "latency", "human_latency")}
    busy: list[tuple[float, float]] = []
    for t0, kind in zip(times, kinds):
        level = np.interp(t0, t_g, F_G)
        if kind == "unexpected":
            amp_r = rng.uniform(6.0, 20.0) * rng.choice([-1.0, 1.0])
            hold_r = rng.uniform(0.5, 2.0)
            _add_pulse(F_R, t_r, amp_r, t0, rng.uniform(0.02, 0.04), hold_r, 0.2)
            t_h = t0 + rng.uniform(0.03, 0.08)
            _add_pulse(F_H, t_r, -0.45 * amp_r * rng.uniform(0.6, 1.3), t_h, 0.1, hold_r, 0.3)
            onset = t0 + rng.uniform(0.10, 0.30)
            pct = rng.uniform(30.0, 100.0) if reaction_pct is None else rng.uniform(*reaction_pct)
            rise = rng.uniform(0.06, 0.20)
            latency, human_latency = onset - t0, onset - t_h
        else:
            amp_h = rng.uniform(6.0, 15.0) * rng.choice([-1.0, 1.0])
            hold_h = rng.uniform(1.0, 3.0)
            rise_h = rng.uniform(0.15, 0.4)
            _add_pulse(F_H, t_r, amp_h, t0, rise_h, hold_h, 0.4)
            t_robot = t0 + rng.uniform(0.3, 0.6)
            _add_pulse(F_R, t_r, -0.5 * amp_h, t_robot, 0.5, max(0.2, hold_h - 0.5), 0.5)
            onset = t0 + rng.uniform(0.05, 0.20)
            pct = rng.uniform(20.0, 60.0) if reaction_pct is None else rng.uniform(*reaction_pct)
            rise = rng.uniform(0.10, 0.30)
            latency, human_latency = np.nan, onset - t0
        increase = level * pct / 100.0
        hold = rng.uniform(0.2, 1.5)
        _add_pulse(F_G, t_g, increase, onset, rise, hold, rng.uniform(0.3, 1.0))
        rows["time"].append(t0)
        rows["kind"].append(str(kind))
        rows["onset"].append(onset)
        rows["peak_time"].append(onset + rise)
        rows["increase"].append(increase)
        rows["increase_pct"].append(pct)
        rows["latency"].append(latency)
        rows["human_latency"].append(human_latency)
        busy.append((t0, max(onset + rise + hold + 1.0, t0 + 4.5)))  # the robot and the human quiet after

    if release_periods:
        _release_periods(rng, t_g, F_G, base, times, busy, duration, rows)

    F_G = F_G + rng.normal(0.0, noise, len(t_g)) if noise > 0 else F_G
    F_H = F_H + rng.normal(0.0, 0.1, len(t_r))
    F_R = F_R + rng.normal(0.0, 0.05, len(t_r))

    order = np.argsort(rows["onset"], kind="stable")
    truth_cols = {
        k: (np.array(v, dtype=object).astype(str) if k == "kind" else np.asarray(v, dtype=np.float64))[order]
        for k, v in rows.items()
    }
    if not len(times):
        truth_cols["kind"] = np.zeros(0, dtype=str)
    grip = Stream(time=t_g, signals={"force": np.maximum(F_G, 0.0)}, units={"force": "N"})
    robot = Stream(time=t_r, signals={"F_H": F_H, "F_R": F_R}, units={"F_H": "N", "F_R": "N"})
    meta = {
        "scenario": "grasp-reaction",
        "grasp_force_signal": "grip/force",
        "human_force_signal": "robot/F_H",
        "robot_force_signal": "robot/F_R",
        "notes": "simulated collaborative blasting: robot misbehaviours (F_R jumps) and human-initiated changes",
    }
    truth = {
        "reactions": Table(truth_cols,
                           attrs={"description": "events the simulator placed; onset = start of the grip rise"}),
        "noise": float(noise),
        "drift": float(drift),
        "baseline": float(base),
    }
    return LogData(streams={"grip": grip, "robot": robot}, meta=meta, truth=truth)
