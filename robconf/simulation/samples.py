"""Regenerate ``sample_logs/``: small logs of every scenario (``make samples``).

Usage: ``python -m robconf.simulation.samples sample_logs``. The recipes keep the whole folder
small (under 15 MB) while showing each step of the pipeline on realistic data.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from ..io import Provenance, write_log
from . import simulate

#: file name -> (scenario, seed, options). One physical sensor (sensor_seed 0) is shared by the
#: calibration recordings and the grasp recordings, so the demo's calibration applies to them.
SAMPLES: dict[str, tuple[str, int, dict[str, Any]]] = {
    "sensor-zero.h5": ("sensor-zero", 1, {"duration": 5.0}),
    "sensor-equilibration.h5": ("sensor-equilibration", 2, {"duration": 10.0}),
    "sensor-load.h5": ("sensor-load", 3, {"duration": 15.0}),
    **{
        f"grasp-S{subject}-{recording}.h5": (
            "grasp-orientation",
            100 + 10 * subject + (recording == "LR"),
            {"subject": subject, "recording": recording, "duration": 20.0, "hold": 1.0},
        )
        for subject in (1, 2, 3)
        for recording in ("LF", "LR")
    },
    "grasp-reaction.h5": ("grasp-reaction", 1, {"duration": 60.0}),
    **{
        f"{study}-{operator}.h5": (study, 2, {"operator": operator, "duration": 60.0})
        for study in ("anbot-blasting", "smart-hoist", "teleop", "role-change")
        for operator in ("normal", "poor")
    },
}


def write_samples(folder: str | Path, names: list[str] | None = None) -> list[Path]:
    """Write the sample logs into ``folder`` (created by the caller); returns their paths.

    Parameters
    ----------
    folder : path-like
        Where to write.
    names : list of str, optional
        Which samples; None: all.

    Returns
    -------
    list of Path
        The files written.
    """
    folder = Path(folder)
    written = []
    for name in names or list(SAMPLES):
        scenario, seed, options = SAMPLES[name]
        log = simulate(scenario, seed=seed, **options)
        path = folder / name
        write_log(
            path,
            log,
            provenance=Provenance(
                command=["robconf", "simulate", scenario, "--seed", str(seed)],
                parameters={"scenario": scenario, "seed": seed, **options},
            ),
            compression="gzip",
        )
        written.append(path)
    return written


def main(argv: list[str] | None = None) -> None:
    """Write the sample logs (``python -m robconf.simulation.samples [FOLDER]``, ``make samples``).

    Parameters
    ----------
    argv : list of str, optional
        The command-line arguments; None: ``sys.argv[1:]``.
    """
    args = sys.argv[1:] if argv is None else argv
    folder = Path(args[0] if args else "sample_logs")
    folder.mkdir(exist_ok=True)
    for path in write_samples(folder):
        print(f"{path}  {path.stat().st_size / 1e6:.2f} MB")


if __name__ == "__main__":
    main()
