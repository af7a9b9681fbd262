"""TESAC: SAC with prioritized replay over a frame-deduplicated window buffer (Chen et al. 2025, Sec. 3).

The "Transformer-Enhanced" part is the features extractor (``sb3_colregs.nn.TEFeaturesExtractor``), passed
through ``policy_kwargs``; this class adds what the extractor cannot: the paper's prioritized experience
replay with three priority levels, on top of :class:`~sb3_colregs.tesac.buffers.FrameReplayBuffer`.

Feature extractor sharing: SB3's SAC gives the actor and the critics separate extractors by default
(``share_features_extractor=False``), and so does TE-SAC by default. SB3's shared extractor
(``share_features_extractor=True``) is updated from the actor loss only (the critic optimiser excludes it), so the
GAT/Transformer would never learn from the TD error; the opt-in ``shared_encoder="critic"``
(:class:`~sb3_colregs.nn.policies.SharedEncoderPolicy`) is the other way round.

Cost of a gradient step: with prioritized replay, the extractor passes of SB3's update are computed with shared
frame inputs and tokens (:mod:`sb3_colregs.tesac.updates`; :attr:`TESAC.fast_updates`), same values up to float
rounding. The uniform ablation runs SB3's ``train()`` unchanged.

Checkpoints: a ``TESAC.save`` zip is an ordinary SAC zip plus a few attributes; it loads with
``stable_baselines3.SAC.load(path, buffer_size=1)`` (the saved ``replay_buffer_class`` is then built with
one slot, which is allowed) and predicts the same actions. The class paths
``sb3_colregs.tesac.TESAC`` / ``sb3_colregs.tesac.buffers.PrioritizedFrameReplayBuffer`` are stored in
checkpoints and must stay stable.
"""

from __future__ import annotations

from typing import Any, TypeVar

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3 import SAC
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback, Schedule
from stable_baselines3.common.utils import polyak_update
from stable_baselines3.sac.policies import MultiInputPolicy, SACPolicy

from sb3_colregs.nn.policies import SharedEncoderPolicy
from sb3_colregs.tesac.buffers import (
    DEFAULT_LEVEL_FLOORS,
    FrameReplayBuffer,
    PrioritizedFrameReplayBuffer,
    validate_per_params,
)
from sb3_colregs.tesac.updates import SB3Passes, make_passes

SelfTESAC = TypeVar("SelfTESAC", bound="TESAC")


#: Demonstrated actions clipped to ±1 (a saturated rudder) are pulled inside this bound before the inverse tanh,
#: which diverges at ±1; atanh(0.995) ≈ 3.0, a mean well into saturation. ``pretrain_actor`` uses it too.
DEMO_ACTION_BOUND = 0.995


def pre_tanh(actions: th.Tensor) -> th.Tensor:
    """Inverse of SAC's tanh squashing, ``atanh(clip(a, ±DEMO_ACTION_BOUND))``.

    :param actions: actions in [−1, 1].
    :return: the Gaussian-space values whose tanh are the (clipped) actions.
    """
    return th.atanh(actions.clamp(-DEMO_ACTION_BOUND, DEMO_ACTION_BOUND))


