"""The findings that open a report: sentences generated from each result (docs/report.md).

One function per kind of result turns its numbers into sentences: what confidence did and
which components made it fall (:func:`confidence_sentences`), when the robot took control and
handed it back (:func:`roles_sentences`), what the reaction detector, the orientation
predictor and the calibration found, and for a simulated log how the responses compare with
the log's ``/truth`` (:func:`truth_sentences`). Times are written to 0.1 s (the update step of
every shipped spec), so a reader can check each against the figures and the tables.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._util import true_runs

__all__ = ["Episode", "Response", "compare_with_truth", "truth_episodes", "confidence_sentences",
           "roles_sentences", "truth_sentences", "reactions_sentences", "orientation_sentences",
           "calibration_sentences", "log_sentence", "robot_intervals", "GRACE_S", "seconds", "names"]

#: a response (take-over, drop) that starts up to this long after a truth episode ended still
#: answers it: the windowed C̄ and the dwell make every response late by a few steps
GRACE_S = 3.0


def seconds(t: float) -> str:
    """A time or a duration as the report writes it: 0.1 s."""
    return f"{float(t):.1f} s"


def names(items: Sequence[str]) -> str:
    """``a``, ``a and b``, ``a, b and c``."""
    items = [str(i) for i in items]
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1] if items else ""


@dataclass
class Episode:
    """A truth interval the robot should respond to (a stray, an operator's misbehaviour)."""

    start: float
    end: float
    kind: str


@dataclass
class Response:
    """The match of one truth episode: the first response that started within it (or None)."""

    episode: Episode
    start: float | None = None
    end: float | None = None

    @property
    def latency(self) -> float | None:
        """Seconds from the episode's start to the response (0 when already responding)."""
        return None if self.start is None else max(0.0, self.start - self.episode.start)

    @property
    def release(self) -> float | None:
        """Seconds from the episode's end to the end of the response."""
        return None if self.end is None else self.end - self.episode.end


@dataclass
class Comparison:
    """Every truth episode with its response, and the responses that answer no episode."""

    matched: list[Response] = field(default_factory=list)
    false_alarms: list[tuple[float, float]] = field(default_factory=list)

    @property
    def misses(self) -> list[Episode]:
        """The episodes no response answered."""
        return [m.episode for m in self.matched if m.start is None]


def truth_episodes(log: Any) -> tuple[list[Episode], str]:
    """The truth intervals of a simulated case study and what they are, in words.

    ``/truth/stray`` (the operator strayed from the path) or ``/truth/misbehaviour`` (the poor
    operator's misbehaviour); the brief mild ``/truth/lapses`` every operator has are not
    episodes a robot should take over for.
    """
    for path, what in (("/truth/stray", "stray"), ("/truth/misbehaviour", "misbehaviour")):
        if log.has(path):
            t = log.table(path)
            kinds = [str(k) for k in t.get("kind", [])] or [f"section {s}" for s in t.get("section", [])]
            kinds = kinds or [what] * len(t["start"])
            return [Episode(float(a), float(b), k) for a, b, k in zip(t["start"], t["end"], kinds)], what
    return [], ""


def robot_intervals(time: np.ndarray, leader: np.ndarray, t_step: float) -> list[tuple[float, float]]:
    """``(took control, handed back)`` of every run of robot control (the end of the log when kept)."""
    starts, stops = true_runs(np.asarray(leader) == 1)
    return [(float(time[a]), float(time[b]) if b < len(time) else float(time[-1]) + t_step)
            for a, b in zip(starts, stops)]


def compare_with_truth(responses: Sequence[tuple[float, float]], episodes: Sequence[Episode],
                       grace: float = GRACE_S) -> Comparison:
    """Match responses to truth episodes: the first response under way between an episode's
    start and ``grace`` s after its end answers it; a response answering none is a false alarm."""
    out = Comparison()
    used: set[int] = set()
    for ep in episodes:
        hit = next((i for i, (a, b) in enumerate(responses) if a <= ep.end + grace and b > ep.start), None)
        if hit is None:
            out.matched.append(Response(ep))
        else:
            used.add(hit)
            out.matched.append(Response(ep, *responses[hit]))
    out.false_alarms = [r for i, r in enumerate(responses) if i not in used]
    return out


def log_sentence(name: str, meta: dict[str, Any], duration: float | None, simulated: bool) -> str:
    """What the log is: scenario, operator, subject, duration."""
    bits = [str(meta[k]) for k in ("scenario", "experiment") if meta.get(k)][:1]
    who = [f"{k} {meta[k]}" for k in ("operator", "subject")
           if meta.get(k) and str(meta[k]) != f"{meta.get('operator')}-operator"]
    what = ("simulated " if simulated else "recorded ") + (bits[0] if bits else "log")
    length = f", {seconds(duration)}" if duration is not None and np.isfinite(duration) else ""
    return f"{what}{' (' + ', '.join(who) + ')' if who else ''}{length}."


def confidence_sentences(conf: Any) -> list[str]:
    """Mean and lowest C and every marked drop with the components that caused it."""
    s = conf.summary()
    if not s.get("steps"):
        return ["The log was too short to score."]
    out = [f"Confidence C averaged {s['mean_C']:.2f} (lowest {s['min_C']:.2f} at {seconds(s['t_min_C'])})."]
    drops = s["drops"]
    thr = f"{s['drop_below']:g}"
    if not drops:
        out.append(f"It never fell below {thr}.")
        return out
    for d in drops[:3]:
        k = int(np.argmin(np.abs(conf.time - d["t_min"])))
        at_floor = all(conf.phi[k, conf.components.index(c)] <= 1e-9 for c in d["components"])
        why = ("reached their floor" if len(d["components"]) > 1 else "reached its floor") if at_floor else \
            "lost the most"
        out.append(f"Confidence fell below {thr} at {seconds(d['start'])} because {names(d['components'])} {why} "
                   f"(C {d['min_C']:.2f} at {seconds(d['t_min'])}; "
                   f"back above at {seconds(d['end'] + conf.spec.t_step)}).")
    if len(drops) > 3:
        total = sum(d["duration_s"] for d in drops)
        out.append(f"It fell below {thr} {len(drops)} times in all, {seconds(total)} together.")
    return out


def roles_sentences(roles: Any) -> tuple[list[str], list[tuple[float, float]]]:
    """Every take-over and hand-back, and the time under robot control; the robot intervals."""
    s = roles.series
    spans = robot_intervals(s.time, s.leader, roles.params.t_step)
    total = roles.summary()["robot_time_s"]
    if not spans:
        return [f"The human kept control throughout (C̄ never fell below {roles.params.c_thresh:g})."], spans
    end = float(s.time[-1]) + roles.params.t_step
    parts = [f"took control at {seconds(a)} and " + ("kept it to the end" if b >= end - 1e-9 else
                                                       f"handed back at {seconds(b)}") for a, b in spans[:4]]
    more = f" ({len(spans) - 4} more take-overs)" if len(spans) > 4 else ""
    return [f"The robot {'; '.join(parts)}{more}: {seconds(total)} of robot control."], spans


def truth_sentences(episodes: list[Episode], what: str, responses: Sequence[tuple[float, float]],
                    response: str) -> list[str]:
    """How the responses (``response``: "took over", "C fell") compare with the truth episodes."""
    if not episodes:
        n = len(responses)
        return [f"Against /truth: no {what or 'episode'} to respond to; "
                + ("no false alarm." if not n else f"{n} false alarm{'s' if n > 1 else ''} (at "
                   + ", ".join(seconds(a) for a, _ in responses) + ").")]
    cmp = compare_with_truth(responses, episodes)
    span = sum(e.end - e.start for e in episodes)
    intro = (f"Against /truth ({len(episodes)} {what} episode{'s' if len(episodes) > 1 else ''}, "
             + ", ".join(f"{seconds(e.start)}–{seconds(e.end)}" for e in episodes) + f", {seconds(span)} in all): ")
    bits = []
    for m in cmp.matched:
        ep = m.episode
        if m.start is None:
            bits.append(f"{ep.kind} at {seconds(ep.start)} missed")
        else:
            rel = m.release
            back = "" if rel is None else (f", ended {seconds(rel)} after it ended" if rel >= 0 else
                                            f", ended {seconds(-rel)} before it ended")
            bits.append(f"{response} {seconds(m.latency or 0.0)} after {ep.kind} began at {seconds(ep.start)}{back}")
    fa = cmp.false_alarms
    tail = ("no false alarm" if not fa else f"{len(fa)} false alarm{'s' if len(fa) > 1 else ''} (at "
            + ", ".join(seconds(a) for a, _ in fa) + ")")
    misses = len(cmp.misses)
    return [intro + "; ".join(bits) + f"; {misses} missed, {tail}."]


def kind_label(kind: str, robot_force: str) -> str:
    """A reaction kind in the user's terms: a change in a force that is not a robot's is named by
    its signal (a handover's grasp follows the giver, it is not an "unexpected" robot motion)."""
    if kind == "unexpected" and robot_force and not robot_force.startswith("robot/"):
        return f"after {robot_force}"
    return kind.replace("_", "-")


def reactions_sentences(events: dict[str, np.ndarray], attrs: dict[str, Any], score: Any) -> list[str]:
    """How many reactions of each kind, when, and against ``/truth/reactions``."""
    signal, robot = str(attrs.get("signal") or "the grasp force"), str(attrs.get("robot_force") or "")
    kinds = [kind_label(str(k), robot) for k in events.get("kind", [])]
    if not kinds:
        out = [f"No reaction found in {signal}."]
    else:
        counts = ", ".join(f"{kinds.count(k)} {k}" for k in dict.fromkeys(kinds))
        onsets = ", ".join(seconds(t) for t in events["onset"][:8]) + (" …" if len(kinds) > 8 else "")
        unit = str(attrs.get("unit") or "")
        inc = np.asarray(events.get("increase", []), dtype=float)
        rise = (f"; grip rose by {np.nanmean(inc):.1f} {unit} on average".rstrip()
                if len(inc) and np.isfinite(inc).any() else "")
        plural = "s" if len(kinds) > 1 else ""
        out = [f"{len(kinds)} reaction{plural} in {signal} ({counts}), onsets at {onsets}{rise}."]
    if isinstance(score, dict) and score.get("true") is not None:
        fa = int(score.get("detected", 0)) - int(score.get("matched", 0))
        err = score.get("onset_error_abs_max_s")
        out.append(f"Against /truth: {score.get('matched')} of {score.get('true')} reactions found"
                   + (f" (onsets within {err:.3f} s)" if isinstance(err, (int, float)) and np.isfinite(err) else "")
                   + f", {int(score['true']) - int(score['matched'])} missed, {fa} false alarm{'s' if fa != 1 else ''}"
                   + (f", kind right for {100 * score['kind_accuracy']:.0f} %" if score.get("kind_accuracy") is not None
                      else "") + ".")
    return out


def orientation_sentences(grasps: dict[str, np.ndarray], truth: dict[str, np.ndarray] | None
                          ) -> tuple[list[str], float | None]:
    """The established grasps and their positions (P1–P8), and the accuracy against the truth."""
    pos = [int(p) for p in grasps.get("position", [])]
    if not pos:
        return ["No established grasp found."], None
    out = [f"{len(pos)} established grasp{'s' if len(pos) > 1 else ''}, hand at "
           + ", ".join(f"P{p + 1}" for p in pos) + "."]
    if truth is None or not len(truth.get("start", [])):
        return out, None
    true_pos = truth_positions(grasps, truth)
    right = sum(1 for p, q in zip(pos, true_pos) if q is not None and p == q)
    known = sum(1 for q in true_pos if q is not None)
    acc = right / known if known else None
    wrong = [f"grasp {i + 1} P{p + 1} for P{q + 1}" for i, (p, q) in enumerate(zip(pos, true_pos))
             if q is not None and p != q]
    out.append(f"Against /truth: {right} of {known} positions right ({100 * (acc or 0):.0f} %)"
               + (f"; wrong: {', '.join(wrong)}" if wrong else "")
               + f"; {len(truth['start'])} true grasps.")
    return out, acc


def truth_positions(grasps: dict[str, np.ndarray], truth: dict[str, np.ndarray]) -> list[int | None]:
    """The true position of each predicted grasp: the truth grasp it overlaps most (None: none)."""
    out: list[int | None] = []
    for a, b in zip(grasps["start"], grasps["end"]):
        overlap = [min(b, e) - max(a, s) for s, e in zip(truth["start"], truth["end"])]
        j = int(np.argmax(overlap)) if overlap else -1
        out.append(int(truth["position"][j]) if j >= 0 and overlap[j] > 0 else None)
    return out


def calibration_sentences(t: np.ndarray, force: np.ndarray, attrs: dict[str, Any]) -> list[str]:
    """Peak calibrated force, its time, the dead and hot cells excluded."""
    f = np.asarray(force, dtype=float)
    if not np.isfinite(f).any():
        return ["The calibrated force is empty."]
    k = int(np.nanargmax(f))
    dead, hot = attrs.get("dead_cells"), attrs.get("hot_cells")
    cells = f"; {dead} dead and {hot} hot cells left out" if dead is not None and hot is not None else ""
    model = f" ({attrs['force_model']} model)" if attrs.get("force_model") else ""
    return [f"Calibrated grip force{model} peaked at {f[k]:.1f} N at {seconds(t[k])}, "
            f"mean {np.nanmean(f):.1f} N{cells}."]
