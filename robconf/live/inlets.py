"""LSL inlets as robconf streams: resolution, channel mapping, clock correction, health.

A robconf stream (``robot``) is read from one LSL stream found by name or type. Its channels
become signals named as the XDF importer names them: the channel label sanitised by
:func:`robconf.importers.signal_name_from`, labels ``F[0]``, ``F[1]``, ... gathered into one
vector signal ``F`` (the CSV header rule), an unlabelled channel ``ch<i>``. An explicit map
(``{"robot/F_H": ["fx", "fy", "fz"]}``, labels or 0-based channel numbers) overrides that.

Every timestamp is moved onto this machine's LSL clock with the inlet's clock offset
(:meth:`pylsl.StreamInlet.time_correction`, refreshed while running). A stream whose clock
jumps (a sample not after the previous one, or ahead of it by more than the time between
their arrivals plus :data:`JUMP_TOLERANCE`) is re-based so its time continues from the
arrival of the sample, and a warning names the stream and the jump.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._logging import logger
from .._util import parse_address
from ..exceptions import DataError, UsageError
from ..importers import signal_name_from, stream_name_from
from ..importers.csv import _ELEMENT
from ._lsl import lsl

__all__ = ["JUMP_TOLERANCE", "Inlet", "channel_signals", "check_channels", "open_inlets", "parse_inputs",
           "parse_maps", "spec_streams"]

#: seconds a stream's clock may run ahead of the arrival of its samples before it counts as a jump
JUMP_TOLERANCE = 1.0
#: seconds between refreshes of an inlet's clock offset
OFFSET_REFRESH = 5.0


# --------------------------------------------------------------------------- mapping (no LSL needed)
def spec_streams(spec: Any) -> list[str]:
    """The streams a task spec's observations read (``robot`` of ``robot/F_H[2]``), sorted."""
    return sorted({parse_address(obs.signal)[0].partition("/")[0] for obs in spec.observations.values()})


def parse_inputs(items: Sequence[str], streams: Sequence[str]) -> dict[str, str]:
    """``["robot=KukaState"]`` -> ``{"robot": "KukaState"}``; each stream not given reads the
    LSL stream of its own name."""
    given: dict[str, str] = {}
    for item in items:
        name, sep, query = item.partition("=")
        name, query = name.strip(), query.strip()
        if not sep or not name or not query:
            raise UsageError(f"input {item!r} is not NAME=LSL_STREAM", "inputs", "e.g. robot=KukaState")
        if stream_name_from(name) != name:
            raise UsageError(f"bad stream name {name!r}", f"inputs {item}", "use letters, digits, '_', '-' or '.'")
        if "'" in query:
            raise UsageError(f"LSL stream name {query!r} contains a quote", f"inputs {item}")
        given[name] = query
    return {**{s: s for s in streams if s not in given}, **given}


def parse_maps(items: Sequence[str]) -> dict[str, list[str]]:
    """``["robot/F_H=fx,fy,fz"]`` -> ``{"robot/F_H": ["fx", "fy", "fz"]}`` (labels or channel numbers)."""
    out: dict[str, list[str]] = {}
    for item in items:
        address, sep, channels = item.partition("=")
        stream, slash, signal = address.strip().partition("/")
        names = [c.strip() for c in channels.split(",")]
        if not sep or not slash or not stream or not signal or not all(names):
            raise UsageError(f"map {item!r} is not STREAM/SIGNAL=CHANNEL[,CHANNEL...]", "maps",
                             "channels by label or 0-based number, e.g. robot/F_H=fx,fy,fz")
        out[f"{stream}/{signal_name_from(signal)}"] = names
    return out


