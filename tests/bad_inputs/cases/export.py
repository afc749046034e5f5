"""Hostile inputs of `robconf export`.

What each case asserts: tests/bad_inputs/cases/__init__.py.
"""

from . import case

CASES = [
    case("export-out-symlink-to-input", "export {d}/good.h5 -g robot -o {d}/link-to-good.h5", 2, "UsageError",
         names=["{d}/link-to-good.h5", "--in-place"]),
    case("export-stdout-no-group", "export {d}/good.h5 -g nope -o -", 3, "DataError", names=["{d}/good.h5", "'nope'"]),
    case("export-confidence-huge", "export {d}/confidence-huge.h5 -g confidence -o {d}/o.csv", 3, "DataError",
         names=["{d}/confidence-huge.h5", "/confidence/C"]),
    case("export-not-hdf5", "export {d}/text.h5 -g robot -o {d}/o.csv", 3, "DataError",
         names=["{d}/text.h5"], absent=["o.csv"]),
    case("export-no-group", "export {d}/good.h5 -g nope -o {d}/o.csv", 3, "DataError",
         names=["{d}/good.h5", "'nope'"], absent=["o.csv"]),
    case("export-path-traversal", "export {d}/good.h5 -g ../../etc -o {d}/o.csv", 3, "DataError",
         names=["{d}/good.h5", "'../../etc'"], absent=["o.csv"]),
    case("export-out-is-input", "export {d}/good.h5 -g robot -o {d}/good.h5", 2, "UsageError",
         names=["{d}/good.h5", "--in-place"]),
    case("export-out-dir", "export {d}/good.h5 -g robot -o {d}/a-folder", 2, "UsageError", names=["{d}/a-folder"]),
    case("export-out-unwritable", "export {d}/good.h5 -g robot -o /proc/robconf-corpus.csv", 2, "UsageError",
         names=["/proc"]),
    case("export-bad-format", "export {d}/good.h5 -g robot --format exe -o {d}/o.csv", 2, "UsageError",
         names=["--format", "'exe'"]),
    case("export-huge-shape", "export {d}/huge-shape-signal.h5 -g robot -o {d}/o.csv", 3, "DataError",
         names=["{d}/huge-shape-signal.h5", "/streams/robot/F_R"]),
]
