"""In-memory pieces of a robconf log, used to build new logs (simulate, import).

A log on disk is read through :mod:`robconf.io`; these small containers describe what a
new log holds before :func:`robconf.io.write_log` writes it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    import pandas

__all__ = ["Stream", "Table", "LogData"]


@dataclass
class Stream:
    """Signals recorded by one device at one clock.

    Parameters
    ----------
    time : ndarray, shape (T,)
        Sample times in seconds, strictly increasing.
    signals : dict of str to ndarray
        Each array has ``T`` rows.
    units : dict of str to str
        Unit of each signal (``unit`` attribute); missing means SI / dimensionless.
    attrs : dict
        Group attributes of the stream (e.g. ``cell_max``, ``wrap_axis``, ``classes``).
    """

    time: np.ndarray
    signals: dict[str, np.ndarray] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)
    attrs: dict[str, Any] = field(default_factory=dict)


@dataclass
class Table:
    """A table: equal-length 1-D columns, written as a group with a ``columns`` attribute.

    Parameters
    ----------
    columns : dict of str to ndarray
        Column name to values (1-D, equal length), in order.
    attrs : dict, optional
        Attributes of the table's group.
    """

    columns: dict[str, np.ndarray]
    attrs: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(next(iter(self.columns.values()))) if self.columns else 0

    def to_frame(self) -> pandas.DataFrame:
        """The table as a pandas DataFrame, one column per column in order (one row per row).

        Returns
        -------
        pandas.DataFrame
            The columns in order.
        """
        import pandas as pd

        return pd.DataFrame({name: np.asarray(values) for name, values in self.columns.items()})


@dataclass
class LogData:
    """A whole log before it is written.

    ``truth`` is a nested mapping written under ``/truth``: an ndarray becomes a dataset, a
    dict a subgroup, a :class:`Table` a table, and a scalar, string or list an attribute.

    Parameters
    ----------
    streams : dict of str to Stream
        The streams, by name.
    meta : dict, optional
        ``/meta`` attributes.
    truth : dict, optional
        Ground truth, as described above.
    """

    streams: dict[str, Stream]
    meta: dict[str, Any] = field(default_factory=dict)
    truth: dict[str, Any] = field(default_factory=dict)
