"""Reaction events in the grasp force (SPEC §6, thesis ch. 3.3).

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

from .exceptions import DataError, UsageError

__all__ = [
    "KINDS",
    "COLUMNS",
    "ReactionDetector",
    "ReactionResult",
    "detect_reactions",
    "summarize_reactions",
    "score_reactions",
    "lowpass",
    "moving_baseline",
    "robust_sd",
    "baseline_noise",
    "despike",
    "block_mean",
    "condition",
    "sampling_rate",
    "resolve_signals",
    "detect_reactions_in_log",
    "run_detection",
    "DetectionRun",
]

KINDS = ("unexpected", "human_initiated", "unknown")
#: Columns of the ``/reactions`` table: SPEC §6's first, then the extras.
COLUMNS = (
    "onset", "peak_time", "end", "baseline", "peak", "increase", "increase_pct", "latency", "kind",
    "rise_time", "direction", "robot_event", "human_event", "human_latency", "threshold",
)
_MAD_TO_SD = 1.4826


# --------------------------------------------------------------------------- signal helpers
def sampling_rate(time: np.ndarray) -> float:
    """Nominal sampling rate (1 / median step) of strictly increasing ``time``."""
    if len(time) < 2:
        return math.nan
    step = max(1, len(time) // 200_000)  # a median over 200 k steps is as good and much faster
    return float(1.0 / np.median(np.diff(time[::step]) / step)) if step > 1 else float(1.0 / np.median(np.diff(time)))


def block_mean(time: np.ndarray, x: np.ndarray, m: int, causal: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Average ``m`` consecutive samples (the last block may be shorter).

    The time of a block is its mean time, or its last sample's time with ``causal`` (a
    causal filter must not see a sample before its time stamp).
    """
    if m <= 1:
        return time, x
    n = len(x)
    full = n // m * m
    tb = time[:full].reshape(-1, m)
    tb = tb[:, -1] if causal else tb.mean(axis=1)
    xb = x[:full].reshape((-1, m) + x.shape[1:]).mean(axis=1)
    if full < n:
        tb = np.append(tb, time[-1] if causal else time[full:].mean())
        xb = np.concatenate([xb, x[full:].mean(axis=0, keepdims=True)])
    return tb, xb


