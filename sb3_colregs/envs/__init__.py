"""Gymnasium environments: the ColregsNav env, its observation, reward and episode metrics.

Layer 5 (``docs/architecture.md``). The scenario specs and generators it takes live below it, in
:mod:`sb3_colregs.world.spec` and :mod:`sb3_colregs.scenarios`; they are re-exported here because an env user
builds scenarios next to the env.
"""

from sb3_colregs.envs.graph_features import edge_features
from sb3_colregs.envs.metrics import (
    EpisodeMetrics,
    episode_metrics,
    pooled_compliance_rate,
    pooled_compliance_score,
)
from sb3_colregs.envs.nav import ColregsNavEnv, NavConfig
from sb3_colregs.envs.observation import ObservationBuilder
from sb3_colregs.envs.reward import RewardConfig
from sb3_colregs.scenarios import GENERATORS, generate
from sb3_colregs.world.spec import CurrentSpec, IslandSpec, OwnShipSpec, ScenarioSpec, TargetSpec

__all__ = [
    "GENERATORS",
    "ColregsNavEnv",
    "CurrentSpec",
    "EpisodeMetrics",
    "IslandSpec",
    "NavConfig",
    "ObservationBuilder",
    "OwnShipSpec",
    "RewardConfig",
    "ScenarioSpec",
    "TargetSpec",
    "edge_features",
    "episode_metrics",
    "generate",
    "pooled_compliance_rate",
    "pooled_compliance_score",
]