def channel_signals(labels: Sequence[str | None], stream: str,
                    maps: Mapping[str, Sequence[str]] | None = None) -> dict[str, list[int]]:
    """Signal name -> channel numbers for one LSL stream bound to robconf stream ``stream``.

    Parameters
    ----------
    labels : sequence of str or None
        The channel labels of the LSL stream (``None`` or ``""`` where unlabelled).
    maps : mapping, optional
        ``"stream/signal"`` -> channel labels or numbers; entries of other streams are ignored.

    Raises
    ------
    DataError
        A mapped channel that the stream does not have.
    """
    names = [signal_name_from(lab) if lab else f"ch{i}" for i, lab in enumerate(labels)]
    signals: dict[str, list[int]] = {}
    elements: dict[str, dict[int, int]] = {}
    for i, lab in enumerate(labels):
        m = _ELEMENT.match(lab.strip()) if lab else None
        if m:
            elements.setdefault(signal_name_from(m["name"]), {})[int(m["i"])] = i
        else:
            signals.setdefault(names[i], [i])
    for name, members in elements.items():
        if sorted(members) == list(range(len(members))) and name not in signals:
            signals[name] = [members[k] for k in range(len(members))]
        else:
            for k, member in members.items():
                signals.setdefault(f"{name}_{k}", [member])
    index = {lab.strip(): i for i, lab in enumerate(labels) if lab}
    for address, channels in (maps or {}).items():
        sname, _, signal = address.partition("/")
        if sname != stream:
            continue
        cols: list[int] = []
        for ch in channels:
            col: int | None = int(ch) if ch.isdigit() else index.get(ch)
            if col is None or col >= len(labels):
                raise DataError(f"stream {stream!r} has no channel {ch!r} for {address}", f"map {address}",
                                f"its {len(labels)} channels: " + ", ".join(lab or f"#{i}" for i, lab in
                                                                            enumerate(labels)))
            cols.append(col)
        signals[signal] = cols
    return signals


def check_channels(spec: Any, stream: str, signals: Mapping[str, Sequence[int]], where: str) -> None:
    """Every signal the spec reads from ``stream`` exists with enough channels.

    Raises
    ------
    DataError
        A missing signal, an index past the signal's channels, or a ``distance_to_path``
        point whose channel count differs from the path's dimension.
    """
    for name, obs in spec.observations.items():
        address, idx = parse_address(obs.signal)
        sname, _, signal = address.partition("/")
        if sname != stream:
            continue
        if signal not in signals:
            raise DataError(f"no channel for {address} (read by observation {name!r})", where,
                            "signals found: " + ", ".join(sorted(signals)) + "; map one with STREAM/SIGNAL=CHANNEL")
        n = len(signals[signal])
        need = (idx[0].stop if isinstance(idx[0], slice) else idx[0] + 1) if idx else 0
        if idx and (n == 1 or need > n):
            raise DataError(f"{obs.signal} needs at least {need} channels, the stream gives {address} {n}",
                            where, "map more channels to it")
        path = getattr(obs, "path", None)
        if obs.op == "distance_to_path" and not isinstance(path, str) and path is not None and not idx:
            dim = np.shape(path)[-1]
            if n != dim:
                raise DataError(f"{address} has {n} channel(s) but observation {name!r} measures the distance "
                                f"to a {dim}-D path", where, f"map {dim} channels to it")


