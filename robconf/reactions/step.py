"""Reactions in a log: the ``detect-reactions`` step (docs/method.md §6).

:class:`DetectReactions` reads the grasp force (and F_H, F_R) of a log, runs the
:class:`~robconf.reactions.detector.ReactionDetector` on them and returns :class:`Reactions`:
the ``/reactions`` table with its attributes, the Table 3.7 summary, the scores against
``/truth/reactions`` when asked, and the figure of thesis Fig 3.14.

>>> import robconf
>>> res = robconf.detect_reactions(robconf.simulate("grasp-reaction", seed=1), score=True)  # doctest: +SKIP
>>> res.to_frame(), res.summary()["score"]["recall"], res.plot()                            # doctest: +SKIP
"""

from __future__ import annotations

import inspect
import json
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, cast

import numpy as np

from .._docs import fill_doc
from .._json import jsonable
from .._params import Interval, Length, recorded
from ..base import Group, Result, Step
from ..calibration import Calibration
from ..exceptions import DataError, ModelError, ParameterError, UsageError
from .detector import DETECTOR_CONSTRAINTS, ReactionDetector, ReactionResult, nothing_found
from .table import COLUMNS, TOLERANCE, read_truth_csv, score_reactions

if TYPE_CHECKING:  # pragma: no cover
    import pandas

    from ..io import LogReader, ResultWriter
    from ..log import Log

__all__ = ["DEFAULT_SIGNAL", "DetectReactions", "Reactions", "detect_reactions", "resolve_signals"]

DEFAULT_SIGNAL = "/calibrated/grip/force"
#: the detector's defaults, from its own signature (written once, in ReactionDetector)
_DETECTOR_DEFAULTS: dict[str, Any] = {
    p.name: p.default for p in inspect.signature(ReactionDetector.__init__).parameters.values() if p.name != "self"}
META_SIGNAL = "grasp_force_signal"
META_HUMAN = "human_force_signal"
META_ROBOT = "robot_force_signal"
TRUTH = "/truth/reactions"


def resolve_signals(reader: Any, signal: str | None, human_force: str | None,
                    robot_force: str | None) -> dict[str, Any]:
    """Which signals to read, and why (the documented rule; nothing guessed).

    Grasp force: ``signal`` if given; else ``/calibrated/grip/force`` when the log has it; else
    the signal named by the log's ``/meta`` attribute ``grasp_force_signal``; else bad usage.
    Human and robot force: the parameter if given (``"none"`` switches it off); else the
    ``/meta`` attributes ``human_force_signal`` / ``robot_force_signal``; else not used.

    Returns
    -------
    dict
        ``signal``, ``human_force``, ``robot_force`` (address or None) and ``*_source``.
    """
    meta = reader.meta
    out: dict[str, Any] = {}
    if signal:
        out["signal"], out["signal_source"] = signal, "parameter signal"
    elif reader.has(DEFAULT_SIGNAL):
        out["signal"], out["signal_source"] = DEFAULT_SIGNAL, "default"
    elif meta.get(META_SIGNAL):
        out["signal"], out["signal_source"] = str(meta[META_SIGNAL]), f"/meta attr {META_SIGNAL}"
    else:
        raise UsageError(
            f"no grasp-force signal: the log has no {DEFAULT_SIGNAL} and no /meta attr {META_SIGNAL}",
            reader.display_name,
            "name the signal (stream/signal), run robconf calibrate apply first, or give a calibration",
        )
    for key, given, attr in (("human_force", human_force, META_HUMAN), ("robot_force", robot_force, META_ROBOT)):
        if given and given.lower() == "none":
            out[key], out[f"{key}_source"] = None, f"{key}='none'"
        elif given:
            out[key], out[f"{key}_source"] = given, f"parameter {key}"
        elif meta.get(attr):
            out[key], out[f"{key}_source"] = str(meta[attr]), f"/meta attr {attr}"
        else:
            out[key], out[f"{key}_source"] = None, "not given"
    return out


def _grasp_force(reader: LogReader, address: str, calibration: Calibration | None) -> tuple[np.ndarray, np.ndarray]:
    """Time and grasp force: read, or computed chunk by chunk from the raw pressure through ``calibration``."""
    if calibration is None:
        return reader.read_signal(address, dtype=np.float64)
    where = calibration.check_log(reader, address)
    times, forces, start = [], [], 0
    for t, chunk in reader.iter_signal(address):
        times.append(t)
        forces.append(np.asarray(calibration.apply_frames(chunk, where=where, start=start).force, dtype=np.float64))
        start += len(chunk)
    return (np.concatenate(times), np.concatenate(forces)) if forces else (np.zeros(0), np.zeros(0))


