"""Hostile inputs of `robconf batch`.

What each case asserts: tests/bad_inputs/cases/__init__.py.
"""

from . import case

CASES = [
    case("batch-python-tag", "batch {d}/pipeline-python.yaml {d}/good.h5 -o {d}/a-folder", 2, "SpecError",
         names=["{d}/pipeline-python.yaml"], absent=["pwned"]),
    case("batch-shell-step", "batch {d}/pipeline-shell.yaml {d}/good.h5 -o {d}/a-folder", 2, "SpecError",
         names=["{d}/pipeline-shell.yaml", "steps"], absent=["pwned"]),
    case("batch-alias-bomb", "batch {d}/pipeline-bomb.yaml {d}/good.h5 -o {d}/a-folder", 2, "SpecError",
         names=["{d}/pipeline-bomb.yaml", "steps"]),
    case("batch-deep", "batch {d}/spec-deep.yaml {d}/good.h5 -o {d}/a-folder", 2, "SpecError",
         names=["{d}/spec-deep.yaml"]),
    case("batch-missing-pipeline", "batch {d}/nope.yaml {d}/good.h5 -o {d}/a-folder", 2, "UsageError",
         names=["{d}/nope.yaml"]),
    case("batch-pipeline-big-int", "batch {d}/pipeline-big-int.yaml {d}/good.h5 -o {d}/a-folder", 2, "SpecError",
         names=["{d}/pipeline-big-int.yaml"]),
]
