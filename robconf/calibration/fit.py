"""Fitting a calibration from recordings (docs/method.md §2): :func:`fit_calibration`.

Up to three kinds of recording of the same sensor:

1. a *zero* recording (nothing on the bar): per-cell ``offset`` = median, ``noise`` =
   1.4826·MAD (robust SD); cells whose offset is above half scale are *hot*;
2. an *equilibration* recording (uniform load): per-cell ``gain`` so that every live cell
   reads what the median cell reads; cells that never respond are *dead*; gains are
   bounded (default 0.2–5) and the bound hits reported;
3. one or more *known-load* recordings: the total calibrated count ``S`` of each frame is
   fitted to the known force ``F`` by a power law ``F = a·S^b`` (default) or a line through
   the origin ``F = a·S``; R² and residuals are kept.

What a user should know about the recordings (a touch during the zero recording, clipped
gains, a poor force fit) is logged as warnings of the ``robconf`` logger.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._json import jsonable
from .._logging import logger
from .._params import Interval, Length, Options, validate_params
from ..exceptions import DataError, ParameterError, UsageError
from .model import RAW_SIGNAL, Calibration, _raw_signal_info, cell_pitch, sensor_attr

__all__ = ["FIT_CONSTRAINTS", "LoadRecording", "parse_force", "fit_offsets", "fit_gains", "fit_force_model",
           "fit_calibration"]

_MAD_TO_SD = 1.4826
#: Frames read at most from a zero or equilibration recording (evenly spaced); keeps fitting
#: memory bounded on long recordings.
_MAX_FIT_FRAMES = 10000
#: Force models :func:`fit_calibration` fits.
_FIT_MODELS = Options("power", "linear", "cell-power")
#: What each parameter of :func:`fit_calibration` accepts (checked in one place).
FIT_CONSTRAINTS: dict[str, list[Any]] = {
    "model": [_FIT_MODELS],
    "signal": ["string"],
    "noise_k": [Interval(float, 0, None)],
    "active_threshold": [Interval(float, 0, None)],
    "gain_bounds": [Length(2, Interval(float, 0, None, closed="neither"))],
    "min_load_fraction": [Interval(float, 0, 1, closed="left")],
    "min_load_n": [Interval(float, 0, None)],
}


@dataclass
class LoadRecording:
    """A known-load recording for the force fit.

    Parameters
    ----------
    path : str
        The log.
    signal : str, optional
        Address of the known-load signal (e.g. ``robot/F_H``; a vector signal gives its
        magnitude), interpolated onto the grip frames.
    value : float, optional
        A constant known load in N (instead of ``signal``).
    """

    path: str
    signal: str | None = None
    value: float | None = None


# --------------------------------------------------------------------------- helpers
def parse_force(text: str, where: str = "load value") -> float:
    """``"50N"``, ``"50 N"``, ``"0.05kN"`` or ``"50"`` -> newtons.

    Raises
    ------
    UsageError
        Not a number with an optional unit N, kN or lbf.
    """
    s = str(text).strip().replace(" ", "")
    scale = 1.0
    for unit, factor in (("kN", 1000.0), ("lbf", 4.4482216152605), ("N", 1.0)):
        if s.lower().endswith(unit.lower()):
            s, scale = s[: -len(unit)], factor
            break
    try:
        value = float(s) * scale
    except ValueError:
        raise UsageError(f"bad force {text!r}", where, "give newtons, e.g. 50N or 0.2kN") from None
    if not math.isfinite(value):
        raise UsageError(f"bad force {text!r}", where, "must be finite")
    return value


def _read_raw(reader: Any, signal: str,
              max_frames: int = _MAX_FIT_FRAMES) -> tuple[np.ndarray, np.ndarray, dict[str, Any], str]:
    """Time and raw frames of a recording (evenly thinned to ``max_frames``), its grip attrs."""
    info, where = _raw_signal_info(reader, signal, "calibrate the raw sensor values, not calibrated ones")
    step = max(1, int(math.ceil(info.length / max_frames)))
    times, frames = [], []
    for t, v in reader.iter_signal(signal):
        times.append(t[::step] if step > 1 else t)
        frames.append(v[::step] if step > 1 else v)
    time = np.concatenate(times)
    raw = np.concatenate(frames)
    stream = info.data_path.split("/")[2] if info.data_path.startswith("/streams/") else None
    attrs = reader.stream_attrs(stream) if stream else {}
    return time, raw, attrs, where


def _check_range(raw: np.ndarray, cell_max: int, where: str) -> None:
    hi = int(raw.max()) if raw.size else 0
    if hi > cell_max:
        frame = int(np.argmax(raw.reshape(len(raw), -1).max(axis=1) > cell_max))
        raise DataError(f"raw value {hi} above cell_max {cell_max}", f"{where}[{frame}]",
                        "wrong cell_max attr or a corrupt recording")
    if raw.dtype.kind == "i" and raw.size and int(raw.min()) < 0:
        raise DataError("raw value below 0", where)


def fit_offsets(raw: np.ndarray, cell_max: int = 127, *, active_threshold: float = 25.0,
                where: str = "zero recording") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Offsets, noise and hot cells from a zero recording (nothing on the bar).

    Parameters
    ----------
    raw : ndarray (T, rows, cols)
        Raw frames of the zero recording.
    cell_max : int
        Full scale; a cell whose offset is above ``cell_max / 2`` is hot.

    Returns
    -------
    offset, noise : ndarray float32 (rows, cols)
        Median and 1.4826·MAD of each cell (the plain SD where the MAD is 0, which integer
        counts with a sub-count noise give).
    hot : ndarray bool (rows, cols)

    Raises
    ------
    DataError
        The recording is loaded (a hand on the bar): more than 5 % of the cells rest above
        the active threshold.
    """
    x = np.asarray(raw, dtype=np.float32)
    if len(x) < 3:
        raise DataError(f"zero recording has {len(x)} frames, need at least 3", where)
    offset = np.median(x, axis=0)
    mad = np.median(np.abs(x - offset), axis=0)
    noise = (_MAD_TO_SD * mad).astype(np.float32)
    flat = mad == 0
    if flat.any():
        noise[flat] = x[:, flat].std(axis=0)
    hot = offset > cell_max / 2.0
    loaded = (offset > active_threshold) & ~hot
    n_cells = offset.size
    if (loaded | hot).sum() > 0.05 * n_cells:
        raise DataError(
            f"zero recording looks loaded: {int((loaded | hot).sum())} of {n_cells} cells rest above "
            f"{active_threshold:g} counts",
            where,
            "record it with nothing touching the bar (hand off)",
        )
    if loaded.any():
        logger.warning("%s: %d cells rest above the active threshold %g in the zero recording", where,
                       int(loaded.sum()), active_threshold)
    # Load that comes and goes (a touch) shows as frames far above the offsets.
    excess = (x - offset - 5.0 * np.maximum(noise, 1.0)) > 0
    touched = excess.reshape(len(x), -1).mean(axis=1) > 0.02
    if touched.mean() > 0.01:
        logger.warning("%s: %.1f %% of zero-recording frames show load (a touch?); the median ignores it", where,
                       100 * touched.mean())
    return offset.astype(np.float32), noise.astype(np.float32), hot


