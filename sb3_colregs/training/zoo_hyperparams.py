"""TE-SAC hyperparameters in rl-zoo3's Python-config form, built as the training recipe builds its model.

rl-zoo3 YAML files cannot name our features extractor class (it only turns the *policy* string into a class), so
rl-zoo3 gets TE-SAC's hyperparameters from a Python config whose ``hyperparams`` dict has one entry per env id
(``zoo_configs/tesac.py``, or the lazy attribute of ``sb3_colregs.zoo``). :func:`tesac_hyperparams` builds those
entries with :func:`~sb3_colregs.training.hyperparams.resolve_model_kwargs`, so rl-zoo3 and
:func:`sb3_colregs.training.train` train the same model.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import yaml

from sb3_colregs.training.hyperparams import default_hyperparams_path, load_hyperparams, resolve_model_kwargs

__all__ = ["PRESET_ENV_VAR", "tesac_hyperparams"]

#: Environment variable read by :func:`tesac_hyperparams` for the preset (set by ``sb3_colregs.zoo --preset``;
#: rl-zoo3 loads the config itself, so the launcher cannot pass it as an argument).
PRESET_ENV_VAR = "SB3_COLREGS_ZOO_PRESET"


def tesac_hyperparams(preset: str | None = None, yaml_path: str | Path | None = None) -> dict[str, dict[str, Any]]:
    """rl-zoo3 ``hyperparams`` for TE-SAC: one entry per env id of ``hyperparams/tesac.yml``.

    Each entry is what ``train(TrainConfig("tesac", env_id, preset=preset))`` would build: the preset's SAC
    values, overridden by the YAML entry, ``policy_kwargs`` naming :class:`TEFeaturesExtractor` with the
    preset's sizes, ``policy``, ``n_timesteps`` and ``n_envs``.

    :param preset: preset name (``"cpu"`` or ``"paper"``); None reads :data:`PRESET_ENV_VAR`, else ``"cpu"``.
    :param yaml_path: the rl-zoo3-style YAML; None uses :func:`default_hyperparams_path` ``("tesac")``.
    :return: ``{env_id: hyperparameters}`` (``default`` included), ready for rl-zoo3's ``--conf-file``.
    :raises ValueError: for an unknown preset or a bad YAML file.
    """
    from sb3_colregs.nn.presets import get_preset

    preset = preset or os.environ.get(PRESET_ENV_VAR) or "cpu"
    get_preset(preset)  # fail fast on a bad name, before any file is read
    path = Path(yaml_path) if yaml_path is not None else default_hyperparams_path("tesac")
    if not path.is_file():
        raise ValueError(f"TE-SAC hyperparameter file {path} does not exist")
    env_ids = [k for k in (yaml.safe_load(path.read_text(encoding="utf-8")) or {}) if isinstance(k, str)]
    out: dict[str, dict[str, Any]] = {}
    for env_id in env_ids:
        resolved = resolve_model_kwargs("tesac", load_hyperparams(path, env_id), preset=preset, hyperparams_path=path)
        out[env_id] = {"policy": resolved.policy, **resolved.model_kwargs, "n_timesteps": resolved.n_timesteps,
                       "n_envs": resolved.n_envs}
    return out
