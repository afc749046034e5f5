"""The fitted grip-sensor calibration (docs/method.md §2): :class:`Calibration`, its file, and applying it
to a chunk of raw frames.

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
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._params import Interval, validate_params
from ..exceptions import DataError, ModelError
from .cells import CalibratedFrames, _single_thread_blas, fill_map

__all__ = ["CALIBRATION_GROUP", "CALIBRATED_GROUP", "RAW_SIGNAL", "CALIBRATED_UNIT", "FORCE_FORMULAS",
           "Calibration", "cell_pitch"]

#: Group of a calibration file.
CALIBRATION_GROUP = "sensor_calibration"
#: Group an applied calibration writes in a log.
CALIBRATED_GROUP = "calibrated/grip"
#: Default signal of the raw cell values.
RAW_SIGNAL = "grip/pressure"
#: Unit of calibrated cell values: counts equalised to the median cell.
CALIBRATED_UNIT = "count (calibrated)"

#: Force models and their formulas (S = total calibrated count, p_i = calibrated cell values).
FORCE_FORMULAS = {
    "power": "F = a * S**b",
    "linear": "F = a * S",
    "cell-power": "F = a * sum_i(p_i**b)",
    "none": "",
}


# --------------------------------------------------------------------------- cell pitch
def cell_pitch(value: Any, where: str | None = None, error: type[Exception] = DataError) -> tuple[float, float] | None:
    """A ``cell_pitch_m`` (one number, or a pair [along the bar, around it]) as ``(along, around)`` in m.

    ``None`` (or an absent attr) is an unknown pitch. A pair may come as an array attr or as
    the JSON text robconf writes for a list (``"[0.005, 0.004]"``).

    Raises
    ------
    error (DataError by default)
        Text that is not a number or a pair, zero, negative or non-finite values, or more
        than two values.
    """
    if value is None or (isinstance(value, str) and not value.strip()):  # robconf writes None as ""
        return None
    raw = value
    if isinstance(value, bytes):
        value = value.decode("utf-8", "replace")
    if isinstance(value, str):
        import json

        try:
            value = json.loads(value)
        except ValueError:
            value = None
        if not isinstance(value, (int, float, list)) or isinstance(value, bool):
            raise error(f"cell_pitch_m must be a number or a pair [along, around] in m, got {raw!r}", where,
                        "e.g. 0.004, or [0.005, 0.004] for oblong cells")
    try:
        arr = np.asarray(value, dtype=np.float64).ravel()
    except (TypeError, ValueError):
        raise error(f"cell_pitch_m must be a number or a pair [along, around] in m, got {raw!r}", where,
                    "e.g. 0.004, or [0.005, 0.004] for oblong cells") from None
    if arr.size not in (1, 2):
        raise error(f"cell_pitch_m has {arr.size} values, expected one or a pair [along, around]", where,
                    "e.g. 0.004, or [0.005, 0.004] for oblong cells")
    if not (np.isfinite(arr).all() and (arr > 0).all()):
        raise error(f"cell_pitch_m must be > 0 m, got {arr.tolist() if arr.size > 1 else float(arr[0])}", where,
                    "the centre-to-centre distance of the cells, e.g. 0.004")
    return (float(arr[0]), float(arr[-1]))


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
    cell_pitch_m : float, pair of float or None
        Cell pitch in m: one number (square cells) or a pair [along the bar, around it]
        (oblong cells); areas and centre of pressure are in m when it is known. The axis
        along the bar is the one that does not wrap (the rows when ``wrap_axis`` is 2 or None).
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
    cell_pitch_m: float | tuple[float, float] | None = None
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
        pitch = cell_pitch(self.cell_pitch_m, CALIBRATION_GROUP, ModelError)
        #: ``(along, around)`` in m, or None
        self.pitch = pitch
        if pitch is not None:  # square cells are one number
            self.cell_pitch_m = pitch[0] if pitch[0] == pitch[1] else pitch
        shapes = {a.shape for a in (self.offset, self.noise, self.gain, self.dead, self.hot)}
        if len(shapes) != 1 or len(next(iter(shapes))) != 2:
            raise ModelError("calibration arrays differ in shape or are not 2-D", CALIBRATION_GROUP)
        if self.force_model not in ("power", "linear", "cell-power", "none"):
            raise ModelError(f"unknown force model {self.force_model!r}", CALIBRATION_GROUP,
                             "power, linear, cell-power or none")
        self._prepare()

    # ------------------------------------------------------------------ derived constants
    #: Frames processed at a time inside :meth:`apply_frames` (about 2 MB of float32).
    _BLOCK = 512

    def _prepare(self) -> None:
        rows, cols = self.shape
        bad = self.dead | self.hot
        self._bad = bad
        self._bad_idx = np.flatnonzero(bad)
        # p = max(0, raw − (offset + k·noise))·g; bad cells have g = 0 (then filled).
        gain = np.where(bad, 0.0, self.gain).astype(np.float32)
        self._g = gain.ravel()
        self._floor = (self.offset + np.float32(self.noise_k) * self.noise).astype(np.float32).ravel()
        self._fill = fill_map(bad, self.wrap_axis) if bad.any() else None
        if self._fill is not None:
            # The fill as one small dense product: p[:, targets] = p[:, sources] @ weights.
            targets, sources, weights = self._fill
            used = weights > 0
            self._fill_targets = targets
            self._fill_sources = np.unique(sources[used])
            w = np.zeros((len(self._fill_sources), len(targets)), dtype=np.float32)
            rows_k, cols_m = np.nonzero(used)
            np.add.at(w, (np.searchsorted(self._fill_sources, sources[rows_k, cols_m]), rows_k),
                      weights[rows_k, cols_m])
            self._fill_weights = w
        along, around = self.pitch if self.pitch is not None else (1.0, 1.0)
        # The bar's axis is the one that does not wrap: rows unless the rows wrap (wrap_axis 1).
        rows_around = self.wrap_axis == 1
        n_along, n_around = (cols, rows) if rows_around else (rows, cols)
        axial = (np.arange(n_along, dtype=np.float64) + 0.5) * along  # cell i spans i..i+1 pitches
        theta = 2.0 * np.pi * (np.arange(n_around) + 0.5) / n_around
        self._cell_area = np.float32(along * around)
        self._active_thr = self.active_threshold
        self._live = ~bad.ravel()
        moments = np.empty((n_along, n_around, 4), dtype=np.float64)
        moments[..., 0] = 1.0
        moments[..., 1] = axial[:, None]
        moments[..., 2] = np.cos(theta)[None, :]
        moments[..., 3] = np.sin(theta)[None, :]
        if rows_around:
            moments = moments.transpose(1, 0, 2)
        per_cell = moments.reshape(rows * cols, 4)
        # The per-frame sums are linear in r = max(0, raw − floor): fold the gains and the fill
        # of the bad cells (p_t = Σ_s w_ts·p_s) into the weights, so the features need no cube.
        weights = per_cell * self._g[:, None].astype(np.float64)
        if self._fill is not None:
            weights[self._fill_sources] += (self._fill_weights.astype(np.float64) @ per_cell[self._fill_targets]) \
                * self._g[self._fill_sources, None]
        self._weights = np.ascontiguousarray(weights, dtype=np.float32)

    def pitch_attr(self) -> float | np.ndarray:
        """``cell_pitch_m`` as an HDF5 attribute: one number, or a float64 array [along, around]."""
        assert self.pitch is not None
        along, around = self.pitch
        return along if along == around else np.array(self.pitch)

    @property
    def shape(self) -> tuple[int, int]:
        """Sensor shape ``(rows, cols)``."""
        rows, cols = self.offset.shape
        return int(rows), int(cols)

    @property
    def area_unit(self) -> str:
        """Unit of ``contact_area``: m² with a known pitch, else cells."""
        return "m^2" if self.pitch else "cell"

    @property
    def length_unit(self) -> str:
        """Unit of ``cop_axial``: m with a known pitch, else cells."""
        return "m" if self.pitch else "cell"

    def with_options(self, *, noise_k: float | None = None, active_threshold: float | None = None) -> Calibration:
        """A copy with another noise-floor k or active threshold (None: keep this one's).

        Raises
        ------
        ParameterError
            ``noise_k`` below 0, or ``active_threshold`` outside ``0..cell_max``.
        """
        validate_params({"noise_k": [Interval(float, 0, None), None],
                         "active_threshold": [Interval(float, 0, self.cell_max), None]},
                        {"noise_k": noise_k, "active_threshold": active_threshold}, "calibration")
        k = self.noise_k if noise_k is None else float(noise_k)
        thr = self.active_threshold if active_threshold is None else float(active_threshold)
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

        Convenience for steps taking a ``calibration``: checks that ``signal`` is integer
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
        self.check_compatible(info.shape[1:], where, cell_max=sensor_attr(attrs, "cell_max", None, where),
                              wrap_axis=sensor_attr(attrs, "wrap_axis", None, where))
        cell_pitch(attrs.get("cell_pitch_m"), f"{reader.display_name}:/streams/{stream} attr cell_pitch_m")
        return where

    # ------------------------------------------------------------------ applying
    def apply_frames(self, raw: np.ndarray, *, where: str | None = None, start: int = 0,
                     out: np.ndarray | None = None, cells: bool = True) -> CalibratedFrames:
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
        cells : bool
            Compute the per-cell pressure. ``False`` computes the per-frame features only
            (the same values; about a third less arithmetic) and ``pressure`` is None; ``out``
            is then scratch space.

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
        sums = np.empty((T, 4), dtype=np.float32)  # Σp, Σp·axial position, Σp·cos θ, Σp·sin θ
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
        cells = cells or cell_power
        if cell_power:
            powered = np.empty((min(block, T), n), dtype=np.float32)
            power_sums = np.empty(T, dtype=np.float32)
            exponent = np.float32(self.force_coef[1])
        with _single_thread_blas():
            for a in range(0, T, block):
                b = min(T, a + block)
                blk = flat[a:b]
                self._check_range(blk, a + start, where, saturated[a:b])
                p = pressure[a:b]
                np.copyto(p, blk, casting="unsafe")
                p -= self._floor
                np.maximum(p, 0.0, out=p)
                np.matmul(p, self._weights, out=sums[a:b])
                if cells:
                    p *= self._g
                    if self._fill is not None:
                        p[:, self._fill_targets] = np.take(p, self._fill_sources, axis=1) @ self._fill_weights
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
            pressure=pressure.reshape(T, rows, cols) if cells else None,
            total=np.ascontiguousarray(total),
            force=(np.float32(self.force_coef[0]) * power_sums if cell_power else self.force_from_total(total)),
            active_cells=active_i,
            contact_area=(active_i * self._cell_area).astype(np.float32),
            cop_axial=cop_axial.astype(np.float32),
            cop_angle=cop_angle,
            saturated_cells=saturated,
        )

    def _check_range(self, blk: np.ndarray, first: int, where: str | None, saturated: np.ndarray) -> None:
        """Refuse raw values outside ``0..cell_max`` in a block; count the live cells at ``cell_max``."""
        top = blk.max()
        if top >= self.cell_max:
            fmax = blk.max(axis=1)
            if top > self.cell_max:
                frame = first + int(np.argmax(fmax > self.cell_max))
                raise DataError(
                    f"raw value {top} above cell_max {self.cell_max}",
                    f"{where}[{frame}]" if where else f"frame {frame}",
                    "wrong cell_max attr or a corrupt recording",
                )
            hit = fmax >= self.cell_max
            saturated[hit] = np.count_nonzero((blk[hit] >= self.cell_max) & self._live, axis=1)
        if blk.dtype.kind == "i" and blk.min() < 0:
            frame = first + int(np.argmax(blk.min(axis=1) < 0))
            raise DataError("raw value below 0", f"{where}[{frame}]" if where else f"frame {frame}")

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
            **({"cell_pitch_m": self.pitch_attr()} if self.pitch else {}),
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
        from ..io import write_tree_file

        write_tree_file(dest, CALIBRATION_GROUP, self.to_tree(), provenance=provenance, readers=list(readers))

    @classmethod
    def given(cls, value: Calibration | str | os.PathLike | None) -> Calibration | None:
        """A step's ``calibration`` parameter as a calibration: itself, read from its file, or None."""
        return value if value is None or isinstance(value, Calibration) else cls.load(value)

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
        from ..io import read_tree_file

        tree = read_tree_file(path, CALIBRATION_GROUP, "calibration file")
        return cls.from_tree(tree, f"{path}:/{CALIBRATION_GROUP}")

    @classmethod
    def from_log(cls, reader: Any, path: str = f"/{CALIBRATED_GROUP}/calibration") -> Calibration:
        """The calibration a log was calibrated with: the copy ``calibrate apply`` embeds.

        Parameters
        ----------
        reader : LogReader
            The open log (what is read is hashed for provenance).
        path : str
            The embedded copy.

        Raises
        ------
        DataError
            The log has no such group (it was not calibrated).
        ModelError
            The copy is incomplete or inconsistent.
        """
        if not reader.has(path):
            raise DataError("log has no calibration", f"{reader.display_name}:{path}",
                            "run robconf calibrate apply first, or give --calibration")
        group = reader.read_group(path)
        tree: dict[str, Any] = {**group.attrs, **group.datasets}
        for sub in ("force_model", "gain_fit"):  # the subgroups of to_tree()
            if reader.has(f"{path}/{sub}"):
                part = reader.read_group(f"{path}/{sub}")
                tree[sub] = {**part.attrs, **part.datasets}
        return cls.from_tree(tree, f"{reader.display_name}:{path}")

    @classmethod
    def from_tree(cls, tree: dict[str, Any], where: str) -> Calibration:
        """A calibration from the content of a ``/sensor_calibration`` group (:meth:`to_tree`).

        Raises
        ------
        ModelError
            Incomplete or inconsistent content.
        """
        for key in ("offset", "noise", "gain", "dead", "hot"):
            if key not in tree or not isinstance(tree[key], np.ndarray):
                raise ModelError(f"calibration has no {key} dataset", f"{where}/{key}",
                                 "re-run robconf calibrate fit")
            if tree[key].ndim != 2:
                raise ModelError(f"calibration {key} must be 2-D, got shape {tree[key].shape}", f"{where}/{key}")
        arrays = {k: tree[k] for k in ("offset", "noise", "gain")}
        for key, arr in arrays.items():
            if arr.dtype.kind not in "fiu" or not np.isfinite(arr).all():
                raise ModelError(f"calibration {key} holds non-finite values", f"{where}/{key}")
        fm: dict[str, Any] = tree["force_model"] if isinstance(tree.get("force_model"), dict) else {}
        model = str(fm.get("model", "none"))
        coef = np.asarray(fm.get("coefficients", [np.nan, np.nan]), dtype=np.float64).ravel()
        if model not in ("power", "linear", "cell-power", "none") or coef.shape != (2,):
            raise ModelError(f"bad force model {model!r} with coefficients {coef.tolist()}", f"{where}/force_model")
        if model != "none" and not np.isfinite(coef).all():
            raise ModelError("force model coefficients are not finite", f"{where}/force_model")
        wrap = sensor_attr(tree, "wrap_axis", 2, where, error=ModelError)
        # earlier calibration files wrote 0 for an unknown pitch; now it is left out
        pitch = tree.get("cell_pitch_m")
        pitch = None if pitch is None or (np.ndim(pitch) == 0 and pitch == 0) else cell_pitch(
            pitch, f"{where} attr cell_pitch_m", ModelError)
        info = {k: v for k, v in tree.items() if k not in (
            "offset", "noise", "gain", "dead", "hot", "rows", "cols", "cell_max", "wrap_axis", "cell_pitch_m",
            "noise_k", "active_threshold", "unit", "force_model")}
        info["force_fit"] = {k: v for k, v in fm.items() if k not in ("model", "coefficients")}
        try:
            return cls(
                offset=tree["offset"], noise=tree["noise"], gain=tree["gain"],
                dead=tree["dead"].astype(bool), hot=tree["hot"].astype(bool),
                cell_max=sensor_attr(tree, "cell_max", 127, where, error=ModelError),
                wrap_axis=None if wrap < 0 else wrap,
                cell_pitch_m=pitch, force_model=model, force_coef=coef,
                noise_k=float(tree.get("noise_k", 2.0)), active_threshold=float(tree.get("active_threshold", 25.0)),
                info=info,
            )
        except (TypeError, ValueError) as exc:
            raise ModelError(f"calibration file is inconsistent: {exc}", where) from exc

    def summary(self) -> dict[str, Any]:
        """What the calibration holds, for reports."""
        ff = self.info.get("force_fit", {}) or {}
        live = ~(self.dead | self.hot)
        return {
            "sensor_shape": list(self.shape),
            "dead_cells": [list(map(int, rc)) for rc in np.argwhere(self.dead)],
            "hot_cells": [list(map(int, rc)) for rc in np.argwhere(self.hot)],
            "gain_median": float(np.median(self.gain[live])) if live.any() else None,
            "force_model": self.force_model,
            "force_coefficients": {"a": float(self.force_coef[0]), "b": float(self.force_coef[1])},
            "r2": ff.get("r2"),
        }


# --------------------------------------------------------------------------- the raw signal
def _raw_signal_info(reader: Any, signal: str, hint: str) -> tuple[Any, str]:
    """The raw grip signal's info and place, or a DataError unless it is integer (T, rows, cols) counts."""
    info = reader.signal_info(signal)
    where = f"{reader.display_name}:{info.data_path}"
    if len(info.shape) != 3 or info.index:
        raise DataError(f"raw grip signal must be (T, rows, cols), got shape {info.shape}", where)
    if info.dtype.kind not in "iu":
        raise DataError(f"raw grip signal must be integer counts, got dtype {info.dtype}", where, hint)
    return info, where


#: Sensor attributes and their allowed range: full scale ≥ 1, wrap axis 1, 2 or -1 (none).
_SENSOR_ATTRS = {"cell_max": (1, None), "wrap_axis": (-1, 2)}


def sensor_attr(attrs: dict[str, Any], key: str, default: Any, where: str | None, *,
                error: type[DataError] = DataError) -> Any:
    """A grip stream's (or calibration's) ``cell_max`` or ``wrap_axis`` attribute as an int.

    Raises
    ------
    DataError (or ``error``)
        Not an integer, or out of range (``cell_max`` < 1, ``wrap_axis`` not -1, 1 or 2).
    """
    value = attrs.get(key, default)
    if value is None or value is default:
        return value
    lo, hi = _SENSOR_ATTRS[key]
    ok = isinstance(value, (int, np.integer)) or (isinstance(value, (float, np.floating)) and float(value).is_integer())
    if not ok or int(value) < lo or (hi is not None and int(value) > hi) or (key == "wrap_axis" and int(value) == 0):
        allowed = "an integer ≥ 1 (the sensor's full scale)" if key == "cell_max" else \
            "1 (rows wrap), 2 (columns wrap) or -1 (no wrap)"
        shown = repr(value[:40]) if isinstance(value, str) else str(value)[:40]
        raise error(f"attr {key} must be {allowed}, got {shown}", where)
    return int(value)
