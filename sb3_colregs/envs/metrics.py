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
  realised minimum range is the ground truth next to it; ``docs/reference/colregs.md`` asks to keep the two apart.
* ``energy_mj`` from the world's energy meter; ``compliance_rate`` (binary: compliant / encounters),
  ``compliance_score`` (continuous: mean per-encounter score in [0, 1]) and the per-encounter results from
  :func:`sb3_colregs.colregs.score_episode` (``docs/reference/colregs.md``, "Compliance scoring").

The env reports them as an :class:`EpisodeMetrics` turned into a dict (``info["episode_metrics"]``, same keys
as :meth:`EpisodeMetrics.to_dict`). Over several episodes the COLREGs compliance rate has one definition,
:func:`pooled_compliance_rate`: compliant encounters / encounters, pooled over all episodes (an episode with
five encounters weighs five times one with a single encounter; episodes without encounters do not count).
Every consumer (evaluation tables, the reward-weight study, the curriculum, the plots) uses it. The continuous
compliance score is pooled the same way, :func:`pooled_compliance_score`: Σ encounter scores / Σ encounters.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass, field, fields
from typing import Any

import numpy as np

from sb3_colregs.colregs import ColregsConfig, EpisodeCompliance, cpa, score_episode
from sb3_colregs.colregs.trajectory import Trajectory
from sb3_colregs.units import wrap_to_pi

#: Look-ahead (s) within which a predicted CPA counts as imminent for ``min_dcpa_m``.
IMMINENT_TCPA_S: float = 120.0


