"""Role change (thesis ch. 5; docs/method.md §5): when the robot takes control and gives it back.

The modules, each importing only those before it:

- :mod:`~robconf.role_change.params`: the one parameter model (the spec's ``roles:`` section and
  the step's parameters), checks and defaults (imports nothing of :mod:`robconf.scoring`, whose
  spec imports it);
- :mod:`~robconf.role_change.kernels`: window means, ω terms, the leader rule (numpy only);
- :mod:`~robconf.role_change.results`: reading ``/confidence``, the changes table, :class:`RolesResult`;
- :mod:`~robconf.role_change.sweep`: parameter sweeps (``robconf.role_change.sweep`` is that module);
- :mod:`~robconf.role_change.step`: the :class:`Roles` step and :func:`roles`.

The names below are loaded on first use (PEP 562): importing
:mod:`robconf.role_change.params` (as :mod:`robconf.scoring.spec` does) must not import the
step, which imports the spec.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover
    from .kernels import (
        HUMAN,
        ROBOT,
        LeaderState,
        RoleSeries,
        WindowState,
        changes_from_leader,
        compute_roles,
        decide_leader,
        dominant_terms,
        dwell_elapsed,
        leader_update,
        omega_terms,
        robot_time,
        switch_wanted,
        window_means,
        window_terms,
    )
    from .params import LN3, RoleParams, RolesSection, horizon_steps, role_params
    from .results import ConfidenceData, RolesResult
    from .step import Roles, roles

#: each public name and the module that defines it
_LAZY = {
    **dict.fromkeys(("LN3", "RoleParams", "RolesSection", "role_params", "horizon_steps"), "params"),
    **dict.fromkeys(("HUMAN", "ROBOT", "window_means", "window_terms", "WindowState", "omega_terms", "LeaderState",
                     "switch_wanted", "dwell_elapsed", "leader_update", "decide_leader", "changes_from_leader",
                     "RoleSeries", "compute_roles", "dominant_terms", "robot_time"), "kernels"),
    **dict.fromkeys(("ConfidenceData", "RolesResult"), "results"),
    **dict.fromkeys(("Roles", "roles"), "step"),
}

__all__ = [  # the same names as _LAZY (tests/test_roles_params.py checks)
    "LN3", "RoleParams", "RolesSection", "role_params", "horizon_steps",
    "HUMAN", "ROBOT", "window_means", "window_terms", "WindowState", "omega_terms", "LeaderState", "switch_wanted",
    "dwell_elapsed", "leader_update", "decide_leader", "changes_from_leader", "RoleSeries", "compute_roles",
    "dominant_terms", "robot_time",
    "ConfidenceData", "RolesResult",
    "Roles", "roles",
]


def __getattr__(name: str) -> Any:
    # lazy on purpose (see the module docstring): a submodule is imported when one of its names is first used
    if name in _LAZY:
        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
