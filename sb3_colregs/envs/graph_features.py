"""Layout of the per-frame graph observation and the numpy reference of the pairwise edge features.

Each frame holds one node per vessel (row 0 = own ship, OS), expressed in the OS body frame
(x forward, y starboard) so that the policy is invariant to the absolute pose. Pairwise edge
features are *not* stored in the observation (that would be O(N²) per frame): the features
extractor derives them in torch from the node kinematics; :func:`edge_features` is the numpy twin
used by the tests (and by anyone who wants to inspect what the network sees).

Edge features follow the paper (Chen et al. 2025, Sec. 3.3.1): distance d, relative bearing β
(as cos, sin), relative speed |v_rel|, relative heading ψ_rel (as cos, sin), DCPA and TCPA.
CPA geometry as in ``docs/reference/colregs.md``: TCPA = −(p·v)/|v|², DCPA = |p × v|/|v|, |v| = 0 ⇒
TCPA = 0, DCPA = |p|.
"""

from __future__ import annotations

import numpy as np

#: Node feature columns, in order.
NODE_FEATURES: tuple[str, ...] = (
    "x",  # position forward of the OS, m / POS_SCALE
    "y",  # position to starboard of the OS, m / POS_SCALE
    "vx",  # ground velocity along the OS bow, m/s / VEL_SCALE
    "vy",  # ground velocity to OS starboard, m/s / VEL_SCALE
    "cos_psi",  # cos of heading relative to the OS heading
    "sin_psi",  # sin of heading relative to the OS heading
    "speed",  # speed over ground, m/s / VEL_SCALE
    "is_own",  # 1 for the own ship
    "is_target",  # 1 for a target vessel
    "length",  # length overall, m / LEN_SCALE
)
N_NODE_FEATURES: int = len(NODE_FEATURES)
IDX = {name: i for i, name in enumerate(NODE_FEATURES)}

#: Edge feature columns, in order (paper Sec. 3.3.1).
EDGE_FEATURES: tuple[str, ...] = ("d", "cos_beta", "sin_beta", "v_rel", "cos_psi_rel", "sin_psi_rel", "dcpa", "tcpa")
N_EDGE_FEATURES: int = len(EDGE_FEATURES)

POS_SCALE: float = 1000.0  # m: positions, d and DCPA in km
VEL_SCALE: float = 10.0  # m/s
LEN_SCALE: float = 100.0  # m
TCPA_CLIP: float = 1800.0  # s: |TCPA| beyond 30 min carries no extra information
TCPA_SCALE: float = 600.0  # s
_EPS = 1e-9


def edge_features(nodes: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Pairwise edge features from node kinematics (numpy reference of the extractor's torch code).

    Entry ``[..., i, j, :]`` describes vessel j as seen from vessel i: d = |p_j − p_i| (km),
    β = bearing of j from i's bow, |v_j − v_i| (/VEL_SCALE), ψ_rel = ψ_j − ψ_i, DCPA (km) and
    TCPA clipped to ±TCPA_CLIP and divided by TCPA_SCALE. The diagonal and every pair that
    involves a padded vessel (mask 0) are all zeros.

    :param nodes: (..., N, F) node features laid out as :data:`NODE_FEATURES`.
    :param mask: (..., N) 1 for a real vessel, 0 for padding.
    :return: (..., N, N, 8) float64 edge features laid out as :data:`EDGE_FEATURES`.
    """
    nodes = np.asarray(nodes, dtype=np.float64)
    mask = np.asarray(mask, dtype=np.float64)
    pos = nodes[..., [IDX["x"], IDX["y"]]] * POS_SCALE
    vel = nodes[..., [IDX["vx"], IDX["vy"]]] * VEL_SCALE
    c = nodes[..., IDX["cos_psi"]]
    s = nodes[..., IDX["sin_psi"]]

    dp = pos[..., None, :, :] - pos[..., :, None, :]  # [i, j] = p_j - p_i
    dv = vel[..., None, :, :] - vel[..., :, None, :]
    d = np.sqrt(np.sum(dp**2, axis=-1))
    safe_d = np.maximum(d, _EPS)
    ci, si = c[..., :, None], s[..., :, None]
    cj, sj = c[..., None, :], s[..., None, :]
    # Bearing θ of the line of sight in the OS frame, minus the heading of i.
    cos_beta = np.where(d > _EPS, (dp[..., 0] * ci + dp[..., 1] * si) / safe_d, 0.0)
    sin_beta = np.where(d > _EPS, (dp[..., 1] * ci - dp[..., 0] * si) / safe_d, 0.0)
    v2 = np.sum(dv**2, axis=-1)
    v_rel = np.sqrt(v2)
    moving = v2 > _EPS
    tcpa = np.where(moving, -np.sum(dp * dv, axis=-1) / np.where(moving, v2, 1.0), 0.0)
    cross = dp[..., 0] * dv[..., 1] - dp[..., 1] * dv[..., 0]
    dcpa = np.where(moving, np.abs(cross) / np.where(moving, v_rel, 1.0), d)
    cos_psi_rel = cj * ci + sj * si
    sin_psi_rel = sj * ci - cj * si

    out = np.stack(
        [
            d / POS_SCALE,
            cos_beta,
            sin_beta,
            v_rel / VEL_SCALE,
            cos_psi_rel,
            sin_psi_rel,
            dcpa / POS_SCALE,
            np.clip(tcpa, -TCPA_CLIP, TCPA_CLIP) / TCPA_SCALE,
        ],
        axis=-1,
    )
    n = nodes.shape[-2]
    pair_mask = mask[..., :, None] * mask[..., None, :] * (1.0 - np.eye(n))
    return out * pair_mask[..., None]