@fill_doc
class DetectReactions(Step):
    """Find the human's reactions in a log's grasp force and say what caused them.

    Parameters
    ----------
    %(signal)s
    %(human_force)s
    %(robot_force)s
    %(invert)s
    %(calibration)s
    %(score)s
    %(truth)s
    %(tolerance)s
    %(plot_window)s
    %(k)s
    %(noise)s
    %(threshold)s
    %(min_increase)s
    %(min_snr)s
    %(min_increase_pct)s
    %(max_latency)s
    %(baseline_window)s
    %(guard)s
    %(cutoff)s
    %(order)s
    %(causal)s
    %(releases)s
    %(max_duration)s
    %(merge_gap)s
    %(change_window)s
    %(change_k)s
    %(change_cutoff)s
    %(order_tolerance)s
    %(despike)s
    %(min_duration)s
    %(max_rate)s
    %(release_pct)s

    The detector (:class:`~robconf.reactions.detector.ReactionDetector`, :data:`DETECTOR_CONSTRAINTS`)
    is built by :meth:`compute`, never by the constructor; its defaults are read from its
    signature, so they are written once.
    """

    name = "detect-reactions"
    group = "reactions"
    _parameter_constraints: ClassVar[dict[str, list[Any]]] = {
        "signal": ["string", None],
        "human_force": ["string", None],
        "robot_force": ["string", None],
        "invert": ["boolean"],
        "calibration": [Calibration, "path", None],
        "score": ["boolean"],
        "truth": ["path", None],
        "tolerance": [TOLERANCE],
        "plot_window": [Length(2, Interval(float, None, None)), None],
        **DETECTOR_CONSTRAINTS,
    }

    def __init__(
        self,
        *,
        signal: str | None = None,
        human_force: str | None = None,
        robot_force: str | None = None,
        invert: bool = False,
        calibration: Calibration | str | os.PathLike | None = None,
        score: bool = False,
        truth: str | os.PathLike | None = None,
        tolerance: float = 0.1,
        plot_window: tuple[float, float] | None = None,
        k: float = _DETECTOR_DEFAULTS["k"],
        noise: float | None = _DETECTOR_DEFAULTS["noise"],
        threshold: float | None = _DETECTOR_DEFAULTS["threshold"],
        min_increase: float | None = _DETECTOR_DEFAULTS["min_increase"],
        min_snr: float = _DETECTOR_DEFAULTS["min_snr"],
        min_increase_pct: float = _DETECTOR_DEFAULTS["min_increase_pct"],
        max_latency: float = _DETECTOR_DEFAULTS["max_latency"],
        baseline_window: float = _DETECTOR_DEFAULTS["baseline_window"],
        guard: float = _DETECTOR_DEFAULTS["guard"],
        cutoff: float = _DETECTOR_DEFAULTS["cutoff"],
        order: int = _DETECTOR_DEFAULTS["order"],
        causal: bool = _DETECTOR_DEFAULTS["causal"],
        releases: bool = _DETECTOR_DEFAULTS["releases"],
        max_duration: float = _DETECTOR_DEFAULTS["max_duration"],
        merge_gap: float = _DETECTOR_DEFAULTS["merge_gap"],
        change_window: float = _DETECTOR_DEFAULTS["change_window"],
        change_k: float | None = _DETECTOR_DEFAULTS["change_k"],
        change_cutoff: float = _DETECTOR_DEFAULTS["change_cutoff"],
        order_tolerance: float = _DETECTOR_DEFAULTS["order_tolerance"],
        despike: int = _DETECTOR_DEFAULTS["despike"],
        min_duration: float = _DETECTOR_DEFAULTS["min_duration"],
        max_rate: float = _DETECTOR_DEFAULTS["max_rate"],
        release_pct: float = _DETECTOR_DEFAULTS["release_pct"],
    ):
        self.signal = signal
        self.human_force = human_force
        self.robot_force = robot_force
        self.invert = invert
        self.calibration = calibration
        self.score = score
        self.truth = truth
        self.tolerance = tolerance
        self.plot_window = plot_window
        self.k = k
        self.noise = noise
        self.threshold = threshold
        self.min_increase = min_increase
        self.min_snr = min_snr
        self.min_increase_pct = min_increase_pct
        self.max_latency = max_latency
        self.baseline_window = baseline_window
        self.guard = guard
        self.cutoff = cutoff
        self.order = order
        self.causal = causal
        self.releases = releases
        self.max_duration = max_duration
        self.merge_gap = merge_gap
        self.change_window = change_window
        self.change_k = change_k
        self.change_cutoff = change_cutoff
        self.order_tolerance = order_tolerance
        self.despike = despike
        self.min_duration = min_duration
        self.max_rate = max_rate
        self.release_pct = release_pct

    def _check(self) -> None:
        if self.plot_window is not None and not self.plot_window[0] < self.plot_window[1]:
            raise ParameterError("plot_window", "(t0, t1) with t0 < t1", tuple(self.plot_window), self.name)

    def _compute(self, log: Log) -> Reactions:
        cal = Calibration.given(self.calibration)
        if cal is not None and cal.force_model == "none":
            raise ModelError("calibration has no force model, so it gives no force", recorded(self.calibration),
                             "fit it with a known-load recording "
                             "(robconf calibrate fit, or fit_calibration with loads)")
        reader = log.reader
        detector = ReactionDetector(**{key: getattr(self, key) for key in DETECTOR_CONSTRAINTS})
        if cal is not None:
            sources = resolve_signals(reader, self.signal or "grip/pressure", self.human_force, self.robot_force)
            if not self.signal:
                sources["signal_source"] = "raw grip/pressure through the calibration"
        else:
            sources = resolve_signals(reader, self.signal, self.human_force, self.robot_force)
        time, force = _grasp_force(reader, sources["signal"], cal)
        if self.invert:
            force = -force
        series: dict[str, tuple[np.ndarray, np.ndarray]] = {"force": (time, force)}
        for key in ("human", "robot"):
            if sources[f"{key}_force"]:
                series[key] = reader.read_signal(sources[f"{key}_force"], dtype=np.float64)
        where = f"{reader.display_name}:"
        detection = detector.detect(time, force, human=series.get("human"), robot=series.get("robot"),
                                    name=where + sources["signal"], human_name=where + str(sources["human_force"]),
                                    robot_name=where + str(sources["robot_force"]), inverted=bool(self.invert))
        scores = None
        if self.truth is not None:
            scores = score_reactions(detection.table, read_truth_csv(self.truth), self.tolerance)
        elif self.score:
            if not reader.has(TRUTH):
                raise DataError(f"no {TRUTH} to score against", f"{reader.display_name}:/truth",
                                "score=True needs a log from robconf simulate grasp-reaction")
            scores = score_reactions(detection.table, reader.read_table(TRUTH), self.tolerance)
        unit = reader.signal_info(sources["signal"]).unit if cal is None else "N"
        parameters = {**detector.params(), "signal": sources["signal"], "human_force": sources["human_force"],
                      "robot_force": sources["robot_force"], "invert": self.invert,
                      "calibration": recorded(self.calibration), "truth": recorded(self.truth)}
        return Reactions(detection, sources, series, unit=unit, scores=scores, parameters=parameters,
                         reader=reader, invert=self.invert, plot_window=self.plot_window)


