"""The team training recipe: one TE-SAC policy shared by the learning team, opponents from the adversary pool.

:func:`train_team` builds the :class:`~sb3_colregs.teams_training.vec_env.TeamVecEnv` (one column per learning
agent: parameter sharing), an :class:`~sb3_colregs.teams.pool.AdversaryPool` of heuristics in
``<out>/pool`` (or the pool already there: a resumed run keeps its pool), the
:class:`~sb3_colregs.teams_training.pool_callback.AdversaryPoolCallback`, and a TE-SAC with the
:class:`~sb3_colregs.teams_training.extractor.TeamFeaturesExtractor` and prioritised frame replay; checkpoints go
to ``<out>/checkpoints`` as it trains and the final model to ``<out>/model.zip``.
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from sb3_colregs.nn.presets import sac_kwargs
from sb3_colregs.teams.pool import AdversaryPool
from sb3_colregs.teams_training.extractor import TeamFeaturesExtractor
from sb3_colregs.teams_training.vec_env import TeamVecEnv, team_vec_env

__all__ = ["TEAM_SAC_DEFAULTS", "check_demo_options", "fresh_replay_buffer", "load_weights", "read_init_model",
           "team_sac_kwargs", "train_team", "train_team_curriculum"]

#: TE-SAC settings of a team run besides the preset's (as ``hyperparams/tesac.yml``'s default entry: one
#: gradient step per 2 vector steps, the low target entropy that lets a USV hold a course).
TEAM_SAC_DEFAULTS: dict[str, Any] = {
    "learning_starts": 1000,
    "train_freq": 2,
    "gradient_steps": 1,
    "prioritized_replay": True,
    "target_entropy": -6.0,
    "ent_coef": "auto_0.01",
}


def team_sac_kwargs(preset: str = "cpu", **overrides: Any) -> dict[str, Any]:
    """TESAC keyword arguments for a team env: the preset, :data:`TEAM_SAC_DEFAULTS`, the team extractor.

    :param preset: a preset of :mod:`sb3_colregs.nn.presets`.
    :param overrides: TESAC arguments that replace these.
    """
    kwargs = sac_kwargs(preset)
    kwargs.update(TEAM_SAC_DEFAULTS)
    kwargs["policy_kwargs"]["features_extractor_class"] = TeamFeaturesExtractor
    kwargs.update(overrides)
    return kwargs


def train_team(
    task: str,
    out: str | Path,
    total_timesteps: int,
    opponents: Sequence[str],
    seed: int = 0,
    preset: str = "cpu",
    n_copies: int = 1,
    checkpoint_freq: int = 5000,
    snapshot_freq: int = 0,
    pfsp_p: float = 2.0,
    pfsp_floor: float = 0.05,
    env_kwargs: dict[str, Any] | None = None,
    sac_overrides: dict[str, Any] | None = None,
    verbose: int = 1,
    demo_heuristic: str | None = None,
    demo_episodes: int = 0,
    bc_steps: int = 0,
    critic_warmup: int = 0,
    bc_alpha: float | None = None,
    bc_loss: str = "mse",
    dagger_rounds: int = 0,
    dagger_episodes: int = 0,
    dagger_beta: float = 0.5,
    init_model: str | Path | None = None,
) -> Any:
    """Train a TE-SAC team against a pool of heuristics (module docstring).

    With ``demo_heuristic`` and ``demo_episodes``, before SAC starts: ``demo_episodes`` episodes in which that
    heuristic (of the learning team's own side) drives the learning team against opponents picked from the pool go
    into the replay buffer (:func:`~sb3_colregs.teams_training.demonstrations.seed_team_replay_buffer`; reset
    seeds ``seed + TEAM_DEMO_SEED_OFFSET + i``), ``bc_steps`` steps of behaviour cloning fit the actor to them and
    ``critic_warmup`` steps of policy evaluation fit the critic
    (:func:`~sb3_colregs.tesac.demonstrations.pretrain_actor` / ``pretrain_critic``); between the two,
    ``dagger_rounds`` rounds of DAgger (:func:`~sb3_colregs.teams_training.dagger.team_dagger`: ``dagger_episodes``
    episodes each, the cloned team driving, the heuristic labelling, ``bc_steps`` cloning steps after each;
    round ``i``'s reset seeds from ``seed + TEAM_DEMO_SEED_OFFSET + i · ROUND_SEED_STRIDE``); ``bc_alpha`` keeps a
    TD3+BC-style pull towards them during SAC (TESAC's ``bc_alpha``); the model as it is then is saved as
    ``<out>/cloned.zip``. ``learning_starts`` still applies after them
    (uniform random actions until then): a small one (``sac_overrides``) lets the cloned actor act from the start.

    :param task: a team task or registered id (e.g. ``"ColregsAreaDefense2v2-v0"``).
    :param out: run folder.
    :param total_timesteps: SB3 timesteps (one per column per vector step: agent transitions).
    :param opponents: the heuristics of the pool (names of :mod:`sb3_colregs.teams.heuristics`).
    :param seed: seed of the env, the model and the pool's picks.
    :param preset: network preset.
    :param n_copies: env copies.
    :param checkpoint_freq: save ``checkpoints/team_<t>_steps.zip`` every this many vector steps.
    :param snapshot_freq: add a snapshot of the learner to the pool every this many timesteps (0: never).
    :param pfsp_p: PFSP exponent.
    :param pfsp_floor: PFSP weight floor.
    :param env_kwargs: further :func:`~sb3_colregs.teams.make_team_env` options.
    :param sac_overrides: TESAC arguments over :func:`team_sac_kwargs`.
    :param verbose: SB3 verbosity.
    :param demo_heuristic: heuristic of the learning side that gives the demonstrations (e.g. ``"zone_guard"``).
    :param demo_episodes: demonstration episodes (0: none).
    :param bc_steps: behaviour-cloning steps of the actor on the demonstrations (0: none).
    :param critic_warmup: critic steps on the demonstrations after cloning (0: none).
    :param bc_alpha: None, or TESAC's actor regulariser weight towards the demonstrations.
    :param bc_loss: the cloning loss, ``"mse"`` (default) or ``"nll"``
        (:func:`~sb3_colregs.tesac.demonstrations.pretrain_actor`). The labels are clean and the heuristics' speed
        command is nearly constant, the case where the likelihood collapses that dimension's spread and stops
        fitting the rudder: with ``"nll"`` the clone did not fit even its own demonstrations' rudder
        (``tests/test_team_demonstrations.py``; the 2 v 2 run of 20 episodes held its rudder near 0).
    :param dagger_rounds: DAgger rounds after the cloning (0: none; needs ``bc_steps``).
    :param dagger_episodes: episodes per DAgger round (0: ``demo_episodes``).
    :param dagger_beta: DAgger's β of round 1 (round ``i``: β ** i), in [0, 1).
    :param init_model: a team model zip whose network weights (and optimiser states) the new model starts from,
        e.g. a 2 v 2 run for a 5 v 5 one (:func:`load_weights`: same observation and action spaces, same network);
        step count, replay buffer and pool start anew. Loaded before the demonstrations, so cloning and DAgger
        continue from it.
    :return: the trained model.
    """
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback
    from stable_baselines3.common.logger import configure

    from sb3_colregs.teams_training.pool_callback import AdversaryPoolCallback
    from sb3_colregs.tesac import TESAC

    check_demo_options(task, env_kwargs, demo_heuristic, demo_episodes, bc_steps, critic_warmup, bc_alpha, bc_loss,
                       dagger_rounds=dagger_rounds, dagger_episodes=dagger_episodes, dagger_beta=dagger_beta)
    venv: TeamVecEnv = team_vec_env(task, n_copies, seed=seed, **(env_kwargs or {}))
    init = None if init_model is None else read_init_model(init_model, venv)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    side = venv.team_envs[0].opponent_team
    pool_dir = out / "pool"
    if (pool_dir / "pool.json").is_file():
        pool = AdversaryPool.load(pool_dir)
    else:
        pool = AdversaryPool(pool_dir, p=pfsp_p, floor=pfsp_floor, seed=seed)
        for name in opponents:
            pool.add_heuristic(name, side)
    pool_cb = AdversaryPoolCallback(pool, snapshot_freq=snapshot_freq, verbose=verbose)
    pool_cb.attach(venv)
    overrides = dict(sac_overrides or {})
    if bc_alpha is not None:
        overrides["bc_alpha"] = bc_alpha
    model = TESAC("MultiInputPolicy", venv, seed=seed, verbose=verbose, **team_sac_kwargs(preset, **overrides))
    if init is not None:
        load_weights(model, init_model, init)
    model.set_logger(configure(str(out / "logs"), ["stdout", "csv"] if verbose else ["csv"]))
    ckpt = CheckpointCallback(checkpoint_freq, str(out / "checkpoints"), name_prefix="team")
    start = time.perf_counter()
    demo_stats = None
    if demo_episodes:
        demo_stats = _demonstrations(model, task, venv, pool, env_kwargs or {}, seed, demo_heuristic, demo_episodes,
                                     bc_steps, critic_warmup, bc_loss, verbose,
                                     dagger=(dagger_rounds, dagger_episodes or demo_episodes, dagger_beta))
        (out / "demonstrations.json").write_text(json.dumps(demo_stats, indent=1), encoding="utf-8")
        model.save(str(out / "cloned.zip"))  # the actor and critic before SAC, for comparison
    model.learn(total_timesteps, callback=CallbackList([pool_cb, ckpt]))
    model.save(str(out / "model.zip"))
    card = {"task": task, "total_timesteps": int(total_timesteps), "opponents": list(opponents), "seed": seed,
            "preset": preset, "n_copies": n_copies, "n_columns": venv.num_envs, "env_kwargs": env_kwargs or {},
            "sac_overrides": sac_overrides or {}, "training_wall_clock_s": time.perf_counter() - start,
            "init_model": None if init_model is None else str(init_model),
            "demonstrations": None if demo_stats is None else {k: v for k, v in demo_stats.items()
                                                               if k != "episode_log"},
            "pool_win_rates": pool.win_rates(),
            "pool_games": {n: m.games for n, m in pool.members.items()}}
    (out / "run.json").write_text(json.dumps(card, indent=1), encoding="utf-8")
    return model


def read_init_model(path: str | Path, env: Any) -> dict[str, Any]:
    """The parameters of the model zip ``path`` after checking that its observation and action spaces are
    ``env``'s (``train_team(init_model=...)``, before anything is written).

    :raises FileNotFoundError: when ``path`` does not exist.
    :raises ValueError: naming the mismatched space, or for a zip that is not an SB3 model.
    """
    from stable_baselines3.common.save_util import load_from_zip_file

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"init_model: no such file {str(path)!r}")
    try:
        data, params, _ = load_from_zip_file(path, device="cpu")
    except Exception as exc:  # a wrong file is named, whatever the zip reader raises
        raise ValueError(f"init_model: {str(path)!r} is not an SB3 model zip ({exc})") from exc
    for key in ("observation_space", "action_space"):
        theirs, ours = (data or {}).get(key), getattr(env, key)
        if theirs != ours:
            raise ValueError(f"init_model: {str(path)!r} has {key} {theirs}, this run's env has {ours}")
    return params


def load_weights(model: Any, path: str | Path, params: dict[str, Any] | None = None) -> None:
    """Load the network weights and optimiser states of the model zip ``path`` into ``model`` (SB3's
    ``set_parameters``; ``params`` from :func:`read_init_model` if already read).

    :raises ValueError: when the zip's network is not ``model``'s (other modules or shapes).
    """
    if params is None:
        params = read_init_model(path, model.get_env())
    try:
        model.set_parameters(params, exact_match=True, device=model.device)
    except (KeyError, RuntimeError, ValueError) as exc:
        raise ValueError(f"init_model: {str(path)!r} has another network than this run's ({exc})") from exc


def check_demo_options(task: str, env_kwargs: dict[str, Any] | None, demo_heuristic: str | None, demo_episodes: Any,
                       bc_steps: Any, critic_warmup: Any, bc_alpha: Any, bc_loss: str = "mse",
                       cli: bool = False, dagger_rounds: Any = 0, dagger_episodes: Any = 0,
                       dagger_beta: Any = 0.5) -> None:
    """Raise a ``ValueError`` naming the option for bad demonstration (and DAgger) options of :func:`train_team`.

    :param cli: name the options as ``python -m sb3_colregs.train_team`` flags (``--demo-episodes``).
    """
    from sb3_colregs.teams import make_team_env
    from sb3_colregs.teams_training.dagger import ROUND_SEED_STRIDE
    from sb3_colregs.teams_training.demonstrations import check_demo_heuristic
    from sb3_colregs.tesac.demonstrations import BC_LOSSES

    def name(option: str) -> str:
        return "--" + option.replace("_", "-") if cli else option

    for option, value in (("demo_episodes", demo_episodes), ("bc_steps", bc_steps), ("critic_warmup", critic_warmup),
                          ("dagger_rounds", dagger_rounds), ("dagger_episodes", dagger_episodes)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise ValueError(f"{name(option)}: must be an int >= 0, got {value!r}")
    if (isinstance(dagger_beta, bool) or not isinstance(dagger_beta, (int, float))
            or not 0.0 <= dagger_beta < 1.0):
        raise ValueError(f"{name('dagger_beta')}: must be in [0, 1), got {dagger_beta!r}")
    if bc_alpha is not None and (isinstance(bc_alpha, bool) or not isinstance(bc_alpha, (int, float))
                                 or not np.isfinite(bc_alpha) or bc_alpha <= 0):
        raise ValueError(f"{name('bc_alpha')}: must be a finite number > 0, got {bc_alpha!r}")
    if bc_loss not in BC_LOSSES:
        raise ValueError(f"{name('bc_loss')}: must be one of {BC_LOSSES}, got {bc_loss!r}")
    if not demo_episodes:
        for option, value in (("demo_heuristic", demo_heuristic), ("bc_steps", bc_steps),
                              ("critic_warmup", critic_warmup), ("bc_alpha", bc_alpha),
                              ("dagger_rounds", dagger_rounds)):
            if value:
                raise ValueError(f"{name(option)}: needs demonstrations ({name('demo_episodes')} >= 1 with "
                                 f"{name('demo_heuristic')})")
        return
    if dagger_episodes and not dagger_rounds:
        raise ValueError(f"{name('dagger_episodes')}: needs {name('dagger_rounds')} >= 1")
    if dagger_rounds and not bc_steps:
        raise ValueError(f"{name('dagger_rounds')}: needs {name('bc_steps')} >= 1 (the cloning after each round)")
    if max(demo_episodes, dagger_episodes) >= ROUND_SEED_STRIDE:
        raise ValueError(f"{name('demo_episodes')} / {name('dagger_episodes')}: must be < {ROUND_SEED_STRIDE} "
                         "(the seed distance between DAgger rounds)")
    if demo_heuristic is None:
        raise ValueError(f"{name('demo_heuristic')}: {name('demo_episodes')} needs the heuristic that gives the "
                         "demonstrations (a heuristic of the learning team's side, e.g. zone_guard)")
    env = make_team_env(task, **(env_kwargs or {}))
    check_demo_heuristic(demo_heuristic, env.task, env.learning_team, option=name("demo_heuristic"))


def _demonstrations(model: Any, task: str, venv: TeamVecEnv, pool: AdversaryPool, env_kwargs: dict[str, Any],
                    seed: int, heuristic: str, n_episodes: int, bc_steps: int, critic_warmup: int, bc_loss: str,
                    verbose: int, dagger: tuple[int, int, float] = (0, 0, 0.5)) -> dict[str, Any]:
    """Seed the replay buffer with the heuristic's episodes, clone the actor, run DAgger (``dagger``: rounds,
    episodes per round, β), warm up the critic (``train_team``)."""
    from sb3_colregs.teams import make_team_env
    from sb3_colregs.teams.pool_env import PoolOpponentEnv
    from sb3_colregs.teams_training.dagger import ROUND_SEED_STRIDE, team_dagger
    from sb3_colregs.teams_training.demonstrations import TEAM_DEMO_SEED_OFFSET, demo_source, seed_team_replay_buffer
    from sb3_colregs.tesac.demonstrations import pretrain_actor, pretrain_critic

    demo_seed = seed + TEAM_DEMO_SEED_OFFSET
    source = demo_source(pool, demo_seed)
    envs = [PoolOpponentEnv(make_team_env(task, **env_kwargs), source) for _ in venv.team_envs]
    t0 = time.perf_counter()
    stats = seed_team_replay_buffer(model, envs, heuristic, n_episodes, demo_seed)
    stats["collect_s"] = time.perf_counter() - t0
    if verbose:
        print(f"demonstrations: {n_episodes} episodes of {heuristic} ({stats['transitions']} transitions, win rate "
              f"{stats['win_rate']:.2f}, opponents {stats['opponents']}) in {stats['collect_s']:.0f} s")
    if bc_steps:
        t0 = time.perf_counter()
        losses = pretrain_actor(model, bc_steps, batch_size=model.batch_size, loss=bc_loss)
        stats.update(bc_steps=bc_steps, bc_loss=bc_loss, bc_loss_first=losses[0],
                     bc_loss_last=float(np.mean(losses[-50:])), bc_s=time.perf_counter() - t0)
        if verbose:
            print(f"behaviour cloning: {bc_steps} steps, loss {losses[0]:.3f} -> {stats['bc_loss_last']:.3f}")
    rounds, per_round, beta = dagger
    if rounds:
        t0 = time.perf_counter()
        records = team_dagger(model, envs, heuristic, rounds, per_round, demo_seed + ROUND_SEED_STRIDE, bc_steps,
                              beta=beta, batch_size=model.batch_size, bc_loss=bc_loss)
        stats["dagger"] = [{**asdict(r), "label_gap": list(r.label_gap)} for r in records]
        stats["dagger_s"] = time.perf_counter() - t0
        if verbose:
            for r in stats["dagger"]:
                print(f"DAgger round {r['round']}: beta {r['beta']:.3f}, {r['transitions']} labelled transitions, "
                      f"actor drove {100 * r['learner_share']:.0f} % of the agent steps, wins "
                      f"{100 * r['success_rate']:.0f} %, |actor - label| {r['label_gap'][0]:.3f} / "
                      f"{r['label_gap'][1]:.3f}, bc loss {r['bc_loss_last']:.3f}")
    if critic_warmup:
        t0 = time.perf_counter()
        losses = pretrain_critic(model, critic_warmup, batch_size=model.batch_size)
        stats.update(critic_warmup=critic_warmup, critic_loss_last=float(np.mean(losses[-50:])),
                     critic_warmup_s=time.perf_counter() - t0)
        if verbose:
            print(f"critic warm-up: {critic_warmup} steps, loss {stats['critic_loss_last']:.3f}")
    return stats


def _phase_env(curriculum: Any, n_copies: int, seed: int, env_kwargs: dict[str, Any]) -> TeamVecEnv:
    from sb3_colregs.teams_training.curriculum import phase_sizes

    phase = curriculum.phase
    fixed = curriculum.opponents(phase)
    opponent = fixed[0] if fixed else None
    return team_vec_env(phase.scenario, n_copies, opponent=opponent, seed=seed,
                        **{**env_kwargs, **phase_sizes(phase)})


def fresh_replay_buffer(model: Any) -> None:
    """Give ``model`` an empty replay buffer of its class and options for its current ``n_envs`` columns."""
    model.replay_buffer = model.replay_buffer_class(
        model.buffer_size, model.observation_space, model.action_space, device=model.device, n_envs=model.n_envs,
        optimize_memory_usage=model.optimize_memory_usage, **model.replay_buffer_kwargs)


def train_team_curriculum(
    out: str | Path,
    total_timesteps: int,
    curriculum: Any,
    opponents: Sequence[str],
    seed: int = 0,
    preset: str = "cpu",
    n_copies: int = 1,
    checkpoint_freq: int = 5000,
    pfsp_p: float = 2.0,
    pfsp_floor: float = 0.05,
    env_kwargs: dict[str, Any] | None = None,
    sac_overrides: dict[str, Any] | None = None,
    verbose: int = 0,
) -> Any:
    """Train a TE-SAC team through the team curriculum (:mod:`sb3_colregs.teams_training.curriculum`).

    Each phase trains on an env built for it (its sizes; its fixed opponents, or the adversary pool of
    ``opponents`` in ``<out>/pool``). When ``curriculum`` advances it stops ``learn``; the env of the next phase
    replaces the old one (``n_envs`` follows the number of agents), the model gets a fresh replay buffer
    (:func:`fresh_replay_buffer`) and ``learn`` goes on with the step count kept, until ``total_timesteps``.

    :param out: run folder.
    :param total_timesteps: timesteps over all phases.
    :param curriculum: a :class:`~sb3_colregs.teams_training.curriculum.TeamCurriculumCallback`.
    :param opponents: heuristics of the pool (the phases without fixed opponents).
    :param seed: seed of the envs, the model and the pool.
    :param preset: network preset.
    :param n_copies: env copies.
    :param checkpoint_freq: save ``checkpoints/team_<t>_steps.zip`` every this many vector steps.
    :param pfsp_p: PFSP exponent.
    :param pfsp_floor: PFSP weight floor.
    :param env_kwargs: further :func:`~sb3_colregs.teams.make_team_env` options (every phase).
    :param sac_overrides: TESAC arguments over :func:`team_sac_kwargs`.
    :param verbose: SB3 verbosity.
    :return: the model (also saved as ``<out>/model.zip``); ``curriculum.history`` has the evaluations.
    """
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback
    from stable_baselines3.common.logger import configure

    from sb3_colregs.teams_training.pool_callback import AdversaryPoolCallback
    from sb3_colregs.tesac import TESAC

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    env_kwargs = dict(env_kwargs or {})
    venv = _phase_env(curriculum, n_copies, seed, env_kwargs)
    pool = AdversaryPool(out / "pool", p=pfsp_p, floor=pfsp_floor, seed=seed)
    side = venv.team_envs[0].opponent_team
    for name in opponents:
        pool.add_heuristic(name, side)
    pool_cb = AdversaryPoolCallback(pool, verbose=verbose)
    model = TESAC("MultiInputPolicy", venv, seed=seed, verbose=verbose,
                  **team_sac_kwargs(preset, **(sac_overrides or {})))
    model.set_logger(configure(str(out / "logs"), ["stdout", "csv"] if verbose else ["csv"]))
    ckpt = CheckpointCallback(checkpoint_freq, str(out / "checkpoints"), name_prefix="team")
    curriculum.built_index = curriculum.phase_index
    while model.num_timesteps < total_timesteps:
        uses_pool = curriculum.opponents() is None
        if uses_pool:
            pool_cb.attach(venv)
        callbacks = [curriculum, ckpt, *([pool_cb] if uses_pool else [])]
        model.learn(total_timesteps - model.num_timesteps, callback=CallbackList(callbacks),
                    reset_num_timesteps=False)
        if not curriculum.pending:
            break
        venv.close()
        venv = _phase_env(curriculum, n_copies, seed + model.num_timesteps, env_kwargs)
        model.n_envs = venv.num_envs  # SB3's set_env keeps n_envs; a phase changes the number of agents
        model.set_env(venv)
        fresh_replay_buffer(model)
        curriculum.built_index = curriculum.phase_index
    model.save(str(out / "model.zip"))
    return model
