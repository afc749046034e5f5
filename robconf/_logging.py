"""robconf's log records: one logger, ``verbose=`` on library calls (after MNE's ``_logging``).

The library never prints. Diagnostics a user should see (a dropout, a fit that hit a bound, a
stale sensor) are ``logger.warning`` records of the ``"robconf"`` logger; progress notes are
``logger.info``; details for developers ``logger.debug``. A notebook sees warnings through
Python's default handling; the command line installs one handler that prints
``warning: ...`` on stderr and maps ``-v``/``-q`` to levels.
"""

from __future__ import annotations

import contextlib
import functools
import inspect
import logging
from collections.abc import Callable, Iterator
from typing import Any, TypeVar

__all__ = ["logger", "set_log_level", "use_log_level", "verbose"]

logger = logging.getLogger("robconf")

_LEVELS = {"debug": logging.DEBUG, "info": logging.INFO, "warning": logging.WARNING,
           "error": logging.ERROR, "critical": logging.CRITICAL}

F = TypeVar("F", bound=Callable[..., Any])


def _level(value: bool | str | int | None) -> int | None:
    if value is None:
        return None
    if isinstance(value, bool):
        return logging.INFO if value else logging.WARNING
    if isinstance(value, str):
        try:
            return _LEVELS[value.lower()]
        except KeyError:
            from .exceptions import ParameterError

            raise ParameterError("verbose", "True, False, an int or one of " + ", ".join(_LEVELS), value) from None
    return int(value)


def set_log_level(verbose: bool | str | int | None) -> int:
    """Set the level of the ``"robconf"`` logger; returns the previous level.

    ``True`` is INFO, ``False`` WARNING, a string a level name, an int a level.

    Parameters
    ----------
    verbose : bool, str, int or None
        The level; None leaves it as it is.

    Returns
    -------
    int
        The previous level.
    """
    old = logger.level
    level = _level(verbose)
    if level is not None:
        logger.setLevel(level)
    return old


@contextlib.contextmanager
def use_log_level(verbose: bool | str | int | None) -> Iterator[None]:
    """Within the block the ``"robconf"`` logger has the given level (``None``: unchanged).

    Parameters
    ----------
    verbose : bool, str, int or None
        The level within the block (as for :func:`set_log_level`).

    Yields
    ------
    None
        The block runs at that level; the previous level is restored afterwards.
    """
    old = set_log_level(verbose)
    try:
        yield
    finally:
        logger.setLevel(old)


def verbose(function: F) -> F:
    """Decorator: a ``verbose=`` keyword sets the log level for the duration of the call.

    Parameters
    ----------
    function : callable
        A function with a keyword parameter ``verbose``.

    Returns
    -------
    callable
        The wrapped function.
    """
    if "verbose" not in inspect.signature(function).parameters:
        raise TypeError(f"{function.__name__} has no verbose parameter")

    @functools.wraps(function)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        with use_log_level(kwargs.get("verbose")):
            return function(*args, **kwargs)

    return wrapper  # type: ignore[return-value]
