"""The error of an import option that does not fit the sources, in the library's words.

Library code never names a command-line flag: an :class:`OptionError` names the
:class:`~robconf.importers.ImportOptions` fields it is about as ``{field}`` placeholders
(``"pick one with {record} i"``); a notebook sees the field names, and the command line,
whose options have the fields' names, shows its flags (``--record``) through
:meth:`OptionError.with_names`.
"""

from __future__ import annotations

import re
from collections.abc import Mapping

from ..exceptions import DataError, ParameterError, UsageError

__all__ = ["OptionError", "SourceError"]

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
        UsageError.__init__(self, *_formatted(self.parts, self.names))

    def with_names(self, names: Mapping[str, str]) -> OptionError:
        """The same error showing ``names`` (field -> e.g. a flag) for the fields."""
        return OptionError(self.param, *self.parts, names={**self.names, **names})

    def renamed(self, display: str) -> OptionError:
        """The same error showing ``display`` for the field at fault."""
        return self.with_names({self.param: display})


class SourceError(DataError):
    """Bad input data whose hint names import options as ``{field}`` (exit code 3),
    e.g. ``"name the format with {format}"``; see :class:`OptionError`."""

    def __init__(self, what: str, where: str | None = None, hint: str | None = None,
                 names: Mapping[str, str] | None = None):
        self.parts = (what, where, hint)
        self.names = _Names(names or {})
        super().__init__(*_formatted(self.parts, self.names))

    def with_names(self, names: Mapping[str, str]) -> SourceError:
        """The same error showing ``names`` (field -> e.g. a flag) for the fields."""
        return SourceError(*self.parts, names={**self.names, **names})


#: ``{{`` / ``}}`` (a literal brace) or ``{field}`` (an option's name)
_PLACEHOLDER = re.compile(r"\{\{|\}\}|\{([a-z][a-z_]*)\}")


def _fields() -> set[str]:
    import dataclasses

    from . import ImportOptions

    return {f.name for f in dataclasses.fields(ImportOptions)}


def _substitute(text: str, names: Mapping[str, str]) -> str:
    """``text`` with ``{field}`` replaced by how ``names`` shows the field.

    Not :meth:`str.format`: the messages hold what the user typed (a field ``a{}.b``, a
    column ``{x}``), and user text must never be read as a format string (``{}`` would raise
    IndexError). Only the names of :class:`ImportOptions` fields are placeholders; any other
    brace is shown as it is.
    """
    known = _fields()

    def repl(m: re.Match[str]) -> str:
        if m.group(0) in ("{{", "}}"):
            return m.group(0)[0]
        field = m.group(1)
        return names[field] if field in known or field in names else m.group(0)

    return _PLACEHOLDER.sub(repl, text)


def _formatted(parts: tuple[str | None, ...], names: Mapping[str, str]) -> tuple[str, str | None, str | None]:
    what, where, hint = (None if p is None else _substitute(p, names) for p in parts)
    return what or "", where, hint
