"""TESAC: PER-aware train() against the SAC formulas, the uniform ablation against SAC.train, checkpoints."""

from __future__ import annotations

import copy
import importlib.util
from pathlib import Path

import numpy as np
import pytest
import torch as th
from stable_baselines3 import SAC
from stable_baselines3.common.buffers import DictReplayBuffer
from stable_baselines3.common.type_aliases import DictReplayBufferSamples

from sb3_colregs.tesac import TESAC, FrameReplayBuffer, PrioritizedFrameReplayBuffer

_spec = importlib.util.spec_from_file_location("_fake_windowed_env", Path(__file__).with_name("test_buffers.py"))
_fake = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_fake)
make_venv = _fake.make_venv

SMALL = {"net_arch": [16, 16]}


def _model(n_envs: int = 3, **kwargs) -> TESAC:
    params = dict(buffer_size=600, learning_starts=60, batch_size=32, policy_kwargs=SMALL, seed=0, device="cpu")
    params.update(kwargs)
    return TESAC("MultiInputPolicy", make_venv(n_envs, window=4, max_steps=15, seed=1), **params)


def _obs_batch(model: TESAC, n: int = 20) -> dict[str, np.ndarray]:
    buf = model.replay_buffer
    b = np.arange(n) % buf.size()
    e = np.arange(n) % buf.n_envs
    return buf.windows(b[buf.is_valid(b, e)], e[buf.is_valid(b, e)])[0]


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [({"per_alpha": 1.5}, "per_alpha"), ({"per_beta0": -0.1}, "per_beta0"), ({"per_eps": 0.0}, "per_eps"),
     ({"per_level_floors": (1.0, 2.0)}, "per_level_floors"), ({"prioritized_replay": "yes"}, "prioritized_replay"),
     ({"replay_buffer_class": DictReplayBuffer}, "replay_buffer_class"),
     ({"prioritized_replay": False, "replay_buffer_class": PrioritizedFrameReplayBuffer}, "replay_buffer_class"),
     ({"optimize_memory_usage": True}, "optimize_memory_usage")],
)
def test_hyperparameters_validated(kwargs: dict, name: str) -> None:
    with pytest.raises(ValueError, match=name):
        _model(**kwargs)


def test_learn_with_per_anneals_beta_and_sets_priorities() -> None:
    model = _model(per_beta0=0.4)
    assert isinstance(model.replay_buffer, PrioritizedFrameReplayBuffer)
    # SB3 pitfall: a shared extractor would only learn from the actor loss; TESAC keeps SAC's default.
    assert model.actor.features_extractor is not model.critic.features_extractor
    model.learn(120)
    buf = model.replay_buffer
    leaves = buf.tree.priorities[: buf.size() * buf.n_envs]
    assert buf.tree.count > 0 and len(np.unique(leaves[leaves > 0])) > 10  # TD priorities, not all max
    assert buf.beta == pytest.approx(1.0)  # the last train() ran at progress_remaining 0
    model._current_progress_remaining = 0.25
    assert model.per_beta == pytest.approx(0.4 + 0.6 * 0.75)
    model.train(1, 16)
    assert buf.beta == pytest.approx(0.85)


def test_uniform_ablation_train_is_sac_train() -> None:
    """prioritized_replay=False uses the frame buffer and SAC.train; with α = 0 the PER path (all weights 1)
    must make exactly the same update on the same batch."""
    per = _model(per_alpha=0.0, per_level_floors=(0.0, 0.0, 0.0), learning_starts=1000)
    uni = _model(prioritized_replay=False, learning_starts=1000)
    assert type(uni.replay_buffer) is FrameReplayBuffer
    per.learn(60)
    uni.learn(60)
    for a, b in zip(per.policy.parameters(), uni.policy.parameters()):
        assert th.equal(a, b)
    batch = per.replay_buffer.sample(32)
    assert th.all(batch.weights == 1.0)
    per.replay_buffer.sample = lambda *args, **kwargs: batch
    uni.replay_buffer.sample = lambda *args, **kwargs: DictReplayBufferSamples(*batch[:6])
    th.manual_seed(3)
    per.train(1, 32)
    th.manual_seed(3)
    uni.train(1, 32)
    for a, b in zip(per.policy.parameters(), uni.policy.parameters()):
        th.testing.assert_close(a, b, rtol=1e-6, atol=1e-7)


