"""Printing for commands: a JSON summary or a human view, errors never, progress on stderr."""

from __future__ import annotations

import contextlib
import json
import sys
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import Any

from robconf._json import jsonable
from robconf.exceptions import UsageError


def printable(text: Any) -> str:
    """One line with control characters escaped: text read from a file never drives the terminal."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in " ".join(str(text).split()))


#: the width of a console that is not a terminal (a file, a pipe): wide enough that nothing wraps
UNWRAPPED = 100_000


def console(stdout_taken: bool = False):
    """A rich console on stdout, or on stderr when stdout carries the output file.

    On a terminal lines fit its width; into a file or a pipe nothing is wrapped (``make demo >
    log`` keeps each file name whole, each table at its natural width).
    """
    from rich.console import Console

    stream = sys.stderr if stdout_taken else sys.stdout
    width = None if stream.isatty() else UNWRAPPED
    return Console(file=stream, highlight=False, soft_wrap=True, width=width)


def emit(
    summary: Mapping[str, Any],
    render: Callable[[Any], None] | None,
    *,
    json_out: bool = False,
    quiet: bool = False,
    output: str | None = None,
) -> None:
    """Print a command's result.

    Parameters
    ----------
    summary : mapping
        The machine-readable summary (printed with ``--json``).
    render : callable
        ``render(console)`` prints the human view.
    output : str, optional
        The command's output path; when it is ``-`` (the file goes to stdout) everything is
        printed on stderr instead.
    """
    stdout_taken = output == "-"
    if json_out:
        text = json.dumps(jsonable(summary), indent=None, sort_keys=False)
        print(text, file=sys.stderr if stdout_taken else sys.stdout)
        return
    if quiet or render is None:
        return
    render(console(stdout_taken))


def table(title: str, columns: Sequence[str], rows: Sequence[Sequence[Any]]) -> WrappedTable:
    """A table of plain values (floats to 4 significant digits) that never cuts a value: when
    it is wider than the terminal, the columns after the first go on in further blocks below
    (the first column repeated in each), and long text folds inside its cell."""
    return WrappedTable(title, [str(c) for c in columns], [[fmt(v) for v in row] for row in rows])


class WrappedTable:
    """A rich renderable: one table, or several blocks of columns when the width is short."""

    #: text longer than this folds onto further lines in its cell
    MAX_TEXT = 32

    def __init__(self, title: str, columns: list[str], cells: list[list[str]]):
        self.title, self.columns, self.cells = title, columns, cells

    def _width(self, j: int) -> int:
        values = [r[j] for r in self.cells if j < len(r)]
        numeric = bool(values) and all(_is_number(v) for v in values)
        widest = max([len(v) for v in values] + [1])
        head = max(len(w) for w in self.columns[j].split() or [""])
        return max(head, widest if numeric else min(widest, self.MAX_TEXT))

    def _block(self, title: str, cols: list[int], fold: bool = True) -> Any:
        from rich import box
        from rich.table import Table

        t = Table(title=title, title_justify="left", box=box.SIMPLE_HEAD, pad_edge=False)
        for j in cols:
            values = [r[j] for r in self.cells if j < len(r)]
            numeric = bool(values) and all(_is_number(v) for v in values)
            widest = max([len(v) for v in values] + [len(self.columns[j])])
            t.add_column(self.columns[j], justify="right" if numeric else "left", overflow="fold",
                         min_width=self._width(j) if fold else widest,
                         max_width=None if numeric or not fold else max(self._width(j), self.MAX_TEXT))
        for row in self.cells:
            t.add_row(*(row[j] if j < len(row) else "" for j in cols))
        return t

    def blocks(self, width: int) -> list[Any]:
        """The tables to print at ``width`` columns."""
        widths = [self._width(j) + 3 for j in range(len(self.columns))]
        if sum(widths) <= width or len(self.columns) < 2:
            return [self._block(self.title, list(range(len(self.columns))))]
        groups: list[list[int]] = []
        current: list[int] = []
        for j in range(1, len(self.columns)):
            if current and widths[0] + sum(widths[k] for k in current) + widths[j] > width:
                groups.append(current)
                current = []
            current.append(j)
        groups.append(current)
        return [self._block(self.title if i == 0 else f"{self.title} (continued)", [0, *g])
                for i, g in enumerate(groups)]

    def __rich_console__(self, console: Any, options: Any) -> Iterator[Any]:
        if options.max_width >= UNWRAPPED:  # a file or a pipe: one table of natural width, nothing folded
            yield self._block(self.title, list(range(len(self.columns))), fold=False)
            return
        yield from self.blocks(options.max_width)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return text in ("", "-")
    return True


def fmt(value: Any) -> str:
    if isinstance(value, float):
        return "nan" if value != value else f"{value:.4g}"
    return str(value)


@contextlib.contextmanager
def progress(description: str, *, quiet: bool = False) -> Iterator[Callable[[int, int], None]]:
    """A progress bar on stderr (only on a terminal, and not with --quiet).

    Yields the ``progress(done, total)`` callback library functions accept.
    """
    if quiet or not sys.stderr.isatty():
        yield lambda done, total: None
        return
    from rich.progress import Progress

    with Progress(transient=True, console=console(True)) as bar:
        task = bar.add_task(description, total=None)

        def update(done: int, total: int) -> None:
            bar.update(task, completed=done, total=total)

        yield update


def parse_key_values(items: Sequence[str], option: str) -> dict[str, str]:
    """``["a=1", "b=x"]`` -> ``{"a": "1", "b": "x"}``; a malformed item is bad usage."""
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise UsageError(f"{option} expects KEY=VALUE, got {item!r}", option)
        out[key.strip()] = value.strip()
    return out


def output_of(log: str, output: str | None, in_place: bool, command: str, *, optional: bool = False) -> str | None:
    """The command's output path: ``-o``, else the log itself with ``--in-place``.

    Raises
    ------
    UsageError
        Neither is given (unless ``optional``), or ``--in-place`` on stdin.
    """
    if output is None and in_place:
        if log == "-":
            raise UsageError("--in-place needs a file, not stdin", command)
        return log
    if output is None and not optional:
        raise UsageError("missing output file", command, "give -o OUT ('-' writes to stdout) or --in-place")
    return output
