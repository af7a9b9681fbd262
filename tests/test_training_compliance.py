"""The one COLREGs compliance definition (pooled encounters) in the weight study's objective and the callback.

Constructed case: episode A has 1 of 1 encounters compliant, episode B 0 of 3. Pooled: 1 / 4 = 0.25; the mean of
the per-episode rates would be (1.0 + 0.0) / 2 = 0.5.
"""

from __future__ import annotations

import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_colregs.envs.metrics import pooled_compliance_rate
from sb3_colregs.tesac.callbacks import evaluate_episodes
from sb3_colregs.training import weights_study


def _episode(n_ok: int, n: int, success: bool = True) -> dict:
    rate = n_ok / n if n else None
    return {"success": success, "collision": False, "grounding": False, "timeout": not success,
            "n_encounters": n, "compliance": {"n_encounters": n, "n_compliant": n_ok, "compliance_rate": rate},
            "compliance_rate": rate}


A, B = _episode(1, 1), _episode(0, 3, success=False)


def test_the_constructed_case_separates_the_definitions() -> None:
    assert pooled_compliance_rate([A, B]) == pytest.approx(0.25)
    assert np.mean([A["compliance_rate"], B["compliance_rate"]]) == pytest.approx(0.5)


class _Trial:
    """The part of ``optuna.Trial`` the objective uses."""

    number = 0

    def __init__(self) -> None:
        self.user_attrs: dict = {}

    def suggest_float(self, name: str, low: float, high: float) -> float:
        return low

    def set_user_attr(self, key: str, value) -> None:
        self.user_attrs[key] = value


def test_weight_study_objective_pools_encounters(tmp_path: Path, monkeypatch) -> None:
    def fake(cfg, weights, seed, save_path=None, device="auto"):
        eps = [A] if seed == 0 else [B]  # one episode per seed: pooling must cross seeds too
        return {"seed": seed, **weights_study.aggregate_episodes(eps), "model": None}, eps

    monkeypatch.setattr(weights_study, "train_and_evaluate", fake)
    cfg = weights_study.TuneConfig("ColregsCrossing-v0", (0, 1), 10, 1)
    trial = _Trial()
    value = weights_study.make_objective(cfg, tmp_path, "cpu")(trial)
    assert trial.user_attrs["compliance_rate"] == pytest.approx(0.25)
    assert trial.user_attrs["compliance_term"] == pytest.approx(0.25)
    assert trial.user_attrs["n_encounters"] == 4 and trial.user_attrs["n_episodes_with_encounters"] == 2
    assert value == pytest.approx(0.5 * 0.25 - 0.0)  # J = S · C − U with S = 1/2, U = 0
    # Without encounters the term is 1 (no rule could be broken).
    m = weights_study.aggregate_episodes([_episode(0, 0), _episode(0, 0, success=False)])
    assert m["compliance_rate"] is None and m["compliance_term"] == 1.0


class _OneStepEnv(gym.Env):
    """Every episode ends after one step and reports the next of the given episode metrics."""

    observation_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
    action_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)

    def __init__(self, episodes: list[dict]) -> None:
        self._episodes = episodes
        self._next = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(1, np.float32), {}

    def step(self, action):
        metrics = self._episodes[self._next % len(self._episodes)]
        self._next += 1
        return np.zeros(1, np.float32), 0.0, True, False, {"episode_metrics": metrics}


class _ZeroPolicy:
    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.zeros((len(obs), 2), np.float32), None


@pytest.mark.parametrize(("episodes", "expected"), [([A, B], 0.25), ([_episode(0, 0), _episode(0, 0)], math.nan)])
def test_callback_evaluation_pools_encounters(episodes, expected) -> None:
    env = DummyVecEnv([lambda: _OneStepEnv(episodes)])
    rates, seen = evaluate_episodes(_ZeroPolicy(), env, n_episodes=2)
    assert seen == episodes
    if math.isnan(expected):
        assert math.isnan(rates["compliance_rate"])
    else:
        assert rates["compliance_rate"] == pytest.approx(expected)
