"""The training recipe: one :class:`~sb3_colregs.training.config.TrainConfig` in, one run folder out.

:func:`train` trains TE-SAC (:class:`sb3_colregs.tesac.TESAC`, GAT + Transformer extractor) or the plain-SAC
baseline (an MLP on the flattened observation window) on a ColregsNav environment, with evaluation and checkpoint
callbacks and, optionally, the paper's curriculum and replay-buffer demonstrations. It builds everything (envs,
model) before the first step is trained, so a bad option fails without a half-trained run.

The run folder ``<log_folder>/<algo>/<env_id>_<n>/`` receives ``config.yml`` (the resolved configuration and the
package versions), ``monitor/`` (episode CSVs), ``progress.csv``, ``evaluations.npz`` and ``best_model.zip``
(EvalCallback), ``checkpoints/``, ``curriculum.jsonl`` (with the curriculum), the final ``<env_id>.zip`` and
``summary.json``. An exception, Ctrl-C or SIGTERM during training saves ``interrupted.zip`` first, so finished work
is never lost; during ``learn`` the first Ctrl-C or SIGTERM stops at the end of the current rollout
(:class:`~sb3_colregs.training.safe_save.InterruptGuard`), a second one at once.

With ``save_replay_buffer`` every checkpoint, ``interrupted.zip`` (after a stop at a rollout start) and the final
zip get a resume bundle ``<name>.resume`` next to them; ``resume`` continues a run from one
(:mod:`sb3_colregs.training.resume`): same step counter, schedules, replay buffer, curriculum phase and env
episodes, ``learn`` for the remaining steps only, into a new run folder whose ``config.yml`` and ``summary.json``
say ``resumed_from``. Demonstrations, cloning and warm-up are part of the first run and are not repeated.
"""

from __future__ import annotations

import json
import shutil
import sys
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from sb3_colregs.training.config import TrainConfig
from sb3_colregs.training.errors import SetupError
from sb3_colregs.training.hyperparams import ResolvedModel, load_hyperparams, resolve_model_kwargs
from sb3_colregs.training.resume import (
    BundleWriter,
    ResumePoint,
    config_differences,
    config_record,
    find_resume_point,
    load_state,
    restore_run_state,
)
from sb3_colregs.training.run_folder import next_run_dir, versions
from sb3_colregs.training.vec_env import (
    CURRICULUM_SEED_OFFSET,
    DEMO_SEED_OFFSET,
    EVAL_SEED_OFFSET,
    build_demo_vec_env,
    build_vec_env,
    make_demo_env,
)

__all__ = ["TrainResult", "resolve_model", "train"]


