"""Replay-buffer seeding with route-following episodes."""

import numpy as np
import pytest
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_colregs.envs.nav import ColregsNavEnv
from sb3_colregs.tesac import TESAC
from sb3_colregs.tesac.demonstrations import guidance_action, seed_replay_buffer

SHORT = {"route_length": [1500.0, 2000.0], "n_islands": 1}


def test_guidance_action_steers_towards_the_route():
    import math

    from sb3_colregs.navigation.steering import HeadingController

    env = ColregsNavEnv(scenario="static", scenario_kwargs=SHORT)
    env.reset(seed=0)
    g, fleet, p = env.guidance, env.world.fleet, env.own_params
    a = guidance_action(env, lookahead=200.0)
    # Line of sight: heading command = route course − atan(cte / 200 m), then the baselines' heading cascade.
    psi_d = float(fleet.heading[0]) + g.heading_error - math.atan2(g.cross_track_error, 200.0)
    expected = HeadingController(p).rudder(psi_d, float(fleet.heading[0]), float(fleet.yaw_rate[0]),
                                           float(fleet.speed[0])) / p.delta_max
    assert a[0] == pytest.approx(float(np.clip(expected, -1, 1)), abs=1e-6)
    assert a[1] == 0.0
    with pytest.raises(ValueError, match="lookahead"):
        guidance_action(env, lookahead=0.0)


def test_guidance_controller_holds_the_route_without_a_limit_cycle():
    """The demonstrator must be well damped: a proportional heading law without yaw-rate feedback weaved at
    ±15°/s with full rudder on this plant (and the policy cloned from it weaved too)."""
    env = ColregsNavEnv(scenario="static", scenario_kwargs=SHORT)
    env.reset(seed=2)
    rates, rudders, done, info = [], [], False, {}
    while not done:
        action = guidance_action(env)
        _, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
        rates.append(float(env.world.fleet.yaw_rate[0]))
        rudders.append(float(action[0]))
    assert info["episode_metrics"]["success"]
    steady = np.abs(np.degrees(rates[60:]))
    # On a straight leg the yaw rate of a damped loop decays to ~0; a limit cycle keeps it near the 15°/s cap.
    assert np.median(steady) < 0.5
    assert np.mean(np.abs(rudders[60:])) < 0.1


def test_seeded_transitions_are_the_episode_and_sample_back():
    env = ColregsNavEnv(scenario="static", scenario_kwargs=SHORT)
    model = TESAC("MultiInputPolicy", DummyVecEnv([lambda: ColregsNavEnv(scenario="static", scenario_kwargs=SHORT)]),
                  buffer_size=5000, seed=0, device="cpu", policy_kwargs={"net_arch": [16]})
    stats = seed_replay_buffer(model, env, n_episodes=2, seed=11, rudder_noise=0.0, speed_noise=0.0)
    buf = model.replay_buffer
    assert stats["episodes"] == 2 and buf.pos == stats["transitions"]
    # Noise-free route following on a short open route succeeds; exactly two episode ends are stored.
    assert stats["success_rate"] == 1.0
    assert int(buf.dones[: buf.pos].sum()) == 2
    # The stored actions are the controller's: replay the first episode and compare.
    env2 = ColregsNavEnv(scenario="static", scenario_kwargs=SHORT)
    env2.reset(seed=11)
    first = [guidance_action(env2)]
    env2.step(first[0])
    first.append(guidance_action(env2))
    np.testing.assert_allclose(buf.actions[:2, 0], np.stack(first), atol=1e-6)
    batch = buf.sample(16)
    assert batch.observations["nodes"].shape[1:] == env.observation_space["nodes"].shape
    with pytest.raises(ValueError, match="n_episodes"):
        seed_replay_buffer(model, env, 0, seed=0)


def _seeded_model(rudder_noise: float, speed_noise: float) -> TESAC:
    """A small TE-SAC whose buffer holds one static-stage demonstration episode (reset seed 3)."""
    import torch as th

    th.manual_seed(0)
    env = ColregsNavEnv(scenario="static", scenario_kwargs=SHORT)
    model = TESAC("MultiInputPolicy", DummyVecEnv([lambda: ColregsNavEnv(scenario="static", scenario_kwargs=SHORT)]),
                  buffer_size=3000, seed=0, device="cpu", policy_kwargs={"net_arch": [32]})
    seed_replay_buffer(model, env, n_episodes=1, seed=3, rudder_noise=rudder_noise, speed_noise=speed_noise)
    return model


