"""Demonstrations with several envs: the COLREGs expert's episodes land in the right buffer columns, with a
DummyVecEnv and with SubprocVecEnv workers; the recipe runs demonstrations, PER and the curriculum with 2 envs."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_colregs.control.factory import CLASSICAL_KINDS, load_controller
from sb3_colregs.envs.nav import ColregsNavEnv
from sb3_colregs.tesac import TESAC
from sb3_colregs.tesac import callbacks as curriculum_module
from sb3_colregs.tesac.buffers import PrioritizedFrameReplayBuffer
from sb3_colregs.tesac.callbacks import CurriculumCallback, CurriculumPhase
from sb3_colregs.tesac.demonstrations import seed_replay_buffer
from sb3_colregs.training import DEMO_CONTROLLERS, TrainConfig, recipe, train
from sb3_colregs.training.resume import find_resume_point
from sb3_colregs.training.vec_env import build_demo_vec_env, build_vec_env

# ~90-110 steps per episode, of different lengths, so that the shorter column needs filling.
TINY = {"route_length": [500.0, 600.0], "n_islands": 1}
SEED = 5

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def _model(n_envs: int) -> TESAC:
    envs = DummyVecEnv([lambda: ColregsNavEnv(scenario="static", scenario_kwargs=TINY)] * n_envs)
    return TESAC("MultiInputPolicy", envs, buffer_size=4000, seed=0, device="cpu", policy_kwargs={"net_arch": [16]})


def _expert_column(column: int, n_envs: int, n_rows: int) -> dict[str, Any]:
    """What the expert does in one column, recomputed here on a local env: episodes ``SEED + column + n_envs·j``,
    noise from ``default_rng(SEED + column)`` (σ 0.1 rudder, 0.2 speed), cut after ``n_rows`` steps."""
    env = ColregsNavEnv(scenario="static", scenario_kwargs=TINY)
    expert = load_controller("colregs")
    rng = np.random.default_rng(SEED + column)
    rec: dict[str, list[Any]] = {"obs": [], "actions": [], "rewards": [], "dones": [], "timeouts": [], "seeds": [],
                                 "success": []}
    j = 0
    while len(rec["actions"]) < n_rows:
        seed = SEED + column + n_envs * j
        obs, _ = env.reset(seed=seed)
        expert.reset(env)
        done = False
        while not done and len(rec["actions"]) < n_rows:
            action = np.clip(expert.act(env, obs) + rng.normal(0.0, [0.1, 0.2]), -1.0, 1.0).astype(np.float32)
            rec["obs"].append(obs)
            obs, reward, terminated, truncated, info = env.step(action)
            done = terminated or truncated
            rec["actions"].append(action)
            rec["rewards"].append(reward)
            cut = not done and len(rec["actions"]) == n_rows
            rec["dones"].append(done or cut)
            rec["timeouts"].append((truncated or cut) and not terminated)
        rec["seeds"].append(seed)
        rec["success"].append(bool(done and info["is_success"]))
        j += 1
    return rec


@pytest.mark.parametrize("vec_env", ["dummy", "subproc"])
def test_expert_demonstrations_fill_each_column_with_that_columns_episodes(vec_env: str) -> None:
    model = _model(2)
    demo_env = build_demo_vec_env("ColregsStatic-v0", 2, {"scenario_kwargs": TINY}, "colregs", vec_env)
    try:
        stats = seed_replay_buffer(model, demo_env, n_episodes=3, seed=SEED)
    finally:
        demo_env.close()
    buf = model.replay_buffer
    assert isinstance(buf, PrioritizedFrameReplayBuffer) and buf.n_envs == 2
    rows = buf.pos
    assert stats["transitions"] == 2 * rows and stats["episodes"] == 3
    successes = []
    for column in range(2):
        expected = _expert_column(column, 2, rows)
        # Stored as SB3 stores actions: rescaled from the action space to [-1, 1] (here a float32 round trip).
        stored = model.policy.scale_action(np.stack(expected["actions"]))
        np.testing.assert_array_equal(buf.actions[:rows, column], stored)
        np.testing.assert_array_equal(buf.rewards[:rows, column], np.asarray(expected["rewards"], dtype=np.float32))
        np.testing.assert_array_equal(buf.dones[:rows, column], expected["dones"])
        np.testing.assert_array_equal(buf.timeouts[:rows, column], expected["timeouts"])
        # The windows the buffer rebuilds for this column are the env's observations, step by step.
        obs, _ = buf.windows(np.arange(rows), np.full(rows, column))
        for key in obs:
            np.testing.assert_array_equal(obs[key], np.stack([o[key] for o in expected["obs"]]))
        successes += [s for seed, s in zip(expected["seeds"], expected["success"]) if seed < SEED + 3]
    # Column 0 has episodes 0 and 2, column 1 episode 1 and then the filler episodes 3, 5, ... (the last one cut).
    assert len(successes) == 3 and stats["success_rate"] == pytest.approx(np.mean(successes))
    assert stats["extra_transitions"] > 0
    assert model.demo_buffer is not None and model.demo_buffer.n_envs == 2 and model.demo_buffer.size() == rows
    batch = buf.sample(32)
    assert set(batch.indices % 2) == {0, 1}  # both columns are samplable


def test_single_env_demonstrations_are_the_sequential_rollout() -> None:
    """One column: the recipe's collector VecEnv gives what seed_replay_buffer gives on a bare env."""
    a, b = _model(1), _model(1)
    seed_replay_buffer(a, ColregsNavEnv(scenario="static", scenario_kwargs=TINY), 2, seed=SEED)
    demo_env = build_demo_vec_env("ColregsStatic-v0", 1, {"scenario_kwargs": TINY}, "route")
    try:
        seed_replay_buffer(b, demo_env, 2, seed=SEED)
    finally:
        demo_env.close()
    assert a.replay_buffer.pos == b.replay_buffer.pos and int(a.replay_buffer.dones.sum()) == 2
    for name in ("actions", "rewards", "dones", "timeouts"):
        np.testing.assert_array_equal(getattr(a.replay_buffer, name), getattr(b.replay_buffer, name))


