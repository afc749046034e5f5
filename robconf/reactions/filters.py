"""Conditioning, filtering and the moving baseline of force signals (docs/method.md §6, steps 1–4 of
:mod:`robconf.reactions.detector`).

Everything per sample is vectorised (filters, cumulative-sum moving statistics, masks).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..exceptions import DataError

__all__ = ["sampling_rate", "block_mean", "condition", "lowpass", "despike", "robust_sd", "moving_baseline",
           "difference_noise", "noise_gain", "moving_trend_sd"]

_MAD_TO_SD = 1.4826


def sampling_rate(time: np.ndarray) -> float:
    """Nominal sampling rate (1 / median step) of strictly increasing ``time``.

    Parameters
    ----------
    time : ndarray (T,)
        Sample times, s, strictly increasing.

    Returns
    -------
    float
        Samples per second.
    """
    if len(time) < 2:
        return math.nan
    step = max(1, len(time) // 200_000)  # a median over 200 k steps is as good and much faster
    return float(1.0 / np.median(np.diff(time[::step]) / step)) if step > 1 else float(1.0 / np.median(np.diff(time)))


def block_mean(time: np.ndarray, x: np.ndarray, m: int, causal: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Average ``m`` consecutive samples (the last block may be shorter).

    The time of a block is its mean time, or its last sample's time with ``causal`` (a
    causal filter must not see a sample before its time stamp).

    Parameters
    ----------
    time : ndarray (T,)
        Sample times, s, strictly increasing.
    x : ndarray (T, ...)
        The signal (time along axis 0).
    m : int
        Samples per block.
    causal : bool
        Use only past samples (online use), instead of a centred or zero-phase version.

    Returns
    -------
    time, x : ndarray
        One value per block.
    """
    if m <= 1:
        return time, x
    n = len(x)
    full = n // m * m
    blocks = time[:full].reshape(-1, m)
    tb = blocks[:, -1] if causal else blocks.mean(axis=1)
    xb = x[:full].reshape((-1, m) + x.shape[1:]).mean(axis=1)
    if full < n:
        tb = np.append(tb, time[-1] if causal else time[full:].mean())
        xb = np.concatenate([xb, x[full:].mean(axis=0, keepdims=True)])
    return tb, xb