class TESAC(SAC):
    """Soft Actor-Critic with prioritized replay of windowed graph observations.

    All SAC parameters are accepted unchanged (see :class:`stable_baselines3.SAC`); the extra ones:

    :param prioritized_replay: True: :class:`PrioritizedFrameReplayBuffer` and the IS-weighted critic loss;
        False (ablation): uniform :class:`FrameReplayBuffer` and exactly SAC's ``train()``.
    :param per_alpha: priority exponent α in [0, 1] (Schaul et al. 2016 use 0.6 for proportional PER).
    :param per_beta0: initial IS exponent β0 in [0, 1], annealed linearly to 1 over the ``learn`` call.
    :param per_eps: ε > 0 added to |δ|.
    :param per_level_floors: priority floors for ``info["per_level"]`` 0, 1, 2, as multiples of the running
        mean TD priority (default ``(0, 2, 5)``).
    :param bc_alpha: None (default, plain SAC actor loss) or α > 0 of a TD3+BC-style actor regulariser towards the
        transitions in :attr:`demo_buffer` (filled by :func:`sb3_colregs.tesac.demonstrations.seed_replay_buffer`;
        TD3+BC uses 2.5). The squared error is measured on the actor's pre-tanh mean against
        :func:`pre_tanh` of the demonstrated actions, so it keeps pulling when the actor saturates. Not in the paper;
        an option for bootstrapping from demonstrations.

    ``replay_buffer_class`` may be a subclass of the buffer the flag selects; ``replay_buffer_kwargs`` are
    passed on (a ``seed`` for the buffer's generator defaults to ``seed``).

    Shared encoder (an option; changes what is learned): with ``policy_kwargs["shared_encoder"] = "critic"``
    (``sac_kwargs(preset, shared_encoder="critic")``) the policy ``"MultiInputPolicy"`` becomes
    :class:`~sb3_colregs.nn.policies.SharedEncoderPolicy`: one extractor trained by the critic loss, the actor on
    detached features. ``policy_kwargs["share_features_extractor"] = True`` is SB3's actor-trained sharing.
    """

    #: With prioritized replay, compute the extractor passes of a gradient step with shared frame inputs and
    #: tokens (:mod:`sb3_colregs.tesac.updates`; same values as SB3's passes up to float rounding). False: SB3's
    #: calls (the reference the tests compare against).
    fast_updates: bool = True

    def __init__(
        self,
        policy: str | type[SACPolicy] = "MultiInputPolicy",
        env: GymEnv | str | None = None,
        learning_rate: float | Schedule = 3e-4,
        buffer_size: int = 1_000_000,
        learning_starts: int = 100,
        batch_size: int = 256,
        tau: float = 0.005,
        gamma: float = 0.99,
        train_freq: int | tuple[int, str] = 1,
        gradient_steps: int = 1,
        action_noise: ActionNoise | None = None,
        replay_buffer_class: type[ReplayBuffer] | None = None,
        replay_buffer_kwargs: dict[str, Any] | None = None,
        optimize_memory_usage: bool = False,
        ent_coef: str | float = "auto",
        target_update_interval: int = 1,
        target_entropy: str | float = "auto",
        use_sde: bool = False,
        sde_sample_freq: int = -1,
        use_sde_at_warmup: bool = False,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        prioritized_replay: bool = True,
        per_alpha: float = 0.6,
        per_beta0: float = 0.4,
        per_eps: float = 1e-6,
        per_level_floors: tuple[float, float, float] = DEFAULT_LEVEL_FLOORS,
        bc_alpha: float | None = None,
        _init_setup_model: bool = True,
    ) -> None:
        if bc_alpha is not None and not (isinstance(bc_alpha, (int, float)) and np.isfinite(bc_alpha) and bc_alpha > 0):
            raise ValueError(f"bc_alpha must be None or a finite number > 0, got {bc_alpha!r}")
        if bc_alpha is not None and not prioritized_replay:
            raise ValueError("bc_alpha needs prioritized_replay=True (the uniform ablation is exactly SAC.train)")
        self.bc_alpha = None if bc_alpha is None else float(bc_alpha)
        self.demo_buffer: FrameReplayBuffer | None = None
        if not isinstance(prioritized_replay, bool):
            raise ValueError(f"prioritized_replay must be a bool, got {prioritized_replay!r}")
        validate_per_params(per_alpha, per_beta0, per_eps, per_level_floors, prefix="per_")
        if optimize_memory_usage:
            raise ValueError("optimize_memory_usage must be False: TESAC's frame buffer already stores each frame once")
        self.prioritized_replay = prioritized_replay
        self.per_alpha = float(per_alpha)
        self.per_beta0 = float(per_beta0)
        self.per_eps = float(per_eps)
        self.per_level_floors = tuple(float(f) for f in per_level_floors)
        base = PrioritizedFrameReplayBuffer if prioritized_replay else FrameReplayBuffer
        if replay_buffer_class is None:
            replay_buffer_class = base
        elif not (
            isinstance(replay_buffer_class, type)
            and issubclass(replay_buffer_class, base)
            and (prioritized_replay or not issubclass(replay_buffer_class, PrioritizedFrameReplayBuffer))
        ):
            raise ValueError(
                f"replay_buffer_class must be a subclass of {base.__name__} with "
                f"prioritized_replay={prioritized_replay} (and not a prioritized buffer when False), "
                f"got {replay_buffer_class!r}"
            )
        kwargs = {"seed": seed}
        if prioritized_replay:
            kwargs.update(alpha=self.per_alpha, beta=self.per_beta0, eps=self.per_eps,
                          level_floors=self.per_level_floors)
        kwargs.update(replay_buffer_kwargs or {})
        if (policy_kwargs or {}).get("shared_encoder") is not None:
            if policy in ("MultiInputPolicy", MultiInputPolicy):
                policy = SharedEncoderPolicy
            elif not (isinstance(policy, type) and issubclass(policy, SharedEncoderPolicy)):
                raise ValueError(f"policy_kwargs['shared_encoder'] needs policy 'MultiInputPolicy', got {policy!r}")
        super().__init__(
            policy,
            env,  # type: ignore[arg-type]
            learning_rate=learning_rate,
            buffer_size=buffer_size,
            learning_starts=learning_starts,
            batch_size=batch_size,
            tau=tau,
            gamma=gamma,
            train_freq=train_freq,
            gradient_steps=gradient_steps,
            action_noise=action_noise,
            replay_buffer_class=replay_buffer_class,
            replay_buffer_kwargs=kwargs,
            optimize_memory_usage=False,
            ent_coef=ent_coef,
            target_update_interval=target_update_interval,
            target_entropy=target_entropy,
            use_sde=use_sde,
            sde_sample_freq=sde_sample_freq,
            use_sde_at_warmup=use_sde_at_warmup,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            policy_kwargs=policy_kwargs,
            verbose=verbose,
            seed=seed,
            device=device,
            _init_setup_model=_init_setup_model,
        )

    @classmethod
    def load(cls, path: Any, env: GymEnv | None = None, device: th.device | str = "auto", **kwargs: Any) -> TESAC:
        """``SAC.load`` plus a check that the checkpoint is a TE-SAC one.

        A plain SAC trained behind ``FlattenObservation`` loads into this class without complaint and would then
        be evaluated under the wrong name, so a checkpoint whose observation space is not the windowed ``Dict``
        is refused with what it is instead.

        :raises ValueError: the checkpoint was not trained on the Dict observation.
        """
        model = super().load(path, env=env, device=device, **kwargs)
        if not isinstance(model.observation_space, spaces.Dict):
            extractor = type(getattr(model.policy.actor, "features_extractor", None)).__name__
            raise ValueError(
                f"{path}: not a TE-SAC checkpoint: its observation space is {model.observation_space} (features "
                f"extractor {extractor}), e.g. a plain SAC on the flattened window; load it with "
                "stable_baselines3.SAC.load (evaluate: --controller sac)"
            )
        return model

    @property
    def per_beta(self) -> float:
        """:return: the current IS exponent, ``β0 + (1 − β0) · (1 − progress_remaining)``."""
        return self.per_beta0 + (1.0 - self.per_beta0) * (1.0 - float(self._current_progress_remaining))

    def _excluded_save_params(self) -> list[str]:
        # The demonstration copy is training-time data like the replay buffer (saved separately if at all).
        return [*super()._excluded_save_params(), "demo_buffer"]

    def train(self, gradient_steps: int, batch_size: int = 64) -> None:
        """SAC's update; with PER the critic loss is IS-weighted and priorities follow the TD errors.

        The TD error of a transition is the mean over the two critics of ``|Q_i(s, a) − y|``.

        :param gradient_steps: number of gradient steps.
        :param batch_size: minibatch size.
        """
        if not self.prioritized_replay:
            super().train(gradient_steps, batch_size)
            return
        buffer = self.replay_buffer
        if not isinstance(buffer, PrioritizedFrameReplayBuffer):
            raise TypeError(f"prioritized_replay=True needs a PrioritizedFrameReplayBuffer, got {type(buffer)}")
        buffer.beta = min(1.0, max(0.0, self.per_beta))
        self.policy.set_training_mode(True)
        optimizers = [self.actor.optimizer, self.critic.optimizer]
        if self.ent_coef_optimizer is not None:
            optimizers += [self.ent_coef_optimizer]
        self._update_learning_rate(optimizers)

        ent_coef_losses, ent_coefs, actor_losses, critic_losses, td_means = [], [], [], [], []
        bc_losses: list[float] = []
        for gradient_step in range(gradient_steps):
            replay_data = buffer.sample(batch_size, env=self._vec_normalize_env)
            assert replay_data.weights is not None and replay_data.indices is not None
            discounts = replay_data.discounts if replay_data.discounts is not None else self.gamma
            if self.use_sde:
                self.actor.reset_noise()
            passes = (make_passes if self.fast_updates else SB3Passes)(
                self.policy, replay_data.observations, replay_data.next_observations
            )
            actions_pi, log_prob = passes.actor_obs()
            log_prob = log_prob.reshape(-1, 1)

            ent_coef_loss = None
            if self.ent_coef_optimizer is not None and self.log_ent_coef is not None:
                ent_coef = th.exp(self.log_ent_coef.detach())
                assert isinstance(self.target_entropy, float)
                ent_coef_loss = -(self.log_ent_coef * (log_prob + self.target_entropy).detach()).mean()
                ent_coef_losses.append(ent_coef_loss.item())
            else:
                ent_coef = self.ent_coef_tensor
            ent_coefs.append(ent_coef.item())
            if ent_coef_loss is not None and self.ent_coef_optimizer is not None:
                self.ent_coef_optimizer.zero_grad()
                ent_coef_loss.backward()
                self.ent_coef_optimizer.step()

            with th.no_grad():
                next_actions, next_log_prob = passes.actor_next()
                next_q_values = th.cat(passes.target_q(next_actions), dim=1)
                next_q_values, _ = th.min(next_q_values, dim=1, keepdim=True)
                next_q_values = next_q_values - ent_coef * next_log_prob.reshape(-1, 1)
                target_q_values = replay_data.rewards + (1 - replay_data.dones) * discounts * next_q_values

            current_q_values = passes.critic_q(replay_data.actions)
            weights = replay_data.weights
            # IS-weighted version of SAC's 0.5 * sum_i mse(Q_i, y) (Schaul et al. 2016, Alg. 1).
            critic_loss = 0.5 * sum(
                (weights * (current_q - target_q_values) ** 2).mean() for current_q in current_q_values
            )
            assert isinstance(critic_loss, th.Tensor)
            critic_losses.append(critic_loss.item())
            self.critic.optimizer.zero_grad()
            critic_loss.backward()
            self.critic.optimizer.step()

            with th.no_grad():
                td_errors = th.stack([(q - target_q_values).abs() for q in current_q_values]).mean(dim=0)
            td = td_errors.reshape(-1).cpu().numpy()
            buffer.update_priorities(replay_data.indices, td)
            td_means.append(float(td.mean()))

            q_values_pi = th.cat(passes.critic_q_after_step(actions_pi), dim=1)
            min_qf_pi, _ = th.min(q_values_pi, dim=1, keepdim=True)
            actor_loss = (ent_coef * log_prob - min_qf_pi).mean()
            if self.bc_alpha is not None and self.demo_buffer is not None:
                # TD3+BC-style regulariser (Fujimoto & Gu 2021): the SAC term scaled by α/mean|Q| plus the squared
                # error to demonstrated actions, so the actor improves on the demonstrations without leaving them.
                # The error is taken before the tanh squashing: after it, its gradient vanishes once the actor
                # saturates (1 − tanh² → 0), which is exactly where SAC drove the rudder
                # (docs/results.md "Training TE-SAC on the 2-core machine", run 6).
                demo = self.demo_buffer.sample(batch_size, env=self._vec_normalize_env)
                demo_mean, _, _ = self.actor.get_action_dist_params(demo.observations)
                bc_loss = th.nn.functional.mse_loss(demo_mean, pre_tanh(demo.actions))
                actor_loss = self.bc_alpha / min_qf_pi.abs().mean().detach().clamp(min=1e-6) * actor_loss + bc_loss
                bc_losses.append(bc_loss.item())
            actor_losses.append(actor_loss.item())
            self.actor.optimizer.zero_grad()
            actor_loss.backward()
            self.actor.optimizer.step()

            if gradient_step % self.target_update_interval == 0:
                polyak_update(self.critic.parameters(), self.critic_target.parameters(), self.tau)
                polyak_update(self.batch_norm_stats, self.batch_norm_stats_target, 1.0)

        self._n_updates += gradient_steps
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/ent_coef", np.mean(ent_coefs))
        self.logger.record("train/actor_loss", np.mean(actor_losses))
        self.logger.record("train/critic_loss", np.mean(critic_losses))
        self.logger.record("train/per_beta", buffer.beta)
        self.logger.record("train/per_td_error", np.mean(td_means))
        if len(ent_coef_losses) > 0:
            self.logger.record("train/ent_coef_loss", np.mean(ent_coef_losses))
        if bc_losses:
            self.logger.record("train/bc_loss", np.mean(bc_losses))

    def learn(
        self: SelfTESAC,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 4,
        tb_log_name: str = "TESAC",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfTESAC:
        """Same as :meth:`stable_baselines3.SAC.learn` (only the default log name differs)."""
        return super().learn(
            total_timesteps=total_timesteps,
            callback=callback,
            log_interval=log_interval,
            tb_log_name=tb_log_name,
            reset_num_timesteps=reset_num_timesteps,
            progress_bar=progress_bar,
        )
