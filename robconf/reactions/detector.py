"""The reaction detector on arrays: :class:`ReactionDetector` (docs/method.md §6, thesis ch. 3.3).

A human surprised by the robot tightens the grip: the grasp force F_G rises sharply a
fraction of a second after the robot's misbehaviour. This module finds those rises and says
what caused them:

1. **Condition.** NaN samples are bridged by linear interpolation; a 3-sample running
   median removes one-sample spikes (``despike``); signals faster than ``max_rate`` (250 Hz)
   are averaged in blocks down to the working rate (:func:`condition`).
2. **Filter.** A first-order Butterworth low-pass (``cutoff`` Hz), zero-phase
   (``sosfiltfilt``) offline or causal (``sosfilt``, started at the first sample's steady
   state) with ``causal=True``. First order: a higher order rings before a sharp step when
   run forward and backward, and the undershoot looks like an early change.
3. **Moving baseline.** At every sample, the mean of the filtered force over the
   ``baseline_window`` seconds that end ``guard`` seconds earlier (so the start of a rise
   does not leak into its own baseline), and its SD around the window's own straight line
   (:func:`~robconf.reactions.filters.moving_trend_sd`: wiggles count, a slow ramp does not).
4. **Noise.** The sensor noise per sample is the robust SD of the raw signal's first
   differences, 1.4826·MAD(Δx)/√2 (:func:`~robconf.reactions.filters.difference_noise`), or
   the ``noise`` parameter: a press that ramps over a second changes little from one sample
   to the next, so the task's own force is not taken for noise. σ, the noise left after the
   filters, is that times the filters' noise gain (white noise through the same chain,
   :func:`~robconf.reactions.filters.noise_gain`). Every default level is built from σ.
5. **Candidates.** Samples where the force exceeds the baseline by ``threshold`` (default
   k·σ) and by k of the window's SDs. Runs closer than ``merge_gap`` are merged. After a
   partial release, the rise from the lowest point since is a candidate too.
6. **Onset** (docs/method.md §6, :func:`~robconf.reactions.onsets._pre_event`). Where the
   force leaves its pre-event level on the way to the peak: the last sample before the 50 %
   crossing within max(k·σ, 5 % of the increase) of the level (σ the local noise: the
   filtered sensor noise or the baseline window's wiggles). The level is the trough when the
   force dips first (and after a partial release: the lowest point in between), else the
   baseline median. Then the start of the steep flank
   (:func:`~robconf.reactions.onsets._steep_start`): back along a smooth rise's flank, not
   past a shoulder, forward over a slow drift or sag to the knee; a hinge fit
   (:func:`~robconf.reactions.onsets._hinge_onset`) only for slow rises the noise holds back.
7. **Peak, end, rise time.** An event ends when the force has fallen by ``release_pct`` of its
   increase (counted once the increase is an event's; at most ``max_duration``; NaN when it
   never does); a rise after that is a new event. A fast rise on a resting held force inside
   an event is an event of its own (a reaction while holding a grasp). ``peak`` is the maximum
   up to the end of the force averaged over 0.1 s; ``peak_time`` when it first came within
   5 % of it; ``rise_time`` the 10–90 % rise time; ``baseline`` the pre-event level.
8. **Accept** when ``increase`` ≥ the minimum increase: the larger of ``min_snr``·σ and, for
   a rise from rest (a baseline under max(5σ, 10 % of the increase, the task-scale bound)),
   10 % of the record's robust range (99th − 1st percentile of the filtered force), for a rise
   from a held force ``min_increase_pct`` of it (``min_increase`` replaces it all but the
   relative bound); ``increase_pct`` only from a held force. The event lasts at least
   ``min_duration`` and its peak is not the record's last samples.
9. **Cause.** Changes in the robot signal (F_R) and the human force (F_H) are found the same
   way, two-sided and per component, over a short ``change_window`` and at a higher cutoff.
   The first change in ``[onset − max_latency, onset]`` decides (docs/method.md §6): a robot change
   first → ``unexpected``, ``latency`` = onset − that change; a human change first (earlier
   than the first robot change by more than ``order_tolerance``) → ``human_initiated``;
   neither → ``unknown``. ``latency`` is NaN unless ``unexpected``.

With ``releases=True`` falls of the grip (a release of the grasp) are found by the same steps
on the negated force; they carry ``direction = "fall"`` and a negative ``increase``, and must
fall by at least ``release_pct`` of the force held.

When nothing is found the note says so, and :func:`nothing_found` spells out the noise level,
the thresholds used and the parameters that change them. A note suggests ``invert=True``, from
the signal analysed and never when the caller inverted it, when the rises are mostly returns
from falls (back up to the level the record rests at).

Everything per sample is vectorised (filters, cumulative-sum moving statistics, masks);
Python loops run once per candidate event only.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._params import Interval, validate_params
from .._util import true_runs
from ..exceptions import DataError
from .filters import (
    _as_signal,
    condition,
    difference_noise,
    lowpass,
    moving_baseline,
    moving_trend_sd,
    noise_gain,
    robust_sd,
    sampling_rate,
)
from .onsets import (
    _HINGE_TOP,
    _LEVEL_SHARE,
    _centred_mean,
    _half_crossing,
    _hinge_onset,
    _last_below,
    _pre_event,
    _refine_onset,
    _run_max,
    _steep_start,
    _trend_sd,
)
from .table import COLUMNS, _empty_table, summarize_reactions

__all__ = ["DETECTOR_CONSTRAINTS", "ReactionDetector", "ReactionResult", "detect_reaction_events", "nothing_found"]

#: A rise from 20 to 50 % of its increase in at most this, s, is a fast one (see ``_onset``).
_FAST_RISE = 0.2
#: Width, s, of the average the peak is the maximum of.
_PEAK_WINDOW = 0.1


#: "Mostly": the ``invert`` note needs returns from falls to hold more than this share of the rises' increase.
_RETURN_SHARE = 0.5
#: A return from a fall comes back to the record's rest level within this share of its increase.
_RETURN_TOLERANCE = 0.25
#: Task-scale bound: this share of the record's robust range (99th - 1st percentile of the filtered force).
_SCALE_SHARE = 0.10
#: A baseline is a meaningful force from max(this many σ, _NEAR_ZERO_SHARE of the increase) up.
_NEAR_ZERO_SNR = 5.0
_NEAR_ZERO_SHARE = 0.10


def _returns(rises: list[dict[str, Any]], rest: float) -> tuple[int, float]:
    """The rises that are the way back from a fall: from below the record's rest level (the level
    it starts at) to about that level. On a sensor whose force reads negative every release
    looks like that; a press from rest (or from a sensor offset) goes above it. Returns their
    count and their share of the rises' total increase (a few small bumps do not outweigh them)."""
    back = [r for r in rises if r["baseline"] < rest - 0.5 * r["increase"]
            and abs(r["peak"] - rest) <= _RETURN_TOLERANCE * r["increase"]]
    total = sum(r["increase"] for r in rises)
    return len(back), (sum(r["increase"] for r in back) / total if total > 0 else 0.0)


