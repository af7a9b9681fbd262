"""COLREGs core: CPA geometry, encounter classification, role latching, the trajectory type, compliance scoring.

Rule set and thresholds: ``docs/reference/colregs.md`` (Woerner 2019; IMO MSC.192(79); MOOS-IvP
``BHV_AvdColregsV22``; NTNU and Hagen distance sets). Scoring gives each encounter a binary verdict and
continuous per-rule scores (``score_episode``), on the own course and speed filtered by ``centred_mean``.
"""

from sb3_colregs.colregs.encounters import ColregsConfig, Encounter, classify, is_give_way, is_stand_on
from sb3_colregs.colregs.geometry import contact_angle, cpa, relative_bearing, velocity
from sb3_colregs.colregs.scoring import (
    RULES,
    EncounterResult,
    EpisodeCompliance,
    centred_mean,
    safety_score,
    score_episode,
)
from sb3_colregs.colregs.tracker import RoleTracker, latch_intervals
from sb3_colregs.colregs.trajectory import Trajectory

__all__ = [
    "RULES",
    "ColregsConfig",
    "Encounter",
    "EncounterResult",
    "EpisodeCompliance",
    "RoleTracker",
    "Trajectory",
    "centred_mean",
    "classify",
    "contact_angle",
    "cpa",
    "is_give_way",
    "is_stand_on",
    "latch_intervals",
    "relative_bearing",
    "safety_score",
    "score_episode",
    "velocity",
]
