"""Applying a calibration to a log (docs/method.md §2): the ``calibrate-apply`` step.

Per cell ``p = max(0, raw − offset − k·noise)·gain`` (k default 2), dead and hot cells filled
from their live neighbours (the wrap axis wraps), and per frame ``total``, ``force``,
``active_cells`` (raw > 25), ``contact_area``, ``cop_axial``, ``cop_angle`` and
``saturated_cells``, written to ``/calibrated/grip`` with a copy of the calibration used (subgroup
``calibration``); the per-cell cube ``pressure`` only when asked for (``pressure="float32"`` or
``"float16"``): any step recomputes it from the raw counts and that copy
(:func:`robconf.calibration.calibrated_chunks`).

The step streams: :meth:`ApplyCalibration.compute` only checks the calibration against the
log; the result keeps the log and calibrates it chunk by chunk inside
:meth:`CalibratedGrip.write`, so memory stays flat in the log's length. A reader thread reads
and hashes the next chunks while the current one is calibrated (a bounded queue of
:data:`_READ_AHEAD` chunks), and the arithmetic runs in place in one reused float32 buffer.

>>> import robconf
>>> cal = robconf.Calibration.load("cal.h5")                       # doctest: +SKIP
>>> res = robconf.apply_calibration(robconf.read_log("raw.h5"), cal)  # doctest: +SKIP
>>> robconf.read_log("raw.h5").with_results(res).save("calibrated.h5")  # doctest: +SKIP
"""

from __future__ import annotations

import os
import queue
import threading
from collections.abc import Callable, Iterable, Iterator
from typing import TYPE_CHECKING, Any, ClassVar, cast

import numpy as np

from .._params import Interval, Options, recorded
from ..base import Group, Result, Step
from ..exceptions import DataError, ParameterError
from .cells import CalibratedFrames
from .model import CALIBRATED_GROUP, CALIBRATED_UNIT, RAW_SIGNAL, Calibration

if TYPE_CHECKING:  # pragma: no cover
    import pandas

    from ..io import LogReader, ResultWriter
    from ..log import Log

__all__ = ["PRESSURE_COMPRESSION", "PRESSURE_DTYPES", "ApplyCalibration", "CalibratedGrip", "apply_calibration",
           "calibrated_chunks", "read_ahead"]

#: Raw bytes read per chunk when applying a calibration to a log (the float32 output is 4x).
_APPLY_CHUNK_BYTES = 8 * 1024 * 1024
#: ``compression`` choices for the calibrated ``pressure`` and the HDF5 filter of each (an
#: int is gzip, deflate, at that level: readable by any HDF5 tool, MATLAB included; lzf is
#: h5py's own filter, faster but readable only where the lzf plugin is installed).
PRESSURE_COMPRESSION: dict[str | None, Any] = {None: None, "none": None, "gzip": 1, "lzf": "lzf"}
#: ``pressure`` choices: the dtype of the stored cube (float16 halves it, at 3 significant digits).
PRESSURE_DTYPES = ("float32", "float16")
#: Chunks read ahead of the one being calibrated.
_READ_AHEAD = 2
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
    pressure : {None, "float32", "float16"}
        Also store the per-cell calibrated cube ``pressure`` (T, rows, cols) in this dtype
        (float32 is 4x the raw counts, float16 2x and rounded to float16); ``None`` (default)
        writes the per-frame features and the calibration only, from which any step
        recomputes the cube.
    compression : {None, "none", "gzip", "lzf"}
        HDF5 filter of the stored ``pressure`` (see :data:`PRESSURE_COMPRESSION`); the values
        read back are the same. ``None`` (as ``"none"``) is the fastest where the disk keeps up.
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
        "pressure": [Options(*PRESSURE_DTYPES), None],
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
        pressure: str | None = None,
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
        if self.pressure is None and self.compression not in (None, "none"):
            raise ParameterError("compression", "None when the pressure cube is not stored (pressure=None)",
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
            "pressure": self.pressure or "none", "compression": self.compression or "none",
        }
        return CalibratedGrip(reader, cal, where, signal=self.signal, pressure=self.pressure,
                              compression=self.compression, chunk=self.chunk, progress=self.progress,
                              parameters=parameters)