def test_behaviour_cloning_moves_the_actor_to_the_demonstrated_actions():
    import torch as th

    from sb3_colregs.tesac.demonstrations import pretrain_actor

    model = _seeded_model(rudder_noise=0.0, speed_noise=0.0)
    buf = model.replay_buffer
    obs, _ = buf.windows(np.arange(buf.pos), np.zeros(buf.pos, dtype=int))
    target = th.as_tensor(buf.actions[: buf.pos, 0])

    def mse() -> float:
        with th.no_grad():
            return float(((model.actor(model.policy.obs_to_tensor(obs)[0], deterministic=True) - target) ** 2).mean())

    def spread() -> float:
        with th.no_grad():
            _, log_std, _ = model.actor.get_action_dist_params(model.policy.obs_to_tensor(obs)[0])
        return float(log_std.exp().mean())

    before, spread_before = mse(), spread()
    losses = pretrain_actor(model, 500, batch_size=64)
    assert len(losses) == 500 and np.mean(losses[-50:]) < losses[0]
    # Noise-free demonstrations: the mean moves onto the demonstrated actions and the spread shrinks.
    assert mse() < before / 2
    assert spread() < 0.8 * spread_before
    with pytest.raises(ValueError, match="n_steps"):
        pretrain_actor(model, 0)


def test_critic_warmup_leaves_the_actor_and_fits_the_critic():
    import torch as th

    from sb3_colregs.tesac.demonstrations import pretrain_critic

    th.manual_seed(0)
    env = ColregsNavEnv(scenario="static", scenario_kwargs=SHORT)
    model = TESAC("MultiInputPolicy", DummyVecEnv([lambda: ColregsNavEnv(scenario="static", scenario_kwargs=SHORT)]),
                  buffer_size=3000, seed=0, device="cpu", policy_kwargs={"net_arch": [32]})
    seed_replay_buffer(model, env, n_episodes=1, seed=3)
    actor_before = [p.detach().clone() for p in model.actor.parameters()]
    target_before = [p.detach().clone() for p in model.critic_target.parameters()]
    losses = pretrain_critic(model, 200, batch_size=64)
    assert all(th.equal(a, b) for a, b in zip(actor_before, model.actor.parameters()))
    assert any(not th.equal(a, b) for a, b in zip(target_before, model.critic_target.parameters()))
    assert np.mean(losses[-20:]) < np.mean(losses[:20])


def test_bc_regulariser_trains_and_stays_out_of_checkpoints(tmp_path):
    from stable_baselines3 import SAC

    with pytest.raises(ValueError, match="bc_alpha"):
        TESAC("MultiInputPolicy", ColregsNavEnv(scenario="static", scenario_kwargs=SHORT), bc_alpha=-1.0)
    with pytest.raises(ValueError, match="prioritized_replay"):
        TESAC("MultiInputPolicy", ColregsNavEnv(scenario="static", scenario_kwargs=SHORT), bc_alpha=2.5,
              prioritized_replay=False)
    make = [lambda: ColregsNavEnv(scenario="static", scenario_kwargs=SHORT)]
    model = TESAC("MultiInputPolicy", DummyVecEnv(make), bc_alpha=2.5, buffer_size=3000, learning_starts=10,
                  seed=0, device="cpu", policy_kwargs={"net_arch": [16]})
    stats = seed_replay_buffer(model, ColregsNavEnv(scenario="static", scenario_kwargs=SHORT), 1, seed=3)
    assert model.demo_buffer.size() == stats["transitions"] == model.replay_buffer.size()
    model.learn(60)
    assert model.logger.name_to_value["train/bc_loss"] >= 0.0
    model.save(tmp_path / "m.zip")
    loaded = SAC.load(tmp_path / "m.zip", buffer_size=1)
    assert not hasattr(loaded, "demo_buffer") or loaded.demo_buffer is None
    obs = make[0]().reset(seed=1)[0]
    np.testing.assert_array_equal(model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0])