def fit_gains(raw: np.ndarray, offset: np.ndarray, noise: np.ndarray, hot: np.ndarray, cell_max: int = 127, *,
              noise_k: float = 2.0, bounds: tuple[float, float] = (0.2, 5.0), dead_fraction: float = 0.1,
              where: str = "equilibration recording") -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """Equalisation gains and dead cells from a uniformly loaded (equilibration) recording.

    Each frame's reference is the median floor-subtracted value of the live cells;
    a cell's gain is the least-squares factor mapping its values onto the reference, over
    the loaded frames where it is not saturated. A cell whose mean response is below
    ``dead_fraction`` of the median response (or within 3 noise SDs of its offset) never
    responds: dead.

    Returns
    -------
    gain : ndarray float32 (rows, cols)
        1 for dead and hot cells.
    dead : ndarray bool (rows, cols)
    report : dict
        ``loaded_frames``, ``gains_clipped_low``, ``gains_clipped_high``, ``clipped_cells``.

    Raises
    ------
    DataError
        No cell responds (no loaded frame), or too few cells respond to equalise.
    """
    _check_gain_bounds(bounds, "bounds", "fit_gains")
    lo, hi = bounds
    T = len(raw)
    rows, cols = offset.shape
    x = np.asarray(raw, dtype=np.float32).reshape(T, -1)
    floor = (offset + noise_k * noise).ravel()
    d = np.maximum(x - floor, 0.0)
    sat = x >= cell_max
    cand = ~hot.ravel()
    if not cand.any():
        raise DataError("every cell is hot; nothing to equalise", where)
    # Loaded frames: at least a quarter of the candidate cells respond clearly.
    clear = (x - offset.ravel()) > np.maximum(5.0 * noise.ravel(), 3.0)
    responding = clear[:, cand].mean(axis=1)
    loaded = responding >= 0.25
    if not loaded.any():
        best = float(responding.max()) if T else 0.0
        raise DataError(
            f"no cell responds in the equilibration recording (at most {100 * best:.1f} % of cells above the noise)",
            where,
            "apply a uniform load over the whole sensor (bladder or full-hand squeezes)",
        )
    d_l, sat_l = d[loaded], sat[loaded]
    mean_resp = np.where(sat_l, np.nan, d_l)
    with np.errstate(invalid="ignore"):
        resp = np.nanmean(np.where(np.isnan(mean_resp).all(axis=0), d_l, mean_resp), axis=0)
    med = float(np.median(resp[cand]))
    dead = cand & ((resp < dead_fraction * med) | (resp < 3.0 * noise.ravel()))
    live = cand & ~dead
    if live.sum() < 3:
        raise DataError(f"only {int(live.sum())} cells respond in the equilibration recording", where,
                        "apply a uniform load over the whole sensor")
    ref = np.median(d_l[:, live], axis=1)
    use = ~sat_l & (ref[:, None] > 0)
    num = np.where(use, d_l * ref[:, None], 0.0).sum(axis=0)
    den = np.where(use, d_l * d_l, 0.0).sum(axis=0)
    gain = np.ones(rows * cols, dtype=np.float64)
    ok = live & (den > 0)
    gain[ok] = num[ok] / den[ok]
    # Re-centre so the median live gain is 1: the calibrated unit is the median cell's count.
    gain[live] /= np.median(gain[live])
    low, high = live & (gain < lo), live & (gain > hi)
    gain[low], gain[high] = lo, hi
    nsat = int((sat_l[:, live]).any(axis=0).sum())
    if nsat:
        logger.warning("%s: %d cells saturate during equilibration; their saturated frames were left out", where, nsat)
    if low.any() or high.any():
        logger.warning("%s: %d gains clipped to the bounds %g..%g", where, int(low.sum() + high.sum()), lo, hi)
    report = {
        "loaded_frames": int(loaded.sum()),
        "frames": int(T),
        "gains_clipped_low": int(low.sum()),
        "gains_clipped_high": int(high.sum()),
        "clipped_cells": [list(divmod(int(i), cols)) for i in np.flatnonzero(low | high)],
        "gain_bounds": [float(lo), float(hi)],
    }
    gain[~live] = 1.0
    return gain.reshape(rows, cols).astype(np.float32), dead.reshape(rows, cols), report


