"""The ``"rules"`` compliance reward (shaping + the scorer's verdicts) and the energy part of the efficiency term.

Independent values: the telescoping sum of potential-based shaping (0 over an episode that starts and ends with
Φ = 0, at γ_s = 1), the verdicts recomputed from ``score_episode`` of the finished episode, and the propulsion
power formula of ``docs/reference/vessels.md`` (P = (c₁U + c₂U²)·U/η_D with the rudder amidships).
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import sb3_colregs  # noqa: F401  (registers the envs)
from sb3_colregs.colregs import score_episode
from sb3_colregs.control import load_controller
from sb3_colregs.envs.reward import RewardConfig
from sb3_colregs.envs.rule_reward import encounter_verdict, shaping
from sb3_colregs.world.spec import OwnShipSpec, ScenarioSpec, TargetSpec

START = (1000.0, 5000.0)
U = 5.0


def _head_on() -> ScenarioSpec:
    """Own ship north at 5 m/s to a goal 3.5 km ahead; a reciprocal target meets her after 250 s (2.5 km apart)."""
    return ScenarioSpec(name="head-on", own_ship=OwnShipSpec(start=START, heading=0.0, speed=U, goal=(4500.0, 5000.0)),
                        targets=[TargetSpec(name="ts", vessel_class="viknes830", north=START[0] + 2 * U * 250.0,
                                            east=START[1], course=math.pi, speed=U)], time_limit=1500.0)


def _episode(reward: RewardConfig, coordination: str) -> tuple[gym.Env, list[dict], dict]:
    env = gym.make("ColregsNav-v0", scenario=_head_on(), reward=reward, coordination=coordination)
    ctrl = load_controller("orca")
    obs, _ = env.reset(seed=0)
    ctrl.reset(env)
    terms = []
    while True:
        obs, _, terminated, truncated, info = env.step(ctrl.act(env, obs))
        terms.append(info["reward_terms"])
        if terminated or truncated:
            assert terminated and env.unwrapped.world.goal_distance <= env.unwrapped.config.goal_radius
            return env, terms, info


def test_shaping_closed_form():
    assert shaping(0.5, 0.2, 0.9, terminal=False) == pytest.approx(0.9 * 0.5 - 0.2)
    assert shaping(0.5, 0.2, 0.9, terminal=True) == pytest.approx(-0.2)  # Φ(terminal) = 0


@pytest.mark.parametrize("coordination", ["role_aware", "role_agnostic"])
def test_rules_reward_pays_each_encounter_once_with_the_scorers_verdict(coordination):
    """At γ_s = 1 the shaping telescopes to Φ(end) − Φ(start) = 0, so the episode's compliance terms sum to the
    verdicts alone, which must equal those recomputed from the whole trajectory. ORCA on the role-aware stack
    follows the starboard manoeuvre (compliant); on the route alone it turns too little (Rule 8: failed)."""
    cfg = RewardConfig(compliance="rules", shaping_gamma=1.0)
    env, terms, info = _episode(cfg, coordination)
    result = score_episode(env.unwrapped.world.trajectory(), env.unwrapped.config.world.colregs)
    (e,) = result.encounters
    assert e.compliant == (coordination == "role_aware")
    expected = cfg.c_verdict * (1.0 if e.compliant else -1.0) + cfg.c_rule_score * (e.score - 1.0)
    assert encounter_verdict(e, cfg.c_verdict, cfg.c_rule_score) == pytest.approx(expected)
    assert math.fsum(t["compliance"] for t in terms) == pytest.approx(expected, abs=1e-9)
    assert [(target, compliant) for target, _, compliant, _ in info["verdicts"]] == [(e.target, e.compliant)]
    assert info["episode_metrics"]["compliance"] == result.to_dict()  # the ledger's final score, reused
    # Paid while sailing on (10 s after the release), not only at the end; the shaping steps are small and net 0.
    values = [t["compliance"] for t in terms]
    paid_at = [k for k, v in enumerate(values) if abs(v) >= 1.0]
    assert len(paid_at) == 1 and paid_at[0] < len(terms) - 1
    assert any(1e-4 < abs(v) < 1.0 for v in values)


def test_energy_term_is_the_step_energy_over_the_cruise_step_energy():
    base = gym.make("ColregsStatic-v0")
    charged = gym.make("ColregsStatic-v0", reward=RewardConfig(c_energy=2.0))
    base.reset(seed=3)
    charged.reset(seed=3)
    p = base.unwrapped.own_params
    cruise = float(base.unwrapped.world.spec.own_ship.speed)
    for k in range(40):
        action = np.array([0.0, 0.4 if k < 20 else -0.2], dtype=np.float32)  # speed up, then slow down
        _, _, _, _, info0 = base.step(action)
        _, _, _, _, info1 = charged.step(action)
        w = base.unwrapped.world
        u, d = float(w.fleet.speed[0]), float(w.fleet.rudder[0])
        power = (p.resistance_linear * u + (p.resistance_quadratic + p.rudder_drag * d * d) * u * u) * u
        cruise_power = (p.resistance_linear * cruise + p.resistance_quadratic * cruise * cruise) * cruise
        frac = power / cruise_power  # η_D and dt cancel
        diff = info1["reward_terms"]["efficiency"] - info0["reward_terms"]["efficiency"]
        assert diff == pytest.approx(-2.0 * frac, rel=1e-9)


def test_reward_config_rejects_unknown_modes_and_bad_gamma():
    with pytest.raises(ValueError, match="compliance"):
        RewardConfig(compliance="scorer")
    with pytest.raises(ValueError, match="shaping_gamma"):
        RewardConfig(shaping_gamma=1.5)
    with pytest.raises(ValueError, match="c_energy"):
        RewardConfig(c_energy=-1.0)
    assert RewardConfig().compliance == "paper" and RewardConfig().c_energy == 0.0  # the paper's reward by default


def test_the_env_takes_the_reward_section_as_a_mapping_as_train_env_kwargs_give_it():
    # `python -m sb3_colregs.train --env-kwargs '{"reward": {"compliance": "rules"}}'` passes plain JSON.
    from sb3_colregs.envs import ColregsNavEnv

    env = ColregsNavEnv(scenario="static", reward={"compliance": "rules", "c_energy": 0.2})
    assert env.config.reward == RewardConfig(compliance="rules", c_energy=0.2)
    with pytest.raises(ValueError, match=r"unknown reward option\(s\) \['c_bogus'\]"):
        ColregsNavEnv(scenario="static", reward={"c_bogus": 1.0})
    with pytest.raises(ValueError, match="compliance"):
        ColregsNavEnv(scenario="static", reward={"compliance": "vibes"})
