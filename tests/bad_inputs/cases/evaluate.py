"""Hostile inputs of `robconf evaluate`.

What each case asserts: tests/bad_inputs/cases/__init__.py.
"""

from . import case

CASES = [
    case("evaluate-text.h5", "evaluate {d}/text.h5", 3, "DataError", names=["{d}/text.h5"]),
    case("evaluate-no-roles", "evaluate {d}/good.h5", 3, "DataError", names=["{d}/good.h5", "/roles"]),
    case("evaluate-truth-missing", "evaluate {d}/good.h5 --truth {d}/no-such.csv", 2, "UsageError",
         names=["{d}/no-such.csv"]),
    case("evaluate-within-zero", "evaluate {d}/good.h5 --within 0", 2, "UsageError", names=["within"]),
    case("evaluate-out-is-input", "evaluate {d}/good.h5 -o {d}/good.h5", 2, "UsageError",
         names=["{d}/good.h5"]),
]
