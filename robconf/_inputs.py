"""The files a command has read, so its output never overwrites one of them.

A command reads more than its log: a task spec, a model file, a calibration file. Writing
the output over any of them would destroy an input the user did not ask to change. The
command line turns tracking on for each command (:func:`start`); the readers note the files
they open (:func:`note`); :func:`robconf.io.write_result` refuses a destination that is one
of them. Library use outside the command line tracks nothing.
"""

from __future__ import annotations

import os

__all__ = ["start", "stop", "note", "paths"]

_TRACKED: list[str] | None = None


def start() -> None:
    """Begin tracking for one command (forgets what an earlier command read)."""
    global _TRACKED
    _TRACKED = []


def stop() -> None:
    """End tracking (the command finished)."""
    global _TRACKED
    _TRACKED = None


def note(path: str | os.PathLike) -> None:
    """Record a file read by the running command (no-op when not tracking).

    Parameters
    ----------
    path : path-like
        The file read.
    """
    if _TRACKED is not None and str(path) not in ("", "-"):
        _TRACKED.append(str(path))


def paths() -> list[str]:
    """The files read so far by the running command.

    Returns
    -------
    list of str
        Their paths, in the order first read.
    """
    return list(_TRACKED or [])
