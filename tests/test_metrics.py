"""EpisodeMetrics (the typed ``info["episode_metrics"]``) and the one definition of the compliance rate."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import sb3_colregs  # noqa: F401  (registers the envs)
from sb3_colregs.envs.metrics import EpisodeMetrics, pooled_compliance_rate, pooled_compliance_score
from sb3_colregs.evaluation.aggregate import seed_metrics

#: The keys of info["episode_metrics"] before EpisodeMetrics existed, in their order (tools read them).
KEYS = ["success", "collision", "grounding", "timeout", "path_length_m", "mean_abs_curvature_rad_per_m", "energy_mj",
        "duration_s", "min_range_m", "min_range_per_target_m", "min_dcpa_m", "compliance", "compliance_rate",
        "n_encounters", "out_of_area", "scenario", "episode_return", "n_replans",
        # appended after the older keys (issue 11): the continuous compliance score
        "compliance_score"]


def _episode(n_ok: int, n_enc: int, score: float | None = None) -> EpisodeMetrics:
    return EpisodeMetrics(success=True, collision=False, grounding=False, timeout=False, path_length_m=1.0,
                          mean_abs_curvature_rad_per_m=0.0, energy_mj=0.0, duration_s=1.0,
                          compliance={"n_compliant": n_ok, "n_encounters": n_enc, "mean_score": score},
                          compliance_rate=n_ok / n_enc if n_enc else None, n_encounters=n_enc,
                          compliance_score=score)


def test_env_reports_the_same_keys_and_they_round_trip():
    env = gym.make("ColregsStatic-v0")
    env.reset(seed=3)
    for _ in range(20_000):
        *_, term, trunc, info = env.step(np.array([0.0, 0.0], dtype=np.float32))
        if term or trunc:
            break
    d = info["episode_metrics"]
    assert list(d) == KEYS
    assert d["compliance_score"] == d["compliance"]["mean_score"]
    assert (d["compliance_score"] is None) == (d["n_encounters"] == 0)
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


def test_pooled_score_weighs_encounters_not_episodes():
    # A: 1 encounter, score 0.9; B: 3 encounters, mean score 0.5 (Σ 1.5); C: none. Mean of per-episode scores
    # 0.7; pooled (0.9 + 1.5)/4 = 0.6.
    eps = [_episode(1, 1, 0.9), _episode(0, 3, 0.5), _episode(0, 0)]
    assert pooled_compliance_score(eps) == pytest.approx(0.6)
    assert pooled_compliance_score([e.to_dict() for e in eps]) == pytest.approx(0.6)
    # The env's dict without the flat key (the score inside "compliance") and flat evaluation records.
    nested = [{k: v for k, v in e.to_dict().items() if k != "compliance_score"} for e in eps]
    assert pooled_compliance_score(nested) == pytest.approx(0.6)
    flat = [{"n_compliant": 1, "n_encounters": 1, "compliance_score": 0.9},
            {"n_compliant": 0, "n_encounters": 3, "compliance_score": 0.5}]
    assert pooled_compliance_score(flat) == pytest.approx(0.6)
    assert seed_metrics(flat)["compliance_score_pct"] == pytest.approx(60.0)
    assert seed_metrics(flat)["compliance_rate_pct"] == 25.0  # the binary rate next to it
    # An old record with encounters but no score is left out of both sums; no scored encounter → None.
    assert pooled_compliance_score([*flat, {"n_compliant": 2, "n_encounters": 2}]) == pytest.approx(0.6)
    assert pooled_compliance_score([_episode(0, 0)]) is None
    assert pooled_compliance_score([]) is None

