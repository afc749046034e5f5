"""Signals shaped at import (docs/method.md §9): streams cut from one file, matrix rows named,
signals renamed, for every format.

A reader plans each source as streams of signals (:class:`~robconf.importers.SourceStream`);
the options here then reshape what was planned, before anything is read or written:

- ``streams`` items ``NAME=FIELD[a:b]`` make stream ``NAME`` from elements ``a`` to ``b - 1``
  of signal ``FIELD`` (``NAME=FIELD`` the whole signal; ``NAME`` given several times gathers
  several fields). The source's stream is replaced by the streams cut from it; what no
  stream names is left out, with a note. A bimanual recording (one 26-wide matrix, two
  arms) becomes ``active=X[0:13]`` and ``passive=X[13:26]``.
- ``rows`` items ``FIELD:name=a:b,name=c:d`` name the elements of signal ``FIELD`` (the rows
  of a MATLAB k x T matrix, the columns of a T x k one): each range becomes a vector signal,
  each ``name=i`` a scalar one, plain names ``x,y,z`` one scalar each, in order (as many as
  the signal has). In a stream cut with ``FIELD[a:b]``, the rows count from ``a``.
- ``rename`` ``OLD=NEW`` (or ``STREAM/OLD=NEW``) renames a signal, after the two above.

Ranges are read by :func:`robconf._util.parse_range`, the syntax a spec's
``robot/X[7:10]`` uses too. ``units`` and ``scale`` name the signals as shaped here.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from .._util import split_range
from ..exceptions import DataError, UsageError
from .errors import OptionError
from .mat_records import RowName, parse_rows, valid_name

__all__ = ["FieldStream", "parse_streams", "parse_rows_options", "parse_rename", "shape_streams"]


@dataclass(frozen=True)
class FieldStream:
    """One ``NAME=[STREAM/]FIELD[a:b]`` item of ``streams``."""

    name: str
    stream: str | None
    field: str
    span: tuple[int, int] | None


def parse_streams(items: Sequence[str]) -> tuple[list[str], list[FieldStream]]:
    """(plain stream names, one per source; streams cut from fields).

    Raises
    ------
    OptionError
        A bad stream name or field range (naming ``streams``).
    """
    plain: list[str] = []
    fields: list[FieldStream] = []
    for item in items:
        name, sep, rest = (part.strip() for part in str(item).partition("="))
        if not valid_name(name):
            raise OptionError("streams", f"bad stream name {name!r}", "{streams}",
                              "use letters, digits, '_', '-' or '.'; NAME=FIELD[a:b] cuts a stream from a signal")
        if not sep:
            plain.append(name)
            continue
        try:
            target, span = split_range(rest)
        except UsageError as exc:
            raise OptionError("streams", f"{{streams}} {item!r}: {exc.what}", "{streams}",
                              "use NAME=FIELD or NAME=FIELD[START:STOP], 0-based with STOP excluded") from None
        stream, _, field = target.rpartition("/")
        if not valid_name(field) or (stream and not valid_name(stream)):
            raise OptionError("streams", f"{{streams}} {item!r}: bad field name {target!r}", "{streams}",
                              "use NAME=FIELD or NAME=STREAM/FIELD, e.g. arm=X[0:13]")
        fields.append(FieldStream(name, stream or None, field, span))
    return plain, fields


def parse_rows_options(items: str | Sequence[str] | None) -> tuple[str | None, dict[str, list[RowName]]]:
    """(the unscoped ``rows`` for a file of one matrix, or None; FIELD -> its row names).

    An item is scoped when it starts with ``FIELD:`` (a name, then ``:`` before any ``=``):
    ``X:pos=0:3,F=7:10``; ``pos=0:3,F=6:9`` and ``x,y,z`` are unscoped.

    Raises
    ------
    OptionError
        Two unscoped items, a field named twice, or bad row names.
    """
    if items is None:
        return None, {}
    unscoped: list[str] = []
    scoped: dict[str, list[RowName]] = {}
    for item in [items] if isinstance(items, str) else list(items):
        head, colon, rest = str(item).partition(":")
        if colon and "=" not in head and "," not in head:
            field = head.strip()
            if not valid_name(field.rpartition("/")[2]):
                raise OptionError("rows", f"{{rows}} {item!r}: bad field name {field!r}", "{rows}",
                                  "use FIELD:name=START:STOP,..., e.g. X:pos=0:3,F=7:10")
            if field in scoped:
                raise OptionError("rows", f"{{rows}} names the rows of {field} twice", "{rows}",
                                  "give one {rows} FIELD:... per matrix")
            scoped[field] = parse_rows(rest)
        else:
            unscoped.append(str(item))
    if len(unscoped) > 1:
        raise OptionError("rows", f"{len(unscoped)} {{rows}} without a FIELD: prefix", "{rows}",
                          "with several matrices, name each: {rows} X:pos=0:3 {rows} X_dot:vel=0:3")
    for text in unscoped:
        parse_rows(text)  # checked here, applied by the MATLAB reader
    return (unscoped[0] if unscoped else None), scoped


def parse_rename(mapping: Mapping[str, str]) -> dict[tuple[str | None, str], str]:
    """``{"OLD": "NEW", "STREAM/OLD": "NEW"}`` -> ``{(stream or None, old): new}``.

    Raises
    ------
    OptionError
        A name that cannot name a signal.
    """
    out: dict[tuple[str | None, str], str] = {}
    for key, new in mapping.items():
        stream, _, old = str(key).strip().rpartition("/")
        new = str(new).strip()
        if not valid_name(old) or (stream and not valid_name(stream)) or not valid_name(new):
            raise OptionError("rename", f"{{rename}} {key}={new}: bad signal name", "{rename}",
                              "use OLD=NEW or STREAM/OLD=NEW (letters, digits, '_', '-', '.')")
        out[(stream or None, old)] = new
    return out


# --------------------------------------------------------------------------- applying
#: how one output signal is taken from one input signal: whole (None), a range, one element
_Pick = tuple[str, str, "slice | int | None"]


def _width(s: Any, sig: str) -> int | None:
    """Elements per sample of a planned signal, when the reader knows it (None: not known
    before reading; checked on the first block)."""
    shape = s.shapes.get(sig)
    if shape is None:
        return None
    return 1 if len(shape) == 0 else int(shape[0])


def _check_span(s: Any, sig: str, start: int, stop: int, what: str, option: str) -> None:
    width = _width(s, sig)
    if width is not None and (len(s.shapes[sig]) == 0 or stop > width):
        have = "one value per sample" if len(s.shapes[sig]) == 0 else f"{width} elements (0 to {width - 1})"
        raise OptionError(option, f"{{{option}}} {what}: {sig} has {have}", s.source,
                          "ranges are 0-based with the end excluded")


def _take(values: np.ndarray, index: slice | int | None, where: str, sig: str) -> np.ndarray:
    arr = np.asarray(values)
    if index is None:
        return arr
    stop = index.stop if isinstance(index, slice) else index + 1
    if arr.ndim < 2 or arr.shape[1] < stop:
        width = "one value per sample" if arr.ndim < 2 else f"{arr.shape[1]} elements"
        raise DataError(f"signal {sig} has {width}, fewer than the {stop} the options name", where)
    return arr[:, index]


def _derived(s: Any, name: str, picks: list[_Pick]) -> Any:
    """A stream ``name`` whose signals are taken from the blocks of ``s`` by ``picks``."""
    src_blocks = s.blocks

    def blocks() -> Iterator[tuple[np.ndarray, dict[str, np.ndarray]]]:
        for time, values in src_blocks():
            yield time, {out: _take(values[sig], index, s.source, sig) for out, sig, index in picks}

    shapes = {}
    for out, sig, index in picks:
        if sig in s.shapes:
            inner = s.shapes[sig]
            if index is None:
                shapes[out] = inner
            elif isinstance(index, slice):
                shapes[out] = (index.stop - index.start, *inner[1:])
            else:
                shapes[out] = tuple(inner[1:])
    units = {out: s.units[sig] for out, sig, _i in picks if sig in s.units}
    if "time" in s.units:
        units["time"] = s.units["time"]
    return replace(s, name=name, signals=[out for out, _s, _i in picks], blocks=blocks, units=units,
                   shapes=shapes, skipped=list(s.skipped), notes=list(s.notes))


def _find(planned: list[Any], stream: str | None, field: str, option: str, item: str) -> Any:
    found = [s for s in planned if not s.table and field in s.signals and stream in (None, s.name)]
    if not found:
        have = "; ".join(f"{s.name}: {', '.join(s.signals)}" for s in planned if not s.table)
        raise OptionError(option, f"{{{option}}} {item}: no imported signal {field!r}", "{" + option + "}",
                          f"signals: {have}")
    if len(found) > 1:
        raise OptionError(option, f"{{{option}}} {item}: several streams hold {field!r} "
                          f"({', '.join(s.name for s in found)})", "{" + option + "}",
                          f"name the stream: {found[0].name}/{field}")
    return found[0]


def _cut_streams(planned: list[Any], fields: list[FieldStream]) -> list[Any]:
    """Replace each source stream named by ``fields`` with the streams cut from it."""
    by_name: dict[str, list[tuple[Any, FieldStream]]] = {}
    for f in fields:
        item = f"{f.name}={f.stream + '/' if f.stream else ''}{f.field}" + (f"[{f.span[0]}:{f.span[1]}]" if f.span
                                                                          else "")
        s = _find(planned, f.stream, f.field, "streams", item)
        if f.span is not None:
            _check_span(s, f.field, f.span[0], f.span[1], item, "streams")
        by_name.setdefault(f.name, []).append((s, f))
    out: list[Any] = []
    cut: dict[int, list[Any]] = {}
    for name, parts in by_name.items():
        sources = {id(s) for s, _f in parts}
        if len(sources) > 1:
            raise OptionError("streams", f"{{streams}} {name} gathers signals of several sources "
                              f"({', '.join(sorted({s.name for s, _f in parts}))})", "{streams}",
                              "a stream has one time base: cut each stream from one source")
        s = parts[0][0]
        picks: list[_Pick] = []
        for _s, f in parts:
            if any(p[0] == f.field for p in picks):
                raise OptionError("streams", f"{{streams}} {name} takes {f.field} twice", "{streams}")
            picks.append((f.field, f.field, None if f.span is None else slice(*f.span)))
        derived = _derived(s, name, picks)
        derived.notes.append(f"stream {name} cut from {s.name}: " + ", ".join(
            f"{sig}" + (f"[{i.start}:{i.stop}]" if isinstance(i, slice) else "") for _o, sig, i in picks))
        cut.setdefault(id(s), []).append(derived)
    for s in planned:
        if id(s) not in cut:
            out.append(s)
            continue
        used = {sig for d in cut[id(s)] for sig in d.signals}
        left = [sig for sig in s.signals if sig not in used]
        for d in cut[id(s)]:
            d.skipped.extend((f"{s.name}/{sig}", "in no stream cut from the source ({streams} NAME=FIELD)")
                             for sig in left)
        out.extend(cut[id(s)])
    return out


def _name_rows(planned: list[Any], scoped: dict[str, list[RowName]]) -> list[Any]:
    """Split each signal named by ``rows`` FIELD:... into the named signals."""
    hits: dict[int, dict[str, list[RowName]]] = {}
    for key, rows in scoped.items():
        stream, _, field = key.rpartition("/")
        matches = [s for s in planned if not s.table and field in s.signals and stream in ("", s.name)]
        if not matches:
            _find(planned, stream or None, field, "rows", key)  # raises, naming the signals there are
        for s in matches:
            hits.setdefault(id(s), {})[field] = rows
    out = []
    for s in planned:
        if id(s) not in hits:
            out.append(s)
            continue
        picks: list[_Pick] = []
        notes = []
        for sig in s.signals:
            named = hits[id(s)].get(sig)
            if named is None:
                picks.append((sig, sig, None))
                continue
            plain = not any(r.vector or r.start != i for i, r in enumerate(named))
            width = _width(s, sig)
            if plain and width is not None and width != len(named):
                raise OptionError("rows", f"{{rows}} {sig}: {len(named)} names for the {width} elements of {sig}",
                                  s.source, "name every element, or give ranges: name=START:STOP")
            for r in named:
                _check_span(s, sig, r.start, r.stop, f"{sig}:{r.name}", "rows")
                picks.append((r.name, sig, slice(r.start, r.stop) if r.vector else r.start))
            if width is not None and not plain:
                unnamed = width - sum(r.stop - r.start for r in named)
                if unnamed:
                    notes.append(f"{unnamed} of the {width} elements of {sig} are not named, so not imported")
        names = [p[0] for p in picks]
        dup = next((n for n in names if names.count(n) > 1), None)
        if dup is not None:
            raise OptionError("rows", f"{{rows}} makes a second signal {dup!r} in stream {s.name}", "{rows}",
                              "give the rows names no other signal of the stream has")
        derived = _derived(s, s.name, picks)
        derived.notes.extend(notes)
        out.append(derived)
    return out


def _rename(planned: list[Any], renames: dict[tuple[str | None, str], str]) -> list[Any]:
    for (stream, old), _new in renames.items():
        if not any(not s.table and old in s.signals and stream in (None, s.name) for s in planned):
            _find(planned, stream, old, "rename", f"{stream + '/' if stream else ''}{old}")
    out = []
    for s in planned:
        mine = {old: new for (stream, old), new in renames.items() if stream in (None, s.name) and old in s.signals}
        if s.table or not mine:
            out.append(s)
            continue
        picks: list[_Pick] = [(mine.get(sig, sig), sig, None) for sig in s.signals]
        names = [p[0] for p in picks]
        dup = next((n for n in names if names.count(n) > 1), None)
        if dup is not None:
            raise OptionError("rename", f"{{rename}} gives stream {s.name} two signals {dup!r}", "{rename}")
        out.append(_derived(s, s.name, picks))
    return out


def shape_streams(planned: list[Any], fields: list[FieldStream], scoped: dict[str, list[RowName]],
                  renames: dict[tuple[str | None, str], str]) -> list[Any]:
    """The planned streams cut (``streams`` NAME=FIELD), with rows named and signals renamed.

    Raises
    ------
    OptionError
        An option naming a signal no stream holds, a range beyond a signal's elements when
        the reader knows its width, names that collide.
    """
    if fields:
        planned = _cut_streams(planned, fields)
    if scoped:
        planned = _name_rows(planned, scoped)
    if renames:
        planned = _rename(planned, renames)
    return planned