@dataclass(frozen=True)
class _Levels:
    """The data-derived levels of one detection (docs/method.md §6): what every event is held to.

    ``floor`` is ``min_snr``·σ (or the ``min_increase`` parameter, which then is the whole
    bound), ``scale`` the task-scale bound (10 % of the robust range), ``pct`` the relative
    bound in % of a held force (``min_increase_pct`` for rises, ``release_pct`` for falls).
    """

    sigma: float
    threshold: float
    tolerance: float
    floor: float
    scale: float
    pct_rise: float
    pct_fall: float
    override: bool

    def rest(self, increase: Any) -> Any:
        """Below this a baseline is rest, not a held force: max(5σ, 10 % of the increase) and,
        unless ``min_increase`` is given, the task-scale bound (0.1 N under a 0.7 N bump in a
        task of 25 N presses is not a grasp)."""
        near = np.maximum(_NEAR_ZERO_SNR * self.sigma, _NEAR_ZERO_SHARE * np.asarray(increase, dtype=np.float64))
        return near if self.override else np.maximum(near, self.scale)

    def meaningful(self, held: float, increase: float) -> bool:
        """A baseline that is a force (a held grasp), not rest or a sensor offset."""
        return bool(held >= self.rest(increase))

    def bound(self, held: float, increase: float, sign: int) -> float:
        """The minimum increase for a rise (``sign`` -1: a fall) from ``held`` of ``increase``."""
        return float(self.bound_array(held, np.asarray([increase]), sign)[0])

    def bound_array(self, held: Any, increase: Any, sign: int) -> np.ndarray:
        """:meth:`bound` for many held forces or candidate increases at once (vectorised)."""
        pct = self.pct_rise if sign > 0 else self.pct_fall
        relative = np.maximum(self.floor, pct / 100.0 * np.asarray(held, dtype=np.float64))
        if self.override:
            near = self.floor
        else:
            near = max(self.floor, self.scale)
        return np.where(held >= self.rest(increase), relative, near)

    def bound_name(self, held: float, increase: float, sign: int) -> str:
        """Which bound applied: ``relative`` (a held force), ``task scale`` or ``noise`` (from rest)."""
        if self.meaningful(held, increase):
            return "relative"
        return "task scale" if not self.override and self.scale > self.floor else "noise"


# --------------------------------------------------------------------------- the detector
@dataclass
class ReactionResult:
    """What :meth:`ReactionDetector.detect` found.

    Attributes
    ----------
    table : dict of str to ndarray
        The ``/reactions`` columns (:data:`COLUMNS`), one row per event, sorted by onset.
    summary : list of dict
        Table 3.7: one row per kind (and ``release`` for falls).
    thresholds : dict
        Every parameter and data-derived threshold used.
    robot_events, human_events : ndarray
        Onset times of the changes found in the robot and human signals.
    filtered, filtered_time : ndarray
        The filtered grasp force and its times (the working rate; for plots).
    notes : list of str
        Plain-language remarks (constant signal, NaN bridged, nothing found ...).
    """

    table: dict[str, np.ndarray]
    summary: list[dict[str, Any]]
    thresholds: dict[str, Any]
    robot_events: np.ndarray = field(default_factory=lambda: np.zeros(0))
    human_events: np.ndarray = field(default_factory=lambda: np.zeros(0))
    filtered: np.ndarray | None = None
    filtered_time: np.ndarray | None = None
    notes: list[str] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.table["onset"])

    @property
    def found(self) -> bool:
        """True when at least one event was found."""
        return len(self) > 0