# --------------------------------------------------------------------------- one inlet
@dataclass
class Inlet:
    """One LSL inlet read as robconf stream :attr:`name`.

    Attributes
    ----------
    rows, times : list
        The samples accepted so far (channel rows and times on the local LSL clock), for the
        recording.
    stale : bool
        No sample for ``stale_after`` seconds (local clock).
    """

    name: str
    query: str
    inlet: Any
    labels: list[str | None]
    signals: dict[str, list[int]]
    units: dict[str, str]
    nominal_dt: float
    source_id: str = ""
    offset: float = 0.0
    shift: float = 0.0
    offset_time: float = -math.inf
    last_t: float | None = None
    last_arrival: float | None = None
    opened: float = 0.0
    stale: bool = False
    jumps: list[tuple[float, float]] = field(default_factory=list)
    bad_stamps: int = 0
    stale_spans: list[tuple[float, float]] = field(default_factory=list)
    rows: list[np.ndarray] = field(default_factory=list)
    times: list[float] = field(default_factory=list)

    @property
    def where(self) -> str:
        return f"inlet {self.name}={self.query}"

    def refresh_offset(self, now: float, timeout: float = 0.0) -> None:
        """Refresh the clock offset of the stream's host (kept when liblsl has no new estimate)."""
        if now - self.offset_time < OFFSET_REFRESH:
            return
        self.offset_time = now
        try:
            self.offset = float(self.inlet.time_correction(timeout=timeout))
        except Exception:  # a timeout or a lost stream: keep the last estimate  # noqa: BLE001
            logger.debug("%s: no new clock offset", self.where)

    def pull(self, now: float) -> list[tuple[float, dict[str, Any], np.ndarray]]:
        """The samples waiting in the inlet: ``(t, {stream/signal: value}, row)`` on the local clock."""
        chunk, stamps = self.inlet.pull_chunk(timeout=0.0)
        if not stamps:
            return []
        self.refresh_offset(now)
        data = np.asarray(chunk, dtype=np.float64).reshape(len(stamps), -1)
        out = []
        for ts, row in zip(stamps, data):
            stamp = float(ts) + self.offset
            if not math.isfinite(stamp):  # ±inf or NaN: no place on the clock (and would poison the re-basing)
                self._drop_stamp(stamp)
                continue
            t = self._continue(stamp, now)
            out.append((t, self.sample(row), row))
        if not out:
            return out
        if self.stale:
            self.stale = False
            assert self.last_arrival is not None
            self.stale_spans[-1] = (self.stale_spans[-1][0], out[0][0])
            logger.warning("%s: samples again after %.1f s of silence", self.where, now - self.last_arrival)
        self.last_arrival = now
        return out

    def _drop_stamp(self, stamp: float) -> None:
        """Drop a sample whose timestamp is not finite; the first is warned about, all are counted."""
        self.bad_stamps += 1
        if self.bad_stamps == 1:
            logger.warning("%s: sample stamped %s (not a finite time); dropped (counted from now on)",
                           self.where, stamp)

    def sample(self, row: np.ndarray) -> dict[str, Any]:
        """One channel row as ``{stream/signal: float or vector}``."""
        return {f"{self.name}/{sig}": (row[cols[0]] if len(cols) == 1 else row[cols])
                for sig, cols in self.signals.items()}

    def _continue(self, t: float, now: float) -> float:
        """``t`` re-based when the stream's clock jumped since its previous sample."""
        t += self.shift
        if self.last_t is not None:
            gap = now - self.last_arrival if self.last_arrival is not None else 0.0
            if t <= self.last_t or t - self.last_t > gap + JUMP_TOLERANCE:
                target = self.last_t + max(gap, self.nominal_dt)
                jump = t - target
                self.shift -= jump
                self.jumps.append((target, jump))
                logger.warning("%s: clock jumped %s by %.3f s at %.3f s; later samples shifted to continue "
                               "from their arrival", self.where, "back" if jump < 0 else "ahead", abs(jump), target)
                t = target
        self.last_t = t
        return t

    def check_stale(self, now: float, stale_after: float) -> None:
        """Mark the inlet stale (and warn once) when it has been silent for ``stale_after`` s."""
        since = self.last_arrival if self.last_arrival is not None else self.opened
        if not self.stale and now - since > stale_after:
            self.stale = True
            start = self.last_t if self.last_t is not None else now
            self.stale_spans.append((start, math.nan))
            logger.warning("%s: no sample for %.1f s; the grid steps on without it (its last value holds)",
                           self.where, now - since)

    def stream(self) -> dict[str, np.ndarray]:
        """The accepted samples as a robconf stream: ``time`` and one array per signal."""
        rows = np.array(self.rows, dtype=np.float64).reshape(len(self.rows), len(self.labels))
        out = {"time": np.array(self.times, dtype=np.float64)}
        for sig, cols in self.signals.items():
            out[sig] = rows[:, cols[0]] if len(cols) == 1 else rows[:, cols]
        return out


