"""The five network passes of a SAC gradient step, computed the way SB3 does or with fewer extractor passes.

SB3's ``SAC.train`` runs the features extractor five times per gradient step: actor on ``obs`` (with gradients),
actor on ``next_obs``, target critic on ``next_obs``, critic on ``obs`` (with gradients) and the critic on ``obs``
again after the critic's optimiser step (for the actor loss, with gradients through the critic's extractor that no
optimiser uses: the critic's ``zero_grad`` clears them before its next backward). :class:`SB3Passes` makes exactly
these calls; :class:`FramePasses` gives the same values with less work, for :class:`TEFeaturesExtractor`:

1. the weight-free part (masked nodes, O(N²) edge features, rule inputs; ~1/3 of a forward pass) is computed once
   for the k + 1 distinct frames of the ``(obs, next_obs)`` window pair (``next_obs`` is ``obs`` slid by one frame)
   and shared by every extractor and both windows, instead of 5 × k frames;
2. the actor's per-frame tokens of ``obs`` are reused for ``next_obs`` (same weights, k − 1 frames in common): one
   new frame instead of k;
3. the post-step critic pass for the actor loss runs under ``no_grad`` (its gradients reach no optimiser; the
   actor's gradient flows through the action input of the Q heads, not through the features);
4. with one shared extractor, tokens and features of ``obs`` are computed once per step and reused wherever the
   extractor's weights have not changed in between (SB3's ``share_features_extractor=True``: the critic step does
   not update it, so all three ``obs`` passes are one; :class:`~sb3_colregs.nn.policies.SharedEncoderPolicy`: actor
   and critic-loss passes are one, the post-step pass is recomputed with the updated weights).

Same order of random draws as SB3 (actor on ``obs``, then on ``next_obs``). The results equal SB3's up to float
rounding (trailing padding slots are trimmed over the k + 1 frames rather than per window, and matrix products run
on differently shaped batches); ``tests/test_tesac.py`` compares the trained parameters.
"""

from __future__ import annotations

import torch as th
from stable_baselines3.common.preprocessing import preprocess_obs
from stable_baselines3.common.type_aliases import TensorDict
from stable_baselines3.sac.policies import LOG_STD_MAX, LOG_STD_MIN, Actor, SACPolicy
from torch import nn

from sb3_colregs.nn.extractor import FrameInputs, TEFeaturesExtractor
from sb3_colregs.nn.policies import SharedEncoderPolicy

__all__ = ["FramePasses", "SB3Passes", "actor_from_features", "make_passes"]