def condition(time: np.ndarray, x: np.ndarray, *, despike_width: int, causal: bool,
              max_rate: float) -> tuple[np.ndarray, np.ndarray, float, int]:
    """Despike, then average fast signals down to the working rate.

    A signal sampled faster than ``max_rate`` is averaged in blocks of ``m = floor(fs /
    max_rate)`` samples: the detection needs a few ms of resolution, not 1 kHz, and the
    filters and statistics then cost ``m`` times less. The block mean is also the
    anti-alias filter.

    Parameters
    ----------
    time : ndarray (T,)
        Sample times, s, strictly increasing.
    x : ndarray (T, ...)
        The signal (time along axis 0).
    despike_width : int
        Width of the running median, samples (1 or less: no despiking).
    causal : bool
        Use only past samples (online use), instead of a centred or zero-phase version.
    max_rate : float
        The working rate, Hz.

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

    Parameters
    ----------
    x : ndarray (T, ...)
        The signal (time along axis 0).
    fs : float
        Sampling rate, Hz.
    cutoff : float
        Cut-off frequency, Hz.
    order : int
        Filter order.
    causal : bool
        Use only past samples (online use), instead of a centred or zero-phase version.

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
    """Running median of ``width`` samples along axis 0 (centred; trailing with ``causal``).

    Parameters
    ----------
    x : ndarray (T, ...)
        The signal (time along axis 0).
    width : int
        Window, samples.
    causal : bool
        Use only past samples (online use), instead of a centred or zero-phase version.

    Returns
    -------
    ndarray
        The filtered signal, same shape.
    """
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
    """1.4826 · median absolute deviation, ignoring NaN (the SD for Gaussian noise).

    Parameters
    ----------
    x : array-like
        The values.

    Returns
    -------
    float
        The robust SD (NaN when every value is NaN).
    """
    x = np.asarray(x, dtype=np.float64)
    x = x[np.isfinite(x)]
    if not len(x):
        return math.nan
    return float(_MAD_TO_SD * np.median(np.abs(x - np.median(x))))


def moving_baseline(x: np.ndarray, window: int, guard: int,
                    min_count: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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


def moving_trend_sd(x: np.ndarray, window: int, guard: int) -> np.ndarray:
    """SD of ``x[i - guard - window : i - guard]`` around its own straight line, for every ``i``.

    Like the SD of :func:`moving_baseline`, but a steady ramp inside the window (a slow press,
    a drifting baseline) adds nothing to it; wiggles do. Windows clipped at the start use the
    samples there are; fewer than 3 give NaN. ``x`` is 1-D.

    Parameters
    ----------
    x : ndarray (T,)
        The signal.
    window : int
        Window length, samples.
    guard : int
        Samples left out between the window and ``i``.

    Returns
    -------
    ndarray (T,)
        The SD for every sample.
    """
    x = np.asarray(x, dtype=np.float64)
    n = len(x)
    xc = x - x[:1]
    i = np.arange(n, dtype=np.float64)
    sums = [np.concatenate([[0.0], np.cumsum(v)]) for v in (xc, xc * xc, i * xc)]
    hi = np.clip(np.arange(n) - guard, 0, n)
    lo = np.clip(hi - window, 0, n)
    m = (hi - lo).astype(np.float64)
    sx, sxx, six = (c[hi] - c[lo] for c in sums)
    # sums of i and i² over [lo, hi) in closed form
    si = (hi * (hi - 1.0) - lo * (lo - 1.0)) / 2.0
    sii = ((hi - 1.0) * hi * (2.0 * hi - 1.0) - (lo - 1.0) * lo * (2.0 * lo - 1.0)) / 6.0
    with np.errstate(invalid="ignore", divide="ignore"):
        cxx = sxx - sx * sx / m
        cix = six - si * sx / m
        cii = sii - si * si / m
        resid = cxx - np.where(cii > 0, cix * cix / cii, 0.0)
        out = np.sqrt(np.maximum(resid, 0.0) / np.maximum(m - 2.0, 1.0))
    out[m < 3] = np.nan
    return out


def difference_noise(x: np.ndarray) -> float:
    """White-noise SD of ``x`` per sample from its first differences: 1.4826·MAD(Δx) / √2.

    A slow force (a press ramping over a second, a drifting baseline) barely changes from one
    sample to the next, so the differences hold the sensor noise and not the task; the median
    ignores the few large steps of fast events. Falls back to the plain SD of the differences
    when more than half of them are zero (a quantised or noise-free signal); 0 for a constant.

    Parameters
    ----------
    x : ndarray (T,)
        The raw signal.

    Returns
    -------
    float
        The noise SD per sample, in the signal's unit.
    """
    x = np.asarray(x, dtype=np.float64)
    if len(x) < 3:
        return 0.0
    m = max(1, len(x) // 400_000)  # 200 k differences estimate the MAD as well as millions
    d = np.diff(x)[::m]
    sigma = robust_sd(d) / math.sqrt(2.0)
    if not sigma > 0:
        sigma = float(np.std(d)) / math.sqrt(2.0)
    return float(sigma) if math.isfinite(sigma) else 0.0


def noise_gain(fs_in: float, chain: Any, n: int = 20_000, seed: int = 0) -> float:
    """SD of ``chain(white noise of SD 1 at fs_in)``: how much of the sensor noise a filter chain keeps.

    ``chain(time, x) -> y`` is the conditioning and low-pass the detector runs; a fixed-seed
    white noise of ``n`` working-rate samples goes through it (exact for white noise, a few ms).

    Parameters
    ----------
    fs_in : float
        The input's sampling rate, Hz.
    chain : callable
        The filter chain.
    n : int
        Samples of the test noise.
    seed : int
        Seed of the test noise.

    Returns
    -------
    float
        The SD after the chain (1: the chain keeps all of the noise).
    """
    rng = np.random.default_rng(seed)
    t = np.arange(n) / fs_in
    y = chain(t, rng.standard_normal(n))
    edge = max(1, len(y) // 20)  # the filter's start-up transient is not the steady gain
    return float(np.std(y[edge:-edge]))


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
                "select an element, e.g. stream/signal[0]",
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