def test_per_critic_update_and_priorities_follow_the_formulas() -> None:
    model = _model(per_alpha=1.0, per_eps=1e-6, per_level_floors=(0.0, 0.0, 0.0))
    model.learn(90)  # some gradient steps so that priorities (and IS weights) differ
    buf = model.replay_buffer
    data = buf.sample(32, beta=1.0)
    assert data.weights.min() < 1.0
    buf.sample = lambda *args, **kwargs: data
    oracle = copy.deepcopy(model.policy)
    ent_coef = th.exp(model.log_ent_coef.detach().clone())
    th.manual_seed(11)
    with th.no_grad():
        oracle.actor.action_log_prob(data.observations)  # same random draws as train()
        next_actions, next_log_prob = oracle.actor.action_log_prob(data.next_observations)
        next_q = th.min(th.cat(oracle.critic_target(data.next_observations, next_actions), dim=1), 1, True)[0]
        y = data.rewards + (1 - data.dones) * model.gamma * (next_q - ent_coef * next_log_prob.reshape(-1, 1))
    q1, q2 = oracle.critic(data.observations, data.actions)
    expected_priority = ((q1 - y).abs() + (q2 - y).abs()).detach().numpy().ravel() / 2 + 1e-6
    loss = 0.5 * ((data.weights * (q1 - y) ** 2).mean() + (data.weights * (q2 - y) ** 2).mean())
    oracle.critic.optimizer.zero_grad()
    loss.backward()
    oracle.critic.optimizer.step()
    th.manual_seed(11)
    model.train(1, 32)
    # A transition drawn twice has two TD errors (next actions are sampled per row): the last one is kept.
    last = {int(i): row for row, i in enumerate(data.indices)}
    np.testing.assert_allclose(buf.tree[np.array(list(last))], expected_priority[list(last.values())], rtol=1e-6)
    for a, b in zip(model.critic.parameters(), oracle.critic.parameters()):
        th.testing.assert_close(a, b, rtol=1e-5, atol=1e-6)


def test_checkpoint_loads_in_plain_sac_and_predicts_identically(tmp_path: Path) -> None:
    model = _model()
    model.learn(100)
    model.save(tmp_path / "tesac.zip")
    sac = SAC.load(tmp_path / "tesac.zip", buffer_size=1, device="cpu")
    assert type(sac) is SAC and sac.replay_buffer.buffer_size == 1
    obs = _obs_batch(model)
    ours, _ = model.predict(obs, deterministic=True)
    theirs, _ = sac.predict(obs, deterministic=True)
    assert ours.shape == (len(obs["nodes"]), 2)
    np.testing.assert_array_equal(ours, theirs)


def test_tesac_load_continues_with_per_and_replay_buffer_round_trip(tmp_path: Path) -> None:
    model = _model()
    model.learn(100)
    model.save(tmp_path / "m.zip")
    model.save_replay_buffer(tmp_path / "buf.pkl")
    loaded = TESAC.load(tmp_path / "m.zip", env=make_venv(3, window=4, max_steps=15, seed=9), device="cpu")
    assert loaded.prioritized_replay and loaded.per_alpha == model.per_alpha
    loaded.learn(90)
    buf = loaded.replay_buffer
    assert isinstance(buf, PrioritizedFrameReplayBuffer)
    leaves = buf.tree.priorities[: buf.size() * buf.n_envs]
    assert len(np.unique(leaves[leaves > 0])) > 10
    loaded.load_replay_buffer(tmp_path / "buf.pkl")
    buf, ref = loaded.replay_buffer, model.replay_buffer
    np.testing.assert_array_equal(buf.tree.priorities, ref.tree.priorities)
    for key in ref.frames:
        np.testing.assert_array_equal(buf.frames[key], ref.frames[key])
    assert buf.mean_priority == ref.mean_priority and buf.max_priority == ref.max_priority
    pos = buf.pos
    loaded.learn(30)  # the env is reset by learn(): new chains start from reset windows
    assert buf.pos == (pos + 10) % buf.buffer_size


def test_with_te_features_extractor(tmp_path: Path) -> None:
    extractor = pytest.importorskip("sb3_colregs.nn.extractor")
    policy_kwargs = dict(
        net_arch=[16],
        features_extractor_class=extractor.TEFeaturesExtractor,
        features_extractor_kwargs=dict(features_dim=16, gat_hidden=8, gat_heads=2, gat_out=8, d_model=16,
                                       n_layers=1, ffn=16, n_heads=2, rule_dim=8, ego_dim=8),
    )
    model = _model(n_envs=1, policy_kwargs=policy_kwargs, learning_starts=40, batch_size=8)
    model.learn(50)
    assert model.replay_buffer.tree.count == 50
    model.save(tmp_path / "te.zip")
    sac = SAC.load(tmp_path / "te.zip", buffer_size=1, device="cpu")
    obs = _obs_batch(model, n=8)
    np.testing.assert_array_equal(model.predict(obs, deterministic=True)[0], sac.predict(obs, deterministic=True)[0])


