"""Episode metrics of a ColregsNav episode (the quantities of the paper's Table 5), from its trajectory.

Definitions (all SI; the evaluation harness converts to km / nm / 10⁻³ rad/m for tables):

* ``path_length_m``: Σ |p_{t+1} − p_t| of the own ship's ground track.
* ``mean_abs_curvature_rad_per_m``: Σ |Δθ_t| / path length, with θ_t the direction of the ground-track segment
  t (the discrete form of ∫|κ| ds / ∫ds; segments shorter than 1 cm are skipped).
* ``min_range_m``: realised minimum true distance to any target (centre to centre); None without targets.
* ``min_range_per_target_m``, ``min_dcpa_m``: per target, the realised minimum range, and the minimum
  *predicted* DCPA over the samples where the CPA still lies ahead (TCPA ≥ 0; the realised minimum range when it
  never does). ``reference/colregs.md`` asks to keep these two apart.
* ``energy_mj`` from the world's energy meter; ``compliance_rate`` and the per-encounter results from
  :func:`sb3_colregs.colregs.score_episode`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sb3_colregs.colregs import ColregsConfig, cpa, score_episode
from sb3_colregs.world.trajectory import Trajectory


def path_length_and_curvature(position: np.ndarray) -> tuple[float, float]:
    """Length (m) and mean absolute curvature (rad/m) of a polyline.

    :param position: (T, 2) positions, m.
    :return: ``(length, mean |κ|)``; curvature 0 for fewer than two usable segments.
    """
    seg = np.diff(position, axis=0)
    ds = np.hypot(seg[:, 0], seg[:, 1])
    length = float(ds.sum())
    keep = ds > 1e-2
    if keep.sum() < 2 or length <= 0:
        return length, 0.0
    theta = np.arctan2(seg[keep, 1], seg[keep, 0])
    dtheta = (np.diff(theta) + np.pi) % (2 * np.pi) - np.pi
    return length, float(np.abs(dtheta).sum() / length)


def episode_metrics(
    traj: Trajectory,
    *,
    success: bool,
    collision: bool,
    grounding: bool,
    timeout: bool,
    energy_mj: float,
    colregs_config: ColregsConfig | None = None,
) -> dict[str, Any]:
    """All episode metrics as a JSON-able dict.

    :param traj: the episode's trajectory (vessel 0 = own ship).
    :param success: the goal was reached.
    :param collision: the episode ended in a collision with a vessel.
    :param grounding: the episode ended on land.
    :param timeout: the episode was truncated by the time limit.
    :param energy_mj: energy used by the own ship, MJ.
    :param colregs_config: scoring distances (default :class:`ColregsConfig`).
    """
    length, curvature = path_length_and_curvature(traj.position[:, 0])
    out: dict[str, Any] = {
        "success": bool(success),
        "collision": bool(collision),
        "grounding": bool(grounding),
        "timeout": bool(timeout),
        "path_length_m": length,
        "mean_abs_curvature_rad_per_m": curvature,
        "energy_mj": float(energy_mj),
        "duration_s": float(traj.time[-1] - traj.time[0]),
    }
    if traj.n_vessels > 1:
        rel_pos = traj.position[:, 1:] - traj.position[:, :1]
        vel = traj.ground_velocity
        rel_vel = vel[:, 1:] - vel[:, :1]
        ranges = np.hypot(rel_pos[..., 0], rel_pos[..., 1])
        dcpa, tcpa = cpa(rel_pos, rel_vel)
        realised = ranges.min(axis=0)
        ahead = np.where(tcpa >= 0, dcpa, np.inf).min(axis=0)
        min_dcpa = np.where(np.isfinite(ahead), ahead, realised)
        out["min_range_m"] = float(realised.min())
        out["min_range_per_target_m"] = realised.tolist()
        out["min_dcpa_m"] = min_dcpa.tolist()
    else:
        out["min_range_m"] = None  # no target: JSON has no inf
        out["min_range_per_target_m"] = []
        out["min_dcpa_m"] = []
    compliance = score_episode(traj, colregs_config)
    out["compliance"] = compliance.to_dict()
    out["compliance_rate"] = compliance.compliance_rate
    out["n_encounters"] = len(compliance.encounters)
    return out