def test_pre_tanh_inverts_the_squashing_and_keeps_its_gradient_at_saturation():
    import torch as th

    from sb3_colregs.tesac.tesac import DEMO_ACTION_BOUND, pre_tanh

    x = th.linspace(-2.5, 2.5, 11)
    assert th.allclose(pre_tanh(th.tanh(x)), x, atol=1e-5)
    # Clipped demonstrations (±1) map to the bound's atanh, not to ±inf.
    edge = pre_tanh(th.tensor([-1.0, 1.0]))
    assert th.allclose(edge, th.tensor([-1.0, 1.0]) * 0.5 * np.log((1 + DEMO_ACTION_BOUND) / (1 - DEMO_ACTION_BOUND)))
    # A saturated actor mean (10 before the tanh) against a demonstrated action 0: the squared error after the tanh
    # has gradient 2·tanh(10)·(1 − tanh²(10)) ≈ 8e-9, the pre-tanh one 2·10 = 20 (closed forms).
    mean = th.tensor([10.0], requires_grad=True)
    th.nn.functional.mse_loss(th.tanh(mean), th.zeros(1)).backward()
    assert abs(mean.grad.item()) < 1e-7
    mean.grad = None
    th.nn.functional.mse_loss(mean, pre_tanh(th.zeros(1))).backward()
    assert mean.grad.item() == pytest.approx(20.0)


def test_mse_cloning_fits_the_mean_by_squared_error_and_the_spread_with_the_mean_held():
    """``loss="mse"``: the mean head and the trunk get the gradient of the squared error of tanh(μ) alone
    (independent of σ), the log-std head that of the squashed-Gaussian likelihood with μ fixed; written out by hand
    here."""
    import math

    import torch as th

    from sb3_colregs.tesac.demonstrations import pretrain_actor

    model = _seeded_model(rudder_noise=0.1, speed_noise=0.2)
    buf = model.replay_buffer
    batch = buf.sample(32)
    buf.sample = lambda *args, **kwargs: batch  # one fixed minibatch for the hand computation
    actor = model.actor
    grads: dict[str, th.Tensor] = {}
    actor.optimizer.step = lambda: grads.update(  # capture the gradients instead of stepping
        {name: p.grad.clone() for name, p in actor.named_parameters() if p.grad is not None})
    loss = pretrain_actor(model, 1, batch_size=32, loss="mse")[0]

    model.policy.set_training_mode(True)
    mean, log_std, _ = actor.get_action_dist_params(batch.observations)
    y = batch.actions.clamp(-0.995, 0.995)  # DEMO_ACTION_BOUND
    squared = ((th.tanh(mean) - y) ** 2).mean()
    u = th.atanh(y)
    sigma = log_std.exp()
    gauss = -0.5 * ((u - mean.detach()) / sigma) ** 2 - log_std - 0.5 * math.log(2 * math.pi)
    log_lik = (gauss - th.log(1 - y ** 2 + 1e-6)).sum(dim=1).mean()
    assert loss == pytest.approx(float((squared - log_lik).detach()), rel=1e-4)
    trunk = [name for name, _ in actor.named_parameters() if name.startswith(("latent_pi.", "features_extractor."))]
    assert trunk
    params = dict(actor.named_parameters())
    mse_grads = th.autograd.grad(squared, [actor.mu.weight] + [params[n] for n in trunk], retain_graph=True,
                                 allow_unused=True)
    std_grad = th.autograd.grad(-log_lik, actor.log_std.weight)[0]
    th.testing.assert_close(grads["mu.weight"], mse_grads[0], rtol=1e-4, atol=1e-7)
    for name, expected in zip(trunk, mse_grads[1:]):
        if expected is not None:
            th.testing.assert_close(grads[name], expected, rtol=1e-4, atol=1e-6)
    th.testing.assert_close(grads["log_std.weight"], std_grad, rtol=1e-4, atol=1e-7)
    with pytest.raises(ValueError, match="loss"):
        pretrain_actor(model, 1, loss="l1")
