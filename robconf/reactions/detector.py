"""The reaction detector on arrays: :class:`ReactionDetector` (SPEC §6, thesis ch. 3.3).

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
3. **Moving baseline.** At every sample, the mean and SD of the filtered force over the
   ``baseline_window`` seconds that end ``guard`` seconds earlier (so the start of a rise
   does not leak into its own baseline).
4. **Noise.** The baseline noise σ is the robust SD (1.4826·MAD) of the filtered force's
   deviation from that baseline, sigma-clipped (:func:`baseline_noise`); every default
   threshold is built from it.
5. **Candidates.** Samples where the force exceeds baseline + k·SD (SD = the window's SD,
   at least σ). Runs closer than ``merge_gap`` are merged.
6. **Onset.** Back from the crossing while the slope exceeds 10 % of the rise's steepest;
   then, for the main transition, back from the half-way point along the steep flank
   (15 %): the start of the rise, not the threshold crossing, and not a slow drift or light
   touch that crossed the threshold first.
7. **Peak, end, rise time.** The event lasts until the force falls back below baseline +
   ``end_fraction`` of the highest increase so far (at most ``max_duration``; NaN when it
   never does). ``peak`` is the maximum before the force first turns down by more than
   k·SD; ``peak_time`` when it first came within 5 % of it; ``rise_time`` the 10–90 % rise
   time. The ``baseline`` reported is the mean over the window ending at the onset.
8. **Accept** when ``increase`` ≥ ``min_increase`` (default k·σ), where the baseline is
   positive ``increase_pct`` ≥ ``min_increase_pct`` (default 15 %), and the event lasts at
   least ``min_duration``.
9. **Cause.** Changes in the robot signal (F_R) and the human force (F_H) are found the same
   way, two-sided and per component, over a short ``change_window`` and at a higher cutoff.
   An onset is ``unexpected`` when a robot change lies within ``max_latency`` before it and
   the human force did not change first (earlier than the robot change by more than
   ``order_tolerance``); ``human_initiated`` when the human force changed within
   ``max_latency`` before the onset and before any robot change; otherwise ``unknown``.
   ``latency`` is the onset minus the robot change (NaN without one).

With ``releases=True`` falls of the grip (a release of the grasp) are found by the same steps
on the negated force; they carry ``direction = "fall"`` and a negative ``increase``, and must
fall by at least ``release_pct`` of the baseline.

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
from .filters import _as_signal, baseline_noise, condition, lowpass, moving_baseline, robust_sd, sampling_rate
from .table import COLUMNS, _empty_table, summarize_reactions

__all__ = ["DETECTOR_CONSTRAINTS", "ReactionDetector", "ReactionResult", "detect_reaction_events"]

def _run_max(x: np.ndarray, starts: np.ndarray, stops: np.ndarray) -> np.ndarray:
    """Maximum of ``x`` over each run ``[start, stop)`` (vectorised with ``reduceat``)."""
    if not len(starts):
        return np.zeros(0)
    idx = np.empty(2 * len(starts), dtype=np.int64)
    idx[0::2], idx[1::2] = starts, stops
    return np.maximum.reduceat(np.append(x, -np.inf), idx)[0::2]


def _refine_onset(y: np.ndarray, cross: int, lo: int, hi: int, slope_fraction: float = 0.1) -> int:
    """Back from ``cross`` to where the rise starts: where the slope returns to the baseline's.

    Walks back from ``cross`` (not below ``lo``) while the sample-to-sample slope exceeds
    ``slope_fraction`` of the steepest slope of this rise (searched from ``cross`` up to
    ``hi``). A level test (back to baseline + 1 SD) misses the start of a rise that begins
    on a noisy or wandering baseline; the slope does not.
    """
    if cross <= lo:
        return cross
    dy = np.diff(y[lo:max(hi, cross + 2)])
    j = cross - lo
    steepest = float(np.max(dy[j:])) if len(dy) > j else 0.0
    if steepest <= 0:
        return cross
    flat = np.flatnonzero(dy[:j] <= slope_fraction * steepest)
    return lo + (int(flat[-1]) + 1 if len(flat) else 0)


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
    "min_increase": [_NON_NEGATIVE, None],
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
        Threshold in SDs above the moving baseline (> 0).
    min_increase : float, optional
        Smallest increase (peak − baseline) in the force's unit; default k·σ (σ the
        measured baseline noise).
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
        min_increase: float | None = None,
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
        self.min_increase = min_increase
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
        t, x, fs_in, block = condition(t, x, despike_width=int(self.despike), causal=bool(self.causal),
                                       max_rate=float(self.max_rate))
        fs = sampling_rate(t)
        y, fc = lowpass(x, fs, self.cutoff, int(self.order), bool(self.causal))
        w = max(2, int(round(self.baseline_window * fs)))
        g = int(round(self.guard * fs))
        mean, sd, valid = moving_baseline(y, w, g, max(2, w // 2))
        sigma = baseline_noise(y - mean, valid, w + g)
        notes: list[str] = []
        if nbad:
            notes.append(f"{nbad} non-finite samples of {name} bridged by linear interpolation")
        if float(np.median(x)) < 0:
            notes.append(f"{name} is mostly negative: a sensor whose force reads negative needs invert=True")
        constant = not (math.isfinite(sigma) and sigma > 0)
        if constant:
            spread = float(np.nanstd((y - mean)[valid])) if valid.any() else 0.0
            constant = not spread > 1e-12 * max(1.0, float(np.max(np.abs(y))))
            sigma = spread
        min_inc = float(self.min_increase) if self.min_increase is not None else float(self.k) * sigma
        thresholds = {
            **{k_: v for k_, v in self.params().items()},
            "rate_hz": fs_in,
            "working_rate_hz": fs,
            "cutoff_hz_used": fc,
            "noise_sd": sigma,
            "min_increase_used": min_inc,
            "min_increase_source": "option" if self.min_increase is not None else "k x noise_sd",
            "threshold_at_noise": float(self.k) * sigma,
            "samples": int(len(t)),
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

        rows = self._events(t, y, mean, sd, valid, sigma, min_inc, +1)
        if self.releases:
            rows += self._events(t, -y, -mean, sd, valid, sigma, min_inc, -1)
        rows.sort(key=lambda r: r["onset"])
        table = _empty_table()
        if rows:
            table = {c: np.array([r[c] for r in rows], dtype=object if c in ("kind", "direction") else np.float64)
                     for c in COLUMNS}
            self._classify(table, robot_events, human_events)
        else:
            notes.append("no reaction found")
        return ReactionResult(table, summarize_reactions(table), thresholds, robot_events, human_events, y, t, notes)

    def _events(self, t, y, mean, sd, valid, sigma, min_inc, sign) -> list[dict[str, Any]]:
        """Events of one direction; ``y`` is the (possibly negated) filtered force."""
        fs = sampling_rate(t)
        n = len(y)
        k = float(self.k)
        unit_sd = np.where(valid, np.maximum(np.nan_to_num(sd, nan=sigma), sigma), np.inf)
        mask = valid & (y - mean > k * unit_sd)
        starts, _ = true_runs(mask, max(1, int(round(self.merge_gap * fs))))
        w = max(2, int(round(self.baseline_window * fs)))
        back = max(2, int(round(max(self.max_latency, 0.5) * fs)))
        span = max(2, int(round(self.max_duration * fs)))
        rows: list[dict[str, Any]] = []
        busy_until = -1
        for s in starts:  # once per candidate
            s = int(s)
            if s <= busy_until:
                continue
            b_cross, sd_c = float(mean[s]), float(unit_sd[s])
            rise_end = self._rise_end(y, s, n, fs)
            onset = _refine_onset(y, s, max(0, s - back), rise_end, 0.1)
            base, e, end_t, p, p_time, increase = self._measure(t, y, onset, s, w, span, k * sd_c)
            if increase <= 0:
                continue
            # The onset of the main transition: from where the force is half-way up, back along
            # the steep flank. A slow drift or relaxation that crossed the threshold first (a
            # grip sagging before the hand lets go) is not where the event starts.
            mid = s + int(np.argmax(y[s:p + 1] - base >= 0.5 * increase)) if p >= s else s
            main = _refine_onset(y, mid, max(0, mid - back), p + 1, 0.15)
            if main > onset:
                onset = main
                base, e, end_t, p, p_time, increase = self._measure(t, y, onset, max(s, onset), w, span, k * sd_c)
                if increase <= 0:
                    continue
            force_base = sign * base
            if force_base > 0:
                pct = 100.0 * increase / force_base
                rel_ok = pct >= float(self.min_increase_pct if sign > 0 else self.release_pct)
            else:  # a rise from rest (no relative test possible); a "fall" below zero is no release
                pct = math.nan
                rel_ok = sign > 0
            if increase < min_inc or not rel_ok:
                continue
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
                "peak": sign * float(y[p]),
                "increase": sign * increase,
                "increase_pct": pct if sign > 0 else -pct,
                "latency": math.nan,
                "kind": "unknown",
                "rise_time": float(t[onset + i90] - t[onset + i10]),
                "direction": "rise" if sign > 0 else "fall",
                "robot_event": math.nan,
                "human_event": math.nan,
                "human_latency": math.nan,
                "threshold": sign * (b_cross + k * sd_c),
            })
        return rows

    def _measure(self, t, y, onset, s, w, span, drop):
        """Baseline, end, peak and peak time of the event starting at ``onset`` (crossing ``s``)."""
        n = len(y)
        lo = max(0, onset - w)
        base = float(np.mean(y[lo:onset])) if onset > lo else float(y[onset])
        stop = min(n, onset + span)
        seg = y[onset:stop] - base
        run_max = np.maximum.accumulate(seg)
        # the end: back below end_fraction of the highest increase so far, after the crossing
        after = np.flatnonzero((seg <= self.end_fraction * run_max) & (np.arange(len(seg)) > s - onset))
        if len(after):
            e = onset + int(after[0])
            end_t = float(t[e])
        else:
            e = stop - 1
            end_t = math.nan
        # the peak: the highest point before the force first turns down by more than k·SD
        # (a noisy or slowly sagging plateau does not move the peak to its far end)
        head = seg[: e - onset + 1]
        turned = np.flatnonzero(head < run_max[: len(head)] - drop)
        head = head[: turned[0]] if len(turned) and turned[0] > 0 else head
        p = onset + int(np.argmax(head))
        increase = float(y[p] - base)
        # peak_time: when the force first comes within 5 % of the peak (a flat top's highest
        # noise wiggle can be anywhere on it)
        p_time = onset + int(np.argmax(head >= 0.95 * increase)) if increase > 0 else p
        return base, e, end_t, p, p_time, increase

    @staticmethod
    def _rise_end(y: np.ndarray, s: int, n: int, fs: float) -> int:
        """Index where the rise through crossing ``s`` stops (the first local maximum after it, within 1 s)."""
        seg = y[s:min(n, s + max(3, int(round(fs))))]
        down = np.flatnonzero(np.diff(seg) < 0)
        return s + (int(down[0]) + 1 if len(down) else len(seg))

    def _classify(self, table: dict[str, np.ndarray], robot_events: np.ndarray, human_events: np.ndarray) -> None:
        """Fill kind, latency and the cause columns (vectorised over events)."""
        onset = table["onset"]
        L = float(self.max_latency)

        def latest_before(events: np.ndarray) -> np.ndarray:
            if not len(events):
                return np.full(len(onset), np.nan)
            i = np.searchsorted(events, onset, side="right") - 1
            ev = np.where(i >= 0, events[np.clip(i, 0, None)], np.nan)
            return np.where(onset - ev <= L, ev, np.nan)

        def earliest_in_window(events: np.ndarray) -> np.ndarray:
            if not len(events):
                return np.full(len(onset), np.nan)
            i = np.searchsorted(events, onset - L, side="left")
            ev = np.where(i < len(events), events[np.clip(i, None, len(events) - 1)], np.nan)
            return np.where(ev <= onset, ev, np.nan)

        r = latest_before(robot_events)
        h = earliest_in_window(human_events)
        has_r, has_h = np.isfinite(r), np.isfinite(h)
        human_first = has_h & (~has_r | (h < r - float(self.order_tolerance)))
        kind = np.where(has_r & ~human_first, "unexpected", np.where(human_first, "human_initiated", "unknown"))
        table["kind"] = kind.astype(object)
        table["robot_event"] = r
        table["human_event"] = h
        table["latency"] = onset - r
        table["human_latency"] = onset - h


def detect_reaction_events(time: Any, force: Any, *, human: tuple[Any, Any] | None = None,
                           robot: tuple[Any, Any] | None = None, **params: Any) -> ReactionResult:
    """The detector on arrays: ``ReactionDetector(**params).detect(time, force, human=..., robot=...)``.

    For a :class:`~robconf.Log` use :func:`robconf.reactions.detect_reactions` (the step).
    """
    return ReactionDetector(**params).detect(time, force, human=human, robot=robot)
