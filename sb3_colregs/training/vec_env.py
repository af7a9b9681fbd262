"""The environments of a training run: monitored (optionally flattened) envs in a DummyVecEnv or SubprocVecEnv.

A run draws every env from its own seed stream, ``seed + offset``, so that evaluation scenarios never repeat the
training episodes; the offsets are module constants because the weight study and the recipe must agree on them.
"""

from __future__ import annotations

import functools
import os
from typing import Any

import gymnasium as gym

__all__ = ["CURRICULUM_SEED_OFFSET", "DEMO_SEED_OFFSET", "EVAL_SEED_OFFSET", "build_vec_env", "make_env"]

#: Evaluation env seed = training seed + this.
EVAL_SEED_OFFSET = 1_000_000
#: Curriculum evaluation env seed = training seed + this.
CURRICULUM_SEED_OFFSET = 2_000_000
#: Seed of the first demonstration episode = training seed + this.
DEMO_SEED_OFFSET = 3_000_000


def make_env(
    env_id: str, rank: int, seed: int, env_kwargs: dict[str, Any], monitor_dir: str | None, flatten: bool
) -> gym.Env:
    """Create one (optionally flattened, monitored) env; module level so SubprocVecEnv workers can pickle it.

    :param env_id: registered env id.
    :param rank: index of the env in the VecEnv (used for the monitor file name).
    :param seed: seed of this env's first reset (``base seed + rank``).
    :param env_kwargs: kwargs for ``gymnasium.make``.
    :param monitor_dir: folder for Monitor CSVs, or None.
    :param flatten: wrap with ``FlattenObservation`` (plain-SAC baseline).
    :return: the Monitor-wrapped env, already reset once.
    """
    from stable_baselines3.common.monitor import Monitor

    env = gym.make(env_id, **env_kwargs)
    if flatten:
        env = gym.wrappers.FlattenObservation(env)
    filename = os.path.join(monitor_dir, str(rank)) if monitor_dir else None
    env = Monitor(env, filename=filename, info_keywords=("is_success",))
    env.reset(seed=seed)
    return env


def build_vec_env(
    env_id: str,
    n_envs: int,
    seed: int,
    env_kwargs: dict[str, Any],
    monitor_dir: str | None,
    flatten: bool,
    vec_env: str = "auto",
) -> Any:
    """A VecEnv of ``n_envs`` envs made by :func:`make_env`, env ``i`` seeded ``seed + i``.

    :param env_id: registered env id.
    :param n_envs: number of envs.
    :param seed: seed of env 0.
    :param env_kwargs: kwargs for ``gymnasium.make``.
    :param monitor_dir: folder for Monitor CSVs, or None.
    :param flatten: wrap each env with ``FlattenObservation`` (plain-SAC baseline).
    :param vec_env: ``"dummy"``, ``"subproc"`` or ``"auto"`` (SubprocVecEnv for more than one env).
    :return: the ``DummyVecEnv`` or ``SubprocVecEnv``.
    """
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    fns = [functools.partial(make_env, env_id, i, seed + i, env_kwargs, monitor_dir, flatten) for i in range(n_envs)]
    use_subproc = vec_env == "subproc" or (vec_env == "auto" and n_envs > 1)
    venv = SubprocVecEnv(fns) if use_subproc else DummyVecEnv(fns)
    venv.seed(seed)
    return venv
