"""The shipped checkpoints: lookup, cards, loading with plain SB3, and the stage-1 policy doing its task."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import sb3_colregs  # noqa: F401  (registers the envs)
from sb3_colregs.evaluation.runner import episode_seed
from sb3_colregs.pretrained import available, card, checkpoint_path

ROOT = Path(__file__).resolve().parents[1]


def test_lookup_and_unknown_name():
    assert {"tesac_static_cpu", "tesac_dynamic_cpu"} <= set(available())
    assert checkpoint_path("tesac_static_cpu").stat().st_size < 5_000_000  # "a few MB at most"
    with pytest.raises(ValueError, match="tesac_static_cpu"):
        checkpoint_path("no_such_model")


@pytest.mark.parametrize("name", ["tesac_static_cpu", "tesac_dynamic_cpu"])
def test_card_names_a_reproducible_command(name):
    c = card(name)
    assert c["name"] == name and c["preset"] == "cpu"
    assert c["train_command"].startswith("python -m sb3_colregs.train --algo tesac")
    # Every file the command reads is in the repository (a hyperparameter file, a checkpoint to start from).
    for flag in ("--hyperparams", "--load"):
        if flag in c["train_command"]:
            assert (ROOT / c["train_command"].split(flag + " ")[1].split()[0]).is_file()
    assert c["eval_episodes"] >= 100 and 0.0 <= c["eval_result"]["success_rate_pct"]["mean"] <= 100.0


def test_stage1_card_meets_the_target():
    """Issue target: >= 90 % success on 200 held-out ColregsStatic-v0 episodes."""
    c = card("tesac_static_cpu")
    assert c["env"] == "ColregsStatic-v0" and c["eval_episodes"] >= 200
    assert c["eval_result"]["success_rate_pct"]["mean"] >= 90.0


def _assert_plain_sac_acts_as_tesac(name: str, env: gym.Env) -> None:
    from stable_baselines3 import SAC

    from sb3_colregs import TESAC

    obs, _ = env.reset(seed=7)
    plain = SAC.load(checkpoint_path(name), buffer_size=1, device="cpu")
    te = TESAC.load(checkpoint_path(name), buffer_size=1, device="cpu")
    assert plain.observation_space == env.observation_space
    for _ in range(5):
        a_plain, _ = plain.predict(obs, deterministic=True)
        a_te, _ = te.predict(obs, deterministic=True)
        np.testing.assert_array_equal(a_plain, a_te)
        obs, *_ = env.step(a_plain)


def test_plain_sac_load_matches_tesac_load():
    _assert_plain_sac_acts_as_tesac("tesac_static_cpu", gym.make("ColregsStatic-v0"))


@pytest.mark.parametrize(("seed", "episode"), [(100, 0), (104, 39)])
def test_stage1_policy_reaches_the_goal_on_held_out_episodes(seed, episode):
    """Two of the 200 held-out evaluation episodes in the card (same reset seeds as the harness)."""
    from stable_baselines3 import SAC

    model = SAC.load(checkpoint_path("tesac_static_cpu"), buffer_size=1, device="cpu")
    env = gym.make("ColregsStatic-v0")
    obs, _ = env.reset(seed=episode_seed(seed, episode))
    done = False
    while not done:
        action, _ = model.predict(obs, deterministic=True)
        obs, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
    metrics = info["episode_metrics"]
    assert metrics["success"] and not metrics["collision"] and not metrics["grounding"]


def test_stage2_policy_passes_an_imazu_case_that_stage1_collides_in():
    """Imazu case 10 (seed 0, the harness's reset seed): the stage-1 checkpoint collided in all 5 evaluation seeds,
    the stage-2 checkpoint passed all 5 (docs/results.md "Classical baselines (paper Table 5)", Imazu table).
    Checked here for the shipped files, both ways."""
    from stable_baselines3 import SAC

    def run(name: str) -> dict:
        model = SAC.load(checkpoint_path(name), buffer_size=1, device="cpu")
        env = gym.make("ColregsImazu-v0", case=10)
        obs, _ = env.reset(seed=episode_seed(0, 0, 10))
        done, info = False, {}
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
        return info["episode_metrics"]

    stage2, stage1 = run("tesac_dynamic_cpu"), run("tesac_static_cpu")
    assert stage2["success"] and not stage2["collision"]
    assert stage1["collision"]


def test_the_colregs_checkpoint_loads_with_plain_sac_on_the_role_aware_stack():
    """``tesac_colregs_cpu`` sees the role-aware manoeuvre and commands courses: its card names the env options it
    needs, and the checkpoint records the same action interface."""
    from stable_baselines3 import SAC

    from sb3_colregs.envs.nav import NavConfig, action_interface, model_action_interface

    c = card("tesac_colregs_cpu")
    assert c["env_kwargs"] == {"coordination": "role_aware", "observe_manoeuvre": True, "action": "course",
                               "course_scale": "square"}
    assert c["train_command"].startswith("python -m sb3_colregs.train --algo tesac")
    assert (ROOT / c["train_command"].split("--hyperparams ")[1].split()[0]).is_file()
    model = SAC.load(checkpoint_path("tesac_colregs_cpu"), buffer_size=1, device="cpu")
    assert model_action_interface(model) == action_interface(NavConfig(**c["env_kwargs"]))
    # the card says how many episodes of which suite, and the counts add up
    suites = c["eval_suites"]
    assert set(suites) == {"ColregsCrossing-v0", "ColregsImazu-v0"}
    assert c["eval_episodes"] == sum(s["episodes"] for s in suites.values())
    _assert_plain_sac_acts_as_tesac("tesac_colregs_cpu", gym.make("ColregsCrossing-v0", **c["env_kwargs"]))


def test_the_colregs_checkpoint_stands_on_for_the_port_side_crosser():
    """Crossing seed 0, episode 0 of the harness: the own ship stands on for the ship crossing from port and must keep
    course within the scorer's 2° (Rule 17), the failure of the previous rudder checkpoint in every one of its 500
    crossing episodes (docs/results.md). Judged by the COLREGs scorer itself."""
    from stable_baselines3 import SAC

    c = card("tesac_colregs_cpu")
    model = SAC.load(checkpoint_path("tesac_colregs_cpu"), buffer_size=1, device="cpu")
    env = gym.make("ColregsCrossing-v0", **c["env_kwargs"])
    obs, _ = env.reset(seed=episode_seed(0, 0))
    done, info = False, {}
    while not done:
        action, _ = model.predict(obs, deterministic=True)
        obs, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
    metrics = info["episode_metrics"]
    assert metrics["success"] and not metrics["collision"]
    stand_on = [e for e in metrics["compliance"]["encounters"] if e["role"] == "CROSSING_STAND_ON"]
    assert len(stand_on) == 1 and stand_on[0]["compliant"], stand_on
