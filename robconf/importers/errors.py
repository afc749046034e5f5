"""The error of an import option that does not fit the sources, in the library's words.

Library code never names a command-line flag: an :class:`OptionError` names the
:class:`~robconf.importers.ImportOptions` fields it is about as ``{field}`` placeholders
(``"pick one with {record} i"``); a notebook sees the field names, and the command line,
whose options have the fields' names, shows its flags (``--record``) through
:meth:`OptionError.with_names`.
"""

from __future__ import annotations

import re
import string
from collections.abc import Mapping

from ..exceptions import ParameterError, UsageError

__all__ = ["OptionError"]

_FIELD = re.compile(r"\{(\w+)\}")


class _Names(dict):
    def __missing__(self, key: str) -> str:
        return key


class OptionError(ParameterError):
    """An import option that does not fit the sources (exit code 2).

    Parameters
    ----------
    param : str
        The :class:`~robconf.importers.ImportOptions` field at fault.
    what, where, hint : str
        The message parts; ``{field}`` stands for the name of an option (``{rate}``), a
        literal ``{record}`` placeholder of an output name is written ``{{record}}``.
    names : mapping, optional
        Field -> how to show it (default: the field's own name).
    """

    def __init__(self, param: str, what: str, where: str | None = None, hint: str | None = None,
                 names: Mapping[str, str] | None = None):
        self.param = param
        self.requirement = what
        self.got = None
        self.owner = "import"
        self.parts = (what, where, hint)
        self.names = _Names(names or {})
        self.display = self.names[param]
        formatter = string.Formatter()
        what_, where_, hint_ = (None if p is None else formatter.vformat(p, (), self.names) for p in self.parts)
        UsageError.__init__(self, what_ or "", where_, hint_)

    @property
    def fields(self) -> list[str]:
        """The option fields the message mentions."""
        return sorted({m for p in self.parts if p for m in _FIELD.findall(p.replace("{{", "").replace("}}", ""))}
                      | {self.param})

    def with_names(self, names: Mapping[str, str]) -> OptionError:
        """The same error showing ``names`` (field -> e.g. a flag) for the fields."""
        return OptionError(self.param, *self.parts, names={**self.names, **names})

    def renamed(self, display: str) -> OptionError:
        """The same error showing ``display`` for the field at fault."""
        return self.with_names({self.param: display})