class Reactions(Result):
    """The reactions found in a log: the ``/reactions`` table and what it came from.

    Attributes
    ----------
    detection : ReactionResult
        The detector's table, Table 3.7 summary, thresholds, changes found in F_R and F_H,
        the filtered force and notes.
    sources : dict
        The signals read and why (:func:`resolve_signals`).
    series : dict
        ``force``, and ``human`` / ``robot`` when used: ``(time, values)`` as read (for the figure).
    unit : str or None
        Unit of the grasp force.
    scores : dict or None
        Precision, recall, onset error ... against ``/truth/reactions`` (``score=True``) or
        one's own labels (``truth``).
    """

    group = "reactions"

    def __init__(self, detection: ReactionResult, sources: dict[str, Any],
                 series: dict[str, tuple[np.ndarray, np.ndarray]], *, unit: str | None, scores: dict[str, Any] | None,
                 parameters: dict[str, Any], reader: LogReader, invert: bool,
                 plot_window: tuple[float, float] | None):
        self.detection = detection
        self.sources = sources
        self.series = series
        self.unit = unit
        self.scores = scores
        self.parameters = parameters
        self.invert = invert
        self.plot_window = plot_window
        self._reader = reader
        self._truth: Any = None  # /truth/reactions once read (the figure marks the true onsets)
        self._truth_read = False

        self._name = reader.display_name

    def __len__(self) -> int:
        return len(self.detection)

    def _read_truth(self) -> Any:
        if not self._truth_read:
            self._truth = self._reader.read_table(TRUTH) if self._reader.has(TRUTH) else None
            self._truth_read = True
        return self._truth

    def _detach(self) -> None:
        """The log closes: read ``/truth/reactions`` for the figure now."""
        self._read_truth()

    @property
    def table(self) -> dict[str, np.ndarray]:
        """The ``/reactions`` columns, one row per event, sorted by onset."""
        return {c: self.detection.table[c] for c in COLUMNS}

    def _attrs(self) -> dict[str, Any]:
        d, s = self.detection, self.sources
        attrs = {
            "signal": s["signal"],
            "signal_source": s["signal_source"],
            "human_force": s["human_force"] or "",
            "robot_force": s["robot_force"] or "",
            "unit": self.unit or "",
            "invert": int(bool(self.invert)),
            "found": int(d.found),
            "result": "reactions found" if d.found else "no reaction found",
            "noise_sd": float(d.thresholds["noise_sd"]),
            "thresholds": json.dumps(jsonable(d.thresholds)),
            "summary": json.dumps(jsonable(d.summary)),
            "robot_changes": json.dumps([float(v) for v in d.robot_events]),
            "human_changes": json.dumps([float(v) for v in d.human_events]),
            "notes": json.dumps(d.notes),
        }
        if self.scores is not None:
            attrs["score"] = json.dumps(jsonable(self.scores))
        return attrs

    def groups(self) -> dict[str, Group]:
        """``/reactions``: one dataset per column (attr ``columns``), the sources, thresholds and summary."""
        return {self.group: Group(self.table, {**self._attrs(), "columns": list(COLUMNS)})}

    def write(self, writer: ResultWriter) -> None:
        """Write ``/reactions`` as a table (docs/method.md §1)."""
        writer.write_table(self.group, self.table, attrs=self._attrs())

    def summary(self) -> dict[str, Any]:
        """The signals used, every event, Table 3.7 per kind, thresholds, notes and the score."""
        d, s = self.detection, self.sources
        events = [{c: (str(v[i]) if c in ("kind", "direction") else float(v[i])) for c, v in self.table.items()}
                  for i in range(len(d))]
        return {
            "signal": s["signal"],
            "signal_source": s["signal_source"],
            "human_force": s["human_force"],
            "robot_force": s["robot_force"],
            "result": "reactions found" if d.found else "no reaction found",
            "count": len(d),
            "events": events,
            "summary": d.summary,
            "thresholds": d.thresholds,
            "robot_changes": len(d.robot_events),
            "human_changes": len(d.human_events),
            "notes": d.notes,
            "nothing_found": None if d.found else nothing_found(d.thresholds),
            "score": self.scores,
        }

    def to_frame(self) -> pandas.DataFrame:
        """The events table: one row per reaction, the ``/reactions`` columns."""
        import pandas as pd

        return pd.DataFrame(self.table, columns=list(COLUMNS))

    def plot(self, window: tuple[float, float] | None = None, **kwargs: Any) -> tuple[Any, Any]:
        """Thesis Fig 3.14: F_G with onsets and peaks, F_H and F_R (:func:`robconf.plotting.reactions.plot_reactions`).

        ``window`` (default the step's ``plot_window``) magnifies a time span; the true onsets
        are marked when the log (still open) has ``/truth/reactions``.
        """
        from ..plotting.reactions import plot_reactions

        d, s = self.detection, self.sources
        time, force = self.series["force"]
        truth = self._read_truth()
        return plot_reactions(
            time, force, d.table, filtered=d.filtered, filtered_time=d.filtered_time,
            human=self.series.get("human"), robot=self.series.get("robot"),
            human_events=d.human_events, robot_events=d.robot_events, truth=truth,
            labels={"force": ("−" if self.invert else "") + s["signal"], "human": s["human_force"] or "F_H",
                    "robot": s["robot_force"] or "F_R"},
            unit=self.unit, window=window if window is not None else self.plot_window,
            title=f"{Path(self._name).name}: reactions in {s['signal']}", **kwargs,
        )

    def save_figures(self, path: str | os.PathLike) -> list[str]:
        """Draw :meth:`plot` and save it (PNG at 110 dpi, SVG or PDF by the extension)."""
        from ..plotting import save_figure

        fig, _ = self.plot()
        save_figure(fig, path, dpi=110)
        if "human" not in self.series:
            return [str(path)]
        from ..plotting import sibling_figure
        from ..plotting.reactions import plot_force_relation

        time, force = self.series["force"]
        relation = sibling_figure(path, "fg-fh")  # thesis Fig 3.16: F_G against F_H
        fig, _ = plot_force_relation(time, force, self.series["human"], unit=self.unit,
                                     labels=(self.sources["human_force"] or "F_H", self.sources["signal"]))
        save_figure(fig, relation, dpi=110)
        return [str(path), str(relation)]


def detect_reactions(log: Log | str | os.PathLike, *, verbose: Any = None, **params: Any) -> Reactions:
    """``DetectReactions(**params).compute(log)``: the ``detect-reactions`` step on a log or a path.

    For arrays rather than a log, see :func:`~robconf.reactions.detector.detect_reaction_events`.
    """
    return cast(Reactions, DetectReactions(**params).compute(log, verbose=verbose))
