"""The report's study page (``robconf report --study study/``, docs/method.md §12).

Read from the folder ``robconf study`` wrote (its CSV tables and figures), so the page shows
exactly the numbers of the study's files: the groups (n, mean ± SD, median [IQR] per metric),
the comparisons with Holm-corrected p, the notes, and the figures.
"""

from __future__ import annotations

import base64
import json
import os
from pathlib import Path

from ..exceptions import DataError, UsageError
from .html import esc, fmt, table

__all__ = ["study_section"]

_FIGURES = (("metrics.png", "Per metric: box and every log, by group"),
            ("confidence.png", "Confidence over normalised time per group: mean and 95 % band"),
            ("reactions.png", "Reactions per kind across subjects (thesis Table 3.7)"))


def _img(path: Path, caption: str) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return (f'<figure><img src="data:image/png;base64,{data}" alt="{esc(caption)}">'
            f"<figcaption>{esc(caption)}</figcaption></figure>")


def study_section(folder: str | os.PathLike) -> tuple[str, tuple[str, str, list[tuple[str, str]]]]:
    """The HTML of the study page and its table-of-contents entry.

    Parameters
    ----------
    folder : path-like
        A folder written by ``robconf study``.

    Returns
    -------
    html : str
    toc : (id, title, children)

    Raises
    ------
    UsageError
        The folder does not exist.
    DataError
        It is not a study folder (no ``study.json``) or a table cannot be read.
    """
    import pandas as pd  # lazy: pandas is heavy

    root = Path(folder)
    if not root.is_dir():
        raise UsageError("study folder does not exist", str(root), "run robconf study ... -o FOLDER first")
    try:
        info = json.loads((root / "study.json").read_text())
        groups = pd.read_csv(root / "groups.csv")
        comp = pd.read_csv(root / "comparisons.csv")
    except (OSError, ValueError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise DataError(f"not a readable study folder ({type(exc).__name__})", str(root),
                        "run robconf study ... -o FOLDER") from None
    by = [str(b) for b in info.get("by", [])]
    parts = [f'<section id="study"><h2>Study: {int(info.get("logs", 0))} logs by {esc(", ".join(by))}</h2>']
    counts = ", ".join(f"{esc(g)} ({n})" for g, n in info.get("groups", {}).items())
    parts.append(f"<p>Groups: {counts}.</p>")
    if len(groups):
        groups["group"] = groups[by].astype(str).agg(" / ".join, axis=1)
        wide = groups.pivot_table(index="metric", columns="group", values="mean_sd", aggfunc="first", sort=False)
        ns = groups.groupby("group")["n"].max()
        parts.append(table(["metric", *[f"{g} (n={ns[g]}): mean ± SD" for g in wide.columns]],
                           [[m, *row] for m, row in zip(wide.index, wide.to_numpy().tolist())],
                           caption="Per group (groups.csv has the medians and quartiles)"))
    if len(comp):
        comp = comp.sort_values("p_holm", na_position="last")
        hits = comp[comp["p_holm"] < 0.05]
        shown = hits if len(hits) else comp.head(10)
        caption = ("Differences with Holm-corrected p < 0.05" if len(hits)
                   else "No difference with Holm-corrected p < 0.05; the smallest p")
        parts.append(table(["metric", "groups", "design", "test", "n", "p", "p (Holm)", "effect size"],
                           [[r.metric, f"{r.group_a} vs {r.group_b}", r.design, r.test, f"{r.n_a} / {r.n_b}",
                             r.p, r.p_holm, f"{r.effect} {fmt(r.effect_size)}"] for r in shown.itertuples()],
                           caption=caption))
    for name, caption in _FIGURES:
        if (root / "figures" / name).is_file():
            parts.append(_img(root / "figures" / name, caption))
    notes = info.get("notes", [])
    if notes:
        parts.append("<h3>Notes</h3><ul>" + "".join(f"<li>{esc(n)}</li>" for n in notes) + "</ul>")
    parts.append("</section>")
    return "".join(parts), ("study", "Study", [])
