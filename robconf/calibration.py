"""Grip sensor calibration (SPEC §2): fit from recordings, apply to logs chunk by chunk.

Fitting (:func:`fit_calibration`) uses up to three kinds of recording of the same sensor:

1. a *zero* recording (nothing on the bar): per-cell ``offset`` = median, ``noise`` =
   1.4826·MAD (robust SD); cells whose offset is above half scale are *hot*;
2. an *equilibration* recording (uniform load): per-cell ``gain`` so that every live cell
   reads what the median cell reads; cells that never respond are *dead*; gains are
   bounded (default 0.2–5) and the bound hits reported;
3. one or more *known-load* recordings: the total calibrated count ``S`` of each frame is
   fitted to the known force ``F`` by a power law ``F = a·S^b`` (default) or a line through
   the origin ``F = a·S``; R² and residuals are kept.

Applying (:meth:`Calibration.apply_frames`, :func:`apply_calibration`) gives per cell
``p = max(0, raw − offset − k·noise)·gain`` (k default 2), with dead and hot cells filled
from their live neighbours (the wrap axis wraps), and per frame ``total``, ``force``,
``active_cells`` (raw > 25), ``contact_area``, ``cop_axial``, ``cop_angle`` and
``saturated_cells``.

Other steps apply a calibration on the fly with the stable public API::

    cal = Calibration.load(path)
    cal.check_compatible(raw_shape[1:], where="log.h5:/streams/grip/pressure")
    # or, with an open log: where = cal.check_log(reader, "grip/pressure")
    for t, raw_chunk in reader.iter_signal("grip/pressure"):
        frames = cal.apply_frames(raw_chunk, where=where)   # CalibratedFrames of numpy arrays
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .exceptions import DataError, ModelError, UsageError

__all__ = [
    "CALIBRATION_GROUP",
    "CALIBRATED_GROUP",
    "Calibration",
    "CalibratedFrames",
    "LoadRecording",
    "fit_calibration",
    "fit_offsets",
    "fit_gains",
    "fit_force_model",
    "apply_calibration",
    "fill_map",
    "circular_cop",
    "parse_force",
]

#: Group of a calibration file.
CALIBRATION_GROUP = "sensor_calibration"
#: Group an applied calibration writes in a log.
CALIBRATED_GROUP = "calibrated/grip"
#: Default signal of the raw cell values.
RAW_SIGNAL = "grip/pressure"
#: Unit of calibrated cell values: counts equalised to the median cell.
CALIBRATED_UNIT = "count (calibrated)"

_MAD_TO_SD = 1.4826
#: Force models and their formulas (S = total calibrated count, p_i = calibrated cell values).
FORCE_FORMULAS = {
    "power": "F = a * S**b",
    "linear": "F = a * S",
    "cell-power": "F = a * sum_i(p_i**b)",
    "none": "",
}
#: Frames read at most from a zero or equilibration recording (evenly spaced); keeps fitting
#: memory bounded on long recordings.
_MAX_FIT_FRAMES = 10000
#: Raw bytes read per chunk when applying a calibration to a log (the float32 output is 4x).
_APPLY_CHUNK_BYTES = 8 * 1024 * 1024
#: ``--compression`` choices for the calibrated ``pressure`` and the HDF5 filter of each (an
#: int is gzip, deflate, at that level: readable by any HDF5 tool, MATLAB included; lzf is
#: h5py's own filter, faster but readable only where the lzf plugin is installed).
PRESSURE_COMPRESSION: dict[str | None, Any] = {None: None, "none": None, "gzip": 1, "lzf": "lzf"}


# --------------------------------------------------------------------------- results
@dataclass
class CalibratedFrames:
    """Calibrated frames of one chunk; every array has the chunk's ``T`` rows.

    Attributes
    ----------
    pressure : ndarray, float32 (T, rows, cols)
        Calibrated cell values (``max(0, raw − offset − k·noise)·gain``, dead/hot cells filled).
    total : ndarray, float32 (T,)
        Σ pressure.
    force : ndarray, float32 (T,)
        Force in N from the force model (NaN when the calibration has none).
    active_cells : ndarray, int32 (T,)
        Live cells with a raw value above the active threshold (default 25).
    contact_area : ndarray, float32 (T,)
        ``active_cells`` × cell area (m² when ``cell_pitch_m`` is known, else in cells).
    cop_axial : ndarray, float32 (T,)
        Centre of pressure along the bar, from the outer edge of row 0 (row i spans
        i..i+1 pitches), in m (or in rows without ``cell_pitch_m``); NaN on an empty frame.
    cop_angle : ndarray, float32 (T,)
        Circular mean angle of the pressure around the bar in rad, 0..2π (column j spans
        2π·j/cols .. 2π·(j+1)/cols, so the wrap seam is at 0); NaN on an empty frame.
    saturated_cells : ndarray, int32 (T,)
        Live cells at ``cell_max``.
    """

    pressure: np.ndarray
    total: np.ndarray
    force: np.ndarray
    active_cells: np.ndarray
    contact_area: np.ndarray
    cop_axial: np.ndarray
    cop_angle: np.ndarray
    saturated_cells: np.ndarray

    def __len__(self) -> int:
        return len(self.total)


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
def parse_force(text: str, where: str = "--load-value") -> float:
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


def fill_map(bad: np.ndarray, wrap_axis: int | None = 2) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """How to fill bad cells from live ones: flat indices and weights.

    Each bad cell becomes the mean of its live 8-neighbours (columns wrap when
    ``wrap_axis == 2``, rows when it is 1). A bad cell with no live neighbour takes the
    mean of its already-resolved neighbours, so a cluster is filled from its rim inward.

    Parameters
    ----------
    bad : ndarray of bool, (rows, cols)
    wrap_axis : int or None
        Axis of the (T, rows, cols) array that wraps around the bar.

    Returns
    -------
    targets : ndarray of int (n_bad,)
        Flat indices of the bad cells.
    sources : ndarray of int (n_bad, m)
        Flat indices of live cells each bad cell is computed from (padded with 0).
    weights : ndarray of float32 (n_bad, m)
        Their weights (0 for padding); each row sums to 1 (or to 0 when no live cell exists).
    """
    rows, cols = bad.shape
    todo = [int(i) for i in np.flatnonzero(bad)]
    # Each resolved cell is a weight vector over live cells.
    resolved: dict[int, dict[int, float]] = {int(i): {int(i): 1.0} for i in np.flatnonzero(~bad)}

    def neighbours(i: int) -> list[int]:
        r, c = divmod(i, cols)
        out = []
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                if dr == 0 and dc == 0:
                    continue
                rr, cc = r + dr, c + dc
                if wrap_axis == 2:
                    cc %= cols
                elif wrap_axis == 1:
                    rr %= rows
                if 0 <= rr < rows and 0 <= cc < cols and (rr, cc) != (r, c):
                    out.append(rr * cols + cc)
        return sorted(set(out))

    order: list[int] = []
    while todo:
        progress = []
        for i in todo:
            known = [j for j in neighbours(i) if j in resolved]
            if known:
                weights: dict[int, float] = {}
                for j in known:
                    for src, w in resolved[j].items():
                        weights[src] = weights.get(src, 0.0) + w / len(known)
                progress.append((i, weights))
        if not progress:  # nothing live at all
            for i in todo:
                resolved[i] = {}
                order.append(i)
            break
        for i, weights in progress:
            resolved[i] = weights
            order.append(i)
        done = {i for i, _ in progress}
        todo = [i for i in todo if i not in done]
    targets = np.array(sorted(order), dtype=np.int64)
    width = max([len(resolved[i]) for i in targets] + [1])
    sources = np.zeros((len(targets), width), dtype=np.int64)
    weights_arr = np.zeros((len(targets), width), dtype=np.float32)
    for k, i in enumerate(targets):
        items = sorted(resolved[int(i)].items())
        if items:
            sources[k, : len(items)] = [s for s, _ in items]
            weights_arr[k, : len(items)] = [w for _, w in items]
    return targets, sources, weights_arr


def circular_cop(col_sums: np.ndarray, total: np.ndarray | None = None) -> np.ndarray:
    """Circular mean angle (rad, 0..2π) of per-column pressure sums (T, cols).

    Column ``j`` spans ``[2π·j/cols, 2π·(j+1)/cols)`` and sits at its centre, so the seam
    between the last and the first column is at 0 (= 2π); an empty frame (or one whose pressure is spread so
    evenly that the mean vector vanishes) gives NaN.
    """
    col_sums = np.asarray(col_sums, dtype=np.float32)
    cols = col_sums.shape[-1]
    theta = 2.0 * np.pi * (np.arange(cols) + 0.5) / cols
    c = col_sums @ np.cos(theta).astype(np.float32)
    s = col_sums @ np.sin(theta).astype(np.float32)
    angle = np.mod(np.arctan2(s, c), 2.0 * np.pi).astype(np.float32)
    if total is None:
        total = col_sums.sum(axis=-1)
    length = np.hypot(c, s)
    empty = (np.asarray(total) <= 0) | (length <= 1e-6 * np.maximum(np.asarray(total), 1e-30))
    angle[empty] = np.nan
    # arctan2 can round to exactly 2π after the mod in float32.
    angle[angle >= np.float32(2.0 * np.pi)] = 0.0
    return angle


_BLAS_CONTROLLER: Any = None


def _single_thread_blas():
    """BLAS limited to one thread for the small matrix products of :meth:`Calibration.apply_frames`.

    Multithreaded OpenBLAS on a (T, cells) x (cells, 4) product is ten times slower than one
    thread when the machine is busy; threadpoolctl (a scikit-learn dependency) sets the limit.
    """
    global _BLAS_CONTROLLER
    try:
        if _BLAS_CONTROLLER is None:
            from threadpoolctl import ThreadpoolController

            _BLAS_CONTROLLER = ThreadpoolController()
        return _BLAS_CONTROLLER.limit(limits=1, user_api="blas")
    except Exception:  # threadpoolctl missing or unable to see the BLAS: run as is
        import contextlib

        return contextlib.nullcontext()


# --------------------------------------------------------------------------- the calibration
@dataclass
class Calibration:
    """A fitted grip-sensor calibration (the content of ``/sensor_calibration``).

    Parameters
    ----------
    offset, noise, gain : ndarray, float32 (rows, cols)
        Per-cell resting counts, robust noise SD and equalisation gain (1 where not fitted).
    dead, hot : ndarray, bool (rows, cols)
        Cells that never respond and cells stuck high; both are filled from live neighbours.
    cell_max : int
        Largest valid raw value.
    wrap_axis : int or None
        Axis of the (T, rows, cols) raw array that wraps around the bar (2 = columns).
    cell_pitch_m : float or None
        Cell pitch in m (areas and centre of pressure in m when known).
    force_model : {"power", "linear", "cell-power", "none"}
        ``power``: F = a·S^b of the total S; ``linear``: F = a·S; ``cell-power``:
        F = a·Σ p_i^b over the cells (independent of the contact area); ``none``: no force (NaN).
    force_coef : ndarray (2,)
        ``(a, b)`` (``b`` is 1 for linear).
    noise_k : float
        k of the noise floor ``k·noise``.
    active_threshold : float
        Raw value above which a cell is active (the thesis's 25).
    info : dict
        Fit report: R², residuals, gain bound hits, sources ... (written with the file).
    """

    offset: np.ndarray
    noise: np.ndarray
    gain: np.ndarray
    dead: np.ndarray
    hot: np.ndarray
    cell_max: int = 127
    wrap_axis: int | None = 2
    cell_pitch_m: float | None = None
    force_model: str = "none"
    force_coef: np.ndarray = field(default_factory=lambda: np.array([np.nan, np.nan]))
    noise_k: float = 2.0
    active_threshold: float = 25.0
    info: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.offset = np.asarray(self.offset, dtype=np.float32)
        self.noise = np.asarray(self.noise, dtype=np.float32)
        self.gain = np.asarray(self.gain, dtype=np.float32)
        self.dead = np.asarray(self.dead, dtype=bool)
        self.hot = np.asarray(self.hot, dtype=bool)
        self.force_coef = np.asarray(self.force_coef, dtype=np.float64)
        shapes = {a.shape for a in (self.offset, self.noise, self.gain, self.dead, self.hot)}
        if len(shapes) != 1 or len(next(iter(shapes))) != 2:
            raise ModelError("calibration arrays differ in shape or are not 2-D", CALIBRATION_GROUP)
        if self.force_model not in ("power", "linear", "cell-power", "none"):
            raise ModelError(f"unknown force model {self.force_model!r}", CALIBRATION_GROUP, "power, linear, cell-power or none")
        self._prepare()

    # ------------------------------------------------------------------ derived constants
    #: Frames processed at a time inside :meth:`apply_frames` (about 2 MB of float32).
    _BLOCK = 512

    def _prepare(self) -> None:
        rows, cols = self.shape
        bad = self.dead | self.hot
        self._bad = bad
        self._bad_idx = np.flatnonzero(bad)
        # p = max(0, raw·g − (offset + k·noise)·g): one multiply-subtract per cell.
        gain = np.where(bad, 0.0, self.gain).astype(np.float32)
        self._g = gain.ravel()
        self._floor_g = ((self.offset + np.float32(self.noise_k) * self.noise) * gain).astype(np.float32).ravel()
        self._fill = fill_map(bad, self.wrap_axis) if bad.any() else None
        if self._fill is not None:
            # The fill as one small dense product: p[:, targets] = p[:, sources] @ weights.
            targets, sources, weights = self._fill
            used = weights > 0
            self._fill_targets = targets
            self._fill_sources = np.unique(sources[used])
            w = np.zeros((len(self._fill_sources), len(targets)), dtype=np.float32)
            rows_k, cols_m = np.nonzero(used)
            np.add.at(w, (np.searchsorted(self._fill_sources, sources[rows_k, cols_m]), rows_k), weights[rows_k, cols_m])
            self._fill_weights = w
        pitch = self.cell_pitch_m if self.cell_pitch_m else 1.0
        self._row_pos = ((np.arange(rows, dtype=np.float32) + np.float32(0.5)) * np.float32(pitch))
        self._cell_area = np.float32(pitch * pitch)
        self._active_thr = self.active_threshold
        self._live = ~bad.ravel()
        self._live_f = self._live.astype(np.float32)
        theta = 2.0 * np.pi * (np.arange(cols) + 0.5) / cols
        moments = np.empty((rows, cols, 4), dtype=np.float64)
        moments[..., 0] = 1.0
        moments[..., 1] = self._row_pos[:, None]
        moments[..., 2] = np.cos(theta)[None, :]
        moments[..., 3] = np.sin(theta)[None, :]
        self._moments = np.ascontiguousarray(moments.reshape(rows * cols, 4), dtype=np.float32)

    @property
    def shape(self) -> tuple[int, int]:
        """Sensor shape ``(rows, cols)``."""
        return tuple(self.offset.shape)  # type: ignore[return-value]

    @property
    def area_unit(self) -> str:
        return "m^2" if self.cell_pitch_m else "cell"

    @property
    def length_unit(self) -> str:
        return "m" if self.cell_pitch_m else "cell"

    def with_options(self, *, noise_k: float | None = None, active_threshold: float | None = None) -> Calibration:
        """A copy with another noise-floor k or active threshold (validated)."""
        k = self.noise_k if noise_k is None else float(noise_k)
        thr = self.active_threshold if active_threshold is None else float(active_threshold)
        if not (math.isfinite(k) and k >= 0):
            raise UsageError(f"noise k must be >= 0, got {k}", "--noise-k")
        if not (math.isfinite(thr) and 0 <= thr <= self.cell_max):
            raise UsageError(f"active threshold must be in 0..{self.cell_max}, got {thr}", "--active-threshold")
        return Calibration(
            self.offset, self.noise, self.gain, self.dead, self.hot, self.cell_max, self.wrap_axis,
            self.cell_pitch_m, self.force_model, self.force_coef, k, thr, dict(self.info),
        )

    # ------------------------------------------------------------------ force model
    def force_from_total(self, total: np.ndarray) -> np.ndarray:
        """Force in N for total calibrated counts ``S`` (NaN without a force model)."""
        s = np.asarray(total, dtype=np.float64)
        a, b = float(self.force_coef[0]), float(self.force_coef[1])
        if self.force_model == "none":
            return np.full(s.shape, np.nan, dtype=np.float32)
        if self.force_model == "cell-power":
            raise ValueError("the cell-power force model needs the cell values: use apply_frames")
        if self.force_model == "linear":
            return (a * np.maximum(s, 0.0)).astype(np.float32)
        out = np.zeros(s.shape, dtype=np.float64)
        pos = s > 0
        out[pos] = a * np.power(s[pos], b)
        return out.astype(np.float32)

    # ------------------------------------------------------------------ checks
    def check_compatible(self, sensor_shape: Sequence[int], where: str | None = None, *, cell_max: Any = None,
                         wrap_axis: Any = None) -> None:
        """Refuse a log whose sensor differs from the calibrated one.

        Parameters
        ----------
        sensor_shape : sequence of int
            ``(rows, cols)`` of the log's raw cells (the shape after time).
        where : str, optional
            Where the raw signal is, for the message (``"log.h5:/streams/grip/pressure"``).
        cell_max, wrap_axis : optional
            The stream's attrs; checked when given.

        Raises
        ------
        ModelError
            The shapes, ``cell_max`` or ``wrap_axis`` differ.
        """
        shape = tuple(int(s) for s in sensor_shape)
        if shape != self.shape:
            raise ModelError(
                f"calibration is for a {self.shape[0]}x{self.shape[1]} sensor but the log's sensor is "
                + "x".join(map(str, shape)),
                where,
                "use the calibration fitted for this sensor",
            )
        if cell_max is not None and int(cell_max) != int(self.cell_max):
            raise ModelError(
                f"calibration has cell_max {self.cell_max} but the log's sensor has cell_max {cell_max}", where,
                "use the calibration fitted for this sensor",
            )
        if wrap_axis is not None and self.wrap_axis is not None and int(wrap_axis) != int(self.wrap_axis):
            raise ModelError(
                f"calibration has wrap_axis {self.wrap_axis} but the log has wrap_axis {wrap_axis}", where,
                "use the calibration fitted for this sensor",
            )

    def check_log(self, reader: Any, signal: str = RAW_SIGNAL) -> str:
        """Check the calibration against a log's raw grip signal; returns its ``where`` text.

        Convenience for steps taking ``--calibration``: checks that ``signal`` is integer
        (T, rows, cols) counts and that shape, ``cell_max`` and ``wrap_axis`` match.

        Raises
        ------
        DataError
            Missing signal, or not integer (T, rows, cols) counts.
        ModelError
            The calibration is for another sensor.
        """
        info, where = _raw_signal_info(reader, signal, "apply the calibration to raw sensor values")
        stream = info.data_path.split("/")[2] if info.data_path.startswith("/streams/") else None
        attrs = reader.stream_attrs(stream) if stream else {}
        self.check_compatible(info.shape[1:], where, cell_max=attrs.get("cell_max"), wrap_axis=attrs.get("wrap_axis"))
        return where

    # ------------------------------------------------------------------ applying
    def apply_frames(self, raw: np.ndarray, *, where: str | None = None, start: int = 0,
                     out: np.ndarray | None = None) -> CalibratedFrames:
        """Calibrate a chunk of raw frames.

        Parameters
        ----------
        raw : ndarray, integer (T, rows, cols)
            Raw cell values, ``0..cell_max``.
        where, start : optional
            The signal's place and the chunk's first frame index, for error messages.
        out : ndarray, float32 (T, rows, cols), optional
            Buffer to write the calibrated pressure into (reused across chunks by streaming
            callers: no fresh pages per chunk). ``CalibratedFrames.pressure`` is then ``out``.

        Returns
        -------
        CalibratedFrames

        Raises
        ------
        ModelError
            The frames' cell shape differs from the calibration's.
        DataError
            A raw value above ``cell_max`` or below 0.
        """
        raw = np.asarray(raw)
        if raw.ndim != 3:
            raise DataError(f"raw grip frames must be (T, rows, cols), got shape {raw.shape}", where)
        self.check_compatible(raw.shape[1:], where)
        T = raw.shape[0]
        rows, cols = self.shape
        n = rows * cols
        flat = raw.reshape(T, n)
        if out is not None:
            if out.shape != (T, rows, cols) or out.dtype != np.float32 or not out.flags.c_contiguous:
                raise ValueError(f"out must be a C-contiguous float32 array of shape {(T, rows, cols)}")
            pressure = out.reshape(T, n)
        else:
            pressure = np.empty((T, n), dtype=np.float32)
        sums = np.empty((T, 4), dtype=np.float32)  # Σp, Σp·row position, Σp·cos θ, Σp·sin θ
        active = np.empty(T, dtype=np.int32)
        saturated = np.zeros(T, dtype=np.int32)
        # Integer raw values: raw > 25.0 is raw > 25, compared in the raw dtype (no casts).
        thr = np.array(math.floor(self._active_thr), dtype=raw.dtype) if raw.dtype.kind in "iu" else self._active_thr
        count_dtype = np.uint16 if n < 65535 else np.int32
        # Blocks of a few MB stay in cache and reuse one scratch buffer: on large chunks this
        # is several times faster than whole-chunk temporaries (page faults, memory traffic).
        block = self._BLOCK
        mask = np.empty((min(block, T), n), dtype=bool)
        cell_power = self.force_model == "cell-power"
        if cell_power:
            powered = np.empty((min(block, T), n), dtype=np.float32)
            power_sums = np.empty(T, dtype=np.float32)
            exponent = np.float32(self.force_coef[1])
        with _single_thread_blas():
            for a in range(0, T, block):
                b = min(T, a + block)
                blk = flat[a:b]
                top = blk.max()
                if top >= self.cell_max:
                    fmax = blk.max(axis=1)
                    if top > self.cell_max:
                        frame = start + a + int(np.argmax(fmax > self.cell_max))
                        raise DataError(
                            f"raw value {top} above cell_max {self.cell_max}",
                            f"{where}[{frame}]" if where else f"frame {frame}",
                            "wrong cell_max attr or a corrupt recording",
                        )
                    hit = fmax >= self.cell_max
                    saturated[a:b][hit] = np.count_nonzero((blk[hit] >= self.cell_max) & self._live, axis=1)
                if raw.dtype.kind == "i" and blk.min() < 0:
                    frame = start + a + int(np.argmax(blk.min(axis=1) < 0))
                    raise DataError("raw value below 0", f"{where}[{frame}]" if where else f"frame {frame}")
                p = pressure[a:b]
                np.copyto(p, blk, casting="unsafe")
                p *= self._g
                p -= self._floor_g
                np.maximum(p, 0.0, out=p)
                if self._fill is not None:
                    p[:, self._fill_targets] = np.take(p, self._fill_sources, axis=1) @ self._fill_weights
                np.matmul(p, self._moments, out=sums[a:b])
                if cell_power:
                    pw = powered[: b - a]
                    np.power(p, exponent, out=pw)
                    np.sum(pw, axis=1, out=power_sums[a:b])
                mk = mask[: b - a]
                np.greater(blk, thr, out=mk)
                act = mk.view(np.uint8).sum(axis=1, dtype=count_dtype).astype(np.int32)
                if len(self._bad_idx):
                    act -= np.count_nonzero(mk[:, self._bad_idx], axis=1).astype(np.int32)
                active[a:b] = act
        total = sums[:, 0]
        empty = total <= 0
        with np.errstate(invalid="ignore", divide="ignore"):
            cop_axial = sums[:, 1] / total
        cop_axial[empty] = np.nan
        cop_angle = np.mod(np.arctan2(sums[:, 3], sums[:, 2]), 2.0 * np.pi).astype(np.float32)
        cop_angle[cop_angle >= np.float32(2.0 * np.pi)] = 0.0
        vanish = np.hypot(sums[:, 2], sums[:, 3]) <= 1e-6 * np.maximum(total, 1e-30)
        cop_angle[empty | vanish] = np.nan
        active_i = active
        return CalibratedFrames(
            pressure=pressure.reshape(T, rows, cols),
            total=np.ascontiguousarray(total),
            force=(np.float32(self.force_coef[0]) * power_sums if cell_power else self.force_from_total(total)),
            active_cells=active_i,
            contact_area=(active_i * self._cell_area).astype(np.float32),
            cop_axial=cop_axial.astype(np.float32),
            cop_angle=cop_angle,
            saturated_cells=saturated,
        )

    # ------------------------------------------------------------------ files
    def to_tree(self) -> dict[str, Any]:
        """The ``/sensor_calibration`` content for :func:`robconf.io.write_tree_file`."""
        info = dict(self.info)
        force = info.pop("force_fit", None) or {}
        tree: dict[str, Any] = {
            "offset": self.offset,
            "noise": self.noise,
            "gain": self.gain,
            "dead": self.dead.astype(np.uint8),
            "hot": self.hot.astype(np.uint8),
            "rows": self.shape[0],
            "cols": self.shape[1],
            "cell_max": int(self.cell_max),
            "wrap_axis": -1 if self.wrap_axis is None else int(self.wrap_axis),
            "cell_pitch_m": float(self.cell_pitch_m) if self.cell_pitch_m else 0.0,
            "noise_k": float(self.noise_k),
            "active_threshold": float(self.active_threshold),
            "unit": CALIBRATED_UNIT,
            "force_model": {
                "model": self.force_model,
                "formula": FORCE_FORMULAS[self.force_model],
                "coefficients": np.asarray(self.force_coef, dtype=np.float64),
                "coefficient_names": ["a", "b"],
                "unit": "N",
                **{k: v for k, v in force.items() if k != "coefficients"},
            },
        }
        for key, value in info.items():
            tree[key] = value
        return tree

    def save(self, dest: str | os.PathLike, *, provenance: Any = None, readers: Iterable[Any] = ()) -> None:
        """Write the calibration file (atomically) with :func:`robconf.io.write_tree_file`."""
        from .io import write_tree_file

        write_tree_file(dest, CALIBRATION_GROUP, self.to_tree(), provenance=provenance, readers=list(readers))

    @classmethod
    def load(cls, path: str | os.PathLike) -> Calibration:
        """Read a calibration file written by ``robconf calibrate fit``.

        Raises
        ------
        UsageError
            The file does not exist.
        ModelError
            Not a calibration file, or its content is incomplete or inconsistent.
        DataError
            Not HDF5 or truncated.
        """
        from .io import read_tree_file

        tree = read_tree_file(path, CALIBRATION_GROUP, "calibration file")
        where = f"{path}:/{CALIBRATION_GROUP}"
        for key in ("offset", "noise", "gain", "dead", "hot"):
            if key not in tree or not isinstance(tree[key], np.ndarray):
                raise ModelError(f"calibration file has no {key} dataset", f"{where}/{key}", "re-run robconf calibrate fit")
            if tree[key].ndim != 2:
                raise ModelError(f"calibration {key} must be 2-D, got shape {tree[key].shape}", f"{where}/{key}")
        arrays = {k: tree[k] for k in ("offset", "noise", "gain")}
        for key, arr in arrays.items():
            if arr.dtype.kind not in "fiu" or not np.isfinite(arr).all():
                raise ModelError(f"calibration {key} holds non-finite values", f"{where}/{key}")
        fm = tree.get("force_model") if isinstance(tree.get("force_model"), dict) else {}
        model = str(fm.get("model", "none"))
        coef = np.asarray(fm.get("coefficients", [np.nan, np.nan]), dtype=np.float64).ravel()
        if model not in ("power", "linear", "cell-power", "none") or coef.shape != (2,):
            raise ModelError(f"bad force model {model!r} with coefficients {coef.tolist()}", f"{where}/force_model")
        if model != "none" and not np.isfinite(coef).all():
            raise ModelError("force model coefficients are not finite", f"{where}/force_model")
        wrap = int(tree.get("wrap_axis", 2))
        pitch = float(tree.get("cell_pitch_m", 0.0) or 0.0)
        info = {k: v for k, v in tree.items() if k not in (
            "offset", "noise", "gain", "dead", "hot", "rows", "cols", "cell_max", "wrap_axis", "cell_pitch_m",
            "noise_k", "active_threshold", "unit", "force_model")}
        info["force_fit"] = {k: v for k, v in fm.items() if k not in ("model", "coefficients")}
        try:
            return cls(
                offset=tree["offset"], noise=tree["noise"], gain=tree["gain"],
                dead=tree["dead"].astype(bool), hot=tree["hot"].astype(bool),
                cell_max=int(tree.get("cell_max", 127)), wrap_axis=None if wrap < 0 else wrap,
                cell_pitch_m=pitch or None, force_model=model, force_coef=coef,
                noise_k=float(tree.get("noise_k", 2.0)), active_threshold=float(tree.get("active_threshold", 25.0)),
                info=info,
            )
        except (TypeError, ValueError) as exc:
            raise ModelError(f"calibration file is inconsistent: {exc}", where) from exc

    def summary(self) -> dict[str, Any]:
        """What the calibration holds, for reports."""
        ff = self.info.get("force_fit", {}) or {}
        return {
            "sensor_shape": list(self.shape),
            "dead_cells": [list(map(int, rc)) for rc in np.argwhere(self.dead)],
            "hot_cells": [list(map(int, rc)) for rc in np.argwhere(self.hot)],
            "gain_median": float(np.median(self.gain[~(self.dead | self.hot)])) if (~(self.dead | self.hot)).any() else None,
            "force_model": self.force_model,
            "force_coefficients": {"a": float(self.force_coef[0]), "b": float(self.force_coef[1])},
            "r2": ff.get("r2"),
        }


# --------------------------------------------------------------------------- fitting
def _raw_signal_info(reader, signal: str, hint: str):
    """The raw grip signal's info and place, or a DataError unless it is integer (T, rows, cols) counts."""
    info = reader.signal_info(signal)
    where = f"{reader.display_name}:{info.data_path}"
    if len(info.shape) != 3 or info.index:
        raise DataError(f"raw grip signal must be (T, rows, cols), got shape {info.shape}", where)
    if info.dtype.kind not in "iu":
        raise DataError(f"raw grip signal must be integer counts, got dtype {info.dtype}", where, hint)
    return info, where


def _read_raw(reader, signal: str, max_frames: int = _MAX_FIT_FRAMES) -> tuple[np.ndarray, np.ndarray, dict[str, Any], str]:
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
                where: str = "zero recording") -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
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
    warnings : list of str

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
    warnings: list[str] = []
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
        warnings.append(f"{int(loaded.sum())} cells rest above the active threshold {active_threshold:g} in the zero recording")
    # Load that comes and goes (a touch) shows as frames far above the offsets.
    excess = (x - offset - 5.0 * np.maximum(noise, 1.0)) > 0
    touched = excess.reshape(len(x), -1).mean(axis=1) > 0.02
    if touched.mean() > 0.01:
        warnings.append(f"{100 * touched.mean():.1f} % of zero-recording frames show load (a touch?); the median ignores it")
    return offset.astype(np.float32), noise.astype(np.float32), hot, warnings


