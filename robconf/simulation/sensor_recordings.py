"""The three recordings that calibrate a grip sensor (docs/method.md §2), simulated.

* ``sensor-zero``: nothing on the bar; the sensor reads its offsets plus noise.
* ``sensor-equilibration``: a bladder presses uniformly on every cell at a few pressure
  steps; uneven gains and dead cells show.
* ``sensor-load``: a cuff over a band of rows presses with known total loads, measured by a
  load cell recorded as ``robot/F_H`` (N, 250 Hz).

All three take ``sensor_seed``: recordings (and grasp logs) made with the same sensor seed
come from the same physical sensor (:class:`robconf.simulation.sensor.SensorModel`), whose
true offsets, gains, dead and hot cells and response are written under ``/truth/sensor``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..exceptions import UsageError
from ..logdata import LogData, Stream
from .sensor import SensorModel

__all__ = ["simulate_sensor_zero", "simulate_sensor_equilibration", "simulate_sensor_load", "load_profile"]

_WHERE = "robconf simulate"


def _check(duration: float, rate: float, name: str) -> int:
    if not (isinstance(duration, (int, float)) and duration > 0):
        raise UsageError(f"duration must be > 0 s, got {duration!r}", f"{_WHERE} {name}")
    if not (isinstance(rate, (int, float)) and 1 <= rate <= 10000):
        raise UsageError(f"rate must be in 1..10000 Hz, got {rate!r}", f"{_WHERE} {name}")
    n = int(round(duration * rate))
    if n < 3:
        raise UsageError(f"duration {duration} s at {rate} Hz gives fewer than 3 frames", f"{_WHERE} {name}")
    if n > 2_000_000:
        raise UsageError(f"{n} frames is too many for a simulated recording", f"{_WHERE} {name}", "shorten --duration")
    return n


def _levels(values: Sequence[float] | float, name: str, what: str) -> np.ndarray:
    arr = np.atleast_1d(np.asarray(values, dtype=np.float64)) if not isinstance(values, str) else None
    if arr is None or arr.ndim != 1 or not len(arr) or not np.isfinite(arr).all() or (arr < 0).any():
        raise UsageError(f"{what} must be a non-empty list of numbers >= 0, got {values!r}", f"{_WHERE} {name}")
    return arr


def _sensor(sensor_seed: int, name: str, cell_pitch_m: Any = None) -> SensorModel:
    if not isinstance(sensor_seed, (int, np.integer)) or isinstance(sensor_seed, bool) or sensor_seed < 0:
        raise UsageError(f"sensor_seed must be an integer >= 0, got {sensor_seed!r}", f"{_WHERE} {name}")
    return SensorModel(seed=int(sensor_seed), cell_pitch_m=cell_pitch_m)


def _chunked_raw(sensor: SensorModel, field_fn, n: int, rng: np.random.Generator, block: int = 2000) -> np.ndarray:
    """Raw frames in blocks so a long recording never holds a float pressure cube at once."""
    out = np.empty((n, *sensor.shape), dtype=np.uint8)
    for start in range(0, n, block):
        stop = min(n, start + block)
        out[start:stop] = sensor.raw_counts(field_fn(start, stop), rng)
    return out


def _meta(kind: str, sensor: SensorModel, **extra) -> dict:
    return {"recording": kind, "sensor_seed": sensor.seed, "robot": "simulated", **extra}


def simulate_sensor_zero(
    seed: int = 0,
    *,
    duration: float = 10.0,
    rate: float = 100.0,
    sensor_seed: int = 0,
    hand_on: bool = False,
    cell_pitch_m: Any = None,
) -> LogData:
    """A zero recording: nothing on the bar (``hand_on=True``: a hand rests on it, a bad zero).

    Parameters
    ----------
    seed : int
        Seed of the recording's noise.
    duration : float
        Seconds.
    rate : float
        Grip frame rate, Hz.
    sensor_seed : int
        Which physical sensor (see module docstring).
    hand_on : bool
        Simulate the mistake of recording the zero with a hand on the bar.
    cell_pitch_m : float or [along, around], optional
        The sensor's cell pitch in m (default 4 mm square cells); every recording of one
        sensor takes the same.

    Returns
    -------
    LogData
        The log, with its ``/truth``.
    """
    n = _check(duration, rate, "sensor-zero")
    sensor = _sensor(sensor_seed, "sensor-zero", cell_pitch_m)
    rng = np.random.default_rng([int(seed), 1])
    load = np.zeros(sensor.shape, dtype=np.float32)
    if hand_on:
        # A relaxed hand: a palm-sized patch at 8-25 kPa wrapping half the bar.
        r0, c0 = sensor.rows // 3, int(rng.integers(sensor.cols))
        cols = (c0 + np.arange(sensor.cols // 2)) % sensor.cols
        band = len(range(r0, min(sensor.rows, r0 + sensor.rows // 3)))
        load[r0:r0 + sensor.rows // 3][:, cols] = rng.uniform(8.0, 25.0, (band, len(cols)))
    raw = _chunked_raw(sensor, lambda a, b: np.broadcast_to(load, (b - a, *sensor.shape)), n, rng)
    time = 0.001 + np.arange(n) / float(rate)
    truth = {"sensor": sensor.truth(), "load": {"time": time, "force": np.full(n, float(sensor.true_force(load)))}}
    return LogData(
        streams={"grip": sensor.grip_stream(time, raw)},
        meta=_meta("zero", sensor, notes="zero recording: nothing on the bar" + (" (hand left on)" if hand_on else "")),
        truth=truth,
    )


def simulate_sensor_equilibration(
    seed: int = 0,
    *,
    duration: float = 20.0,
    rate: float = 100.0,
    sensor_seed: int = 0,
    levels_kpa: Sequence[float] = (6.0, 12.0, 20.0, 28.0),
    cell_pitch_m: Any = None,
) -> LogData:
    """An equilibration recording: a bladder presses uniformly at a few pressure steps.

    The bladder is off for the first and last 10 % of the recording and steps through
    ``levels_kpa`` in between (a smooth 0.3 s transition per step, 1 % pump ripple).
    ``levels_kpa=[0]`` simulates a failed equilibration in which no cell responds.

    Parameters
    ----------
    seed : int
        Seed of the recording's noise.
    duration : float
        Seconds.
    rate : float
        Grip frame rate, Hz.
    sensor_seed : int
        Which physical sensor.
    levels_kpa : sequence of float
        Bladder pressures in kPa, held in turn.
    cell_pitch_m : float or [along, around], optional
        See :func:`simulate_sensor_zero`.

    Returns
    -------
    LogData
        The log, with its ``/truth``.
    """
    n = _check(duration, rate, "sensor-equilibration")
    levels = _levels(levels_kpa, "sensor-equilibration", "levels_kpa")
    sensor = _sensor(sensor_seed, "sensor-equilibration", cell_pitch_m)
    rng = np.random.default_rng([int(seed), 2])
    time = 0.001 + np.arange(n) / float(rate)
    rel = (time - time[0]) / max(time[-1] - time[0], 1e-9)
    # Piecewise-constant steps, softened by a moving average of about 0.3 s.
    step = np.clip(((rel - 0.1) / 0.8 * len(levels)).astype(int), 0, len(levels) - 1)
    target = np.where((rel >= 0.1) & (rel < 0.9), levels[step], 0.0)
    width = max(1, int(0.3 * rate))
    kernel = np.ones(width) / width
    smooth = np.convolve(np.pad(target, (width, width), mode="edge"), kernel, mode="same")[width:-width]
    ripple = 1.0 + 0.01 * np.sin(2 * np.pi * 1.3 * time + rng.uniform(0, 2 * np.pi))
    level = (smooth * ripple).astype(np.float32)
    ones = np.ones(sensor.shape, dtype=np.float32)
    raw = _chunked_raw(sensor, lambda a, b: level[a:b, None, None] * ones, n, rng)
    truth = {
        "sensor": sensor.truth(),
        "load": {"time": time, "pressure_kpa": level.astype(np.float64),
                 "force": level.astype(np.float64) * 1000.0 * sensor.cell_area_m2 * sensor.rows * sensor.cols},
    }
    return LogData(
        streams={"grip": sensor.grip_stream(time, raw)},
        meta=_meta("equilibration", sensor, notes="uniform bladder load over every cell", levels_kpa=levels.tolist()),
        truth=truth,
    )


def load_profile(
    time: np.ndarray, loads: Sequence[float] | np.ndarray, rest: float = 1.0, ramp: float = 0.5
) -> np.ndarray:
    """Known-load profile (N) over ``time``: rest, then each load held in turn with ramps.

    The recording is split evenly between the loads after ``rest`` seconds unloaded at
    the start; each segment ramps up over ``ramp`` s, holds, and ramps back to 0 at its end.

    Parameters
    ----------
    time : ndarray (T,)
        Sample times, s.
    loads : sequence of float
        Loads, N, in order.
    rest : float
        Unloaded seconds at the start.
    ramp : float
        Seconds of each ramp up and down.

    Returns
    -------
    ndarray (T,)
        The load at each time, N.
    """
    t = np.asarray(time, dtype=np.float64) - time[0]
    total = t[-1] if len(t) > 1 else 1.0
    seg = max((total - rest) / len(loads), 3 * ramp)
    out = np.zeros_like(t)
    for i, f in enumerate(loads):
        a = rest + i * seg
        b = a + seg
        up = np.clip((t - a) / ramp, 0.0, 1.0)
        down = np.clip((b - ramp / 2 - t) / (ramp / 2), 0.0, 1.0)
        shape = np.minimum(up, down) * ((t >= a) & (t < b))
        out += f * (0.5 - 0.5 * np.cos(np.pi * shape))
    return out


def simulate_sensor_load(
    seed: int = 0,
    *,
    duration: float = 30.0,
    rate: float = 100.0,
    robot_rate: float = 250.0,
    sensor_seed: int = 0,
    loads_n: Sequence[float] = (20.0, 50.0, 90.0, 140.0, 200.0),
    band_rows: Sequence[int] = (8, 24),
    load_cell_noise_n: float = 0.2,
    cell_pitch_m: Any = None,
) -> LogData:
    """A known-load recording: a cuff over a band of rows presses with known total loads.

    The cuff covers rows ``band_rows[0]..band_rows[1]-1`` all around the bar with a fixed,
    slightly uneven pressure profile; the total load steps through ``loads_n`` (see
    :func:`load_profile`) and a load cell records it as ``robot/F_H`` (N) at
    ``robot_rate``. ``loads_n=[0]`` simulates a recording with no load.

    Parameters
    ----------
    seed : int
        Seed of the recording's noise.
    duration : float
        Seconds.
    rate : float
        Grip frame rate, Hz.
    robot_rate : float
        Rate of the load cell's stream ``robot``, Hz.
    sensor_seed : int
        Which physical sensor.
    loads_n : sequence of float
        Total loads in N, held in turn.
    band_rows : (int, int)
        First and one-past-last row the cuff covers.
    load_cell_noise_n : float
        SD of the load cell's noise, N.
    cell_pitch_m : float or [along, around], optional
        See :func:`simulate_sensor_zero`.

    Returns
    -------
    LogData
        The log, with its ``/truth``.
    """
    n = _check(duration, rate, "sensor-load")
    _check(duration, robot_rate, "sensor-load")
    loads = _levels(loads_n, "sensor-load", "loads_n")
    sensor = _sensor(sensor_seed, "sensor-load", cell_pitch_m)
    try:
        r0, r1 = (int(v) for v in band_rows)
    except (TypeError, ValueError):
        raise UsageError(f"band_rows must be two row indices, got {band_rows!r}", f"{_WHERE} sensor-load") from None
    if not (0 <= r0 < r1 <= sensor.rows):
        raise UsageError(f"band_rows must satisfy 0 <= first < last <= {sensor.rows}, got {band_rows!r}",
                         f"{_WHERE} sensor-load")
    if not (load_cell_noise_n >= 0):
        raise UsageError(f"load_cell_noise_n must be >= 0, got {load_cell_noise_n!r}", f"{_WHERE} sensor-load")
    rng = np.random.default_rng([int(seed), 3])
    # Fixed cuff profile: smooth along the band, mild variation around the bar; sums to 1.
    rr = np.arange(sensor.rows)
    ramp = np.clip(np.sin(np.pi * (rr - r0 + 0.5) / (r1 - r0)), 0.0, None) ** 0.5
    along = np.where((rr >= r0) & (rr < r1), ramp, 0.0)
    cc = 2 * np.pi * (np.arange(sensor.cols) + 0.5) / sensor.cols
    around = 1.0 + 0.15 * np.cos(cc - rng.uniform(0, 2 * np.pi))
    shape = np.outer(along, around)
    shape /= shape.sum()
    per_n = (shape / (1000.0 * sensor.cell_area_m2)).astype(np.float32)  # kPa per N of total load

    time = 0.001 + np.arange(n) / float(rate)
    t_robot = np.arange(int(round(duration * robot_rate))) / float(robot_rate)
    force_grip = load_profile(time, loads)
    force_robot = load_profile(t_robot, loads) if len(t_robot) else t_robot
    raw = _chunked_raw(sensor, lambda a, b: force_grip[a:b, None, None].astype(np.float32) * per_n, n, rng)
    f_meas = force_robot + rng.normal(0.0, load_cell_noise_n, len(t_robot))
    robot = Stream(time=t_robot, signals={"F_H": f_meas}, units={"F_H": "N"},
                   attrs={"device": "load cell (simulated)", "note": "known total load on the sensor"})
    truth = {
        "sensor": sensor.truth(),
        "load": {"time": time, "force": force_grip, "loads_n": loads, "band_rows": np.array([r0, r1])},
    }
    return LogData(
        streams={"grip": sensor.grip_stream(time, raw), "robot": robot},
        meta=_meta("load", sensor, notes="known-load recording: cuff over a band of rows, load cell in robot/F_H",
                   known_load_signal="robot/F_H", loads_n=loads.tolist()),
        truth=truth,
    )
