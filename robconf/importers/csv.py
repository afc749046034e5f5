"""CSV import: a header row, a sniffed delimiter, a time column or a fixed rate (docs/method.md §9).

What real files look like is read too: a header written as ``#`` comment lines (``# Labels:=
acc_x acc_y``, ``# Sampling Rate (Hz):= 100``, ``# Units:= m/s^2``, or ``# time x y z`` over
the data), and the multi-row header of a Vicon Nexus export (title, rate row, marker names
over their X/Y/Z columns, component row, units row; time from Frame and Sub Frame).

The file is read in blocks of bytes cut at line ends; each block is parsed by numpy's C
parser and appended to the log, so a file of any size is imported with bounded memory. When
numpy rejects a block, the block is parsed again cell by cell to say exactly which line and
column is wrong (ragged row, non-numeric cell); empty cells are missing values (NaN).
"""

from __future__ import annotations

import csv as _csv
import hashlib
import io
import os
import re
import warnings
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from .._logging import logger
from ..exceptions import DataError
from . import TIME_UNITS, SourceRecord, SourceStream, signal_name_from
from .errors import OptionError, SourceError

__all__ = ["plan_csv", "TIME_NAMES", "BLOCK_BYTES"]

#: header names (case-insensitive) taken as the time column when none is named
TIME_NAMES = ("time", "t", "timestamp", "time_s", "seconds", "sec", "stamp")
#: bytes parsed per block (about 100 000 rows of a typical sensor CSV)
BLOCK_BYTES = 8 * 1024 * 1024
_SAMPLE_BYTES = 64 * 1024
#: the longest header row read (a CSV of many thousands of columns)
_MAX_HEADER_BYTES = 64 * 1024 * 1024
_DELIMITERS = ",;\t| "
_UNIT = re.compile(r"^(?P<name>.*?)\s*[\[(](?P<unit>[^\])]*)[\])]\s*$")
_ELEMENT = re.compile(r"^(?P<name>.+?)\[(?P<i>\d+)\]$")


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _parse_header_name(raw: str) -> tuple[str, str | None, int | None]:
    """``"F[2] [N]"`` -> ("F", "N", 2); ``"Fx [N]"`` -> ("Fx", "N", None); ``"Fx"`` -> ("Fx", None, None)."""
    text = raw.strip()
    unit = None
    m = _UNIT.match(text)
    if m and m.group("name").strip() and not m.group("unit").strip().isdigit():
        text, unit = m.group("name").strip(), m.group("unit").strip() or None
    m = _ELEMENT.match(text)
    if m:
        return m.group("name").strip(), unit, int(m.group("i"))
    return text, unit, None


def _vicon_header(lines: list[str], layout: _Layout) -> bool:
    """Read a Vicon Nexus export header (title, rate, names over columns, Frame/Sub Frame
    and component row, units row) into ``layout``; False when ``lines`` are not one.

    The names row names each marker (or device) once, over its columns; the component row
    names the columns (``X,Y,Z`` of a marker, ``EMG1`` of a device). Columns are named
    ``marker[i] [unit]`` for markers (one 3-wide vector signal each), ``channel [unit]``
    otherwise, so the header parser gathers them as for any CSV.
    """
    if len(lines) < 5:
        return False
    rows = [next(_csv.reader([line]), []) for line in lines[:5]]
    title, rate, over, columns, units = rows
    if not (title and title[0].strip() and not _is_number(title[0]) and not any(c.strip() for c in title[1:])):
        return False
    if not (rate and _is_number(rate[0]) and not any(c.strip() for c in rate[1:])):
        return False
    if [c.strip().lower() for c in columns[:2]] != ["frame", "sub frame"]:
        return False
    layout.delimiter = ","
    layout.file_rate = (float(rate[0]), f"the rate row of the {title[0].strip()} header")
    width = len(columns)
    over = (over + [""] * width)[:width]
    units = (units + [""] * width)[:width]
    owners: list[str] = []
    current = ""
    for i in range(width):
        current = over[i].strip() or current
        owners.append(current)
    names = ["Frame", "Sub Frame"]
    axes = {"x": 0, "y": 1, "z": 2}
    for i in range(2, width):
        col, owner, unit = columns[i].strip(), owners[i], units[i].strip()
        span = [j for j in range(2, width) if owners[j] == owner]
        is_xyz = owner and [columns[j].strip().lower() for j in span] == ["x", "y", "z"]
        if is_xyz:
            name = f"{owner}[{axes[col.lower()]}]"
        elif not col:
            name = ""
        elif _is_number(col):
            name = f"{owner} {col}" if owner else f"column{i + 1}"
        else:
            name = col
        names.append(f"{name} [{unit}]" if name and unit else name)
    layout.names = names
    return True


