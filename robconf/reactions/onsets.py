"""Onsets and the other one-dimensional helpers of :mod:`robconf.reactions.detector`.

Where a rise leaves the baseline: :func:`_refine_onset` walks back along a steep flank,
:func:`_hinge_onset` fits a hinge to a slow one. :func:`_centred_mean` and :func:`_run_max`
are the vectorised running statistics the detector measures events with.
"""

from __future__ import annotations

import math

import numpy as np


def _run_max(x: np.ndarray, starts: np.ndarray, stops: np.ndarray) -> np.ndarray:
    """Maximum of ``x`` over each run ``[start, stop)`` (vectorised with ``reduceat``)."""
    if not len(starts):
        return np.zeros(0)
    idx = np.empty(2 * len(starts), dtype=np.int64)
    idx[0::2], idx[1::2] = starts, stops
    return np.maximum.reduceat(np.append(x, -np.inf), idx)[0::2]


def _refine_onset(y: np.ndarray, cross: int, lo: int, hi: int, slope_fraction: float = 0.1, span: int = 1) -> int:
    """Back from ``cross`` to where the rise starts: where the slope returns to the baseline's.

    Walks back from ``cross`` (not below ``lo``) while the slope exceeds ``slope_fraction``
    of the steepest slope of this rise (searched from ``cross`` up to ``hi``). The slope is
    taken over ``span`` samples (``(y[i + span] − y[i]) / span``): over one sample on a clean
    signal, over more where noise would make a single step dip under the threshold in the
    middle of the rise. A level test (back to baseline + 1 SD) misses the start of a rise that
    begins on a noisy or wandering baseline; the slope does not.
    """
    if cross <= lo:
        return cross
    seg = y[lo:max(hi, cross + span + 1)]
    span = max(1, min(int(span), len(seg) - 1))
    dy = (seg[span:] - seg[:-span]) / span
    j = max(0, cross - lo - span // 2)
    steepest = float(np.max(dy[j:])) if len(dy) > j else 0.0
    if steepest <= 0:
        return cross
    flat = np.flatnonzero(dy[:j] <= slope_fraction * steepest)
    return min(cross, lo + (int(flat[-1]) + (span + 1) // 2 if len(flat) else 0))


#: The hinge of :func:`_hinge_onset` is fitted up to where the rise is this far up.
_HINGE_TOP = 0.25
#: The hinge's power: 1 a rise at full slope from its start, 2 one that leaves the baseline
#: smoothly (minimum-jerk like); 1.5 is within 0.25 s of both on 3 s ramps under 1 N noise.
_HINGE_POWER = 1.5


def _centred_mean(y: np.ndarray, m: int) -> np.ndarray:
    """Mean of ``y`` over a centred window of ``m`` samples (shorter at the ends)."""
    if m <= 1:
        return y
    c = np.concatenate([[0.0], np.cumsum(y)])
    idx = np.arange(len(y))
    lo, hi = np.clip(idx - m // 2, 0, len(y)), np.clip(idx - m // 2 + m, 0, len(y))
    return (c[hi] - c[lo]) / (hi - lo)


def _hinge_onset(y: np.ndarray, lo: int, hi: int, earliest: int, max_points: int = 400) -> int:
    """Where a rise leaves the baseline: the knee of a hinge fitted to ``y[lo:hi]``.

    The model is ``b + c·i + a·max(i − τ, 0)^p`` (a baseline that may drift, then a rise of
    power ``p`` = :data:`_HINGE_POWER`), least squares over ``b``, ``c``, ``a > 0`` and ``τ``.
    ``hi`` should be where the rise is about a quarter of the way up: the fit uses every
    sample of the flat part and of the early rise, so a slow ramp under noise gets its start
    where it visibly leaves the baseline, not where it crossed a threshold. The knee is
    searched from ``earliest`` on (the samples before it only fix the baseline). Segments
    longer than ``max_points`` are thinned evenly (the cost stays at ``max_points²`` per event).
    """
    stride = max(1, -(-(hi - lo) // max_points))
    seg = y[lo:hi:stride]
    n = len(seg)
    if n < 5:
        return lo
    # the baseline may drift: b + c·i, projected out of the force and of the hinge
    basis, _ = np.linalg.qr(np.column_stack([np.ones(n), np.arange(n) / n]))
    yc = seg - basis @ (basis.T @ seg)
    syy = float(yc @ yc)
    taus = np.arange(max(1, -(-(earliest - lo) // stride)), n - 2)
    if not len(taus):
        return lo + (n - 3) * stride
    u = np.maximum(np.arange(n)[None, :] - taus[:, None], 0).astype(np.float64)
    phi = u ** _HINGE_POWER
    phi -= (phi @ basis) @ basis.T
    cov = phi @ yc
    var = np.einsum("ij,ij->i", phi, phi)
    sse = np.where((cov > 0) & (var > 0), syy - cov * cov / np.where(var > 0, var, 1.0), math.inf)
    return lo + int(taus[int(np.argmin(sse))]) * stride


#: The onset tolerance is at least this share of the increase (docs/method.md §6): a slow drift,
#: a shoulder's wiggle or a plateau's wander before the rise is not its start.
_LEVEL_SHARE = 0.05


def _steep_start(y: np.ndarray, onset: int, lo: int, mid: int, rise: float, slope_fraction: float = 0.15,
                 span: int = 1) -> int:
    """Where the steep part of a rise starts, from its level onset ``onset`` and half crossing ``mid``.

    The slope over ``span`` samples is steep where it exceeds ``slope_fraction`` of the
    steepest between ``onset`` and ``mid``. The steep flank through ``mid`` is followed back
    (never before ``lo``): when it reaches back past the level onset, a smooth rise left its
    level before it was 5 % up, and the flank's start is the onset. When it starts later, the
    force between is either a shoulder, whose own steep flank through the level onset rises
    by at least ``rise`` (the onset stays on it, walked back along it), or a slow drift, sag
    or wander that took the force past the tolerance: then the onset is the knee where the
    main transition starts.
    """
    hi = min(len(y), mid + span + 1)
    if onset <= lo or mid <= onset or hi - lo <= span + 1:
        return onset
    seg = y[lo:hi]
    dy = (seg[span:] - seg[:-span]) / span
    j = max(0, onset - lo - span // 2)
    m = min(len(dy), max(j + 1, mid - lo - span // 2 + 1))
    steepest = float(np.max(dy[j:m]))
    if steepest <= 0:
        return onset
    steep = dy > slope_fraction * steepest
    flat = np.flatnonzero(~steep[:m])
    knee = lo + (int(flat[-1]) + (span + 1) // 2 if len(flat) else 0)  # start of the flank through mid
    if knee <= onset:
        return knee
    if (seg[knee - lo] - seg[j]) / max(1, knee - lo - j) > slope_fraction * steepest:
        # steep on average up to the knee: one rise whose flank noise broke; its start is
        # before the level onset, where the flank through it starts
        before = np.flatnonzero(~steep[:j])
        return lo + (int(before[-1]) + (span + 1) // 2 if len(before) else 0)
    # the steep run through the level onset (within a span of it): a shoulder's flank
    around = np.flatnonzero(steep[max(0, j - span):min(m, j + span + 1)])
    if not len(around):
        return knee
    k = max(0, j - span) + int(around[0])
    a = k
    while a > 0 and steep[a - 1]:
        a -= 1
    b = k
    while b + 1 < m and steep[b + 1]:
        b += 1
    if float(seg[min(len(seg) - 1, b + span)] - seg[a]) >= rise:
        return min(onset, lo + a + (span + 1) // 2 - 1) if a > 0 else lo
    return knee


def _trend_sd(x: np.ndarray) -> float:
    """SD of ``x`` around its own straight line (wiggles count, a steady drift does not)."""
    n = len(x)
    if n < 3:
        return 0.0
    i = np.arange(n, dtype=np.float64) - (n - 1) / 2.0
    xc = x - float(np.mean(x))
    slope = float(i @ xc) / float(i @ i)
    r = xc - slope * i
    return float(math.sqrt(float(r @ r) / (n - 2)))


def _last_below(x: np.ndarray, lo: int, hi: int, limit: float) -> int:
    """Index of the last sample in ``[lo, hi)`` with ``x <= limit``; ``lo`` when there is none."""
    hits = np.flatnonzero(x[lo:hi] <= limit)
    return lo + int(hits[-1]) if len(hits) else lo


def _half_crossing(y: np.ndarray, lo: int, p: int, level: float, increase: float) -> int:
    """The 50 % crossing on the way to the peak ``p``: the sample after the last one in ``[lo, p]``
    below ``level + increase / 2`` (a rise that dips on its way up is measured from its start)."""
    return _last_below(y, lo, p + 1, level + 0.5 * increase) + 1


def _pre_event(y: np.ndarray, lo: int, p: int, first: int, w: int, g: int, level: float,
               increase: float, top_p: float, tol_floor: float,
               re_press: bool = False) -> tuple[float, int, int, bool]:
    """The pre-event level of the rise to peak ``p`` and its level onset (docs/method.md §6).

    The onset is the last sample before the 50 % crossing at which ``y`` is within
    ``max(tol_floor, 5 % of the increase)`` of the pre-event level. The level is the trough
    when the force dips first (the lowest value in ``[lo, crossing)`` lies more than the
    tolerance under the median of the window before it: the rise starts at the trough; a
    re-press after a partial release is measured from the lowest point in between), else the
    median of the baseline window (``w`` samples ending ``g`` before the onset, never before
    ``first``). Two passes: the level sets the onset, the onset the window.

    Parameters
    ----------
    y : ndarray
        The filtered force.
    lo, p : int
        Where the search starts (a baseline window before the candidate, never before
        ``first``) and the peak.
    first : int
        The first sample after the previous event.
    level, increase : float
        A first guess of the level (the moving baseline at the candidate) and of the increase.
    top_p : float
        The peak's value (``level + increase`` for the first guess).
    tol_floor : float
        k·σ.
    re_press : bool
        The rise follows a partial release (the previous event ended without the force coming
        back to its level): it is measured from the lowest point in between.

    Returns
    -------
    level : float
    onset : int
    trough : int
        The trough's index when the force dipped first, else ``lo``.
    dipped : bool
    """
    trough, dipped = lo, False
    for _ in range(2):
        tol = max(tol_floor, _LEVEL_SHARE * increase)
        mid = _half_crossing(y, lo, p, level, increase)
        q = lo + int(np.argmin(y[lo:mid])) if mid > lo else lo
        before = y[max(first, q - w):q]
        depth = float(np.median(before)) - float(y[q]) if len(before) >= 3 else 0.0
        # a dip, not the end of something else: shallower than half the rise from it (the
        # overshoot of a grasp before its release is not a dip before the release)
        dip = tol < depth <= 0.5 * (top_p - float(y[q])) or (re_press and depth > tol)
        rest = _last_rest(y, q, mid, max(3, g * 3), tol) if dip else None
        if dip and rest is None:
            trough, dipped, level = q, True, float(y[q])
            onset = _last_below(y, q, mid, level + tol)
        else:
            if dip and rest is not None:  # the force came back out of the dip and rested: the
                lo = first = rest         # rise starts from that rest, not from the trough
            onset = _last_below(y, lo, mid, level + tol)
            win = y[max(first, onset - g - w):max(first, onset - g)]
            if len(win) < 3:
                win = y[max(first, onset - w):onset + 1]
            level = float(np.median(win))
            onset = _last_below(y, lo, mid, level + tol)
        increase = top_p - level
    return level, onset, trough, dipped


def _last_rest(y: np.ndarray, lo: int, hi: int, m: int, tol: float) -> int | None:
    """Start of the last stretch of ``m`` samples in ``[lo, hi)`` over which ``y`` stays within
    ``tol`` of where the stretch started (the force resting on a level), if it is above ``y[lo]``
    by more than ``tol``; else None."""
    if hi - lo <= m:
        return None
    from scipy.ndimage import maximum_filter1d, minimum_filter1d  # heavy: only for a dip

    seg = y[lo:hi]
    # max and min of each stretch seg[i:i + m] (filters centred at i + m // 2)
    top = maximum_filter1d(seg, m, origin=-(m // 2))[: len(seg) - m + 1]
    bottom = minimum_filter1d(seg, m, origin=-(m // 2))[: len(seg) - m + 1]
    flat = np.flatnonzero((top - bottom <= tol) & (seg[: len(seg) - m + 1] - y[lo] > tol))
    return lo + int(flat[-1]) if len(flat) else None
