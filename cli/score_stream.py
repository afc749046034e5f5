"""``robconf score --stream``: JSON lines of samples on stdin, one JSON line per update step on stdout.

Kept apart from ``commands/score.py`` (which only dispatches here) so the stream mode's
wiring lives with the online scorer it runs.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Optional


def score_stream(task: Optional[Path], quiet: bool = False) -> None:
    """Run :func:`robconf.online.run_stream` on stdin/stdout with the spec ``task``.

    Raises
    ------
    UsageError
        No ``--task`` (a stream carries no spec); SpecError for an invalid spec.
    """
    from robconf.exceptions import UsageError
    from robconf.online import run_stream
    from robconf.spec import load_spec

    if task is None:
        raise UsageError("--stream needs --task", "robconf score --stream", "a stream of samples carries no task spec")
    spec = load_spec(Path(task))
    lines = iter(sys.stdin.readline, "")  # line by line as they arrive (no read-ahead on a pipe)
    counts = run_stream(spec, lines, sys.stdout, sys.stderr)
    if not quiet:
        print(f"robconf score --stream: {counts['lines']} lines, {counts['steps']} update steps, "
              f"{counts['skipped']} lines skipped", file=sys.stderr)