def actor_from_features(actor: Actor, features: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
    """``actor.action_log_prob`` from already extracted features (the rest of SB3's ``get_action_dist_params``).

    :param actor: SB3 SAC actor.
    :param features: (B, features_dim) output of its features extractor.
    :return: squashed actions and their log-probabilities, as ``action_log_prob``.
    """
    latent_pi = actor.latent_pi(features)
    mean_actions = actor.mu(latent_pi)
    if actor.use_sde:
        return actor.action_dist.log_prob_from_params(mean_actions, actor.log_std, latent_sde=latent_pi)
    log_std = th.clamp(actor.log_std(latent_pi), LOG_STD_MIN, LOG_STD_MAX)  # type: ignore[operator]
    return actor.action_dist.log_prob_from_params(mean_actions, log_std)


def _q_values(q_networks: list[nn.Module], features: th.Tensor, actions: th.Tensor) -> tuple[th.Tensor, ...]:
    # ContinuousCritic.forward after its extract_features.
    q_input = th.cat([features, actions], dim=1)
    return tuple(q_net(q_input) for q_net in q_networks)


class SB3Passes:
    """The passes exactly as SB3's ``SAC.train`` makes them (the reference; any extractor).

    :param policy: the SAC policy.
    :param observations: sampled ``obs``.
    :param next_observations: sampled ``next_obs``.
    """

    def __init__(self, policy: SACPolicy, observations: TensorDict, next_observations: TensorDict) -> None:
        self.policy, self.obs, self.next_obs = policy, observations, next_observations

    def actor_obs(self) -> tuple[th.Tensor, th.Tensor]:
        """:return: actions and log-probs of the actor on ``obs`` (with gradients)."""
        return self.policy.actor.action_log_prob(self.obs)

    def actor_next(self) -> tuple[th.Tensor, th.Tensor]:
        """:return: actions and log-probs of the actor on ``next_obs`` (call under ``no_grad``)."""
        return self.policy.actor.action_log_prob(self.next_obs)

    def target_q(self, actions: th.Tensor) -> tuple[th.Tensor, ...]:
        """:param actions: next actions. :return: target critics' Q on ``next_obs`` (call under ``no_grad``)."""
        return self.policy.critic_target(self.next_obs, actions)

    def critic_q(self, actions: th.Tensor) -> tuple[th.Tensor, ...]:
        """:param actions: replayed actions. :return: critics' Q on ``obs`` for the critic loss."""
        return self.policy.critic(self.obs, actions)

    def critic_q_after_step(self, actions: th.Tensor) -> tuple[th.Tensor, ...]:
        """:param actions: the actor's actions on ``obs``. :return: critics' Q for the actor loss (after the
        critic's optimiser step)."""
        return self.policy.critic(self.obs, actions)


class FramePasses(SB3Passes):
    """The same passes with the frame inputs, frame tokens and features computed once where possible.

    Build through :func:`make_passes`, which checks the conditions. Each method must be called once per gradient
    step, in the order of SB3's ``train`` (actor_obs, actor_next, target_q, critic_q, critic_q_after_step).
    """

    def __init__(self, policy: SACPolicy, observations: TensorDict, next_observations: TensorDict) -> None:
        super().__init__(policy, observations, next_observations)
        actor, critic = policy.actor, policy.critic
        self.actor_ext: TEFeaturesExtractor = actor.features_extractor  # type: ignore[assignment]
        self.critic_ext: TEFeaturesExtractor = critic.features_extractor  # type: ignore[assignment]
        self.target_ext: TEFeaturesExtractor = policy.critic_target.features_extractor  # type: ignore[assignment]
        self.shared = self.actor_ext is self.critic_ext
        self.critic_trains_encoder = isinstance(policy, SharedEncoderPolicy)
        space = actor.observation_space
        obs = preprocess_obs(observations, space, normalize_images=actor.normalize_images)
        nxt = preprocess_obs(next_observations, space, normalize_images=actor.normalize_images)
        assert isinstance(obs, dict) and isinstance(nxt, dict)
        k = obs["nodes"].shape[1]
        # The k + 1 distinct frames: obs is frames 0..k-1, next_obs frames 1..k (make_passes checked the slide).
        union = {key: th.cat([obs[key], nxt[key][:, -1:]], dim=1) for key in obs}
        inputs: FrameInputs = self.actor_ext.prepare(union)
        self.obs_in, self.next_in, self.new_in = inputs.frames(slice(0, k)), inputs.frames(slice(1, k + 1)), \
            inputs.frames(slice(k, k + 1))
        # obs feeds up to three extractor passes, each of which would copy its (B, k, N, N, 8) edge slice to fold
        # batch and time: copy it once here.
        self.obs_in = self.obs_in._replace(edges=self.obs_in.edges.contiguous())
        self._tokens: th.Tensor | None = None
        self._features: th.Tensor | None = None

    def actor_obs(self) -> tuple[th.Tensor, th.Tensor]:
        """:return: actions and log-probs of the actor on ``obs`` (with gradients)."""
        self._tokens = self.actor_ext.frame_tokens(self.obs_in)
        self._features = self.actor_ext.encode_tokens(self._tokens)
        features = self._features.detach() if self.critic_trains_encoder else self._features
        return actor_from_features(self.policy.actor, features)

    def actor_next(self) -> tuple[th.Tensor, th.Tensor]:
        """:return: actions and log-probs of the actor on ``next_obs`` (call under ``no_grad``)."""
        assert self._tokens is not None, "actor_obs first"
        tokens = th.cat([self._tokens[:, 1:], self.actor_ext.frame_tokens(self.new_in)], dim=1)
        return actor_from_features(self.policy.actor, self.actor_ext.encode_tokens(tokens))

    def target_q(self, actions: th.Tensor) -> tuple[th.Tensor, ...]:
        """:param actions: next actions. :return: target critics' Q on ``next_obs`` (call under ``no_grad``)."""
        features = self.target_ext.encode_tokens(self.target_ext.frame_tokens(self.next_in))
        return _q_values(self.policy.critic_target.q_networks, features, actions)

    def critic_q(self, actions: th.Tensor) -> tuple[th.Tensor, ...]:
        """:param actions: replayed actions. :return: critics' Q on ``obs`` for the critic loss."""
        assert self._features is not None, "actor_obs first"
        if self.critic_trains_encoder:
            features = self._features  # same weights as the actor pass; the critic loss trains them
        elif self.shared:
            features = self._features.detach()  # SB3: the critic reads a shared extractor under no_grad
        else:
            features = self.critic_ext.encode_tokens(self.critic_ext.frame_tokens(self.obs_in))
        return _q_values(self.policy.critic.q_networks, features, actions)

    def critic_q_after_step(self, actions: th.Tensor) -> tuple[th.Tensor, ...]:
        """:param actions: the actor's actions on ``obs``. :return: critics' Q for the actor loss."""
        assert self._features is not None, "actor_obs first"
        if self.shared and not self.critic_trains_encoder:
            features = self._features.detach()  # the critic's step left the (actor-trained) extractor as it was
        else:
            with th.no_grad():  # new weights after the critic's step; no optimiser uses gradients through them
                features = self.critic_ext.encode_tokens(self.critic_ext.frame_tokens(self.obs_in))
        return _q_values(self.policy.critic.q_networks, features, actions)


def _has_dropout(module: nn.Module) -> bool:
    for m in module.modules():
        p = m.p if isinstance(m, nn.Dropout) else getattr(m, "dropout", 0.0)
        if isinstance(p, float) and p > 0.0 and m.training:
            return True
    return False


def make_passes(policy: SACPolicy, observations: TensorDict, next_observations: TensorDict) -> SB3Passes:
    """:class:`FramePasses` where they give SB3's values, else :class:`SB3Passes`.

    Conditions: all three extractors are :class:`TEFeaturesExtractor` without ``record_attention``, with the same
    padding-trim setting and no active dropout (shared tokens would share dropout masks and change the order of
    random draws); ``next_obs`` is ``obs`` slid by one frame (always so for the frame replay buffers).

    :param policy: the SAC policy.
    :param observations: sampled ``obs``.
    :param next_observations: sampled ``next_obs``.
    :return: the passes for one gradient step.
    """
    extractors = [policy.actor.features_extractor, policy.critic.features_extractor,
                  policy.critic_target.features_extractor]
    fast = all(isinstance(e, TEFeaturesExtractor) and not e.record_attention and not _has_dropout(e)
               for e in extractors)
    fast = fast and len({e._trim_padding for e in extractors}) == 1  # type: ignore[union-attr]
    fast = fast and isinstance(observations, dict) and all(
        th.equal(next_observations[key][:, :-1], observations[key][:, 1:]) for key in observations
    )
    cls = FramePasses if fast else SB3Passes
    return cls(policy, observations, next_observations)
