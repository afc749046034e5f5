"""Sampling kernels of the observations (docs/method.md §4.1): the update grid, latest/mean
resampling, moving windows over raw samples, change times (``age``), stale spans, the
distance to a polyline. The offline observations and the online scorer both call these, and
the ops of :mod:`robconf.scoring.ops` are written with them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._util import true_runs
from ..exceptions import DataError

__all__ = [
    "MAX_GRID_STEPS",
    "grid_steps",
    "update_grid",
    "latest_index",
    "sample_latest",
    "sample_mean",
    "moving_stats",
    "ChangeState",
    "change_times",
    "sample_age",
    "stale_spans",
    "distance_to_polyline",
]

# --------------------------------------------------------------------------- kernels
#: Most update steps one scoring builds (about 80 MB per value per step; 11.6 days at
#: t_step 0.1 s, 2.8 hours at 1 ms). A log or spec asking for more is refused before any
#: work (a time stamp far from the others, or a tiny t_step); ``max_steps`` raises it.
MAX_GRID_STEPS = 10**7


def grid_steps(t0: float, t_end: float, t_step: float, *, max_steps: int | None = MAX_GRID_STEPS,
               where: str | None = None) -> int:
    """How many steps :func:`update_grid` makes, refusing a grid beyond ``max_steps``.

    Parameters
    ----------
    t0, t_end : float
        First and last time the grid may cover, s.
    t_step : float
        Grid spacing, s.
    max_steps : int or None
        Most steps allowed (None: no limit).
    where : str, optional
        Where the times come from, for messages.

    Returns
    -------
    int
        0 when ``t_end < t0``.

    Raises
    ------
    DataError
        The grid would have more than ``max_steps`` steps, or the times are so large that
        float64 cannot tell t_step apart (consecutive grid times would be equal).
    """
    t0, t_end = float(t0), float(t_end)  # Python floats: an overflowing span is inf, silently
    if t_end < t0:
        return 0
    steps = (t_end - t0) / t_step
    if max_steps is not None and not steps < max_steps:  # also an infinite span
        raise DataError(
            f"update grid too large: {steps:.3g} steps of {t_step:g} s over {t_end - t0:.6g} s "
            f"(limit {max_steps:.3g} steps)", where,
            "a time stamp far from the others, or a tiny t_step? raise max_steps to score it anyway")
    if not np.isfinite(steps) or np.spacing(max(abs(t0), abs(t_end))) > t_step / 2:
        raise DataError(f"time stamps too large to resolve t_step {t_step:g} s "
                        f"(from {t0:.6g} s to {t_end:.6g} s)", where,
                        "subtract the recording's start time from its time stamps")
    return int(np.floor(steps + 1e-9)) + 1


def update_grid(t0: float, t_end: float, t_step: float, *, max_steps: int | None = MAX_GRID_STEPS,
                where: str | None = None) -> np.ndarray:
    """t_k = t_0 + k·t_step for every k with t_k ≤ t_end (a relative 1e-9·t_step slack
    keeps a grid point that lands on t_end despite rounding); see :func:`grid_steps`.

    Parameters
    ----------
    t0, t_end, t_step, max_steps, where
        As for :func:`grid_steps`.

    Returns
    -------
    ndarray of float64
    """
    n = grid_steps(t0, t_end, t_step, max_steps=max_steps, where=where)
    return t0 + np.arange(n, dtype=np.float64) * t_step


def latest_index(t: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Index of each grid time's latest sample at or before it (−1 before the first).

    Parameters
    ----------
    t : ndarray (n,)
        Sample times, increasing.
    grid : ndarray (K,)

    Returns
    -------
    ndarray of int (K,)
    """
    return np.searchsorted(t, grid, side="right") - 1


def sample_latest(t: np.ndarray, v: np.ndarray, grid: np.ndarray, idx: np.ndarray | None = None) -> np.ndarray:
    """Each grid time's latest sample at or before it (NaN before the first sample).

    Parameters
    ----------
    t : ndarray (n,)
    v : ndarray (n, ...)
    grid : ndarray (K,)
    idx : ndarray, optional
        From :func:`latest_index`; can be shared by the signals of one stream.

    Returns
    -------
    ndarray of float64 (K, ...)
    """
    if idx is None:
        idx = latest_index(t, grid)
    # pick first, convert after: only K rows are converted to float64, not the whole signal
    out = np.asarray(v)[np.maximum(idx, 0)].astype(np.float64, copy=False)
    if len(idx) and idx[0] < 0:  # idx is non-decreasing: only a leading run can be −1
        out[idx < 0] = np.nan
    return out


