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

``shapes`` adds what real pressing records show (docs/reactions.md), each event taking one
of the chosen shapes at random (or none, as often as each shape):

``dip``
    The force first dips by 8–15 % of the level over 0.3–0.6 s; the rise starts at the trough
    (the onset, and the baseline: the trough's level).
``two-step``
    A shoulder of 10–15 % of the level (at least 4 × ``noise``, at most 40 %: one that can be
    seen; rising in 0.1–0.3 s, held 0.2–0.6 s) before the main
    rise; the onset is where the force leaves its level for the shoulder.
``drift``
    A slow linear drift of 3–7 % of the level over 0.5–1 s before a steep main rise (ramp at
    most 1 s); the onset is the start of the main rise, not of the drift.
``re-press``
    After the hold the force falls to 15–35 % of its level (a partial release, more than half
    of the increase) and, 0.1–0.5 s later, rises again to 80–110 % of it: two events, the
    second measured from the lowest point in between.
``touch``
    Between events, small touches of 2–5 % of the largest level (0.2–0.6 s): not events; their
    times are in ``/truth/touches``.

``smooth`` (Hz, 0 = off) low-passes the recorded signal (zero-phase, second order), like a
pre-processed record: its noise is then far smaller than ``noise``.

The sensor stream is ``ft`` with ``Fz`` (N, positive = pressing); ``/meta`` names it as the
grasp-force signal. The ground truth ``/truth/reactions`` has one row per event: ``onset``
(start of the ramp), ``peak_time`` and ``peak`` (the noise-free maximum of the force),
``baseline`` (the noise-free baseline at the onset), ``increase`` (peak − baseline), ``end``
(the force is back on the baseline, or at the trough before a re-press), ``ramp`` (onset to
the top), ``task``, ``shape`` (``plain`` or one of ``shapes``) and ``kind`` (``unknown``:
nothing robotic causes these).
"""

from __future__ import annotations

import numpy as np

from ..exceptions import UsageError
from ..logdata import LogData, Stream, Table
from .grasp_reaction import _slow_noise, _smoothstep

__all__ = ["simulate_press_task"]

TASKS = ("press", "wipe", "peel")
SHAPES = ("dip", "two-step", "drift", "re-press", "touch")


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


def _fading(t: np.ndarray, bump: np.ndarray, top: float) -> np.ndarray:
    """1 up to ``top``, then the press's share of its level: what is added under it goes down with it."""
    ref = float(np.max(bump)) if len(bump) else 1.0
    return np.where(t > top, np.clip(bump / ref, 0.0, 1.0), 1.0) if ref > 0 else np.ones_like(t)


def _shaped(rng: np.random.Generator, t: np.ndarray, shape: str, start: float, ramp: float,
            level: float, noise: float) -> tuple[np.ndarray, list[tuple[float, float, float]], float]:
    """One event with a real record's shape: the force on ``t``, the true events in it as
    ``(onset, level at the onset, time at the top)`` relative to the baseline, and its end."""
    if shape == "dip":
        depth, lead = rng.uniform(0.08, 0.15) * level, rng.uniform(0.3, 0.6)
        dip = -depth * _smoothstep((t - (start - lead)) / lead) * (t < start)
        force = dip + (-depth + (level + depth) * _smoothstep((t - start) / ramp)) * (t >= start)
        hold, fall = rng.uniform(0.5, 3.0), rng.uniform(0.3, 1.5)
        force = force * (t < start + ramp + hold) + level * (1.0 - _smoothstep(
            (t - (start + ramp + hold)) / fall)) * (t >= start + ramp + hold)
        return force, [(start, -depth, start + ramp)], start + ramp + hold + fall
    if shape == "two-step":
        # a shoulder one can see: at least 4 sensor-noise SDs (a 0.6 N step under 1 N of noise
        # is not one), at most 40 % of the level
        step = min(max(rng.uniform(0.10, 0.15) * level, 4.0 * noise), 0.4 * level)
        rise, rest = rng.uniform(0.1, 0.3), rng.uniform(0.2, 0.6)
        main = start + rise + rest
        bump, end = _event(rng, t, "press", main, ramp, level - step)
        return step * _smoothstep((t - start) / rise) * _fading(t, bump, main + ramp) + bump, \
            [(start, 0.0, main + ramp)], end
    if shape == "drift":
        amount, lead = rng.uniform(0.03, 0.07) * level, rng.uniform(0.5, 1.0)
        ramp = min(ramp, 1.0)
        drift = amount * np.clip((t - (start - lead)) / lead, 0.0, 1.0)
        bump, end = _event(rng, t, "press", start, ramp, level - amount)
        return drift * _fading(t, bump, start + ramp) + bump, [(start, amount, start + ramp)], end
    # re-press: up, hold, a partial release to 10-30 %, up again, hold, down
    low, again = rng.uniform(0.15, 0.35), rng.uniform(0.8, 1.1)
    hold1, fall1, gap = rng.uniform(0.5, 2.0), rng.uniform(0.3, 0.8), rng.uniform(0.1, 0.5)
    ramp2, hold2, fall2 = rng.uniform(0.3, 1.0), rng.uniform(0.5, 2.0), rng.uniform(0.3, 1.5)
    top1 = start + ramp
    trough = top1 + hold1 + fall1
    start2 = trough + gap
    top2 = start2 + ramp2
    force = (level * _smoothstep((t - start) / ramp)
             - level * (1.0 - low) * _smoothstep((t - (top1 + hold1)) / fall1)
             + level * (again - low) * _smoothstep((t - start2) / ramp2)
             - level * again * _smoothstep((t - (top2 + hold2)) / fall2))
    end = top2 + hold2 + fall2
    return force, [(start, 0.0, top1), (start2, low * level, top2)], end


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
    shapes: str = "",
    smooth: float = 0.0,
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
    shapes : str
        Comma-separated real-record shapes to add (see above): ``dip``, ``two-step``,
        ``drift``, ``re-press``, ``touch``; empty for none.
    smooth : float
        Cutoff, Hz, of a zero-phase low-pass over the recorded signal (0: none; else 0.5 to
        rate/4).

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
    extra = tuple(s.strip() for s in shapes.split(",") if s.strip())
    checks = [
        (duration >= 10, "duration", "at least 10 s"),
        (rate >= 50, "rate", "at least 50 Hz"),
        (noise >= 0, "noise", "non-negative (N)"),
        (drift >= 0, "drift", "non-negative (N)"),
        (len(ramp) == 2 and 0.05 <= ramp[0] <= ramp[1], "ramp", "[lo, hi] with 0.05 <= lo <= hi (s)"),
        (len(peak) == 2 and 0 < peak[0] <= peak[1], "peak", "[lo, hi] with 0 < lo <= hi (N)"),
        (len(rest) == 2 and 0.5 <= rest[0] <= rest[1], "rest", "[lo, hi] with 0.5 <= lo <= hi (s)"),
        (bool(chosen) and set(chosen) <= set(TASKS), "tasks", "comma-separated of: " + ", ".join(TASKS)),
        (set(extra) <= set(SHAPES), "shapes", "comma-separated of: " + ", ".join(SHAPES)),
        (smooth == 0 or 0.5 <= smooth <= rate / 4, "smooth", "0 (off) or a cutoff from 0.5 Hz to rate/4"),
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
        "onset", "peak_time", "peak", "baseline", "increase", "end", "ramp", "task", "shape", "kind")}
    event_shapes = [sh for sh in extra if sh != "touch"]
    start = rng.uniform(*rest) + 1.0
    gaps: list[tuple[float, float]] = []  # rests between events (for the touches)
    last_end = 0.0
    while True:
        task = str(rng.choice(chosen))
        rise = _log_uniform(rng, *ramp)
        level = _log_uniform(rng, *peak)
        # each shape as often as none ("plain")
        shape = str(rng.choice(["plain", *event_shapes])) if event_shapes else "plain"
        lead = 1.0 if shape in ("dip", "drift") else 0.0  # the dip or drift before the onset
        a = int(np.searchsorted(t, start - lead))
        seg_t = t[a:]
        if shape == "plain":
            bump, end = _event(rng, seg_t, task, start, rise, level)
            parts = [(start, 0.0, start + rise)]
        else:
            bump, parts, end = _shaped(rng, seg_t, shape, start, rise, level, noise)
            task = "press"
        if end + 1.0 > duration:
            break
        b = int(np.searchsorted(t, end))
        force[a:b] += bump[: b - a]
        gaps.append((last_end, start - lead))
        last_end = end
        stops = [p[0] for p in parts[1:]] + [end]
        for (on, rel_base, top_t), stop in zip(parts, stops):
            i0, i1 = int(np.searchsorted(t, on)), int(np.searchsorted(t, stop))
            i = i0 + int(np.argmax(force[i0:i1] - baseline[i0:i1]))
            base0 = float(np.interp(on, t, baseline)) + rel_base
            rows["onset"].append(on)
            rows["peak_time"].append(float(t[i]))
            rows["peak"].append(float(force[i]))
            rows["baseline"].append(base0)
            rows["increase"].append(float(force[i]) - base0)
            rows["end"].append(stop)
            rows["ramp"].append(top_t - on)
            rows["task"].append(task)
            rows["shape"].append(shape)
            rows["kind"].append("unknown")
        start = end + rng.uniform(*rest) + (1.0 if event_shapes else 0.0)
    touches: dict[str, list] = {"onset": [], "amplitude": []}
    if "touch" in extra and rows["increase"]:
        big = max(rows["increase"])
        for lo, hi in gaps:  # one touch in the middle of each rest long enough for it
            width = rng.uniform(0.2, 0.6)
            if hi - lo < width + 1.0:
                continue
            on = rng.uniform(lo + 0.5, hi - 0.5 - width)
            amp = rng.uniform(0.02, 0.05) * big
            i0, i1 = np.searchsorted(t, [on, on + width])
            force[i0:i1] += amp * np.sin(np.pi * (t[i0:i1] - on) / width) ** 2
            touches["onset"].append(on)
            touches["amplitude"].append(amp)
    if noise > 0:
        force += rng.normal(0.0, noise, len(t))
    if smooth > 0:  # a pre-processed record: low-passed, zero-phase
        from scipy import signal  # heavy: imported only for a smoothed log

        force = signal.sosfiltfilt(signal.butter(2, smooth, fs=rate, output="sos"), force)
    truth_cols = {k: (np.array(v, dtype=str) if k in ("task", "shape", "kind") else np.asarray(v, dtype=np.float64))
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
        "smooth": float(smooth),
    }
    if "touch" in extra:
        truth["touches"] = Table({k: np.asarray(v, dtype=np.float64) for k, v in touches.items()},
                                 attrs={"description": "small touches between events: not events"})
    return LogData(streams={"ft": Stream(time=t, signals={"Fz": force}, units={"Fz": "N"})}, meta=meta, truth=truth)
