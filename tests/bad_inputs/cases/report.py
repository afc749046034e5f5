"""Hostile inputs of `robconf report`.

What each case asserts: tests/bad_inputs/cases/__init__.py.
"""

from . import case

CASES = [
    case("report-text.h5", "report {d}/text.h5 -o {d}/r.html", 3, "DataError",
         names=["{d}/text.h5"], absent=["r.html"]),
    case("report-trunc-half.h5", "report {d}/trunc-half.h5 -o {d}/r.html", 3, "DataError",
         names=["{d}/trunc-half.h5"], absent=["r.html"]),
    case("report-gzip-bomb-signal.h5", "report {d}/gzip-bomb-signal.h5 -o {d}/r.html", 3, "DataError",
         names=["{d}/gzip-bomb-signal.h5", "/streams/robot/speed"], absent=["r.html"]),
    case("report-external-link.h5", "report {d}/external-link.h5 -o {d}/r.html", 3, "DataError",
         names=["{d}/external-link.h5", "/streams/robot/speed"], absent=["r.html"]),
    case("report-time-nan.h5", "report {d}/time-nan.h5 -o {d}/r.html", 3, "DataError",
         names=["{d}/time-nan.h5", "/streams/robot/time"], absent=["r.html"]),
    case("report-out-missing-dir", "report {d}/good.h5 -o {d}/no/r.html", 2, "UsageError",
         names=["{d}/no"], absent=["no"]),
    case("report-out-dir", "report {d}/good.h5 -o {d}/a-folder", 2, "UsageError", names=["{d}/a-folder"]),
    case("report-out-stdout", "report {d}/good.h5 -o -", 2, "UsageError", names=["-o -"]),
    case("report-out-is-input", "report {d}/good.h5 -o {d}/good.h5", 2, "UsageError",
         names=["{d}/good.h5", "--in-place"]),
    case("report-out-unwritable", "report {d}/good.h5 -o /proc/robconf-corpus-report.html", 2, "UsageError",
         names=["/proc"]),
]
