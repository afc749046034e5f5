"""Hostile inputs of `robconf live` and `robconf replay`.

What each case asserts: tests/bad_inputs/cases/__init__.py.
"""

from . import case

CASES = [
    case("live-spec-deep", "live --task {d}/spec-deep.yaml", 2, "SpecError", names=["{d}/spec-deep.yaml"]),
    case("live-record-no-folder", "live --task {d}/good.yaml --record {d}/no-such-dir/r.h5", 2, "UsageError",
         names=["{d}/no-such-dir"]),
    case("live-bad-map", "live --task {d}/good.yaml --map robot-F_H", 2, "UsageError", names=["'robot-F_H'"]),
    case("live-bad-input", "live --task {d}/good.yaml --in robot", 2, "UsageError", names=["inputs", "'robot'"]),
    case("replay-not-hdf5", "replay {d}/text.h5 --lsl", 3, "DataError", names=["{d}/text.h5"]),
    case("replay-no-lsl", "replay {d}/good.h5", 2, "UsageError", names=["--lsl"]),
    case("replay-bad-speed", "replay {d}/good.h5 --lsl --speed 0", 2, "UsageError", names=["speed"]),
    case("replay-no-stream", "replay {d}/good.h5 --lsl --stream nope", 2, "UsageError", names=["'nope'"]),
]
