"""Per-cell building blocks of applying a calibration: the calibrated frames of a chunk, the
fill of dead and hot cells from live neighbours, the circular centre of pressure, and the
single-thread BLAS limit the small per-chunk products need.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["CalibratedFrames", "fill_map", "circular_cop"]


@dataclass
class CalibratedFrames:
    """Calibrated frames of one chunk; every array has the chunk's ``T`` rows.

    Attributes
    ----------
    pressure : ndarray, float32 (T, rows, cols), or None
        Calibrated cell values (``max(0, raw − offset − k·noise)·gain``, dead/hot cells filled);
        None when only the per-frame features were asked for.
    total : ndarray, float32 (T,)
        Σ pressure.
    force : ndarray, float32 (T,)
        Force in N from the force model (NaN when the calibration has none).
    active_cells : ndarray, int32 (T,)
        Live cells with a raw value above the active threshold (default 25).
    contact_area : ndarray, float32 (T,)
        ``active_cells`` × cell area (m² when ``cell_pitch_m`` is known, else in cells).
    cop_axial : ndarray, float32 (T,)
        Centre of pressure along the bar, from the outer edge of row 0 (row i spans
        i..i+1 pitches), in m (or in rows without ``cell_pitch_m``); NaN on an empty frame.
    cop_angle : ndarray, float32 (T,)
        Circular mean angle of the pressure around the bar in rad, 0..2π (column j spans
        2π·j/cols .. 2π·(j+1)/cols, so the wrap seam is at 0); NaN on an empty frame.
    saturated_cells : ndarray, int32 (T,)
        Live cells at ``cell_max``.
    """

    pressure: np.ndarray | None
    total: np.ndarray
    force: np.ndarray
    active_cells: np.ndarray
    contact_area: np.ndarray
    cop_axial: np.ndarray
    cop_angle: np.ndarray
    saturated_cells: np.ndarray

    def __len__(self) -> int:
        return len(self.total)



def fill_map(bad: np.ndarray, wrap_axis: int | None = 2) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """How to fill bad cells from live ones: flat indices and weights.

    Each bad cell becomes the mean of its live 8-neighbours (columns wrap when
    ``wrap_axis == 2``, rows when it is 1). A bad cell with no live neighbour takes the
    mean of its already-resolved neighbours, so a cluster is filled from its rim inward.

    Parameters
    ----------
    bad : ndarray of bool, (rows, cols)
    wrap_axis : int or None
        Axis of the (T, rows, cols) array that wraps around the bar.

    Returns
    -------
    targets : ndarray of int (n_bad,)
        Flat indices of the bad cells.
    sources : ndarray of int (n_bad, m)
        Flat indices of live cells each bad cell is computed from (padded with 0).
    weights : ndarray of float32 (n_bad, m)
        Their weights (0 for padding); each row sums to 1 (or to 0 when no live cell exists).
    """
    rows, cols = bad.shape
    todo = [int(i) for i in np.flatnonzero(bad)]
    # Each resolved cell is a weight vector over live cells.
    resolved: dict[int, dict[int, float]] = {int(i): {int(i): 1.0} for i in np.flatnonzero(~bad)}

    def neighbours(i: int) -> list[int]:
        r, c = divmod(i, cols)
        out = []
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                if dr == 0 and dc == 0:
                    continue
                rr, cc = r + dr, c + dc
                if wrap_axis == 2:
                    cc %= cols
                elif wrap_axis == 1:
                    rr %= rows
                if 0 <= rr < rows and 0 <= cc < cols and (rr, cc) != (r, c):
                    out.append(rr * cols + cc)
        return sorted(set(out))

    order: list[int] = []
    while todo:
        progress = []
        for i in todo:
            known = [j for j in neighbours(i) if j in resolved]
            if known:
                weights: dict[int, float] = {}
                for j in known:
                    for src, w in resolved[j].items():
                        weights[src] = weights.get(src, 0.0) + w / len(known)
                progress.append((i, weights))
        if not progress:  # nothing live at all
            for i in todo:
                resolved[i] = {}
                order.append(i)
            break
        for i, weights in progress:
            resolved[i] = weights
            order.append(i)
        done = {i for i, _ in progress}
        todo = [i for i in todo if i not in done]
    targets = np.array(sorted(order), dtype=np.int64)
    width = max([len(resolved[i]) for i in targets] + [1])
    sources = np.zeros((len(targets), width), dtype=np.int64)
    weights_arr = np.zeros((len(targets), width), dtype=np.float32)
    for k, i in enumerate(targets):
        items = sorted(resolved[int(i)].items())
        if items:
            sources[k, : len(items)] = [s for s, _ in items]
            weights_arr[k, : len(items)] = [w for _, w in items]
    return targets, sources, weights_arr


def circular_cop(col_sums: np.ndarray, total: np.ndarray | None = None) -> np.ndarray:
    """Circular mean angle (rad, 0..2π) of per-column pressure sums (T, cols).

    Column ``j`` spans ``[2π·j/cols, 2π·(j+1)/cols)`` and sits at its centre, so the seam
    between the last and the first column is at 0 (= 2π); an empty frame (or one whose pressure is spread so
    evenly that the mean vector vanishes) gives NaN.
    """
    col_sums = np.asarray(col_sums, dtype=np.float32)
    cols = col_sums.shape[-1]
    theta = 2.0 * np.pi * (np.arange(cols) + 0.5) / cols
    c = col_sums @ np.cos(theta).astype(np.float32)
    s = col_sums @ np.sin(theta).astype(np.float32)
    angle = np.mod(np.arctan2(s, c), 2.0 * np.pi).astype(np.float32)
    if total is None:
        total = col_sums.sum(axis=-1)
    length = np.hypot(c, s)
    empty = (np.asarray(total) <= 0) | (length <= 1e-6 * np.maximum(np.asarray(total), 1e-30))
    angle[empty] = np.nan
    # arctan2 can round to exactly 2π after the mod in float32.
    angle[angle >= np.float32(2.0 * np.pi)] = 0.0
    return angle


_BLAS_CONTROLLER: Any = None


def _single_thread_blas():
    """BLAS limited to one thread for the small matrix products of :meth:`Calibration.apply_frames`.

    Multithreaded OpenBLAS on a (T, cells) x (cells, 4) product is ten times slower than one
    thread when the machine is busy; threadpoolctl (a scikit-learn dependency) sets the limit.
    """
    global _BLAS_CONTROLLER
    try:
        if _BLAS_CONTROLLER is None:
            from threadpoolctl import ThreadpoolController

            _BLAS_CONTROLLER = ThreadpoolController()
        return _BLAS_CONTROLLER.limit(limits=1, user_api="blas")
    except Exception:  # threadpoolctl missing or unable to see the BLAS: run as is
        import contextlib

        return contextlib.nullcontext()
