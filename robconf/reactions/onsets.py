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
