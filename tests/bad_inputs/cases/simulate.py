"""Hostile inputs of `robconf simulate` (output paths, options, sensor faults).

What each case asserts: tests/bad_inputs/cases/__init__.py.
"""

from . import case

#: an integer of 5001 digits (Python refuses to convert more than 4300)
_BIG_INT = "1" * 5001

CASES = [
    case("simulate-out-missing-dir", "simulate anbot-blasting --duration 20 -o {d}/no/such/dir/x.h5", 2, "UsageError",
         names=["{d}/no/such/dir"], absent=["no"]),
    case("simulate-out-dir", "simulate anbot-blasting --duration 20 -o {d}/a-folder", 2, "UsageError",
         names=["{d}/a-folder"]),
    case("simulate-out-under-file", "simulate anbot-blasting --duration 20 -o {d}/not-a-dir/x.h5", 2, "UsageError",
         names=["{d}/not-a-dir"]),
    case("simulate-out-unwritable",
         "simulate anbot-blasting --duration 20 -o /proc/robconf-corpus-test.h5",
         2, "UsageError", names=["/proc"]),
    case("simulate-out-fifo", "simulate anbot-blasting --duration 20 -o {d}/fifo", 2, "UsageError", names=["{d}/fifo"]),
    case("simulate-bad-option", "simulate anbot-blasting --duration -5 -o {d}/sim.h5", 2, "UsageError",
         names=["--duration"], absent=["sim.h5"]),
    case("simulate-unknown-scenario", "simulate __import__ -o {d}/sim.h5", 2, "UsageError",
         names=["'__import__'"], absent=["sim.h5"]),
    case("simulate-fault-unknown-kind",
         "simulate teleop --duration 20 --fault melt=arm/contact_force@1:2 -o {d}/sim.h5",
         2, "UsageError", names=["'melt'", "'melt=arm/contact_force@1:2'"], absent=["sim.h5"]),
    case("simulate-fault-no-signal",
         "simulate teleop --duration 20 --fault frozen=arm/__import__@1:2 -o {d}/sim.h5",
         2, "UsageError", names=["frozen=arm/__import__@1:2", "'arm'", "'__import__'"], absent=["sim.h5"]),
    case("simulate-fault-no-stream",
         "simulate teleop --duration 20 --fault drift=../../etc:0.1 -o {d}/sim.h5",
         2, "UsageError", names=["drift=../../etc:0.1", "'..'"], absent=["sim.h5"]),
    case("simulate-fault-empty-span",
         "simulate teleop --duration 20 --fault stuck=arm/contact_force@500:600 -o {d}/sim.h5",
         2, "UsageError", names=["stuck=arm/contact_force@500:600"], absent=["sim.h5"]),
    case("simulate-fault-reversed",
         "simulate teleop --duration 20 --fault frozen=arm/contact_force@5:1 -o {d}/sim.h5",
         2, "UsageError", names=["frozen=arm/contact_force@5:1"], absent=["sim.h5"]),
    case("simulate-fault-nan-span",
         "simulate teleop --duration 20 --fault frozen=arm/contact_force@nan:1 -o {d}/sim.h5",
         2, "UsageError", names=["'frozen=arm/contact_force@nan:1'"], absent=["sim.h5"]),
    case("simulate-fault-huge-drift",
         "simulate teleop --duration 20 --fault drift=arm:1e308 -o {d}/sim.h5",
         2, "UsageError", names=["'drift=arm:1e308'"], absent=["sim.h5"]),
    case("simulate-fault-no-equals", "simulate teleop --duration 20 --fault frozen -o {d}/sim.h5", 2, "UsageError",
         names=["'frozen'"], absent=["sim.h5"]),
    case("simulate-fault-dropout-integer",
         "simulate anbot-blasting --duration 20 --fault dropout=robot/blast_button@1:2 -o {d}/sim.h5",
         2, "UsageError", names=["dropout=robot/blast_button@1:2"], absent=["sim.h5"]),
    case("simulate-set-yaml-object",
         ["simulate", "anbot-blasting", "--set", "duration=!!python/object/apply:os.system [touch {d}/pwned]",
          "-o", "{d}/sim.h5"],
         2, "UsageError", names=["--set"], absent=["sim.h5", "pwned"]),
    case("simulate-set-big-int",
         "simulate anbot-blasting --set "
         "duration=" + _BIG_INT + " "
         "-o {d}/sim.h5",
         2, "UsageError", names=["--set", "'1111111111111111111111111111111111111111'"], absent=["sim.h5"]),
]
