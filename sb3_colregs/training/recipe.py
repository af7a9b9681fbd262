"""The training recipe: one :class:`~sb3_colregs.training.config.TrainConfig` in, one run folder out.

:func:`train` trains TE-SAC (:class:`sb3_colregs.tesac.TESAC`, GAT + Transformer extractor) or the plain-SAC
baseline (an MLP on the flattened observation window) on a ColregsNav environment, with evaluation and checkpoint
callbacks and, optionally, the paper's curriculum and replay-buffer demonstrations. It builds everything (envs,
model) before the first step is trained, so a bad option fails without a half-trained run.

The run folder ``<log_folder>/<algo>/<env_id>_<n>/`` receives ``config.yml`` (the resolved configuration and the
package versions), ``monitor/`` (episode CSVs), ``progress.csv``, ``evaluations.npz`` and ``best_model.zip``
(EvalCallback), ``checkpoints/``, ``curriculum.jsonl`` (with the curriculum), the final ``<env_id>.zip`` and
``summary.json``. An exception or Ctrl-C during training saves ``interrupted.zip`` first, so finished work is
never lost.
"""

from __future__ import annotations

import json
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import yaml

from sb3_colregs.training.config import TrainConfig
from sb3_colregs.training.errors import SetupError
from sb3_colregs.training.hyperparams import ResolvedModel, load_hyperparams, resolve_model_kwargs
from sb3_colregs.training.run_folder import next_run_dir, versions
from sb3_colregs.training.vec_env import CURRICULUM_SEED_OFFSET, DEMO_SEED_OFFSET, EVAL_SEED_OFFSET, build_vec_env

__all__ = ["TrainResult", "resolve_model", "train"]


@dataclass(frozen=True)
class TrainResult:
    """What :func:`train` produced.

    :param run_dir: the run folder.
    :param model_path: the final model, ``<run_dir>/<env_id>.zip``.
    :param timesteps: env steps the model has been trained for.
    :param training_time_s: wall time of ``learn``, s.
    """

    run_dir: Path
    model_path: Path
    timesteps: int
    training_time_s: float


def resolve_model(config: TrainConfig) -> ResolvedModel:
    """The model a run of ``config`` builds: its hyperparameter file's entry, the preset and the overrides.

    :param config: the run's configuration.
    :return: the :class:`~sb3_colregs.training.hyperparams.ResolvedModel`.
    :raises ValueError: for an unknown preset or malformed ``policy_kwargs``.
    """
    return resolve_model_kwargs(
        config.algo,
        load_hyperparams(config.hyperparams_path, config.env_id),
        preset=config.preset,
        encoder=config.encoder,
        n_timesteps=config.n_timesteps,
        n_envs=config.n_envs,
        learning_starts=config.learning_starts,
        buffer_size=config.buffer_size,
        prioritized_replay=config.prioritized_replay,
        bc_alpha=config.bc_alpha,
        hyperparams_path=config.hyperparams_path,
    )