class CalibratedGrip(Result):
    """The ``/calibrated/grip`` of a log, computed chunk by chunk when written or asked for.

    It keeps the (open) log it was computed on; :meth:`write` streams, :meth:`groups` and
    :meth:`to_frame` hold the whole result in memory (for logs that fit).
    """

    group = CALIBRATED_GROUP

    def __init__(self, reader: LogReader, calibration: Calibration, where: str, *, signal: str, pressure: str | None,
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
        self.frames = info.length
        self.chunk = chunk or _default_chunk(info)
        self._stats: dict[str, Any] | None = None
        #: everything computed, per cell too, once the log it streams from is closed (:meth:`_detach`)
        self._memory: dict[str, np.ndarray] | None = None

    # ------------------------------------------------------------------ the chunks
    def _chunks(self, reuse: bool, cells: bool) -> Iterator[tuple[np.ndarray, CalibratedFrames]]:
        """``(time, frames)`` per chunk, read ahead in a thread; with ``reuse`` the pressure is
        one buffer, overwritten; without ``cells`` the per-frame features only."""
        rows, cols = self.calibration.shape
        buffer = np.empty((min(self.chunk, self.frames), rows, cols), dtype=np.float32) if reuse else None
        done = saturated = max_saturated = empty = 0
        total_max, fmax = 0.0, -np.inf
        for t, raw in read_ahead(self.reader.iter_signal(self.signal, chunk=self.chunk)):
            out = buffer[: len(raw)] if buffer is not None else None
            fr = self.calibration.apply_frames(raw, where=self.where, start=done, out=out, cells=cells)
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
                       "total_max": total_max, "sensor_shape": list(self.calibration.shape),
                       "pressure": self.pressure}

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
            **({"cell_pitch_m": cal.pitch_attr()} if cal.pitch else {}),
            "cop_angle_zero": "cell j of the n around the bar spans 2*pi*j/n..2*pi*(j+1)/n; the wrap seam is at 0 rad",
            "sensor_shape": list(cal.shape),
            "pressure_dtype": self.pressure or "none",
        }

    # ------------------------------------------------------------------ Result
    def _detach(self) -> None:
        """The log closes: compute every frame (per-cell pressure too, float32) into memory."""
        keys = ("time", *_FEATURES, "pressure")
        parts: dict[str, list[np.ndarray]] = {key: [] for key in keys}
        for t, fr in self._chunks(reuse=False, cells=True):
            parts["time"].append(t)
            for key in keys[1:]:
                parts[key].append(getattr(fr, key))
        rows, cols = self.calibration.shape
        self._memory = {key: np.concatenate(v) if v else np.zeros((0, rows, cols) if key == "pressure" else 0)
                        for key, v in parts.items()}

    def write(self, writer: ResultWriter) -> None:
        """Calibrate and append chunk by chunk (memory of a few chunks, whatever the log's length)."""
        if self._memory is not None:  # computed already, its log closed
            super().write(writer)
            return
        base = self.group
        units = self._units()
        dtypes = {"time": "float64", "total": "float32", "force": "float32", "active_cells": "int32",
                  "contact_area": "float32", "cop_axial": "float32", "cop_angle": "float32", "saturated_cells": "int32"}
        rows = max(1, min(self.frames, 65536))  # no 1 MB chunks for a short log
        ap = {key: writer.appender(f"{base}/{key}", dtype, unit=units[key], chunk_rows=rows)
              for key, dtype in dtypes.items()}
        cube = half = None
        if self.pressure:
            # The appender's 1 MB chunks (256 frames of 32x32) fit HDF5's default chunk
            # cache, so reading a few frames of a compressed file inflates one chunk once;
            # 4 MB chunks wrote no faster (bench/bench_calibrate.py).
            cube = writer.appender(f"{base}/pressure", self.pressure, self.calibration.shape,
                                   unit=units["pressure"], compression=PRESSURE_COMPRESSION[self.compression])
            # float16 is rounded to nearest by numpy, into one reused buffer
            half = np.empty((min(self.chunk, self.frames), *self.calibration.shape), np.float16) \
                if self.pressure == "float16" else None
        for t, fr in self._chunks(reuse=True, cells=cube is not None):
            ap["time"].append(t)
            for key, appender in ap.items():
                if key != "time":
                    appender.append(getattr(fr, key))
            if cube is not None:
                assert fr.pressure is not None  # computed with cells=True
                if half is not None:
                    np.copyto(half[: len(fr)], fr.pressure, casting="same_kind")
                cube.append(fr.pressure if half is None else half[: len(fr)])
        writer.set_attrs(base, self._attrs())
        writer.write_tree(f"{base}/calibration", self.calibration.to_tree())

    def _collect(self, pressure: bool) -> dict[str, np.ndarray]:
        keys = ("time", *_FEATURES) + (("pressure",) if pressure else ())
        if self._memory is not None:
            out = {key: self._memory[key] for key in keys}
            if pressure and self.pressure == "float16":
                out["pressure"] = out["pressure"].astype(np.float16)
            return out
        parts: dict[str, list[np.ndarray]] = {key: [] for key in keys}
        for t, fr in self._chunks(reuse=False, cells=pressure):
            parts["time"].append(t)
            for key in keys[1:]:
                parts[key].append(getattr(fr, key))
        out = {key: np.concatenate(v) for key, v in parts.items() if v}
        if pressure and self.pressure == "float16":
            out["pressure"] = out["pressure"].astype(np.float16)
        return out

    def groups(self) -> dict[str, Group]:
        """The whole ``/calibrated/grip`` in memory: the features, the ``calibration`` subgroups,
        and the per-cell pressure when asked for."""
        datasets = self._collect(bool(self.pressure))
        units = {k: u for k, u in self._units().items() if k in datasets}
        return {self.group: Group(datasets, self._attrs(), units),
                **_tree_groups(f"{self.group}/calibration", self.calibration.to_tree())}

    def summary(self) -> dict[str, Any]:
        """Frames, saturated and empty frames, peak total and force, sensor shape."""
        if self._stats is None:  # not written yet: one pass over the log for the numbers
            for _ in self._chunks(reuse=True, cells=False):
                pass
        assert self._stats is not None
        return dict(self._stats)

    def to_frame(self) -> pandas.DataFrame:
        """The per-frame features (not the per-cell pressure), one row per frame."""
        import pandas as pd

        return pd.DataFrame(self._collect(pressure=False))

    def plot(self, **kwargs: Any) -> tuple[Any, Any]:
        """The per-frame features over time: force (the total without a force model), active
        cells, and the centre of pressure along the bar (in m with a known ``cell_pitch_m``,
        one number or a pair) and around it.

        Returns
        -------
        fig, axes
            Four panels; their lines have gid ``force`` (or ``total``), ``active_cells``,
            ``cop_axial`` and ``cop_angle``.
        """
        from ..plotting import use_agg

        use_agg()
        import matplotlib.pyplot as plt

        data = self._collect(pressure=False)
        units = self._units()
        first = "force" if self.calibration.force_model != "none" else "total"
        keys = (first, "active_cells", "cop_axial", "cop_angle")
        fig, axes = plt.subplots(len(keys), 1, figsize=(11, 8), sharex=True, layout="constrained")
        for ax, key in zip(axes, keys):
            style = "." if key.startswith("cop") else "-"
            ax.plot(data["time"], data[key], style, ms=1.5, lw=0.9, color="#08519c", gid=key)
            ax.set_ylabel(f"{key} ({units[key]})")
            ax.grid(True, alpha=0.3)
        rows, cols = self.calibration.shape
        along, _ = self.calibration.pitch or (1.0, 1.0)
        axes[2].set_ylim(0.0, (cols if self.calibration.wrap_axis == 1 else rows) * along)  # the sensor's length
        axes[3].set_ylim(0.0, 2.0 * np.pi)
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
        if self._memory is not None:
            frames = [self._memory["pressure"][i].copy() for i in picks]
        for t, fr in () if self._memory is not None else self._chunks(reuse=True, cells=True):  # copy the frames drawn
            cube = fr.pressure if fr.pressure is not None else np.zeros((len(t), 0, 0), np.float32)  # cells=True
            frames += [cube[i - start].copy() for i in picks if start <= i < start + len(t)]
            start += len(t)
        unit = self._units().get("pressure")
        maps, grip = sibling_figure(path, "map"), sibling_figure(path, "grip")
        save_figure(plot_pressure_map(frames, labels, unit=unit, title=f"{self.where}: pressure")[0], maps)
        save_figure(plot_grip_activity(data["time"], data["total"], data["active_cells"], spans,
                                       unit=self._units().get("total"))[0], grip)
        return [str(path), str(maps), str(grip)]


