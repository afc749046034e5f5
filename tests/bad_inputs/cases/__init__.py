"""The cases of the hostile-input corpus, one module per command.

A case is a command line (``{d}`` is the corpus folder, whose files ``tests/bad_inputs/files.py``
writes) and what robconf must answer: the exit code (2 bad usage or spec, 3 bad data), the
robconf exception class behind the message (a subclass passes: a case expecting ``UsageError``
accepts a ``ParameterError``; ``None`` for errors that are not robconf's own classes, e.g. the
native-crash handler), and what the one-line message must *name*: the file (``{d}/text.h5``),
the dataset (``/streams/robot/time``), the option (``--c-thresh``), the place in a spec
(``components.motion.enabled_when``) or the offending value (``'__import__'``). The wording
around those names is free to change. ``absent`` lists paths that must not exist afterwards;
``stdin`` names a corpus file fed on stdin (for ``-`` inputs).

``tests/test_bad_inputs.py`` runs every case and also checks, for all of them: one line on
stderr starting with ``error: ``, no traceback, nothing on stdout, bounded time and memory, and
every corpus file unchanged.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass

#: one module per command (``imports`` is ``robconf import``; ``live`` holds live and replay)
MODULES = ("validate", "inspect", "simulate", "report", "score", "roles", "spec", "imports", "export",
           "calibrate", "reactions", "orientation", "batch", "live", "demo", "evaluate", "study", "tune")


@dataclass(frozen=True)
class Case:
    """One hostile input and what robconf must answer."""

    id: str
    argv: tuple[str, ...]
    code: int
    #: the robconf exception class (or a base of it) behind the message; None: not a robconf error
    error: str | None
    #: what the message names ({d}: the corpus folder)
    names: tuple[str, ...]
    #: paths (``{d}``-relative) that must not exist after the run
    absent: tuple[str, ...] = ()
    #: corpus file fed on stdin (for ``-`` inputs)
    stdin: str | None = None

    @property
    def command(self) -> str:
        """The top-level command the case exercises (for the coverage check)."""
        return self.argv[0]


def case(id: str, argv: str | list[str], code: int, error: str | None, *, names: list[str],  # noqa: A002
         absent: list[str] = (), stdin: str | None = None) -> Case:
    """A case; ``argv`` as one string is split on whitespace (a list keeps arguments with spaces)."""
    return Case(id, tuple(argv.split()) if isinstance(argv, str) else tuple(argv), code, error, tuple(names),
                tuple(absent), stdin)


def all_cases() -> list[Case]:
    """Every case of every command module, in the order of MODULES."""
    cases: list[Case] = []
    for name in MODULES:
        cases += importlib.import_module(f"{__name__}.{name}").CASES
    return cases
