"""numba kernel of :func:`~sb3_colregs.planning.smoothing.segment_costs` (the shortcut's line integrals).

A line-by-line translation of the numpy function's per-sample arithmetic: sample ``j`` of segment ``i`` sits at
``p0 + ((j + 0.5) / n_i) · d`` (a multiply then an add, no FMA: numba compiles without ``fastmath``), its cell is
``floor((p − origin) / resolution)`` clipped to the grid, and the samples' ``cost · (length_i / n_i)`` are summed in
sample order from 0.0, as ``np.bincount`` sums its weights; so the result is bit-identical. The lengths and sample
counts come from numpy (``np.hypot``, ``np.ceil``), not from numba's own hypot. The numpy function stays the oracle
(``tests/test_smoothing_numba.py``). ``cache=True``: compiled once, loaded from ``__pycache__`` afterwards.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def segment_costs(p0: np.ndarray, d: np.ndarray, length: np.ndarray, n: np.ndarray, cost_grid: np.ndarray,
                  n_min: float, e_min: float, resolution: float) -> np.ndarray:  # pragma: no cover (compiled)
    """Line integral of the cell cost along each segment ``p0[i] → p0[i] + d[i]`` in ``n[i]`` pieces."""
    rows_max = cost_grid.shape[0] - 1
    cols_max = cost_grid.shape[1] - 1
    out = np.zeros(p0.shape[0])
    for i in range(p0.shape[0]):
        ni = n[i]
        piece = length[i] / ni
        acc = 0.0
        for j in range(ni):
            frac = (j + 0.5) / ni
            pn = p0[i, 0] + frac * d[i, 0]
            pe = p0[i, 1] + frac * d[i, 1]
            r = math.floor((pn - n_min) / resolution)  # an int64 in numba
            c = math.floor((pe - e_min) / resolution)
            r = min(max(r, 0), rows_max)
            c = min(max(c, 0), cols_max)
            acc += cost_grid[r, c] * piece
        out[i] = acc
    return out
