"""Episode metrics of a ColregsNav episode (the quantities of the paper's Table 5), from its trajectory.

Definitions (all SI; the evaluation harness converts to km / nm / 10⁻³ rad/m for tables):

* ``path_length_m``: Σ |p_{t+1} − p_t| of the own ship's ground track.
* ``mean_abs_curvature_rad_per_m``: Σ |Δθ_t| / path length, with θ_t the direction of the ground-track segment
  t (the discrete form of ∫|κ| ds / ∫ds; segments shorter than 1 cm are skipped).
* ``min_range_m``: realised minimum true distance to any target (centre to centre); None without targets.
* ``min_range_per_target_m``, ``min_dcpa_m``: per target, the realised minimum range, and the minimum
  *predicted* DCPA over the samples where the CPA is imminent (0 ≤ TCPA ≤ :data:`IMMINENT_TCPA_S`; the realised
  minimum range when there is none). Scenarios start on collision courses (DCPA ≈ 0 at t = 0), so a minimum over
  the whole approach would be ≈ 0 for every controller; restricted to the last two minutes before CPA it measures
  the passing distance the controller had set up, which is what the paper's "minimum DCPA" compares. The
  realised minimum range is the ground truth next to it; ``reference/colregs.md`` asks to keep the two apart.
* ``energy_mj`` from the world's energy meter; ``compliance_rate`` and the per-encounter results from
  :func:`sb3_colregs.colregs.score_episode`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sb3_colregs.colregs import ColregsConfig, cpa, score_episode
from sb3_colregs.world.trajectory import Trajectory

#: Look-ahead (s) within which a predicted CPA counts as imminent for ``min_dcpa_m``.
IMMINENT_TCPA_S: float = 120.0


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
        ahead = np.where((tcpa >= 0) & (tcpa <= IMMINENT_TCPA_S), dcpa, np.inf).min(axis=0)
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
