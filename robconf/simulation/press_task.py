"""Simulated ``press-task`` logs: a force/torque sensor under a person pressing, wiping and peeling.

What real recordings of manual tasks with a robot look like, as opposed to the thesis's fast
grip reactions (``grasp-reaction``): the force ramps up slowly (``ramp`` s, 0.3–3 s by default)
to a task level well above the sensor noise (``peak`` N above the baseline, 3–40 N), stays there
for a while and comes back; between presses the sensor reads a baseline that drifts slowly and
may sit below zero (an F/T sensor's offset), with white sensor noise of ``noise`` N.

Three tasks, chosen at random per event:

``press``
    Up over the ramp time (a raised cosine: the force leaves the baseline smoothly), hold
    0.5–3 s with a slight sag, down over 0.3–1.5 s.
``wipe``
    As a press, but the force oscillates by 5–15 % of its level at 0.5–1.5 Hz while the hand
    wipes (one event, not several).
``peel``
    A slow rise as the hand pulls, then a sudden release (50–150 ms) when the tape lets go.

The sensor stream is ``ft`` with ``Fz`` (N, positive = pressing); ``/meta`` names it as the
grasp-force signal. The ground truth ``/truth/reactions`` has one row per event: ``onset``
(start of the ramp), ``peak_time`` and ``peak`` (the noise-free maximum of the force),
``baseline`` (the noise-free baseline at the onset), ``increase`` (peak − baseline), ``end``
(the force is back on the baseline), ``ramp``, ``task`` and ``kind`` (``unknown``: nothing
robotic causes these).
"""

from __future__ import annotations

import numpy as np

from ..exceptions import UsageError
from ..logdata import LogData, Stream, Table
from .grasp_reaction import _slow_noise, _smoothstep

__all__ = ["simulate_press_task"]

TASKS = ("press", "wipe", "peel")


def _log_uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(np.exp(rng.uniform(np.log(lo), np.log(hi))))


def _event(rng: np.random.Generator, t: np.ndarray, task: str, start: float, ramp: float,
           level: float) -> tuple[np.ndarray, float]:
    """The force of one event on ``t`` (zero outside it) and its end time."""
    hold = rng.uniform(0.5, 3.0)
    fall = rng.uniform(0.05, 0.15) if task == "peel" else rng.uniform(0.3, 1.5)
    top = start + ramp
    up = _smoothstep((t - start) / ramp)
    shape = np.ones_like(t)
    if task == "press":
        shape = 1.0 - rng.uniform(0.0, 0.08) * np.clip((t - top) / hold, 0.0, 1.0)  # a slight sag
    elif task == "wipe":
        amp, freq = rng.uniform(0.05, 0.15), rng.uniform(0.5, 1.5)
        shape = 1.0 + amp * np.sin(2 * np.pi * freq * np.clip(t - top, 0.0, None)) * (t > top)
    down = _smoothstep((t - (top + hold)) / fall)
    return level * shape * up * (1.0 - down), top + hold + fall


