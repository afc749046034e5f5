"""Applying a calibration to a log (SPEC §2): the ``calibrate-apply`` step.

Per cell ``p = max(0, raw − offset − k·noise)·gain`` (k default 2), dead and hot cells filled
from their live neighbours (the wrap axis wraps), and per frame ``total``, ``force``,
``active_cells`` (raw > 25), ``contact_area``, ``cop_axial``, ``cop_angle`` and
``saturated_cells``, written to ``/calibrated/grip``.

The step streams: :meth:`ApplyCalibration.compute` only checks the calibration against the
log; the result keeps the log and calibrates it chunk by chunk inside
:meth:`CalibratedGrip.write`, so memory stays flat in the log's length.

>>> import robconf
>>> cal = robconf.Calibration.load("cal.h5")                       # doctest: +SKIP
>>> res = robconf.apply_calibration(robconf.read_log("raw.h5"), cal)  # doctest: +SKIP
>>> robconf.read_log("raw.h5").with_results(res).save("calibrated.h5")  # doctest: +SKIP
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING, Any, ClassVar, cast

import numpy as np

from .._params import Interval, Options, recorded
from ..base import Group, Result, Step
from ..exceptions import ParameterError
from .cells import CalibratedFrames
from .model import CALIBRATED_GROUP, CALIBRATED_UNIT, RAW_SIGNAL, Calibration

if TYPE_CHECKING:  # pragma: no cover
    import pandas

    from ..io import LogReader, ResultWriter
    from ..log import Log

__all__ = ["PRESSURE_COMPRESSION", "ApplyCalibration", "CalibratedGrip", "apply_calibration"]

#: Raw bytes read per chunk when applying a calibration to a log (the float32 output is 4x).
_APPLY_CHUNK_BYTES = 8 * 1024 * 1024
#: ``compression`` choices for the calibrated ``pressure`` and the HDF5 filter of each (an
#: int is gzip, deflate, at that level: readable by any HDF5 tool, MATLAB included; lzf is
#: h5py's own filter, faster but readable only where the lzf plugin is installed).
PRESSURE_COMPRESSION: dict[str | None, Any] = {None: None, "none": None, "gzip": 1, "lzf": "lzf"}
#: The per-frame features, in the order written.
_FEATURES = ("total", "force", "active_cells", "contact_area", "cop_axial", "cop_angle", "saturated_cells")


class ApplyCalibration(Step):
    """Apply a grip-sensor calibration to a log, writing ``/calibrated/grip`` (streamed).

    Parameters
    ----------
    calibration : Calibration or path
        The calibration, or its file (``robconf calibrate fit``).
    noise_k : float, optional
        k of the noise floor ``k·noise`` (≥ 0); default the calibration's own.
    active_threshold : float, optional
        Raw value above which a cell is active, ``0..cell_max``; default the calibration's own.
    signal : str
        The raw grip signal (integer counts).
    pressure : bool
        Also write the per-cell calibrated ``pressure`` (T, rows, cols) float32 (4x the raw
        data); ``False`` writes the per-frame features only, for very long logs.
    compression : {None, "none", "gzip", "lzf"}
        HDF5 filter of the ``pressure`` (see :data:`PRESSURE_COMPRESSION`); the values read
        back are the same. ``None`` (as ``"none"``) is the fastest where the disk keeps up.
    chunk : int, optional
        Frames per chunk (default: about 8 MB of raw data).
    progress : callable, optional
        ``progress(frames_done, frames)`` as the chunks are written.
    """

    name = "calibrate-apply"
    group = CALIBRATED_GROUP
    _parameter_constraints: ClassVar[dict[str, list[Any]]] = {
        "calibration": [Calibration, "path"],
        "noise_k": [Interval(float, 0, None), None],
        "active_threshold": [Interval(float, 0, None), None],
        "signal": ["string"],
        "pressure": ["boolean"],
        "compression": [Options(*(c for c in PRESSURE_COMPRESSION if c is not None)), None],
        "chunk": [Interval(int, 1, None), None],
        "progress": [Callable, None],
    }

    def __init__(
        self,
        calibration: Calibration | str | os.PathLike | None = None,
        *,
        noise_k: float | None = None,
        active_threshold: float | None = None,
        signal: str = RAW_SIGNAL,
        pressure: bool = True,
        compression: str | None = None,
        chunk: int | None = None,
        progress: Callable[[int, int], None] | None = None,
    ):
        self.calibration = calibration
        self.noise_k = noise_k
        self.active_threshold = active_threshold
        self.signal = signal
        self.pressure = pressure
        self.compression = compression
        self.chunk = chunk
        self.progress = progress

    def _check(self) -> None:
        if not self.pressure and self.compression not in (None, "none"):
            raise ParameterError("compression", "None when the pressure is not written (pressure=False)",
                                 self.compression, self.name)

    def _compute(self, log: Log) -> CalibratedGrip:
        cal = Calibration.given(self.calibration)
        assert cal is not None  # a required parameter, checked
        cal = cal.with_options(noise_k=self.noise_k, active_threshold=self.active_threshold)
        reader = log.reader
        where = cal.check_log(reader, self.signal)
        parameters = {
            "calibration": recorded(self.calibration),
            "signal": self.signal, "noise_k": cal.noise_k, "active_threshold": cal.active_threshold,
            "pressure": bool(self.pressure), "compression": self.compression or "none",
        }
        return CalibratedGrip(reader, cal, where, signal=self.signal, pressure=bool(self.pressure),
                              compression=self.compression, chunk=self.chunk, progress=self.progress,
                              parameters=parameters)


class CalibratedGrip(Result):
    """The ``/calibrated/grip`` of a log, computed chunk by chunk when written or asked for.

    It keeps the (open) log it was computed on; :meth:`write` streams, :meth:`groups` and
    :meth:`to_frame` hold the whole result in memory (for logs that fit).
    """

    group = CALIBRATED_GROUP

    def __init__(self, reader: LogReader, calibration: Calibration, where: str, *, signal: str, pressure: bool,
                 compression: str | None, chunk: int | None, progress: Callable[[int, int], None] | None,
                 parameters: dict[str, Any]):
        self.reader = reader
        self.calibration = calibration
        self.where = where
        self.signal = signal
        self.pressure = pressure
        self.compression = compression
        self.progress = progress
        self.parameters = parameters
        info = reader.signal_info(signal)
        rows, cols = calibration.shape
        self.frames = info.length
        self.chunk = chunk or max(1, _APPLY_CHUNK_BYTES // max(1, rows * cols * info.dtype.itemsize))
        self._stats: dict[str, Any] | None = None

    # ------------------------------------------------------------------ the chunks
    def _chunks(self, reuse: bool) -> Iterator[tuple[np.ndarray, CalibratedFrames]]:
        """``(time, frames)`` per chunk; with ``reuse`` the pressure is one buffer, overwritten."""
        rows, cols = self.calibration.shape
        buffer = np.empty((min(self.chunk, self.frames), rows, cols), dtype=np.float32) if reuse else None
        done = saturated = max_saturated = empty = 0
        total_max, fmax = 0.0, -np.inf
        for t, raw in self.reader.iter_signal(self.signal, chunk=self.chunk):
            out = buffer[: len(raw)] if buffer is not None else None
            fr = self.calibration.apply_frames(raw, where=self.where, start=done, out=out)
            done += len(fr)
            saturated += int(np.count_nonzero(fr.saturated_cells))
            max_saturated = max(max_saturated, int(fr.saturated_cells.max(initial=0)))
            empty += int(np.count_nonzero(fr.total <= 0))
            total_max = max(total_max, float(fr.total.max(initial=0.0)))
            if self.calibration.force_model != "none" and len(fr):
                fmax = max(fmax, float(np.nanmax(fr.force)))
            yield t, fr
            if self.progress:
                self.progress(done, self.frames)
        self._stats = {"frames": done, "saturated_frames": saturated, "max_saturated": max_saturated,
                       "empty_frames": empty, "force_max": fmax if np.isfinite(fmax) else float("nan"),
                       "total_max": total_max, "sensor_shape": list(self.calibration.shape)}

    def _units(self) -> dict[str, str]:
        cal = self.calibration
        return {"time": "s", "total": CALIBRATED_UNIT, "force": "N", "active_cells": "cell",
                "contact_area": cal.area_unit, "cop_axial": cal.length_unit, "cop_angle": "rad",
                "saturated_cells": "cell", "pressure": CALIBRATED_UNIT}

    def _attrs(self) -> dict[str, Any]:
        cal = self.calibration
        return {
            "source_signal": self.signal,
            "force_model": cal.force_model,
            "force_coefficients": [float(c) for c in cal.force_coef],
            "noise_k": cal.noise_k,
            "active_threshold": cal.active_threshold,
            "dead_cells": int(cal.dead.sum()),
            "hot_cells": int(cal.hot.sum()),
            "wrap_axis": -1 if cal.wrap_axis is None else cal.wrap_axis,
            "cell_pitch_m": cal.cell_pitch_m or 0.0,
            "cop_angle_zero": "column j spans 2*pi*j/cols..2*pi*(j+1)/cols; the wrap seam is at 0 rad",
            "sensor_shape": list(cal.shape),
            "pressure_written": int(bool(self.pressure)),
        }

    # ------------------------------------------------------------------ Result
    def write(self, writer: ResultWriter) -> None:
        """Calibrate and append chunk by chunk (memory of one chunk, whatever the log's length)."""
        base = self.group
        units = self._units()
        dtypes = {"time": "float64", "total": "float32", "force": "float32", "active_cells": "int32",
                  "contact_area": "float32", "cop_axial": "float32", "cop_angle": "float32", "saturated_cells": "int32"}
        ap = {key: writer.appender(f"{base}/{key}", dtype, unit=units[key]) for key, dtype in dtypes.items()}
        if self.pressure:
            # The appender's 1 MB chunks (256 frames of 32x32) fit HDF5's default chunk
            # cache, so reading a few frames of a compressed file inflates one chunk once;
            # 4 MB chunks wrote no faster (bench/bench_calibrate.py).
            ap["pressure"] = writer.appender(f"{base}/pressure", "float32", self.calibration.shape,
                                             unit=units["pressure"],
                                             compression=PRESSURE_COMPRESSION[self.compression])
        for t, fr in self._chunks(reuse=True):
            ap["time"].append(t)
            for key, appender in ap.items():
                if key != "time":
                    appender.append(getattr(fr, key))
        writer.set_attrs(base, self._attrs())

    def _collect(self, pressure: bool) -> dict[str, np.ndarray]:
        keys = ("time", *_FEATURES) + (("pressure",) if pressure else ())
        parts: dict[str, list[np.ndarray]] = {key: [] for key in keys}
        for t, fr in self._chunks(reuse=False):
            parts["time"].append(t)
            for key in keys[1:]:
                parts[key].append(getattr(fr, key))
        return {key: np.concatenate(v) for key, v in parts.items() if v}

    def groups(self) -> dict[str, Group]:
        """The whole ``/calibrated/grip`` in memory (the per-cell pressure too when asked for)."""
        datasets = self._collect(self.pressure)
        return {self.group: Group(datasets, self._attrs(), {k: u for k, u in self._units().items() if k in datasets})}

    def summary(self) -> dict[str, Any]:
        """Frames, saturated and empty frames, peak total and force, sensor shape."""
        if self._stats is None:  # not written yet: one pass over the log for the numbers
            for _ in self._chunks(reuse=True):
                pass
        assert self._stats is not None
        return dict(self._stats)

    def to_frame(self) -> pandas.DataFrame:
        """The per-frame features (not the per-cell pressure), one row per frame."""
        import pandas as pd

        return pd.DataFrame(self._collect(pressure=False))

    def plot(self, **kwargs: Any) -> tuple[Any, Any]:
        """The per-frame features over time: force (the total without a force model), active
        cells, and the centre of pressure around the bar.

        Returns
        -------
        fig, axes
            Three panels; their lines have gid ``force`` (or ``total``), ``active_cells`` and
            ``cop_angle``.
        """
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        data = self._collect(pressure=False)
        units = self._units()
        first = "force" if self.calibration.force_model != "none" else "total"
        fig, axes = plt.subplots(3, 1, figsize=(11, 6.5), sharex=True, layout="constrained")
        for ax, key, style in zip(axes, (first, "active_cells", "cop_angle"), ("-", "-", ".")):
            ax.plot(data["time"], data[key], style, ms=1.5, lw=0.9, color="#08519c", gid=key)
            ax.set_ylabel(f"{key} ({units[key]})")
            ax.grid(True, alpha=0.3)
        axes[2].set_ylim(0.0, 2.0 * np.pi)
        axes[-1].set_xlabel("time (s)")
        fig.suptitle(f"calibrated grip ({self.signal})")
        return fig, list(axes)


    def save_figures(self, path: str | os.PathLike) -> list[str]:
        """:meth:`plot` into ``path``; the pressure unrolled around the bar at the peak frame of
        each established grasp (thesis Fig 3.3b/3.6) into ``FIG-map.EXT``; total pressure and
        active cells with the grasps (Fig 3.7) into ``FIG-grip.EXT``."""
        from ..grasp import GraspDetector
        from ..plotting import save_figure, sibling_figure
        from ..plotting.grip import peak_frames, plot_grip_activity, plot_pressure_map

        save_figure(self.plot()[0], path)
        data = self._collect(pressure=False)
        found = GraspDetector(active_threshold=self.calibration.active_threshold).detect(
            data["time"], data["total"], data["active_cells"])
        spans = list(zip(np.asarray(found.spans["start"], float), np.asarray(found.spans["end"], float)))
        picks, labels = peak_frames(data["time"], data["total"], spans)
        frames, start = [], 0
        for t, fr in self._chunks(reuse=True):  # copy out only the frames drawn
            frames += [fr.pressure[i - start].copy() for i in picks if start <= i < start + len(t)]
            start += len(t)
        unit = self._units().get("pressure")
        maps, grip = sibling_figure(path, "map"), sibling_figure(path, "grip")
        save_figure(plot_pressure_map(frames, labels, unit=unit, title=f"{self.where}: pressure")[0], maps)
        save_figure(plot_grip_activity(data["time"], data["total"], data["active_cells"], spans,
                                       unit=self._units().get("total"))[0], grip)
        return [str(path), str(maps), str(grip)]


def apply_calibration(log: Log | str | os.PathLike, calibration: Calibration | str | os.PathLike, *,
                      verbose: Any = None, **params: Any) -> CalibratedGrip:
    """``ApplyCalibration(calibration, **params).compute(log)``: the ``calibrate-apply`` step.

    Save the result with ``log.with_results(result).save(path)`` or
    :func:`robconf.run_step` (both stream, chunk by chunk).
    """
    return cast(CalibratedGrip, ApplyCalibration(calibration, **params).compute(log, verbose=verbose))
