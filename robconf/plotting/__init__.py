"""Figures. matplotlib is imported lazily inside each function; each plot returns ``(fig, axes)``
and never shows. This module holds what every figure shares: the accepted file formats, the
check of a figure path made before any computation, and saving by extension.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..exceptions import UsageError

__all__ = ["FIGURE_FORMATS", "check_figure_path", "save_figure", "sibling_figure", "use_agg"]

#: Extensions a figure path may have; the format follows the extension.
FIGURE_FORMATS = (".png", ".svg", ".pdf")


def use_agg() -> None:
    """Set up matplotlib for robconf's figures: drawn off-screen (Agg), every text literally.

    Figure text comes from logs (file names, ``unit`` attributes, signal and stream names), and
    matplotlib parses ``$...$`` in any text as math markup: a nested ``$x^{x^{...}}$`` made
    ``score --plot`` and ``report`` fail (RecursionError) and ``$\\bad$`` emptied a figure.
    robconf's own labels use no markup, so ``text.parse_math`` is turned off for every text
    created from now on in this process (like the Agg backend, a process-wide setting).
    """
    import matplotlib  # lazily: only the commands that draw pay for it

    matplotlib.use("Agg")
    matplotlib.rcParams["text.parse_math"] = False


def check_figure_path(path: Any) -> None:
    """Refuse a figure path before anything is computed: unknown extension or missing folder.

    Parameters
    ----------
    path : path-like
        The figure file to be written.

    Raises
    ------
    UsageError
        The extension is not one of :data:`FIGURE_FORMATS`, the folder does not exist, or
        the path is a folder.
    """
    p = Path(str(path))
    if p.suffix.lower() not in FIGURE_FORMATS:
        raise UsageError(f"unknown figure format {p.suffix or '(none)'!r}", f"figure path {path}",
                         "use a .png, .svg or .pdf file name")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise UsageError("figure folder does not exist", str(parent), "create it first; robconf does not")
    if p.is_dir():
        raise UsageError("figure path is a directory", str(p))


def save_figure(fig: Any, path: Any, dpi: int = 130) -> None:
    """Save by the file's extension (PNG at ``dpi``), tightly cropped, and close the figure.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure; closed afterwards.
    path : path-like
        The file; its extension (``.png``, ``.svg``, ``.pdf``) chooses the format.
    dpi : int
        Resolution of a PNG.
    """
    import matplotlib.pyplot as plt

    from ..io.files import atomic_path

    p = Path(str(path))
    ext = p.suffix.lower().lstrip(".")
    try:
        with atomic_path(p) as tmp:  # like every robconf output: complete or absent
            fig.savefig(tmp, dpi=dpi if ext == "png" else None, format=ext, bbox_inches="tight")
    finally:
        plt.close(fig)


def sibling_figure(path: Any, name: str) -> Path:
    """Where a command's further figure goes beside ``FIG.EXT``: ``FIG-name.EXT``.

    Parameters
    ----------
    path : path-like
        The main figure's path ``FIG.EXT``.
    name : str
        The further figure's name.

    Returns
    -------
    Path
        ``FIG-name.EXT`` in the same folder.
    """
    p = Path(str(path))
    return p.with_name(f"{p.stem}-{name}{p.suffix}")
