"""Hostile inputs of `robconf tune`.

What each case asserts: tests/bad_inputs/cases/__init__.py.
"""

from . import case

CASES = [
    case("tune-bad-place", "tune {d}/good.yaml {d}/good.h5 --vary nosuch.place=1:2:0.5 -o {d}/tune-out", 2,
         "UsageError", names=["nosuch"], absent=["{d}/tune-out"]),
    case("tune-text-log", "tune {d}/good.yaml {d}/text.h5 --vary c_thresh=0.5:0.7:0.1 -o {d}/tune-out", 3,
         "DataError", names=["{d}/text.h5"], absent=["{d}/tune-out"]),
]