def train(config: TrainConfig, *, command: str | None = None) -> TrainResult:
    """Train one model as ``config`` says and write its run folder (module docstring).

    :param config: the run's configuration.
    :param command: the command line that started the run, recorded in ``config.yml`` (None for library calls).
    :return: the :class:`TrainResult`.
    :raises SetupError: when the preset, the hyperparameters, the env or the checkpoint cannot be used; raised
        before anything is trained.
    """
    import torch
    from stable_baselines3.common.callbacks import CallbackList
    from stable_baselines3.common.logger import configure

    from sb3_colregs.training.safe_save import atomic_save, sigterm_as_interrupt

    if config.threads:
        torch.set_num_threads(config.threads)
    try:
        resolved = resolve_model(config)
    except ValueError as exc:
        raise SetupError(str(exc)) from exc
    env_kwargs = _env_kwargs(config)
    try:
        run_dir = next_run_dir(config.log_folder / config.algo, config.env_id)
    except OSError as exc:
        raise SetupError(f"log folder {str(config.log_folder)!r}: cannot create the run folder: {exc}") from exc
    flatten = config.algo == "sac"
    to_close: list[Any] = []
    try:
        try:
            env = build_vec_env(config.env_id, resolved.n_envs, config.seed, env_kwargs, str(run_dir / "monitor"),
                                flatten, config.vec_env)
            to_close.append(env)
            eval_env = build_vec_env(config.env_id, 1, config.seed + EVAL_SEED_OFFSET, env_kwargs, None, flatten,
                                     "dummy")
            to_close.append(eval_env)
        except Exception as exc:
            raise SetupError(f"could not create {config.env_id} with {env_kwargs}: {exc}") from exc
        (run_dir / "monitor").mkdir(exist_ok=True)
        model = _build_model(config, resolved, env)
    except BaseException:
        _close(to_close)
        shutil.rmtree(run_dir, ignore_errors=True)  # created by this call: a run that never started leaves nothing
        raise
    try:
        model.set_logger(configure(str(run_dir), ["stdout", "csv"] if config.verbose else ["csv"]))
        start = time.perf_counter()
        # Everything from here on is work worth keeping: demonstrations, cloning and critic warm-up included.
        # Ctrl-C, SIGTERM or a crash saves the model reached so far, atomically, before the error goes on.
        with sigterm_as_interrupt():
            try:
                demo_stats = _seed_with_demonstrations(model, config, env_kwargs)
                record = _run_record(config, resolved, env_kwargs, demo_stats, command)
                (run_dir / "config.yml").write_text(yaml.safe_dump(record, sort_keys=False), encoding="utf-8")
                callbacks = _callbacks(config, run_dir, resolved.n_envs, eval_env, env_kwargs, to_close)
                # A loaded model restarts its step counter: learning_starts refills the (empty) replay buffer.
                model.learn(resolved.n_timesteps, callback=CallbackList(callbacks), progress_bar=config.progress)
            except BaseException:
                saved = atomic_save(model, run_dir / "interrupted.zip")
                print(f"training stopped; model saved to {saved}", file=sys.stderr)
                raise
        elapsed = time.perf_counter() - start
    finally:
        _close(to_close)
    final = atomic_save(model, run_dir / f"{config.env_id}.zip")
    summary = {"training_time_s": elapsed, "timesteps": int(model.num_timesteps), "model": str(final)}
    (run_dir / "summary.json").write_text(json.dumps(summary, indent=2), encoding="utf-8")
    return TrainResult(run_dir=run_dir, model_path=final, timesteps=int(model.num_timesteps),
                       training_time_s=elapsed)


def _env_kwargs(config: TrainConfig) -> dict[str, Any]:
    """``gymnasium.make`` kwargs: the config's, with the curriculum's first scenario unless one is given."""
    env_kwargs = dict(config.env_kwargs)
    if config.curriculum:
        from sb3_colregs.tesac.callbacks import PAPER_PHASES

        env_kwargs.setdefault("scenario", PAPER_PHASES[config.curriculum_start - 1].scenario)
    return env_kwargs


def _build_model(config: TrainConfig, resolved: ResolvedModel, env: Any) -> Any:
    """A new TESAC / SAC model, or the checkpoint ``config.load`` attached to ``env``."""
    from stable_baselines3 import SAC

    from sb3_colregs.tesac import TESAC

    algo_cls = TESAC if config.algo == "tesac" else SAC
    kwargs = resolved.model_kwargs
    if config.load is not None:
        try:
            # Architecture and hyperparameters come from the checkpoint; the replay buffer starts empty.
            return algo_cls.load(config.load, env=env, device=config.device, verbose=config.verbose,
                                 buffer_size=kwargs.get("buffer_size", 300_000))
        except Exception as exc:  # a truncated or corrupt zip fails deep inside SB3 (AssertionError, Unpickling...)
            raise SetupError(f"--load {str(config.load)!r}: not a readable {config.algo} checkpoint: "
                             f"{type(exc).__name__}: {exc}") from exc
    try:
        return algo_cls(resolved.policy, env, seed=config.seed, device=config.device, verbose=config.verbose,
                        **kwargs)
    except (TypeError, ValueError) as exc:
        raise SetupError(f"invalid hyperparameters for {config.algo}: {exc}") from exc
    except RuntimeError as exc:  # torch: an unknown or unavailable device
        raise SetupError(f"device {config.device!r}: {exc}") from exc


