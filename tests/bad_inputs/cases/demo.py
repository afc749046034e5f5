"""Hostile inputs of `robconf demo`.

What each case asserts: tests/bad_inputs/cases/__init__.py.
"""

from . import case

CASES = [
    case("demo-no-samples", "demo --samples {d}/a-folder --out {d}/demo-out", 2, "UsageError",
         names=["{d}/a-folder", "--samples"], absent=["demo-out"]),
]
