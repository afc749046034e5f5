"""The one place importing :mod:`pylsl`, and the loopback-only liblsl configuration.

liblsl reads its configuration file (the ``LSLAPICFG`` environment variable) once, when the
library is loaded, i.e. at ``import pylsl``: a process that must stay on one machine sets
``LSLAPICFG`` before anything imports :mod:`pylsl` (:func:`write_loopback_config` writes such a
file; tests and benchmarks point ``LSLAPICFG`` at it at their very start).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from ..exceptions import UsageError

__all__ = ["LOOPBACK_CONFIG", "lsl", "write_loopback_config"]

#: liblsl settings that keep discovery and data on 127.0.0.1 (no multicast group joined, no
#: IPv6, every query and reply sent to the loopback address only)
LOOPBACK_CONFIG = """\
[ports]
IPv6 = disable

[multicast]
ResolveScope = machine
ListenAddress = 127.0.0.1
MachineAddresses = {127.0.0.1}
LinkAddresses = {}
SiteAddresses = {}
OrganizationAddresses = {}
GlobalAddresses = {}

[lab]
KnownPeers = {127.0.0.1}
"""


def write_loopback_config(path: str | os.PathLike, session_id: str | None = None) -> Path:
    """Write :data:`LOOPBACK_CONFIG` to ``path`` (for ``LSLAPICFG``); returns the path.

    Parameters
    ----------
    path : path-like
        The configuration file to write.
    session_id : str, optional
        liblsl's ``[lab] SessionID``: only processes with the same id see each other's streams
        (keeps concurrent test runs apart).

    Returns
    -------
    Path
        ``path``.
    """
    text = LOOPBACK_CONFIG + (f"SessionID = {session_id}\n" if session_id else "")
    path = Path(path)
    path.write_text(text, encoding="utf-8")
    return path


def lsl() -> Any:
    """:mod:`pylsl`, imported on first use (``robconf --help`` does not load liblsl).

    Returns
    -------
    module
        The :mod:`pylsl` module.

    Raises
    ------
    UsageError
        pylsl (which ships liblsl) is not installed.
    """
    try:
        import pylsl
    except ImportError as exc:  # pragma: no cover - pylsl is a dependency
        raise UsageError(f"Lab Streaming Layer is not available ({exc})", "import pylsl",
                         "pip install pylsl") from None
    return pylsl
