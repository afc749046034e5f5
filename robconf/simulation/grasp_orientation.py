"""Scenario ``grasp-orientation``: one subject's labeled grasps at marked reference positions.

Thesis ch. 3.2 records, per subject, a *fixed* recording (LF-SX: the subject grasps the bar at
one reference position after another) and a *random* one (LR-SX: the positions in random
order). One log holds one recording of one subject, as docs/method.md §3 expects of training files:
``/meta`` has ``subject`` and ``recording``; the grip stream holds raw counts
``grip/pressure`` (through :class:`~robconf.simulation.sensor.SensorModel`) and the labels
``grip/orientation`` (index of the reference position during the established grasp, -1
elsewhere) with the stream attribute ``classes`` (names in angular order).

People are drawn from a *population* by their subject number and the handlebar's sensor from
``sensor_seed``, both independent of the recording ``seed``: the LF and LR files of subject 3
show the same hand on the same sensor, whatever seeds they were made with. A training set is
therefore a loop in the shell::

    for s in 1 2 3 4 5 6 7 8; do
      robconf simulate grasp-orientation -o S$s-LF.h5 --seed $((10*s))   --set subject=$s --set recording=LF
      robconf simulate grasp-orientation -o S$s-LR.h5 --seed $((10*s+1)) --set subject=$s --set recording=LR
    done

or :func:`write_orientation_set` from Python.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import UsageError
from ..logdata import LogData, Table
from .hand import PHASE_HOLD, BarGeometry, GraspTiming, grasp_sequence, make_subject
from .sensor import SensorModel

__all__ = ["simulate_grasp_orientation", "write_orientation_set", "RECORDINGS", "position_names"]

#: Recording kinds: fixed order and random order of the reference positions.
RECORDINGS = ("LF", "LR")


def position_names(n: int) -> list[str]:
    """Names of ``n`` reference positions in angular order: ``P1`` ... ``Pn``.

    Parameters
    ----------
    n : int
        Number of positions.

    Returns
    -------
    list of str
        The names.
    """
    return [f"P{i + 1}" for i in range(n)]


def _position_order(recording: str, n_positions: int, n_grasps: int, rng: np.random.Generator) -> np.ndarray:
    if recording == "LF":
        # One position at a time: repeat each position, then move on to the next.
        per = max(1, n_grasps // n_positions)
        order = np.repeat(np.arange(n_positions), per)
        return np.resize(order, max(n_grasps, len(order)))
    # Random order, but in blocks that are permutations so every position is visited.
    blocks = -(-n_grasps // n_positions)
    return np.concatenate([rng.permutation(n_positions) for _ in range(max(1, blocks))])


def simulate_grasp_orientation(
    seed: int = 0,
    *,
    subject: int = 1,
    recording: str = "LF",
    duration: float = 40.0,
    positions: int = 8,
    population: int = 0,
    sensor_seed: int = 0,
    rate: float = 100.0,
    hold: float = 2.0,
    rows: int = 32,
    cols: int = 32,
    cell_pitch_m: Any = None,
) -> LogData:
    """Simulate one recording (LF or LR) of one subject grasping the instrumented handlebar.

    Parameters
    ----------
    seed : int
        Randomness of this recording: grasp timing, jitter, tremor, sensor noise, LR order.
    subject : int
        Subject number (1-based); with ``population`` it fixes the person's hand.
    recording : {"LF", "LR"}
        Fixed order (each position in turn) or random order of the reference positions.
    duration : float
        Length of the recording in seconds (a grasp takes about ``hold + 1.3`` s).
    positions : int
        Number of marked reference positions, equally spaced around the bar.
    population, sensor_seed : int
        Which simulated population of people and which physical sensor.
    rate : float
        Frame rate of the grip sensor in Hz.
    hold : float
        Mean duration of the established grasp of each grasp, seconds.
    rows, cols : int
        Sensor cells along and around the bar.
    cell_pitch_m : float or [along, around], optional
        The sensor's cell pitch in m; the bar is then ``rows`` pitches long and ``cols``
        pitches around. Default: a 40 mm bar with 128 mm of sensor along it (4 mm square
        cells on the 32 x 32 sensor).

    Returns
    -------
    LogData
        The log, with its ``/truth``.
    """
    if recording not in RECORDINGS:
        raise UsageError(f"recording must be one of {', '.join(RECORDINGS)}, got {recording!r}",
                         "simulate grasp-orientation --set recording=...")
    checks = [
        (isinstance(subject, (int, np.integer)) and subject >= 1, "subject must be an integer >= 1"),
        (isinstance(positions, (int, np.integer)) and 2 <= positions <= cols,
         f"positions must be an integer in 2..{cols}"),
        (duration > 0 and np.isfinite(duration), "duration must be positive"),
        (rate > 0 and np.isfinite(rate), "rate must be positive"),
        (0.2 <= hold <= 60, "hold must be in 0.2..60 s"),
        (isinstance(rows, (int, np.integer)) and 8 <= rows <= 256, "rows must be in 8..256"),
        (isinstance(cols, (int, np.integer)) and 8 <= cols <= 256, "cols must be in 8..256"),
    ]
    for ok, message in checks:
        if not ok:
            raise UsageError(message, "simulate grasp-orientation")
    rng = np.random.default_rng([int(seed), int(subject), 0x0A1E])
    hand = make_subject(int(subject), int(population))
    sensor = SensorModel(int(sensor_seed), rows=int(rows), cols=int(cols), cell_pitch_m=cell_pitch_m)
    if cell_pitch_m is None:  # the hand keeps its physical size when the sensor has another grid
        bar = BarGeometry(rows=int(rows), cols=int(cols), radius_m=0.02, axial_pitch_m=0.128 / int(rows))
    else:
        along, around = sensor.pitch
        bar = BarGeometry(rows=int(rows), cols=int(cols), radius_m=around * int(cols) / (2 * np.pi),
                          axial_pitch_m=along)
    timing = GraspTiming(hold=float(hold))
    cycle = timing.approach + timing.rise + timing.settle + timing.hold + timing.release
    n_grasps = int(np.ceil(duration / cycle)) + 1
    order = _position_order(recording, int(positions), n_grasps, rng)
    seq = grasp_sequence(hand, order, int(positions), rng=rng, rate_hz=float(rate), duration=float(duration),
                         bar=bar, timing=timing)
    raw = sensor.raw_counts(seq.pressure_kpa, rng)
    labels = np.where(seq.phase == PHASE_HOLD, seq.position, -1).astype(np.int16)
    time = seq.time + 0.5 / rate  # the first frame is not at exactly t = 0 on a real logger
    stream = sensor.grip_stream(time, raw, extra_signals={"orientation": labels})
    names = position_names(int(positions))
    stream.attrs["classes"] = names
    stream.attrs["class_angles_deg"] = json_list(np.arange(positions) * 360.0 / positions)
    truth = {
        "orientation": {
            "position": seq.position.astype(np.int16),
            "phase": seq.phase,
            "angle_deg": seq.angle_deg,
            "grasp": seq.grasp,
            "force_N": sensor.true_force(seq.pressure_kpa),
            "grasps": Table(dict(seq.grasps)),
            "phase_codes": "0 off, 1 rise, 2 settle, 3 hold (established grasp), 4 release",
            "subject": hand.name,
            "hand_size": hand.size,
            "grip_strength": hand.strength,
            "z_offset_m": hand.z_offset_m,
            "marker_offset_deg": float(np.rad2deg(hand.marker_offset_rad)),
        },
        "sensor": sensor.truth(),
    }
    meta = {
        "subject": hand.name,
        "recording": recording,
        "session": f"{recording}-{hand.name}",
        "population": int(population),
        "positions": int(positions),
        "notes": f"simulated {'fixed' if recording == 'LF' else 'random'}-order grasps of subject {hand.name}",
    }
    return LogData(streams={"grip": stream}, meta=meta, truth=truth)


def json_list(values) -> list[float]:
    """Plain floats (an attribute list).

    Parameters
    ----------
    values : iterable of float
        The numbers.

    Returns
    -------
    list of float
        The same numbers as Python floats.
    """
    return [float(v) for v in values]


def write_orientation_set(
    folder: str | Path,
    *,
    subjects: int = 8,
    recordings: tuple[str, ...] = RECORDINGS,
    seed: int = 0,
    **options,
) -> list[Path]:
    """Write one log per subject and recording, ``S<i>-<rec>.h5``, into ``folder``.

    The recording seed of subject ``i``'s ``j``-th recording is ``seed * 1000 + 10 * i + j``.
    Returns the paths written.

    Parameters
    ----------
    folder : path-like
        Where to write (it must exist).
    subjects : int
        Number of subjects.
    recordings : tuple of str
        The recordings of each subject (``"LF"``, ``"LR"``).
    seed : int
        Base seed.
    **options
        More options of :func:`simulate_grasp_orientation`.

    Returns
    -------
    list of Path
        The files written.
    """
    from ..io import Provenance, write_log

    folder = Path(folder)
    paths = []
    for i in range(1, int(subjects) + 1):
        for j, rec in enumerate(recordings):
            s = int(seed) * 1000 + 10 * i + j
            log = simulate_grasp_orientation(s, subject=i, recording=rec, **options)
            log.meta.setdefault("scenario", "grasp-orientation")
            log.meta.setdefault("seed", s)
            path = folder / f"S{i}-{rec}.h5"
            write_log(path, log, compression="gzip", provenance=Provenance(
                command=["robconf", "simulate", "grasp-orientation", "--seed", str(s), "--set", f"subject={i}",
                         "--set", f"recording={rec}"],
                parameters={"scenario": "grasp-orientation", "seed": s, "subject": i, "recording": rec, **options}))
            paths.append(path)
    return paths
