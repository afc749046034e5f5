"""Parameter sweeps of role change: how many changes, how much robot time, per value (docs/method.md §5).

``robconf roles --sweep c_thresh=0.2:0.8:0.1`` (``Roles(sweep=[...])``) runs the rule of
:mod:`robconf.role_change` on the same confidence for every value of one parameter, the others
as given: :func:`parse_sweep` reads a range, :func:`check_sweep` checks its values against the
parameter's constraints, :func:`sweep_overrides` turns one value into the parameters' overrides
and :func:`sweep` computes the rows (the windows once per distinct horizon).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .._params import Interval, validate_params
from ..exceptions import ParameterError
from .kernels import ROBOT, changes_from_leader, decide_leader, omega_terms, robot_time, window_means
from .params import CONSTRAINTS, RoleParams

__all__ = ["SWEEP_PARAMETERS", "MAX_GRID", "parse_sweep", "check_sweep", "sweep_overrides", "sweep_grid", "sweep",
           "combine_logs"]

#: Most parameter sets one sweep grid may hold (the product of its ranges).
MAX_GRID = 10_000

#: Parameters a sweep can vary: every number of :data:`~robconf.role_change.params.CONSTRAINTS`
#: (``omegaN_max`` is one element of ``omega_max``).
SWEEP_PARAMETERS = tuple(name for name, allowed in CONSTRAINTS.items() if isinstance(allowed[-1], Interval)) + tuple(
    f"omega{i + 1}_max" for i in range(CONSTRAINTS["omega_max"][-1].n))
_SWEEP_FORM = "PARAM=START:STOP:STEP"


def parse_sweep(text: str) -> tuple[str, np.ndarray]:
    """``"c_thresh=0.2:0.8:0.1"`` -> ``("c_thresh", array([0.2, 0.3, ..., 0.8]))``.

    The stop value is included when it lies on the grid (to 1e-9 of a step). ``-`` in a
    name is read as ``_`` (``c-thresh`` works too).

    Raises
    ------
    ParameterError
        (parameter ``sweep``) Not ``PARAM=START:STOP:STEP``, an unknown name, a non-positive
        step, stop < start, or more than 10 000 values.

    Parameters
    ----------
    text : str
        ``PARAM=START:STOP:STEP``.

    Returns
    -------
    name : str
    values : ndarray
    """
    def bad(requirement: str) -> ParameterError:
        return ParameterError("sweep", requirement, text, "roles")

    name, sep, rng = str(text).partition("=")
    name = name.strip().replace("-", "_")
    if not sep:
        raise bad(f"{_SWEEP_FORM}, e.g. c_thresh=0.2:0.8:0.1")
    if name not in SWEEP_PARAMETERS:
        raise bad(f"{_SWEEP_FORM} with PARAM one of " + ", ".join(SWEEP_PARAMETERS))
    parts = rng.split(":")
    try:
        nums = [float(p) for p in parts]
    except ValueError:
        nums = []
    if len(parts) != 3 or len(nums) != 3 or not all(math.isfinite(v) for v in nums):
        raise bad(f"{_SWEEP_FORM} with three numbers, e.g. {name}=0.2:0.8:0.1")
    start, stop, step = nums
    if step <= 0:
        raise bad(f"{_SWEEP_FORM} with a positive STEP")
    if stop < start:
        raise bad(f"{_SWEEP_FORM} with STOP at or above START")
    count = int(math.floor((stop - start) / step + 1e-9)) + 1
    if count > 10_000:
        raise bad(f"a range of at most 10000 values (this one has {count}; use a larger STEP)")
    values = start + step * np.arange(count)
    return name, np.round(values, 12)


def sweep_overrides(name: str, value: float, base: Mapping[str, Any], params: RoleParams) -> dict[str, Any]:
    """The overrides one sweep value stands for, on top of the ``base`` overrides
    (``params``: the parameters in force without the sweep, for the other two ω maxima).

    Parameters
    ----------
    name : str
        The swept parameter (one of :data:`SWEEP_PARAMETERS`).
    value : float
        One value of its range.
    base : mapping
        The overrides given besides the sweep.
    params : RoleParams
        The parameters in force without the sweep.

    Returns
    -------
    dict
    """
    out = dict(base)
    if name.startswith("omega") and name.endswith("_max"):
        which = int(name[5]) - 1
        current = list(out.get("omega_max") or params.omega_max)
        current[which] = float(value)
        out["omega_max"] = current
    else:
        out[name] = float(value)
        if name == "c_thresh":
            out.pop("risk", None)  # the swept threshold replaces a risk preset
    return out

def sweep_grid(swept: Sequence[tuple[str, np.ndarray]], base: Mapping[str, Any], params: RoleParams,
               texts: Sequence[str] = ()) -> list[tuple[dict[str, float], dict[str, Any]]]:
    """Every combination of the swept ranges (a grid), each as its values and its overrides.

    Parameters
    ----------
    swept : sequence of (name, values)
        From :func:`parse_sweep`, one per swept parameter.
    base : mapping
        The overrides given besides the sweep.
    params : RoleParams
        The parameters in force without the sweep.
    texts : sequence of str
        The ranges as given, for the error.

    Returns
    -------
    list of (dict, dict)
        ``({name: value}, overrides)`` per grid point, the last parameter varying fastest.

    Raises
    ------
    ParameterError
        (parameter ``sweep``) The same parameter twice, or more than :data:`MAX_GRID` points.
    """

    names = [name for name, _ in swept]
    if len(set(names)) != len(names):
        raise ParameterError("sweep", "each parameter once", " ".join(texts) or names, "roles")
    count = math.prod(len(values) for _, values in swept)
    if count > MAX_GRID:
        raise ParameterError("sweep", f"a grid of at most {MAX_GRID} parameter sets (this one has {count})",
                             " ".join(texts) or names, "roles")
    out = []
    for combo in itertools.product(*(values for _, values in swept)):
        overrides: dict[str, Any] = dict(base)
        for name, value in zip(names, combo):
            overrides = sweep_overrides(name, float(value), overrides, params)
        out.append(({name: float(v) for name, v in zip(names, combo)}, overrides))
    return out


def combine_logs(rows_per_log: Sequence[Sequence[Mapping[str, Any]]],
                 durations: Sequence[float]) -> list[dict[str, Any]]:
    """One sweep over many logs: the rows of each grid point summed over the logs.

    Parameters
    ----------
    rows_per_log : sequence of sequence of dict
        Each log's sweep rows (the same grid, in the same order).
    durations : sequence of float
        Each log's duration on its update grid, s (for the robot's share).

    Returns
    -------
    list of dict
        Per grid point: its ``values``, ``logs``, ``changes``, ``to_robot``, ``to_human``,
        ``robot_time_s`` and ``robot_fraction`` summed over the logs, ``logs_with_changes``.
    """
    total = float(sum(durations))
    out = []
    for j, first in enumerate(rows_per_log[0]):
        rows = [log_rows[j] for log_rows in rows_per_log]
        robot = float(sum(r["robot_time_s"] for r in rows))
        out.append({
            "values": dict(first["values"]), "logs": len(rows),
            **{k: int(sum(r[k] for r in rows)) for k in ("changes", "to_robot", "to_human")},
            "robot_time_s": robot, "robot_fraction": robot / total if total > 0 else math.nan,
            "logs_with_changes": sum(r["changes"] > 0 for r in rows),
        })
    return out


def check_sweep(text: str, constraints: Mapping[str, Sequence[Any]], owner: str = "roles") -> tuple[str, np.ndarray]:
    """Parse a range and check every value against the constraints of its parameter.

    ``constraints`` maps each name of :data:`SWEEP_PARAMETERS` to its constraints (those of
    :class:`robconf.role_change.Roles`, and for ``omegaN_max`` those of one ω maximum).

    Raises
    ------
    ParameterError
        (parameter ``sweep``) naming the swept parameter and what each value must be.

    Parameters
    ----------
    text : str
        ``PARAM=START:STOP:STEP``.
    constraints : mapping of str to list
        The constraints of each swept parameter.
    owner : str
        The step named by the errors.

    Returns
    -------
    name : str
    values : ndarray
    """
    name, values = parse_sweep(text)
    for v in values:
        try:
            validate_params({name: [c for c in constraints[name] if c is not None]}, {name: float(v)}, owner)
        except ParameterError as exc:
            raise ParameterError("sweep", f"a range of {name} values, each {exc.requirement}", text, owner) from None
    return name, values


def sweep(time: np.ndarray, C: np.ndarray, params_list: Sequence[RoleParams]) -> list[dict[str, Any]]:
    """Number of changes and time under robot control for each parameter set.

    The windows depend only on n_C, so they are computed once per distinct horizon.

    Parameters
    ----------
    time : ndarray, shape (K,)
        The update grid, s.
    C : ndarray, shape (K,)
        Confidence.
    params_list : sequence of RoleParams
        One parameter set per row.

    Returns
    -------
    list of dict
        ``changes``, ``to_robot``, ``to_human``, ``robot_time_s``, ``robot_fraction`` and
        ``first_change_s`` per parameter set.
    """
    time = np.asarray(time, dtype=np.float64)
    C = np.asarray(C, dtype=np.float64)
    windows: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
    rows = []
    for p in params_list:
        if p.n_c not in windows:
            windows[p.n_c] = window_means(C, p.n_c, p.t_step)
        o1, o2, o3, om = omega_terms(*windows[p.n_c], p)
        leader, _ = decide_leader(time, om, p)
        idx = changes_from_leader(time, leader)
        to_robot = int(np.sum(leader[idx] == ROBOT))
        rt = robot_time(time, leader, p.t_step)
        rows.append({
            "changes": int(len(idx)),
            "to_robot": to_robot,
            "to_human": int(len(idx)) - to_robot,
            "robot_time_s": rt,
            "robot_fraction": rt / max(len(time) * p.t_step, 1e-300),
            "first_change_s": float(time[idx[0]]) if len(idx) else None,
        })
    return rows
