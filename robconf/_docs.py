"""Each shared parameter's text, written once (MNE's ``docdict`` / ``fill_doc`` idea).

A step's docstring names a parameter with a placeholder line ``%(name)s``; :func:`fill_doc`
replaces it with the numpydoc entry ``name : type`` and its text, indented as the
placeholder, and appends the default read from the signature. The command line builds its
``--help`` texts from the same entries with :func:`cli_help`, so the docstring, the help and
the docs cannot disagree, and no help text restates a default by hand (``--verbose`` prints
every value a run used).

This module imports nothing heavy: the command line reads it at start-up.
"""

from __future__ import annotations

import inspect
import re
from collections.abc import Callable
from typing import Any, TypeVar

__all__ = ["DOCS", "cli_help", "fill_doc"]

#: parameter -> (numpydoc type, text); the text is one paragraph, no default in it. Two
#: parameters of one name that mean different things are keyed ``"context:name"``.
DOCS: dict[str, tuple[str, str]] = {
    # -- detect-reactions: which signals
    "signal": ("str, optional", "Grasp force F_G: by default /calibrated/grip/force, else the signal named by the "
                                "log's /meta attr grasp_force_signal; with a calibration the raw pressure "
                                "(grip/pressure)."),
    "human_force": ("str, optional", "Human's force F_H: by default the /meta attr human_force_signal; 'none' "
                                     "ignores it."),
    "robot_force": ("str, optional", "Robot's force F_R or any robot signal: by default the /meta attr "
                                     "robot_force_signal; 'none' ignores it."),
    "invert": ("bool", "Negate the grasp force (sensors whose force reads negative, e.g. -Fz)."),
    "calibration": ("Calibration or path, optional", "Sensor calibration to apply on the fly (robconf calibrate "
                                                      "fit); it needs a force model."),
    "score": ("bool", "Score against /truth/reactions (simulated logs): precision, recall, onset error."),
    "truth": ("path, optional", "Score against one's own labels: a CSV with an onset column (s, the log's time) "
                                "and optionally kind."),
    "tolerance": ("float", "Onset tolerance of the scoring against the truth, s."),
    "plot_window": ("(t0, t1), optional", "The time span the figure magnifies (t0 < t1), like thesis Fig 3.14b."),
    # -- the reaction detector (docs/method.md §6)
    "k": ("float", "Onset threshold: baseline + k x noise SD."),
    "noise": ("float, optional", "The sensor's noise SD per sample, in F_G's unit; by default estimated from the "
                                 "first differences, so slow task force is not taken for noise."),
    "threshold": ("float, optional", "Onset threshold above the moving baseline, in F_G's unit; by default "
                                     "k x noise SD."),
    "min_increase": ("float, optional", "Smallest increase, in F_G's unit; by default the larger of min_snr x "
                                        "noise SD and, from rest, 10 % of the robust force range or, from a held "
                                        "force, min_increase_pct of it."),
    "min_snr": ("float", "Smallest increase in filtered-noise SDs when min_increase is not given."),
    "min_increase_pct": ("float", "Smallest increase relative to a held force (a baseline that is a force, "
                                  "not rest), %."),
    "max_latency": ("float", "Longest time from a robot or human change to the onset it explains, s."),
    "baseline_window": ("float", "Moving-baseline window before each candidate, s."),
    "guard": ("float", "Gap, s, between the baseline window and the sample it is the baseline of."),
    "cutoff": ("float", "Low-pass cutoff of F_G, Hz."),
    "order": ("int", "Butterworth order of the low-pass."),
    "causal": ("bool", "Causal low-pass (what the robot can compute on line) instead of zero-phase."),
    "releases": ("bool", "Also find releases (falls of the grasp force), direction 'fall'."),
    "max_duration": ("float", "Longest event, s: the search for the end stops there."),
    "merge_gap": ("float", "Threshold crossings closer than this, s, belong to one candidate."),
    "change_window": ("float", "Baseline window, s, for the changes of the robot and human signals."),
    "change_k": ("float, optional", "Threshold in SDs for the changes of the robot and human signals; by "
                                  "default k."),
    "change_cutoff": ("float", "Low-pass cutoff, Hz, for the robot and human signals."),
    "order_tolerance": ("float", "A human change less than this, s, before the robot change does not count "
                                   "as first (both signals see one mechanical event)."),
    "despike": ("int", "Width in samples of a running median applied before the low-pass; 0 or 1 "
                          "switches it off."),
    "min_duration": ("float", "Shortest reaction (onset to end), s."),
    "max_rate": ("float", "Working rate, Hz: faster signals are averaged in blocks down to between this and "
                           "twice this before filtering."),
    "release_pct": ("float", "An event ends when the force has fallen by this % of its increase (a rise after "
                             "that is a new event); with releases, the smallest fall that is a release, % of "
                             "the force held."),
    # -- the established-grasp detector (docs/method.md §3) and the orientation methods
    "active_threshold": ("float", "A cell is active when its raw value is above this (counts; thesis: 25)."),
    "min_active": ("int", "Active cells for the hand to be on the bar."),
    "level_tol": ("float", "Settled: the total within this fraction of its plateau."),
    "grasp:max_rate": ("float", "Settled: |d total/dt| at most this many plateaus per s."),
    "min_duration_s": ("float", "Shortest established grasp kept, s."),
    "method": ("str", "circular (wrap-aware), svm or bayes (Gaussian class likelihoods and priors)."),
    "pca": ("float, optional", "PCA before svm/bayes: the fraction of variance kept, in (0, 1]; none: no PCA."),
    "predict:chunk": ("int, optional", "Frames per chunk read; by default those of calibrate apply for calibrated "
                                       "cells, else a fixed block."),
    "apply:active_threshold": ("float, optional", "Override the calibration's active-cell threshold (raw value); "
                                                  "by default the calibration's own."),
    "max_steps": ("int, optional", "Refuse a log or spec needing more update steps than this; by default "
                                   "robconf.scoring.observations.MAX_GRID_STEPS."),
    # -- live (docs/method.md §4.1 health.stale_after is the offline staleness; these are the live ones)
    "scorer_delay": ("float, optional", "Seconds the online scorer waits for a late stream before it takes an "
                                        "update step without it; by default the spec's health.stale_after."),
    "inlet_timeout": ("float, optional", "Seconds of silence after which an LSL inlet is reported stale; by "
                                         "default the spec's health.stale_after."),
}

