"""Named configurations of the TE-SAC extractor, policy heads and SAC hyperparameters.

- ``"paper"``: Chen et al. (2025), Table 3 — GAT 2 layers with output 256; Transformer d_model 256,
  4 layers, FFN 1024, 8 heads (Table 3 prints "1024 heads", which cannot divide d_model = 256; we
  read it as the FFN size and use 8 heads); actor/critic MLP (256, 256); learning rate 3e-4,
  γ 0.99, replay buffer 1e6, τ 0.005, automatic entropy tuning from 0.2, batch 256, 5e6 steps,
  16 parallel envs. Table 3 does not give the GAT hidden size or heads: we use 256 and 8 (the
  widths of the rest of the network). Dropout 0 (none is listed; dropout in an RL critic adds
  target noise).
- ``"cpu"``: sized to train on 2 CPU cores in hours — GAT 2 layers of width 32 with 2 heads and no edge
  value term, Transformer d_model 32, 1 layer, FFN 64, 2 heads, rule embedding 8, ego embedding 16,
  features 64, MLP (64, 64), batch 64. Measured on the 2-core development machine (loaded, 1 torch
  thread): 29 SAC gradient steps/s, against 8.5 for a d_model-64/2-layer/batch-128 variant and 0.2 for
  ``"paper"``; at 2 env steps per gradient step (``hyperparams/tesac.yml``) 100k env steps take under
  an hour. The GAT over the B·k frame graphs of a batch is most of the extractor's time; the edge value
  term alone costs ~1/3 of it while the rule branch already hands each target's own-ship-relative edge
  features (DCPA, TCPA, ...) to the fusion layer, so it is dropped here.

Hyperparameters Table 3 does not list (``train_freq``, ``gradient_steps``, ``learning_starts``) are
left at SB3's defaults and are not part of the presets.
"""

from __future__ import annotations

import copy
from typing import Any

__all__ = ["PRESETS", "get_preset", "sac_kwargs"]

PRESETS: dict[str, dict[str, Any]] = {
    "paper": {
        "features_extractor_kwargs": {
            "features_dim": 256,
            "encoder": "transformer",
            "use_gnn": True,
            "gat_layers": 2,
            "gat_hidden": 256,
            "gat_heads": 8,
            "gat_out": 256,
            "d_model": 256,
            "n_layers": 4,
            "ffn": 1024,
            "n_heads": 8,
            "dropout": 0.0,
            "rule_dim": 64,
            "ego_dim": 64,
        },
        "net_arch": [256, 256],
        "sac_kwargs": {
            "learning_rate": 3e-4,
            "gamma": 0.99,
            "buffer_size": 1_000_000,
            "tau": 0.005,
            "ent_coef": "auto_0.2",
            "batch_size": 256,
        },
        "n_timesteps": 5_000_000,
        "n_envs": 16,
    },
    "cpu": {
        "features_extractor_kwargs": {
            "features_dim": 64,
            "encoder": "transformer",
            "use_gnn": True,
            "gat_layers": 2,
            "gat_hidden": 32,
            "gat_heads": 2,
            "gat_out": 32,
            "gat_edge_values": False,
            "d_model": 32,
            "n_layers": 1,
            "ffn": 64,
            "n_heads": 2,
            "dropout": 0.0,
            "rule_dim": 8,
            "ego_dim": 16,
        },
        "net_arch": [64, 64],
        "sac_kwargs": {
            "learning_rate": 3e-4,
            "gamma": 0.99,
            "buffer_size": 300_000,
            "tau": 0.005,
            "ent_coef": "auto_0.2",
            "batch_size": 64,
        },
        "n_timesteps": 150_000,
        "n_envs": 1,
    },
}


def get_preset(name: str) -> dict[str, Any]:
    """A deep copy of a preset (safe to modify).

    :param name: one of ``PRESETS`` (``"paper"``, ``"cpu"``).
    :return: dict with ``features_extractor_kwargs``, ``net_arch``, ``sac_kwargs``, ``n_timesteps``
        and ``n_envs``.
    :raises ValueError: for an unknown name.
    """
    if name not in PRESETS:
        raise ValueError(f"preset name must be one of {sorted(PRESETS)}, got {name!r}")
    return copy.deepcopy(PRESETS[name])


def sac_kwargs(name: str, *, shared_encoder: str | None = None, **overrides: Any) -> dict[str, Any]:
    """Keyword arguments for ``SAC("MultiInputPolicy", env, **sac_kwargs(name))`` (or TESAC).

    :param name: preset name.
    :param shared_encoder: None (default): separate extractors for actor and critic, each trained by its own
        loss. ``"actor"``: SB3's ``share_features_extractor=True`` (one extractor, trained by the actor loss only).
        ``"critic"``: one extractor trained by the critic loss only, the actor on detached features
        (:class:`~sb3_colregs.nn.policies.SharedEncoderPolicy`, SAC-AE/DrQ practice; sets
        ``policy_kwargs["shared_encoder"]``, which TESAC understands and SB3's own policies reject: use TESAC or
        ``SAC(SharedEncoderPolicy, ...)``). The shared layouts change what is learned and are options only.
    :param overrides: SAC kwargs that replace the preset's (e.g. ``buffer_size=10_000``).
    :return: the preset's SAC hyperparameters plus ``policy_kwargs`` naming :class:`TEFeaturesExtractor`.
    :raises ValueError: for an unknown ``shared_encoder``.
    """
    from sb3_colregs.nn.extractor import TEFeaturesExtractor
    from sb3_colregs.nn.policies import SHARED_ENCODER_MODES

    if shared_encoder is not None and shared_encoder not in SHARED_ENCODER_MODES:
        raise ValueError(f"shared_encoder must be None or one of {SHARED_ENCODER_MODES}, got {shared_encoder!r}")
    preset = get_preset(name)
    kwargs: dict[str, Any] = preset["sac_kwargs"]
    kwargs["policy_kwargs"] = {
        "features_extractor_class": TEFeaturesExtractor,
        "features_extractor_kwargs": preset["features_extractor_kwargs"],
        "net_arch": preset["net_arch"],
    }
    if shared_encoder == "actor":
        kwargs["policy_kwargs"]["share_features_extractor"] = True
    elif shared_encoder == "critic":
        kwargs["policy_kwargs"]["shared_encoder"] = "critic"
    kwargs.update(overrides)
    return kwargs
