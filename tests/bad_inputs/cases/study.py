"""Hostile inputs of `robconf study`.

What each case asserts: tests/bad_inputs/cases/__init__.py.
"""

from . import case

CASES = [
    case("study-text.h5", "study {d}/text.h5 -o {d}/study-out", 3, "DataError", names=["{d}/text.h5"],
         absent=["{d}/study-out"]),
    case("study-design-missing", "study {d}/good.h5 --design {d}/no-such.csv -o {d}/study-out", 2, "UsageError",
         names=["{d}/no-such.csv"], absent=["{d}/study-out"]),
]
