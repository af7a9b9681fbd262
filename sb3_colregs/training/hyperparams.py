"""Where a model's keyword arguments come from: an rl-zoo3-style YAML entry, a preset, and explicit overrides.

Precedence, lowest first: the preset of :mod:`sb3_colregs.nn.presets` (TE-SAC only), the YAML entry for the env
id (``default`` when it has none), then the explicit arguments of :func:`resolve_model_kwargs` (the CLI flags).
The YAML keys ``n_timesteps``, ``n_envs``, ``policy`` and (TE-SAC) ``preset`` describe the run, not the model
arguments, and are returned apart from them.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

__all__ = [
    "ResolvedModel",
    "default_hyperparams_path",
    "load_hyperparams",
    "parse_policy_kwargs",
    "resolve_model_kwargs",
]

_REPO_HYPERPARAMS = Path(__file__).resolve().parent.parent.parent / "hyperparams"
_DEFAULT_POLICY = {"tesac": "MultiInputPolicy", "sac": "MlpPolicy"}


def default_hyperparams_path(algo: str) -> Path:
    """``hyperparams/<algo>.yml`` of the working directory if there is one, else the repository's.

    :param algo: ``"tesac"`` or ``"sac"``.
    :return: the path (it may not exist, e.g. for an installed package without the repository).
    """
    local = Path("hyperparams") / f"{algo}.yml"
    return local if local.is_file() else _REPO_HYPERPARAMS / f"{algo}.yml"


def load_hyperparams(path: str | Path, env_id: str) -> dict[str, Any]:
    """The entry for ``env_id`` (or ``default``) of an rl-zoo3-style YAML file.

    :param path: the YAML file (top-level keys: env ids and optionally ``default``).
    :param env_id: registered env id.
    :return: a copy of the entry.
    :raises ValueError: when the file is missing, malformed or has no entry for the env.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"file {path} does not exist")
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise ValueError(f"{path} is not valid YAML: {exc}") from exc
    if not isinstance(data, dict):
        raise ValueError(f"{path} must map env ids to hyperparameters")
    entry = data.get(env_id, data.get("default"))
    if not isinstance(entry, dict):
        raise ValueError(f"{path} has no entry for {env_id!r} (nor 'default'); has {sorted(data)}")
    return dict(entry)


def parse_policy_kwargs(value: Any, source: str) -> dict[str, Any]:
    """``policy_kwargs`` of a YAML entry as a dict.

    :param value: None, a mapping, or rl-zoo3's ``"dict(...)"`` string form.
    :param source: where the value comes from (for the error message).
    :return: a new dict (empty for None).
    :raises ValueError: for anything else.
    """
    if value is None:
        return {}
    if isinstance(value, dict):
        return dict(value)
    if isinstance(value, str):
        # rl-zoo3 stores policy_kwargs as a "dict(...)" string; only dict/list literals are allowed here.
        try:
            parsed = eval(value, {"__builtins__": {}, "dict": dict, "list": list})
        except Exception as exc:
            raise ValueError(f"{source}: policy_kwargs {value!r} is not a dict(...) expression: {exc}") from exc
        if isinstance(parsed, dict):
            return parsed
    raise ValueError(f"{source}: policy_kwargs must be a mapping or a 'dict(...)' string, got {value!r}")


@dataclass(frozen=True)
class ResolvedModel:
    """What :func:`resolve_model_kwargs` decided.

    :param policy: SB3 policy name (``policy`` of the YAML, else the algorithm's default).
    :param model_kwargs: keyword arguments of ``TESAC`` / ``SAC`` (besides policy, env, seed, device, verbose).
    :param n_timesteps: training budget.
    :param n_envs: number of parallel training envs.
    :param preset: name of the TE-SAC preset used (None for ``sac``).
    """

    policy: str
    model_kwargs: dict[str, Any]
    n_timesteps: int
    n_envs: int
    preset: str | None


