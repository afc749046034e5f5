"""Publish a log's streams on LSL as a robot would: ``robconf replay LOG --lsl``.

One outlet per stream, named after it (type ``robconf``, source id
``robconf-replay:<stream>`` so an inlet reconnects to a restarted replay), with one double
channel per scalar signal (label ``name``) and per element of a vector signal (labels
``name[0]``, ``name[1]``, ..., which :mod:`robconf.live.inlets` gathers back into one vector);
signals with more than one axis per sample (a pressure image) are left out, with a warning.

Sample i of a stream is pushed at T0 + (t_i − t_first)/speed on the local LSL clock and
timestamped T0 + (t_i − t_first): the samples keep the log's own spacing (so velocities,
windows and t_step mean what they mean offline) and at speed 1 the timestamp is the time of
sending. Each outlet's description records the log time of the first sample
(``robconf/replay/log_start``) and the speed: a sample stamped ts was sent at
T0 + (ts − T0)/speed, T0 the first sample's stamp.
"""

from __future__ import annotations

import time as _time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from .._logging import logger
from ..exceptions import UsageError
from ._lsl import lsl

__all__ = ["replay"]


def _channels(log: Any, name: str) -> tuple[list[str], list[str], np.ndarray, np.ndarray]:
    """Labels, units, sample times and the (T, channels) float64 rows of one stream's flat signals."""
    labels: list[str] = []
    units: list[str] = []
    columns = []
    time = np.empty(0)
    for sig in sorted(log.streams[name]):
        signal = log.signal(f"{name}/{sig}")
        values, time = np.asarray(signal.values), np.asarray(signal.time, dtype=np.float64)
        if values.ndim > 2:
            logger.warning("stream %s: signal %s has %d axes per sample; LSL channels are flat, left out",
                           name, sig, values.ndim - 1)
            continue
        width = 1 if values.ndim == 1 else values.shape[1]
        labels.extend([sig] if values.ndim == 1 else [f"{sig}[{i}]" for i in range(width)])
        units.extend([signal.unit or ""] * width)
        columns.append(values.reshape(len(values), width).astype(np.float64))
    if not columns:
        raise UsageError(f"stream {name!r} has no signal with at most one axis per sample", f"streams/{name}")
    return labels, units, time, np.hstack(columns)


def _outlet(name: str, labels: list[str], units: list[str], rate: float, start: float, speed: float) -> Any:
    pylsl = lsl()
    info = pylsl.StreamInfo(name, "robconf", len(labels), rate, pylsl.cf_double64, f"robconf-replay:{name}")
    chans = info.desc().append_child("channels")
    for label, unit in zip(labels, units):
        ch = chans.append_child("channel")
        ch.append_child_value("label", label)
        if unit:
            ch.append_child_value("unit", unit)
    rep = info.desc().append_child("robconf").append_child("replay")
    rep.append_child_value("log_start", repr(start))
    rep.append_child_value("speed", repr(speed))
    return pylsl.StreamOutlet(info)


def replay(log: Any, *, speed: float = 1.0, streams: Sequence[str] | None = None, wait: float = 0.0,
           stop: Callable[[], bool] | None = None) -> dict[str, Any]:
    """Publish ``log``'s streams on LSL in real time (or ``speed`` times faster).

    Parameters
    ----------
    log : Log
        A log from disk or memory.
    speed : float
        > 0; 10 publishes ten seconds of recording per second.
    streams : sequence of str, optional
        The streams to publish (default all).
    wait : float
        Seconds to wait for an inlet to connect to every outlet before publishing.
    stop : callable, optional
        Polled between samples; publishing ends when it returns true.

    Returns
    -------
    dict
        ``streams`` (samples sent per stream), ``origin`` (T0) and ``speed``.
    """
    if not (isinstance(speed, (int, float)) and speed > 0 and np.isfinite(speed)):
        raise UsageError(f"speed must be a positive number, got {speed!r}", "speed")
    names = list(log.streams) if streams is None else list(streams)
    for name in names:
        if name not in log.streams:
            raise UsageError(f"no stream {name!r} in the log", "streams", "streams: " + ", ".join(log.streams))
    pylsl = lsl()
    plans = []
    for name in names:
        labels, units, t, rows = _channels(log, name)
        rate = (len(t) - 1) / (t[-1] - t[0]) if len(t) > 1 and t[-1] > t[0] else 0.0
        plans.append((name, labels, units, rows, t, rate))
    first = min(float(p[4][0]) for p in plans if len(p[4]))
    outlets = [_outlet(name, labels, units, rate, first, float(speed)) for name, labels, units, _, _, rate in plans]
    if wait > 0:
        deadline = pylsl.local_clock() + wait
        for out in outlets:
            out.wait_for_consumers(max(0.0, deadline - pylsl.local_clock()))
    origin = pylsl.local_clock()  # T0: the first sample's timestamp
    # every sample of every stream in time order
    order = np.concatenate([np.full(len(p[4]), j) for j, p in enumerate(plans)])
    index = np.concatenate([np.arange(len(p[4])) for p in plans])
    times = np.concatenate([p[4] for p in plans])
    perm = np.argsort(times, kind="stable")
    sent = dict.fromkeys(names, 0)
    for j, i, t in zip(order[perm], index[perm], times[perm]):
        if stop is not None and stop():
            break
        due = origin + (t - first) / speed
        delay = due - pylsl.local_clock()
        if delay > 0:
            _time.sleep(delay)
        outlets[j].push_sample(plans[j][3][i], origin + (t - first))
        sent[plans[j][0]] += 1
    return {"streams": sent, "origin": origin, "speed": float(speed)}
