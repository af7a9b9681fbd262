"""Seeding the replay buffer with guidance-controller episodes (an optional exploration aid).

Why: the own-ship USV turns at up to 15°/s and its rudder saturates that rate from about 6°; with SAC's
uniform random warm-up actions (``learning_starts``) and a 10 s yaw time constant, the ship only ever spins in
place, and on 2 CPU cores the critic takes hours to discover that holding a small rudder makes progress. A few
episodes of the D* Lite route-following controller (line-of-sight guidance on the coordinator's route and the
baselines' damped heading controller, with Gaussian rudder noise) in the replay buffer show it at once. This is not
in the paper, which does not say how exploration was bootstrapped; it is off by default
(``python -m sb3_colregs.train --demo-episodes N``), and the transitions are ordinary replay transitions
(they keep their true rewards and are replayed and prioritised like any other). :func:`pretrain_actor`
(``--bc-steps N``) additionally clones the demonstrated actions into the actor before SAC starts.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from sb3_colregs.envs.nav import ColregsNavEnv
from sb3_colregs.navigation.steering import HeadingController
from sb3_colregs.tesac.buffers import FrameReplayBuffer
from sb3_colregs.tesac.tesac import DEMO_ACTION_BOUND


def guidance_action(env: ColregsNavEnv, lookahead: float = 200.0, speed: float = 0.0) -> np.ndarray:
    """Route-following action: line-of-sight heading on the coordinator's route, steered by the damped
    heading → turn-rate → rudder cascade of the classical baselines.

    Heading command ``ψ_d = route course − atan(cte / lookahead)`` (cte + = starboard of the route, so steer to
    port), rudder from :class:`~sb3_colregs.navigation.steering.HeadingController`. The cascade feeds back the yaw
    rate; a proportional law on the heading error alone would limit-cycle on this plant (T ≈ 10 s of yaw lag,
    turn-rate cap from ~6° of rudder): the first version of this controller did, weaving ±15°/s at full rudder
    with a ~14 s period, and the policy cloned from it weaved too.

    :param env: a reset :class:`ColregsNavEnv` (uses ``env.guidance`` and the own ship's state).
    :param lookahead: LOS look-ahead distance in m (> 0).
    :param speed: speed action in [−1, 1] (0 = mid-range speed).
    :return: the action in [−1, 1]².
    """
    if not lookahead > 0:
        raise ValueError(f"lookahead must be > 0 (m), got {lookahead!r}")
    g = env.guidance
    fleet = env.world.fleet
    heading = float(fleet.heading[0])
    heading_cmd = heading + g.heading_error - math.atan2(g.cross_track_error, lookahead)
    params = env.own_params
    ctrl = HeadingController(params)
    rudder = float(ctrl.rudder(heading_cmd, heading, float(fleet.yaw_rate[0]), float(fleet.speed[0])))
    return np.array([np.clip(rudder / params.delta_max, -1.0, 1.0), speed], dtype=np.float32)


def seed_replay_buffer(
    model: Any, env: ColregsNavEnv, n_episodes: int, seed: int, rudder_noise: float = 0.1,
    speed_noise: float = 0.2,
) -> dict[str, float]:
    """Add ``n_episodes`` noisy guidance-controller episodes to ``model.replay_buffer``.

    :param model: an SB3 off-policy model whose buffer takes windowed Dict observations with ``n_envs == 1``.
    :param env: a ColregsNav env (unwrapped), separate from the training envs.
    :param n_episodes: episodes to add (>= 1).
    :param seed: reset seed of the first episode (episode i uses ``seed + i``).
    :param rudder_noise: σ of the Gaussian noise added to the rudder action.
    :param speed_noise: σ of the Gaussian noise added to the speed action.
    :return: ``{"episodes", "transitions", "success_rate"}``.
    """
    if n_episodes < 1:
        raise ValueError(f"n_episodes must be >= 1, got {n_episodes}")
    buffer = model.replay_buffer
    if buffer is None or getattr(buffer, "n_envs", 1) != 1:
        raise ValueError("seed_replay_buffer needs a model with a replay buffer for one env (n_envs == 1)")
    rng = np.random.default_rng(seed)
    steps: list[tuple[Any, ...]] = []
    successes = 0
    for i in range(n_episodes):
        obs, _ = env.reset(seed=seed + i)
        done = False
        while not done:
            action = guidance_action(env)
            action = np.clip(action + rng.normal(0.0, [rudder_noise, speed_noise]), -1.0, 1.0).astype(np.float32)
            next_obs, reward, terminated, truncated, info = env.step(action)
            done = terminated or truncated
            info = dict(info, **{"TimeLimit.truncated": truncated and not terminated})
            steps.append(({k: v[None] for k, v in obs.items()}, {k: v[None] for k, v in next_obs.items()},
                          model.policy.scale_action(action)[None], np.array([reward]), np.array([done]), [info]))
            obs = next_obs
        successes += bool(info.get("is_success", False))
    # A separate copy for an actor regulariser (TESAC's ``bc_alpha``): the main buffer overwrites it in time.
    demo = FrameReplayBuffer(len(steps), buffer.observation_space, buffer.action_space, device=buffer.device,
                             n_envs=1, seed=seed)
    for step in steps:
        buffer.add(*step)
        demo.add(*step)
    model.demo_buffer = demo
    transitions = len(steps)
    return {"episodes": n_episodes, "transitions": transitions, "success_rate": successes / n_episodes}


def pretrain_actor(model: Any, n_steps: int, batch_size: int = 64) -> list[float]:
    """Behaviour cloning of the actor on the replay buffer's transitions (run right after seeding, when the
    buffer holds only demonstrations): maximise the log-likelihood of the stored actions under the actor's
    squashed Gaussian, so both its mean and its spread are fitted to the demonstrations. (Fitting the mean
    alone leaves SAC's initial spread, σ ≈ 1 before the tanh, which saturates the rudder in every direction
    and undoes the cloning in the first rollouts.)

    Only the actor and its own features extractor are trained; the critics learn from scratch once SAC starts.

    :param model: an SB3 SAC-family model.
    :param n_steps: gradient steps (>= 1).
    :param batch_size: minibatch size.
    :return: the negative log-likelihood of every step.
    """

    if n_steps < 1:
        raise ValueError(f"n_steps must be >= 1, got {n_steps}")
    if model.replay_buffer is None or model.replay_buffer.size() == 0:
        raise ValueError("pretrain_actor needs a seeded replay buffer (see seed_replay_buffer)")
    model.policy.set_training_mode(True)
    actor = model.actor
    losses = []
    for _ in range(n_steps):
        data = model.replay_buffer.sample(batch_size, env=model._vec_normalize_env)
        mean, log_std, _ = actor.get_action_dist_params(data.observations)
        dist = actor.action_dist.proba_distribution(mean, log_std)
        # Clipped demonstration actions sit on ±1, where the inverse tanh diverges.
        loss = -dist.log_prob(data.actions.clamp(-DEMO_ACTION_BOUND, DEMO_ACTION_BOUND)).mean()
        actor.optimizer.zero_grad()
        loss.backward()
        actor.optimizer.step()
        losses.append(float(loss.item()))
    model.policy.set_training_mode(False)
    return losses


def pretrain_critic(model: Any, n_steps: int, batch_size: int = 64) -> list[float]:
    """Policy evaluation of the (cloned) actor on the replay buffer before SAC starts: SAC's critic update and
    target-network averaging, with the actor and the entropy coefficient frozen.

    Without it the first actor updates follow a random critic and undo the cloning within a few hundred steps.

    :param model: an SB3 SAC-family model.
    :param n_steps: gradient steps (>= 1).
    :param batch_size: minibatch size.
    :return: the critic loss of every step.
    """
    import torch as th
    from stable_baselines3.common.utils import polyak_update

    if n_steps < 1:
        raise ValueError(f"n_steps must be >= 1, got {n_steps}")
    if model.replay_buffer is None or model.replay_buffer.size() == 0:
        raise ValueError("pretrain_critic needs a seeded replay buffer (see seed_replay_buffer)")
    model.policy.set_training_mode(True)
    ent_coef = th.exp(model.log_ent_coef.detach()) if model.log_ent_coef is not None else model.ent_coef_tensor
    losses = []
    for _ in range(n_steps):
        data = model.replay_buffer.sample(batch_size, env=model._vec_normalize_env)
        with th.no_grad():
            next_actions, next_log_prob = model.actor.action_log_prob(data.next_observations)
            next_q = th.cat(model.critic_target(data.next_observations, next_actions), dim=1)
            next_q = th.min(next_q, dim=1, keepdim=True)[0] - ent_coef * next_log_prob.reshape(-1, 1)
            target = data.rewards + (1 - data.dones) * model.gamma * next_q
        current = model.critic(data.observations, data.actions)
        loss = 0.5 * sum(th.nn.functional.mse_loss(q, target) for q in current)
        model.critic.optimizer.zero_grad()
        loss.backward()
        model.critic.optimizer.step()
        polyak_update(model.critic.parameters(), model.critic_target.parameters(), model.tau)
        losses.append(float(loss.item()))
    model.policy.set_training_mode(False)
    return losses