_Obj = TypeVar("_Obj", bound=Callable[..., Any])


def _default_of(obj: Any, name: str) -> str | None:
    """The default of parameter ``name`` in ``obj``'s signature (its ``__init__`` for a class), as text."""
    try:
        sig = inspect.signature(obj.__init__ if inspect.isclass(obj) else obj)
    except (TypeError, ValueError):
        return None
    param = sig.parameters.get(name)
    if param is None or param.default is inspect.Parameter.empty or param.default is None:
        return None
    return repr(param.default)


def fill_doc(obj: _Obj) -> _Obj:
    """Replace each ``%(name)s`` line of ``obj``'s docstring by the entry of :data:`DOCS`.

    Parameters
    ----------
    obj : class or function
        Its docstring holds placeholder lines ``%(name)s`` (indented as the entry should be).

    Returns
    -------
    class or function
        ``obj``, its ``__doc__`` filled (a decorator).

    Raises
    ------
    KeyError
        A placeholder names no entry of :data:`DOCS` (a programming error, at import).
    """
    doc = obj.__doc__ or ""
    out = []
    for line in doc.splitlines():
        stripped = line.strip()
        if stripped.startswith("%(") and stripped.endswith(")s"):
            key = stripped[2:-2]
            kind, text = DOCS[key]
            name = key.rpartition(":")[2]  # "grasp:max_rate": max_rate of the grasp detector
            indent = line[: len(line) - len(line.lstrip())]
            default = _default_of(obj, name)
            out.append(f"{indent}{name} : {kind}")
            out.append(f"{indent}    {text}" + (f" Default {default}." if default is not None else ""))
        else:
            out.append(line)
    obj.__doc__ = "\n".join(out)
    return obj


def cli_help(name: str) -> str:
    """The ``--help`` text of the option of parameter ``name``: its :data:`DOCS` text.

    Parameters
    ----------
    name : str
        The parameter (``"min_increase"``, or ``"grasp:max_rate"``); the flag is ``--min-increase``.

    Returns
    -------
    str
        The text with parameter names written as flags (``min_snr`` -> ``--min-snr``).
    """
    names = [other for other in DOCS if "_" in other and ":" not in other]
    # whole words only, longest first: min_increase must not rewrite the start of min_increase_pct
    pattern = re.compile(r"(?<![\w-])(" + "|".join(sorted(map(re.escape, names), key=len, reverse=True)) + r")\b")
    return pattern.sub(lambda m: "--" + m.group(1).replace("_", "-"), DOCS[name][1])
