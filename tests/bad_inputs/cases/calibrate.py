"""Hostile inputs of `robconf calibrate fit|apply`.

What each case asserts: tests/bad_inputs/cases/__init__.py.
"""

from . import case

CASES = [
    case("calibrate-fit-not-hdf5", "calibrate fit --zero {d}/text.h5 -o {d}/o.h5", 3, "DataError",
         names=["{d}/text.h5"], absent=["o.h5"]),
    case("calibrate-fit-loaded-zero", "calibrate fit --zero {d}/good.h5 -o {d}/o.h5", 3, "DataError",
         names=["{d}/good.h5", "/streams/grip/pressure"]),
    case("calibrate-fit-out-is-input", "calibrate fit --zero {d}/good.h5 -o {d}/good.h5", 2, "UsageError",
         names=["{d}/good.h5", "--in-place"]),
    case("calibrate-apply-pickle",
         "calibrate apply {d}/good.h5 --calibration {d}/pickle.h5 -o {d}/o.h5",
         3, "DataError", names=["{d}/pickle.h5"], absent=["o.h5", "pwned"]),
    case("calibrate-apply-log-as-calibration",
         "calibrate apply {d}/good.h5 --calibration {d}/good.h5 -o {d}/o.h5",
         3, "ModelError", names=["{d}/good.h5", "/sensor_calibration"]),
    case("calibrate-apply-strings",
         "calibrate apply {d}/good.h5 --calibration {d}/calibration-strings.h5 -o {d}/o.h5",
         3, "ModelError", names=["{d}/calibration-strings.h5", "/sensor_calibration/offset"]),
    case("calibrate-apply-nan",
         "calibrate apply {d}/good.h5 --calibration {d}/calibration-nan.h5 -o {d}/o.h5",
         3, "ModelError", names=["{d}/calibration-nan.h5", "/sensor_calibration/offset"]),
    case("calibrate-fit-pitch-zero", "calibrate fit --zero {d}/pitch-zero.h5 -o {d}/o.h5", 3, "DataError",
         names=["{d}/pitch-zero.h5", "/streams/grip"], absent=["o.h5"]),
    case("calibrate-fit-pitch-negative", "calibrate fit --zero {d}/pitch-negative.h5 -o {d}/o.h5", 3, "DataError",
         names=["{d}/pitch-negative.h5", "/streams/grip"], absent=["o.h5"]),
    case("calibrate-fit-pitch-three", "calibrate fit --zero {d}/pitch-three.h5 -o {d}/o.h5", 3, "DataError",
         names=["{d}/pitch-three.h5", "/streams/grip"], absent=["o.h5"]),
    case("calibrate-fit-pitch-text", "calibrate fit --zero {d}/pitch-text.h5 -o {d}/o.h5", 3, "DataError",
         names=["{d}/pitch-text.h5", "/streams/grip"], absent=["o.h5"]),
    case("calibrate-apply-pressure-int8",
         "calibrate apply {d}/good.h5 --calibration {d}/calibration-nan.h5 -o {d}/o.h5 --pressure int8",
         2, "ParameterError", names=["--pressure", "'int8'"], absent=["o.h5"]),
    case("calibrate-apply-truncated-calibration",
         "calibrate apply {d}/good.h5 --calibration {d}/trunc-half.h5 -o {d}/o.h5",
         3, "DataError", names=["{d}/trunc-half.h5"]),
    case("calibrate-apply-wrap-axis-x",
         "calibrate apply {d}/grip-wrap-x.h5 --calibration {d}/good-calibration.h5 -o {d}/o.h5",
         3, "DataError", names=["{d}/grip-wrap-x.h5", "/streams/grip/pressure"], absent=["o.h5"]),
    case("calibrate-fit-cell-max-0", "calibrate fit --zero {d}/grip-cell-max-0.h5 -o {d}/o.h5", 3, "DataError",
         names=["{d}/grip-cell-max-0.h5", "/streams/grip/pressure"], absent=["o.h5"]),
]