_POSITIVE = Interval(float, 0, None, closed="neither")
_NON_NEGATIVE = Interval(float, 0, None)
#: What each parameter of :class:`ReactionDetector` (and of the ``detect-reactions`` step)
#: accepts: declared once, checked by :func:`robconf._params.validate_params`.
DETECTOR_CONSTRAINTS: dict[str, list[Any]] = {
    "k": [_POSITIVE],
    "noise": [_POSITIVE, None],
    "threshold": [_POSITIVE, None],
    "min_increase": [_NON_NEGATIVE, None],
    "min_snr": [_POSITIVE],
    "min_increase_pct": [_NON_NEGATIVE],
    "max_latency": [_POSITIVE],
    "baseline_window": [_POSITIVE],
    "guard": [_NON_NEGATIVE],
    "cutoff": [_POSITIVE],
    "order": [Interval(int, 1, 8)],
    "causal": ["boolean"],
    "releases": ["boolean"],
    "max_duration": [_POSITIVE],
    "merge_gap": [_NON_NEGATIVE],
    "change_window": [_POSITIVE],
    "change_k": [_POSITIVE, None],
    "change_cutoff": [_POSITIVE],
    "order_tolerance": [_NON_NEGATIVE],
    "despike": [Interval(int, 0, 101)],
    "min_duration": [_NON_NEGATIVE],
    "max_rate": [Interval(float, 20, None)],
    "release_pct": [Interval(float, 0, 100, closed="right")],
}


