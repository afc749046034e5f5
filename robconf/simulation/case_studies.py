"""Simulated logs of the three case studies of thesis ch. 4.3, normal and poor operators.

- ``anbot-blasting`` (ch. 4.3.1): a person guides the ANBOT grit-blasting robot by its
  handlebar along a serpentine blasting path on a wall, holding the blast button while
  blasting each pass. The robot observes its manipulability μ, the force the operator
  applies, the blasting angle (between the nozzle and the wall normal) and the blast point
  on the wall. A poor operator pushes the arm towards a singular pose, shoves it, tilts the
  nozzle and strays from the path in some intervals.
- ``smart-hoist`` (ch. 4.3.2): a carer manoeuvres the Smart Hoist (a robotic patient lifter)
  through rooms and a corridor. Laser scanner (15 Hz): distance to the nearest wall or
  obstacle; wheel odometry (50 Hz): velocity and acceleration; handle sensor (100 Hz):
  operator force. A poor operator drives too close to walls, too fast, jerkily and with
  excessive force.
- ``teleop`` (ch. 4.3.3): an operator moves a robotic arm's end-effector through a contact
  task with a Phantom Omni. Arm (100 Hz): task ``progress`` (0..1) and the tactile feedback
  ``contact_force``; Omni (500 Hz): stylus ``velocity`` (T, 3), the operator's control input.
  A poor operator stalls, presses hard into the surface and makes erratic inputs.

Operators are human: every operator, normal or poor, has brief, mild lapses (four a minute,
1.2–2 s each: a push a little too hard, a pose a little too close to a singularity, a pass a
little off the path ...). Each lapse goes just past the spec's penalty threshold, so
confidence dips a few hundredths to about a tenth and recovers, without a role change; a poor
operator's misbehaviour is far larger and longer.

Each log holds the streams at realistic, unrelated rates with small clock jitter and sensor
noise (and, for the hoist, laser dropouts as NaN). Ground truth in ``/truth``: attr
``operator``, table ``misbehaviour`` (``start``, ``end``, ``kind``) of the intervals where the
poor operator misbehaves (empty for a normal one), table ``lapses`` (the same columns) of the
brief lapses, and for ANBOT the ``path`` on the wall.
The specs in ``configs/<scenario>.yaml`` score these logs.
"""

from __future__ import annotations

import numpy as np

from ..exceptions import UsageError
from ..logdata import LogData, Stream, Table

__all__ = ["simulate_anbot_blasting", "simulate_smart_hoist", "simulate_teleop", "ANBOT_PATH", "lapses",
           "episode_table", "subject_name"]

#: The serpentine blasting path on the wall (m), the same polyline as configs/anbot-blasting.yaml.
ANBOT_PATH = np.array([[0.0, 0.0], [1.2, 0.0], [1.2, 0.25], [0.0, 0.25], [0.0, 0.5], [1.2, 0.5]])


def _check(duration: float, operator: str, minimum: float) -> None:
    if operator not in ("normal", "poor"):
        raise UsageError(f"operator must be 'normal' or 'poor', got {operator!r}", "--operator")
    if not (isinstance(duration, (int, float)) and np.isfinite(duration) and duration >= minimum):
        raise UsageError(f"duration must be at least {minimum:g} s, got {duration!r}", "--duration")


def _clock(rng: np.random.Generator, rate: float, duration: float, offset: float = 0.0) -> np.ndarray:
    """Sample times at ``rate`` with a little jitter (strictly increasing)."""
    n = int(duration * rate) + 1
    jitter = rng.uniform(-0.1, 0.1, n) / rate
    return offset + np.arange(n) / rate + jitter


def _smooth_noise(rng: np.random.Generator, t: np.ndarray, sd: float, tau: float) -> np.ndarray:
    """A slowly wandering zero-mean signal (Ornstein-Uhlenbeck on the sample times)."""
    from scipy.signal import lfilter

    dt = np.median(np.diff(t)) if len(t) > 1 else 1.0
    a = np.exp(-dt / tau)
    noise = rng.normal(0.0, sd * np.sqrt(1 - a * a), len(t))
    return lfilter([1.0], [1.0, -a], noise)


def _bump(t: np.ndarray, start: float, end: float) -> np.ndarray:
    """0 outside [start, end], a smooth rise to 1 over the first fifth, down over the last."""
    span = max(end - start, 1e-9)
    u = np.clip((t - start) / span, 0.0, 1.0)
    edge = 0.2
    rise = 0.5 - 0.5 * np.cos(np.pi * np.clip(u / edge, 0, 1))
    fall = 0.5 - 0.5 * np.cos(np.pi * np.clip((u - 1 + edge) / edge, 0, 1))
    return np.where((t >= start) & (t <= end), rise - fall, 0.0)


