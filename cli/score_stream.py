"""``robconf score --stream``: JSON lines of samples on stdin, one JSON line per update step on stdout.

Kept apart from ``commands/score.py`` (which only dispatches here) so the stream mode's
wiring lives with the online scorer it runs.
"""

from __future__ import annotations

import sys
from pathlib import Path


def score_stream(task: Path | None, quiet: bool = False, **unused: object) -> None:
    """Run :func:`robconf.scoring.online.run_stream` on stdin/stdout with the spec ``task``.

    ``unused`` are the other options of ``robconf score`` (LOG, ``-o``, ``--plot`` ...): none
    of them applies to a stream, so giving one is bad usage rather than silently ignored.

    Raises
    ------
    UsageError
        No ``--task`` (a stream carries no spec), or an option that needs a log; SpecError
        for an invalid spec.
    """
    from robconf.exceptions import UsageError
    from robconf.scoring.online import run_stream
    from robconf.scoring.spec import read_spec

    # --json is what the stream mode prints anyway; everything else needs a log
    given = [name for name, value in unused.items() if value not in (None, False) and name.lstrip("-") != "json"]
    if given:
        raise UsageError(f"--stream reads samples from stdin and writes steps to stdout; {given[0]} does not apply",
                         "robconf score --stream", "give only --task (and --quiet)")
    if task is None:
        raise UsageError("--stream needs --task", "robconf score --stream", "a stream of samples carries no task spec")
    spec = read_spec(Path(task))
    lines = iter(sys.stdin.readline, "")  # line by line as they arrive (no read-ahead on a pipe)
    counts = run_stream(spec, lines, sys.stdout, sys.stderr)
    if not quiet:
        print(f"robconf score --stream: {counts['lines']} lines, {counts['steps']} update steps, "
              f"{counts['skipped']} skipped, {counts['restarts']} restarts after a time jump", file=sys.stderr)
