"""Online observations: raw samples buffered per signal, one observation step per grid time.

:class:`OnlineObservations` evaluates each observation, when the grid time t_k is crossed,
with the sampling and op kernels of the offline code (:mod:`robconf.scoring.ops`), so a log
fed sample by sample gives the offline observations (see :mod:`robconf.scoring.online` for
when a step is emitted).
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from .._util import Index, format_index, index_problem, indexed_shape, parse_address
from ..exceptions import DataError, UsageError
from . import observations as _obs

__all__ = ["MAX_GAP", "ObservationStep", "OnlineObservations"]

#: Seconds a stream's samples may jump past the latest one before it counts as a new recording.
MAX_GAP = 60.0


# --------------------------------------------------------------------------- observations
@dataclass
class ObservationStep:
    """The observations at one grid time."""

    k: int
    time: float
    values: dict[str, float]


class _SignalBuffer:
    """The raw samples of one signal still needed by some observation.

    Held in growing numpy arrays with a start offset, so a step reads views (no copy) and
    dropping old samples is moving the offset.
    """

    __slots__ = ("times", "values", "lo", "hi", "first", "last", "shape")

    def __init__(self) -> None:
        self.times = np.empty(0)
        self.values = np.empty(0)
        self.lo = self.hi = 0
        self.first: float | None = None
        self.last: float | None = None
        self.shape: tuple[int, ...] | None = None

    def append(self, t: float, value: Any) -> None:
        if self.shape is None:
            self.shape = np.shape(value)
            self.times = np.empty(64)
            self.values = np.empty((64, *self.shape))
        if self.hi == len(self.times):
            n = self.hi - self.lo
            cap = max(64, 2 * n)
            times, values = np.empty(cap), np.empty((cap, *self.shape))
            times[:n], values[:n] = self.times[self.lo:self.hi], self.values[self.lo:self.hi]
            self.times, self.values, self.lo, self.hi = times, values, 0, n
        self.times[self.hi] = t
        self.values[self.hi] = value
        self.hi += 1
        if self.first is None:
            self.first = t
        self.last = t

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        return self.times[self.lo:self.hi], self.values[self.lo:self.hi]

    def drop_before(self, t: float, keep: float) -> None:
        """Drop samples no later step can need: keep the latest one at or before ``t``, and
        those inside ``(t − keep, t]``."""
        times = self.times[self.lo:self.hi]
        cut = min(int(np.searchsorted(times, t - keep, side="right")), int(np.searchsorted(times, t, side="right"))) - 1
        if cut > 0:
            self.lo += cut


class OnlineObservations:
    """A task spec's observations computed causally from samples fed one at a time.

    Parameters
    ----------
    spec : TaskSpec
        The validated task spec (:func:`robconf.scoring.spec.read_spec`).
    paths : mapping of str to array_like, optional
        Vertices of the polylines that ``distance_to_path`` observations name by signal
        (``path: robot/planned_path``): online there is no log to read them from.
    max_delay : float, optional
        Seconds a step may wait for a silent signal. ``None`` (default) waits until every
        signal has moved past t_k, which reproduces the offline grid exactly; a value lets a
        dead sensor not stall the robot (its last sample is then used, as the latest-sample
        rule says).
    max_gap : float or None
        Seconds a sample may jump past the latest one before the stream counts as a new
        recording (:meth:`gap`; default :data:`MAX_GAP`, 60 s): one glitched time stamp
        cannot make a live scorer compute millions of steps. ``None``: no bound.

    Notes
    -----
    Samples are keyed by the signal path without index (``"robot/F_H"`` with a vector
    value serves ``robot/F_H`` and ``robot/F_H[2]``). Values are floats or lists; ``None``
    means a dropout (NaN).
    """

    def __init__(self, spec: Any, paths: Mapping[str, Any] | None = None, max_delay: float | None = None,
                 max_gap: float | None = MAX_GAP):
        for key, value in (("max_delay", max_delay), ("max_gap", max_gap)):
            if value is not None and not (isinstance(value, (int, float)) and value >= 0):
                raise UsageError(f"{key} must be a non-negative number of seconds, got {value!r}", key)
        self.max_delay = None if max_delay is None else float(max_delay)
        self.max_gap = None if max_gap is None else float(max_gap)
        self.spec = spec
        self.t_step = float(spec.t_step)
        self._obs = dict(spec.observations)
        self._signal_of: dict[str, tuple[str, Index]] = {}
        self._params: dict[str, dict[str, Any]] = {}
        given = dict(paths or {})
        for name, obs in self._obs.items():
            self._signal_of[name] = parse_address(obs.signal)
            for key in obs.op_class.signal_params:
                value = obs.op_params()[key]
                if isinstance(value, str) and value not in given:
                    raise UsageError(f"observation {name!r} reads its {key} from signal {value!r}",
                                     f"observations.{name}.{key}", f"give its vertices: {key}s={{address: array}}")
            self._params[name] = _obs.op_arrays(name, obs, given.__getitem__)
        self.signals = sorted({sig for sig, _ in self._signal_of.values()})
        # how far back each signal's raw samples are needed (moving windows)
        self._keep: dict[str, float] = dict.fromkeys(self.signals, 0.0)
        for name, obs in self._obs.items():
            sig = self._signal_of[name][0]
            self._keep[sig] = max(self._keep[sig], obs.op_class.lookback(self._params[name]))
        self.reset()

    def reset(self) -> None:
        """Forget every sample (a new recording starts)."""
        self._buf = {sig: _SignalBuffer() for sig in self.signals}
        self.t0: float | None = None
        self.k = 0
        self.last_time: float | None = None
        # the previous sampled values each op's kernel reads (its ``history``), oldest first
        self._prev_x: dict[str, list[np.ndarray]] = {name: [] for name in self._obs}
        self._prev_grid: float | None = None
        # ops reading every raw sample (age): the state they carry between steps
        self._state: dict[str, Any] = {name: obs.op_class.online_state(self._params[name])
                                       for name, obs in self._obs.items()}

    # -- feeding
    def grid_time(self, k: int) -> float:
        """t_k, computed as the offline grid computes it.

        Parameters
        ----------
        k : int

        Returns
        -------
        float
        """
        assert self.t0 is not None  # known once every signal has delivered a sample
        return float(self.t0 + np.float64(k) * self.t_step)

    def gap(self, t: float) -> float | None:
        """How far ``t`` jumps past the latest sample, when that is more than ``max_gap`` (else None).

        Parameters
        ----------
        t : float

        Returns
        -------
        float or None
        """
        if self.max_gap is None or self.last_time is None or not t - self.last_time > self.max_gap:
            return None
        return t - self.last_time

    def update(self, t: float, samples: Mapping[str, Any]) -> list[ObservationStep]:
        """Feed the samples taken at time ``t``; returns the grid steps this completes.

        See :meth:`iter_update`, which yields each step as it is computed.

        Parameters
        ----------
        t : float
        samples : mapping of str to float, list or None
            Signal path (no index) to its value; None is a dropout.

        Returns
        -------
        list of ObservationStep
        """
        return list(self.iter_update(t, samples))

    def iter_update(self, t: float, samples: Mapping[str, Any]) -> Iterator[ObservationStep]:
        """Feed the samples taken at time ``t``; yields the grid steps this completes, one by one.

        Step k is complete when every signal has delivered a sample later than t_k (then
        "the latest sample at or before t_k" is known for all), or, with ``max_delay``, when
        any sample is later than t_k + ``max_delay`` (a silent signal's last value is used).
        Signals may arrive out of step with each other; each signal's own samples must come
        in time order.

        Parameters
        ----------
        t : float
        samples : mapping of str to float, list or None

        Yields
        ------
        ObservationStep

        Raises
        ------
        DataError
            ``t`` is not finite, a signal's sample is not later than its previous one or
            comes after its step was computed, a value is not a number or has the wrong
            shape (also for the observations that read it). Nothing is ingested then.
        """
        try:
            t = float(t)
        except OverflowError:
            raise DataError(f"sample time is not finite ({t})", "t") from None
        if not math.isfinite(t):
            raise DataError(f"sample time is not finite ({t})", "t")
        parsed: dict[str, Any] = {}
        for key, value in samples.items():
            if key not in self._buf:
                continue  # signals the spec does not read are ignored
            buf = self._buf[key]
            if buf.last is not None and t <= buf.last:
                raise DataError(f"signal {key!r} sample at {t:g} s is not after its previous one ({buf.last:g} s)",
                                key, "each signal's samples must come in time order")
            if self._prev_grid is not None and t <= self._prev_grid:
                raise DataError(f"signal {key!r} sample at {t:g} s comes after step {self.k - 1} "
                                f"(t = {self._prev_grid:g} s) was computed", key, "increase max_delay")
            parsed[key] = self._value(key, value)
        for key, value in parsed.items():
            self._buf[key].append(t, value)
        self.last_time = t if self.last_time is None else max(self.last_time, t)
        firsts = [b.first for b in self._buf.values()]
        if self.t0 is None and None not in firsts:
            self.t0 = max(cast(list[float], firsts))
        yield from self._advance()

    def finish(self) -> list[ObservationStep]:
        """The remaining steps up to the earliest last sample (the offline grid's end).

        Returns
        -------
        list of ObservationStep
        """
        if self.t0 is None:
            return []
        t_end = min(self._lasts())
        n = int(np.floor((t_end - self.t0) / self.t_step + 1e-9)) + 1  # as observations.update_grid
        out = []
        while self.k < n:
            out.append(self._emit())
        return out

    def _value(self, key: str, value: Any) -> Any:
        """A sample as a float or a float array, checked against the signal's earlier samples."""
        try:
            if isinstance(value, (list, tuple, np.ndarray)):
                try:  # numpy reads None as NaN: the direct conversion serves nearly every sample
                    value = np.asarray(value, dtype=np.float64)
                except (TypeError, ValueError):
                    value = np.asarray([math.nan if v is None else v for v in np.asarray(value, dtype=object).ravel()],
                                       dtype=np.float64).reshape(np.shape(value))
                shape = value.shape
            else:
                value = math.nan if value is None else float(value)
                shape = ()
        except (TypeError, ValueError, OverflowError):
            raise DataError(f"signal {key!r} sample is not a number: {str(value)[:40]!r}", key) from None
        ref = self._buf[key].shape
        if ref is not None and shape != ref:
            raise DataError(f"signal {key!r} sample has shape {shape}, earlier ones {ref}", key)
        if ref is None:
            self._check_sample_shape(key, shape)
        return value

    def _check_sample_shape(self, key: str, shape: tuple[int, ...]) -> None:
        """The first sample of a signal must suit every observation reading it (as offline)."""
        for name, (sig, idx) in self._signal_of.items():
            if sig != key:
                continue
            if index_problem(idx, shape):
                raise DataError(f"signal {key!r} samples of shape {shape} have no element {format_index(idx)}",
                                f"observations.{name}.signal")
            _obs.check_element_shape(name, self._obs[name], indexed_shape(idx, shape))

    def _lasts(self) -> list[float]:
        """Each signal's last sample time (all are known once t0 is)."""
        return cast(list[float], [b.last for b in self._buf.values()])

    def _advance(self) -> Iterator[ObservationStep]:
        if self.t0 is None:
            return
        known = min(self._lasts())
        if self.max_delay is not None and self.last_time is not None:
            known = max(known, self.last_time - self.max_delay)
        while self.grid_time(self.k) < known:
            yield self._emit()

    def _emit(self) -> ObservationStep:
        tk = self.grid_time(self.k)
        grid = np.array([tk]) if self._prev_grid is None else np.array([self._prev_grid, tk])
        arrays = {sig: buf.arrays() for sig, buf in self._buf.items()}
        values: dict[str, float] = {}
        with np.errstate(invalid="ignore"):
            for name, obs in self._obs.items():
                values[name] = self._observe(name, obs, arrays, grid)
        step = ObservationStep(self.k, tk, values)
        self._prev_grid = tk
        self.k += 1
        self._trim(tk)
        return step

    def _observe(self, name: str, obs: Any, arrays: dict[str, tuple[np.ndarray, np.ndarray]],
                 grid: np.ndarray) -> float:
        """One observation at the last grid time, with the offline sampling kernels and op."""
        sig, idx = self._signal_of[name]
        t, v = arrays[sig]
        if idx:
            if index_problem(idx, v.shape[1:]):
                raise DataError(f"index {format_index(idx)} out of range for samples of shape {v.shape[1:]}",
                                f"observations.{name}.signal = {obs.signal}")
            v = v[(slice(None),) + idx]
        op = obs.op_class
        state = self._state[name]
        if state is not None:
            return float(state.observe(t, v, float(grid[-1])))
        params = self._params[name]
        x = op.sample(t, v, grid, t_step=self.t_step, resample=obs.resample, params=params)[-1:]
        prev = self._prev_x[name]
        # the kernel sees the same consecutive sampled values as offline: bit for bit the same result
        window = np.concatenate(prev + [x]) if prev else x
        if op.history:
            prev.append(x)
            del prev[:-op.history]
        y = np.asarray(op.kernel(window, self.t_step, params), dtype=np.float64)
        return float(y[-1])

    def _trim(self, tk: float) -> None:
        for sig, buf in self._buf.items():
            if buf.hi - buf.lo > 64:  # trimming small buffers costs more than it saves
                buf.drop_before(tk, self._keep[sig])
