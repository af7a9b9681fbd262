"""sb3_colregs: a Stable-Baselines3 extension for COLREGs-compliant autonomous ship navigation.

Implements Chen et al., "D* Lite and Transformer-Enhanced SAC: A Hybrid Reinforcement Learning
Framework for COLREGs-Compliant Autonomous Navigation in Dynamic Maritime Environments",
J. Mar. Sci. Eng. 2025, 13(8), 1498.

The environments are registered here, at module top level, so that ``gymnasium.make`` works in
subprocess (forkserver/spawn) workers that only ``import sb3_colregs``. Heavy learning classes
(torch, SB3) are imported lazily on first attribute access.
"""

from __future__ import annotations

from typing import Any

from gymnasium.envs.registration import register, registry

from sb3_colregs._lazy import lazy_getattr

__version__ = "0.1.0"

#: Entry point of every registered env id (the training recipe checks ids against it).
ENV_ENTRY_POINT = "sb3_colregs.envs.nav:ColregsNavEnv"
_ENVS: dict[str, dict[str, Any]] = {
    "ColregsNav-v0": {},
    "ColregsStatic-v0": {"scenario": "static"},
    "ColregsDynamic-v0": {"scenario": "dynamic"},
    "ColregsCrossing-v0": {"scenario": "crossing"},
    "ColregsImazu-v0": {"scenario": "imazu"},
}
for _env_id, _kwargs in _ENVS.items():
    if _env_id not in registry:
        register(id=_env_id, entry_point=ENV_ENTRY_POINT, kwargs=_kwargs)

_LAZY = {
    "TESAC": "sb3_colregs.tesac",
    "TEFeaturesExtractor": "sb3_colregs.nn",
}

__all__ = ["ENV_ENTRY_POINT", "TESAC", "TEFeaturesExtractor", "__version__"]


__getattr__ = lazy_getattr("sb3_colregs", _LAZY)