def _window_stats(t: np.ndarray, v: np.ndarray, lo: np.ndarray, hi: np.ndarray, grid: np.ndarray,
                  std: bool) -> np.ndarray:
    """Mean (or population SD) of samples lo..hi-1 per grid step, by cumulative sums.

    Values are centred on their overall mean first so the sums stay small (little
    cancellation on long logs). A window holding a NaN gives NaN; an empty window takes the
    latest sample at or before the grid time (SD 0).
    """
    v = np.asarray(v, dtype=np.float64)
    nan = np.isnan(v)
    ref = np.nanmean(v, axis=0) if (~nan).any() else np.zeros(v.shape[1:])
    ref = np.where(np.isnan(ref), 0.0, ref)
    x = np.where(nan, 0.0, v - ref)
    zero = np.zeros((1,) + v.shape[1:])
    c1 = np.concatenate((zero, np.cumsum(x, axis=0)))
    cn = np.concatenate((zero, np.cumsum(nan, axis=0)))
    n = (hi - lo).reshape((-1,) + (1,) * (v.ndim - 1))
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = (c1[hi] - c1[lo]) / n
        if std:
            c2 = np.concatenate((zero, np.cumsum(x * x, axis=0)))
            out = np.sqrt(np.maximum((c2[hi] - c2[lo]) / n - mean * mean, 0.0))
        else:
            out = mean + ref
    single = (hi - lo) == 1  # one sample: itself (SD 0) exactly, not through the sums
    if single.any():
        out[single] = 0.0 if std else v[lo[single]]
    out[(cn[hi] - cn[lo]) > 0] = np.nan
    empty = (hi - lo) == 0
    if empty.any():
        latest = sample_latest(t, v, grid[empty])
        out[empty] = np.where(np.isnan(latest), np.nan, 0.0) if std else latest
    return out


def sample_mean(t: np.ndarray, v: np.ndarray, grid: np.ndarray, t_step: float) -> np.ndarray:
    """Mean of the samples in (t_{k−1}, t_k] (k = 0: (t_0 − t_step, t_0]); NaN if one is NaN.

    An interval with no sample takes the latest sample at or before t_k. The intervals are
    contiguous and disjoint, so one ``np.add.reduceat`` over the interval starts sums each
    exactly in sample order (a one-sample interval gives that sample bit for bit).

    Parameters
    ----------
    t : ndarray (n,)
    v : ndarray (n, ...)
    grid : ndarray (K,)
    t_step : float

    Returns
    -------
    ndarray of float64 (K, ...)
    """
    v = np.asarray(v, dtype=np.float64)
    hi = np.searchsorted(t, grid, side="right")
    lo = np.empty_like(hi)
    if len(grid):
        lo[0] = np.searchsorted(t, grid[0] - t_step, side="right")
        lo[1:] = hi[:-1]
    out = sample_latest(t, v, grid)
    has = hi > lo
    if has.any():
        starts = lo[has]
        # non-empty intervals follow each other with only empty ones between: summing from each
        # start to the next covers exactly [lo, hi) once v is cut at the last interval's end
        sums = np.add.reduceat(v[:hi[has][-1]], starts, axis=0)
        count = (hi - lo)[has].reshape((-1,) + (1,) * (v.ndim - 1))
        out[has] = sums / count
    return out


def moving_stats(t: np.ndarray, v: np.ndarray, grid: np.ndarray, window: float, std: bool) -> np.ndarray:
    """Mean or population SD of the raw samples in (t_k − window, t_k] at each grid time.

    Parameters
    ----------
    t : ndarray (n,)
    v : ndarray (n, ...)
    grid : ndarray (K,)
    window : float
        Seconds.
    std : bool
        Population SD (ddof 0) instead of the mean.

    Returns
    -------
    ndarray of float64 (K, ...)
        NaN where the window holds a NaN sample.
    """
    hi = np.searchsorted(t, grid, side="right")
    lo = np.searchsorted(t, grid - window, side="right")
    return _window_stats(t, v, lo, hi, grid, std=std)


