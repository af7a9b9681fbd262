"""Training a team with SB3: parameter-shared TE-SAC, the adversary pool's callback, nemeses, team curriculum.

Layer 9 (``docs/architecture.md``): above ``tesac`` (TE-SAC, frame replay, the curriculum callback), ``nn`` (the
TE-SAC extractor) and ``teams`` (the team env, the heuristics, the torch-free :class:`AdversaryPool`).
"""

from sb3_colregs.teams_training.curriculum import TeamCurriculumCallback, phase_sizes, team_phases
from sb3_colregs.teams_training.dagger import team_dagger
from sb3_colregs.teams_training.evaluation import RandomTeamPolicy, evaluate_team, learner_policy, strategy_degradation
from sb3_colregs.teams_training.extractor import TeamFeaturesExtractor
from sb3_colregs.teams_training.nemesis import train_nemesis
from sb3_colregs.teams_training.pool_callback import AdversaryPoolCallback
from sb3_colregs.teams_training.recipe import (
    TEAM_SAC_DEFAULTS,
    fresh_replay_buffer,
    team_sac_kwargs,
    train_team,
    train_team_curriculum,
)
from sb3_colregs.teams_training.snapshot import SnapshotPolicy, load_model
from sb3_colregs.teams_training.vec_env import TeamVecEnv, team_vec_env

__all__ = [
    "TEAM_SAC_DEFAULTS",
    "AdversaryPoolCallback",
    "RandomTeamPolicy",
    "SnapshotPolicy",
    "TeamCurriculumCallback",
    "TeamFeaturesExtractor",
    "TeamVecEnv",
    "evaluate_team",
    "fresh_replay_buffer",
    "learner_policy",
    "load_model",
    "phase_sizes",
    "strategy_degradation",
    "team_dagger",
    "team_phases",
    "team_sac_kwargs",
    "team_vec_env",
    "train_nemesis",
    "train_team",
    "train_team_curriculum",
]