def _check_gain_bounds(bounds: Sequence[float], param: str, owner: str) -> None:
    lo, hi = bounds
    if not (0 < lo < 1 < hi and math.isfinite(hi)):
        raise ParameterError(param, "a pair (low, high) with 0 < low < 1 < high", tuple(bounds), owner)


def fit_force_model(total: np.ndarray, force: np.ndarray, model: str = "power",
                    pressure: np.ndarray | None = None) -> dict[str, Any]:
    """Fit the known force ``F`` against total calibrated counts ``S``.

    ``power``: ``F = a·S^b`` by least squares in log space; ``linear``: ``F = a·S`` (through
    the origin: no load, no counts); ``cell-power``: ``F = a·Σ_i p_i^b`` over the cell values
    ``pressure`` (T, cells), ``b`` by a bounded 1-D search (0.3–3) of the log-space error,
    ``a`` in closed form; a per-cell power law does not depend on the contact area. With a
    single load level the power law's exponent is not identifiable, so ``b`` is fixed at 1
    (logged as a warning).

    Returns
    -------
    dict
        ``coefficients`` (a, b), ``r2`` (in force), ``rmse_n``, ``residuals`` (F − F̂ per
        point), ``points``, ``load_min_n``, ``load_max_n``.
    """
    S = np.asarray(total, dtype=np.float64)
    F = np.asarray(force, dtype=np.float64)
    keep = (S > 0) & (F > 0) & np.isfinite(S) & np.isfinite(F)
    S, F = S[keep], F[keep]
    if model == "cell-power":
        if pressure is None:
            raise ValueError("the cell-power model needs the cell values (pressure)")
        P = np.asarray(pressure, dtype=np.float32).reshape(len(keep), -1)[keep]
    if len(S) < 2:
        raise DataError(f"only {len(S)} usable frames for the force fit", "known-load recordings",
                        "the sensor must respond to the known load")
    # One load level: the loads span less than 20 % (noise and ramps aside).
    one_level = float(np.ptp(np.log(F))) < np.log(1.2) if len(F) else True
    if model == "linear":
        a = float((S @ F) / (S @ S))
        b = 1.0
    elif model == "power":
        if one_level or np.ptp(np.log(S)) < 1e-3:
            logger.warning("force fit: one load level only: power-law exponent fixed at 1 "
                           "(give loads at several levels)")
            a, b = float(np.exp(np.mean(np.log(F) - np.log(S)))), 1.0
        else:
            b, loga = np.polyfit(np.log(S), np.log(F), 1)
            a, b = float(np.exp(loga)), float(b)
    elif model == "cell-power":
        logF = np.log(F)

        def loga_for(bb: float) -> tuple[float, np.ndarray]:
            logS = np.log(np.power(P, np.float32(bb)).sum(axis=1, dtype=np.float64))
            return float(np.mean(logF - logS)), logS

        if one_level:
            logger.warning("force fit: one load level only: cell-power exponent fixed at 1 "
                           "(give loads at several levels)")
            b = 1.0
        else:
            from scipy.optimize import minimize_scalar

            def err(bb: float) -> float:
                la, logS = loga_for(bb)
                return float(np.mean((logF - la - logS) ** 2))

            b = float(minimize_scalar(err, bounds=(0.3, 3.0), method="bounded", options={"xatol": 1e-4}).x)
        la, _ = loga_for(b)
        a = float(np.exp(la))
    else:
        raise ParameterError("model", str(_FIT_MODELS), model, "fit_force_model")
    pred = a * np.power(P, np.float32(b)).sum(axis=1, dtype=np.float64) if model == "cell-power" else a * S ** b
    resid = F - pred
    ss_tot = float(((F - F.mean()) ** 2).sum())
    r2 = 1.0 - float((resid ** 2).sum()) / ss_tot if ss_tot > 0 else float("nan")
    return {
        "coefficients": np.array([a, b]),
        "r2": r2,
        "rmse_n": float(np.sqrt(np.mean(resid ** 2))),
        "max_abs_residual_n": float(np.abs(resid).max()),
        "median_rel_error": float(np.median(np.abs(resid) / F)),
        "points": int(len(S)),
        "load_min_n": float(F.min()),
        "load_max_n": float(F.max()),
        "residuals": resid,
        "S": S,
        "F": F,
    }


