"""DAgger: learner-driven rollouts labelled by the demonstrator, the union of labelled buffers, the rounds."""

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_colregs.envs.nav import ColregsNavEnv
from sb3_colregs.tesac import TESAC
from sb3_colregs.tesac.buffers import FrameReplayBuffer
from sb3_colregs.tesac.dagger import BufferUnion, dagger
from sb3_colregs.tesac.demonstrations import (
    ColumnPlan,
    RouteFollower,
    column_noise_state,
    guidance_action,
    pretrain_actor,
    rollout_column,
    seed_replay_buffer,
)

SHORT = {"route_length": [800.0, 900.0], "n_islands": 0}
EXPERT = np.array([0.5, -0.25])
LEARNER = np.array([-0.4, 0.3])


class _Constant:
    def __init__(self, action: np.ndarray) -> None:
        self.action, self.calls = action, 0

    def reset(self, env) -> None:
        pass

    def act(self, env, obs) -> np.ndarray:
        self.calls += 1
        return self.action


def _env() -> ColregsNavEnv:
    return ColregsNavEnv(scenario="static", scenario_kwargs=SHORT)


def test_mixed_rollout_executes_the_draws_and_labels_every_step_with_the_demonstrator():
    env = _env()
    noise = column_noise_state(5, 0)
    plan = ColumnPlan(5, 1, None, 60, noise, rudder_noise=0.1, speed_noise=0.2, expert_prob=0.5)
    learner_calls = []
    out = rollout_column(env, _Constant(EXPERT), plan, learner=lambda obs: learner_calls.append(1) or LEARNER)
    (episode,) = out.episodes
    # Oracle: the same generator drawn in the documented order (driver draw, then the two noise values).
    rng = np.random.default_rng()
    rng.bit_generator.state = noise
    expected, drove = [], []
    for _ in range(60):
        learner_drives = rng.random() >= 0.5
        base = LEARNER if learner_drives else EXPERT
        expected.append(np.clip(base + rng.normal(0.0, [0.1, 0.2]), -1, 1))
        drove.append(learner_drives)
    np.testing.assert_allclose(episode.actions, np.array(expected, dtype=np.float32), atol=1e-7)
    np.testing.assert_array_equal(episode.labels, np.tile(EXPERT.astype(np.float32), (60, 1)))
    np.testing.assert_array_equal(~np.isnan(episode.learner_actions[:, 0]), drove)
    assert len(learner_calls) == sum(drove) and 10 < sum(drove) < 50
    np.testing.assert_array_equal(episode.learner_actions[np.array(drove)],
                                  np.tile(LEARNER.astype(np.float32), (sum(drove), 1)))


def test_plain_demonstrations_record_clean_labels_and_refuse_beta_without_a_learner():
    env = _env()
    plan = ColumnPlan(3, 1, None, 40, column_noise_state(3, 0), rudder_noise=0.1, speed_noise=0.0)
    (episode,) = rollout_column(env, RouteFollower(), plan).episodes
    assert episode.learner_actions is None
    # Labels are the route follower's action before noise: recompute it on a replay of the executed actions.
    replay = _env()
    replay.reset(seed=3)
    for t in range(5):
        np.testing.assert_allclose(episode.labels[t], guidance_action(replay), atol=1e-6)
        replay.step(episode.actions[t])
    np.testing.assert_allclose(episode.actions[:, 1], episode.labels[:, 1], atol=1e-7)  # no speed noise
    with pytest.raises(ValueError, match="expert_prob < 1 needs a learner"):
        rollout_column(env, RouteFollower(), ColumnPlan(3, 1, 1, None, column_noise_state(3, 0), expert_prob=0.5))
    with pytest.raises(ValueError, match="expert_prob must be in"):
        rollout_column(env, RouteFollower(), ColumnPlan(3, 1, 1, None, column_noise_state(3, 0), expert_prob=1.5),
                       learner=lambda obs: LEARNER)


def _filled(space_env: ColregsNavEnv, n: int, value: float, seed: int) -> FrameReplayBuffer:
    buf = FrameReplayBuffer(n, space_env.observation_space, space_env.action_space, device="cpu", seed=seed)
    obs, _ = space_env.reset(seed=seed)
    batched = {k: v[None] for k, v in obs.items()}
    for _ in range(n):
        buf.add(batched, batched, np.full((1, 2), value, dtype=np.float32), np.zeros(1), np.zeros(1), [{}])
    return buf


