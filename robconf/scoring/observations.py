"""Observations on the update grid (docs/method.md §4.1).

The grid is t_k = t_0 + k·t_step for every k with t_k ≤ t_end, where t_0 is the latest
start and t_end the earliest end of the streams the observations read. A signal's value at
t_k is its latest sample at or before t_k (``resample: latest``, the default: causal, what
the robot knew then) or the mean of its samples in (t_{k−1}, t_k] (``resample: mean``).
Then the op is applied. A NaN sample gives a NaN observation; the last valid value is not
held.

Choices beyond the formulas of docs/method.md (also in docs/score.md):

- ``resample: mean`` over an interval with no sample uses the latest sample at or before
  t_k; at k = 0 the interval is (t_0 − t_step, t_0].
- ``moving_mean`` / ``moving_std`` use the RAW samples of the signal in (t_k − w, t_k]
  (not the grid values), so they do not depend on t_step and see vibration faster than
  the grid; ``moving_std`` is the population SD (ddof 0). A window that holds a NaN sample
  gives NaN. A window with no sample uses the latest sample (mean = it, SD = 0). Early
  windows hold what was recorded since the stream began.
- ``distance_to_path`` with ``path`` naming a signal reads that signal's rows as the
  polyline's vertices (its time is ignored and it does not shape the grid).
- ``age {tol}`` reads the raw samples: a sample *changes* the signal when it differs by more
  than ``tol`` (any element of a vector) from the value at the signal's last change (a
  deadband, so a slow drift in steps below ``tol`` still counts once it adds up; with
  ``tol`` 0, any difference). NaN equals NaN (a dropout run does not change the signal);
  a NaN after a number, or a number after a NaN, is a change. The age at t_k is t_k minus
  the time of the last change at or before the latest sample at or before t_k, counted from
  the signal's first sample; it is never NaN, and ``resample`` does not apply.
- Stale spans (``health``): the maximal runs of samples with no change (``tol`` 0) whose
  first and last sample are more than ``health.stale_after`` apart; a span is given by the
  times of its first and last sample.
- Signal problems (missing signal, op that needs a vector given a scalar, wrong number of
  coordinates, a signal NaN at every update step) are data errors (exit 3) naming the
  observation.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ..exceptions import DataError, UsageError
from .kernels import (
    MAX_GRID_STEPS,
    ChangeState,
    change_times,
    distance_to_polyline,
    grid_steps,
    latest_index,
    moving_stats,
    sample_age,
    sample_latest,
    sample_mean,
    stale_spans,
    update_grid,
)
from .spec import ObservationSpec, TaskSpec

if TYPE_CHECKING:  # pragma: no cover
    from ..io import LogReader
    from ..log import Log

    #: what observations are read from: a Log, or the validated reader underneath one
    LogLike = Log | LogReader

__all__ = [
    "Observations",
    "update_grid",
    "grid_steps",
    "check_element_shape",
    "MAX_GRID_STEPS",
    "sample_latest",
    "sample_mean",
    "moving_stats",
    "distance_to_polyline",
    "ChangeState",
    "change_times",
    "sample_age",
    "stale_spans",
    "health_signals",
    "check_signals",
    "compute_observations",
]

# the kernels are re-exported: callers and tests reach them through this module
__all__ += ["latest_index"]


@dataclass
class Observations:
    """Observation values on the update grid.

    Attributes
    ----------
    time : ndarray (K,)
    values : dict of str to ndarray (K,)
    signals : dict of str to str
        The signal address each observation reads.
    nan_steps : dict of str to int
        Steps at which each observation is NaN.
    stale : dict of str to ndarray (n, 2)
        The stale spans (start, end), s, of every signal the spec reads and does not exempt
        in ``health.ignore`` (docs/method.md §4.1 sensor health), in the spec's order.
    """

    time: np.ndarray
    values: dict[str, np.ndarray]
    signals: dict[str, str] = field(default_factory=dict)
    nan_steps: dict[str, int] = field(default_factory=dict)
    stale: dict[str, np.ndarray] = field(default_factory=dict)


# --------------------------------------------------------------------------- spec level
def _obs_error(what: str, name: str, obs: ObservationSpec, hint: str | None = None) -> DataError:
    return DataError(what, f"observations.{name}.signal = {obs.signal}", hint)


def _reader(log: LogLike) -> LogReader:
    """The validated, hashing reader every read goes through (docs/method.md §1 provenance)."""
    from ..log import Log

    return log.reader if isinstance(log, Log) else log


def check_element_shape(name: str, obs: ObservationSpec, shape: tuple[int, ...]) -> None:
    """Refuse a signal whose samples (after the address's index) do not suit the observation's op.

    Parameters
    ----------
    name : str
        The observation's name.
    obs : ObservationSpec
    shape : tuple of int
        The element shape of the signal's samples.

    Raises
    ------
    DataError
        The op's :meth:`~robconf.scoring.ops.Op.check_element` refuses the shape (a scalar op
        on vector samples, ``norm`` or ``distance_to_path`` on non-vectors, path points of
        another dimension than the samples).
    """
    bad = obs.op_class.check_element(shape, obs.op_params())
    if bad is not None:
        raise _obs_error(bad[0], name, obs, bad[1])


def _check_one(reader: LogReader, name: str, obs: ObservationSpec) -> tuple[int, ...]:
    try:
        shape = reader.signal_info(obs.signal).element_shape
    except DataError as exc:
        where = f"observations.{name}.signal"
        raise DataError(exc.what, f"{where}; {exc.where}" if exc.where else where, exc.hint) from None
    except UsageError as exc:
        raise DataError(exc.what, f"observations.{name}.signal", exc.hint) from None
    check_element_shape(name, obs, shape)
    params = obs.op_params()
    for key in obs.op_class.signal_params:  # a parameter naming a signal: rows of the samples' shape
        if isinstance(params[key], str):
            try:
                pshape = reader.signal_info(params[key]).element_shape
            except (DataError, UsageError) as exc:
                raise DataError(exc.what, f"observations.{name}.{key}", exc.hint) from None
            if pshape != shape:
                raise DataError(f"{key} signal rows have shape {pshape}, the points {shape}",
                                f"observations.{name}.{key}")
    return shape


def check_signals(spec: TaskSpec, log: LogLike) -> dict[str, tuple[int, ...]]:
    """Check that every signal the spec names exists with a usable shape (no data read).

    Parameters
    ----------
    spec : TaskSpec
    log : Log or LogReader

    Returns
    -------
    dict
        The element shape of each observation's signal.

    Raises
    ------
    DataError
        A missing signal or stream, or a shape the op cannot use.
    """
    reader = _reader(log)
    return {name: _check_one(reader, name, obs) for name, obs in spec.observations.items()}


def op_arrays(name: str, obs: ObservationSpec, read: Any) -> dict[str, Any]:
    """The op's parameters with each signal-valued one (``path``) replaced by its rows.

    Parameters
    ----------
    name : str
        The observation's name (for messages).
    obs : ObservationSpec
    read : callable
        ``read(address) -> rows`` for a parameter naming a signal.

    Returns
    -------
    dict

    Raises
    ------
    DataError
        A signal-valued parameter with fewer than 2 rows or a non-finite one.
    """
    params = obs.op_params()
    for key in obs.op_class.signal_params:
        value = params[key]
        rows = np.asarray(read(value) if isinstance(value, str) else value, dtype=np.float64)
        if isinstance(value, str) and (len(rows) < 2 or not np.isfinite(rows).all()):
            raise DataError(f"{key} signal needs at least 2 finite vertices", f"observations.{name}.{key}")
        params[key] = rows
    return params


def compute_observations(spec: TaskSpec, log: LogLike, *, max_steps: int | None = MAX_GRID_STEPS) -> Observations:
    """Every observation of the spec on the update grid.

    Parameters
    ----------
    spec : TaskSpec
    log : Log or LogReader
        Where the signals are read from (through the log's validated, hashing reader).
    max_steps : int or None
        Refuse a grid of more steps (:data:`MAX_GRID_STEPS`); None: no limit.

    Returns
    -------
    Observations

    Raises
    ------
    DataError
        Missing or mis-shaped signals, streams that do not overlap in time, an all-NaN signal.
    """
    reader = _reader(log)
    check_signals(spec, reader)
    names = list(spec.observations)
    cache: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for name in names:
        addr = spec.observations[name].signal
        if addr not in cache:
            t, v = reader.read_signal(addr)
            cache[addr] = (np.asarray(t, dtype=np.float64), np.asarray(v))
    starts = [cache[spec.observations[n].signal][0][0] for n in names]
    ends = [cache[spec.observations[n].signal][0][-1] for n in names]
    t0, t_end = max(starts), min(ends)
    if t_end < t0:
        raise DataError("the streams the observations read do not overlap in time",
                        reader.display_name, f"latest start {t0:g} s is after earliest end {t_end:g} s")
    grid = update_grid(t0, t_end, spec.t_step, max_steps=max_steps, where=reader.display_name)
    latest: dict[int, np.ndarray] = {}  # one search per stream clock, shared by its signals
    values: dict[str, np.ndarray] = {}
    for name in names:
        obs = spec.observations[name]
        op = obs.op_class
        t, v = cache[obs.signal]
        params = op_arrays(name, obs, lambda addr: reader.read_signal(addr)[1])
        if id(t) not in latest:
            latest[id(t)] = latest_index(t, grid)
        x = op.sample(t, v, grid, t_step=spec.t_step, resample=obs.resample, params=params, idx=latest[id(t)])
        if len(x) and np.isnan(x).all():  # (an age is never NaN on the grid)
            raise _obs_error("signal is NaN at every update step", name, obs, "nothing to observe")
        with np.errstate(invalid="ignore"):
            values[name] = np.asarray(op.kernel(x, spec.t_step, params), dtype=np.float64)
    return Observations(
        time=grid,
        values=values,
        signals={n: spec.observations[n].signal for n in names},
        nan_steps={n: int(np.isnan(values[n]).sum()) for n in names},
        stale={addr: stale_spans(*cache[addr], spec.health.stale_after) for addr in health_signals(spec)},
    )


def health_signals(spec: TaskSpec) -> list[str]:
    """The signals whose health ``score`` reports: every one the spec reads, less ``health.ignore``.

    Parameters
    ----------
    spec : TaskSpec

    Returns
    -------
    list of str
    """
    addrs = dict.fromkeys(obs.signal for obs in spec.observations.values())
    return [a for a in addrs if a not in spec.health.ignore]