def _load_force(reader, rec: LoadRecording, time: np.ndarray, where: str) -> np.ndarray:
    """Known force (N) at each grip frame time."""
    if rec.value is not None:
        if not rec.value > 0:
            raise DataError(f"known load is {rec.value:g} N", where, "a known-load recording needs a load > 0")
        return np.full(len(time), float(rec.value))
    t, v = reader.read_signal(rec.signal)
    v = np.asarray(v, dtype=np.float64)
    if v.ndim > 1:
        v = np.linalg.norm(v.reshape(len(v), -1), axis=1)
    v = np.abs(v)
    if not np.isfinite(v).any():
        raise DataError(f"known-load signal {rec.signal!r} is all NaN", f"{reader.display_name}:{rec.signal}")
    if t[0] > time[-1] or t[-1] < time[0]:
        raise DataError(f"known-load signal {rec.signal!r} does not overlap the grip frames in time",
                        f"{reader.display_name}:{rec.signal}")
    ok = np.isfinite(v)
    return np.interp(time, t[ok], v[ok], left=np.nan, right=np.nan)


def fit_calibration(
    zero: str,
    equilibration: str | None = None,
    loads: Sequence[LoadRecording] = (),
    *,
    model: str = "power",
    signal: str = RAW_SIGNAL,
    noise_k: float = 2.0,
    active_threshold: float = 25.0,
    gain_bounds: tuple[float, float] = (0.2, 5.0),
    min_load_fraction: float = 0.05,
    min_load_n: float = 2.0,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[Calibration, list[Any]]:
    """Fit a calibration from a zero, an equilibration and known-load recordings.

    Parameters
    ----------
    zero : str
        Path of the zero recording.
    equilibration : str, optional
        Path of the equilibration recording (without it every gain is 1 and no cell is dead).
    loads : sequence of LoadRecording
        Known-load recordings (without them there is no force model).
    model : {"power", "linear", "cell-power"}
    signal : str
        Raw grip signal address in every recording.
    noise_k, active_threshold, gain_bounds
        See :class:`Calibration` and :func:`fit_gains`.
    min_load_fraction : float
        Frames whose known load is below this fraction of the recording's largest load are
        left out of the force fit (unloaded and ramp-in frames).
    min_load_n : float
        A known-load recording whose load never reaches this (N) has no load: an error
        (the load cell's noise alone never looks like a load).

    Returns
    -------
    calibration : Calibration
    readers : list of LogReader (closed)
        The recordings read, for provenance.

    Raises
    ------
    ParameterError
        A parameter outside :data:`FIT_CONSTRAINTS` (or an active threshold above the
        sensor's ``cell_max``).
    UsageError
        A known-load recording with neither or both of a signal and a value.
    DataError
        A recording unusable for its role (loaded zero, unresponsive equilibration, zero
        load, raw values above ``cell_max``, sensor shapes that differ ...).
    """
    from ..io import open_log

    validate_params(FIT_CONSTRAINTS, {"model": model, "signal": signal, "noise_k": noise_k,
                                      "active_threshold": active_threshold, "gain_bounds": gain_bounds,
                                      "min_load_fraction": min_load_fraction, "min_load_n": min_load_n},
                    "fit_calibration")
    _check_gain_bounds(gain_bounds, "gain_bounds", "fit_calibration")
    for rec in loads:
        if (rec.signal is None) == (rec.value is None):
            raise UsageError("each known-load recording needs a load signal or a load value", rec.path,
                             "set its signal (e.g. robot/F_H) or its value in N")
    readers = []
    steps = 1 + (equilibration is not None) + len(loads)
    done = 0

    def tick() -> None:
        nonlocal done
        done += 1
        if progress:
            progress(done, steps)

    # 1. zero
    with open_log(zero) as rz:
        _, raw_z, attrs, where_z = _read_raw(rz, signal)
        readers.append(rz)
    cell_max = sensor_attr(attrs, "cell_max", 127, where_z)
    wrap = sensor_attr(attrs, "wrap_axis", 2, where_z)
    wrap = None if wrap is None or wrap < 0 else wrap
    pitch = cell_pitch(attrs.get("cell_pitch_m"), f"{where_z.rsplit('/', 1)[0]} attr cell_pitch_m")
    if not active_threshold <= cell_max:
        raise ParameterError("active_threshold", f"at most the sensor's cell_max {cell_max}", active_threshold,
                             "fit_calibration")
    shape = raw_z.shape[1:]
    _check_range(raw_z, cell_max, where_z)
    offset, noise, hot = fit_offsets(raw_z, cell_max, active_threshold=active_threshold, where=where_z)
    del raw_z
    tick()
    sources: list[dict[str, Any]] = [{"role": "zero", "file": str(zero)}]

    # 2. equilibration
    gain = np.ones(shape, dtype=np.float32)
    dead = np.zeros(shape, dtype=bool)
    gain_report: dict[str, Any] = {}
    if equilibration is not None:
        with open_log(equilibration) as re_:
            _, raw_e, attrs_e, where_e = _read_raw(re_, signal)
            readers.append(re_)
        _check_same_sensor(shape, cell_max, raw_e.shape[1:], attrs_e, where_e)
        _check_range(raw_e, cell_max, where_e)
        gain, dead, gain_report = fit_gains(raw_e, offset, noise, hot, cell_max, noise_k=noise_k,
                                            bounds=gain_bounds, where=where_e)
        del raw_e
        tick()
        sources.append({"role": "equilibration", "file": str(equilibration)})

    cal = Calibration(offset, noise, gain, dead, hot, cell_max, wrap, pitch, "none", np.array([np.nan, np.nan]),
                      noise_k, active_threshold)

    # 3. force
    force_fit: dict[str, Any] = {}
    if loads:
        all_S, all_F, all_P, per_rec = [], [], [], []
        for rec in loads:
            with open_log(rec.path) as rl:
                info = rl.signal_info(signal)
                where_l = f"{rl.display_name}:{info.data_path}"
                stream = info.data_path.split("/")[2] if info.data_path.startswith("/streams/") else None
                attrs_l = rl.stream_attrs(stream) if stream else {}
                _check_same_sensor(shape, cell_max, info.shape[1:], attrs_l, where_l)
                time = rl.time_of(info)
                load_where = f"{rl.display_name}:{rec.signal or 'load value'}"
                F = _load_force(rl, rec, time, load_where)
                fmax = float(np.nanmax(F)) if np.isfinite(F).any() else 0.0
                if not fmax >= min_load_n:
                    raise DataError(
                        f"known-load recording has zero load (peak {fmax:.3g} N, below {min_load_n:g} N)",
                        load_where,
                        "record with a known load on the sensor",
                    )
                S = np.empty(len(time), dtype=np.float64)
                # cell-power needs the cell values: every `thin`-th frame (bounded memory).
                thin = max(1, int(math.ceil(len(time) / 4000)))
                cells: list[np.ndarray] | None = [] if model == "cell-power" else None
                pos = 0
                for _, chunk in rl.iter_signal(signal):
                    fr = cal.apply_frames(chunk, where=where_l, start=pos, cells=cells is not None)
                    S[pos:pos + len(chunk)] = fr.total
                    if cells is not None:
                        assert fr.pressure is not None  # asked for
                        first = (-pos) % thin
                        cells.append(fr.pressure[first::thin].reshape(-1, fr.pressure[0].size).copy())
                    pos += len(chunk)
                readers.append(rl)
            keep = np.isfinite(F) & (F >= min_load_fraction * fmax)
            if rec.value is not None and (S > 0).any():
                # A constant known load says nothing about when it was on: keep the frames
                # near the recording's held level (unloaded and ramp frames read far less).
                keep &= S >= 0.5 * np.percentile(S[S > 0], 90)
            if not (S[keep] > 0).any():
                raise DataError("the sensor does not respond to the known load", where_l,
                                "check that the load is on the sensor")
            if cells is not None:
                sel = np.zeros(len(time), dtype=bool)
                sel[::thin] = True
                sel &= keep
                all_P.append(np.concatenate(cells)[keep[::thin]])
                keep = sel
            all_S.append(S[keep])
            all_F.append(F[keep])
            per_rec.append({"file": rec.path, "signal": rec.signal or "",
                            "value_n": rec.value if rec.value is not None else float("nan"),
                            "frames": int(keep.sum()), "max_load_n": fmax})
            sources.append({"role": "load", "file": rec.path, "signal": rec.signal, "value_n": rec.value})
            tick()
        force_fit = fit_force_model(np.concatenate(all_S), np.concatenate(all_F), model,
                                    pressure=np.concatenate(all_P) if all_P else None)
        if force_fit["r2"] == force_fit["r2"] and force_fit["r2"] < 0.9:
            logger.warning("force fit: poor fit, R² = %.3f", force_fit["r2"])
        cal.force_model = model
        cal.force_coef = np.asarray(force_fit["coefficients"], dtype=np.float64)
        # Keep at most 5000 residual points in the file (evenly spaced).
        n = len(force_fit["S"])
        step = max(1, int(math.ceil(n / 5000)))
        for key in ("S", "F", "residuals"):
            force_fit[key] = np.asarray(force_fit[key][::step], dtype=np.float64)
        force_fit["recordings"] = jsonable(per_rec)
    cal.info = {
        "sources": jsonable(sources),
        "gain_fit": jsonable(gain_report),
        "force_fit": force_fit,
    }
    return cal, readers


def _check_same_sensor(shape: tuple[int, ...], cell_max: int, other_shape: Sequence[int], attrs: dict[str, Any],
                       where: str) -> None:
    if tuple(other_shape) != tuple(shape):
        raise DataError(
            f"recording's sensor is {'x'.join(map(str, other_shape))} but the zero recording's is "
            + "x".join(map(str, shape)),
            where,
            "all calibration recordings must come from the same sensor",
        )
    other_max = sensor_attr(attrs, "cell_max", None, where)
    if other_max is not None and other_max != cell_max:
        raise DataError(f"recording has cell_max {other_max} but the zero recording has {cell_max}", where,
                        "all calibration recordings must come from the same sensor")

