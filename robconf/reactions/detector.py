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
   k·σ) and by k of the window's SDs. Runs closer than ``merge_gap`` are merged.
6. **Onset.** A fast rise (20 to 50 % of its increase within 0.2 s) is followed back from
   half-way up along its steep flank while the slope (over enough samples to be above the
   noise) exceeds 15 % of the steepest: the start of the main transition, not a light touch
   or a sag that crossed the threshold first. A slower rise gets a hinge fit
   (:func:`~robconf.reactions.onsets._hinge_onset`, baseline with drift then a power-1.5 rise)
   over the baseline and the rise up to a quarter of the increase: the ramp's start where it
   leaves the baseline, not where it crossed a threshold.
7. **Peak, end, rise time.** The event lasts until the force falls back below baseline +
   ``end_fraction`` of the highest increase so far (at most ``max_duration``; NaN when it
   never does). ``peak`` is the maximum up to the end of the force averaged over 0.1 s (a
   plateau's highest noise wiggle does not inflate it); ``peak_time`` when it first came
   within 5 % of it; ``rise_time`` the 10–90 % rise time. ``baseline`` is the mean over the
   window ending at the onset (never reaching back into the previous event). An event is
   measured again from its refined onset but only up to the end first found, so it is never
   merged with a later one, and events never overlap.
8. **Accept** when ``increase`` ≥ ``min_increase`` (default ``min_snr``·σ, 20·σ), where the
   baseline is positive ``increase_pct`` ≥ ``min_increase_pct`` (default 15 %), the event
   lasts at least ``min_duration`` and its peak is not the record's last samples (a rise cut
   off by the end of the record, or a drift, has no peak to measure).
9. **Cause.** Changes in the robot signal (F_R) and the human force (F_H) are found the same
   way, two-sided and per component, over a short ``change_window`` and at a higher cutoff.
   The first change in ``[onset − max_latency, onset]`` decides (docs/method.md §6): a robot change
   first → ``unexpected``, ``latency`` = onset − that change; a human change first (earlier
   than the first robot change by more than ``order_tolerance``) → ``human_initiated``;
   neither → ``unknown``. ``latency`` is NaN unless ``unexpected``.

With ``releases=True`` falls of the grip (a release of the grasp) are found by the same steps
on the negated force; they carry ``direction = "fall"`` and a negative ``increase``, and must
fall by at least ``release_pct`` of the baseline.

When nothing is found the note says so, and :func:`nothing_found` spells out the noise level,
the thresholds used and the parameters that change them. A note suggests ``invert=True`` only
when the force falls and every rise is the way back from a fall.