def condition(time: np.ndarray, x: np.ndarray, *, despike_width: int, causal: bool, max_rate: float) -> tuple[np.ndarray, np.ndarray, float, int]:
    """Despike, then average fast signals down to the working rate.

    A signal sampled faster than ``max_rate`` is averaged in blocks of ``m = floor(fs /
    max_rate)`` samples: the detection needs a few ms of resolution, not 1 kHz, and the
    filters and statistics then cost ``m`` times less. The block mean is also the
    anti-alias filter.

    Returns
    -------
    time, x : ndarray
        At the working rate.
    fs : float
        The input's sampling rate.
    m : int
        The block size (1: unchanged).
    """
    fs = sampling_rate(time)
    x = despike(x, despike_width, causal)
    m = max(1, int(fs // max_rate)) if math.isfinite(fs) and max_rate > 0 else 1
    if m > 1 and len(x) // m < 16:
        m = 1
    t_w, x_w = block_mean(time, x, m, causal)
    return t_w, x_w, fs, m


def lowpass(x: np.ndarray, fs: float, cutoff: float, order: int = 2, causal: bool = False) -> tuple[np.ndarray, float]:
    """Butterworth low-pass along axis 0: zero-phase, or causal with ``causal=True``.

    The cutoff is limited to 0.45·fs (a filter at or above Nyquist is no filter).

    Returns
    -------
    y : ndarray
        The filtered signal (float64).
    cutoff : float
        The cutoff actually used in Hz.
    """
    from scipy import signal

    x = np.asarray(x, dtype=np.float64)
    fc = min(float(cutoff), 0.45 * fs)
    sos = signal.butter(order, fc, btype="low", fs=fs, output="sos")
    if causal:
        zi = signal.sosfilt_zi(sos)
        zi = zi.reshape(zi.shape + (1,) * (x.ndim - 1)) * x[:1]
        y, _ = signal.sosfilt(sos, x, axis=0, zi=zi)
        return y, fc
    padlen = min(3 * (2 * len(sos) + 1), len(x) - 1)
    return signal.sosfiltfilt(sos, x, axis=0, padlen=padlen), fc


def despike(x: np.ndarray, width: int, causal: bool = False) -> np.ndarray:
    """Running median of ``width`` samples along axis 0 (centred; trailing with ``causal``)."""
    x = np.asarray(x, dtype=np.float64)
    if width <= 1 or len(x) < width:
        return x
    if width == 3 and not causal:  # median of three without a sort: max(min(a, b), min(max(a, b), c))
        a, b, c = x[:-2], x[1:-1], x[2:]
        mid = np.maximum(np.minimum(a, b), np.minimum(np.maximum(a, b), c))
        return np.concatenate([x[:1], mid, x[-1:]])
    from scipy.ndimage import median_filter

    size = (width,) + (1,) * (np.ndim(x) - 1)
    origin = (width // 2,) + (0,) * (np.ndim(x) - 1) if causal else 0
    if causal and width % 2 == 0:
        origin = ((width - 1) // 2,) + (0,) * (np.ndim(x) - 1)
    return median_filter(np.asarray(x, dtype=np.float64), size=size, mode="nearest", origin=origin)


def robust_sd(x: np.ndarray) -> float:
    """1.4826 · median absolute deviation, ignoring NaN (the SD for Gaussian noise)."""
    x = np.asarray(x, dtype=np.float64)
    x = x[np.isfinite(x)]
    if not len(x):
        return math.nan
    return float(_MAD_TO_SD * np.median(np.abs(x - np.median(x))))


def moving_baseline(x: np.ndarray, window: int, guard: int, min_count: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean and SD of ``x[i - guard - window : i - guard]`` for every ``i`` (clipped at 0).

    Parameters
    ----------
    x : ndarray, shape (T,) or (T, d)
    window, guard : int
        Window length and gap before the sample, in samples.
    min_count : int
        Samples a window needs; below it the result is NaN and ``valid`` is false.

    Returns
    -------
    mean, sd : ndarray, shape like ``x``
    valid : ndarray of bool, shape (T,)
    """
    x = np.asarray(x, dtype=np.float64)
    n = len(x)
    ref = x[:1]  # centring keeps the cumulative sums accurate over millions of samples
    xc = x - ref
    c1 = np.empty((n + 1,) + x.shape[1:])
    c1[0] = 0.0
    np.cumsum(xc, axis=0, out=c1[1:])
    np.multiply(xc, xc, out=xc)
    c2 = np.empty_like(c1)
    c2[0] = 0.0
    np.cumsum(xc, axis=0, out=c2[1:])
    del xc
    # window [lo, hi) with hi = clip(i - guard, 0, n) and lo = clip(hi - window, 0, n):
    # shifted slices of the cumulative sums (no fancy indexing over millions of samples)
    hi = np.clip(np.arange(n) - guard, 0, n)
    lo = np.clip(hi - window, 0, n)
    count = (hi - lo).astype(np.float64)
    valid = count >= max(min_count, 2)

    def shifted(c: np.ndarray, offset: int) -> np.ndarray:
        """``c[clip(i - offset, 0, n)]`` for i in 0..n-1."""
        out = np.empty((n,) + c.shape[1:])
        k = min(max(offset, 0), n)
        out[:k] = c[0]
        out[k:] = c[: n - k]
        return out

    s1 = shifted(c1, guard)
    s1 -= shifted(c1, guard + window)
    s2 = shifted(c2, guard)
    s2 -= shifted(c2, guard + window)
    del c1, c2
    cnt = np.where(valid, count, np.nan).reshape((n,) + (1,) * (x.ndim - 1))
    s1 /= cnt  # the mean (centred)
    s2 /= cnt
    s2 -= s1 * s1
    np.maximum(s2, 0.0, out=s2)
    s2 *= cnt / np.maximum(cnt - 1, 1)
    np.sqrt(s2, out=s2)
    s1 += ref
    return s1, s2, valid


def baseline_noise(dev: np.ndarray, valid: np.ndarray, lag: int, clip: float = 3.0, iterations: int = 5) -> float:
    """Robust SD of the deviation from the moving baseline where the hand is steady.

    Starts from 1.4826·MAD over every valid sample, then sigma-clips: samples deviating by
    more than ``clip`` SDs, and the ``lag`` samples after each (the moving baseline trails an
    event by its window), are left out and the MAD is taken again, until it stops shrinking.
    A record that is mostly transitions (a short handover) still gets the noise of its steady
    parts rather than the size of its transitions.
    """
    dev = np.asarray(dev, dtype=np.float64)
    keep = np.asarray(valid, dtype=bool) & np.isfinite(dev)
    # every m-th sample: the filtered deviation is smooth, so 200 k samples estimate its MAD
    # as well as 3.6 M do, at a fraction of the cost of the medians
    m = max(1, len(dev) // 200_000)
    if m > 1:
        dev, keep, lag = dev[::m], keep[::m], max(1, lag // m)
    sigma = robust_sd(dev[keep])
    if not (math.isfinite(sigma) and sigma > 0):
        return sigma
    floor = max(10, int(0.1 * keep.sum()))
    idx = np.arange(len(dev))
    for _ in range(iterations):
        med = np.median(dev[keep])
        out = keep & (np.abs(dev - med) > clip * sigma)
        c = np.concatenate([[0], np.cumsum(out)])
        near = c[idx + 1] - c[np.clip(idx - lag, 0, None)] > 0  # an outlier within the last ``lag`` samples
        nxt = keep & ~near
        if nxt.sum() < floor:
            break
        new = robust_sd(dev[nxt])
        if not (new > 0) or new >= 0.98 * sigma:
            sigma = min(sigma, new) if new > 0 else sigma
            break
        sigma, keep = new, nxt
    return float(sigma)


def _fill_nan(t: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, int]:
    """Bridge NaN/inf samples by linear interpolation per column; returns the count bridged."""
    bad = ~np.isfinite(x)
    nbad = int(bad.any(axis=tuple(range(1, x.ndim))).sum()) if x.ndim > 1 else int(bad.sum())
    if not nbad:
        return x, 0
    x = x.copy()
    cols = x.reshape(len(x), -1)
    badc = bad.reshape(len(x), -1)
    for j in range(cols.shape[1]):  # per column, not per sample
        b = badc[:, j]
        if b.any():
            cols[b, j] = np.interp(t[b], t[~b], cols[~b, j])
    return cols.reshape(x.shape), nbad


def _as_signal(t: Any, x: Any, name: str, *, vector: bool) -> tuple[np.ndarray, np.ndarray, int]:
    """Validated float64 time and values; NaN bridged. Raises DataError on unusable input."""
    t = np.asarray(t, dtype=np.float64)
    x = np.asarray(x, dtype=np.float64)
    if t.ndim != 1 or len(t) != len(x):
        raise DataError(f"{name}: time and values differ in length ({len(t)} vs {len(x)})", name)
    if x.ndim > 1 and not vector:
        if int(np.prod(x.shape[1:])) != 1:
            raise DataError(
                f"{name}: expected one value per sample, got shape {x.shape}", name,
                "select an element, e.g. --signal stream/signal[0]",
            )
    if x.ndim > 1:
        x = x.reshape(len(x), -1)
        if not vector or x.shape[1] == 1:
            x = x[:, 0]
    if len(x) < 3:
        raise DataError(f"{name}: too few samples ({len(x)})", name)
    finite = np.isfinite(x) if x.ndim == 1 else np.isfinite(x).all(axis=1)
    if not finite.any():
        raise DataError(f"{name}: every sample is NaN", name, "nothing to detect in it")
    if finite.sum() < 2:
        raise DataError(f"{name}: fewer than two finite samples", name)
    x, nbad = _fill_nan(t, x)
    return t, x, nbad


def _runs(mask: np.ndarray, merge_gap: int) -> tuple[np.ndarray, np.ndarray]:
    """Start and stop (exclusive) indices of True runs; runs closer than ``merge_gap`` merged."""
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    d = np.diff(m)
    starts = np.flatnonzero(d == 1)
    stops = np.flatnonzero(d == -1)
    if len(starts) > 1 and merge_gap > 0:
        keep = np.concatenate([[True], starts[1:] - stops[:-1] > merge_gap])
        starts = starts[keep]
        stops = np.concatenate([stops[:-1][keep[1:]], stops[-1:]])
    return starts, stops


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
        Every parameter and data-derived threshold used (what ``--verbose`` prints).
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


def _empty_table() -> dict[str, np.ndarray]:
    out = {c: np.zeros(0, dtype=np.float64) for c in COLUMNS}
    for c in ("kind", "direction"):
        out[c] = np.zeros(0, dtype=object)
    return out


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

    # -- validation at the boundary
    def check_params(self) -> None:
        def num(name: str, value: Any, ok, hint: str) -> None:
            try:
                v = float(value)
            except (TypeError, ValueError):
                raise UsageError(f"{name} must be a number, got {value!r}", f"--{name.replace('_', '-')}", hint) from None
            if not math.isfinite(v) or not ok(v):
                raise UsageError(f"{name} must be {hint}, got {value!r}", f"--{name.replace('_', '-')}")

        num("k", self.k, lambda v: v > 0, "positive")
        if self.min_increase is not None:
            num("min_increase", self.min_increase, lambda v: v >= 0, "zero or positive")
        num("min_increase_pct", self.min_increase_pct, lambda v: v >= 0, "zero or positive")
        num("max_latency", self.max_latency, lambda v: v > 0, "positive (seconds)")
        num("baseline_window", self.baseline_window, lambda v: v > 0, "positive (seconds)")
        num("guard", self.guard, lambda v: v >= 0, "zero or positive (seconds)")
        num("cutoff", self.cutoff, lambda v: v > 0, "positive (Hz)")
        num("order", self.order, lambda v: v >= 1 and v == int(v) and v <= 8, "an integer 1..8")
        num("max_duration", self.max_duration, lambda v: v > 0, "positive (seconds)")
        num("end_fraction", self.end_fraction, lambda v: 0 < v < 1, "in (0, 1)")
        num("merge_gap", self.merge_gap, lambda v: v >= 0, "zero or positive (seconds)")
        num("change_window", self.change_window, lambda v: v > 0, "positive (seconds)")
        if self.change_k is not None:
            num("change_k", self.change_k, lambda v: v > 0, "positive")
        num("change_cutoff", self.change_cutoff, lambda v: v > 0, "positive (Hz)")
        num("order_tolerance", self.order_tolerance, lambda v: v >= 0, "zero or positive (seconds)")
        num("release_pct", self.release_pct, lambda v: 0 <= v <= 100, "in [0, 100] (%)")
        num("max_rate", self.max_rate, lambda v: v >= 20, "at least 20 (Hz)")
        num("min_duration", self.min_duration, lambda v: v >= 0, "zero or positive (seconds)")
        num("despike", self.despike, lambda v: v >= 0 and v == int(v) and v <= 101, "an integer 0..101 (samples)")

    def params(self) -> dict[str, Any]:
        """The constructor parameters (scikit-learn's ``get_params``)."""
        return {k: getattr(self, k) for k in (
            "k", "min_increase", "min_increase_pct", "max_latency", "baseline_window", "guard", "cutoff",
            "order", "causal", "releases", "max_duration", "end_fraction", "merge_gap", "change_window",
            "change_k", "change_cutoff", "order_tolerance", "despike", "min_duration", "max_rate", "release_pct")}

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
                starts, stops = _runs(valid & (d > k * unit_sd), merge)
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
        UsageError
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
                "give a shorter --baseline-window",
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
            notes.append(f"{name} is mostly negative: a sensor whose force reads negative needs --invert")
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
        starts, _ = _runs(mask, max(1, int(round(self.merge_gap * fs))))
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


# --------------------------------------------------------------------------- summary and score
def _mean_sd(values: np.ndarray) -> tuple[float, float]:
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    if not len(v):
        return math.nan, math.nan
    return float(np.mean(v)), float(np.std(v, ddof=1)) if len(v) > 1 else math.nan


def summarize_reactions(table: dict[str, np.ndarray]) -> list[dict[str, Any]]:
    """Thesis Table 3.7: per kind, count and mean ± SD of increase (N, %), latency, rise time.

    Rises are summarised per kind; falls (releases), when present, in one extra row
    ``release``. A kind with no event has count 0 and NaN statistics.
    """
    kinds = np.asarray(table["kind"], dtype=object)
    direction = np.asarray(table.get("direction", np.full(len(kinds), "rise")), dtype=object)
    groups = [(k, (kinds == k) & (direction == "rise")) for k in KINDS]
    if (direction == "fall").any():
        groups.append(("release", direction == "fall"))
    out = []
    for name, sel in groups:
        row: dict[str, Any] = {"kind": name, "count": int(sel.sum())}
        for col in ("increase", "increase_pct", "latency", "human_latency", "rise_time"):
            m, s = _mean_sd(np.asarray(table[col], dtype=np.float64)[sel])
            row[f"{col}_mean"], row[f"{col}_sd"] = m, s
        out.append(row)
    return out


def _match(pred: np.ndarray, true: np.ndarray, tol: float) -> list[tuple[int, int]]:
    """One-to-one matching of predicted to true onsets within ``tol``, closest pairs first."""
    if not len(pred) or not len(true):
        return []
    d = np.abs(pred[:, None] - true[None, :])
    pi, ti = np.nonzero(d <= tol)
    order = np.argsort(d[pi, ti], kind="stable")
    used_p, used_t, pairs = set(), set(), []
    for a, b in zip(pi[order], ti[order]):
        if a not in used_p and b not in used_t:
            used_p.add(a)
            used_t.add(b)
            pairs.append((int(a), int(b)))
    return pairs


def score_reactions(table: dict[str, np.ndarray], truth: dict[str, np.ndarray], tolerance: float = 0.1) -> dict[str, Any]:
    """Precision, recall, onset error and kind accuracy against ``/truth/reactions``.

    Detected rises are matched one-to-one to true onsets within ``tolerance`` seconds.
    Overall precision = matched / detected, recall = matched / true. Per kind K: recall =
    true events of kind K that were matched / true events of kind K; precision = detections
    labelled K matched to a true event of kind K / detections labelled K. Kind accuracy is over
    the matched pairs.
    """
    if not (tolerance > 0):
        raise UsageError(f"score tolerance must be positive, got {tolerance!r}", "--tolerance")
    for col in ("onset", "kind"):
        if col not in truth:
            raise DataError(f"truth table has no column {col!r}", "/truth/reactions")
    direction = np.asarray(table.get("direction", np.full(len(table["onset"]), "rise")), dtype=object)
    rise = direction == "rise"
    p_on = np.asarray(table["onset"], dtype=np.float64)[rise]
    p_kind = np.asarray(table["kind"], dtype=object)[rise].astype(str)
    t_on = np.asarray(truth["onset"], dtype=np.float64)
    t_kind = np.asarray(truth["kind"], dtype=object).astype(str)
    pairs = _match(p_on, t_on, tolerance)
    pi = np.array([a for a, _ in pairs], dtype=np.int64)
    ti = np.array([b for _, b in pairs], dtype=np.int64)
    err = p_on[pi] - t_on[ti] if len(pairs) else np.zeros(0)

    def ratio(a: int, b: int) -> float:
        return float(a / b) if b else math.nan

    out: dict[str, Any] = {
        "tolerance_s": tolerance,
        "detected": int(len(p_on)),
        "true": int(len(t_on)),
        "matched": int(len(pairs)),
        "precision": ratio(len(pairs), len(p_on)),
        "recall": ratio(len(pairs), len(t_on)),
        "onset_error_mean_s": float(np.mean(err)) if len(err) else math.nan,
        "onset_error_abs_mean_s": float(np.mean(np.abs(err))) if len(err) else math.nan,
        "onset_error_abs_max_s": float(np.max(np.abs(err))) if len(err) else math.nan,
        "kind_accuracy": ratio(int(np.sum(p_kind[pi] == t_kind[ti])) if len(pairs) else 0, len(pairs)),
        "per_kind": {},
    }
    for k in KINDS[:2]:
        n_true = int(np.sum(t_kind == k))
        n_pred = int(np.sum(p_kind == k))
        matched_true = int(np.sum(t_kind[ti] == k)) if len(pairs) else 0
        both = int(np.sum((t_kind[ti] == k) & (p_kind[pi] == k))) if len(pairs) else 0
        out["per_kind"][k] = {
            "true": n_true,
            "detected": n_pred,
            "recall": ratio(matched_true, n_true),
            "precision": ratio(both, n_pred),
        }
    return out


def detect_reactions(time: Any, force: Any, *, human=None, robot=None, **params: Any) -> ReactionResult:
    """Shorthand for ``ReactionDetector(**params).detect(time, force, human=..., robot=...)``."""
    return ReactionDetector(**params).detect(time, force, human=human, robot=robot)


# --------------------------------------------------------------------------- on a log
DEFAULT_SIGNAL = "/calibrated/grip/force"
META_SIGNAL = "grasp_force_signal"
META_HUMAN = "human_force_signal"
META_ROBOT = "robot_force_signal"


def resolve_signals(reader: Any, signal: str | None, human_force: str | None, robot_force: str | None) -> dict[str, Any]:
    """Which signals to read, and why (the documented rule; nothing guessed).

    Grasp force: ``signal`` if given; else ``/calibrated/grip/force`` when the log has it; else
    the signal named by the log's ``/meta`` attribute ``grasp_force_signal``; else bad usage.
    Human and robot force: the option if given (``none`` switches it off); else the ``/meta``
    attributes ``human_force_signal`` / ``robot_force_signal``; else not used.

    Returns
    -------
    dict
        ``signal``, ``human_force``, ``robot_force`` (address or None) and ``*_source``.
    """
    meta = reader.meta
    out: dict[str, Any] = {}
    if signal:
        out["signal"], out["signal_source"] = signal, "--signal"
    elif reader.has(DEFAULT_SIGNAL):
        out["signal"], out["signal_source"] = DEFAULT_SIGNAL, "default"
    elif meta.get(META_SIGNAL):
        out["signal"], out["signal_source"] = str(meta[META_SIGNAL]), f"/meta attr {META_SIGNAL}"
    else:
        raise UsageError(
            f"no grasp-force signal: the log has no {DEFAULT_SIGNAL} and no /meta attr {META_SIGNAL}",
            str(reader.path),
            "give --signal stream/signal, run robconf calibrate apply first, or pass --calibration CAL",
        )
    for key, opt, attr in (("human_force", human_force, META_HUMAN), ("robot_force", robot_force, META_ROBOT)):
        if opt and opt.lower() == "none":
            out[key], out[f"{key}_source"] = None, f"--{key.replace('_', '-')} none"
        elif opt:
            out[key], out[f"{key}_source"] = opt, f"--{key.replace('_', '-')}"
        elif meta.get(attr):
            out[key], out[f"{key}_source"] = str(meta[attr]), f"/meta attr {attr}"
        else:
            out[key], out[f"{key}_source"] = None, "not given"
    return out


def detect_reactions_in_log(
    reader: Any,
    *,
    signal: str | None = None,
    human_force: str | None = None,
    robot_force: str | None = None,
    invert: bool = False,
    calibration: Any = None,
    detector: ReactionDetector | None = None,
) -> tuple[ReactionResult, dict[str, Any], dict[str, np.ndarray]]:
    """Read the signals of an open log and detect the reactions in it.

    Parameters
    ----------
    reader : robconf.io.LogReader
    signal, human_force, robot_force : str, optional
        Addresses; see :func:`resolve_signals`.
    invert : bool
        Negate the grasp force (sensors whose force reads negative, e.g. −Fz).
    calibration : object, optional
        A loaded calibration (``robconf.calibration.Calibration``); the grasp force is
        then computed from the raw ``signal`` (default ``grip/pressure``).
    detector : ReactionDetector, optional

    Returns
    -------
    result : ReactionResult
    sources : dict
        The addresses read and why.
    series : dict
        The raw series read (``time``, ``force``, and ``human_*`` / ``robot_*`` when used), for plots.
    """
    detector = detector or ReactionDetector()
    detector.check_params()
    if calibration is not None:
        sources = resolve_signals(reader, signal or "grip/pressure", human_force, robot_force)
        if not signal:
            sources["signal_source"] = "raw grip/pressure through --calibration"
        info = reader.signal_info(sources["signal"])
        where = f"{reader.path}:{info.data_path}"
        attrs: dict[str, Any] = {}
        if info.data_path.startswith("/streams/"):
            attrs = reader.stream_attrs(info.data_path.split("/")[2])
        calibration.check_compatible(tuple(info.shape[1:]), where, cell_max=attrs.get("cell_max"),
                                     wrap_axis=attrs.get("wrap_axis"))
        times, forces, start = [], [], 0
        for tc, chunk in reader.iter_signal(sources["signal"]):
            times.append(tc)
            forces.append(np.asarray(calibration.apply_frames(chunk, where=where, start=start).force, dtype=np.float64))
            start += len(chunk)
        t = np.concatenate(times) if times else np.zeros(0)
        f = np.concatenate(forces) if forces else np.zeros(0)
    else:
        sources = resolve_signals(reader, signal, human_force, robot_force)
        t, f = reader.read_signal(sources["signal"], dtype=np.float64)
    if invert:
        f = -f
    series: dict[str, np.ndarray] = {"time": t, "force": f}
    kwargs: dict[str, Any] = {}
    for key in ("human", "robot"):
        addr = sources[f"{key}_force"]
        if addr:
            tt, xx = reader.read_signal(addr, dtype=np.float64)
            kwargs[key] = (tt, xx)
            series[f"{key}_time"], series[f"{key}_force"] = tt, xx
    where = f"{reader.path}:"
    result = detector.detect(t, f, name=where + sources["signal"], human_name=where + str(sources["human_force"]),
                             robot_name=where + str(sources["robot_force"]), **kwargs)
    return result, sources, series


@dataclass
class DetectionRun:
    """What :func:`run_detection` did: the result, where the signals came from, the figures."""

    result: ReactionResult
    sources: dict[str, Any]
    unit: str | None
    scores: dict[str, Any] | None
    figures: list[str]


def run_detection(
    log: str,
    output: str,
    *,
    detector: ReactionDetector,
    signal: str | None = None,
    human_force: str | None = None,
    robot_force: str | None = None,
    invert: bool = False,
    calibration: Any = None,
    score: bool = False,
    tolerance: float = 0.1,
    plot: Any = None,
    plot_window: tuple[float, float] | None = None,
    in_place: bool = False,
) -> DetectionRun:
    """``robconf detect-reactions`` as a library call: detect, score, write ``/reactions``, draw.

    Every option is checked before the log is opened; nothing is written on error (the
    figure is drawn inside the atomic write, so a failing figure leaves no output either).

    Raises
    ------
    UsageError
        Bad parameters, tolerance, figure or output path.
    ModelError
        A calibration without a force model.
    DataError
        The log or its signals, or ``--score`` without ``/truth/reactions``.
    """
    import json
    from pathlib import Path

    from ._json import jsonable
    from .exceptions import ModelError
    from .io import Provenance, check_output_path, open_log, write_result
    from .plotting import check_figure_path

    detector.check_params()
    if not (tolerance > 0 and math.isfinite(tolerance)):
        raise UsageError(f"--tolerance must be positive, got {tolerance!r}", "--tolerance")
    if plot is not None:
        check_figure_path(plot)
    check_output_path(output, [log], in_place)
    cal = None
    if calibration is not None:
        from .calibration import Calibration

        cal = Calibration.load(calibration)
        if cal.force_model == "none":
            raise ModelError("calibration has no force model, so it gives no force", str(calibration),
                             "fit it with a known-load recording (robconf calibrate fit --load ...)")

    figures: list[str] = []
    with open_log(log) as reader:
        result, sources, series = detect_reactions_in_log(
            reader, signal=signal, human_force=human_force, robot_force=robot_force, invert=invert,
            calibration=cal, detector=detector,
        )
        truth = None
        scores = None
        if score:
            if not reader.has("/truth/reactions"):
                raise DataError("no /truth/reactions to score against", f"{reader.path}:/truth",
                                "--score needs a log from robconf simulate grasp-reaction")
            truth = reader.read_table("/truth/reactions")
            scores = score_reactions(result.table, truth, tolerance)
        elif plot is not None and reader.has("/truth/reactions"):
            truth = reader.read_table("/truth/reactions")
        unit = reader.signal_info(sources["signal"]).unit if cal is None else "N"
        parameters = {**detector.params(), "signal": sources["signal"], "human_force": sources["human_force"],
                      "robot_force": sources["robot_force"], "invert": invert,
                      "calibration": str(calibration) if calibration is not None else None}
        attrs = {
            "signal": sources["signal"],
            "signal_source": sources["signal_source"],
            "human_force": sources["human_force"] or "",
            "robot_force": sources["robot_force"] or "",
            "unit": unit or "",
            "invert": int(bool(invert)),
            "found": int(result.found),
            "result": "reactions found" if result.found else "no reaction found",
            "noise_sd": float(result.thresholds["noise_sd"]),
            "thresholds": json.dumps(jsonable(result.thresholds)),
            "summary": json.dumps(jsonable(result.summary)),
            "robot_changes": json.dumps([float(v) for v in result.robot_events]),
            "human_changes": json.dumps([float(v) for v in result.human_events]),
            "notes": json.dumps(result.notes),
        }
        if scores is not None:
            attrs["score"] = json.dumps(jsonable(scores))
        with write_result(reader, output, provenance=Provenance(parameters=parameters), in_place=in_place,
                          replace=["reactions"]) as out:
            out.write_table("reactions", {c: result.table[c] for c in COLUMNS}, attrs=attrs)
            if plot is not None:
                from .plotting import save_figure
                from .plotting.reactions import plot_reactions

                fig, _ = plot_reactions(
                    series["time"], series["force"], result.table, filtered=result.filtered,
                    filtered_time=result.filtered_time,
                    human=(series["human_time"], series["human_force"]) if "human_time" in series else None,
                    robot=(series["robot_time"], series["robot_force"]) if "robot_time" in series else None,
                    human_events=result.human_events, robot_events=result.robot_events, truth=truth,
                    labels={"force": ("−" if invert else "") + sources["signal"], "human": sources["human_force"] or "F_H",
                            "robot": sources["robot_force"] or "F_R"},
                    unit=unit, window=plot_window,
                    title=f"{Path(reader.display_name).name}: reactions in {sources['signal']}",
                )
                save_figure(fig, plot, dpi=110)
                figures.append(str(plot))
    return DetectionRun(result, sources, unit, scores, figures)