@dataclass
class ChangeState:
    """Where :func:`change_times` left off: the value at the last change and its time."""

    ref: np.ndarray
    time: float


def _moved(x: list[float], ref: list[float], tol: float) -> bool:
    """Whether a sample differs from the reference by more than ``tol`` in any element (NaN equals NaN)."""
    for a, b in zip(x, ref):
        if (a != a) != (b != b) or abs(a - b) > tol:  # NaN against a number, or a step beyond tol
            return True
    return False


def change_times(t: np.ndarray, v: np.ndarray, tol: float = 0.0,
                 state: ChangeState | None = None) -> tuple[np.ndarray, ChangeState]:
    """The time of the signal's last change at or before each sample (the ``age`` op).

    Parameters
    ----------
    t : ndarray (n,)
    v : ndarray (n, ...)
    tol : float
        A sample changes the signal when an element differs by more than this from the
        value at the last change (NaN equals NaN; NaN against a number is a change).
    state : ChangeState, optional
        Carried from the samples before these (online); None: ``t[0]`` is the first sample
        and counts as a change.

    Returns
    -------
    times : ndarray (n,)
    state : ChangeState
        To pass with the next samples.
    """
    t = np.asarray(t, dtype=np.float64)
    n = len(t)
    flat = np.asarray(v, dtype=np.float64).reshape(n, -1)
    if n == 0:
        assert state is not None, "no samples and no state"
        return np.empty(0), state
    if state is None:
        state = ChangeState(flat[0].copy(), float(t[0]))
    if tol == 0:
        changed = np.empty(n, dtype=bool)
        changed[0] = _moved(flat[0].tolist(), state.ref.tolist(), 0.0)
        same = flat[1:] == flat[:-1]
        nan = np.isnan(flat)
        if nan.any():
            same |= nan[1:] & nan[:-1]
        np.logical_not(same.all(axis=1), out=changed[1:])
        last = np.maximum.accumulate(np.where(changed, np.arange(n), -1))
        times = np.where(last >= 0, t[np.maximum(last, 0)], state.time)
        return times, ChangeState(flat[-1].copy(), float(times[-1]))
    changed = _deadband_changes(flat, state.ref, tol)
    last = np.maximum.accumulate(np.where(changed, np.arange(n), -1))
    times = np.where(last >= 0, t[np.maximum(last, 0)], state.time)
    ref = flat[last[-1]].copy() if last[-1] >= 0 else state.ref
    return times, ChangeState(ref, float(times[-1]))


#: after this many samples without a change, the walk searches ahead with numpy instead of
#: one Python comparison per sample (cheaper only when changes are rare)
_QUIET = 32


def _deadband_changes(flat: np.ndarray, ref0: np.ndarray, tol: float) -> np.ndarray:
    """Which samples move the signal by more than ``tol`` from the value at the last change.

    A deadband is sequential (each change moves the reference), but most samples are decided
    without it: after any sample, every element is within ``tol`` of the reference (or it would
    have been a change) with the same NaN pattern, so a sample that differs from the previous one
    by more than 2·tol (with a margin far above rounding), or in its NaN pattern, is a change
    whatever the reference. Only the runs of other samples are walked, each from the change just
    before it: sample by sample while changes are frequent, in blocks that double through a
    quiet stretch. The comparisons are those of
    :func:`_moved`, so the result is the per-sample loop's exactly.
    """
    n = len(flat)
    nan = np.isnan(flat)
    sure = np.zeros(n, dtype=bool)
    if n > 1:
        with np.errstate(invalid="ignore"):
            step = np.abs(flat[1:] - flat[:-1]) > 2.0 * tol * (1.0 + 1e-7)
        sure[1:] = (step | (nan[1:] != nan[:-1])).any(axis=1)
    changed = sure.copy()
    undecided = ~sure
    if not undecided.any():
        return changed
    edges = np.diff(np.r_[0, undecided.view(np.int8), 0])
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    for a, b in zip(starts.tolist(), stops.tolist()):
        ref = (flat[a - 1] if a > 0 else ref0).tolist()
        rows = flat[a:b].tolist()
        j, quiet = a, 0
        while j < b:
            if quiet < _QUIET:  # changes are frequent here: one sample at a time
                if _moved(rows[j - a], ref, tol):
                    changed[j], ref, quiet = True, rows[j - a], 0
                else:
                    quiet += 1
                j += 1
                continue
            # a quiet stretch (a frozen or slow signal): search ahead in blocks that double
            width, ref_a = _QUIET, np.asarray(ref, dtype=np.float64)
            while j < b:
                block = flat[j:min(b, j + width)]
                with np.errstate(invalid="ignore"):
                    moved = ((np.isnan(block) != np.isnan(ref_a)) | (np.abs(block - ref_a) > tol)).any(axis=1)
                if moved.any():
                    k = j + int(np.argmax(moved))
                    changed[k], ref, quiet, j = True, rows[k - a], 0, k + 1
                    break
                j, width = j + len(block), width * 2
    return changed


