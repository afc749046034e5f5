"""Progress reporting from the library without depending on a terminal library.

Long computations accept ``progress``: a callable ``progress(done, total)`` called as work
advances (units are the computation's own: frames, steps, logs). The command line passes a
rich progress bar; library users pass nothing or their own callback.
"""

from __future__ import annotations

from collections.abc import Callable

__all__ = ["ProgressCallback", "no_progress"]

ProgressCallback = Callable[[int, int], None]


def no_progress(done: int, total: int) -> None:
    """The default callback: report nothing.

    Parameters
    ----------
    done : int
        Units of work done so far.
    total : int
        Units of work in all.
    """
