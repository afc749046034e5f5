"""Simulated ``role-change`` logs: the blasting-path experiment of thesis ch. 5.

A person guides the blasting robot by its handlebar and moves the blasting point (a laser
spot projected on the wall) clockwise around a rectangular path of four sections (Fig 5.4):
section 1 the top edge, 2 the right edge, 3 the bottom edge, 4 the left edge. The blast
button ``robot/blast_button`` is held while blasting a section and released at each corner,
where the person pauses briefly before the next section.

``robot/blast_point`` (T, 2), m, is the spot on the wall (x right, y up). A normal operator
follows the path with a small, slowly varying tracking error (hand tremor plus a wandering
lateral offset) that stays inside the error boundary of the accuracy spec (default 0.03 m;
the red line of thesis Fig 5.10). A poor operator does the same except in some sections
where they stray: the spot drifts outwards off the path by 7–12 cm over 3.5–5 s and comes back.
Every operator is human: once in each section the spot slips briefly (1.2–2 s) and mildly
(4–4.8 cm at its peak) outwards, just past the boundary, and comes back (``/truth/lapses``).

``robot/operator_force`` (T, 3), N, is the force the person applies to the handlebar: about
8 N along the direction of travel while moving, pressing the bar slightly down, with sensor
noise (the signal whose health the spec watches).

``path`` picks the path on the wall (thesis Fig 5.4b): 1, the 0.8 m x 0.5 m rectangle of
Experiment 1 (the blue path); 2, the path of Experiment 2 (the dashed black path; the thesis
text is not available, so its shape here is our choice: a 0.5 m x 0.8 m upright rectangle,
also clockwise from its top-left corner, four sections). The log of path 2 carries the task
spec with its polyline in ``/meta`` attr ``task_spec``, so ``robconf score`` scores it
against the path followed.

Ground truth under ``/truth``: table ``stray`` (``start``, ``end``: when the spot is outside
the error boundary, ``section``, ``peak_deviation`` m), table ``sections`` (``section``,
``start``, ``end`` of each blasting span), table ``lapses`` (``start``, ``end``, ``kind``),
dataset ``section`` (per robot sample: 1–4 while blasting that section, 0 otherwise) and
attrs ``path`` and ``error_boundary``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..exceptions import UsageError
from ..logdata import LogData, Stream, Table
from .case_studies import episode_table

__all__ = ["simulate_role_change", "PATH", "PATHS", "ERROR_BOUNDARY"]

#: The reference path on the wall, m: clockwise from the top-left corner, four sections.
#: configs/role-change.yaml carries the same polyline.
PATH = np.array([[0.0, 0.5], [0.8, 0.5], [0.8, 0.0], [0.0, 0.0], [0.0, 0.5]])
#: The paths of the two experiments (thesis Fig 5.4b): 1 is :data:`PATH`; 2 is our choice.
PATHS = {1: PATH, 2: np.array([[0.0, 0.8], [0.5, 0.8], [0.5, 0.0], [0.0, 0.0], [0.0, 0.8]])}
#: Distance from the path within which the blasting is accurate enough, m.
ERROR_BOUNDARY = 0.03

_LEAD_IN = 3.0  # s before the first section (button off)
_TAIL = 2.0  # s after the last section
_PAUSE = 1.5  # s at each corner between sections (button off)


def _ou(rng: np.random.Generator, n: int, dt: float, tau: float, sd: float) -> np.ndarray:
    """An Ornstein–Uhlenbeck series of stationary SD ``sd`` and time constant ``tau``."""
    a = np.exp(-dt / tau)
    noise = rng.normal(0.0, sd * np.sqrt(1 - a * a), n)
    out = np.empty(n)
    out[0] = rng.normal(0.0, sd)
    # a first-order recursion, run once per log (not a hot path): scipy's lfilter does it in C
    from scipy.signal import lfilter

    out[1:] = lfilter([1.0], [1.0, -a], noise[1:], zi=[a * out[0]])[0]
    return out


def _excursion(u: np.ndarray) -> np.ndarray:
    """A smooth trapezoid over u in (0, 1): rises over the first quarter, holds, falls over the last."""
    rise = 0.5 - 0.5 * np.cos(np.pi * np.clip(u / 0.25, 0, 1))
    fall = 0.5 - 0.5 * np.cos(np.pi * np.clip((u - 0.75) / 0.25, 0, 1))
    return rise - fall


def simulate_role_change(
    *,
    seed: int,
    duration: float = 60.0,
    operator: str = "normal",
    rate: float = 100.0,
    stray_sections: list[int] | None = None,
    error_boundary: float = ERROR_BOUNDARY,
    path: int = 1,
) -> LogData:
    """Simulate one run of the blasting-path experiment.

    Parameters
    ----------
    seed : int
        Random seed.
    duration : float
        Length of the recording, s (≥ 20; the person's speed adapts so the four sections fit).
    operator : {"normal", "poor"}
        ``poor`` strays from the path in ``stray_sections``.
    rate : float
        Sample rate of the robot stream, Hz (20–1000).
    stray_sections : list of int, optional
        Sections (1–4) where a poor operator strays; default two picked by the seed.
    error_boundary : float
        Tracking error a normal operator stays within outside its lapses, m.
    path : {1, 2}
        The path of Experiment 1 or 2 (:data:`PATHS`).

    Returns
    -------
    LogData
        The log, with its ``/truth``.

    Raises
    ------
    UsageError
        An option out of range.
    """
    where = "robconf simulate role-change"
    if operator not in ("normal", "poor"):
        raise UsageError(f"operator must be normal or poor, got {operator!r}", where)
    if not (isinstance(duration, (int, float)) and duration >= 20):
        raise UsageError(f"duration must be at least 20 s, got {duration!r}", where, "four sections need time")
    if not (isinstance(rate, (int, float)) and 20 <= rate <= 1000):
        raise UsageError(f"rate must be 20–1000 Hz, got {rate!r}", where)
    if not (isinstance(error_boundary, (int, float)) and 0.005 <= error_boundary <= 0.2):
        raise UsageError(f"error_boundary must be 0.005–0.2 m, got {error_boundary!r}", where)
    if path not in PATHS or isinstance(path, bool):
        raise UsageError(f"path must be 1 or 2, got {path!r}", where, "the two paths of thesis Fig 5.4b")
    polyline = PATHS[path]
    rng = np.random.default_rng(seed)
    if stray_sections is None:
        stray_sections = sorted(rng.choice([1, 2, 3, 4], size=2, replace=False).tolist())
    else:
        if not isinstance(stray_sections, (list, tuple)) or not all(s in (1, 2, 3, 4) for s in stray_sections):
            raise UsageError(f"stray_sections must be a list of sections 1–4, got {stray_sections!r}", where)
        stray_sections = sorted(set(int(s) for s in stray_sections))
    if operator == "normal":
        stray_sections = []

    dt = 1.0 / rate
    t = np.arange(0.0, duration, dt)
    n = len(t)
    seg = np.diff(polyline, axis=0)
    lengths = np.hypot(seg[:, 0], seg[:, 1])
    blast_total = duration - _LEAD_IN - _TAIL - 3 * _PAUSE
    # Each section takes time in proportion to its length, with a little person-to-person
    # variation in pace.
    share = lengths * rng.uniform(0.9, 1.1, 4)
    sec_time = blast_total * share / share.sum()
    starts = _LEAD_IN + np.concatenate(([0.0], np.cumsum(sec_time + _PAUSE)[:-1]))
    ends = starts + sec_time

    # Progress s in [0, 4]: section i covers (i, i+1); a minimum-jerk profile in each section
    # (the person accelerates from the corner and slows into the next).
    s = np.zeros(n)
    section = np.zeros(n, dtype=np.int8)
    for i in range(4):
        u = np.clip((t - starts[i]) / sec_time[i], 0.0, 1.0)
        mj = 10 * u**3 - 15 * u**4 + 6 * u**5
        s = np.where(t >= starts[i], i + mj, s)
        section[(t >= starts[i]) & (t < ends[i])] = i + 1
    idx = np.minimum(np.floor(s).astype(int), 3)
    frac = s - idx
    along = polyline[idx] + frac[:, None] * seg[idx]
    unit = seg / lengths[:, None]
    normal = np.stack([-unit[:, 1], unit[:, 0]], axis=1)  # left of the direction of travel

    # Normal tracking error: a wandering lateral offset, squashed so it stays inside 2/3 of
    # the boundary, plus hand tremor (8–12 Hz, sub-millimetre) and along-track jitter.
    lateral = _ou(rng, n, dt, tau=0.6, sd=0.3 * error_boundary)
    lateral = (2 / 3) * error_boundary * np.tanh(lateral / ((2 / 3) * error_boundary))
    tremor = 0.0006 * np.sin(2 * np.pi * rng.uniform(8, 12) * t + rng.uniform(0, 2 * np.pi))
    jitter = _ou(rng, n, dt, tau=0.3, sd=0.003)
    lateral = lateral + tremor

    stray_rows: dict[str, list[Any]] = {"start": [], "end": [], "section": [], "peak_deviation": []}
    for sec in stray_sections:
        i = sec - 1
        # 3.5–5 s off course (the bump's full width), inside the section
        dur = min(rng.uniform(3.5, 5.0), 0.9 * sec_time[i])
        t0 = starts[i] + rng.uniform(0.1, 0.9) * (sec_time[i] - dur)
        peak = rng.uniform(0.07, 0.12)
        # Outwards: left of the direction of travel is outside the clockwise rectangle. An
        # inward drift near a corner would come close to the neighbouring edge and so not
        # be off the path at all.
        sign = 1.0
        bump = _excursion((t - t0) / dur)
        lateral = lateral + sign * peak * bump
        out = (np.abs(lateral) > error_boundary) & (bump > 0)
        if out.any():
            k = np.flatnonzero(out)
            stray_rows["start"].append(float(t[k[0]]))
            stray_rows["end"].append(float(t[k[-1]]))
            stray_rows["section"].append(sec)
            stray_rows["peak_deviation"].append(float(np.max(np.abs(lateral[k]))))

    # one brief, mild lapse in each section (outwards, just past the boundary)
    slips = []
    for i in range(4):
        dur = min(rng.uniform(1.2, 2.0), 0.5 * sec_time[i])
        t0 = starts[i] + rng.uniform(0.1, 0.9) * (sec_time[i] - dur)
        lateral = lateral + rng.uniform(0.04, 0.048) * _excursion((t - t0) / dur)
        slips.append((float(t0), float(t0 + dur), "slip"))

    point = along + lateral[:, None] * normal[idx] + jitter[:, None] * unit[idx]
    button = (section > 0).astype(np.uint8)
    moving = np.gradient(s, dt) > 1e-3  # between the corner pauses
    magnitude = np.where(moving, 8.0, 1.5) + _ou(rng, n, dt, tau=0.8, sd=1.5)
    force = np.c_[unit[idx] * magnitude[:, None], np.full(n, -3.0)] + rng.normal(0.0, 0.5, (n, 3))

    robot = Stream(
        time=t,
        signals={"blast_point": point, "blast_button": button, "operator_force": force},
        units={"blast_point": "m", "blast_button": "1", "operator_force": "N"},
    )
    truth = {
        "stray": Table({
            "start": np.asarray(stray_rows["start"], dtype=float),
            "end": np.asarray(stray_rows["end"], dtype=float),
            "section": np.asarray(stray_rows["section"], dtype=np.int64),
            "peak_deviation": np.asarray(stray_rows["peak_deviation"], dtype=float),
        }),
        "sections": Table({
            "section": np.arange(1, 5),
            "start": starts,
            "end": ends,
        }),
        "lapses": episode_table(slips),
        "section": section,
        "path": polyline.copy(),
        "error_boundary": float(error_boundary),
        "operator": operator,
        "stray_sections": [int(s) for s in stray_sections] or "none",
    }
    width, height = np.ptp(polyline, axis=0)
    meta = {
        "subject": f"S{seed}",
        "operator": operator,
        "experiment": f"blasting path (thesis ch. 5), path {path}",
        "notes": f"blasting point moved clockwise around a {width:g} m x {height:g} m rectangle, four sections",
    }
    if path != 1:
        meta["task_spec"] = path_spec(polyline)
    return LogData(streams={"robot": robot}, meta=meta, truth=truth)


def path_spec(polyline: np.ndarray) -> str:
    """The text of ``configs/role-change.yaml`` with its path replaced by ``polyline``.

    Parameters
    ----------
    polyline : ndarray (n, 2)
        The path's vertices, m.

    Returns
    -------
    str
        The spec's YAML text.
    """
    from ..scoring.spec import bundled_spec_text

    text = bundled_spec_text("role-change")
    old = "path: " + str(PATH.tolist())
    assert text is not None and old in text, "configs/role-change.yaml no longer carries PATH"
    head = "# Experiment 2's path (simulated): the polyline of path_dev replaces Experiment 1's rectangle.\n"
    return head + text.replace(old, "path: " + str(np.asarray(polyline).tolist()))