def _seed_with_demonstrations(model: Any, config: TrainConfig, env_kwargs: dict[str, Any]) -> dict[str, Any] | None:
    """Demonstrations into the replay buffer, then the optional behaviour cloning and critic warm-up.

    :return: the demonstration statistics recorded in ``config.yml`` (None without demonstrations).
    """
    if not config.demo_episodes:
        return None
    from sb3_colregs.tesac.demonstrations import pretrain_actor, pretrain_critic, seed_replay_buffer

    demo_env = gym.make(config.env_id, **env_kwargs).unwrapped
    try:
        stats = seed_replay_buffer(model, demo_env, config.demo_episodes, seed=config.seed + DEMO_SEED_OFFSET)
    finally:
        demo_env.close()
    if config.bc_steps:
        losses = pretrain_actor(model, config.bc_steps, batch_size=model.batch_size)
        stats.update(bc_steps=config.bc_steps, bc_loss_first=losses[0], bc_loss_last=float(np.mean(losses[-50:])))
    if config.critic_warmup:
        losses = pretrain_critic(model, config.critic_warmup, batch_size=model.batch_size)
        stats.update(critic_warmup=config.critic_warmup, critic_loss_last=float(np.mean(losses[-50:])))
    print(f"replay buffer seeded with {stats}")
    return stats


def _run_record(
    config: TrainConfig,
    resolved: ResolvedModel,
    env_kwargs: dict[str, Any],
    demo_stats: dict[str, Any] | None,
    command: str | None,
) -> dict[str, Any]:
    """The content of ``config.yml`` (only YAML-safe values: classes in the model kwargs become their repr)."""
    return {
        "command": command,
        "algo": config.algo,
        "env": config.env_id,
        "env_kwargs": env_kwargs,
        "preset": resolved.preset,
        "encoder": config.encoder,
        "seed": config.seed,
        "n_timesteps": resolved.n_timesteps,
        "n_envs": resolved.n_envs,
        "curriculum": config.curriculum,
        "curriculum_start": config.curriculum_start,
        "load": None if config.load is None else str(config.load),
        "demo_episodes": config.demo_episodes,
        "bc_steps": config.bc_steps,
        "critic_warmup": config.critic_warmup,
        "bc_alpha": config.bc_alpha,
        "demonstrations": demo_stats,
        "hyperparams_file": str(config.hyperparams_path),
        "model_kwargs": {k: (v if isinstance(v, (int, float, str, bool, type(None))) else repr(v))
                         for k, v in resolved.model_kwargs.items()},
        "versions": versions(),
    }


def _callbacks(
    config: TrainConfig,
    run_dir: Path,
    n_envs: int,
    eval_env: Any,
    env_kwargs: dict[str, Any],
    to_close: list[Any],
) -> list[Any]:
    """Checkpoint, evaluation and curriculum callbacks; frequencies are per env step, SB3 counts VecEnv steps."""
    from stable_baselines3.common.callbacks import EvalCallback

    from sb3_colregs.tesac.callbacks import PAPER_PHASES, CurriculumCallback
    from sb3_colregs.training.safe_save import AtomicCheckpointCallback, SaveBestModel

    callbacks: list[Any] = []
    if config.save_freq:
        callbacks.append(AtomicCheckpointCallback(max(config.save_freq // n_envs, 1), run_dir / "checkpoints",
                                                  name_prefix=config.algo))
    if config.eval_freq:
        # best_model.zip through SaveBestModel: EvalCallback's own save would overwrite it in place.
        callbacks.append(EvalCallback(eval_env, n_eval_episodes=config.eval_episodes,
                                      eval_freq=max(config.eval_freq // n_envs, 1), log_path=str(run_dir),
                                      callback_on_new_best=SaveBestModel(run_dir), deterministic=True,
                                      verbose=config.verbose))
    if config.curriculum:
        cur_eval = build_vec_env(config.env_id, 1, config.seed + CURRICULUM_SEED_OFFSET, env_kwargs, None,
                                 config.algo == "sac", "dummy")
        to_close.append(cur_eval)
        cur_freq = max((config.eval_freq or 10_000) // n_envs, 1)
        callbacks.append(CurriculumCallback(cur_eval, PAPER_PHASES[config.curriculum_start - 1:], eval_freq=cur_freq,
                                            n_eval_episodes=config.eval_episodes, log_path=run_dir,
                                            verbose=config.verbose))
    return callbacks


def _close(envs: list[Any]) -> None:
    for env in envs:
        env.close()