def _te_policy_kwargs(shared_encoder: str | None = None, optimizer: type | None = None) -> dict:
    from sb3_colregs.nn import TEFeaturesExtractor

    kwargs = dict(
        net_arch=[16],
        features_extractor_class=TEFeaturesExtractor,
        features_extractor_kwargs=dict(features_dim=16, gat_hidden=8, gat_heads=2, gat_out=8, d_model=16,
                                       n_layers=1, ffn=16, n_heads=2, rule_dim=8, ego_dim=8),
    )
    if shared_encoder == "actor":
        kwargs["share_features_extractor"] = True
    elif shared_encoder == "critic":
        kwargs["shared_encoder"] = "critic"
    if optimizer is not None:
        kwargs["optimizer_class"] = optimizer
    return kwargs


def _double_batch(batch):
    """The sample in float64 (observations, actions, rewards, dones, weights), for a policy cast to float64."""
    obs = {k: v.double() for k, v in batch.observations.items()}
    nxt = {k: v.double() for k, v in batch.next_observations.items()}
    return batch._replace(observations=obs, next_observations=nxt, actions=batch.actions.double(),
                          rewards=batch.rewards.double(), dones=batch.dones.double(), weights=batch.weights.double())


@pytest.mark.parametrize("shared_encoder", [None, "actor", "critic"])
def test_fast_updates_equal_sb3_passes(shared_encoder: str | None, monkeypatch: pytest.MonkeyPatch) -> None:
    """TESAC's shared frame inputs/tokens (updates.FramePasses) make the update SB3's passes make. In float64 with
    SGD (an update linear in the gradients) the two agree to ~1e-12: the shortcuts are algebra, not approximations;
    in float32 only rounding would differ."""
    import stable_baselines3.common.policies as sb3_policies

    from sb3_colregs.tesac import updates
    from sb3_colregs.tesac.updates import FramePasses, SB3Passes, make_passes

    # SB3's preprocess_obs casts Box observations to float32; on these float Boxes it is otherwise the identity.
    for module in (sb3_policies, updates):
        monkeypatch.setattr(module, "preprocess_obs", lambda obs, *args, **kwargs: obs)

    models = []
    for fast in (True, False):
        model = _model(n_envs=1, policy_kwargs=_te_policy_kwargs(shared_encoder, th.optim.SGD), learning_starts=1000,
                       batch_size=16, learning_rate=0.05)
        model.learn(60)  # fills the buffer only (learning_starts not reached); identical in both models
        model.fast_updates = fast
        model.policy.double()
        models.append(model)
    batch = _double_batch(models[0].replay_buffer.sample(16))
    assert type(make_passes(models[0].policy, batch.observations, batch.next_observations)) is FramePasses
    assert type(make_passes(models[0].policy, batch.observations, batch.observations)) is SB3Passes  # no slide
    before = [p.detach().clone() for p in models[0].policy.parameters()]
    for model in models:
        model.replay_buffer.sample = lambda *args, **kwargs: batch
        th.manual_seed(5)
        model.train(2, 16)
    fast, ref = models
    changed = 0
    for p0, a, b in zip(before, fast.policy.parameters(), ref.policy.parameters()):
        th.testing.assert_close(a - p0, b - p0, rtol=1e-9, atol=1e-12)
        changed += int(not th.equal(a, p0))
    assert changed > len(before) // 2  # the comparison is not between two untouched models
    np.testing.assert_allclose(fast.replay_buffer.tree.priorities, ref.replay_buffer.tree.priorities, rtol=1e-9)


def test_shared_critic_encoder_through_tesac(tmp_path: Path) -> None:
    from sb3_colregs.nn import SharedEncoderPolicy

    model = _model(n_envs=1, policy_kwargs=_te_policy_kwargs("critic"), learning_starts=30, batch_size=8)
    assert type(model.policy) is SharedEncoderPolicy
    encoder = model.critic.features_extractor
    before = {k: p.detach().clone() for k, p in encoder.named_parameters()}
    model.learn(45)
    assert sum(not th.equal(before[k], p) for k, p in encoder.named_parameters()) > len(before) // 2
    model.save(tmp_path / "shared.zip")
    sac = SAC.load(tmp_path / "shared.zip", buffer_size=1, device="cpu")
    assert type(sac.policy) is SharedEncoderPolicy
    obs = _obs_batch(model, n=8)
    np.testing.assert_array_equal(model.predict(obs, deterministic=True)[0], sac.predict(obs, deterministic=True)[0])
    with pytest.raises(ValueError, match="shared_encoder"):
        TESAC("MlpPolicy", make_venv(1, window=4), policy_kwargs=_te_policy_kwargs("critic"), device="cpu")