def test_buffer_union_samples_in_proportion_to_the_sizes():
    env = _env()
    union = BufferUnion([_filled(env, 100, -0.5, 0), _filled(env, 300, 0.5, 1)], seed=0)
    assert union.size() == 400
    draws = np.concatenate([union.sample(64).actions[:, 0].numpy() for _ in range(50)])
    share = float(np.mean(draws > 0))
    # 3,200 draws, p = 0.75: the binomial standard deviation of the share is 0.0077; 4 sigma.
    assert abs(share - 0.75) < 4 * np.sqrt(0.75 * 0.25 / draws.size)
    assert set(np.unique(draws)) == {-0.5, 0.5}
    with pytest.raises(ValueError, match="at least one buffer"):
        BufferUnion([])


def test_dagger_round_adds_the_learners_states_with_the_demonstrators_labels():
    th.manual_seed(0)
    env = _env()
    model = TESAC("MultiInputPolicy", DummyVecEnv([_env]), buffer_size=5000, seed=0, device="cpu",
                  policy_kwargs={"net_arch": [16]})
    expert = _Constant(EXPERT)
    stats = seed_replay_buffer(model, env, n_episodes=1, seed=7, rudder_noise=0.0, speed_noise=0.0,
                               demonstrator=RouteFollower())
    pretrain_actor(model, 20)
    demo_size, replay_before = model.demo_buffer.size(), model.replay_buffer.size()
    assert demo_size == stats["transitions"]
    # beta = 0: the actor drives every step (no noise), the constant "expert" labels each one.
    rounds = dagger(model, env, expert, n_rounds=1, episodes=1, seed=100, bc_steps=30, beta=0.0,
                    rudder_noise=0.0, speed_noise=0.0)
    (r,) = rounds
    assert r.round == 1 and r.beta == 0.0 and r.learner_share == 1.0 and r.episodes == 1
    assert isinstance(model.demo_buffer, BufferUnion) and len(model.demo_buffer.buffers) == 2
    labelled = model.demo_buffer.buffers[1]
    assert labelled.size() == r.transitions == expert.calls
    assert model.replay_buffer.size() == replay_before + r.transitions
    # The labelled copy stores the labels; the replay buffer the actor's executed actions.
    np.testing.assert_allclose(labelled.actions[: labelled.pos, 0], np.tile(EXPERT, (labelled.pos, 1)), atol=1e-6)
    executed = model.replay_buffer.actions[replay_before: replay_before + r.transitions, 0]
    assert np.abs(executed - EXPERT).max() > 0.1
    # Label gap by hand from the stored executed (= learner, noise-free) actions and the constant label.
    np.testing.assert_allclose(r.label_gap, np.abs(executed - EXPERT).mean(axis=0), atol=1e-5)
    with pytest.raises(ValueError, match="beta must be in"):
        dagger(model, env, expert, 1, 1, 0, 1, beta=1.0)


def test_dagger_config_rules_name_the_field():
    from sb3_colregs.training.config import TrainConfig, TrainConfigError

    with pytest.raises(TrainConfigError, match=r"dagger_rounds.*bc_steps"):
        TrainConfig(algo="tesac", demo_episodes=2, demo_controller="colregs", dagger_rounds=1)
    with pytest.raises(TrainConfigError, match="classical"):
        TrainConfig(algo="tesac", demo_episodes=2, bc_steps=5, dagger_rounds=1)
    with pytest.raises(TrainConfigError, match="dagger_beta"):
        TrainConfig(algo="tesac", demo_episodes=2, demo_controller="colregs", bc_steps=5, dagger_rounds=1,
                    dagger_beta=1.0)


def test_train_with_dagger_on_two_envs_records_the_rounds_and_resumes(tmp_path) -> None:
    import yaml

    from sb3_colregs.training.config import TrainConfig
    from sb3_colregs.training.recipe import train
    from sb3_colregs.training.resume import find_resume_point, load_state, resume_config

    tiny = {"route_length": [300.0, 350.0], "n_islands": 0}
    config = TrainConfig("tesac", env_id="ColregsStatic-v0", env_kwargs={"scenario_kwargs": tiny,
                                                                         "time_limit_margin": 10.0},
                         n_envs=2, vec_env="dummy", seed=1, n_timesteps=20, learning_starts=0, buffer_size=3000,
                         eval_freq=0, save_freq=0, demo_episodes=2, demo_controller="colregs", bc_steps=5,
                         dagger_rounds=2, dagger_episodes=2, critic_warmup=5, bc_alpha=1.0, log_folder=tmp_path,
                         verbose=0, save_replay_buffer=True)
    result = train(config)
    record = yaml.safe_load((result.run_dir / "config.yml").read_text(encoding="utf-8"))
    rounds = record["demonstrations"]["dagger"]
    assert [r["round"] for r in rounds] == [1, 2] and [r["beta"] for r in rounds] == [0.5, 0.25]
    # config.yml names every option that changes what is learned (read back from the run, not the config object).
    assert {k: record[k] for k in ("dagger_rounds", "dagger_episodes", "dagger_beta", "bc_labels", "bc_loss",
                                   "prioritized_replay", "obs_noise")} == {
        "dagger_rounds": 2, "dagger_episodes": 2, "dagger_beta": 0.5, "bc_labels": "executed", "bc_loss": "nll",
        "prioritized_replay": True, "obs_noise": 0.0}
    assert all(r["transitions"] % 2 == 0 and 0.0 < r["learner_share"] < 1.0 for r in rounds)
    # The bundle holds the replay buffer (demonstrations, both rounds' executed transitions, the 20 training
    # steps = 10 rows of 2 envs) and the union of the labelled data; a resumed run starts from them.
    state = load_state(find_resume_point(result.model_path))
    labelled = record["demonstrations"]["transitions"] + sum(r["transitions"] for r in rounds)
    assert state["replay_buffer"].pos == labelled // 2 + 10
    assert isinstance(state["demo_buffer"], BufferUnion) and state["demo_buffer"].size() == labelled // 2  # rows
    resumed = train(resume_config(result.run_dir, n_timesteps=24))
    assert resumed.timesteps == 24
    assert load_state(find_resume_point(resumed.model_path))["demo_buffer"].size() == labelled // 2


