"""numba kernel of :meth:`ObservationBuilder.push_state <sb3_colregs.envs.observation.ObservationBuilder.push_state>`:
slide the node, mask, rules and ego windows by one frame and write the new frame in place.

The arithmetic of the numpy builder (``ObservationBuilder.frame``) and of its scalar twin
(:func:`~sb3_colregs.envs.frame_rows.node_rows`), operation for operation: numba compiles without ``fastmath``, so
there is no fused multiply-add and no reassociation, and the float32 stores round as numpy's ``astype`` does. The
cosines and sines (of the own heading and of each vessel's heading relative to it) are numpy's, computed by the
caller, so that they are numpy's elementwise functions whatever the machine; the ranges are the caller's
``np.hypot``. The visible targets are sorted by range with an insertion sort, stable like numpy's
``argsort(kind="stable")``. ``tests/test_frame_rows.py`` compares the result with the numpy builder.
``cache=True``: compiled once, then loaded from ``__pycache__``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from sb3_colregs.envs.graph_features import LEN_SCALE, POS_SCALE, VEL_SCALE


@njit(cache=True)
def _slide(win: np.ndarray) -> None:  # pragma: no cover (compiled)
    """Move frames 1… to 0… (oldest dropped): a forward copy, safe for the overlap."""
    flat = win.reshape(win.shape[0], -1)
    for t in range(flat.shape[0] - 1):
        flat[t, :] = flat[t + 1, :]


@njit(cache=True)
def push_frame(position: np.ndarray, velocity: np.ndarray, sog: np.ndarray, length: np.ndarray, ranges: np.ndarray,
               roles: np.ndarray, cos_rel: np.ndarray, sin_rel: np.ndarray, c: float, s: float, sensor_range: float,
               max_targets: int, ego: np.ndarray, nodes_w: np.ndarray, mask_w: np.ndarray, rules_w: np.ndarray,
               ego_w: np.ndarray) -> np.ndarray:  # pragma: no cover (compiled)
    """Slide the windows and write the frame; return the fleet rows shown after the own ship, nearest first, or
    ``[-1]`` (windows untouched) when a shown target's role code is not a rules column."""
    n_targets = ranges.shape[0]
    seen = np.empty(n_targets, np.int64)
    m = 0
    for j in range(n_targets):
        if ranges[j] <= sensor_range:
            k = m
            while k > 0 and ranges[seen[k - 1] - 1] > ranges[j]:
                seen[k] = seen[k - 1]
                k -= 1
            seen[k] = j + 1
            m += 1
    m = min(m, max_targets)
    for k in range(m):
        if roles[seen[k] - 1] >= rules_w.shape[2]:
            return np.full(1, -1, np.int64)
    _slide(nodes_w)
    _slide(mask_w)
    _slide(rules_w)
    _slide(ego_w)
    nodes, mask, rules = nodes_w[-1], mask_w[-1], rules_w[-1]
    nodes[:] = 0.0
    mask[:] = 0.0
    rules[:] = 0.0
    n0, e0 = position[0, 0], position[0, 1]
    for k in range(m + 1):
        i = 0 if k == 0 else seen[k - 1]
        d0 = position[i, 0] - n0
        d1 = position[i, 1] - e0
        v0, v1 = velocity[i, 0], velocity[i, 1]
        nodes[k, 0] = (d0 * c + d1 * s) / POS_SCALE
        nodes[k, 1] = (d1 * c - d0 * s) / POS_SCALE
        nodes[k, 2] = (v0 * c + v1 * s) / VEL_SCALE
        nodes[k, 3] = (v1 * c - v0 * s) / VEL_SCALE
        nodes[k, 4] = cos_rel[i]
        nodes[k, 5] = sin_rel[i]
        nodes[k, 6] = sog[i] / VEL_SCALE
        nodes[k, 7] = 1.0 if k == 0 else 0.0
        nodes[k, 8] = 0.0 if k == 0 else 1.0
        nodes[k, 9] = length[i] / LEN_SCALE
        mask[k] = 1.0
        if k > 0:
            code = roles[i - 1]
            if code > 0:
                rules[k, code] = 1.0
    for j in range(ego.shape[0]):
        ego_w[-1, j] = ego[j]
    return seen[:m]
