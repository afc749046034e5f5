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


def console(stdout_taken: bool = False):
    """A rich console on stdout, or on stderr when stdout carries the output file."""
    from rich.console import Console

    return Console(stderr=stdout_taken, highlight=False, soft_wrap=True)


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


def table(title: str, columns: Sequence[str], rows: Sequence[Sequence[Any]]):
    """A rich table of plain values (floats to 4 significant digits)."""
    from rich.table import Table

    t = Table(title=title, title_justify="left")
    for col in columns:
        t.add_column(str(col))
    for row in rows:
        t.add_row(*(fmt(v) for v in row))
    return t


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
