"""SAC policy with one features extractor shared by actor and critic and trained by the critic loss only.

SB3's SAC offers two layouts: separate extractors for actor and critic (``share_features_extractor=False``, the
default, and what TE-SAC uses) or one shared extractor (``share_features_extractor=True``) that SB3 trains from the
*actor* loss only (its critic optimiser excludes the extractor and the critic reads it under ``no_grad``), so the
GAT/Transformer would never learn from the TD error. :class:`SharedEncoderPolicy` is the other way round, the
practice of SAC-AE (Yarats et al. 2021, "Improving sample efficiency in model-free RL from images") and DrQ
(Kostrikov et al. 2021): one encoder in the critic's optimiser, the actor reading its features *detached*, so the
encoder learns from the TD error only. Why bother: one extractor instead of two halves the extractor passes of a
gradient step (``TESAC.train`` computes its frame tokens once for actor and critic).

It is an option, not the default (it changes what is learned). Select it with
``sb3_colregs.nn.sac_kwargs(preset, shared_encoder="critic")`` and TESAC (which then picks this class for
``"MultiInputPolicy"``), or pass the class itself as SAC's ``policy``. A checkpoint stores this class by its import
path and loads with plain ``stable_baselines3.SAC.load``.
"""

from __future__ import annotations

from typing import Any

import torch as th
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from stable_baselines3.sac.policies import Actor, MultiInputPolicy

__all__ = ["SHARED_ENCODER_MODES", "DetachedFeaturesActor", "SharedEncoderPolicy"]

#: Values of ``sac_kwargs(..., shared_encoder=)``: "actor" = SB3's ``share_features_extractor=True``,
#: "critic" = :class:`SharedEncoderPolicy`.
SHARED_ENCODER_MODES: tuple[str, ...] = ("actor", "critic")


class DetachedFeaturesActor(Actor):
    """SAC actor whose loss does not reach its features extractor (the features are detached)."""

    def extract_features(  # type: ignore[override]
        self, obs: PyTorchObs, features_extractor: BaseFeaturesExtractor
    ) -> th.Tensor:
        """:param obs: observation. :param features_extractor: the (shared) extractor.
        :return: its features, detached from the graph."""
        return BasePolicy.extract_features(self, obs, features_extractor).detach()


class SharedEncoderPolicy(MultiInputPolicy):
    """``MultiInputPolicy`` with one extractor for actor and critic, trained by the critic loss.

    - ``actor.features_extractor is critic.features_extractor``; the critic target has its own copy, Polyak-averaged
      with the rest of the critic;
    - the critic's optimiser holds the extractor, the actor's does not; the actor sees detached features
      (:class:`DetachedFeaturesActor`), so the actor loss gives the extractor no gradient. Under plain
      ``SAC.train`` this holds too (the critic's ``zero_grad`` also clears whatever the actor-loss pass through
      the critic left on the extractor, before the critic's own backward).

    Other parameters as :class:`stable_baselines3.sac.policies.MultiInputPolicy`.

    :param shared_encoder: must be ``"critic"`` (the key ``sac_kwargs(..., shared_encoder="critic")`` sets; SB3's
        own policies reject it, so the option cannot silently fall back to SB3's actor-trained sharing).
    :param share_features_extractor: must stay False (SB3's flag; True would be the actor-trained layout).
    """

    def __init__(self, *args: Any, shared_encoder: str = "critic", **kwargs: Any) -> None:
        if shared_encoder != "critic":
            raise ValueError(f"SharedEncoderPolicy needs shared_encoder='critic', got {shared_encoder!r}")
        if kwargs.get("share_features_extractor", False):
            raise ValueError(
                "SharedEncoderPolicy shares its extractor through the critic; do not also pass "
                "share_features_extractor=True (that is SB3's actor-trained sharing)"
            )
        super().__init__(*args, **kwargs)

    def make_actor(self, features_extractor: BaseFeaturesExtractor | None = None) -> Actor:
        """:param features_extractor: extractor to use (None: a new one). :return: a :class:`DetachedFeaturesActor`."""
        actor_kwargs = self._update_features_extractor(self.actor_kwargs, features_extractor)
        return DetachedFeaturesActor(**actor_kwargs).to(self.device)

    def _build(self, lr_schedule: Schedule) -> None:
        self.actor = self.make_actor()
        actor_parameters = [
            p for name, p in self.actor.named_parameters() if not name.startswith("features_extractor.")
        ]
        self.actor.optimizer = self.optimizer_class(
            actor_parameters, lr=lr_schedule(1), **self.optimizer_kwargs  # type: ignore[call-arg]
        )
        # critic_kwargs carry share_features_extractor=False, so the critic computes its features with gradients.
        self.critic = self.make_critic(features_extractor=self.actor.features_extractor)
        self.critic.optimizer = self.optimizer_class(
            self.critic.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs  # type: ignore[call-arg]
        )
        self.critic_target = self.make_critic(features_extractor=None)
        self.critic_target.load_state_dict(self.critic.state_dict())
        self.critic_target.set_training_mode(False)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data["shared_encoder"] = "critic"
        return data
