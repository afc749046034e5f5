"""Regenerate ``sample_logs/``: small logs of every scenario (``make samples``).

Usage: ``python -m robconf.simulate.samples sample_logs``. The recipes keep the whole folder
small (under 15 MB) while showing each step of the pipeline on realistic data.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from ..io import Provenance, write_log
from . import simulate

#: file name -> (scenario, seed, options)
SAMPLES: dict[str, tuple[str, int, dict[str, Any]]] = {}


def write_samples(folder: str | Path, names: list[str] | None = None) -> list[Path]:
    """Write the sample logs into ``folder`` (created by the caller); returns their paths."""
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
    args = sys.argv[1:] if argv is None else argv
    folder = Path(args[0] if args else "sample_logs")
    folder.mkdir(exist_ok=True)
    for path in write_samples(folder):
        print(f"{path}  {path.stat().st_size / 1e6:.2f} MB")


if __name__ == "__main__":
    main()