@dataclass
class EpisodeMetrics:
    """The metrics of one finished episode (module docstring for the definitions; SI units).

    :param success: the goal was reached.
    :param collision: the episode ended in a collision with a vessel.
    :param grounding: the episode ended on land.
    :param timeout: the time limit truncated the episode.
    :param path_length_m: length of the own ship's ground track, m.
    :param mean_abs_curvature_rad_per_m: mean |curvature| of the ground track, rad/m.
    :param energy_mj: own-ship propulsion energy, MJ.
    :param duration_s: episode duration, s.
    :param min_range_m: realised minimum range to any target, m (None without targets).
    :param min_range_per_target_m: realised minimum range per target, m.
    :param min_dcpa_m: minimum imminent predicted DCPA per target, m.
    :param compliance: the :class:`~sb3_colregs.colregs.EpisodeCompliance` as a dict (per-encounter results).
    :param compliance_rate: compliant / encounters of this episode (None without encounters).
    :param n_encounters: encounters with a COLREGs role.
    :param out_of_area: the own ship left the chart (set by the env).
    :param scenario: scenario name (set by the env).
    :param episode_return: undiscounted return (set by the env).
    :param n_replans: route replans after the initial plan (set by the env).
    :param compliance_score: mean continuous encounter score of this episode in [0, 1] (None without
        encounters); appended after the older fields so that their keys keep their order.
    """

    success: bool
    collision: bool
    grounding: bool
    timeout: bool
    path_length_m: float
    mean_abs_curvature_rad_per_m: float
    energy_mj: float
    duration_s: float
    min_range_m: float | None = None
    min_range_per_target_m: list[float] = field(default_factory=list)
    min_dcpa_m: list[float] = field(default_factory=list)
    compliance: dict[str, Any] = field(default_factory=dict)
    compliance_rate: float | None = None
    n_encounters: int = 0
    out_of_area: bool = False
    scenario: str = ""
    episode_return: float = 0.0
    n_replans: int = 0
    compliance_score: float | None = None

    @property
    def n_compliant(self) -> int:
        """Compliant encounters of this episode."""
        return int(self.compliance.get("n_compliant") or 0)

    def to_dict(self) -> dict[str, Any]:
        """The JSON-able dict of ``info["episode_metrics"]``."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> EpisodeMetrics:
        """Rebuild from :meth:`to_dict` output (unknown keys are an error: they would be silently lost).

        :raises ValueError: on unknown or missing keys.
        """
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ValueError(f"EpisodeMetrics.from_dict: unknown keys {unknown}")
        try:
            return cls(**dict(data))
        except TypeError as exc:
            raise ValueError(f"EpisodeMetrics.from_dict: {exc}") from exc


def _encounter_counts(ep: EpisodeMetrics | Mapping[str, Any]) -> tuple[int, int]:
    """(n_compliant, n_encounters) of one episode given as EpisodeMetrics, its dict or an evaluation record."""
    if isinstance(ep, EpisodeMetrics):
        return ep.n_compliant, int(ep.n_encounters)
    n_enc = int(ep.get("n_encounters") or 0)
    if "n_compliant" in ep:  # flat evaluation record
        return int(ep.get("n_compliant") or 0), n_enc
    comp = ep.get("compliance") or {}
    return int(comp.get("n_compliant") or 0), n_enc


def pooled_compliance_rate(episodes: Iterable[EpisodeMetrics | Mapping[str, Any]]) -> float | None:
    """The COLREGs compliance rate of several episodes: Σ compliant encounters / Σ encounters.

    :param episodes: :class:`EpisodeMetrics`, their dicts (``info["episode_metrics"]``) or flat evaluation
        records (with ``n_compliant`` and ``n_encounters``).
    :return: the rate in [0, 1], or None when no episode had an encounter.
    """
    n_ok = n_enc = 0
    for ep in episodes:
        ok, enc = _encounter_counts(ep)
        n_ok += ok
        n_enc += enc
    return n_ok / n_enc if n_enc else None


def _score_sum(ep: EpisodeMetrics | Mapping[str, Any]) -> tuple[float, int] | None:
    """(Σ encounter scores, n_encounters) of one episode, or None when it has encounters but no score (a record
    written before the score existed)."""
    if isinstance(ep, EpisodeMetrics):
        n_enc, score = int(ep.n_encounters), ep.compliance_score
    else:
        n_enc = int(ep.get("n_encounters") or 0)
        score = ep.get("compliance_score")
        if score is None:
            score = (ep.get("compliance") or {}).get("mean_score")
    if n_enc == 0:
        return 0.0, 0
    if score is None:
        return None
    return float(score) * n_enc, n_enc


def pooled_compliance_score(episodes: Iterable[EpisodeMetrics | Mapping[str, Any]]) -> float | None:
    """The continuous COLREGs compliance score of several episodes: Σ encounter scores / Σ encounters.

    Pooled like :func:`pooled_compliance_rate` (each encounter weighs the same, episodes without encounters do
    not count); an episode's Σ is its mean score × its encounters. Episodes that have encounters but no score
    (records written before the score existed) are left out of both sums.

    :param episodes: :class:`EpisodeMetrics`, their dicts (``info["episode_metrics"]``) or flat evaluation
        records (with ``compliance_score`` and ``n_encounters``).
    :return: the score in [0, 1], or None when no episode had a scored encounter.
    """
    total = 0.0
    n_enc = 0
    for ep in episodes:
        part = _score_sum(ep)
        if part is not None:
            total += part[0]
            n_enc += part[1]
    return total / n_enc if n_enc else None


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
    dtheta = wrap_to_pi(np.diff(theta))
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
    out_of_area: bool = False,
    scenario: str = "",
    episode_return: float = 0.0,
    n_replans: int = 0,
    compliance: EpisodeCompliance | None = None,
) -> EpisodeMetrics:
    """All episode metrics of a trajectory.

    :param traj: the episode's trajectory (vessel 0 = own ship).
    :param success: the goal was reached.
    :param collision: the episode ended in a collision with a vessel.
    :param grounding: the episode ended on land.
    :param timeout: the episode was truncated by the time limit.
    :param energy_mj: energy used by the own ship, MJ.
    :param colregs_config: scoring distances (default :class:`ColregsConfig`).
    :param out_of_area: the own ship left the chart (and neither reached the goal nor hit anything).
    :param scenario: scenario name.
    :param episode_return: undiscounted return.
    :param n_replans: route replans after the initial plan.
    :param compliance: ``score_episode(traj, colregs_config)`` when the caller has it already (None: scored here).
    """
    length, curvature = path_length_and_curvature(traj.position[:, 0])
    if traj.n_vessels > 1:
        rel_pos = traj.position[:, 1:] - traj.position[:, :1]
        vel = traj.ground_velocity
        rel_vel = vel[:, 1:] - vel[:, :1]
        ranges = np.hypot(rel_pos[..., 0], rel_pos[..., 1])
        dcpa, tcpa = cpa(rel_pos, rel_vel)
        realised = ranges.min(axis=0)
        ahead = np.where((tcpa >= 0) & (tcpa <= IMMINENT_TCPA_S), dcpa, np.inf).min(axis=0)
        min_dcpa = np.where(np.isfinite(ahead), ahead, realised)
        min_range: float | None = float(realised.min())
        per_target, min_dcpa_list = realised.tolist(), min_dcpa.tolist()
    else:
        min_range, per_target, min_dcpa_list = None, [], []  # no target: JSON has no inf
    if compliance is None:
        compliance = score_episode(traj, colregs_config)
    return EpisodeMetrics(
        success=bool(success),
        collision=bool(collision),
        grounding=bool(grounding),
        timeout=bool(timeout),
        path_length_m=length,
        mean_abs_curvature_rad_per_m=curvature,
        energy_mj=float(energy_mj),
        duration_s=float(traj.time[-1] - traj.time[0]),
        min_range_m=min_range,
        min_range_per_target_m=per_target,
        min_dcpa_m=min_dcpa_list,
        compliance=compliance.to_dict(),
        compliance_rate=compliance.compliance_rate,
        n_encounters=len(compliance.encounters),
        out_of_area=bool(out_of_area),
        scenario=str(scenario),
        episode_return=float(episode_return),
        n_replans=int(n_replans),
        compliance_score=compliance.mean_score,
    )