def resolve_model_kwargs(
    algo: str,
    hyperparams: dict[str, Any],
    *,
    preset: str | None = None,
    encoder: str | None = None,
    n_timesteps: int | None = None,
    n_envs: int | None = None,
    learning_starts: int | None = None,
    buffer_size: int | None = None,
    prioritized_replay: bool = True,
    bc_alpha: float | None = None,
    hyperparams_path: str | Path = "hyperparams",
) -> ResolvedModel:
    """Model kwargs, budget and env count from a YAML entry, the preset and explicit overrides (module docstring).

    :param algo: ``"tesac"`` or ``"sac"``.
    :param hyperparams: the YAML entry (:func:`load_hyperparams`); not modified.
    :param preset: TE-SAC preset name; None uses the entry's ``preset``, else ``"cpu"``. Ignored for ``sac``.
    :param encoder: temporal encoder ablation of the extractor (``"nognn"`` keeps the Transformer and drops the
        GAT); None keeps the preset's. TE-SAC only.
    :param n_timesteps: training budget; None uses the entry's, else 100 000.
    :param n_envs: parallel envs; None uses the entry's, else 1.
    :param learning_starts: override of ``learning_starts``.
    :param buffer_size: override of ``buffer_size``.
    :param prioritized_replay: False forces uniform replay (the PER ablation). TE-SAC only.
    :param bc_alpha: TD3+BC-style actor regulariser α. TE-SAC only.
    :param hyperparams_path: where the entry came from (for error messages).
    :return: the :class:`ResolvedModel`.
    :raises ValueError: for an unknown algorithm or preset, or malformed ``policy_kwargs``.
    """
    if algo not in _DEFAULT_POLICY:
        raise ValueError(f"algo must be one of {tuple(_DEFAULT_POLICY)}, got {algo!r}")
    hp = copy.deepcopy(hyperparams)
    # An explicit value wins, but the key leaves the model kwargs either way.
    budget = int(n_timesteps or hp.pop("n_timesteps", 100_000))
    hp.pop("n_timesteps", None)
    envs = int(n_envs or hp.pop("n_envs", 1))
    hp.pop("n_envs", None)
    policy = hp.pop("policy", _DEFAULT_POLICY[algo])
    policy_kwargs = parse_policy_kwargs(hp.pop("policy_kwargs", None), str(hyperparams_path))
    preset_name: str | None = None
    if algo == "tesac":
        from sb3_colregs.nn.extractor import TEFeaturesExtractor
        from sb3_colregs.nn.presets import get_preset

        preset_name = preset or hp.pop("preset", "cpu")
        hp.pop("preset", None)
        base = get_preset(preset_name)  # its ValueError names the preset
        fe_kwargs = dict(base["features_extractor_kwargs"])
        fe_kwargs.update(policy_kwargs.pop("features_extractor_kwargs", {}))
        if encoder == "nognn":
            fe_kwargs["use_gnn"] = False
        elif encoder is not None:
            fe_kwargs["encoder"] = encoder
        model_kwargs: dict[str, Any] = dict(base["sac_kwargs"])
        model_kwargs.update(hp)
        model_kwargs["policy_kwargs"] = {
            "features_extractor_class": TEFeaturesExtractor,
            "features_extractor_kwargs": fe_kwargs,
            "net_arch": policy_kwargs.pop("net_arch", base["net_arch"]),
            **policy_kwargs,
        }
        if not prioritized_replay:
            model_kwargs["prioritized_replay"] = False
        if bc_alpha is not None:
            model_kwargs["bc_alpha"] = bc_alpha
    else:
        model_kwargs = hp
        model_kwargs["policy_kwargs"] = policy_kwargs
    if learning_starts is not None:
        model_kwargs["learning_starts"] = learning_starts
    if buffer_size is not None:
        model_kwargs["buffer_size"] = buffer_size
    return ResolvedModel(policy=policy, model_kwargs=model_kwargs, n_timesteps=budget, n_envs=envs,
                         preset=preset_name)
