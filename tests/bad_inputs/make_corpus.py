"""Write the corpus of broken and hostile inputs that robconf must refuse cleanly.

Run as a script to write the files into a folder and list the cases::

    python tests/bad_inputs/make_corpus.py /tmp/corpus

The files are built by ``files.py``; the cases, one module per command, are in ``cases/``
(``cases/__init__.py`` says what a case asserts). ``tests/test_bad_inputs.py`` imports
:data:`CASES`, :data:`FILES` and :func:`write_corpus` from here.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

if __package__ in (None, ""):  # run as a script: make the package importable
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    __package__ = "bad_inputs"

from .cases import Case, all_cases  # noqa: E402
from .files import FILES, write_corpus  # noqa: E402

__all__ = ["Case", "CASES", "FILES", "write_corpus", "cases_for"]

CASES: list[Case] = all_cases()


def cases_for(commands: set[str] | None = None) -> list[Case]:
    """The cases, optionally only those of the given top-level commands."""
    return [c for c in CASES if commands is None or c.command in commands]


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print("usage: make_corpus.py FOLDER", file=sys.stderr)
        return 2
    folder = write_corpus(argv[0])
    listing = [
        {"id": c.id, "argv": [a.replace("{d}", str(folder)) for a in c.argv], "code": c.code, "error": c.error,
         "names": [n.replace("{d}", str(folder)) for n in c.names]}
        for c in CASES
    ]
    (folder / "cases.json").write_text(json.dumps(listing, indent=1))
    print(f"{len(FILES)} files and {len(CASES)} cases in {folder}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