def simulate_press_task(
    *,
    seed: int,
    duration: float = 120.0,
    rate: float = 1000.0,
    noise: float = 0.3,
    ramp: tuple = (0.3, 3.0),
    peak: tuple = (3.0, 40.0),
    offset: float = 0.0,
    drift: float = 1.0,
    rest: tuple = (2.0, 5.0),
    tasks: str = "press,wipe,peel",
) -> LogData:
    """Simulate a force/torque recording of a person pressing, wiping and peeling.

    Parameters
    ----------
    seed : int
        Random seed; same seed and options, same log.
    duration : float
        Length of the recording, s (at least 10).
    rate : float
        Sampling rate of the sensor, Hz (at least 50).
    noise : float
        SD of the sensor's white noise, N (>= 0).
    ramp : (lo, hi)
        Range of the rise times, s (log-uniform; 0.05 <= lo <= hi).
    peak : (lo, hi)
        Range of the task force above the baseline, N (log-uniform; 0 < lo <= hi).
    offset : float
        Baseline level at the start, N (negative for a sensor offset below zero).
    drift : float
        Size of the baseline's slow wander and trend over the recording, N (>= 0).
    rest : (lo, hi)
        Range of the rest between events, s (0.5 <= lo <= hi).
    tasks : str
        Comma-separated tasks to draw from: ``press``, ``wipe``, ``peel``.

    Returns
    -------
    LogData
        Stream ``ft`` (``Fz``, N), ``/meta`` ``grasp_force_signal = ft/Fz`` and
        ``/truth/reactions``.

    Raises
    ------
    UsageError
        An option out of range.
    """
    chosen = tuple(s.strip() for s in tasks.split(",") if s.strip())
    checks = [
        (duration >= 10, "duration", "at least 10 s"),
        (rate >= 50, "rate", "at least 50 Hz"),
        (noise >= 0, "noise", "non-negative (N)"),
        (drift >= 0, "drift", "non-negative (N)"),
        (len(ramp) == 2 and 0.05 <= ramp[0] <= ramp[1], "ramp", "[lo, hi] with 0.05 <= lo <= hi (s)"),
        (len(peak) == 2 and 0 < peak[0] <= peak[1], "peak", "[lo, hi] with 0 < lo <= hi (N)"),
        (len(rest) == 2 and 0.5 <= rest[0] <= rest[1], "rest", "[lo, hi] with 0.5 <= lo <= hi (s)"),
        (bool(chosen) and set(chosen) <= set(TASKS), "tasks", "comma-separated of: " + ", ".join(TASKS)),
    ]
    for ok, name, hint in checks:
        if not ok:
            raise UsageError(f"press-task option {name} out of range", "robconf simulate", hint)
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration, 1.0 / rate)
    baseline = (offset + _slow_noise(rng, t, 0.5 * drift, 0.002, 0.01)
                + drift * rng.uniform(-1, 1) * (t / duration))
    force = baseline.copy()
    rows: dict[str, list] = {k: [] for k in (
        "onset", "peak_time", "peak", "baseline", "increase", "end", "ramp", "task", "kind")}
    start = rng.uniform(*rest) + 1.0
    while True:
        task = str(rng.choice(chosen))
        rise = _log_uniform(rng, *ramp)
        level = _log_uniform(rng, *peak)
        a = int(np.searchsorted(t, start))
        seg_t = t[a:]
        bump, end = _event(rng, seg_t, task, start, rise, level)
        if end + 1.0 > duration:
            break
        b = int(np.searchsorted(t, end))
        force[a:b] += bump[: b - a]
        i = int(np.argmax(bump[: b - a]))
        base0 = float(np.interp(start, t, baseline))
        rows["onset"].append(start)
        rows["peak_time"].append(float(seg_t[i]))
        rows["peak"].append(float(force[a + i]))
        rows["baseline"].append(base0)
        rows["increase"].append(float(force[a + i]) - base0)
        rows["end"].append(end)
        rows["ramp"].append(rise)
        rows["task"].append(task)
        rows["kind"].append("unknown")
        start = end + rng.uniform(*rest)
    if noise > 0:
        force += rng.normal(0.0, noise, len(t))
    truth_cols = {k: (np.array(v, dtype=str) if k in ("task", "kind") else np.asarray(v, dtype=np.float64))
                  for k, v in rows.items()}
    meta = {
        "scenario": "press-task",
        "grasp_force_signal": "ft/Fz",
        "notes": "simulated F/T recording of pressing, wiping and peeling: slow ramps, drifting baseline",
    }
    truth = {
        "reactions": Table(truth_cols, attrs={"description": "events the simulator placed; onset = start of "
                                                             "the ramp, peak = noise-free maximum"}),
        "noise": float(noise),
        "drift": float(drift),
        "offset": float(offset),
    }
    return LogData(streams={"ft": Stream(time=t, signals={"Fz": force}, units={"Fz": "N"})}, meta=meta, truth=truth)
