"""The errors robconf raises, in one place.

Every error a user can cause is a :class:`RobconfError` whose message reads
``what (where; hint)``; the command line prints it on one line as ``error: ...`` and
exits with :attr:`RobconfError.exit_code` (docs/method.md §8: 2 bad usage or spec, 3 bad data).
"""

from __future__ import annotations

__all__ = [
    "RobconfError",
    "UsageError",
    "SpecError",
    "DataError",
    "ModelError",
    "ParameterError",
]


class RobconfError(Exception):
    """Base class of robconf's own errors.

    Parameters
    ----------
    what : str
        What is wrong, e.g. ``"time is not strictly increasing"``.
    where : str, optional
        Where it is, e.g. ``"log.h5:/streams/grip/time[41]"``.
    hint : str, optional
        What the user can do about it.
    """

    exit_code = 1

    def __init__(self, what: str, where: str | None = None, hint: str | None = None):
        self.what = str(what)
        self.where = where
        self.hint = hint
        super().__init__(self.__str__())

    def __str__(self) -> str:
        extra = "; ".join(part for part in (self.where, self.hint) if part)
        text = f"{self.what} ({extra})" if extra else self.what
        # One line, whatever the parts contain.
        return " ".join(text.split())


class UsageError(RobconfError):
    """Bad usage or option values (exit code 2)."""

    exit_code = 2


class SpecError(UsageError):
    """An invalid task spec (exit code 2); ``where`` is the place in the spec."""


class DataError(RobconfError):
    """Bad input data: not HDF5, truncated, missing or mis-shaped dataset ... (exit code 3)."""

    exit_code = 3


class ModelError(DataError):
    """A model or calibration file that cannot be used (exit code 3)."""


class ParameterError(UsageError):
    """A step parameter outside its constraints (exit code 2).

    The library names the *parameter* (``noise_k``); the command line, which knows its own
    flags, shows the flag instead through :meth:`renamed`.

    Parameters
    ----------
    param : str
        The parameter's name.
    requirement : str
        What was expected, e.g. ``"a number > 0"``.
    got : object
        The value given.
    owner : str, optional
        The step or function the parameter belongs to.
    display : str, optional
        The name shown instead of ``param`` (a command-line flag; see :meth:`renamed`).
    """

    def __init__(self, param: str, requirement: str, got: object, owner: str | None = None,
                 display: str | None = None):
        self.param = param
        self.requirement = requirement
        self.got = got
        self.owner = owner
        self.display = display or param
        where = self.display if display else (f"parameter {param} of {owner}" if owner else f"parameter {param}")
        super().__init__(f"{self.display} must be {requirement}, got {got!r}", where)

    def renamed(self, display: str) -> ParameterError:
        """The same error naming ``display`` (e.g. a command-line flag) instead of the parameter.

        Parameters
        ----------
        display : str
            The name to show, e.g. ``"--noise"``.

        Returns
        -------
        ParameterError
            A new error; this one is unchanged.
        """
        return ParameterError(self.param, self.requirement, self.got, self.owner, display)
