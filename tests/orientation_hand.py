"""A second, independent grasp generator for the orientation tests (issue 19).

Not robconf's simulator (``robconf/simulation/hand.py``): another hand model (Gaussian contact
blobs for palm, thenar, four two-segment fingers and a thumb), another sensor (12 cells along
the bar x 28 around it, stored with the wrap axis first, ``wrap_axis = 1``; 8-bit counts,
``cell_max = 255``), 50 Hz, and labels on every frame of a grasp trial (approach and release
included), as a lab marks the position a person was asked to hold. The established-grasp
detection has to pick the settled frames itself.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from robconf.io import write_log
from robconf.logdata import LogData, Stream

ROWS, COLS = 12, 28  # along the bar, around it
RATE = 50.0
POSITIONS = 8

# Contact elements in the hand's frame: (angle deg around the bar from the palm centre, axial
# position in cells, angular width deg, axial width cells, pressure kPa). Fingers reach round
# (their angle scales with hand size); the thumb wraps the other way.
_PALM = [(0.0, 0.0, 38.0, 3.0, 60.0), (-35.0, 2.5, 22.0, 1.8, 45.0)]
_FINGERS = [(1.5, 1.0), (0.5, 1.15), (-0.5, 1.1), (-1.6, 0.9)]  # (axial, reach factor)
_THUMB = (-75.0, 3.2, 18.0, 1.2, 55.0)


def _subject(rng: np.random.Generator) -> dict:
    return {
        "size": rng.uniform(0.8, 1.25),
        "z0": rng.uniform(-2.0, 2.0),
        "palm_offset": rng.normal(0.0, 10.0),
        "weights": rng.lognormal(0.0, 0.4, size=len(_PALM) + 2 * len(_FINGERS) + 1),
        "strength": rng.uniform(0.6, 1.4),
    }


def _elements(hand: dict) -> list[tuple[float, float, float, float, float]]:
    out = list(_PALM)
    for axial, reach in _FINGERS:
        for seg, angle in enumerate((95.0, 150.0)):
            out.append((angle * reach * hand["size"], axial * hand["size"], 20.0, 0.8, 50.0 - 10 * seg))
    out.append((_THUMB[0] * hand["size"], *_THUMB[1:]))
    return out


def _pattern(hand: dict, angle_deg: float, z: float, jitter: np.ndarray) -> np.ndarray:
    """kPa on the (ROWS, COLS) grid for the hand turned to ``angle_deg``."""
    col_deg = (np.arange(COLS) + 0.5) * 360.0 / COLS
    row = np.arange(ROWS) - (ROWS - 1) / 2
    field = np.zeros((ROWS, COLS))
    for (a, ax, wa, wz, kpa), w, j in zip(_elements(hand), hand["weights"], jitter):
        d = (col_deg - (angle_deg + hand["palm_offset"] + a) + 180.0) % 360.0 - 180.0
        field += kpa * w * j * np.exp(-0.5 * ((row[:, None] - ax - z) / wz) ** 2 - 0.5 * (d[None, :] / wa) ** 2)
    return field * hand["strength"]


def simulate(subject: int, recording: str, *, seed: int, grasps: int = 16) -> LogData:
    """One recording (``LF`` in order, ``LR`` random order) of one subject of the second hand model."""
    hand = _subject(np.random.default_rng([subject, 0x4A2D]))
    sensor = np.random.default_rng(0x5E45)
    offset = sensor.uniform(0.0, 6.0, (ROWS, COLS))
    gain = sensor.lognormal(0.0, 0.15, (ROWS, COLS))
    rng = np.random.default_rng([seed, subject, 7])
    order = (np.arange(grasps) % POSITIONS if recording == "LF"
             else np.concatenate([rng.permutation(POSITIONS) for _ in range(grasps // POSITIONS + 1)])[:grasps])
    frames, labels = [], []
    for pos in order:
        off, rise, hold, release = (int(RATE * s) for s in (0.5, 0.4, rng.uniform(1.2, 1.8), 0.3))
        pattern = _pattern(hand, pos * 360.0 / POSITIONS + rng.normal(0.0, 6.0), hand["z0"] + rng.normal(0.0, 0.4),
                           rng.lognormal(0.0, 0.1, size=len(hand["weights"])))
        env = np.concatenate([np.zeros(off), np.linspace(0.0, 1.0, rise), np.ones(hold),
                              np.linspace(1.0, 0.0, release)])
        env[off + rise:off + rise + hold] *= 1.0 + 0.02 * np.sin(2 * np.pi * 8.0 * np.arange(hold) / RATE)
        frames.append(env[:, None, None] * pattern[None])
        labels.append(np.r_[np.full(off, -1), np.full(rise + hold + release, pos)])
    kpa = np.concatenate(frames)
    counts = offset + gain * kpa * 1.4 + rng.normal(0.0, 1.5, kpa.shape)
    raw = np.clip(np.round(counts), 0, 255).astype(np.uint8)
    time = (np.arange(len(raw)) + 0.5) / RATE
    stream = Stream(time=time, signals={"pressure": np.swapaxes(raw, 1, 2).copy(),
                                        "orientation": np.concatenate(labels).astype(np.int16)},
                    units={"pressure": "count"},
                    attrs={"cell_max": 255, "wrap_axis": 1, "classes": [f"Q{i}" for i in range(POSITIONS)]})
    return LogData(streams={"grip": stream}, meta={"subject": f"H{subject}", "recording": recording})


def write_set(folder: str | Path, subjects: int = 6, grasps: int = 16) -> list[Path]:
    """``H<i>-<rec>.h5`` for every subject and recording (LF, LR) in ``folder``."""
    paths = []
    for i in range(1, subjects + 1):
        for j, rec in enumerate(("LF", "LR")):
            path = Path(folder) / f"H{i}-{rec}.h5"
            write_log(path, simulate(i, rec, seed=10 * i + j, grasps=grasps))
            paths.append(path)
    return paths