def sample_age(t: np.ndarray, changes: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """t_k minus the last change time of each grid time's latest sample (NaN before the first).

    Parameters
    ----------
    t : ndarray (n,)
    changes : ndarray (n,)
        From :func:`change_times`.
    grid : ndarray (K,)

    Returns
    -------
    ndarray of float64 (K,)
    """
    idx = latest_index(t, grid)
    out = grid - changes[np.maximum(idx, 0)]
    if len(idx) and idx[0] < 0:
        out[idx < 0] = np.nan
    return out


def stale_spans(t: np.ndarray, v: np.ndarray, stale_after: float) -> np.ndarray:
    """(start, end) of every run of unchanged samples longer than ``stale_after`` s.

    The run's first sample (the one that changed the signal) to its last; NaN runs count.
    Found from the runs of samples equal to their predecessor, compared in the signal's own
    dtype (a live, noisy sensor has none, and costs one comparison).

    Parameters
    ----------
    t : ndarray (n,)
    v : ndarray (n, ...)
    stale_after : float
        Seconds.

    Returns
    -------
    ndarray (n_spans, 2)
    """
    t = np.asarray(t, dtype=np.float64)
    v = np.asarray(v)
    flat = v.reshape(len(v), -1)
    same = flat[1:] == flat[:-1]
    if flat.dtype.kind in "fc":
        nan = np.isnan(flat)
        if nan.any():
            same |= nan[1:] & nan[:-1]
    starts, stops = true_runs(same.all(axis=1))  # diffs starts..stops-1: samples starts..stops equal
    spans = np.column_stack((t[starts], t[stops]))
    return spans[spans[:, 1] - spans[:, 0] > stale_after]


def distance_to_polyline(points: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Euclidean distance from each point (K, d) to a polyline (P, d); NaN points give NaN.

    One pass per segment over (K,) arrays (paths have few segments, logs many points), keeping
    the running minimum of the squared distance.

    Parameters
    ----------
    points : ndarray (K, d)
    path : ndarray (P, d)
        The polyline's vertices, P >= 2.

    Returns
    -------
    ndarray of float64 (K,)
    """
    points = np.asarray(points, dtype=np.float64)
    path = np.asarray(path, dtype=np.float64)
    coords = [np.ascontiguousarray(points[:, i]) for i in range(points.shape[1])]
    best = np.full(len(points), np.inf)
    for a, b in zip(path[:-1], path[1:]):
        ab = b - a
        len2 = float(ab @ ab)
        ap = [coords[i] - a[i] for i in range(len(a))]
        if len2 > 0:
            u = ap[0] * ab[0]
            for i in range(1, len(a)):
                u += ap[i] * ab[i]
            u /= len2
            np.clip(u, 0.0, 1.0, out=u)
        else:
            u = np.zeros(len(points))
        d2 = np.zeros(len(points))
        for i in range(len(a)):
            diff = ap[i] - u * ab[i]
            d2 += diff * diff
        np.fmin(best, d2, out=best)
    nan = np.zeros(len(points), dtype=bool)
    for c in coords:
        nan |= np.isnan(c)
    out = np.sqrt(best)
    out[nan] = np.nan
    return out
