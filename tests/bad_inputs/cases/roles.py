"""Hostile inputs of `robconf roles`.

What each case asserts: tests/bad_inputs/cases/__init__.py.
"""

from . import case

CASES = [
    case("roles-out-is-task-spec", "roles {d}/confidence-ok.h5 --task {d}/good.yaml -o {d}/good.yaml", 2, "UsageError",
         names=["{d}/good.yaml"]),
    case("roles-plot-unknown-format",
         "roles {d}/confidence-ok.h5 --task {d}/good.yaml -o {d}/o.h5 --plot {d}/p.gif",
         2, "UsageError", names=["{d}/p.gif", "'.gif'"], absent=["o.h5", "p.gif"]),
    case("roles-strings", "roles {d}/confidence-strings.h5 -o {d}/o.h5", 3, "DataError",
         names=["{d}/confidence-strings.h5", "/confidence/C"], absent=["o.h5"]),
    case("roles-inf", "roles {d}/confidence-inf.h5 -o {d}/o.h5", 3, "DataError",
         names=["{d}/confidence-inf.h5", "/confidence/C"], absent=["o.h5"]),
    case("roles-out-of-range", "roles {d}/confidence-out-of-range.h5 -o {d}/o.h5", 3, "DataError",
         names=["{d}/confidence-out-of-range.h5", "/confidence/C"], absent=["o.h5"]),
    case("roles-time-backwards", "roles {d}/confidence-time-backwards.h5 -o {d}/o.h5", 3, "DataError",
         names=["{d}/confidence-time-backwards.h5", "/confidence/time"], absent=["o.h5"]),
    case("roles-short", "roles {d}/confidence-short.h5 -o {d}/o.h5", 3, "DataError",
         names=["{d}/confidence-short.h5", "/confidence"], absent=["o.h5"]),
    case("roles-2d", "roles {d}/confidence-2d.h5 -o {d}/o.h5", 3, "DataError",
         names=["{d}/confidence-2d.h5", "/confidence"], absent=["o.h5"]),
    case("roles-huge", "roles {d}/confidence-huge.h5 -o {d}/o.h5", 3, "DataError",
         names=["{d}/confidence-huge.h5", "/confidence/C"], absent=["o.h5"]),
    case("roles-phi-strings", "roles {d}/confidence-phi-strings.h5 -o {d}/o.h5", 3, "DataError",
         names=["{d}/confidence-phi-strings.h5", "/confidence/phi"], absent=["o.h5"]),
    case("roles-no-confidence", "roles {d}/good.h5 --task {d}/good.yaml -o {d}/o.h5", 3, "DataError",
         names=["{d}/good.h5", "/confidence"], absent=["o.h5"]),
    case("roles-not-hdf5", "roles {d}/pickle.h5 -o {d}/o.h5", 3, "DataError",
         names=["{d}/pickle.h5"], absent=["o.h5", "pwned"]),
    case("roles-spec-import", "roles {d}/good.h5 --task {d}/spec-import.yaml -o {d}/o.h5", 2, "SpecError",
         names=["components.motion.enabled_when"], absent=["pwned"]),
    case("roles-bad-threshold", "roles {d}/good.h5 --task {d}/good.yaml -o {d}/o.h5 --c-thresh 7", 2, "ParameterError",
         names=["--c-thresh"]),
    case("roles-sweep-python",
         "roles {d}/good.h5 --task {d}/good.yaml -o {d}/o.h5 --sweep __import__=1:2:0",
         2, "ParameterError", names=["--sweep", "'__import__=1:2:0'"]),
    case("roles-t-horizon-huge",
         "roles {d}/confidence-ok.h5 --task {d}/good.yaml -o {d}/o.h5 --t-horizon 1e300",
         2, "ParameterError", names=["--t-horizon"], absent=["o.h5"]),
    case("roles-t-horizon-inf",
         "roles {d}/confidence-ok.h5 --task {d}/good.yaml -o {d}/o.h5 --t-horizon inf",
         2, "ParameterError", names=["--t-horizon"], absent=["o.h5"]),
]