def _rows_per_frame(data: list[str], split) -> int:
    """Rows of one frame (the first full one) of a Frame, Sub Frame export."""
    frames = []
    for line in data:
        cells = split(line)
        if len(cells) < 2 or not _is_number(cells[0]):
            break
        frames.append(float(cells[0]))
    if not frames:
        return 1
    counts = [frames.count(f) for f in sorted(set(frames))]
    return max(counts[1:-1] or counts)


class _Layout:
    """Where the header and the data start, and how cells are separated."""

    def __init__(self, path: Path):
        self.path = path
        # Read enough to hold the header and a few rows, however wide the header is.
        size = _SAMPLE_BYTES
        with open(path, "rb") as fh:
            sample = fh.read(size)
            while len(sample) == size and sample.count(b"\n") < 3 and size < _MAX_HEADER_BYTES:
                size *= 4
                fh.seek(0)
                sample = fh.read(size)
        if not sample.strip():
            raise DataError("CSV file is empty", str(path), "expected a header row and data rows")
        if b"\x00" in sample:
            raise SourceError("file is binary, not CSV text", str(path),
                              "name the format with {format} if it is not CSV")
        self.bom = sample.startswith(b"\xef\xbb\xbf")
        text = sample.decode("utf-8-sig", errors="replace")
        lines = text.splitlines()
        if len(sample) == size and lines:
            lines = lines[:-1]  # the last line of a cut sample may be partial
        # Leading '#' lines are comments (robconf export writes provenance there).
        header_line = next(
            (i for i, line in enumerate(lines) if line.strip() and not line.lstrip().startswith("#")), None
        )
        if header_line is None:
            raise DataError("CSV file has no header row", str(path), "expected a header row naming the columns")
        self.header_line = header_line
        header = lines[header_line]
        # "# units: a=N, b=m/s" is how robconf export records units; read them back.
        self.comment_units: dict[str, str] = {}
        #: "# key:= value" lines of a Simple Text Format header (rate, units, labels)
        self.comment_keys: dict[str, str] = {}
        spelled: dict[str, str] = {}
        for line in lines[:self.header_line]:
            text = line.lstrip("#").strip()
            if text.startswith("units:"):
                for item in text[len("units:"):].split(","):
                    key, sep, unit = item.partition("=")
                    if sep and key.strip() and unit.strip():
                        self.comment_units[key.strip()] = unit.strip()
            key, sep, value = text.partition(":=")
            if sep:
                self.comment_keys[key.strip().lower()] = value.strip()
                spelled[key.strip().lower()] = key.strip()
        self._spelled = spelled
        #: the file's own rate (samples per second) and the header line it comes from
        self.file_rate: tuple[float, str] | None = None
        #: (frame rate, rows per frame) when time comes from Frame and Sub Frame columns (Vicon Nexus)
        self.frames: tuple[float, int] | None = None
        self.names: list[str] = []
        if _vicon_header(lines[header_line:header_line + 5], self):
            header_line += 4
            self.header_line = header_line
            data = [line for line in lines[header_line + 1:] if line.strip()]
            self.frames = (self.file_rate[0] if self.file_rate else 0.0, _rows_per_frame(data, self._split))
        else:
            data = [line for line in lines[self.header_line + 1:self.header_line + 50] if line.strip()]
            self.delimiter = self._sniff(header, data)
            self.names = self._split(header)
            if all(_is_number(n) for n in self.names if n.strip()) and header_line > 0:
                # No header row: names (and rate, units) from the '#' lines above the data.
                self._names_from_comments(lines[:header_line], [header, *data], path)
        #: bytes of a data row, from the first rows (sizes the chunks of the log: an estimate)
        data = data[:50]
        self.row_bytes = max(1, sum(len(line.encode()) + 1 for line in data) // max(1, len(data)))
        # Byte offset of the first data line.
        offset = 3 if self.bom else 0
        with open(path, "rb") as fh:
            fh.seek(offset)
            for _ in range(self.header_line + 1):
                offset += len(fh.readline())
        self.data_offset = offset

    def _names_from_comments(self, comments: list[str], data: list[str], path: Path) -> None:
        """Column names of a file without a header row, from its '#' lines: a ``Labels:=``
        line (BITalino / BioSPPy Simple Text Format, with ``Units:=`` and ``Sampling Rate
        (Hz):=``), else a last comment line of as many words as there are columns
        (``# time x y z``). The data row read as a header becomes the first data row."""
        self.delimiter = self._sniff(data[0], data[1:])
        count = len(self._split(data[0]))
        labels = self.comment_keys.get("labels")
        names = self._split(labels) if labels is not None else []
        if len(names) != count and labels is not None:
            names = labels.split()
        if len(names) != count:
            last = comments[-1].lstrip("#").strip() if comments else ""
            names = last.split() if ":=" not in last else []
        if len(names) != count:
            return  # plan_csv refuses the file: its first row is numbers
        unit = self.comment_keys.get("units")
        units = [unit] * count if unit and len(unit.split()) != count else (unit.split() if unit else [None] * count)
        self.names = [f"{n} [{u}]" if u else n for n, u in zip(names, units)]
        self.header_line -= 1  # the data start on the line read as the header
        for key, value in self.comment_keys.items():
            if re.search(r"(sampl\w*|frame)\s*(rate|frequency)", key):
                try:
                    rate = float(value.split()[0])
                except (ValueError, IndexError):
                    continue
                if rate > 0 and np.isfinite(rate):
                    self.file_rate = (rate, f"'# {self._spelled[key]}:= {value}'")

    def _sniff(self, header: str, data: list[str]) -> str | None:
        sample = "\n".join([header, *data[:20]])
        try:
            dialect = _csv.Sniffer().sniff(sample, delimiters=_DELIMITERS)
            delim = dialect.delimiter
        except _csv.Error:
            counts = {d: header.count(d) for d in _DELIMITERS if d != " "}
            delim = max(counts, key=lambda d: counts[d]) if any(counts.values()) else ","
        # Space-separated text is split on runs of whitespace.
        return None if delim == " " else delim

    def _split(self, line: str) -> list[str]:
        if self.delimiter is None:
            return line.split()
        return next(_csv.reader([line], delimiter=self.delimiter, quotechar='"'))


def plan_csv(
    path: str | os.PathLike,
    stream: str,
    *,
    time_column: str | None = None,
    rate: float | None = None,
) -> SourceStream:
    """Plan the import of one CSV file as one stream.

    Parameters
    ----------
    path : path-like
        The CSV file; a header row, optionally preceded by ``#`` comment lines.
    stream : str
        The stream name.
    time_column : str, optional
        The header name (or 0-based index) of the time column, in seconds unless
        ``--unit time=...`` says otherwise. Default: a column named ``time``, ``t``,
        ``timestamp`` ... if there is one.
    rate : float, optional
        Samples per second when there is no time column (time = row / rate from 0).

    Raises
    ------
    OptionError
        No time column and no rate; both given; a named time column that is not there.
    DataError
        Empty file, no header, a header that is numbers, duplicate column names.
    """
    path = Path(path)
    layout = _Layout(path)
    raw_names = [n.strip() for n in layout.names]
    if all(_is_number(n) for n in raw_names if n):
        raise DataError(
            "the first row is numbers, not a header",
            f"{path}:{layout.header_line + 1}",
            "add a header row naming the columns",
        )
    parsed = []
    for i, raw in enumerate(raw_names):
        name, unit, element = _parse_header_name(raw)
        parsed.append((signal_name_from(name) if name.strip("._ ") else f"column{i + 1}", unit, element))
    keys = [raw or f"column{i + 1}" for i, raw in enumerate(raw_names)]
    dup = next((k for i, k in enumerate(keys) if k in keys[:i]), None)
    if dup is not None:
        raise DataError(f"duplicate column name {dup!r}", f"{path}:{layout.header_line + 1}",
                        "give every column its own name")

    notes: list[str] = []
    skipped: list[tuple[str, str]] = []
    frames = None
    if layout.file_rate is not None:
        own, where = layout.file_rate
        if rate is not None and abs(rate - own) > 0.01 * own:
            logger.warning(f"{path.name}: the given rate {rate:g} Hz differs from the file's own {own:g} Hz "
                           f"({where}); the given rate is used")
        if rate is None and time_column is None:
            rate = own
            if layout.frames is None:
                notes.append(f"rate {own:g} Hz from {where}")
    if layout.frames is not None and time_column is None:
        frames = (rate, layout.frames[1])
        skipped += [("column 'Frame'", "time comes from Frame and Sub Frame"),
                    ("column 'Sub Frame'", "time comes from Frame and Sub Frame")]
    time_index = None if frames else _time_index(path, raw_names, parsed, time_column, rate)
    if frames:
        assert rate is not None  # a Vicon header always has its rate row
        notes.append(f"time = ((Frame - 1) * {frames[1]} + Sub Frame) / {rate:g} Hz (the export's Frame, "
                     f"Sub Frame columns and rate row)")
        use_time = None
    elif time_index is not None and rate is not None:
        skipped.append((f"column {raw_names[time_index]!r}", f"time comes from the rate {rate:g} Hz"))
        notes.append(f"time = row / {rate:g} Hz from 0 s")
        use_time = None
    elif time_index is not None:
        notes.append(f"time from column {raw_names[time_index]!r}")
        use_time = time_index
    else:
        notes.append(f"time = row / {rate:g} Hz from 0 s")
        use_time = None

    # Signals: plain columns, and name[0], name[1], ... columns gathered into one vector.
    # A vector takes one unit: name[i] [UNIT] columns with the same unit (or none).
    signals: dict[str, list[int]] = {}
    units: dict[str, str] = {}
    elements: dict[str, dict[int, int]] = {}
    where = f"{path}:{layout.header_line + 1}"

    def add(name: str, cols: list[int], unit: str | None) -> None:
        if name in signals:
            a, b = raw_names[signals[name][0]], raw_names[cols[0]]
            raise DataError(f"columns {a!r} and {b!r} both become the signal {name!r}", where,
                            "rename one of the columns")
        signals[name] = cols
        if unit:
            units[name] = unit

    for i, (name, unit, element) in enumerate(parsed):
        if i == time_index or (frames and i < 2) or not raw_names[i]:
            if not raw_names[i] and i != time_index:
                skipped.append((f"column {i + 1}", "no name in the header"))
            continue
        if element is not None:
            if element in elements.setdefault(name, {}):
                add(name, [elements[name][element]], None)  # a repeated name[i]: refused as a collision
            elements[name][element] = i
        else:
            add(name, [i], unit)
    for name, members in elements.items():
        member_units = {parsed[c][1] for c in members.values()}
        if sorted(members) == list(range(len(members))) and name not in signals and len(member_units) == 1:
            add(name, [members[k] for k in range(len(members))], member_units.pop())
        else:
            for k, col in members.items():
                add(f"{name}_{k}", [col], parsed[col][1])
    for name, unit in layout.comment_units.items():
        if name in signals:
            units.setdefault(name, unit)
    if "time" in signals:
        raise SourceError(
            "a column is named 'time' but is not the time column",
            f"{path}:{layout.header_line + 1}",
            "rename it, or make it the time column with {time_column} time",
        )
    if not signals:
        raise DataError("CSV file has no signal columns besides time", str(path))
    time_unit = None
    if use_time is not None and parsed[use_time][1]:
        time_unit = parsed[use_time][1]
        if time_unit not in TIME_UNITS:
            raise DataError(
                f"time column unit {time_unit!r} is not a time unit",
                f"{path}:{layout.header_line + 1}",
                "one of: " + ", ".join(TIME_UNITS),
            )
        notes.append(f"time column in {time_unit}, converted to s")

    record = SourceRecord.of(path, "csv")
    reader = _BlockReader(path, layout, raw_names, use_time, rate, signals,
                          TIME_UNITS[time_unit] if time_unit else 1.0, record, frames)
    return SourceStream(
        name=stream,
        source=str(path),
        signals=list(signals),
        blocks=reader.blocks,
        units={**units, **({"time": time_unit} if time_unit else {})},
        attrs={"source_format": "csv", "delimiter": layout.delimiter or "whitespace"},
        skipped=skipped,
        notes=notes,
        record=record,
        work=max(1, path.stat().st_size),
        done=lambda: reader.bytes_read,
        # about this many rows (the chunks of the log are sized to it)
        samples=max(1, (path.stat().st_size - layout.data_offset) // layout.row_bytes),
    )


def _time_index(path: Path, raw: list[str], parsed: list, time_column: str | None, rate: float | None) -> int | None:
    if time_column is not None:
        if rate is not None:
            raise OptionError("rate", "give either {time_column} or {rate}, not both", "robconf import")
        for i, (r, p) in enumerate(zip(raw, parsed)):
            if time_column in (r, p[0]):
                return i
        if time_column.isdigit() and int(time_column) < len(raw):
            return int(time_column)
        raise OptionError("time_column", f"no column {time_column!r}", str(path), "columns: " + ", ".join(raw))
    found = next((i for i, p in enumerate(parsed) if p[0].lower() in TIME_NAMES), None)
    if found is None and rate is None:
        raise OptionError(
            "rate",
            "no time column",
            str(path),
            "name it with {time_column} COLUMN, or give the sampling rate with {rate} HZ",
        )
    return found


class _BlockReader:
    """Parses the data rows block by block, hashing the bytes as they are read."""

    def __init__(self, path, layout, names, time_index, rate, signals, time_factor, record, frames=None):
        self.path = path
        self.layout = layout
        self.names = names
        self.ncols = len(names)
        self.time_index = time_index
        self.rate = rate
        self.signals = signals
        self.time_factor = time_factor
        self.record = record
        self.frames = frames
        self.bytes_read = 0

    def _chunks(self) -> Iterator[tuple[int, str]]:
        """(line number of the first line, text) per block of bytes cut at a line end."""
        digest = hashlib.sha256()
        line_no = self.layout.header_line + 2
        with open(self.path, "rb") as fh:
            digest.update(fh.read(self.layout.data_offset))
            rest = b""
            while True:
                data = fh.read(BLOCK_BYTES)
                if not data:
                    break
                digest.update(data)
                self.bytes_read = fh.tell()
                data = rest + data
                cut = data.rfind(b"\n")
                if cut < 0:
                    rest = data
                    continue
                rest = data[cut + 1:]
                text = data[:cut + 1].decode("utf-8", errors="replace")
                yield line_no, text
                line_no += text.count("\n")
            if rest.strip():
                yield line_no, rest.decode("utf-8", errors="replace") + "\n"
        self.record.sha256 = digest.hexdigest()

    @staticmethod
    def _data_lines(line_no: int, text: str) -> tuple[list[str], list[int]]:
        """The data lines of a block (blank and '#' lines dropped) and their line numbers."""
        lines = text.split("\n")[:-1]
        keep = [i for i, line in enumerate(lines) if line.strip() and not line.lstrip().startswith("#")]
        return [lines[i].rstrip("\r") for i in keep], [line_no + i for i in keep]

    def blocks(self) -> Iterator[tuple[np.ndarray, dict[str, np.ndarray]]]:
        row = 0
        prev_time = -np.inf
        prev_line = 0
        for line_no, text in self._chunks():
            values = self._parse(line_no, text)
            if not len(values):
                continue
            if self.frames is not None:
                sample_rate, per_frame = self.frames  # the rate row is the rate of the rows (samples)
                time = ((values[:, 0] - 1) * per_frame + values[:, 1]) / sample_rate
            elif self.time_index is not None:
                time = values[:, self.time_index] * self.time_factor
                steps = np.diff(np.concatenate(([prev_time], time)))
                if not (np.isfinite(time).all() and (steps > 0).all()):
                    self._time_error(time, prev_time, prev_line, self._data_lines(line_no, text)[1])
                prev_time, prev_line = time[-1], self._last_line(line_no, text)
            else:
                time = (row + np.arange(len(values))) / self.rate
            row += len(values)
            yield time, {name: (values[:, cols[0]] if len(cols) == 1 else values[:, cols])
                         for name, cols in self.signals.items()}

    @staticmethod
    def _last_line(line_no: int, text: str) -> int:
        """Line number of the last non-blank line of a block (for messages only)."""
        body = text.rstrip()
        return line_no + body.count("\n")

    def _parse(self, line_no: int, text: str) -> np.ndarray:
        # Fast path: numpy's C parser on the whole block. It skips empty lines only, so a
        # block with comments, blank-looking or bad lines goes to the cell-by-cell parser,
        # which skips what should be skipped and names what is wrong.
        try:
            with warnings.catch_warnings():  # a block of only empty lines is not worth a warning
                warnings.simplefilter("ignore", UserWarning)
                values = np.loadtxt(io.StringIO(text), delimiter=self.layout.delimiter, dtype=np.float64, ndmin=2,
                                    comments=None, quotechar='"')
            if values.shape[1] == self.ncols or values.size == 0:
                return values.reshape(-1, self.ncols) if values.size == 0 else values
        except ValueError:
            pass
        rows, numbers = self._data_lines(line_no, text)
        return self._parse_slowly(rows, numbers)

    def _parse_slowly(self, rows: list[str], line_numbers: list[int]) -> np.ndarray:
        """Cell by cell: empty cells are NaN; the first bad row or cell is an error."""
        out = np.empty((len(rows), self.ncols), dtype=np.float64)
        delim = self.layout.delimiter
        split = (lambda text: text.split()) if delim is None else (
            lambda text: next(_csv.reader(io.StringIO(text), delimiter=delim, quotechar='"'), [])
        )
        for r, (text, line) in enumerate(zip(rows, line_numbers)):
            cells = split(text)
            if len(cells) != self.ncols:
                raise DataError(
                    f"row has {len(cells)} cells, the header has {self.ncols}",
                    f"{self.path}:{line}",
                    "every row needs one value per column (leave a cell empty for a missing value)",
                )
            for c, cell in enumerate(cells):
                cell = cell.strip()
                if not cell:
                    out[r, c] = np.nan
                    continue
                try:
                    out[r, c] = float(cell)
                except ValueError:
                    decimal_comma = re.fullmatch(r"[-+]?\d+,\d+", cell) is not None
                    raise DataError(
                        f"non-numeric cell {cell[:40]!r}",
                        f"{self.path}:{line}, column {self.names[c]!r}",
                        "decimal commas are not read; save the file with decimal points" if decimal_comma
                        else "robconf imports numeric columns only; remove or recode text columns",
                    ) from None
        return out

    def _time_error(self, time: np.ndarray, prev: float, prev_line: int, line_numbers: list[int]) -> None:
        col = self.names[self.time_index]
        bad = ~np.isfinite(time)
        if bad.any():
            i = int(np.argmax(bad))
            raise DataError("time is missing or not finite", f"{self.path}:{line_numbers[i]}, column {col!r}",
                            "every row needs a time")
        steps = np.diff(np.concatenate(([prev], time)))
        if (steps <= 0).any():
            i = int(np.argmax(steps <= 0))
            before = line_numbers[i - 1] if i > 0 else prev_line
            what = "time goes backwards" if steps[i] < 0 else "time repeats"
            raise DataError(
                f"{what} ({time[i]:.9g} s after {time[i] - steps[i]:.9g} s on line {before})",
                f"{self.path}:{line_numbers[i]}, column {col!r}",
                "times must be strictly increasing; sort the rows or split the file",
            )
