"""A physical picture of a right hand in a power grip around a cylindrical handlebar.

The grip sensor is wrapped around the bar: its rows run along the bar (axial, ``z``) and its
columns around the circumference (angle ``phi``, wrapping). A hand in a power grip presses
the bar with a set of pads: the palm, the thenar and hypothenar eminences, three phalanx pads
on each of the four fingers and two on the thumb. In the hand's own frame each pad sits at an
arc length from the reference marker on the palm (thesis Fig 3.5a) and at an axial offset
from the middle of the hand. Turning the hand on the bar to a marked reference position adds
that position's angle to every pad: the pattern moves around the bar.

People differ (thesis Fig 3.6): hand size scales the arc lengths (so a large hand's fingertips
reach further around the bar) and the pad sizes; grip strength scales every pressure; people
hold the bar at different places along it and press with each pad a little differently; the
marker on their hand is not exactly where the palm's centre presses. Every grasp adds a little
jitter in angle, place and pressure. Because the arm loads the bar in one direction in the
world, the pads that face that direction press harder, so the pattern is not only shifted but
also slightly reshaped by the orientation.

A grasp has a time course (thesis Fig 3.7): the hand approaches (no contact), the palm
touches and the fingers close one after another while the pressure rises, the grip overshoots
a little and settles (the *established grasp*, with physiological tremor), and the hand lets
go. :func:`grasp_sequence` renders a whole recording of such grasps as the TRUE pressure field
in kPa, shape ``(T, rows, cols)``, columns wrapping around the circumference.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "BarGeometry",
    "HandProfile",
    "Pad",
    "GraspTiming",
    "GraspSequence",
    "PHASE_OFF",
    "PHASE_RISE",
    "PHASE_SETTLE",
    "PHASE_HOLD",
    "PHASE_RELEASE",
    "hand_pads",
    "make_subject",
    "pad_field",
    "grasp_sequence",
]

# Phase codes of each frame (truth).
PHASE_OFF = 0
PHASE_RISE = 1
PHASE_SETTLE = 2
PHASE_HOLD = 3
PHASE_RELEASE = 4


@dataclass(frozen=True)
class BarGeometry:
    """The instrumented handlebar.

    Parameters
    ----------
    rows, cols : int
        Sensor cells along the bar and around it (the columns wrap).
    radius_m : float
        Bar radius; the cells' angular pitch is ``2*pi/cols``.
    axial_pitch_m : float
        Cell pitch along the bar.
    """

    rows: int = 32
    cols: int = 32
    radius_m: float = 0.02
    axial_pitch_m: float = 0.004

    @property
    def circumference_m(self) -> float:
        """Circumference of the bar, metres."""
        return 2 * np.pi * self.radius_m

    def cell_angles(self) -> np.ndarray:
        """Angle of each column's centre, radians in [0, 2*pi).

        Returns
        -------
        ndarray (cols,)
            The angles.
        """
        return (np.arange(self.cols) + 0.5) * (2 * np.pi / self.cols)

    def cell_z(self) -> np.ndarray:
        """Axial position of each row's centre relative to the middle of the sensor, metres.

        Returns
        -------
        ndarray (rows,)
            The positions.
        """
        return (np.arange(self.rows) - (self.rows - 1) / 2) * self.axial_pitch_m


@dataclass(frozen=True)
class Pad:
    """One contact pad of the hand, in the hand's frame for an average hand.

    Parameters
    ----------
    name : str
        The pad's name.
    arc_m : float
        Arc length around the bar from the reference marker (positive in the direction the
        fingers wrap), metres.
    z_m : float
        Axial offset from the middle of the hand, metres.
    arc_width_m, z_width_m : float
        The pad's half-widths, metres.
    kpa : float
        Its peak pressure at average grip strength.
    """

    name: str
    arc_m: float
    z_m: float
    arc_width_m: float
    z_width_m: float
    kpa: float


def hand_pads() -> list[Pad]:
    """The pads of an average right hand in a power grip (arc lengths in metres).

    Returns
    -------
    list of Pad
        Palm, fingers and thumb pads.
    """
    pads = [
        Pad("palm", 0.000, -0.002, 0.020, 0.030, 18.0),
        Pad("thenar", -0.020, 0.022, 0.013, 0.016, 34.0),
        Pad("hypothenar", -0.004, -0.030, 0.012, 0.013, 26.0),
    ]
    # Fingers (index at +z, beside the thumb, to little finger at -z): proximal, middle and
    # distal phalanx pads further and further around the bar.
    fingers = [("index", 0.026, 1.00), ("middle", 0.008, 1.06), ("ring", -0.010, 1.00), ("little", -0.027, 0.86)]
    for name, z, length in fingers:
        for k, (arc, width, kpa) in enumerate(((0.036, 0.010, 30.0), (0.062, 0.009, 40.0), (0.084, 0.008, 55.0))):
            pads.append(Pad(f"{name}{k + 1}", arc * length, z, width, 0.0075 * length, kpa))
    # The thumb wraps the other way, beside the index finger.
    pads += [Pad("thumb1", -0.044, 0.036, 0.011, 0.010, 36.0), Pad("thumb2", -0.066, 0.040, 0.010, 0.009, 50.0)]
    return pads


@dataclass
class HandProfile:
    """One simulated person.

    Parameters
    ----------
    name : str
        Subject name (``S1`` ...).
    size : float
        Hand size relative to the average hand (arc lengths and pad widths scale with it).
    strength : float
        Grip strength relative to average (scales every pressure).
    z_offset_m : float
        Where the person holds the bar along it, relative to the sensor's middle.
    marker_offset_rad : float
        How far the palm's centre sits from the marker on the person's hand, as an angle.
    pad_gain : ndarray
        Per-pad pressure factors (each person presses with each pad a little differently).
    pads : list of Pad
        The pads of the average hand.
    """

    name: str
    size: float
    strength: float
    z_offset_m: float
    marker_offset_rad: float
    pad_gain: np.ndarray
    pads: list[Pad] = field(default_factory=hand_pads)


def make_subject(index: int, population: int = 0) -> HandProfile:
    """The ``index``-th person (1-based) of a simulated ``population``.

    The same index and population always give the same person, whatever the recording seed,
    so the fixed and random recordings of a subject show the same hand.

    Parameters
    ----------
    index : int
        The person's number, from 1.
    population : int
        Which simulated population (another number: other people).

    Returns
    -------
    HandProfile
        Hand size, grip strength and placement of that person.
    """
    rng = np.random.default_rng([int(population), int(index), 7031])
    pads = hand_pads()
    return HandProfile(
        name=f"S{int(index)}",
        size=float(np.clip(rng.normal(1.0, 0.09), 0.8, 1.22)),
        strength=float(np.clip(rng.lognormal(0.0, 0.25), 0.55, 1.8)),
        z_offset_m=float(np.clip(rng.normal(0.0, 0.008), -0.018, 0.018)),
        marker_offset_rad=float(np.clip(rng.normal(0.0, np.deg2rad(4.0)), -np.deg2rad(9), np.deg2rad(9))),
        pad_gain=np.clip(rng.lognormal(0.0, 0.22, len(pads)), 0.5, 1.8),
        pads=pads,
    )


def _bump(u: np.ndarray) -> np.ndarray:
    """Smooth pad profile: raised cosine of ``|u|<1`` (0 outside), flattened at the top."""
    out = np.zeros_like(u)
    inside = np.abs(u) < 1.0
    out[inside] = (0.5 * (1.0 + np.cos(np.pi * u[inside]))) ** 0.7
    return out


def pad_field(
    hand: HandProfile,
    bar: BarGeometry,
    angle_rad: float,
    *,
    z_shift_m: float = 0.0,
    load_angle_rad: float = np.pi / 2,
    load_effect: float = 0.2,
) -> np.ndarray:
    """The pressure field of each pad at full, settled grip: ``(n_pads, rows, cols)`` kPa.

    Parameters
    ----------
    angle_rad : float
        Where the hand's marker is around the bar (the reference position's angle plus any
        jitter); the pads' angles are their arc lengths over the radius plus this angle.
    z_shift_m : float
        Extra axial shift of this grasp.
    load_angle_rad, load_effect : float
        The arm loads the bar towards ``load_angle_rad`` (in the bar's frame); pads facing it
        press up to ``1 + load_effect`` times harder, pads facing away ``1 - load_effect``.

    hand : HandProfile
        Who grasps.
    bar : BarGeometry
        The handlebar and its sensor.

    Returns
    -------
    ndarray (n_pads, rows, cols)
        Pressure of each pad on each cell, kPa.
    """
    phi = bar.cell_angles()[None, :]  # (1, cols)
    z = bar.cell_z()[:, None]  # (rows, 1)
    out = np.empty((len(hand.pads), bar.rows, bar.cols))
    s = hand.size
    for i, pad in enumerate(hand.pads):
        centre = angle_rad + hand.marker_offset_rad + pad.arc_m * s / bar.radius_m
        # Shortest signed angle between each column and the pad centre (the bar wraps).
        dphi = np.angle(np.exp(1j * (phi - centre)))
        u_arc = dphi * bar.radius_m / (pad.arc_width_m * s)
        u_z = (z - (pad.z_m * s + hand.z_offset_m + z_shift_m)) / (pad.z_width_m * s)
        load = 1.0 + load_effect * np.cos(centre - load_angle_rad)
        out[i] = pad.kpa * hand.strength * hand.pad_gain[i] * load * _bump(u_arc) * _bump(u_z)
    return out


@dataclass(frozen=True)
class GraspTiming:
    """Durations of the phases of one grasp, seconds (each varied by +-20 % per grasp).

    Parameters
    ----------
    approach : float
        From the previous release (or the start) to first contact.
    rise : float
        From first contact to full pressure.
    settle : float
        From full pressure to the established grasp (the overshoot decays).
    hold : float
        The established grasp.
    release : float
        From the start of the release to no contact.
    """

    approach: float = 0.4
    rise: float = 0.35
    settle: float = 0.25
    hold: float = 2.0
    release: float = 0.3


@dataclass
class GraspSequence:
    """A rendered recording of grasps.

    Parameters
    ----------
    time : ndarray (T,)
        Seconds from the start.
    pressure_kpa : ndarray (T, rows, cols)
        The true pressure field.
    phase : ndarray (T,) int8
        :data:`PHASE_OFF`, :data:`PHASE_RISE`, :data:`PHASE_SETTLE`, :data:`PHASE_HOLD` or
        :data:`PHASE_RELEASE`.
    position : ndarray (T,) int16
        Index of the reference position the hand is at while it touches the bar, -1 when off.
    angle_deg : ndarray (T,)
        True angle of the hand's marker around the bar (NaN when off).
    grasp : ndarray (T,) int32
        Grasp number (0, 1, ...), -1 between grasps.
    grasps : dict of ndarray
        One row per grasp: ``start``, ``established_start``, ``established_end``, ``end``
        (seconds), ``position``, ``angle_deg``, ``z_shift_m``, ``strength``.
    """

    time: np.ndarray
    pressure_kpa: np.ndarray
    phase: np.ndarray
    position: np.ndarray
    angle_deg: np.ndarray
    grasp: np.ndarray
    grasps: dict[str, np.ndarray]


def _smoothstep(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def grasp_sequence(
    hand: HandProfile,
    positions: np.ndarray,
    n_positions: int,
    *,
    rng: np.random.Generator,
    rate_hz: float = 100.0,
    duration: float | None = None,
    bar: BarGeometry | None = None,
    timing: GraspTiming | None = None,
    angle_jitter_deg: float = 3.0,
    z_jitter_m: float = 0.002,
    pressure_jitter: float = 0.08,
    tremor: float = 0.02,
    load_effect: float = 0.2,
) -> GraspSequence:
    """Render grasps at the given reference positions, one after another.

    Parameters
    ----------
    hand : HandProfile
        Who grasps.
    positions : array of int
        Reference position of each grasp, in order (stops early when ``duration`` is reached).
    n_positions : int
        Number of marked reference positions, equally spaced around the bar.
    rng : numpy Generator
        Randomness of this recording (jitter, timing, tremor).
    duration : float, optional
        Length of the recording; the last grasp is cut when it runs past the end. Default:
        long enough for every grasp.

    rate_hz : float
        Frame rate of the recording.
    bar : BarGeometry, optional
        The handlebar and its sensor. Default: the thesis's sensor bar.
    timing : GraspTiming, optional
        Phase durations; default :class:`GraspTiming`.
    angle_jitter_deg : float
        SD of the hand's angle around its reference position, per grasp.
    z_jitter_m : float
        SD of the hand's axial position, per grasp.
    pressure_jitter : float
        Relative SD of the grip strength per grasp (and half of it per pad).
    tremor : float
        Relative amplitude of the tremor while holding.
    load_effect : float
        As for :func:`pad_field`.

    Returns
    -------
    GraspSequence
        The frames and the truth of every grasp.
    """
    bar = bar or BarGeometry()
    timing = timing or GraspTiming()
    dt = 1.0 / rate_hz
    # Plan the grasps first (their times), then render.
    plan = []
    t = 0.0
    for pos in positions:
        vary = rng.uniform(0.8, 1.2, 5)
        approach, rise, settle, hold, release = (
            timing.approach * vary[0], timing.rise * vary[1], timing.settle * vary[2],
            timing.hold * vary[3], timing.release * vary[4],
        )
        start = t + approach
        end = start + rise + settle + hold + release
        plan.append((int(pos), start, rise, settle, hold, release))
        t = end
        if duration is not None and t >= duration:
            break
    total = duration if duration is not None else t + timing.approach
    n = max(1, int(round(total * rate_hz)))
    time = np.arange(n) * dt
    field_ = np.zeros((n, bar.rows, bar.cols), dtype=np.float64)
    phase = np.zeros(n, dtype=np.int8)
    position = np.full(n, -1, dtype=np.int16)
    angle = np.full(n, np.nan)
    grasp = np.full(n, -1, dtype=np.int32)
    rows: dict[str, list] = {k: [] for k in (
        "start", "established_start", "established_end", "end", "position", "angle_deg", "z_shift_m", "strength")}
    n_pads = len(hand.pads)
    # Palm first, then the fingers close from the proximal to the distal pads.
    delay_frac = np.array([0.0 if p.name in ("palm", "thenar", "hypothenar") else
                           0.15 + 0.2 * int(p.name[-1]) if p.name[-1].isdigit() else 0.0 for p in hand.pads])
    for g, (pos, start, rise, settle, hold, release) in enumerate(plan):
        ang = 2 * np.pi * pos / n_positions + np.deg2rad(rng.normal(0.0, angle_jitter_deg))
        z_shift = rng.normal(0.0, z_jitter_m)
        strength = float(np.clip(rng.normal(1.0, pressure_jitter), 0.7, 1.3))
        pads = pad_field(hand, bar, ang, z_shift_m=z_shift, load_effect=load_effect)
        pads *= strength * np.clip(rng.normal(1.0, pressure_jitter / 2, n_pads), 0.8, 1.2)[:, None, None]
        est_start = start + rise + settle
        rel_start = est_start + hold
        end = rel_start + release
        i0, i1 = int(np.ceil(start * rate_hz)), min(n, int(np.ceil(end * rate_hz)))
        if i0 >= n:
            break
        tt = time[i0:i1]
        # Envelope of each pad (n_t, n_pads): a staggered rise, an overshoot that settles,
        # tremor while holding, and a release ramp.
        u = (tt[:, None] - start - delay_frac[None, :] * rise) / (rise * (1 - delay_frac[None, :] * 0.6))
        env = _smoothstep(u)
        since = np.clip(tt - (start + rise), 0.0, None)
        overshoot = 1.0 + 0.12 * (tt > start + rise) * np.exp(-since / (settle / 3.0))
        f_tremor = rng.uniform(7.0, 11.0)
        wobble = 1.0 + tremor * np.sin(2 * np.pi * f_tremor * tt + rng.uniform(0, 2 * np.pi)) \
            + tremor * np.sin(2 * np.pi * rng.uniform(0.3, 0.8) * tt + rng.uniform(0, 2 * np.pi))
        down = 1.0 - _smoothstep((tt - rel_start) / release)
        env = env * (overshoot * wobble * down)[:, None]
        field_[i0:i1] = np.einsum("tp,prc->trc", env, pads, optimize=True)
        ph = np.full(len(tt), PHASE_HOLD, dtype=np.int8)
        ph[tt < est_start] = PHASE_SETTLE
        ph[tt < start + rise] = PHASE_RISE
        ph[tt >= rel_start] = PHASE_RELEASE
        phase[i0:i1] = ph
        position[i0:i1] = pos
        angle[i0:i1] = np.rad2deg(ang) % 360.0
        grasp[i0:i1] = g
        for key, value in (("start", start), ("established_start", est_start), ("established_end", rel_start),
                           ("end", end), ("position", pos), ("angle_deg", np.rad2deg(ang) % 360.0),
                           ("z_shift_m", z_shift), ("strength", strength)):
            rows[key].append(value)
    grasps = {k: np.asarray(v, dtype=np.int16 if k == "position" else np.float64) for k, v in rows.items()}
    return GraspSequence(time, field_, phase, position, angle, grasp, grasps)
