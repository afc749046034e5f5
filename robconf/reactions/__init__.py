"""Reaction events in the grasp force (docs/method.md §6, thesis ch. 3.3).

A human surprised by the robot tightens the grip: the grasp force F_G rises sharply a
fraction of a second after the robot's misbehaviour. This package finds those rises and says
what caused them:

- :mod:`.filters`: conditioning, the low-pass, the moving baseline and the noise estimate;
- :mod:`.detector`: :class:`ReactionDetector` on arrays (onsets, peaks, ends, causes) and
  :func:`detect_reaction_events`;
- :mod:`.table`: the ``/reactions`` columns, the Table 3.7 summary, scoring against the truth;
- :mod:`.step`: the ``detect-reactions`` step on a log, :class:`DetectReactions` and
  :func:`detect_reactions`, with its result :class:`Reactions`.
"""

from __future__ import annotations

from .detector import DETECTOR_CONSTRAINTS, ReactionDetector, ReactionResult, detect_reaction_events, nothing_found
from .filters import (
    block_mean,
    condition,
    despike,
    difference_noise,
    lowpass,
    moving_baseline,
    moving_trend_sd,
    noise_gain,
    robust_sd,
    sampling_rate,
)
from .step import DEFAULT_SIGNAL, DetectReactions, Reactions, detect_reactions, resolve_signals
from .table import COLUMNS, KINDS, read_truth_csv, score_reactions, summarize_reactions

__all__ = [
    "KINDS",
    "COLUMNS",
    "DEFAULT_SIGNAL",
    "DETECTOR_CONSTRAINTS",
    "ReactionDetector",
    "ReactionResult",
    "DetectReactions",
    "Reactions",
    "detect_reactions",
    "detect_reaction_events",
    "summarize_reactions",
    "score_reactions",
    "read_truth_csv",
    "nothing_found",
    "difference_noise",
    "noise_gain",
    "moving_trend_sd",
    "lowpass",
    "moving_baseline",
    "robust_sd",
    "despike",
    "block_mean",
    "condition",
    "sampling_rate",
    "resolve_signals",
]
