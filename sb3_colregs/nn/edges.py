"""Pairwise edge features in torch: the twin of :func:`sb3_colregs.envs.graph_features.edge_features`.

The observation stores only node kinematics (O(N) per frame); the extractor derives the O(N²)
edge features here, on whatever device and in whatever float dtype the observation tensor has.
Definitions and constants are those of :mod:`sb3_colregs.envs.graph_features` (paper Sec. 3.3.1;
CPA geometry of ``docs/reference/colregs.md``), and ``tests/test_nn.py`` checks both agree.
"""

from __future__ import annotations

import torch as th

from sb3_colregs.envs.graph_features import (
    _EPS,
    IDX,
    N_EDGE_FEATURES,
    POS_SCALE,
    TCPA_CLIP,
    TCPA_SCALE,
    VEL_SCALE,
)

__all__ = ["N_EDGE_FEATURES", "edge_features_torch"]

_IX, _IY, _IVX, _IVY = IDX["x"], IDX["y"], IDX["vx"], IDX["vy"]
_IC, _IS = IDX["cos_psi"], IDX["sin_psi"]


def edge_features_torch(nodes: th.Tensor, mask: th.Tensor, nodes_masked: bool = False) -> th.Tensor:
    """Pairwise edge features from node kinematics (same definition as the numpy reference).

    Entry ``[..., i, j, :]`` describes vessel j as seen from vessel i: d (km), cos β, sin β
    (bearing of j from i's bow), |v_j − v_i| (/VEL_SCALE), cos ψ_rel, sin ψ_rel, DCPA (km) and
    TCPA clipped to ±TCPA_CLIP, divided by TCPA_SCALE. The diagonal and every pair that involves a
    padded vessel are exactly zero. Unlike the numpy reference, non-finite garbage in padded rows
    cannot leak (padded rows are replaced by zeros before any arithmetic).

    :param nodes: (..., N, F) node features laid out as ``graph_features.NODE_FEATURES``.
    :param mask: (..., N) 1 for a real vessel, 0 for padding (any float or bool dtype).
    :param nodes_masked: the caller has already zeroed the padded rows of ``nodes`` (skips that copy).
    :return: (..., N, N, 8) edge features in the dtype and on the device of ``nodes``.
    """
    real = mask > 0.5 if mask.dtype != th.bool else mask
    if not nodes_masked:
        nodes = th.where(real[..., None], nodes, th.zeros((), dtype=nodes.dtype, device=nodes.device))
    px, py = nodes[..., _IX] * POS_SCALE, nodes[..., _IY] * POS_SCALE
    vx, vy = nodes[..., _IVX] * VEL_SCALE, nodes[..., _IVY] * VEL_SCALE
    c, s = nodes[..., _IC], nodes[..., _IS]

    # [..., i, j] = quantity of j minus quantity of i
    dpx = px[..., None, :] - px[..., :, None]
    dpy = py[..., None, :] - py[..., :, None]
    dvx = vx[..., None, :] - vx[..., :, None]
    dvy = vy[..., None, :] - vy[..., :, None]
    d = th.sqrt(dpx * dpx + dpy * dpy)
    apart = d > _EPS
    safe_d = th.clamp(d, min=_EPS)
    ci, si = c[..., :, None], s[..., :, None]
    cj, sj = c[..., None, :], s[..., None, :]
    zero = th.zeros((), dtype=nodes.dtype, device=nodes.device)
    cos_beta = th.where(apart, (dpx * ci + dpy * si) / safe_d, zero)
    sin_beta = th.where(apart, (dpy * ci - dpx * si) / safe_d, zero)
    v2 = dvx * dvx + dvy * dvy
    v_rel = th.sqrt(v2)
    moving = v2 > _EPS
    one = th.ones((), dtype=nodes.dtype, device=nodes.device)
    tcpa = th.where(moving, -(dpx * dvx + dpy * dvy) / th.where(moving, v2, one), zero)
    cross = dpx * dvy - dpy * dvx
    dcpa = th.where(moving, cross.abs() / th.where(moving, v_rel, one), d)
    out = th.stack(
        [
            d / POS_SCALE,
            cos_beta,
            sin_beta,
            v_rel / VEL_SCALE,
            cj * ci + sj * si,
            sj * ci - cj * si,
            dcpa / POS_SCALE,
            th.clamp(tcpa, -TCPA_CLIP, TCPA_CLIP) / TCPA_SCALE,
        ],
        dim=-1,
    )
    n = nodes.shape[-2]
    off_diag = ~th.eye(n, dtype=th.bool, device=nodes.device)
    pair = real[..., :, None] & real[..., None, :] & off_diag
    return th.where(pair[..., None], out, zero)