class ReactionDetector:
    """Find reactions in a grasp-force signal and classify their cause.

    Parameters
    ----------
    k : float
        Candidate threshold in noise SDs above the moving baseline (> 0).
    noise : float, optional
        The sensor's noise SD per sample, in the force's unit (> 0); default estimated from
        the first differences of the signal (:func:`~robconf.reactions.filters.difference_noise`).
        The thresholds use σ, this noise as it is left after the filters.
    threshold : float, optional
        Candidate threshold above the moving baseline, in the force's unit (> 0); default k·σ.
    min_increase : float, optional
        Smallest increase (peak − baseline) in the force's unit; default the larger of
        ``min_snr``·σ and the task-scale bound (a rise from rest: 10 % of the record's robust
        range; a rise from a held force: ``min_increase_pct`` of it).
    min_snr : float
        Smallest increase in filtered-noise SDs σ when ``min_increase`` is not given (> 0):
        small enough for a 3 N press under 1 N of sensor noise, large enough that a clean
        sensor's 0.1 N wiggles are not presses.
    min_increase_pct : float
        Smallest increase relative to a held force (a baseline of at least max(5σ, 10 % of
        the increase)), in %.
    max_latency : float
        Longest time, s, from a robot or human change to the onset it explains.
    baseline_window : float
        Length, s, of the moving baseline window.
    guard : float
        Gap, s, between the baseline window and the sample it is the baseline of.
    cutoff : float
        Low-pass cutoff, Hz.
    order : int
        Butterworth order.
    causal : bool
        Causal filter (what the robot could compute on line) instead of zero-phase.
    releases : bool
        Also find falls of the grasp force (releases).
    max_duration : float
        Longest event, s: the search for the end stops there.
    merge_gap : float
        Threshold crossings closer than this, s, belong to one candidate.
    change_window : float
        Baseline window, s, for the changes of the robot and human signals (short, so a
        slow wander is not a change).
    change_k : float, optional
        Threshold in SDs for those changes; default ``k``.
    change_cutoff : float
        Low-pass cutoff, Hz, for the robot and human signals: higher than ``cutoff`` because
        a robot's jump is sharp and its timing is what the classification compares.
    order_tolerance : float
        A human change less than this, s, before the robot change does not count as
        "first" (both signals see one mechanical event).
    despike : int
        Width in samples of a running median applied before the low-pass (removes one- or
        two-sample spikes that a low-pass would smear into a bump); 0 or 1 switches it off.
    min_duration : float
        Shortest event, s, from onset to end: a twitch or an artefact that is over sooner is
        not a reaction.
    release_pct : float
        How much must go for the force to be let go of, % (0 < .. <= 100): an event ends when
        the force has fallen by this share of its increase (a rise after that is a new event,
        measured from the lowest point in between), and with ``releases`` a fall must be at
        least this share of the force held before it (letting go, not relaxing a little).
    max_rate : float
        Working rate, Hz: faster signals are averaged in blocks down to between this and
        twice this before filtering (see :func:`condition`).
    """

    def __init__(
        self,
        k: float = 4.0,
        noise: float | None = None,
        threshold: float | None = None,
        min_increase: float | None = None,
        min_snr: float = 20.0,
        min_increase_pct: float = 15.0,
        max_latency: float = 0.5,
        baseline_window: float = 1.0,
        guard: float = 0.1,
        cutoff: float = 10.0,
        order: int = 1,
        causal: bool = False,
        releases: bool = False,
        max_duration: float = 10.0,
        merge_gap: float = 0.05,
        change_window: float = 0.3,
        change_k: float | None = None,
        change_cutoff: float = 20.0,
        order_tolerance: float = 0.02,
        despike: int = 3,
        min_duration: float = 0.2,
        max_rate: float = 250.0,
        release_pct: float = 50.0,
    ):
        self.k = k
        self.noise = noise
        self.threshold = threshold
        self.min_increase = min_increase
        self.min_snr = min_snr
        self.min_increase_pct = min_increase_pct
        self.max_latency = max_latency
        self.baseline_window = baseline_window
        self.guard = guard
        self.cutoff = cutoff
        self.order = order
        self.causal = causal
        self.releases = releases
        self.max_duration = max_duration
        self.merge_gap = merge_gap
        self.change_window = change_window
        self.change_k = change_k
        self.change_cutoff = change_cutoff
        self.order_tolerance = order_tolerance
        self.despike = despike
        self.min_duration = min_duration
        self.max_rate = max_rate
        self.release_pct = release_pct

    def check_params(self) -> None:
        """Validate every parameter against :data:`DETECTOR_CONSTRAINTS`.

        Raises
        ------
        ParameterError
            Naming the parameter.
        """
        validate_params(DETECTOR_CONSTRAINTS, self.params(), "ReactionDetector")

    def params(self) -> dict[str, Any]:
        """The constructor parameters (scikit-learn's ``get_params``)."""
        return {k: getattr(self, k) for k in DETECTOR_CONSTRAINTS}

    # -- changes of the robot / human signals
    def changes(self, time: Any, values: Any, name: str = "signal") -> tuple[np.ndarray, dict[str, Any]]:
        """Onset times of fast changes (either direction) in a force signal.

        Returns
        -------
        onsets : ndarray
            Times of the starts of the changes, sorted.
        info : dict
            Noise and threshold used.
        """
        self.check_params()
        t, x, _ = _as_signal(time, values, name, vector=True)
        t, x, fs_in, _ = condition(t, x, despike_width=0, causal=bool(self.causal), max_rate=float(self.max_rate))
        fs = sampling_rate(t)
        y, fc = lowpass(x, fs, self.change_cutoff, int(self.order), bool(self.causal))
        w = max(2, int(round(self.change_window * fs)))
        g = max(1, int(round(min(self.guard, self.change_window / 4) * fs)))
        mean, sd, valid = moving_baseline(y, w, g, max(2, w // 2))
        dev = y - mean
        if dev.ndim == 1:
            y, dev, sd = y[:, None], dev[:, None], sd[:, None]
        sigmas = np.array([robust_sd(dev[valid, j][:: max(1, len(dev) // 200_000)]) for j in range(dev.shape[1])])
        k = float(self.change_k if self.change_k is not None else self.k)
        info: dict[str, Any] = {"noise_sd": [float(v) for v in sigmas] if len(sigmas) > 1 else float(sigmas[0]),
                                "k": k, "window_s": self.change_window, "cutoff_hz": fc, "rate_hz": fs_in,
                                "working_rate_hz": fs}
        merge = max(1, int(round(self.merge_gap * fs)))
        back = max(2, int(round(self.change_window * fs)))
        n = len(y)
        onsets: list[int] = []
        # each component and each direction on its own: a Butterworth filter's small undershoot
        # before a step must not join a wander of the other sign into one change
        for j, sigma in enumerate(sigmas):
            if not math.isfinite(sigma) or sigma <= 0:
                sigma = float(np.nanstd(dev[valid, j])) if valid.any() else 0.0
                if not sigma > 0:
                    continue
            unit_sd = np.where(valid, np.maximum(np.nan_to_num(sd[:, j], nan=sigma), sigma), np.inf)
            for sign in (1.0, -1.0):
                d = sign * dev[:, j]
                starts, stops = true_runs(valid & (d > k * unit_sd), merge)
                if not len(starts):
                    continue
                # a change must reach twice the threshold: a slow wander that grazes it is not one
                starts = starts[_run_max(d, starts, stops) >= 2.0 * k * unit_sd[starts]]
                ys = sign * y[:, j]
                onsets += [_refine_onset(ys, int(c), max(0, int(c) - back), min(n, int(c) + back), 0.2)
                           for c in starts]
        out = np.unique(t[np.asarray(onsets, dtype=np.int64)]) if onsets else np.zeros(0)
        if len(out) > 1:  # one change seen in several components or twice: keep the first
            out = out[np.concatenate([[True], np.diff(out) > self.merge_gap])]
        info["threshold"] = [float(k * v) for v in sigmas] if len(sigmas) > 1 else float(k * sigmas[0])
        return out, info

    # -- the grasp force
    def detect(
        self,
        time: Any,
        force: Any,
        *,
        human: tuple[Any, Any] | None = None,
        robot: tuple[Any, Any] | None = None,
        name: str = "grasp force",
        human_name: str = "human force",
        robot_name: str = "robot signal",
        inverted: bool = False,
    ) -> ReactionResult:
        """Find the reactions in ``force`` sampled at ``time``.

        Parameters
        ----------
        time, force : array-like, shape (T,)
            The grasp force F_G (any unit; thresholds follow it).
        human, robot : (time, values), optional
            F_H and F_R (or any robot signal); values (T,) or (T, d).
        name, human_name, robot_name : str
            Names of the signals in error messages.
        inverted : bool
            The caller already negated ``force`` (a sensor that reads negative): no note
            suggests negating it (again).

        Returns
        -------
        ReactionResult
            An empty table (and a note) when nothing is found.

        Raises
        ------
        ParameterError
            A parameter out of range.
        DataError
            All-NaN signal, too few samples, a record shorter than the baseline window.
        """
        self.check_params()
        t, x, nbad = _as_signal(time, force, name, vector=False)
        span = float(t[-1] - t[0])
        need = self.baseline_window + self.guard
        if span <= need:
            raise DataError(
                f"{name}: record of {span:.3g} s is shorter than the baseline window ({need:.3g} s with the guard)",
                name,
                "give a shorter baseline_window",
            )
        raw_t, raw_x = t, x
        t, x, fs_in, block = condition(t, x, despike_width=int(self.despike), causal=bool(self.causal),
                                       max_rate=float(self.max_rate))
        fs = sampling_rate(t)
        y, fc = lowpass(x, fs, self.cutoff, int(self.order), bool(self.causal))
        w = max(2, int(round(self.baseline_window * fs)))
        g = int(round(self.guard * fs))
        mean, _, valid = moving_baseline(y, w, g, max(2, w // 2))
        sd = moving_trend_sd(y, w, g)
        sensor = float(self.noise) if self.noise is not None else difference_noise(raw_x)
        gain = noise_gain(fs_in, self._filter_chain(fc)) if sensor > 0 else 0.0
        sigma = sensor * gain
        notes: list[str] = []
        if nbad:
            notes.append(f"{nbad} non-finite samples of {name} bridged by linear interpolation")
        constant = not float(np.ptp(raw_x)) > 1e-12 * max(1.0, float(np.max(np.abs(raw_x))))
        level = float(self.threshold) if self.threshold is not None else float(self.k) * sigma
        min_inc = float(self.min_increase) if self.min_increase is not None else float(self.min_snr) * sigma
        # the record's robust force range: its slow task force, what a press is measured against
        p1, p99 = (float(v) for v in np.percentile(y[::max(1, len(y) // 200_000)], [1.0, 99.0]))
        levels = _Levels(sigma=sigma, threshold=level, tolerance=float(self.k) * sigma, floor=min_inc,
                         scale=_SCALE_SHARE * (p99 - p1), pct_rise=float(self.min_increase_pct),
                         pct_fall=float(self.release_pct), override=self.min_increase is not None)
        thresholds = {
            **{k_: v for k_, v in self.params().items()},
            "rate_hz": fs_in,
            "working_rate_hz": fs,
            "cutoff_hz_used": fc,
            "sensor_noise_sd": sensor,
            "noise_source": "parameter noise" if self.noise is not None else
            "robust SD of the first differences of the raw signal (1.4826 MAD / sqrt 2)",
            "noise_gain": gain,
            "noise_sd": sigma,
            "threshold_used": level,
            "threshold_source": "parameter threshold" if self.threshold is not None else "k x noise_sd",
            "min_increase_used": min_inc,
            "min_increase_source": "parameter min_increase" if self.min_increase is not None else
            "min_snr x noise_sd",
            "robust_range": p99 - p1,
            "task_scale_bound": levels.scale,
            "task_scale_source": "10 % of the robust range (99th - 1st percentile of the filtered force)",
            "samples": int(len(raw_t)),
            "duration_s": span,
        }
        robot_events = np.zeros(0)
        human_events = np.zeros(0)
        if robot is not None:
            robot_events, thresholds["robot_change"] = self.changes(*robot, name=robot_name)
        if human is not None:
            human_events, thresholds["human_change"] = self.changes(*human, name=human_name)
        if constant:
            notes.append(f"{name} is constant: no reaction can be found")
            return ReactionResult(_empty_table(), summarize_reactions(_empty_table()), thresholds,
                                  robot_events, human_events, y, t, notes + ["no reaction found"])

        rows = self._events(t, y, mean, sd, valid, levels, +1)
        rest = float(np.median(y[:w]))
        returns, share = _returns(rows, rest)
        thresholds["rest_level"] = rest
        thresholds["returns_from_falls"] = returns
        if not inverted and rows and share > _RETURN_SHARE:
            notes.append(f"{returns} of the {len(rows)} rises of {name} come back up from below to the level it "
                         "rests at: the events are falls, as on a sensor whose force reads negative; "
                         "invert=True analyses them")
        if self.releases:
            rows += self._events(t, -y, -mean, sd, valid, levels, -1)
        rows.sort(key=lambda r: r["onset"])
        notes += _bound_notes(rows, levels)
        thresholds["bounds_used"] = {b: sum(1 for r in rows if r["_bound"] == b)
                                     for b in ("task scale", "relative", "noise")}
        table = _empty_table()
        if rows:
            table = {c: np.array([r[c] for r in rows], dtype=object if c in ("kind", "direction") else np.float64)
                     for c in COLUMNS}
            self._classify(table, robot_events, human_events)
        else:
            notes.append("no reaction found")
        return ReactionResult(table, summarize_reactions(table), thresholds, robot_events, human_events, y, t, notes)

    def _filter_chain(self, fc: float):
        """The conditioning and low-pass of :meth:`detect` as one function (for :func:`noise_gain`)."""
        def chain(t: np.ndarray, x: np.ndarray) -> np.ndarray:
            t, x, _, _ = condition(t, x, despike_width=int(self.despike), causal=bool(self.causal),
                                   max_rate=float(self.max_rate))
            return lowpass(x, sampling_rate(t), fc, int(self.order), bool(self.causal))[0]
        return chain

    def _events(self, t, y, mean, sd, valid, levels: _Levels, sign) -> list[dict[str, Any]]:
        """Events of one direction; ``y`` is the (for falls negated) filtered force."""
        fs = sampling_rate(t)
        n = len(y)
        # above the threshold and above k SDs of the baseline window's wiggles (around its own
        # straight line: a slow ramp or drift in the window does not raise the bar)
        mask = valid & (y - mean > np.maximum(levels.threshold, float(self.k) * np.nan_to_num(sd, nan=0.0)))
        starts, _ = true_runs(mask, max(1, int(round(self.merge_gap * fs))))
        w = max(2, int(round(self.baseline_window * fs)))
        g = int(round(self.guard * fs))
        span = max(2, int(round(self.max_duration * fs)))
        edge = int(round(_PEAK_WINDOW * fs))
        top = _centred_mean(y, max(1, edge))

        def local(i: int) -> float:
            """The baseline window's wiggles before ``i`` in σ (never reaching into the previous event)."""
            if not levels.sigma > 0:
                return 0.0
            if i - g - w >= first:  # the whole window: the moving statistic has it already
                return float(np.nan_to_num(sd[i])) / levels.sigma
            seg = y[max(first, i - g - w):max(first, i - g)]
            return _trend_sd(seg) / levels.sigma if len(seg) >= 3 else 0.0

        first = 0
        rows: list[dict[str, Any]] = []
        busy_until = -1
        pending = [int(v) for v in starts]
        repress: set[int] = set()
        rows_idx: list[tuple[int, int, int, float]] = []  # onset, half crossing, end, level of each row
        while pending:  # once per candidate
            s = pending.pop(0)
            nested = s <= busy_until
            if nested and not (rows and self._held_rest(y, s, rows_idx[-1], w, g, levels)):
                continue
            first = rows_idx[-1][1] + 1 if nested else busy_until + 1
            lo = max(first, s - w - g)
            # a first measure from the moving baseline at the crossing, then the pre-event level
            # (a re-press: from the lowest point since the last event, where it starts)
            base = min(float(mean[s]), float(np.min(y[lo:s + 1]))) if s in repress else float(mean[s])
            e, first_end, p, _, increase = self._measure(t, y, top, s, s, base, levels, sign, span)
            # cheap rejection: well under the bound even from this first level (a dip before
            # the rise can make the true increase larger, hence only half of it)
            if increase < max(levels.floor, 0.5 * levels.bound(sign * base, increase, sign)):
                continue
            # the onset tolerance's noise is the local one: the filtered sensor noise or the
            # baseline window's own wiggles (a grip's slow physiological wander), as for the candidates
            # (a re-press's window is the release before it: its noise is the sensor's)
            base, onset, trough, _ = _pre_event(y, lo, p, first, w, g, base, increase, float(top[p]),
                                                levels.tolerance * (1.0 if s in repress else max(1.0, local(s))),
                                                re_press=s in repress)
            onset = self._refine(y, onset, p, base, max(trough, lo), first, levels.sigma, fs, w)
            if onset - lo > w + g:  # a slow wander crossed long before the rise: its level is the one just before
                lo = max(first, onset - w - g)
                base, onset, trough, _ = _pre_event(y, lo, p, first, w, g, base, float(top[p]) - base,
                                                    float(top[p]), levels.tolerance * max(1.0, local(onset)))
                onset = self._refine(y, onset, p, base, max(trough, lo), first, levels.sigma, fs, w)
            # measured again from the onset and the level, within the first measure's end when
            # it found one: the event stays the rise that was found, not a later one that a bump
            # too small to be an event would merge into it
            limit = e + 1 - onset if math.isfinite(first_end) else span
            e, end_t, p, p_time, increase = self._measure(t, y, top, onset, max(s, onset), base, levels, sign, limit)
            held = sign * base  # the force the rise starts from (for a fall: the force let go of)
            if increase <= 0 or increase < levels.bound(held, increase, sign):
                continue
            if not math.isfinite(end_t) and limit < span:  # an event: its end may lie beyond the first measure's
                e, end_t, p, p_time, increase = self._measure(t, y, top, onset, max(s, onset), base, levels, sign,
                                                              span)
            meaningful = levels.meaningful(held, increase)
            if sign < 0 and not meaningful:  # a "fall" from rest or below zero is no release
                continue
            if p >= n - 1 - edge:  # still rising when the record stops: no peak to measure (a drift,
                continue           # or a cut-off event)
            if math.isfinite(end_t) and end_t - float(t[onset]) < float(self.min_duration):
                continue
            if nested:
                # a rise on a held force inside the previous event (a reaction while holding a
                # grasp) is an event of its own when it is fast; the previous one stops there
                half = _half_crossing(y, onset, p, base, increase)
                if half - _last_below(y, onset, half, base + 0.2 * increase) > _FAST_RISE * fs:
                    continue
                prev_onset, _, _, prev_base = rows_idx[-1]
                rows[-1].update(self._row(t, y, top, prev_onset, onset - 1, math.nan, prev_base, sign))
                if math.isfinite(rows[-1]["increase_pct"]):
                    rows[-1]["increase_pct"] = 100.0 * rows[-1]["increase"] / rows[-1]["baseline"]
            rise = y[onset:p + 1] - base
            i10 = int(np.argmax(rise >= 0.1 * increase))
            i90 = int(np.argmax(rise >= 0.9 * increase))
            busy_until = e
            # (its half crossing: the top may lie in a reaction on it, found later)
            rows_idx.append((onset, _half_crossing(y, onset, p, base, increase), e, base))
            if math.isfinite(end_t):
                # a re-press after a partial release: the wiggles of the window (the release
                # itself) hide it from the candidate test, so look for it from the end
                again = self._again(y, e, span, levels, sign, base + 0.1 * increase)
                if again is not None:
                    bisect.insort(pending, again)
                    repress.add(again)
            pct = 100.0 * increase / held if meaningful else math.nan
            rows.append({
                "onset": float(t[onset]),
                "peak_time": float(t[p_time]),
                "end": end_t,
                "baseline": held,
                "peak": sign * float(top[p]),
                "increase": sign * increase,
                "increase_pct": sign * pct,
                "latency": math.nan,
                "kind": "unknown",
                "rise_time": float(t[onset + i90] - t[onset + i10]),
                "direction": "rise" if sign > 0 else "fall",
                "robot_event": math.nan,
                "human_event": math.nan,
                "human_latency": math.nan,
                "threshold": sign * (float(mean[s]) + levels.threshold),
                "_bound": levels.bound_name(held, increase, sign),
            })
        return rows

    def _held_rest(self, y, s, prev, w, g, levels: _Levels) -> bool:
        """True when the baseline window before candidate ``s`` lies after the half crossing of the
        previous event ``prev`` (onset, half crossing, end, level) and the force rests in it: within
        the onset tolerance of the previous increase (a held grasp, not a wipe's oscillation)."""
        onset, half, _, base = prev
        lo, hi = s - g - w, s - g
        if lo <= half or hi - lo < 3:
            return False
        seg = y[lo:hi]
        increase = float(np.median(seg)) - base
        return float(np.ptp(seg)) <= max(levels.tolerance, _LEVEL_SHARE * abs(increase))

    def _row(self, t, y, top, onset, last, end_t, base, sign) -> dict[str, Any]:
        """Peak, peak time, increase and rise time of an event from ``onset`` up to ``last``."""
        head = top[onset:last + 1] - base
        p = onset + int(np.argmax(head))
        increase = float(top[p] - base)
        p_time = onset + int(np.argmax(head >= 0.95 * increase))
        rise = y[onset:p + 1] - base
        i10 = int(np.argmax(rise >= 0.1 * increase))
        i90 = int(np.argmax(rise >= 0.9 * increase))
        return {"peak_time": float(t[p_time]), "end": end_t, "peak": sign * float(top[p]),
                "increase": sign * increase, "rise_time": float(t[onset + i90] - t[onset + i10])}

    def _again(self, y, e, span, levels: _Levels, sign, above: float) -> int | None:
        """A re-press after the partial release that ended an event at ``e``: the first sample
        where the force has risen again from its lowest point since by half the minimum increase
        for a rise from there, while that lowest point is still above ``above`` (the released
        force did not come back to its level: after a full release the next rise is an event
        like any other); None when there is none within ``span``."""
        seg = y[e:min(len(y), e + span)]
        low = np.minimum.accumulate(seg)
        up = seg - low
        hits = np.flatnonzero((up >= 0.5 * levels.bound_array(sign * low, np.zeros(len(low)), sign))
                              & (low > above))
        return e + int(hits[0]) if len(hits) else None

    def _refine(self, y, onset, p, base, lo, first, sigma, fs, w):
        """Move the level onset to the start of the steep part of the rise (:func:`_steep_start`).

        The level rule stops where the force is 5 % of the increase up: a smooth rise leaves
        its level earlier (walk back along the flank while the slope exceeds 15 % of the
        steepest), a slow wander or sag that crossed the tolerance is not the rise (walk
        forward to the first steep sample). Never before ``lo`` (the trough, or the search
        start), nor more than a baseline window back; a hinge fit may use the baseline back to
        ``first`` (the first sample after the previous event).
        """
        increase = float(np.max(y[onset:p + 1])) - base
        mid = _half_crossing(y, onset, p, base, increase)
        if increase <= 0 or mid <= onset:
            return onset
        # the slope over enough samples that the noise of a difference stays under half the
        # 15 % threshold, and never over more than the rise's own 20-50 % time (its steep part)
        start20 = _last_below(y, onset, mid, base + 0.2 * increase)
        slope = 0.3 * increase / max(1, mid - start20)
        width = int(np.clip(math.ceil(math.sqrt(2.0) * sigma / (0.075 * slope)), 1, max(1, mid - start20)))
        back = max(lo, onset - max(2, int(round(float(self.baseline_window) * fs))))
        noise_tol = float(self.k) * sigma
        tol = max(noise_tol, _LEVEL_SHARE * increase)
        if noise_tol > _LEVEL_SHARE * increase and mid - start20 > _FAST_RISE * fs:
            # a slow rise whose level onset the noise holds back: the force is well up when it
            # clears k·σ, and the slope of a slow ramp under noise says little. A hinge fit over
            # the baseline and the rise up to a quarter of the increase uses every sample of it.
            # The knee lies before the quarter-way point by about three times the quarter-to-half
            # time (a raised cosine: exactly three); a wiggle well before it is not it.
            # (first crossings: under noise the last ones before the peak come late)
            up = y[onset:mid + 1] - base
            quarter = onset + int(np.argmax(up >= _HINGE_TOP * increase))
            half = onset + int(np.argmax(up >= 0.5 * increase))
            earliest = max(back, half - 4 * (half - quarter) - int(round(float(self.guard) * fs)))
            return min(onset, _hinge_onset(y, max(first, earliest - w), quarter + 1, earliest))
        if noise_tol > 0.5 * _LEVEL_SHARE * increase:
            # under noise the slope is taken over a wide span, and a flank followed back over it
            # smears into the level: never before the force was last on the level
            back = max(back, _last_below(y, back, onset, base))
        return _steep_start(y, onset, back, mid, tol, 0.15, width)

    def _measure(self, t, y, top, onset, s, base, levels: _Levels, sign, span):
        """End, end time, peak, peak time and increase of the event from ``onset`` over level ``base``.

        The event ends (after the crossing ``s``) when the force has fallen by ``release_pct`` of
        its increase so far, counted only once that increase is an event's (at least the
        minimum increase: a touch before the rise does not end it); a rise after that is a new
        event. The peak is the maximum up to the end of ``top`` (the force averaged over
        ``_PEAK_WINDOW``, so the highest noise wiggle on a plateau does not inflate it);
        ``peak_time`` when the force first comes within 5 % of the increase of it (a flat
        top's highest point can be anywhere on it).
        """
        n = len(y)
        stop = min(n, onset + span)
        seg = y[onset:stop] - base
        run_max = np.maximum.accumulate(seg)
        keep = 1.0 - float(self.release_pct) / 100.0
        big = run_max >= levels.bound_array(sign * base, run_max, sign)
        after = np.flatnonzero((np.arange(len(seg)) > s - onset)
                               & (((seg <= keep * run_max) & big & (run_max > 0))
                                  # or, still too small to be an event, back well under its level:
                                  # a wander or a bump before a release, not the start of a rise
                                  | (~big & (seg < -max(2.0 * levels.tolerance, 0.5 * levels.scale)))))
        if len(after):
            e = onset + int(after[0])
            end_t = float(t[e])
        else:
            e = stop - 1
            end_t = math.nan
        head = top[onset:e + 1] - base
        p = onset + int(np.argmax(head))
        increase = float(top[p] - base)
        p_time = onset + int(np.argmax(head >= 0.95 * increase)) if increase > 0 else p
        return e, end_t, p, p_time, increase

    def _classify(self, table: dict[str, np.ndarray], robot_events: np.ndarray, human_events: np.ndarray) -> None:
        """Fill kind, latency and the cause columns (vectorised over events)."""
        onset = table["onset"]
        L = float(self.max_latency)

        def earliest_in_window(events: np.ndarray) -> np.ndarray:
            if not len(events):
                return np.full(len(onset), np.nan)
            i = np.searchsorted(events, onset - L, side="left")
            ev = np.where(i < len(events), events[np.clip(i, None, len(events) - 1)], np.nan)
            return np.where(ev <= onset, ev, np.nan)

        r = earliest_in_window(robot_events)
        h = earliest_in_window(human_events)
        has_r, has_h = np.isfinite(r), np.isfinite(h)
        # the first change in [onset - max_latency, onset] decides (docs/method.md §6)
        human_first = has_h & (~has_r | (h < r - float(self.order_tolerance)))
        unexpected = has_r & ~human_first
        kind = np.where(unexpected, "unexpected", np.where(human_first, "human_initiated", "unknown"))
        table["kind"] = kind.astype(object)
        table["robot_event"] = r
        table["human_event"] = h
        table["latency"] = np.where(unexpected, onset - r, np.nan)
        table["human_latency"] = onset - h


#: The parameters that set each level of the "nothing found" line, by threshold key.
def _bound_notes(rows: list[dict[str, Any]], levels: _Levels) -> list[str]:
    """The summary's lines on the minimum increase each event was held to and on NaN percentages."""
    rises = [r for r in rows if r["direction"] == "rise"]
    if not rises:
        return []
    notes = []
    by = {b: sum(1 for r in rises if r["_bound"] == b) for b in ("task scale", "relative", "noise")}
    if by["task scale"]:
        notes.append(f"minimum increase {levels.scale:.3g} for the {by['task scale']} rise(s) from rest: 10 % of the "
                     "robust range (99th - 1st percentile of the filtered force), above min_snr x noise_sd "
                     f"({levels.floor:.3g})")
    if by["noise"]:
        notes.append(f"minimum increase {levels.floor:.3g} for the {by['noise']} rise(s) from rest: "
                     + ("the parameter min_increase" if levels.override else "min_snr x noise_sd"))
    if by["relative"]:
        notes.append(f"minimum increase for the {by['relative']} rise(s) from a held force: {levels.pct_rise:g} % "
                     f"of it (min_increase_pct), at least {levels.floor:.3g}")
    nan = sum(1 for r in rises if not math.isfinite(r["increase_pct"]))
    if nan:
        notes.append(f"increase_pct is NaN for {nan} of {len(rises)} rise(s): their baseline is below "
                     "max(5 x noise_sd, "
                     "10 % of the increase), rest or a sensor offset rather than a held force, so a percentage of "
                     "it means nothing")
    return notes


_LEVEL_PARAMS = {"noise_sd": ("noise",), "threshold_used": ("threshold", "k"),
                 "min_increase_used": ("min_increase", "min_snr")}


def nothing_found(thresholds: dict[str, Any], name: Any = str) -> str:
    """The one line that says nothing was found, the levels used and what changes them.

    ``name(parameter)`` spells a parameter (the CLI passes one that gives its flag).
    """
    def fmt(v: float) -> str:
        return f"{v:.3g}"

    def how(key: str) -> str:
        return " or ".join(name(p) for p in _LEVEL_PARAMS[key])

    th = thresholds
    return (f"no reaction found: noise SD {fmt(th['noise_sd'])} after the filters (sensor noise "
            f"{fmt(th['sensor_noise_sd'])}, {th['noise_source']}; set with {how('noise_sd')}), candidate threshold "
            f"{fmt(th['threshold_used'])} above the baseline ({th['threshold_source']}; {how('threshold_used')}), "
            f"minimum increase {fmt(th['min_increase_used'])} ({th['min_increase_source']}; "
            f"{how('min_increase_used')})")


def detect_reaction_events(time: Any, force: Any, *, human: tuple[Any, Any] | None = None,
                           robot: tuple[Any, Any] | None = None, **params: Any) -> ReactionResult:
    """The detector on arrays: ``ReactionDetector(**params).detect(time, force, human=..., robot=...)``.

    For a :class:`~robconf.Log` use :func:`robconf.reactions.detect_reactions` (the step).
    """
    return ReactionDetector(**params).detect(time, force, human=human, robot=robot)
