"""EpisodeMetrics (the typed ``info["episode_metrics"]``) and the one definition of the compliance rate."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import sb3_colregs  # noqa: F401  (registers the envs)
from sb3_colregs.envs.metrics import EpisodeMetrics, pooled_compliance_rate
from sb3_colregs.evaluation.aggregate import seed_metrics

#: The keys of info["episode_metrics"] before EpisodeMetrics existed, in their order (tools read them).
KEYS = ["success", "collision", "grounding", "timeout", "path_length_m", "mean_abs_curvature_rad_per_m", "energy_mj",
        "duration_s", "min_range_m", "min_range_per_target_m", "min_dcpa_m", "compliance", "compliance_rate",
        "n_encounters", "out_of_area", "scenario", "episode_return", "n_replans"]


def _episode(n_ok: int, n_enc: int) -> EpisodeMetrics:
    return EpisodeMetrics(success=True, collision=False, grounding=False, timeout=False, path_length_m=1.0,
                          mean_abs_curvature_rad_per_m=0.0, energy_mj=0.0, duration_s=1.0,
                          compliance={"n_compliant": n_ok, "n_encounters": n_enc},
                          compliance_rate=n_ok / n_enc if n_enc else None, n_encounters=n_enc)


def test_env_reports_the_same_keys_and_they_round_trip():
    env = gym.make("ColregsStatic-v0")
    env.reset(seed=3)
    for _ in range(20_000):
        *_, term, trunc, info = env.step(np.array([0.0, 0.0], dtype=np.float32))
        if term or trunc:
            break
    d = info["episode_metrics"]
    assert list(d) == KEYS
    assert EpisodeMetrics.from_dict(d).to_dict() == d
    with pytest.raises(ValueError, match="unknown keys"):
        EpisodeMetrics.from_dict({**d, "compliance_rate_pct": 3.0})


def test_pooled_rate_weighs_encounters_not_episodes():
    # A: 1 of 1 compliant, B: 0 of 3, C: no encounter. Mean of per-episode rates 0.5; pooled 1/4.
    eps = [_episode(1, 1), _episode(0, 3), _episode(0, 0)]
    assert pooled_compliance_rate(eps) == 0.25
    assert pooled_compliance_rate([e.to_dict() for e in eps]) == 0.25
    flat = [{"n_compliant": 1, "n_encounters": 1}, {"n_compliant": 0, "n_encounters": 3}]  # evaluation records
    assert pooled_compliance_rate(flat) == 0.25
    assert seed_metrics(flat)["compliance_rate_pct"] == 25.0
    assert pooled_compliance_rate([_episode(0, 0)]) is None
