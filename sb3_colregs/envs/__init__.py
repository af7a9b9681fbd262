"""Gymnasium environments, scenarios, observations, reward and episode metrics.

Names are imported lazily (``sb3_colregs.world`` imports the scenario specs from here, and the env imports the
world, so eager imports would be circular).
"""

from __future__ import annotations

from sb3_colregs._lazy import lazy_getattr

_LAZY = {
    "ColregsNavEnv": "sb3_colregs.envs.nav",
    "NavConfig": "sb3_colregs.envs.nav",
    "RewardConfig": "sb3_colregs.envs.reward",
    "ObservationBuilder": "sb3_colregs.envs.observation",
    "ScenarioSpec": "sb3_colregs.envs.scenarios",
    "OwnShipSpec": "sb3_colregs.envs.scenarios",
    "TargetSpec": "sb3_colregs.envs.scenarios",
    "IslandSpec": "sb3_colregs.envs.scenarios",
    "CurrentSpec": "sb3_colregs.envs.scenarios",
    "VortexSpec": "sb3_colregs.envs.scenarios",
    "GENERATORS": "sb3_colregs.envs.generators",
    "generate": "sb3_colregs.envs.generators",
    "edge_features": "sb3_colregs.envs.graph_features",
    "episode_metrics": "sb3_colregs.envs.metrics",
}
__all__ = sorted(_LAZY)


__getattr__ = lazy_getattr("sb3_colregs.envs", _LAZY)