def _episodes(
    rng: np.random.Generator, duration: float, kinds: list[str], lead: float
) -> list[tuple[float, float, str]]:
    """Misbehaviour intervals of a poor operator: one per kind, spread over the run."""
    n = len(kinds)
    usable = duration - lead - 2.0
    slot = usable / n
    out = []
    for i, kind in enumerate(kinds):
        length = min(slot * 0.75, rng.uniform(4.5, 7.0))
        start = lead + i * slot + rng.uniform(0.1, max(0.2, slot - length - 0.1))
        out.append((float(start), float(start + length), kind))
    return out


def lapses(rng: np.random.Generator, duration: float, kinds: list[str], lead: float,
           per_minute: float = 4.0) -> list[tuple[float, float, str]]:
    """A human's brief, mild lapses: ``per_minute`` of them (at least one), 1.2–2 s each.

    One per slot of equal length after ``lead``, at a random place in it; the kinds follow a
    random order of ``kinds`` (repeated), so every kind appears once there are as many slots.

    Parameters
    ----------
    rng : numpy Generator
        The recording's randomness.
    duration : float
        Length of the recording, s.
    kinds : list of str
        The kinds of lapse to draw from.
    lead : float
        Seconds at the start without a lapse.
    per_minute : float
        Lapses per minute.

    Returns
    -------
    list of (float, float, str)
        ``(start, end, kind)`` of each lapse, in time order.
    """
    n = max(1, int(round(per_minute * duration / 60.0)))
    slot = (duration - lead - 1.0) / n
    order = [kinds[i] for i in rng.permutation(len(kinds))]
    out = []
    for i in range(n):
        length = min(rng.uniform(1.2, 2.0), 0.8 * slot)
        start = lead + i * slot + rng.uniform(0.0, slot - length)
        out.append((float(start), float(start + length), order[i % len(order)]))
    return out


def episode_table(episodes: list[tuple[float, float, str]]) -> Table:
    """A ``start``, ``end``, ``kind`` table of episodes.

    Parameters
    ----------
    episodes : list of (float, float, str)
        ``(start, end, kind)`` of each episode.

    Returns
    -------
    Table
        One row per episode.
    """
    return Table({
        "start": np.array([e[0] for e in episodes], dtype=np.float64),
        "end": np.array([e[1] for e in episodes], dtype=np.float64),
        "kind": np.array([e[2] for e in episodes], dtype=object),
    })


def subject_name(operator: str, seed: int) -> str:
    """The simulated operator's ``/meta`` subject: kind and seed (``poor-operator-s7``), so a batch
    summary over many seeds tells the logs apart."""
    return f"{operator}-operator-s{int(seed)}"


def _truth(operator: str, episodes: list[tuple[float, float, str]], slips: list[tuple[float, float, str]],
           **extra) -> dict:
    return {"operator": operator, "misbehaviour": episode_table(episodes), "lapses": episode_table(slips), **extra}


def _active(t: np.ndarray, episodes, kind: str) -> np.ndarray:
    out = np.zeros(len(t))
    for start, end, k in episodes:
        if k == kind:
            out = np.maximum(out, _bump(t, start, end))
    return out


