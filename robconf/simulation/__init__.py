"""Realistic synthetic logs for every scenario of docs/method.md §7, with ground truth in ``/truth``.

Each scenario is a function ``fn(seed: int, **options) -> LogData`` in one module of this
package; :data:`SCENARIOS` maps the scenario name to ``"module:function"`` so a module is
imported only when its scenario is asked for. Same seed, same options: same log.
Sensor faults (:mod:`robconf.simulation.faults`) apply to every scenario.
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from ..exceptions import UsageError
from ..logdata import LogData

if TYPE_CHECKING:  # pragma: no cover
    from ..log import Log
    from .faults import Fault

__all__ = ["SCENARIOS", "simulate", "simulate_log", "scenario_options", "parse_seeds", "seed_outputs"]

#: at most this many seeds in one ``--seeds`` range (a typo like 1-1000000 is refused, not run)
MAX_SEEDS = 10_000

#: scenario name -> "module:function" (modules relative to this package)
SCENARIOS: dict[str, str] = {
    "grasp-orientation": "grasp_orientation:simulate_grasp_orientation",
    "sensor-zero": "sensor_recordings:simulate_sensor_zero",
    "sensor-equilibration": "sensor_recordings:simulate_sensor_equilibration",
    "sensor-load": "sensor_recordings:simulate_sensor_load",
    "grasp-reaction": "grasp_reaction:simulate_grasp_reaction",
    "anbot-blasting": "case_studies:simulate_anbot_blasting",
    "smart-hoist": "case_studies:simulate_smart_hoist",
    "teleop": "case_studies:simulate_teleop",
    "role-change": "role_change:simulate_role_change",
    "press-task": "press_task:simulate_press_task",
}


def _resolve(name: str):
    if name not in SCENARIOS:
        raise UsageError(f"unknown scenario {name!r}", "robconf simulate", "one of: " + ", ".join(SCENARIOS))
    module_name, func_name = SCENARIOS[name].split(":")
    try:
        module = importlib.import_module(f".{module_name}", __name__)
    except ModuleNotFoundError as exc:
        if exc.name != f"{__name__}.{module_name}":
            raise
        raise UsageError(f"scenario {name!r} is not available in this build", "robconf simulate") from exc
    return getattr(module, func_name)


def scenario_options(name: str) -> dict[str, Any]:
    """The options a scenario takes, with their defaults.

    Parameters
    ----------
    name : str
        A key of :data:`SCENARIOS`.

    Returns
    -------
    dict
        Option name to default value.
    """
    fn = _resolve(name)
    return {
        p.name: p.default
        for p in inspect.signature(fn).parameters.values()
        if p.name != "seed" and p.kind is p.KEYWORD_ONLY
    }


def _coerce(scenario: str, key: str, value: Any, default: Any) -> Any:
    """An option value of the type of its default (ints are accepted for floats).

    Raises
    ------
    UsageError
        The value is of another type (``duration=abc``).
    """
    if default is None or value is None:
        return value
    expected: tuple[type, ...]
    if isinstance(default, bool):
        expected, label = (bool,), "true or false"
    elif isinstance(default, (int, float)):
        expected, label = (int, float), "a number"
    elif isinstance(default, (list, tuple)):
        expected, label = (list, tuple), "a [list]"
    else:
        expected, label = (type(default),), f"a {type(default).__name__}"
    if isinstance(value, bool) and not isinstance(default, bool) or not isinstance(value, expected):
        raise UsageError(f"scenario {scenario!r} option {key} must be {label}, got {value!r}", "robconf simulate")
    if isinstance(default, float) and isinstance(value, (int, float)):  # bools were refused above
        return float(value)
    if isinstance(default, tuple) and isinstance(value, (list, tuple)):
        return tuple(value)
    return value


def simulate(name: str, seed: int = 0, faults: Sequence[Fault | str] = (), **options: Any) -> LogData:
    """Simulate one scenario, with sensor faults if asked.

    Parameters
    ----------
    name : str
        A key of :data:`SCENARIOS`.
    seed : int
        Random seed; the same seed and options give the same log.
    faults : sequence of Fault or str
        Sensor faults applied to the simulated log, in order (``"frozen=robot/operator_force@10:20"``,
        see :mod:`robconf.simulation.faults`), recorded in ``/truth/faults``.
    **options
        Scenario options (``duration``, ``subjects``, ``operator`` ...); see
        :func:`scenario_options`.

    Returns
    -------
    LogData
        The log's streams, metadata and ``/truth``.

    Raises
    ------
    UsageError
        Unknown scenario or option, an option value out of range, or a bad fault.
    """
    from .faults import Fault, parse_fault

    parsed = [f if isinstance(f, Fault) else parse_fault(f) for f in faults]  # before the work
    fn = _resolve(name)
    allowed = scenario_options(name)
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        raise UsageError(
            f"scenario {name!r} has no option {unknown[0]!r}",
            "robconf simulate",
            "options: " + (", ".join(f"{k} (default {v!r})" for k, v in allowed.items()) or "none"),
        )
    options = {key: _coerce(name, key, value, allowed[key]) for key, value in options.items()}
    log = fn(seed=seed, **options)
    if parsed:
        from .faults import apply_faults

        apply_faults(log, parsed)
    log.meta.setdefault("scenario", name)
    log.meta.setdefault("seed", int(seed))
    return log


def simulate_log(name: str, seed: int = 0, faults: Sequence[Fault | str] = (), **options: Any) -> Log:
    """:func:`simulate`, as an in-memory :class:`~robconf.Log` (what ``robconf.simulate`` returns).

    Parameters
    ----------
    name : str
        A key of :data:`SCENARIOS`.
    seed : int
        Random seed.
    faults : sequence of Fault or str
        Sensor faults, as for :func:`simulate`.
    **options
        Scenario options, as for :func:`simulate`.

    Returns
    -------
    Log
        The simulated log, in memory.
    """
    from ..log import Log

    return Log.from_data(simulate(name, seed, faults, **options), name=f"<simulated {name}, seed {seed}>")


def parse_seeds(text: str) -> list[int]:
    """Seeds from ``"1-10"``, ``"3,5,7"`` or ``"1-4,9"`` (ranges inclusive), in the order given.

    Parameters
    ----------
    text : str
        Comma-separated non-negative integers and ``A-B`` ranges (A ≤ B).

    Returns
    -------
    list of int
        The seeds, each once.

    Raises
    ------
    UsageError
        Text that is not such a list, a range backwards, a seed twice, more than :data:`MAX_SEEDS`.
    """
    seeds: list[int] = []
    where = "robconf simulate --seeds"
    for part in str(text).split(","):
        part = part.strip()
        low, sep, high = part.partition("-")
        if not low.isdigit() or (sep and not high.isdigit()):
            raise UsageError(f"seeds {text!r}: {part!r} is not a seed or a range A-B", where, "e.g. 1-10 or 1,3,5-7")
        a, b = int(low), int(high) if sep else int(low)
        if b < a:
            raise UsageError(f"seeds {text!r}: range {part!r} runs backwards", where, f"write {b}-{a}")
        if len(seeds) + (b - a + 1) > MAX_SEEDS:
            raise UsageError(f"seeds {text!r}: more than {MAX_SEEDS} seeds", where)
        seeds.extend(range(a, b + 1))
    if len(set(seeds)) != len(seeds):
        raise UsageError(f"seeds {text!r}: a seed is given twice", where)
    return seeds


def seed_outputs(template: str, scenario: str, seeds: Sequence[int], options: dict[str, Any]) -> list[str]:
    """The output file of each seed: ``template`` with ``{seed}``, ``{scenario}``, ``{operator}`` filled in.

    ``{operator}`` is the ``operator`` option, or the scenario's default operator.

    Parameters
    ----------
    template : str
        E.g. ``"logs/{operator}-{seed}.h5"``; with more than one seed it must contain ``{seed}``.
    scenario : str
        A key of :data:`SCENARIOS`.
    seeds : sequence of int
        The seeds.
    options : dict
        The scenario options given.

    Returns
    -------
    list of str
        One path per seed, all different.

    Raises
    ------
    UsageError
        No ``{seed}`` with several seeds, an unknown placeholder, ``{operator}`` for a scenario
        without operators, stdout (``-``) for several logs.
    """
    import string

    where = "robconf simulate --seeds"
    try:
        fields = {f for _, f, _, _ in string.Formatter().parse(template) if f is not None}
    except ValueError as exc:  # a lone brace
        raise UsageError(f"output {template!r}: {exc}", where, "write {seed}, {scenario}, {operator}") from None
    unknown = sorted(fields - {"seed", "scenario", "operator"})
    if unknown:
        raise UsageError(f"output {template!r}: unknown placeholder {{{unknown[0]}}}", where,
                         "placeholders: {seed}, {scenario}, {operator}")
    if len(seeds) > 1 and "seed" not in fields:
        raise UsageError(f"output {template!r} has no {{seed}}: every seed would write the same file", where,
                         "e.g. -o 'logs/{operator}-{seed}.h5'")
    operator = options.get("operator", scenario_options(scenario).get("operator"))
    if "operator" in fields and operator is None:
        raise UsageError(f"scenario {scenario!r} has no operator for {{operator}} in {template!r}", where)
    return [template.format(seed=seed, scenario=scenario, operator=operator) for seed in seeds]