def _default_chunk(info: Any) -> int:
    """Frames per chunk of a raw signal: about :data:`_APPLY_CHUNK_BYTES` of counts.

    The same chunks for ``apply`` and for cells recomputed later, so both compute each frame
    in the same blocks (the BLAS sums are then bit-for-bit the same).
    """
    return max(1, _APPLY_CHUNK_BYTES // max(1, int(np.prod(info.shape[1:])) * info.dtype.itemsize))


def _tree_groups(path: str, tree: dict[str, Any]) -> dict[str, Group]:
    """A nested tree (arrays, subtrees, attrs) as one :class:`Group` per level."""
    subtrees = {k: v for k, v in tree.items() if isinstance(v, dict)}
    datasets = {k: v for k, v in tree.items() if isinstance(v, np.ndarray)}
    attrs = {k: v for k, v in tree.items() if k not in subtrees and k not in datasets}
    out = {path: Group(datasets, attrs)}
    for key, sub in subtrees.items():
        out.update(_tree_groups(f"{path}/{key}", sub))
    return out


def read_ahead(items: Iterable[Any], depth: int = _READ_AHEAD) -> Iterator[Any]:
    """The items of ``items``, produced by a thread up to ``depth`` ahead of the consumer.

    Reading and hashing a chunk (h5py, hashlib) and calibrating the previous one (numpy)
    release the GIL, so the two overlap. An error of the producer is raised here; when the
    consumer stops early the producer is stopped and joined.
    """
    box: queue.Queue[tuple[str, Any]] = queue.Queue(maxsize=depth)
    stop = threading.Event()

    def produce() -> None:
        try:
            for item in items:
                while not stop.is_set():
                    try:
                        box.put(("item", item), timeout=0.1)
                        break
                    except queue.Full:
                        continue
                if stop.is_set():
                    return
            box.put(("end", None))
        except BaseException as exc:  # noqa: BLE001 - handed to the consumer, raised there
            box.put(("error", exc))

    thread = threading.Thread(target=produce, name="robconf-read-ahead", daemon=True)
    thread.start()
    try:
        while True:
            kind, value = box.get()
            if kind == "end":
                return
            if kind == "error":
                raise value
            yield value
    finally:
        stop.set()
        while thread.is_alive():  # unblock a producer waiting on a full queue
            try:
                box.get_nowait()
            except queue.Empty:
                thread.join(0.05)
        thread.join()


def calibrated_chunks(reader: LogReader, signal: str = RAW_SIGNAL, calibration: Calibration | None = None,
                      chunk: int | None = None) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """The calibrated cells of a log, chunk by chunk: ``(time, pressure, total, active_cells)``.

    ``pressure`` is float32 (T, rows, cols), ``total`` float32 and ``active_cells`` int32 (T,).
    They come from, in this order: ``calibration`` applied to the raw ``signal`` on the fly;
    the cube ``/calibrated/grip/pressure`` stored by ``calibrate apply --pressure`` (float16
    read as float32) with the stored ``total`` and ``active_cells``; the calibration embedded in
    ``/calibrated/grip/calibration`` applied to the raw counts on the fly. On the fly and from a
    float32 cube the values are the same.

    Raises
    ------
    DataError
        No calibration given and the log was not calibrated (or from another signal).
    ModelError
        The calibration is for another sensor.
    """
    base = f"/{CALIBRATED_GROUP}"
    stored = reader.has(f"{base}/calibration") and str(reader.group_attrs(base).get("source_signal", "")) == signal
    chunk = chunk or _default_chunk(reader.signal_info(signal))
    if calibration is None and stored and reader.has(f"{base}/pressure"):
        parts = [reader.iter_signal(f"{base}/{key}", chunk=chunk) for key in ("pressure", "total", "active_cells")]
        for (t, cube), (_, total), (_, active) in zip(*parts):
            yield t, np.asarray(cube, dtype=np.float32), total, active
        for rest in parts[1:]:  # run them to their end, where the hash of what was read is recorded
            next(rest, None)
        return
    if calibration is None:
        if not stored:
            raise DataError("log has no calibration for its raw grip signal", f"{reader.display_name}:{base}",
                            "run robconf calibrate apply first, or give --calibration")
        calibration = Calibration.from_log(reader, f"{base}/calibration")
    where = calibration.check_log(reader, signal)
    start = 0
    for t, raw in read_ahead(reader.iter_signal(signal, chunk=chunk)):
        fr = calibration.apply_frames(raw, where=where, start=start)
        assert fr.pressure is not None  # cells=True
        start += len(fr)
        yield t, fr.pressure, fr.total, fr.active_cells


def apply_calibration(log: Log | str | os.PathLike, calibration: Calibration | str | os.PathLike, *,
                      verbose: Any = None, **params: Any) -> CalibratedGrip:
    """``ApplyCalibration(calibration, **params).compute(log)``: the ``calibrate-apply`` step.

    Save the result with ``log.with_results(result).save(path)`` or
    :func:`robconf.run_step` (both stream, chunk by chunk).
    """
    return cast(CalibratedGrip, ApplyCalibration(calibration, **params).compute(log, verbose=verbose))