def _channel_info(info: Any) -> tuple[list[str | None], list[str | None]]:
    """Channel labels and units from an LSL stream's ``desc/channels``."""
    labels: list[str | None] = []
    units: list[str | None] = []
    ch = info.desc().child("channels").child("channel")
    while not ch.empty() and len(labels) < info.channel_count():
        labels.append(ch.child_value("label") or None)
        units.append(ch.child_value("unit") or None)
        ch = ch.next_sibling("channel")
    pad = info.channel_count() - len(labels)
    return labels + [None] * pad, units + [None] * pad


def resolve(query: str, timeout: float, where: str) -> Any:
    """The LSL stream named (or else typed) ``query``.

    Raises
    ------
    DataError
        None within ``timeout`` seconds; the message names the streams that were found.
    """
    pylsl = lsl()
    found = pylsl.resolve_bypred(f"name='{query}' or type='{query}'", 1, timeout)
    if not found:
        seen = pylsl.resolve_streams(min(1.0, timeout))
        names = ", ".join(sorted(f"{s.name()} (type {s.type()}, {s.channel_count()} ch)" for s in seen)) or "none"
        raise DataError(f"no LSL stream named or typed {query!r} within {timeout:g} s", where,
                        f"streams found: {names}")
    named = [s for s in found if s.name() == query]
    pick = (named or found)[0]
    if len(found) > 1:
        logger.warning("%s: %d LSL streams match %r; reading %s (source %s)", where, len(found), query,
                       pick.name(), pick.source_id() or "?")
    return pick


def open_inlets(spec: Any, inputs: Mapping[str, str], maps: Mapping[str, Sequence[str]] | None = None,
                timeout: float = 10.0) -> list[Inlet]:
    """Resolve and open one inlet per robconf stream, mapped and checked against the spec.

    Parameters
    ----------
    inputs : mapping
        Robconf stream name -> LSL stream name or type (:func:`parse_inputs`).
    maps : mapping, optional
        Explicit channel maps (:func:`parse_maps`).
    timeout : float
        Seconds to wait for each stream (resolution, then its full description and clock offset).
    """
    pylsl = lsl()
    inlets = []
    for name, query in inputs.items():
        where = f"inlet {name}={query}"
        info = resolve(query, timeout, where)
        inlet = pylsl.StreamInlet(info, max_buflen=30, recover=True)
        try:
            full = inlet.info(timeout=timeout)
        except Exception as exc:  # noqa: BLE001 - liblsl raises TimeoutError or LostError
            raise DataError(f"LSL stream {query!r} did not answer ({exc})", where) from None
        if full.channel_format() == pylsl.cf_string:
            raise DataError(f"LSL stream {full.name()!r} carries text (channel format string), not numbers", where,
                            "robconf scores numeric streams; send the values as float or int channels")
        labels, units = _channel_info(full)
        signals = channel_signals(labels, name, maps)
        check_channels(spec, name, signals, f"{where} ({len(labels)} channels: "
                       + ", ".join(lab or f"#{i}" for i, lab in enumerate(labels)) + ")")
        rate = float(full.nominal_srate())
        unit_of = {sig: str(units[cols[0]]) for sig, cols in signals.items() if units[cols[0]]}
        source = Inlet(name, query, inlet, labels, signals, unit_of, 1.0 / rate if rate > 0 else 1e-6,
                       str(full.source_id()))
        source.refresh_offset(pylsl.local_clock(), timeout=timeout)  # before the samples start to queue
        inlet.open_stream(timeout=timeout)
        source.opened = pylsl.local_clock()
        inlets.append(source)
    return inlets