def test_the_buffer_must_have_one_column_per_demonstration_env() -> None:
    model = _model(2)
    with pytest.raises(ValueError, match="column"):
        seed_replay_buffer(model, ColregsNavEnv(scenario="static", scenario_kwargs=TINY), 1, seed=0)


def test_demo_controllers_are_the_route_follower_and_the_classical_controllers() -> None:
    assert set(DEMO_CONTROLLERS) == {"route", *CLASSICAL_KINDS}
    assert TrainConfig("tesac").demo_controller == "route"  # the default is today's demonstrator
    config = TrainConfig("tesac", demo_episodes=2, demo_controller="colregs", n_envs=2)
    assert config.to_dict()["demo_controller"] == "colregs"


def test_the_curriculum_switch_reaches_subprocess_envs() -> None:
    train_env = build_vec_env("ColregsStatic-v0", 2, 0, {"scenario_kwargs": TINY}, None, False, "subproc",
                              resumable=True)
    eval_env = build_vec_env("ColregsStatic-v0", 1, 1, {"scenario_kwargs": TINY}, None, False, "dummy")
    try:
        model = TESAC("MultiInputPolicy", train_env, buffer_size=200, seed=0, device="cpu",
                      policy_kwargs={"net_arch": [16]})
        phases = (CurriculumPhase("p1", "static", "success_rate", ">=", 0.0, TINY),
                  CurriculumPhase("p2", "dynamic", "collision_rate", "<", -1.0, {"n_targets": 1, **TINY}))
        callback = CurriculumCallback(eval_env, phases, eval_freq=1, n_eval_episodes=1, verbose=0)
        callback.init_callback(model)
        assert train_env.get_attr("_generator") == ["static", "static"]
        callback._switch(1)
        assert train_env.get_attr("_generator") == ["dynamic", "dynamic"]
        assert train_env.get_attr("_scenario_kwargs") == [{"n_targets": 1, **TINY}] * 2
        assert eval_env.get_attr("_generator") == ["dynamic"]
    finally:
        train_env.close()
        eval_env.close()


class _Probe(BaseCallback):
    """At the end of training: the training envs' scenario (in the workers) and the buffer's demonstrations."""

    def __init__(self, seen: dict[str, Any]) -> None:
        super().__init__(0)
        self.seen = seen

    def _on_training_start(self) -> None:
        self.seen["start_pos"] = self.model.replay_buffer.pos

    def _on_step(self) -> bool:
        return True

    def _on_training_end(self) -> None:
        self.seen["generators"] = self.training_env.get_attr("_generator")
        self.seen["vec_env"] = type(self.training_env).__name__


def test_two_subprocess_envs_with_expert_demonstrations_per_and_the_curriculum(tmp_path: Path, monkeypatch) -> None:
    phases = (CurriculumPhase("p1", "static", "success_rate", ">=", 0.0, TINY),
              CurriculumPhase("p2", "dynamic", "collision_rate", "<", -1.0, {"n_targets": 1, **TINY}))
    monkeypatch.setattr(curriculum_module, "PAPER_PHASES", phases)
    seen: dict[str, Any] = {}
    original = recipe._callbacks
    monkeypatch.setattr(recipe, "_callbacks", lambda *a, **k: [*original(*a, **k), _Probe(seen)])
    # A short time limit (about 2 x 100 s + 10 s) keeps the untrained policy's evaluation episodes short.
    env_kwargs = {"scenario_kwargs": TINY, "time_limit_margin": 10.0}
    config = TrainConfig("tesac", env_kwargs=env_kwargs, n_envs=2, vec_env="subproc", seed=1,
                         n_timesteps=60, learning_starts=0, buffer_size=2000, eval_freq=40, eval_episodes=1,
                         save_freq=0, curriculum=True, demo_episodes=2, demo_controller="colregs", bc_steps=5,
                         critic_warmup=5, bc_alpha=2.5, log_folder=tmp_path, verbose=0, save_replay_buffer=True)
    result = train(config)
    assert result.timesteps == 60
    record = yaml.safe_load((result.run_dir / "config.yml").read_text(encoding="utf-8"))
    demo = record["demonstrations"]
    assert record["demo_controller"] == "colregs" and demo["controller"] == "colregs" and demo["episodes"] == 2
    assert demo["transitions"] == 2 * seen["start_pos"] and "bc_loss_last" in demo and "critic_loss_last" in demo
    # The evaluation at step 40 (20 VecEnv steps) met p1's criterion: the workers' envs now generate p2's scenario.
    history = [json.loads(line) for line in (result.run_dir / "curriculum.jsonl").read_text().splitlines()]
    assert history[0]["advanced_to"] == "p2"
    assert seen["vec_env"] == "SubprocVecEnv" and seen["generators"] == ["dynamic", "dynamic"]
    # The resume bundle records the demonstrator with the rest of the configuration.
    assert find_resume_point(result.model_path).config["demo_controller"] == "colregs"


def test_a_bundle_from_before_demo_controller_continues_with_the_route_follower() -> None:
    from dataclasses import replace

    from sb3_colregs.training.resume import config_differences

    config = TrainConfig("tesac", demo_episodes=1)
    recorded = config.to_dict()
    del recorded["demo_controller"]  # as written before the field existed
    assert config_differences(config, recorded) == []
    assert [d[0] for d in config_differences(replace(config, demo_controller="colregs"), recorded)] == [
        "demo_controller"]
