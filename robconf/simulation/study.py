"""A simulated study: subjects × conditions of one scenario, scored and role-changed, with a design file.

Each log is one run of a scenario (``role-change`` or a case study) with the operator of its
condition (``normal`` or ``poor``), scored with the scenario's bundled spec and passed through
role change with the library's own steps, so every confidence and role-change metric of
``robconf study`` exists. ``/meta`` carries ``subject``, ``condition`` and ``trial``; the folder
gets ``design.csv`` (``file,subject,condition,trial,scenario,seed``).

Designs: ``independent`` gives every log its own subject (``S01``... numbered across the
conditions); ``paired`` gives each subject one log per condition (``S01`` in ``normal`` and in
``poor``), as a within-subject experiment. Seeds are ``seed + i`` for the i-th log, so two
studies with different seeds share no log.
"""

from __future__ import annotations

import csv
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..exceptions import UsageError

__all__ = ["simulate_study", "STUDY_SCENARIOS"]

#: Scenarios whose simulator takes an ``operator`` (the study's condition).
STUDY_SCENARIOS = ("role-change", "anbot-blasting", "smart-hoist", "teleop")


def simulate_study(folder: str | os.PathLike, *, subjects: int = 10, conditions: Sequence[str] = ("normal", "poor"),
                   scenario: str = "role-change", design: str = "independent", duration: float = 30.0,
                   seed: int = 0, **options: Any) -> list[Path]:
    """Write a simulated study into ``folder`` (created if missing; its parent must exist).

    Parameters
    ----------
    folder : path-like
    subjects : int
        Subjects per condition.
    conditions : sequence of str
        Operator kinds, each ``normal`` or ``poor``.
    scenario : str
        One of :data:`STUDY_SCENARIOS`.
    design : {"independent", "paired"}
    duration : float
        Seconds per log.
    seed : int
        Seed of the first log.
    **options
        Further options of the scenario's simulator (``rate`` ...).

    Returns
    -------
    list of Path
        The logs written, then ``design.csv``.

    Raises
    ------
    UsageError
        A bad option or a folder whose parent does not exist.
    """
    from ..io.files import atomic_text  # lazy: the writer is only needed here
    from ..log import Log  # lazy: the log layer loads the step registry
    from ..role_change import roles  # lazy: the domains are only needed to fill the logs
    from ..scoring.confidence import score
    from . import simulate

    where = "simulate study"
    if scenario not in STUDY_SCENARIOS:
        raise UsageError(f"scenario {scenario!r} has no operator conditions", where, "one of " + ", ".join(
            STUDY_SCENARIOS))
    if design not in ("independent", "paired"):
        raise UsageError(f"design must be independent or paired, got {design!r}", where)
    if isinstance(subjects, bool) or not isinstance(subjects, int) or subjects < 1:
        raise UsageError(f"subjects must be a positive whole number, got {subjects!r}", where)
    conditions = list(conditions)
    bad = [c for c in conditions if c not in ("normal", "poor")]
    if not conditions or bad or len(set(conditions)) != len(conditions):
        raise UsageError(f"conditions must be distinct values of normal, poor; got {','.join(conditions)}", where)
    out = Path(folder)
    if not out.parent.is_dir():
        raise UsageError("output folder's parent does not exist", str(out.parent), "create it first")
    out.mkdir(exist_ok=True)
    rows, written = [], []
    for ci, condition in enumerate(conditions):
        for si in range(subjects):
            i = ci * subjects + si
            subject = f"S{(si if design == 'paired' else i) + 1:02d}"
            data = simulate(scenario, seed=seed + i, operator=condition, duration=float(duration), **options)
            data.meta.update(subject=subject, condition=condition, trial=1)
            log = Log.from_data(data, name=f"{subject}-{condition}")
            conf = score(log)
            path = out / f"{scenario}-{subject}-{condition}.h5"
            log.with_results(conf, roles(conf)).save(path)
            written.append(path)
            rows.append({"file": path.name, "subject": subject, "condition": condition, "trial": 1,
                         "scenario": scenario, "seed": seed + i})
    with atomic_text(out / "design.csv") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    return [*written, out / "design.csv"]