def fit_gains(raw: np.ndarray, offset: np.ndarray, noise: np.ndarray, hot: np.ndarray, cell_max: int = 127, *,
              noise_k: float = 2.0, bounds: tuple[float, float] = (0.2, 5.0), dead_fraction: float = 0.1,
              where: str = "equilibration recording") -> tuple[np.ndarray, np.ndarray, dict[str, Any], list[str]]:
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
    warnings : list of str

    Raises
    ------
    DataError
        No cell responds (no loaded frame), or too few cells respond to equalise.
    """
    lo, hi = bounds
    if not (0 < lo < 1 < hi and math.isfinite(hi)):
        raise UsageError(f"gain bounds must satisfy 0 < low < 1 < high, got {lo}..{hi}", "--gain-bounds")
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
    warnings: list[str] = []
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
        warnings.append(f"{nsat} cells saturate during equilibration; their saturated frames were left out")
    if low.any() or high.any():
        warnings.append(f"{int(low.sum() + high.sum())} gains clipped to the bounds {lo:g}..{hi:g}")
    report = {
        "loaded_frames": int(loaded.sum()),
        "frames": int(T),
        "gains_clipped_low": int(low.sum()),
        "gains_clipped_high": int(high.sum()),
        "clipped_cells": [list(divmod(int(i), cols)) for i in np.flatnonzero(low | high)],
        "gain_bounds": [float(lo), float(hi)],
    }
    gain[~live] = 1.0
    return gain.reshape(rows, cols).astype(np.float32), dead.reshape(rows, cols), report, warnings


def fit_force_model(total: np.ndarray, force: np.ndarray, model: str = "power",
                    pressure: np.ndarray | None = None) -> dict[str, Any]:
    """Fit the known force ``F`` against total calibrated counts ``S``.

    ``power``: ``F = a·S^b`` by least squares in log space; ``linear``: ``F = a·S`` (through
    the origin: no load, no counts); ``cell-power``: ``F = a·Σ_i p_i^b`` over the cell values
    ``pressure`` (T, cells), ``b`` by a bounded 1-D search (0.3–3) of the log-space error,
    ``a`` in closed form; a per-cell power law does not depend on the contact area. With a single load level the power law's exponent is
    not identifiable, so ``b`` is fixed at 1 (reported as a warning).

    Returns
    -------
    dict
        ``coefficients`` (a, b), ``r2`` (in force), ``rmse_n``, ``residuals`` (F − F̂ per
        point), ``points``, ``load_min_n``, ``load_max_n``, ``warnings``.
    """
    S = np.asarray(total, dtype=np.float64)
    F = np.asarray(force, dtype=np.float64)
    keep = (S > 0) & (F > 0) & np.isfinite(S) & np.isfinite(F)
    S, F = S[keep], F[keep]
    if model == "cell-power":
        if pressure is None:
            raise ValueError("the cell-power model needs the cell values (pressure)")
        P = np.asarray(pressure, dtype=np.float32).reshape(len(keep), -1)[keep]
    warnings: list[str] = []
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
            warnings.append("one load level only: power-law exponent fixed at 1 (give loads at several levels)")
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
            warnings.append("one load level only: cell-power exponent fixed at 1 (give loads at several levels)")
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
        raise UsageError(f"unknown force model {model!r}", "--model", "power, linear or cell-power")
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
        "warnings": warnings,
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
    UsageError
        Bad option values.
    DataError
        A recording unusable for its role (loaded zero, unresponsive equilibration, zero
        load, raw values above ``cell_max``, sensor shapes that differ ...).
    """
    from .io import open_log

    if model not in ("power", "linear", "cell-power"):
        raise UsageError(f"unknown force model {model!r}", "--model", "power, linear or cell-power")
    if not (math.isfinite(noise_k) and noise_k >= 0):
        raise UsageError(f"noise k must be >= 0, got {noise_k}", "--noise-k")
    if not (0 <= min_load_fraction < 1):
        raise UsageError(f"min load fraction must be in [0, 1), got {min_load_fraction}", "--min-load-fraction")
    for rec in loads:
        if (rec.signal is None) == (rec.value is None):
            raise UsageError("each known-load recording needs a load signal or a load value", rec.path,
                             "give --load-signal robot/F_H or --load-value 50N")
    readers = []
    warnings: list[str] = []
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
    cell_max = int(attrs.get("cell_max", 127))
    wrap = attrs.get("wrap_axis", 2)
    wrap = None if wrap is None or int(wrap) < 0 else int(wrap)
    pitch = attrs.get("cell_pitch_m")
    pitch = float(pitch) if pitch not in (None, "") and float(pitch) > 0 else None
    if not (0 <= active_threshold <= cell_max):
        raise UsageError(f"active threshold must be in 0..{cell_max}, got {active_threshold}", "--active-threshold")
    shape = raw_z.shape[1:]
    _check_range(raw_z, cell_max, where_z)
    offset, noise, hot, w = fit_offsets(raw_z, cell_max, active_threshold=active_threshold, where=where_z)
    warnings += [f"zero: {m}" for m in w]
    del raw_z
    tick()
    sources = [{"role": "zero", "file": str(zero)}]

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
        gain, dead, gain_report, w = fit_gains(raw_e, offset, noise, hot, cell_max, noise_k=noise_k,
                                               bounds=gain_bounds, where=where_e)
        warnings += [f"equilibration: {m}" for m in w]
        del raw_e
        tick()
        sources.append({"role": "equilibration", "file": str(equilibration)})

    cal = Calibration(offset, noise, gain, dead, hot, cell_max, wrap, pitch, "none", [np.nan, np.nan],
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
                F = _load_force(rl, rec, time, f"{rl.display_name}:{rec.signal or '--load-value'}")
                fmax = float(np.nanmax(F)) if np.isfinite(F).any() else 0.0
                if not fmax >= min_load_n:
                    raise DataError(
                        f"known-load recording has zero load (peak {fmax:.3g} N, below {min_load_n:g} N)",
                        f"{rl.display_name}:{rec.signal or '--load-value'}",
                        "record with a known load on the sensor",
                    )
                S = np.empty(len(time), dtype=np.float64)
                # cell-power needs the cell values: every `thin`-th frame (bounded memory).
                thin = max(1, int(math.ceil(len(time) / 4000)))
                cells = [] if model == "cell-power" else None
                pos = 0
                for _, chunk in rl.iter_signal(signal):
                    fr = cal.apply_frames(chunk, where=where_l, start=pos)
                    S[pos:pos + len(chunk)] = fr.total
                    if cells is not None:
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
            per_rec.append({"file": rec.path, "signal": rec.signal or "", "value_n": rec.value if rec.value is not None else float("nan"),
                            "frames": int(keep.sum()), "max_load_n": fmax})
            sources.append({"role": "load", "file": rec.path, "signal": rec.signal, "value_n": rec.value})
            tick()
        force_fit = fit_force_model(np.concatenate(all_S), np.concatenate(all_F), model,
                                    pressure=np.concatenate(all_P) if all_P else None)
        warnings += [f"force: {m}" for m in force_fit.pop("warnings")]
        if force_fit["r2"] == force_fit["r2"] and force_fit["r2"] < 0.9:
            warnings.append(f"force: poor fit, R² = {force_fit['r2']:.3f}")
        cal.force_model = model
        cal.force_coef = np.asarray(force_fit["coefficients"], dtype=np.float64)
        # Keep at most 5000 residual points in the file (evenly spaced).
        n = len(force_fit["S"])
        step = max(1, int(math.ceil(n / 5000)))
        for key in ("S", "F", "residuals"):
            force_fit[key] = np.asarray(force_fit[key][::step], dtype=np.float64)
        force_fit["recordings"] = json_safe(per_rec)
    cal.info = {
        "sources": json_safe(sources),
        "warnings": list(warnings),
        "gain_fit": json_safe(gain_report),
        "force_fit": force_fit,
    }
    return cal, readers


def json_safe(value: Any) -> Any:
    """Plain JSON-able copy (numpy scalars to Python, NaN kept as None)."""
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return json_safe(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _check_same_sensor(shape: tuple[int, ...], cell_max: int, other_shape: Sequence[int], attrs: dict[str, Any],
                       where: str) -> None:
    if tuple(other_shape) != tuple(shape):
        raise DataError(
            f"recording's sensor is {'x'.join(map(str, other_shape))} but the zero recording's is "
            + "x".join(map(str, shape)),
            where,
            "all calibration recordings must come from the same sensor",
        )
    other_max = attrs.get("cell_max")
    if other_max is not None and int(other_max) != cell_max:
        raise DataError(f"recording has cell_max {other_max} but the zero recording has {cell_max}", where,
                        "all calibration recordings must come from the same sensor")


# --------------------------------------------------------------------------- applying to a log
def apply_calibration(
    log: str,
    calibration: Calibration,
    dest: str,
    *,
    signal: str = RAW_SIGNAL,
    in_place: bool = False,
    chunk: int | None = None,
    pressure: bool = True,
    compression: str | None = None,
    provenance: Any = None,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """Write ``/calibrated/grip`` for a log, streaming it chunk by chunk (flat memory).

    Parameters
    ----------
    log : str
        Input log (``"-"`` for stdin).
    calibration : Calibration
    dest : str
        Output log (``"-"`` for stdout).
    signal : str
        Raw grip signal.
    chunk : int, optional
        Frames per chunk (default: about 8 MB of raw data).
    pressure : bool
        Write the per-cell calibrated ``pressure`` (T, rows, cols) float32 (4x the raw data);
        ``False`` writes the per-frame features only, for very long logs.
    compression : {None, "gzip", "lzf"}
        HDF5 filter of the ``pressure`` dataset (see :data:`PRESSURE_COMPRESSION`); the values
        read back are the same. ``None`` (default) is the fastest where the disk keeps up.

    Returns
    -------
    dict
        Summary: frames, seconds, force range, saturated frames ...

    Raises
    ------
    ModelError
        The calibration's sensor differs from the log's.
    DataError
        Missing or mis-shaped raw signal, raw values above ``cell_max``.
    """
    from .io import check_output_path, open_log, write_result

    if compression not in PRESSURE_COMPRESSION:
        raise UsageError(f"unknown compression {compression!r}", "calibrate apply",
                         "none, gzip or lzf")
    check_output_path(dest, [log], in_place)
    with open_log(log) as reader:
        info = reader.signal_info(signal)
        where = calibration.check_log(reader, signal)
        rows, cols = calibration.shape
        T = info.length
        stats = {"frames": 0, "saturated_frames": 0, "max_saturated": 0, "empty_frames": 0,
                 "force_max": float("nan"), "total_max": 0.0}
        replace = ["/" + CALIBRATED_GROUP] if reader.has("/" + CALIBRATED_GROUP) else []
        with write_result(reader, dest, provenance=provenance, in_place=in_place, replace=replace) as out:
            base = CALIBRATED_GROUP
            ap = {
                "time": out.appender(f"{base}/time", "float64", unit="s"),
                "total": out.appender(f"{base}/total", "float32", unit=CALIBRATED_UNIT),
                "force": out.appender(f"{base}/force", "float32", unit="N"),
                "active_cells": out.appender(f"{base}/active_cells", "int32", unit="cell"),
                "contact_area": out.appender(f"{base}/contact_area", "float32", unit=calibration.area_unit),
                "cop_axial": out.appender(f"{base}/cop_axial", "float32", unit=calibration.length_unit),
                "cop_angle": out.appender(f"{base}/cop_angle", "float32", unit="rad"),
                "saturated_cells": out.appender(f"{base}/saturated_cells", "int32", unit="cell"),
            }
            if pressure:
                # The appender's 1 MB chunks (256 frames of 32x32) fit HDF5's default chunk
                # cache, so reading a few frames of a compressed file inflates one chunk once;
                # 4 MB chunks wrote no faster (bench/bench_calibrate.py).
                ap["pressure"] = out.appender(f"{base}/pressure", "float32", (rows, cols), unit=CALIBRATED_UNIT,
                                              compression=PRESSURE_COMPRESSION[compression])
            fmax = -np.inf
            chunk = chunk or max(1, _APPLY_CHUNK_BYTES // max(1, rows * cols * info.dtype.itemsize))
            buffer = np.empty((min(chunk, T), rows, cols), dtype=np.float32)
            for t, raw in reader.iter_signal(signal, chunk=chunk):
                fr = calibration.apply_frames(raw, where=where, start=stats["frames"], out=buffer[: len(raw)])
                ap["time"].append(t)
                for key, appender in ap.items():
                    if key != "time":
                        appender.append(getattr(fr, key))
                stats["frames"] += len(fr)
                stats["saturated_frames"] += int(np.count_nonzero(fr.saturated_cells))
                stats["max_saturated"] = max(stats["max_saturated"], int(fr.saturated_cells.max(initial=0)))
                stats["empty_frames"] += int(np.count_nonzero(fr.total <= 0))
                stats["total_max"] = max(stats["total_max"], float(fr.total.max(initial=0.0)))
                if calibration.force_model != "none" and len(fr):
                    fmax = max(fmax, float(np.nanmax(fr.force)))
                if progress:
                    progress(stats["frames"], T)
            stats["force_max"] = fmax if np.isfinite(fmax) else float("nan")
            out.set_attrs(base, {
                "source_signal": signal,
                "force_model": calibration.force_model,
                "force_coefficients": [float(c) for c in calibration.force_coef],
                "noise_k": calibration.noise_k,
                "active_threshold": calibration.active_threshold,
                "dead_cells": int(calibration.dead.sum()),
                "hot_cells": int(calibration.hot.sum()),
                "wrap_axis": -1 if calibration.wrap_axis is None else calibration.wrap_axis,
                "cell_pitch_m": calibration.cell_pitch_m or 0.0,
                "cop_angle_zero": "column j spans 2*pi*j/cols..2*pi*(j+1)/cols; the wrap seam is at 0 rad",
                "sensor_shape": [rows, cols],
                "pressure_written": int(bool(pressure)),
            })
    stats["sensor_shape"] = [rows, cols]
    stats["output"] = dest
    return stats