def test_clean_labels_keep_the_noise_out_of_the_cloning_copy_only():
    env = _env()
    model = TESAC("MultiInputPolicy", DummyVecEnv([_env]), buffer_size=3000, seed=0, device="cpu",
                  policy_kwargs={"net_arch": [16]})
    stats = seed_replay_buffer(model, env, n_episodes=1, seed=4, rudder_noise=0.1, speed_noise=0.2,
                               clean_labels=True)
    n = stats["transitions"]
    clean = model.demo_buffer.actions[:n, 0].astype(np.float64)
    executed = model.replay_buffer.actions[:n, 0].astype(np.float64)
    # Oracle: the column's noise generator drawn in step order, the executed action = clip(label + noise).
    rng = np.random.default_rng(4)
    noise = np.stack([rng.normal(0.0, [0.1, 0.2]) for _ in range(n)])
    np.testing.assert_allclose(executed, np.clip(clean + noise, -1, 1), atol=1e-6)
    assert np.abs(clean[:, 1]).max() < 1e-6  # the route follower holds the speed command: no speed noise in labels
    with pytest.raises(Exception, match="bc_labels"):
        from sb3_colregs.training.config import TrainConfig

        TrainConfig(algo="tesac", bc_labels="noisy")


def test_training_obs_noise_perturbs_the_stored_demonstrations_and_leaves_the_demonstrator_alone():
    """``--obs-noise`` reaches the demonstration envs: the demonstrator (which reads the world) steps exactly the
    clean env's actions, the frames stored for cloning carry the bounded noise on the kinematic features."""
    from sb3_colregs.envs.perturbation import NODE_COLUMNS
    from sb3_colregs.training.vec_env import make_demo_env

    kwargs = {"scenario": "dynamic", "scenario_kwargs": {"route_length": [900.0, 1000.0], "n_islands": 0}}
    plan = ColumnPlan(7, 1, None, 30, column_noise_state(7, 0), rudder_noise=0.1, speed_noise=0.2)
    clean = make_demo_env("ColregsNav-v0", 0, kwargs, "route").demonstration_rollout([plan]).episodes[0]
    noisy = make_demo_env("ColregsNav-v0", 0, kwargs, "route", obs_noise=(0.05, "uniform", None)) \
        .demonstration_rollout([plan]).episodes[0]
    np.testing.assert_array_equal(noisy.actions, clean.actions)
    np.testing.assert_array_equal(noisy.labels, clean.labels)
    np.testing.assert_array_equal(noisy.frames["mask"], clean.frames["mask"])
    real = clean.frames["mask"] > 0.5  # (T, N)
    assert real[:, 1:].any(), "the scenario must have targets in view"
    diff = noisy.frames["nodes"] - clean.frames["nodes"]
    kin = diff[..., NODE_COLUMNS][real]
    assert np.abs(kin).max() <= 0.05 + 1e-6 and np.abs(kin).mean() > 0.01  # U(-ε, ε): mean |δ| = ε/2
    flags = np.setdiff1d(np.arange(diff.shape[-1]), NODE_COLUMNS)
    np.testing.assert_array_equal(diff[..., flags], 0.0)
    np.testing.assert_array_equal(diff[~real], 0.0)  # padding untouched
    ego = noisy.frames["ego"] - clean.frames["ego"]
    assert 0.0 < np.abs(ego).max() <= 0.05 + 1e-6