Everything per sample is vectorised (filters, cumulative-sum moving statistics, masks);
Python loops run once per candidate event only.
"""

from __future__ import annotations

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
from .onsets import _HINGE_TOP, _centred_mean, _hinge_onset, _refine_onset, _run_max
from .table import COLUMNS, _empty_table, summarize_reactions

__all__ = ["DETECTOR_CONSTRAINTS", "ReactionDetector", "ReactionResult", "detect_reaction_events", "nothing_found"]

#: A rise from 20 to 50 % of its increase in at most this, s, is a fast one (see ``_onset``).
_FAST_RISE = 0.2
#: Width, s, of the average the peak is the maximum of.
_PEAK_WINDOW = 0.1


def _only_returns(rises: list[dict[str, Any]], falls: list[dict[str, Any]]) -> bool:
    """True when the force falls and every rise is the way back from a fall (the mirror image of
    reactions: a sensor that reads the force negative)."""
    def inside(r: dict[str, Any]) -> bool:
        return any(f["onset"] <= r["onset"] <= (f["end"] if math.isfinite(f["end"]) else math.inf) for f in falls)

    return bool(falls) and all(inside(r) for r in rises)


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
    "end_fraction": [Interval(float, 0, 1, closed="neither")],
    "merge_gap": [_NON_NEGATIVE],
    "change_window": [_POSITIVE],
    "change_k": [_POSITIVE, None],
    "change_cutoff": [_POSITIVE],
    "order_tolerance": [_NON_NEGATIVE],
    "despike": [Interval(int, 0, 101)],
    "min_duration": [_NON_NEGATIVE],
    "max_rate": [Interval(float, 20, None)],
    "release_pct": [Interval(float, 0, 100)],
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
        Smallest increase (peak − baseline) in the force's unit; default ``min_snr``·σ.
    min_snr : float
        Smallest increase in filtered-noise SDs σ when ``min_increase`` is not given (> 0):
        small enough for a 3 N press under 1 N of sensor noise, large enough that a clean
        sensor's 0.1 N wiggles are not presses.
    min_increase_pct : float
        Smallest increase relative to a positive baseline, in %.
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
    end_fraction : float
        An event ends when the force is back below baseline + this fraction of its increase.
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
        Smallest fall, % of the (positive) baseline, that counts as a release with
        ``releases``: letting go, not relaxing the grip a little.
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
        end_fraction: float = 0.2,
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
        self.end_fraction = end_fraction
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

        rows = self._events(t, y, mean, sd, valid, sigma, level, min_inc, +1)
        falls = self._events(t, -y, -mean, sd, valid, sigma, level, min_inc, -1, relative=False)
        if _only_returns(rows, falls):
            notes.append(f"{name} changes downward first and only comes back up: a sensor whose force "
                         "reads negative needs invert=True")
        if self.releases:
            rows += self._events(t, -y, -mean, sd, valid, sigma, level, min_inc, -1)
        rows.sort(key=lambda r: r["onset"])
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

    def _events(self, t, y, mean, sd, valid, sigma, level, min_inc, sign, relative=True) -> list[dict[str, Any]]:
        """Events of one direction; ``y`` is the (possibly negated) filtered force.

        ``relative=False`` leaves out the relative-increase test (to tell whether the force
        changes the other way at all).
        """
        fs = sampling_rate(t)
        n = len(y)
        # above the threshold and above k SDs of the baseline window's wiggles (around its own
        # straight line: a slow ramp or drift in the window does not raise the bar)
        mask = valid & (y - mean > np.maximum(level, float(self.k) * np.nan_to_num(sd, nan=0.0)))
        starts, _ = true_runs(mask, max(1, int(round(self.merge_gap * fs))))
        w = max(2, int(round(self.baseline_window * fs)))
        g = int(round(self.guard * fs))
        span = max(2, int(round(self.max_duration * fs)))
        self._dt = 1.0 / fs
        top = _centred_mean(y, max(1, int(round(_PEAK_WINDOW * fs))))
        rows: list[dict[str, Any]] = []
        busy_until = -1
        for s in starts:  # once per candidate
            s = int(s)
            if s <= busy_until:
                continue
            first = self._measure(t, y, top, s, max(busy_until + 1, s - w - g), s, span)
            if first[-1] < min_inc:
                continue
            base, e, _, p, _, increase = first
            onset, s = self._onset(y, s, p, base, increase, busy_until + 1, w + g, sigma)
            # measured again from the onset, within the first measure's end: the event stays
            # the rise that was found, not a later one that a low baseline would merge into it
            base, e, end_t, p, p_time, increase = self._measure(t, y, top, onset, max(busy_until + 1, onset - w), s,
                                                                e + 1 - onset)
            force_base = sign * base
            if force_base > 0 and relative:
                pct = 100.0 * increase / force_base
                rel_ok = pct >= float(self.min_increase_pct if sign > 0 else self.release_pct)
            else:  # a rise from rest (no relative test possible); a "fall" below zero is no release
                pct = math.nan
                rel_ok = sign > 0 or not relative
            if increase <= 0 or increase < min_inc or not rel_ok:
                continue
            if p >= n - 1 - int(round(_PEAK_WINDOW * fs)):  # still rising when the record stops: no peak to
                continue                                   # measure (a drift, or a cut-off event)
            if math.isfinite(end_t) and end_t - float(t[onset]) < float(self.min_duration):
                continue
            rise = y[onset:p + 1] - base
            i10 = int(np.argmax(rise >= 0.1 * increase))
            i90 = int(np.argmax(rise >= 0.9 * increase))
            busy_until = e
            rows.append({
                "onset": float(t[onset]),
                "peak_time": float(t[p_time]),
                "end": end_t,
                "baseline": sign * base,
                "peak": sign * float(top[p]),
                "increase": sign * increase,
                "increase_pct": pct if sign > 0 else -pct,
                "latency": math.nan,
                "kind": "unknown",
                "rise_time": float(t[onset + i90] - t[onset + i10]),
                "direction": "rise" if sign > 0 else "fall",
                "robot_event": math.nan,
                "human_event": math.nan,
                "human_latency": math.nan,
                "threshold": sign * (float(mean[s]) + level),
            })
        return rows

    def _onset(self, y, s, p, base, increase, first, w, sigma):
        """Where the rise through crossing ``s`` to peak ``p`` leaves the baseline; and its crossing.

        ``first`` is the first sample after the previous event; ``w`` the baseline window with
        its guard, in samples; ``sigma`` the noise SD of ``y``. A fast rise (20 to 50 % of the increase in at most
        ``_FAST_RISE`` s) is followed back from half-way up along its steep flank to where the
        slope falls under 15 % of the steepest: a light first contact or a slow sag before the
        main transition is not its start. A slower rise is a hinge fit
        (:func:`_hinge_onset`) over the baseline before it and the rise up to ``_HINGE_TOP``
        of the increase: under noise the slope of a slow ramp says nothing, the fit still does.
        """
        fs = 1.0 / self._dt
        # a slow rise may have crossed late: search from the last time before the crossing that
        # the force was on (or under) the baseline, within the baseline window
        a = max(first, s - w)
        on_base = np.flatnonzero(y[a:s + 1] - base <= 0)
        a = a + int(on_base[-1]) if len(on_base) else s
        rise = y[a:p + 1] - base
        mid = a + int(np.argmax(rise >= 0.5 * increase))
        under = np.flatnonzero(rise[: mid - a] < 0.2 * increase)
        start20 = a + (int(under[-1]) + 1 if len(under) else 0)
        if mid - start20 <= _FAST_RISE * fs:
            back = max(2, int(round(max(float(self.max_latency), 0.5) * fs)))
            # the slope over enough samples that the noise of a difference stays under half
            # the 15 % threshold, and never over more than the rise's own 20-50 % time
            slope = 0.3 * increase / max(1, mid - start20)
            span = int(np.clip(math.ceil(math.sqrt(2.0) * sigma / (0.075 * slope)), 1, max(1, mid - start20)))
            return _refine_onset(y, mid, max(first, mid - back), p + 1, 0.15, span), min(s, mid)
        # the knee lies before the quarter-way point by about three times the quarter-to-half
        # time (a raised cosine: exactly three); a slow sag or a wiggle well before it is not it
        quarter = a + int(np.argmax(rise >= _HINGE_TOP * increase))
        earliest = max(first, mid - 4 * (mid - quarter) - int(round(float(self.guard) * fs)))
        return _hinge_onset(y, max(first, earliest - w), quarter + 1, earliest), min(s, quarter)

    def _measure(self, t, y, top, onset, lo, s, span):
        """Baseline, end, peak and peak time of the event starting at ``onset`` (crossing ``s``).

        The baseline is the mean over ``[lo, onset)``; the event ends where the force is back
        below baseline + ``end_fraction`` of its highest increase so far (after the crossing);
        the peak is the maximum up to the end of ``top`` (the force averaged over
        ``_PEAK_WINDOW``, so the highest noise wiggle on a plateau does not inflate it);
        ``peak_time`` when the force first comes within 5 % of the increase of it (a flat
        top's highest point can be anywhere on it).
        """
        n = len(y)
        base = float(np.mean(y[lo:onset])) if onset > lo else float(y[onset])
        stop = min(n, onset + span)
        seg = y[onset:stop] - base
        run_max = np.maximum.accumulate(seg)
        after = np.flatnonzero((seg <= self.end_fraction * run_max) & (np.arange(len(seg)) > s - onset)
                               & (run_max > 0))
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
        return base, e, end_t, p, p_time, increase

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
