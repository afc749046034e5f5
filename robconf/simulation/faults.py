"""Sensor faults applied to a simulated log (any scenario), recorded in ``/truth/faults``.

Real recordings have dead sensors; a robot must notice them (docs/method.md §4.1 sensor health). A fault
is written ``KIND=SIGNAL@START:END`` (``frozen``, ``stuck``, ``dropout``) or
``drift=STREAM:RATE``:

- ``frozen``: from START to END (s) the signal repeats its last sample before START (a
  driver re-sending its last frame);
- ``stuck``: from START to END it reads zero in every element (a dead amplifier stuck at
  its zero output);
- ``dropout``: from START to END it is NaN (a floating-point signal only);
- ``drift``: the clock of a stream (named as ``stream`` or by one of its signals,
  ``stream/signal``) runs fast by RATE seconds per second (slow for a negative RATE, above
  −0.5): each sample time t becomes t + RATE·(t − t_0), t_0 the stream's first sample.

``/truth/faults`` is a table with one row per fault: ``kind``, ``signal``, ``start``, ``end``
(NaN for a drift) and ``rate`` (NaN unless a drift).
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..exceptions import UsageError
from ..logdata import LogData, Table

__all__ = ["FAULT_KINDS", "Fault", "parse_fault", "apply_faults"]

FAULT_KINDS = ("frozen", "stuck", "dropout", "drift")
_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_SPAN = re.compile(rf"^(?P<signal>[^@\s]+)@(?P<start>{_NUMBER}):(?P<end>{_NUMBER})$")
_DRIFT = re.compile(rf"^(?P<signal>[^:\s]+):(?P<rate>{_NUMBER})$")
_FORMS = "frozen|stuck|dropout=STREAM/SIGNAL@START:END or drift=STREAM:RATE"


@dataclass(frozen=True)
class Fault:
    """One sensor fault.

    Parameters
    ----------
    kind : {"frozen", "stuck", "dropout", "drift"}
        What the sensor does (docs/score.md, "Sensor faults in simulated logs").
    signal : str
        ``stream/signal`` (a drift: a stream, or a signal of it).
    start, end : float
        The span, s (NaN for a drift).
    rate : float
        Clock drift, s per s (NaN unless a drift).
    """

    kind: str
    signal: str
    start: float = math.nan
    end: float = math.nan
    rate: float = math.nan

    def __str__(self) -> str:
        if self.kind == "drift":
            return f"drift={self.signal}:{self.rate:g}"
        return f"{self.kind}={self.signal}@{self.start:g}:{self.end:g}"


def parse_fault(text: str) -> Fault:
    """A fault from its text, ``frozen=robot/operator_force@10:20`` or ``drift=laser:0.01``.

    Parameters
    ----------
    text : str
        ``KIND=STREAM/SIGNAL@START:END`` or ``drift=STREAM:RATE``.

    Returns
    -------
    Fault
        The parsed fault.

    Raises
    ------
    UsageError
        The text is not one of the forms, END is not after START, or the rate is out of range.
    """
    where = f"fault {text!r}"
    kind, sep, rest = str(text).partition("=")
    kind = kind.strip()
    if not sep or kind not in FAULT_KINDS:
        raise UsageError(f"unknown fault kind {kind!r}" if sep else "a fault is KIND=...", where, _FORMS)
    if kind == "drift":
        m = _DRIFT.match(rest.strip())
        if not m:
            raise UsageError("a drift is STREAM:RATE", where, _FORMS)
        rate = float(m["rate"])
        if not -0.5 < rate < 0.5:
            raise UsageError(f"drift rate must be between -0.5 and 0.5 s per s, got {rate:g}", where,
                             "0.001 is a clock running 1 ms fast per second")
        return Fault("drift", m["signal"], rate=rate)
    m = _SPAN.match(rest.strip())
    if not m:
        raise UsageError(f"a {kind} fault is STREAM/SIGNAL@START:END", where, _FORMS)
    start, end = float(m["start"]), float(m["end"])
    if not end > start:
        raise UsageError(f"the fault's end ({end:g} s) must be after its start ({start:g} s)", where)
    return Fault(kind, m["signal"], start, end)


def _target(log: LogData, fault: Fault) -> tuple[str, str | None]:
    stream, _, signal = fault.signal.partition("/")
    where = f"fault {fault}"
    if stream not in log.streams:
        raise UsageError(f"the log has no stream {stream!r}", where, "streams: " + ", ".join(log.streams))
    if fault.kind == "drift" and not signal:
        return stream, None
    if signal not in log.streams[stream].signals:
        raise UsageError(f"stream {stream!r} has no signal {signal!r}", where,
                         "signals: " + ", ".join(log.streams[stream].signals))
    return stream, signal


def _apply(log: LogData, fault: Fault) -> None:
    stream_name, signal = _target(log, fault)
    stream = log.streams[stream_name]
    t = stream.time
    if fault.kind == "drift":
        stream.time = t + fault.rate * (t - t[0])
        return
    assert signal is not None  # span faults name a signal (checked in _target)
    values = stream.signals[signal]
    span = (t >= fault.start) & (t <= fault.end)
    if not span.any():
        raise UsageError(f"no sample of {fault.signal} in {fault.start:g}-{fault.end:g} s", f"fault {fault}",
                         f"the stream runs {t[0]:g}-{t[-1]:g} s")
    values = values.copy()
    if fault.kind == "frozen":
        first = int(np.flatnonzero(span)[0])
        values[span] = values[max(first - 1, 0)]
    elif fault.kind == "stuck":
        values[span] = 0
    else:
        if not np.issubdtype(values.dtype, np.floating):
            raise UsageError(f"a dropout needs a floating-point signal, {fault.signal} is {values.dtype}",
                             f"fault {fault}", "freeze it instead (frozen=...)")
        values[span] = np.nan
    stream.signals[signal] = values


def apply_faults(log: LogData, faults: Sequence[Fault | str]) -> LogData:
    """Apply faults in order (in place) and record them in ``log.truth["faults"]``.

    Parameters
    ----------
    log : LogData
        The simulated log.
    faults : sequence of Fault or str
        Faults, or their text (:func:`parse_fault`).

    Returns
    -------
    LogData
        ``log`` itself, changed.

    Raises
    ------
    UsageError
        A fault that does not parse, names a stream or signal the log does not have, or
        covers no sample.
    """
    parsed = [f if isinstance(f, Fault) else parse_fault(f) for f in faults]
    for fault in parsed:
        _apply(log, fault)
    log.truth["faults"] = Table({
        "kind": np.array([f.kind for f in parsed], dtype=object),
        "signal": np.array([f.signal for f in parsed], dtype=object),
        "start": np.array([f.start for f in parsed], dtype=np.float64),
        "end": np.array([f.end for f in parsed], dtype=np.float64),
        "rate": np.array([f.rate for f in parsed], dtype=np.float64),
    })
    return log