@dataclass(frozen=True)
class TrainResult:
    """What :func:`train` produced.

    :param run_dir: the run folder.
    :param model_path: the final model, ``<run_dir>/<env_id>.zip``.
    :param timesteps: env steps the model has been trained for.
    :param training_time_s: wall time of ``learn``, s.
    :param resumed_from: the resume bundle the run continued, None for a run from scratch or ``load``.
    """

    run_dir: Path
    model_path: Path
    timesteps: int
    training_time_s: float
    resumed_from: Path | None = None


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
    :raises SetupError: when the preset, the hyperparameters, the env, the checkpoint or the resume bundle cannot
        be used (or the bundle's run was configured differently); raised before anything is trained.
    """
    import torch
    from stable_baselines3.common.callbacks import CallbackList
    from stable_baselines3.common.logger import configure

    from sb3_colregs.training.safe_save import InterruptGuard, atomic_save

    if config.threads:
        torch.set_num_threads(config.threads)
    try:
        resolved = resolve_model(config)
    except ValueError as exc:
        raise SetupError(str(exc)) from exc
    point = None
    if config.resume is not None:
        point = find_resume_point(config.resume)
        _check_resume(config, resolved, point)
    env_kwargs = _env_kwargs(config)
    try:
        run_dir = next_run_dir(config.log_folder / config.algo, config.env_id)
    except OSError as exc:
        raise SetupError(f"log folder {str(config.log_folder)!r}: cannot create the run folder: {exc}") from exc
    flatten = config.algo == "sac"
    to_close: list[Any] = []
    writer = None
    try:
        try:
            # Resumable envs record their episodes (for a bundle) and can replay one (for a resume); their
            # SubprocVecEnv workers leave Ctrl-C to this process, which stops at a consistent point.
            env = build_vec_env(config.env_id, resolved.n_envs, config.seed, env_kwargs, str(run_dir / "monitor"),
                                flatten, config.vec_env, resumable=True, obs_noise=_obs_noise(config))
            to_close.append(env)
            eval_env = build_vec_env(config.env_id, 1, config.seed + EVAL_SEED_OFFSET, env_kwargs, None, flatten,
                                     "dummy", resumable=True)
            to_close.append(eval_env)
        except Exception as exc:
            raise SetupError(f"could not create {config.env_id} with {env_kwargs}: {exc}") from exc
        (run_dir / "monitor").mkdir(exist_ok=True)
        model = _build_model(config, resolved, env, point)
        _record_action_interface(model, env_kwargs, config.load is not None or point is not None)
        if config.save_replay_buffer:
            writer = BundleWriter(config_record(config, resolved.n_timesteps, resolved.n_envs), run_dir, {}, {},
                                  resumed_from=None if point is None else point.bundle)
        callbacks = _callbacks(config, run_dir, resolved.n_envs, eval_env, env_kwargs, to_close,
                               on_save=None if writer is None else writer.write)
        named = _stateful(callbacks)
        run_envs = {"train": env, **{role: cb.eval_env for role, cb in named.items()}}
        if writer is not None:
            writer.envs.update(run_envs)
            writer.callbacks.update(named)
        if point is not None:
            # Last before training: the random states it sets must not be drawn from by anything built after.
            restore_run_state(model, load_state(point), point, run_envs, named, callbacks)
    except BaseException:
        _close(to_close)
        shutil.rmtree(run_dir, ignore_errors=True)  # created by this call: a run that never started leaves nothing
        raise
    try:
        model.set_logger(configure(str(run_dir), ["stdout", "csv"] if config.verbose else ["csv"]))
        start = time.perf_counter()
        # Everything from here on is work worth keeping: demonstrations, cloning and critic warm-up included.
        # Ctrl-C, SIGTERM or a crash saves the model reached so far, atomically, before the error goes on.
        with InterruptGuard() as guard:
            try:
                # A resumed run's buffer already holds its demonstrations, and cloning and warm-up are done.
                demo_stats = None if point is not None else _seed_with_demonstrations(model, config, env_kwargs)
                record = _run_record(config, resolved, env_kwargs, demo_stats, command, point)
                (run_dir / "config.yml").write_text(yaml.safe_dump(record, sort_keys=False), encoding="utf-8")
                # Without resume the step counter restarts (also after --load: learning_starts refills the empty
                # replay buffer); a resumed run continues it, and with it the schedules, for the steps left.
                model.learn(resolved.n_timesteps - (0 if point is None else int(model.num_timesteps)),
                            callback=CallbackList([*callbacks, guard.callback()]), progress_bar=config.progress,
                            reset_num_timesteps=point is None)
            except BaseException:
                guard.deferring = False  # a second signal now stops at once (the saves below are atomic)
                saved = atomic_save(model, run_dir / "interrupted.zip")
                message = f"training stopped; model saved to {saved}"
                if writer is not None and guard.stopped_cleanly:
                    message += f", resume bundle to {writer.write(model, saved)}"
                print(message, file=sys.stderr)
                raise
        elapsed = time.perf_counter() - start
        final = atomic_save(model, run_dir / f"{config.env_id}.zip")
        if writer is not None:
            writer.write(model, final)  # before the envs close: their episode records go into the bundle
    finally:
        _close(to_close)
    summary: dict[str, Any] = {"training_time_s": elapsed, "timesteps": int(model.num_timesteps),
                               "model": str(final)}
    if point is not None:
        summary["resumed_from"] = str(point.bundle)
        summary["resumed_at_timesteps"] = point.num_timesteps
    (run_dir / "summary.json").write_text(json.dumps(summary, indent=2), encoding="utf-8")
    return TrainResult(run_dir=run_dir, model_path=final, timesteps=int(model.num_timesteps),
                       training_time_s=elapsed, resumed_from=None if point is None else point.bundle)


def _check_resume(config: TrainConfig, resolved: ResolvedModel, point: ResumePoint) -> None:
    """SetupError unless ``config`` continues the run of ``point``: same fields (but the free ones), steps left."""
    diffs = config_differences(replace(config, n_envs=resolved.n_envs), point.config)
    if diffs:
        listed = "; ".join(f"TrainConfig.{name} is {given!r}, the run had {recorded!r}"
                           for name, given, recorded in diffs)
        raise SetupError(f"resume {point.bundle}: this configuration does not continue that run: {listed} "
                         "(resume_config(path) gives the run's own configuration)")
    if resolved.n_timesteps <= point.num_timesteps:
        raise SetupError(f"resume {point.bundle}: the checkpoint is at step {point.num_timesteps} of "
                         f"n_timesteps {resolved.n_timesteps}: nothing left to train (a larger n_timesteps extends "
                         "the run)")


def _env_kwargs(config: TrainConfig) -> dict[str, Any]:
    """``gymnasium.make`` kwargs: the config's, with the curriculum's first scenario and its options unless a
    scenario is given (the first episode and the demonstrations are then the phase's, as every later one)."""
    env_kwargs = dict(config.env_kwargs)
    if config.curriculum and "scenario" not in env_kwargs:
        from sb3_colregs.tesac.callbacks import PAPER_PHASES

        phase = PAPER_PHASES[config.curriculum_start - 1]
        env_kwargs["scenario"] = phase.scenario
        env_kwargs["scenario_kwargs"] = {**phase.scenario_kwargs, **env_kwargs.get("scenario_kwargs", {})}
    return env_kwargs


def _build_model(config: TrainConfig, resolved: ResolvedModel, env: Any, point: ResumePoint | None = None) -> Any:
    """A new TESAC / SAC model, the checkpoint ``config.load``, or the resume point's checkpoint, attached to
    ``env``."""
    from stable_baselines3 import SAC

    from sb3_colregs.tesac import TESAC

    algo_cls = TESAC if config.algo == "tesac" else SAC
    kwargs = resolved.model_kwargs
    if config.load is not None or point is not None:
        path = point.checkpoint if point is not None else config.load
        flag = "--resume" if point is not None else "--load"
        # Architecture and hyperparameters come from the checkpoint. --load: the replay buffer starts empty.
        # --resume: the buffer comes from the bundle (a one-slot one is built meanwhile, not a full-size one) and
        # the envs are not reset: they are replayed to the checkpoint's state, which its saved observation shows.
        extra = ({"buffer_size": 1, "force_reset": False} if point is not None
                 else {"buffer_size": kwargs.get("buffer_size", 300_000)})
        try:
            return algo_cls.load(path, env=env, device=config.device, verbose=config.verbose, **extra)
        except Exception as exc:  # a truncated or corrupt zip fails deep inside SB3 (AssertionError, Unpickling...)
            raise SetupError(f"{flag} {str(path)!r}: not a readable {config.algo} checkpoint: "
                             f"{type(exc).__name__}: {exc}") from exc
    try:
        return algo_cls(resolved.policy, env, seed=config.seed, device=config.device, verbose=config.verbose,
                        **kwargs)
    except (TypeError, ValueError) as exc:
        raise SetupError(f"invalid hyperparameters for {config.algo}: {exc}") from exc
    except RuntimeError as exc:  # torch: an unknown or unavailable device
        raise SetupError(f"device {config.device!r}: {exc}") from exc


def _record_action_interface(model: Any, env_kwargs: dict[str, Any], loaded: bool) -> None:
    """Store how the env reads actions (:func:`~sb3_colregs.envs.nav.action_interface`) on the model, so that it
    is saved in every checkpoint and evaluation refuses an env that reads the actions otherwise; a loaded checkpoint
    must match the env."""
    from sb3_colregs.envs.nav import ACTION_INTERFACE_FIELDS, NavConfig, action_interface, model_action_interface

    try:
        interface = action_interface(NavConfig(**{k: env_kwargs[k] for k in ACTION_INTERFACE_FIELDS
                                                  if k in env_kwargs}))
    except ValueError as exc:
        raise SetupError(f"--env-kwargs: {exc}") from exc
    trained = model_action_interface(model)
    if loaded and trained != interface:
        raise SetupError(f"the checkpoint was trained with the action interface {trained}, the env has {interface} "
                         "(its actions would be read as other commands); pass those options in --env-kwargs")
    model.nav_action_interface = interface


def _seed_with_demonstrations(model: Any, config: TrainConfig, env_kwargs: dict[str, Any]) -> dict[str, Any] | None:
    """Demonstrations into the replay buffer, then the optional behaviour cloning and critic warm-up.

    :return: the demonstration statistics recorded in ``config.yml`` (None without demonstrations).
    """
    if not config.demo_episodes:
        return None
    from sb3_colregs.tesac.demonstrations import pretrain_actor, pretrain_critic, seed_replay_buffer

    # One demonstration env per buffer column, in subprocesses when the training envs are (module docstring of
    # sb3_colregs.tesac.demonstrations: the demonstrator needs the env object, so it runs where the env lives).
    demo_env = build_demo_vec_env(config.env_id, model.n_envs, env_kwargs, config.demo_controller, config.vec_env,
                                  obs_noise=_obs_noise(config))
    try:
        stats = seed_replay_buffer(model, demo_env, config.demo_episodes, seed=config.seed + DEMO_SEED_OFFSET,
                                   clean_labels=config.bc_labels == "clean")
    finally:
        demo_env.close()
    stats["controller"] = config.demo_controller
    if config.bc_steps:
        # Executed labels: the replay buffer holds exactly the demonstrations here (the historical recipe's draws).
        source = model.demo_buffer if config.bc_labels == "clean" else None
        losses = pretrain_actor(model, config.bc_steps, batch_size=model.batch_size, buffer=source,
                                loss=config.bc_loss)
        stats.update(bc_steps=config.bc_steps, bc_loss_first=losses[0], bc_loss_last=float(np.mean(losses[-50:])))
    if config.dagger_rounds:
        stats["dagger"] = _dagger(model, config, env_kwargs)
    if config.critic_warmup:
        losses = pretrain_critic(model, config.critic_warmup, batch_size=model.batch_size)
        stats.update(critic_warmup=config.critic_warmup, critic_loss_last=float(np.mean(losses[-50:])))
    print(f"replay buffer seeded with {stats}")
    return stats


def _obs_noise(config: TrainConfig) -> tuple[float, str, str | None] | None:
    """The (ε, kind, attacker) observation perturbation of the training and demonstration envs, or None."""
    if not config.obs_noise > 0:
        return None
    attacker = None if config.obs_noise_model is None else str(config.obs_noise_model)
    return config.obs_noise, config.obs_noise_kind, attacker


def _dagger(model: Any, config: TrainConfig, env_kwargs: dict[str, Any]) -> list[dict[str, Any]]:
    """The DAgger rounds of ``config`` on the cloned actor, in one local env (:mod:`sb3_colregs.tesac.dagger`); their
    reset seeds follow the demonstrations'.

    :return: one record per round (written to ``config.yml``).
    """
    from sb3_colregs.tesac.dagger import dagger

    env = make_demo_env(config.env_id, 0, env_kwargs, config.demo_controller, obs_noise=_obs_noise(config))
    try:
        rounds = dagger(model, env.env, env.demonstrator, config.dagger_rounds,
                        config.dagger_episodes or config.demo_episodes,
                        seed=config.seed + DEMO_SEED_OFFSET + config.demo_episodes, bc_steps=config.bc_steps,
                        beta=config.dagger_beta, batch_size=model.batch_size, bc_loss=config.bc_loss)
    finally:
        env.close()
    records = [{**asdict(r), "label_gap": list(r.label_gap)} for r in rounds]
    for r in records:
        print(f"DAgger round {r['round']}: beta {r['beta']:.3f}, {r['transitions']} labelled transitions, actor drove "
              f"{100 * r['learner_share']:.0f} % of the steps, success {100 * r['success_rate']:.0f} %, "
              f"|actor - label| {r['label_gap'][0]:.3f} / {r['label_gap'][1]:.3f}, bc loss {r['bc_loss_last']:.3f}")
    return records


def _run_record(
    config: TrainConfig,
    resolved: ResolvedModel,
    env_kwargs: dict[str, Any],
    demo_stats: dict[str, Any] | None,
    command: str | None,
    point: ResumePoint | None = None,
) -> dict[str, Any]:
    """The content of ``config.yml`` (only YAML-safe values: classes in the model kwargs become their repr)."""
    resumed = None if point is None else {"bundle": str(point.bundle), "checkpoint": str(point.checkpoint),
                                          "run_dir": point.meta["run_dir"], "timesteps": point.num_timesteps}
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
        "resumed_from": resumed,
        "save_replay_buffer": config.save_replay_buffer,
        "demo_episodes": config.demo_episodes,
        "demo_controller": config.demo_controller,
        "bc_steps": config.bc_steps,
        "critic_warmup": config.critic_warmup,
        "bc_alpha": config.bc_alpha,
        "bc_labels": config.bc_labels,
        "bc_loss": config.bc_loss,
        "dagger_rounds": config.dagger_rounds,
        "dagger_episodes": config.dagger_episodes,
        "dagger_beta": config.dagger_beta,
        "prioritized_replay": config.prioritized_replay,
        "obs_noise": config.obs_noise,
        "obs_noise_kind": config.obs_noise_kind,
        "obs_noise_model": None if config.obs_noise_model is None else str(config.obs_noise_model),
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
    on_save: Any = None,
) -> list[Any]:
    """Checkpoint, evaluation and curriculum callbacks; frequencies are per env step, SB3 counts VecEnv steps.

    :param on_save: called with the model and the path after each checkpoint (the resume bundle's writer).
    """
    from stable_baselines3.common.callbacks import EvalCallback

    from sb3_colregs.tesac.callbacks import PAPER_PHASES, CurriculumCallback
    from sb3_colregs.training.safe_save import AtomicCheckpointCallback, SaveBestModel

    callbacks: list[Any] = []
    if config.save_freq:
        callbacks.append(AtomicCheckpointCallback(max(config.save_freq // n_envs, 1), run_dir / "checkpoints",
                                                  name_prefix=config.algo, on_save=on_save))
    if config.eval_freq:
        # best_model.zip through SaveBestModel: EvalCallback's own save would overwrite it in place.
        callbacks.append(EvalCallback(eval_env, n_eval_episodes=config.eval_episodes,
                                      eval_freq=max(config.eval_freq // n_envs, 1), log_path=str(run_dir),
                                      callback_on_new_best=SaveBestModel(run_dir), deterministic=True,
                                      verbose=config.verbose))
    if config.curriculum:
        cur_eval = build_vec_env(config.env_id, 1, config.seed + CURRICULUM_SEED_OFFSET, env_kwargs, None,
                                 config.algo == "sac", "dummy", resumable=True)
        to_close.append(cur_eval)
        cur_freq = max((config.eval_freq or 10_000) // n_envs, 1)
        callbacks.append(CurriculumCallback(cur_eval, PAPER_PHASES[config.curriculum_start - 1:], eval_freq=cur_freq,
                                            n_eval_episodes=config.eval_episodes, log_path=run_dir,
                                            verbose=config.verbose))
    return callbacks


def _stateful(callbacks: list[Any]) -> dict[str, Any]:
    """The callbacks whose state a resume bundle keeps, by role: ``"eval"`` and ``"curriculum"``."""
    from stable_baselines3.common.callbacks import EvalCallback

    from sb3_colregs.tesac.callbacks import CurriculumCallback

    named: dict[str, Any] = {}
    for cb in callbacks:
        if isinstance(cb, EvalCallback):
            named["eval"] = cb
        elif isinstance(cb, CurriculumCallback):
            named["curriculum"] = cb
    return named


def _close(envs: list[Any]) -> None:
    for env in envs:
        env.close()