# --------------------------------------------------------------------------- ANBOT
def _path_position(s: np.ndarray, path: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Point at arc length s along the polyline, the unit normal of its segment, and the segment."""
    seg = np.diff(path, axis=0)
    lengths = np.hypot(seg[:, 0], seg[:, 1])
    cum = np.concatenate(([0.0], np.cumsum(lengths)))
    s = np.clip(s, 0, cum[-1])
    i = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1)
    u = (s - cum[i]) / lengths[i]
    point = path[i] + u[:, None] * seg[i]
    tangent = seg[i] / lengths[i][:, None]
    normal = np.c_[-tangent[:, 1], tangent[:, 0]]
    return point, normal, i


def simulate_anbot_blasting(
    *, seed: int, duration: float = 60.0, operator: str = "normal", rate: float = 250.0
) -> LogData:
    """Collaborative grit-blasting with the ANBOT (thesis ch. 4.3.1).

    Parameters
    ----------
    seed : int
    duration : float
        Length of the recording, s (≥ 20).
    operator : {"normal", "poor"}
    rate : float
        Robot controller rate, Hz.

    Returns
    -------
    LogData
        Stream ``robot``: ``manipulability`` (μ, dimensionless), ``operator_force`` (T, 3) N,
        ``blast_angle`` (deg), ``blast_point`` (T, 2) m on the wall, ``blast_button`` (0/1).
    """
    _check(duration, operator, 20.0)
    rng = np.random.default_rng(seed)
    t = _clock(rng, rate, duration)
    lead, tail = 2.0, 1.0
    seg_lengths = np.hypot(*np.diff(ANBOT_PATH, axis=0).T)
    blast_segments = [0, 2, 4]  # the long passes are blasted; the short links are moved over with the button off
    # time along the path: constant speed so the path fits the run (pauses at the pass ends)
    moving = duration - lead - tail
    speed = seg_lengths.sum() / moving
    s = np.clip((t - lead) * speed, 0, seg_lengths.sum())
    s = s + _smooth_noise(rng, t, 0.01, 1.5)  # uneven pace
    s = np.maximum.accumulate(np.clip(s, 0, seg_lengths.sum()))
    point, normal, seg = _path_position(s, ANBOT_PATH)
    button = np.isin(seg, blast_segments) & (t > lead) & (t < duration - tail)
    kinds = ["singular_pose", "excess_force", "bad_angle", "off_path"]
    episodes = _episodes(rng, duration, kinds, lead) if operator == "poor" else []
    slips = lapses(rng, duration, ["near_singular", "hard_push", "tilt", "wander"], lead)

    # tracking error perpendicular to the path: a few mm normally, 6-10 cm when straying,
    # 4-5 cm in a lapse
    lateral = _smooth_noise(rng, t, 0.004, 0.8) + rng.normal(0, 0.001, len(t))
    lateral += rng.uniform(0.06, 0.10) * _active(t, episodes, "off_path")
    lateral += rng.uniform(0.042, 0.05) * _active(t, slips, "wander")
    blast_point = point + lateral[:, None] * normal

    # manipulability: ~0.10 in the working poses, down to 0.02-0.03 when pushed towards a singularity
    mu = 0.10 + 0.012 * np.sin(2 * np.pi * s / 1.2) + _smooth_noise(rng, t, 0.004, 2.0)
    mu -= rng.uniform(0.07, 0.08) * _active(t, episodes, "singular_pose")
    mu -= rng.uniform(0.05, 0.055) * _active(t, slips, "near_singular")
    mu = np.clip(mu + rng.normal(0, 0.0005, len(t)), 0.005, None)

    # operator force on the handlebar: 8-15 N guiding, 40-60 N shoving
    direction = np.c_[normal[:, 1], -normal[:, 0], np.zeros(len(t))]  # along the path (the tangent)
    magnitude = 11.0 + _smooth_noise(rng, t, 2.0, 1.0) + rng.uniform(35, 45) * _active(t, episodes, "excess_force")
    magnitude += rng.uniform(22, 26) * _active(t, slips, "hard_push")
    force = direction * magnitude[:, None] + rng.normal(0, 1.0, (len(t), 3))
    force[:, 2] += 4.0 + _smooth_noise(rng, t, 1.0, 2.0)  # pressing the bar slightly down

    # blasting angle between the nozzle axis and the wall normal, deg: < 10 normally, 30-40 tilted
    angle = 5.0 + _smooth_noise(rng, t, 2.0, 1.5) + rng.uniform(28, 35) * _active(t, episodes, "bad_angle")
    angle += rng.uniform(14, 17) * _active(t, slips, "tilt")
    angle = np.abs(angle + rng.normal(0, 0.3, len(t)))

    robot = Stream(
        time=t,
        signals={
            "manipulability": mu,
            "operator_force": force,
            "blast_angle": angle,
            "blast_point": blast_point,
            "blast_button": button.astype(np.uint8),
        },
        units={"manipulability": "1", "operator_force": "N", "blast_angle": "deg", "blast_point": "m",
               "blast_button": "1"},
        attrs={"device": "ANBOT controller"},
    )
    meta = {"scenario": "anbot-blasting", "robot": "ANBOT", "operator": operator,
            "subject": subject_name(operator, seed),
            "notes": "simulated collaborative grit-blasting (thesis ch. 4.3.1)"}
    return LogData({"robot": robot}, meta, _truth(operator, episodes, slips, path=ANBOT_PATH.copy()))


# --------------------------------------------------------------------------- Smart Hoist
def simulate_smart_hoist(*, seed: int, duration: float = 60.0, operator: str = "normal") -> LogData:
    """Manoeuvring the Smart Hoist through an indoor environment (thesis ch. 4.3.2).

    Parameters
    ----------
    seed : int
    duration : float
        Length of the recording, s (≥ 20).
    operator : {"normal", "poor"}

    Returns
    -------
    LogData
        Streams ``laser`` (15 Hz): ``min_distance`` m to the nearest wall or obstacle (NaN
        where the scan is invalid); ``base`` (50 Hz): ``velocity`` (T, 2) m/s and
        ``acceleration`` (T, 2) m/s²; ``handle`` (100 Hz): ``force`` (T, 3) N.
    """
    _check(duration, operator, 20.0)
    rng = np.random.default_rng(seed)
    lead = 2.0
    kinds = ["near_wall", "too_fast", "jerky", "excess_force"]
    episodes = _episodes(rng, duration, kinds, lead) if operator == "poor" else []
    slips = lapses(rng, duration, ["close_pass", "hurry", "shove"], lead)

    # the motion, on a fine 200 Hz base timeline; each sensor samples it on its own clock
    tf = np.arange(0, duration + 0.5, 1 / 200)
    start_ramp = np.clip((tf - 1.0) / 2.0, 0, 1)
    stop_ramp = np.clip((duration - 1.0 - tf) / 2.0, 0, 1)
    cruise = 0.35 + 0.08 * np.sin(2 * np.pi * tf / 17.0) + _smooth_noise(rng, tf, 0.03, 2.0)
    cruise += 0.55 * _active(tf, episodes, "too_fast") + rng.uniform(0.38, 0.45) * _active(tf, slips, "hurry")
    jerk = _active(tf, episodes, "jerky")
    cruise += jerk * 0.25 * np.sign(np.sin(2 * np.pi * tf / 1.2))  # stop-and-go
    speed = np.clip(cruise * start_ramp * stop_ramp, 0, None)
    heading = np.cumsum(_smooth_noise(rng, tf, 0.25, 3.0)) / 200
    vel = np.c_[speed * np.cos(heading), speed * np.sin(heading)]
    from scipy.ndimage import uniform_filter1d

    vel = uniform_filter1d(vel, size=30, axis=0)  # the base's inertia
    acc = np.gradient(vel, 1 / 200, axis=0)
    clearance = 0.8 + 0.25 * np.sin(2 * np.pi * tf / 11.0) + _smooth_noise(rng, tf, 0.05, 3.0)
    near = _active(tf, episodes, "near_wall")
    clearance = (1 - near) * clearance + near * (0.12 + 0.02 * np.sin(2 * np.pi * tf / 2.0))  # brushing the wall
    close = _active(tf, slips, "close_pass")
    clearance = (1 - close) * clearance + close * rng.uniform(0.27, 0.3)  # a corner taken a little tight
    clearance = np.clip(clearance, 0.05, None)
    push = 14.0 + 10.0 * np.linalg.norm(acc, axis=1) + _smooth_noise(rng, tf, 2.0, 1.0)
    push += 40.0 * _active(tf, episodes, "excess_force") + rng.uniform(24, 28) * _active(tf, slips, "shove")

    def sample(rate: float, offset: float) -> tuple[np.ndarray, np.ndarray]:
        t = _clock(rng, rate, duration, offset)
        return t, np.clip(np.round(t * 200).astype(int), 0, len(tf) - 1)

    t_laser, i_laser = sample(15.0, 0.013)
    dist = clearance[i_laser] + rng.normal(0, 0.01, len(t_laser))
    dropout = rng.random(len(t_laser)) < 0.01
    dist[dropout] = np.nan  # invalid scans
    t_base, i_base = sample(50.0, 0.004)
    velocity = vel[i_base] + rng.normal(0, 0.005, (len(t_base), 2))
    acceleration = acc[i_base] + rng.normal(0, 0.03, (len(t_base), 2))
    t_handle, i_handle = sample(100.0, 0.0)
    hdir = np.c_[np.cos(heading[i_handle]), np.sin(heading[i_handle])]
    force = np.c_[hdir * push[i_handle][:, None], np.full(len(t_handle), -3.0)] + rng.normal(0, 0.8, (len(t_handle), 3))

    streams = {
        "laser": Stream(t_laser, {"min_distance": dist}, {"min_distance": "m"}, {"device": "laser scanner"}),
        "base": Stream(t_base, {"velocity": velocity, "acceleration": acceleration},
                       {"velocity": "m/s", "acceleration": "m/s^2"}, {"device": "wheel odometry"}),
        "handle": Stream(t_handle, {"force": force}, {"force": "N"}, {"device": "handle force sensor"}),
    }
    meta = {"scenario": "smart-hoist", "robot": "Smart Hoist", "operator": operator,
            "subject": subject_name(operator, seed),
            "notes": "simulated patient-lifter manoeuvring (thesis ch. 4.3.2)"}
    return LogData(streams, meta, _truth(operator, episodes, slips))


# --------------------------------------------------------------------------- teleoperation
def simulate_teleop(*, seed: int, duration: float = 60.0, operator: str = "normal") -> LogData:
    """Remote operation of a robotic arm's end-effector with a Phantom Omni (thesis ch. 4.3.3).

    Parameters
    ----------
    seed : int
    duration : float
        Length of the recording, s (≥ 20).
    operator : {"normal", "poor"}

    Returns
    -------
    LogData
        Streams ``arm`` (100 Hz): ``progress`` (0..1 of the task), ``contact_force`` N (the
        tactile feedback); ``omni`` (500 Hz): ``velocity`` (T, 3) m/s of the stylus.
    """
    _check(duration, operator, 20.0)
    rng = np.random.default_rng(seed)
    lead = 2.0
    episodes = _episodes(rng, duration, ["stall", "hard_contact", "erratic"], lead) if operator == "poor" else []
    slips = lapses(rng, duration, ["hesitate", "press", "shaky"], lead)

    tf = np.arange(0, duration + 0.5, 1 / 1000)
    stall = np.maximum(_active(tf, episodes, "stall"), 0.8 * _active(tf, slips, "hesitate"))
    erratic = np.maximum(_active(tf, episodes, "erratic"), 0.4 * _active(tf, slips, "shaky"))
    # the task takes about 50 s at the operator's usual pace (a short run ends before it is done)
    pace = 0.02 * (1 + 0.15 * _smooth_noise(rng, tf, 1.0, 3.0))
    pace = np.clip(pace, 0, None) * (1 - stall) * (tf > lead)
    progress = np.clip(np.cumsum(pace) / 1000, 0, 1)
    contact = 3.0 + 0.8 * np.sin(2 * np.pi * tf / 5.0) + _smooth_noise(rng, tf, 0.5, 1.0)
    contact += 16.0 * _active(tf, episodes, "hard_contact") + rng.uniform(7.5, 9.0) * _active(tf, slips, "press")
    contact = np.clip(contact, 0, None) * (tf > lead - 0.5)
    base_speed = 0.03 + 0.01 * np.sin(2 * np.pi * tf / 7.0)
    direction = np.c_[np.cos(tf / 3), np.sin(tf / 3), 0.2 * np.sin(tf)]
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    vel = direction * base_speed[:, None] * (1 - stall)[:, None]
    wobble = np.c_[np.sin(2 * np.pi * 2.3 * tf), np.sin(2 * np.pi * 3.1 * tf + 1), np.sin(2 * np.pi * 1.7 * tf)]
    vel += erratic[:, None] * 0.12 * wobble

    t_arm = _clock(rng, 100.0, duration, 0.002)
    i_arm = np.clip(np.round(t_arm * 1000).astype(int), 0, len(tf) - 1)
    t_omni = _clock(rng, 500.0, duration, 0.0)
    i_omni = np.clip(np.round(t_omni * 1000).astype(int), 0, len(tf) - 1)
    arm = Stream(
        t_arm,
        {"progress": progress[i_arm] + rng.normal(0, 0.0003, len(t_arm)),
         "contact_force": np.clip(contact[i_arm] + rng.normal(0, 0.15, len(t_arm)), 0, None)},
        {"progress": "1", "contact_force": "N"},
        {"device": "remote arm"},
    )
    omni = Stream(t_omni, {"velocity": vel[i_omni] + rng.normal(0, 0.002, (len(t_omni), 3))},
                  {"velocity": "m/s"}, {"device": "Phantom Omni"})
    meta = {"scenario": "teleop", "robot": "remote arm + Phantom Omni", "operator": operator,
            "subject": subject_name(operator, seed), "notes": "simulated teleoperated contact task (thesis ch. 4.3.3)"}
    return LogData({"arm": arm, "omni": omni}, meta, _truth(operator, episodes, slips))
