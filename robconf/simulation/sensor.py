"""A physical model of the thru-mode matrix array grip sensor (TMMAS, thesis ch. 3.1).

The sensor is a grid of ``rows`` cells along the handlebar by ``cols`` cells around its
circumference (the columns wrap: column 0 and column ``cols - 1`` are neighbours). Each cell
turns the true pressure on it into an integer count through a chain that calibration has
to undo (docs/method.md §2):

``counts = clip(round(offset + sensitivity · full_scale · (p / p_ref) ** exponent + noise), 0, cell_max)``

with per-cell ``offset`` (counts at rest), uneven ``sensitivity`` (lognormal, about 15 %),
Gaussian ``noise`` of a per-cell SD, a non-linear (power-law, concave) pressure response and
hard clipping at ``cell_max`` (127). A few cells are *dead* (they never respond to pressure:
they read their offset plus noise) and a few are *hot* (stuck high, above half scale).

Typical use by a scenario::

    sensor = SensorModel(seed=7)                        # one physical sensor
    raw = sensor.raw_counts(pressure_kpa, rng)          # (T, rows, cols) uint8
    stream = sensor.grip_stream(time, raw)              # robconf.logdata.Stream "grip"
    truth = {"sensor": sensor.truth()}                  # written under /truth/sensor
    force = sensor.true_force(pressure_kpa)             # (T,) N, the physical load

The same ``seed`` always gives the same sensor, so a zero, an equilibration and a load
recording and any grasp log made with the same ``sensor_seed`` share one physical sensor
and a calibration fitted on the first three applies to the last.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..calibration.model import cell_pitch
from ..exceptions import UsageError
from ..logdata import Stream

__all__ = ["SensorModel", "DEFAULT_ROWS", "DEFAULT_COLS", "CELL_MAX", "CELL_PITCH_M"]

#: Cells along the bar (axis 1 of the (T, rows, cols) array).
DEFAULT_ROWS = 32
#: Cells around the circumference (axis 2, the wrap axis).
DEFAULT_COLS = 32
#: Largest raw value of a cell (the thesis's sensor: 0 <= P <= 127).
CELL_MAX = 127
#: Centre-to-centre distance of the cells, metres (a 40 mm bar: 125.7 mm / 32 columns).
CELL_PITCH_M = 0.004


class SensorModel:
    """One physical grip sensor, its per-cell imperfections drawn from ``seed``.

    Parameters
    ----------
    seed : int
        Seed of the sensor's imperfections (offsets, sensitivities, noise SDs, dead and
        hot cells). Same seed and parameters, same sensor.
    rows, cols : int
        Grid size: ``rows`` along the bar, ``cols`` around it (the wrap axis, axis 2).
    cell_max : int
        Clipping ceiling of the counts.
    cell_pitch_m : float or (float, float)
        Cell pitch in metres: one number (square cells) or a pair [along the bar, around it]
        (oblong cells); a cell's area is their product. Default :data:`CELL_PITCH_M`.
    offset_mean, offset_sd : float
        Resting counts of a live cell, normal, clipped to ``[0, 20]``.
    gain_sd : float
        SD of ``log(sensitivity)`` (lognormal, median 1): 0.15 is about 15 % unevenness.
    noise_min, noise_max : float
        Per-cell noise SD in counts, uniform in this range.
    n_dead, n_hot : int
        Number of dead cells (never respond) and hot cells (stuck above half scale).
    full_scale_counts : float
        Counts above offset of a cell of sensitivity 1 at pressure ``reference_kpa``.
    reference_kpa : float
        Reference pressure of the response curve, kPa.
    exponent : float
        Exponent of the power-law response (< 1: the concave response of resistive sensors).

    Attributes
    ----------
    offset : ndarray, float32 (rows, cols)
        Resting counts of each cell (hot cells: their stuck level).
    sensitivity : ndarray, float32 (rows, cols)
        Relative response of each cell (0 for dead and hot cells).
    noise_sd : ndarray, float32 (rows, cols)
        Per-cell noise SD in counts.
    dead, hot : ndarray, bool (rows, cols)
        Cells that never respond, and cells stuck high.
    """

    def __init__(
        self,
        seed: int = 0,
        *,
        rows: int = DEFAULT_ROWS,
        cols: int = DEFAULT_COLS,
        cell_max: int = CELL_MAX,
        cell_pitch_m: float | tuple[float, float] | None = None,
        offset_mean: float = 4.0,
        offset_sd: float = 1.5,
        gain_sd: float = 0.15,
        noise_min: float = 0.4,
        noise_max: float = 1.2,
        n_dead: int = 3,
        n_hot: int = 2,
        full_scale_counts: float = 100.0,
        reference_kpa: float = 50.0,
        exponent: float = 0.75,
    ):
        if rows < 1 or cols < 3:
            raise ValueError(f"sensor needs rows >= 1 and cols >= 3, got {rows} x {cols}")
        if n_dead + n_hot > rows * cols // 4:
            raise ValueError(f"too many dead/hot cells ({n_dead} + {n_hot}) for a {rows} x {cols} sensor")
        self.seed = int(seed)
        self.rows = int(rows)
        self.cols = int(cols)
        self.cell_max = int(cell_max)
        pitch = cell_pitch(CELL_PITCH_M if cell_pitch_m is None else cell_pitch_m, "sensor cell_pitch_m", UsageError)
        assert pitch is not None  # given a value, cell_pitch returns a pair or raises
        #: ``(along, around)`` in m
        self.pitch = pitch
        #: as given: one number for square cells, else the pair
        self.cell_pitch_m: float | tuple[float, float] = pitch[0] if pitch[0] == pitch[1] else pitch
        self.offset_mean = float(offset_mean)
        self.offset_sd = float(offset_sd)
        self.gain_sd = float(gain_sd)
        self.noise_min = float(noise_min)
        self.noise_max = float(noise_max)
        self.n_dead = int(n_dead)
        self.n_hot = int(n_hot)
        self.full_scale_counts = float(full_scale_counts)
        self.reference_kpa = float(reference_kpa)
        self.exponent = float(exponent)
        self._sample()

    def _sample(self) -> None:
        rng = np.random.default_rng([self.seed, 0x5E4502])
        shape = (self.rows, self.cols)
        self.offset = np.clip(rng.normal(self.offset_mean, self.offset_sd, shape), 0.0, 20.0).astype(np.float32)
        self.sensitivity = np.exp(rng.normal(0.0, self.gain_sd, shape)).astype(np.float32)
        self.noise_sd = rng.uniform(self.noise_min, self.noise_max, shape).astype(np.float32)
        picks = rng.choice(self.rows * self.cols, size=self.n_dead + self.n_hot, replace=False)
        self.dead = np.zeros(shape, dtype=bool)
        self.hot = np.zeros(shape, dtype=bool)
        self.dead.flat[picks[: self.n_dead]] = True
        self.hot.flat[picks[self.n_dead:]] = True
        # A stuck-high cell sits between 75 % and 95 % of full scale, whatever the load.
        self.offset[self.hot] = rng.uniform(0.75, 0.95, self.n_hot).astype(np.float32) * self.cell_max
        self.sensitivity[self.dead | self.hot] = 0.0

    # ------------------------------------------------------------------ geometry
    @property
    def shape(self) -> tuple[int, int]:
        """``(rows, cols)``."""
        return (self.rows, self.cols)

    @property
    def cell_area_m2(self) -> float:
        """Area of one cell in m²."""
        return self.pitch[0] * self.pitch[1]

    # ------------------------------------------------------------------ physics
    def response(self, pressure_kpa: np.ndarray) -> np.ndarray:
        """Noise-free counts above offset of a cell of sensitivity 1 at ``pressure_kpa``.

        Parameters
        ----------
        pressure_kpa : ndarray (..., rows, cols)
            Pressure on each cell, kPa.

        Returns
        -------
        ndarray
            Counts, same shape.
        """
        p = np.maximum(np.asarray(pressure_kpa, dtype=np.float32), 0.0)
        return (self.full_scale_counts * (p / self.reference_kpa) ** self.exponent).astype(np.float32)

    def expected_counts(self, pressure_kpa: np.ndarray) -> np.ndarray:
        """Noise-free, unclipped counts of every cell, float32 (..., rows, cols).

        Parameters
        ----------
        pressure_kpa : ndarray (..., rows, cols)
            Pressure on each cell, kPa.

        Returns
        -------
        ndarray of float32
            Counts, same shape.
        """
        return self.offset + self.sensitivity * self.response(pressure_kpa)

    def raw_counts(self, pressure_kpa: np.ndarray, rng: np.random.Generator | None = None) -> np.ndarray:
        """What the sensor reads for a true pressure field.

        Parameters
        ----------
        pressure_kpa : array_like, (T, rows, cols) or (rows, cols)
            True pressure on each cell in kPa (negative values count as 0).
        rng : numpy.random.Generator, optional
            Source of the per-frame noise (``default_rng(seed)`` of the recording); a fresh
            unseeded generator when omitted.

        Returns
        -------
        ndarray, uint8, same shape
            Integer counts in ``0..cell_max``.
        """
        p = np.asarray(pressure_kpa, dtype=np.float32)
        if p.shape[-2:] != self.shape:
            raise ValueError(f"pressure field has cell shape {p.shape[-2:]}, sensor is {self.shape}")
        rng = rng if rng is not None else np.random.default_rng()
        counts = self.expected_counts(p)
        counts += rng.standard_normal(p.shape, dtype=np.float32) * self.noise_sd
        np.rint(counts, out=counts)
        np.clip(counts, 0, self.cell_max, out=counts)
        return counts.astype(np.uint8 if self.cell_max <= 255 else np.int16)

    def true_force(self, pressure_kpa: np.ndarray) -> np.ndarray:
        """Total normal force on the sensor in N: Σ p · cell area, per frame (T,).

        Parameters
        ----------
        pressure_kpa : ndarray (T, rows, cols)
            Pressure on each cell, kPa.

        Returns
        -------
        ndarray (T,)
            Force, N.
        """
        p = np.maximum(np.asarray(pressure_kpa, dtype=np.float64), 0.0)
        return p.sum(axis=(-2, -1)) * 1000.0 * self.cell_area_m2

    def pressure_for_counts(self, counts_above_offset: float) -> float:
        """The pressure (kPa) at which a cell of sensitivity 1 reads ``counts_above_offset``.

        Parameters
        ----------
        counts_above_offset : float
            The reading above the cell's offset.

        Returns
        -------
        float
            Pressure, kPa.
        """
        return float(self.reference_kpa * (counts_above_offset / self.full_scale_counts) ** (1.0 / self.exponent))

    # ------------------------------------------------------------------ calibration truth
    def expected_gain(self) -> np.ndarray:
        """The equalisation gain a perfect calibration finds, float32 (rows, cols).

        ``median(sensitivity of live cells) / sensitivity``: every live cell then reads what
        the median cell reads. Dead and hot cells get NaN (they have no gain).

        Returns
        -------
        ndarray of float32 (rows, cols)
            The gains.
        """
        live = ~(self.dead | self.hot)
        gain = np.full(self.shape, np.nan, dtype=np.float32)
        gain[live] = np.median(self.sensitivity[live]) / self.sensitivity[live]
        return gain

    def truth(self) -> dict[str, Any]:
        """Ground truth of the sensor for ``/truth`` (arrays become datasets, the rest attrs).

        Keys: ``offset``, ``noise``, ``sensitivity``, ``gain`` (see :meth:`expected_gain`),
        ``dead``, ``hot`` (uint8 masks), and the response parameters ``response_model``
        (``"power"``), ``full_scale_counts``, ``reference_kpa``, ``exponent``, plus
        ``sensor_seed``, ``cell_max``, ``cell_pitch_m``, ``rows``, ``cols``.

        Returns
        -------
        dict
            The truth, as listed.
        """
        return {
            "offset": self.offset.copy(),
            "noise": self.noise_sd.copy(),
            "sensitivity": self.sensitivity.copy(),
            "gain": self.expected_gain(),
            "dead": self.dead.astype(np.uint8),
            "hot": self.hot.astype(np.uint8),
            "response_model": "power",
            "response": "counts = offset + sensitivity * full_scale_counts * (p_kPa / reference_kpa) ** exponent",
            "full_scale_counts": self.full_scale_counts,
            "reference_kpa": self.reference_kpa,
            "exponent": self.exponent,
            "sensor_seed": self.seed,
            "cell_max": self.cell_max,
            "cell_pitch_m": self._pitch_attr(),
            "rows": self.rows,
            "cols": self.cols,
        }

    # ------------------------------------------------------------------ log pieces
    def _pitch_attr(self) -> float | np.ndarray:
        """``cell_pitch_m`` for an attribute: one number, or an array [along, around]."""
        return self.cell_pitch_m if isinstance(self.cell_pitch_m, float) else np.array(self.pitch)

    def stream_attrs(self) -> dict[str, Any]:
        """Group attributes of a grip stream recorded with this sensor (docs/method.md §1).

        Returns
        -------
        dict
            ``cell_max``, ``wrap_axis`` and ``cell_pitch_m``.
        """
        return {
            "cell_max": self.cell_max,
            "wrap_axis": 2,
            "cell_pitch_m": self._pitch_attr(),
            "sensor": "thru-mode matrix array (simulated)",
            "sensor_seed": self.seed,
        }

    def grip_stream(self, time: np.ndarray, raw: np.ndarray, extra_signals: dict[str, np.ndarray] | None = None,
                    extra_units: dict[str, str] | None = None) -> Stream:
        """The ``grip`` stream of a log: ``pressure`` raw counts (unit ``count``) at ``time``.

        Parameters
        ----------
        time : ndarray (T,)
            Frame times in seconds, strictly increasing.
        raw : ndarray (T, rows, cols)
            Counts from :meth:`raw_counts`.
        extra_signals, extra_units : dict, optional
            More signals of the same stream (e.g. ``orientation`` labels) and their units.

        Returns
        -------
        Stream
            The stream, with its attributes (:meth:`stream_attrs`).
        """
        raw = np.asarray(raw)
        if raw.shape[1:] != self.shape or len(raw) != len(time):
            raise ValueError(f"raw has shape {raw.shape}, expected ({len(time)}, {self.rows}, {self.cols})")
        signals = {"pressure": raw}
        signals.update(extra_signals or {})
        units = {"pressure": "count"}
        units.update(extra_units or {})
        return Stream(time=np.asarray(time, dtype=np.float64), signals=signals, units=units, attrs=self.stream_attrs())
