"""Hostile inputs of `robconf inspect`.

What each case asserts: tests/bad_inputs/cases/__init__.py.
"""

from . import case

CASES = [
    case("inspect-text.h5", "inspect --json {d}/text.h5", 3, "DataError", names=["{d}/text.h5"]),
    case("inspect-trunc-half.h5", "inspect --json {d}/trunc-half.h5", 3, "DataError", names=["{d}/trunc-half.h5"]),
    case("inspect-time-nan.h5", "inspect --json {d}/time-nan.h5", 3, "DataError",
         names=["{d}/time-nan.h5", "/streams/robot/time"]),
    case("inspect-signal-strings.h5", "inspect --json {d}/signal-strings.h5", 3, "DataError",
         names=["{d}/signal-strings.h5", "/streams/robot/speed"]),
    case("inspect-gzip-bomb-signal.h5", "inspect --json {d}/gzip-bomb-signal.h5", 3, "DataError",
         names=["{d}/gzip-bomb-signal.h5", "/streams/robot/speed"]),
    case("inspect-stdin-garbage", "inspect -", 3, "DataError", names=["<stdin>"], stdin="text.h5"),
    case("inspect-stdin-empty", "inspect -", 3, "DataError", names=["<stdin>"], stdin="empty.h5"),
    case("inspect-fifo", "inspect {d}/fifo", 2, "UsageError", names=["{d}/fifo"]),
    case("inspect-missing", "inspect {d}/nope.h5", 2, "UsageError", names=["{d}/nope.h5"]),
    case("inspect-directory", "inspect {d}/a-folder", 2, "UsageError", names=["{d}/a-folder"]),
]
