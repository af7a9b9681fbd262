"""The training library behind ``python -m sb3_colregs.train``, ``.tune`` and ``.zoo``, with typed signatures.

* :class:`TrainConfig` (:mod:`.config`): the options of one training run, validated when built;
* :func:`resolve_model_kwargs` (:mod:`.hyperparams`): model kwargs from an rl-zoo3-style YAML entry, a preset of
  :mod:`sb3_colregs.nn.presets` and overrides; :func:`load_hyperparams`, :func:`default_hyperparams_path`;
* :func:`build_vec_env` (:mod:`.vec_env`): the monitored, seeded envs of a run;
* :func:`train` (:mod:`.recipe`): the training recipe, one :class:`TrainConfig` in, one run folder out;
* resuming (:mod:`.resume`): the resume bundles written with ``TrainConfig.save_replay_buffer``,
  :func:`resume_config` (the configuration that continues a run) and :func:`find_resume_point`;
* :func:`tesac_hyperparams` (:mod:`.zoo_hyperparams`): the same model in rl-zoo3's Python-config form;
* the reward-weight study: :class:`TuneConfig`, :func:`aggregate_episodes` and the objective
  (:mod:`.weights_study`), :func:`run_study` (:mod:`.optuna_study`).

Importing this package imports neither torch nor Stable-Baselines3; the functions that need them import them.
The command-line modules (``sb3_colregs.train``, ``.tune``, ``.zoo``, ...) sit above this package: nothing here
imports them.
"""

from sb3_colregs.training.config import (
    ALGOS,
    DEMO_CONTROLLERS,
    ENCODERS,
    RESUME_FREE_FIELDS,
    VEC_ENVS,
    TrainConfig,
    TrainConfigError,
)
from sb3_colregs.training.errors import SetupError
from sb3_colregs.training.hyperparams import (
    ResolvedModel,
    default_hyperparams_path,
    load_hyperparams,
    parse_policy_kwargs,
    resolve_model_kwargs,
)
from sb3_colregs.training.optuna_study import run_study, write_results
from sb3_colregs.training.recipe import TrainResult, resolve_model, train
from sb3_colregs.training.resume import ResumePoint, find_resume_point, resume_config
from sb3_colregs.training.vec_env import EVAL_SEED_OFFSET, build_vec_env, make_env
from sb3_colregs.training.weights_study import (
    DEFAULT_GRID,
    OBJECTIVE_FORMULA,
    SEARCH_RANGES,
    TuneConfig,
    aggregate_episodes,
    objective_value,
    train_and_evaluate,
)
from sb3_colregs.training.zoo_hyperparams import PRESET_ENV_VAR, tesac_hyperparams

__all__ = [
    "ALGOS",
    "DEFAULT_GRID",
    "DEMO_CONTROLLERS",
    "ENCODERS",
    "EVAL_SEED_OFFSET",
    "OBJECTIVE_FORMULA",
    "PRESET_ENV_VAR",
    "RESUME_FREE_FIELDS",
    "SEARCH_RANGES",
    "VEC_ENVS",
    "ResolvedModel",
    "ResumePoint",
    "SetupError",
    "TrainConfig",
    "TrainConfigError",
    "TrainResult",
    "TuneConfig",
    "aggregate_episodes",
    "build_vec_env",
    "default_hyperparams_path",
    "find_resume_point",
    "load_hyperparams",
    "make_env",
    "objective_value",
    "parse_policy_kwargs",
    "resolve_model",
    "resolve_model_kwargs",
    "resume_config",
    "run_study",
    "tesac_hyperparams",
    "train",
    "train_and_evaluate",
    "write_results",
]
