"""Training CLI: ``python -m sb3_colregs.train --algo tesac``.

Trains TE-SAC (:class:`sb3_colregs.tesac.TESAC` with the GAT + Transformer extractor) or the plain-SAC
baseline (``--algo sac``: an MLP on the flattened observation window) on a ColregsNav environment, with
evaluation and checkpoint callbacks and, optionally, the paper's curriculum. Hyperparameters come from
``hyperparams/<algo>.yml`` (rl-zoo3 layout, one entry per env id) and the ``--preset``.

Everything is validated before any training starts (arguments, the hyperparameter file, one env reset, the
model construction). Results land in ``<log-folder>/<algo>/<env-id>_<n>/``: ``config.yml`` (the resolved
configuration and versions), ``monitor/`` (episode CSVs), ``progress.csv``, ``evaluations.npz`` and
``best_model.zip`` (EvalCallback), ``checkpoints/`` and the final ``<env-id>.zip``, whose path is printed.
An exception or Ctrl-C during training saves ``interrupted.zip`` first, so finished work is never lost.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import platform
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import yaml

import sb3_colregs

ALGOS = ("tesac", "sac")
ENCODERS = ("transformer", "lstm", "gru", "mlp", "nognn")
_REPO_HYPERPARAMS = Path(__file__).resolve().parent.parent / "hyperparams"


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
):
    """A DummyVecEnv (1 env, or ``vec_env="dummy"``) or SubprocVecEnv of ``n_envs`` envs seeded ``seed + i``."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    fns = [functools.partial(make_env, env_id, i, seed + i, env_kwargs, monitor_dir, flatten) for i in range(n_envs)]
    use_subproc = vec_env == "subproc" or (vec_env == "auto" and n_envs > 1)
    venv = SubprocVecEnv(fns) if use_subproc else DummyVecEnv(fns)
    venv.seed(seed)
    return venv


def _parse_policy_kwargs(value: Any, source: str) -> dict[str, Any]:
    if value is None:
        return {}
    if isinstance(value, dict):
        return dict(value)
    if isinstance(value, str):
        # rl-zoo3 stores policy_kwargs as a "dict(...)" string; only dict/list literals are allowed here.
        try:
            parsed = eval(value, {"__builtins__": {}, "dict": dict, "list": list})
        except Exception as exc:  # pragma: no cover - message path
            raise ValueError(f"{source}: policy_kwargs {value!r} is not a dict(...) expression: {exc}") from exc
        if isinstance(parsed, dict):
            return parsed
    raise ValueError(f"{source}: policy_kwargs must be a mapping or a 'dict(...)' string, got {value!r}")


def load_hyperparams(path: Path, env_id: str) -> dict[str, Any]:
    """The entry for ``env_id`` (or ``default``) of an rl-zoo3-style YAML file.

    :raises ValueError: when the file is missing, malformed or has no entry for the env.
    """
    if not path.is_file():
        raise ValueError(f"--hyperparams: file {path} does not exist")
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise ValueError(f"--hyperparams: {path} is not valid YAML: {exc}") from exc
    if not isinstance(data, dict):
        raise ValueError(f"--hyperparams: {path} must map env ids to hyperparameters")
    entry = data.get(env_id, data.get("default"))
    if not isinstance(entry, dict):
        raise ValueError(f"--hyperparams: {path} has no entry for {env_id!r} (nor 'default'); has {sorted(data)}")
    return dict(entry)


def _default_hyperparams_path(algo: str) -> Path:
    local = Path("hyperparams") / f"{algo}.yml"
    return local if local.is_file() else _REPO_HYPERPARAMS / f"{algo}.yml"


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    """Parse and validate the command line (raises ``SystemExit`` with a message on bad input)."""
    p = argparse.ArgumentParser(prog="python -m sb3_colregs.train", description=__doc__.split("\n\n")[0])
    p.add_argument("--algo", choices=ALGOS, required=True, help="tesac (GAT+Transformer SAC with PER) or sac (MLP)")
    p.add_argument("--env", default="ColregsStatic-v0", help="registered env id (default ColregsStatic-v0)")
    p.add_argument("--preset", default=None, help="extractor/SAC preset for tesac: cpu or paper (default: YAML)")
    p.add_argument("--encoder", choices=ENCODERS, default=None, help="temporal encoder ablation (tesac only)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--n-timesteps", type=int, default=None, help="training steps (default: YAML)")
    p.add_argument("--n-envs", type=int, default=None, help="parallel envs (default: YAML or 1)")
    p.add_argument("--vec-env", choices=("auto", "dummy", "subproc"), default="auto")
    p.add_argument("--log-folder", default="logs")
    p.add_argument("--hyperparams", default=None, help="rl-zoo3-style YAML (default hyperparams/<algo>.yml)")
    p.add_argument("--eval-freq", type=int, default=10_000, help="evaluate every N env steps (0 = never)")
    p.add_argument("--eval-episodes", type=int, default=20)
    p.add_argument("--save-freq", type=int, default=50_000, help="checkpoint every N env steps (0 = never)")
    p.add_argument("--curriculum", action="store_true", help="paper Table 4 curriculum (starts at 'static')")
    p.add_argument("--curriculum-start", type=int, default=1,
                   help="curriculum phase to start in (1 = static, 2 = dynamic), e.g. after --load")
    p.add_argument("--load", default=None, help="start from this checkpoint (.zip of the same --algo)")
    p.add_argument("--demo-episodes", type=int, default=0,
                   help="seed the replay buffer with N noisy route-following episodes (tesac only; off by default)")
    p.add_argument("--bc-alpha", type=float, default=None,
                   help="TD3+BC-style actor regulariser towards the demonstrations with this α (e.g. 2.5; needs "
                        "--demo-episodes)")
    p.add_argument("--critic-warmup", type=int, default=0,
                   help="critic-only SAC steps on the demonstrations after --bc-steps (needs --demo-episodes)")
    p.add_argument("--bc-steps", type=int, default=0,
                   help="behaviour-clone the demonstrations into the actor for N steps before SAC (needs "
                        "--demo-episodes)")
    p.add_argument("--no-per", action="store_true", help="uniform replay instead of PER (ablation)")
    p.add_argument("--learning-starts", type=int, default=None)
    p.add_argument("--buffer-size", type=int, default=None)
    p.add_argument("--device", default="auto")
    p.add_argument("--threads", type=int, default=1,
                   help="torch threads (default 1: on a 2-core machine shared with the env, more threads are slower; "
                        "0 = torch default)")
    p.add_argument("--env-kwargs", default=None, help='JSON dict passed to gymnasium.make, e.g. \'{"case": 5}\'')
    p.add_argument("--progress", action="store_true", help="rich progress bar")
    p.add_argument("-v", "--verbose", type=int, default=1)
    args = p.parse_args(argv)

    def bad(msg: str) -> None:
        p.error(msg)

    if args.env not in gym.registry:
        known = sorted(e for e in gym.registry if e.startswith("Colregs"))
        bad(f"--env {args.env!r} is not registered; sb3_colregs provides {known}")
    for name in ("n_timesteps", "n_envs", "learning_starts", "buffer_size"):
        value = getattr(args, name)
        if value is not None and value < (0 if name == "learning_starts" else 1):
            bad(f"--{name.replace('_', '-')} must be >= {0 if name == 'learning_starts' else 1}, got {value}")
    for name in ("eval_freq", "save_freq", "threads"):
        if getattr(args, name) < 0:
            bad(f"--{name.replace('_', '-')} must be >= 0")
    if args.eval_episodes < 1:
        bad("--eval-episodes must be >= 1")
    if args.algo == "sac" and (args.preset or args.encoder or args.no_per or args.demo_episodes):
        bad("--preset, --encoder, --no-per and --demo-episodes apply to --algo tesac only")
    if args.demo_episodes < 0:
        bad("--demo-episodes must be >= 0")
    if args.demo_episodes and (args.n_envs or 1) != 1:
        bad("--demo-episodes needs --n-envs 1")
    if args.bc_steps < 0 or (args.bc_steps and not args.demo_episodes):
        bad("--bc-steps must be >= 0 and needs --demo-episodes")
    if args.bc_alpha is not None and (args.bc_alpha <= 0 or not args.demo_episodes):
        bad("--bc-alpha must be > 0 and needs --demo-episodes")
    if args.critic_warmup < 0 or (args.critic_warmup and not args.demo_episodes):
        bad("--critic-warmup must be >= 0 and needs --demo-episodes")
    if args.env_kwargs is not None:
        try:
            args.env_kwargs = json.loads(args.env_kwargs)
        except json.JSONDecodeError as exc:
            bad(f"--env-kwargs is not JSON: {exc}")
        if not isinstance(args.env_kwargs, dict):
            bad("--env-kwargs must be a JSON object")
    else:
        args.env_kwargs = {}
    if args.curriculum and args.env not in ("ColregsStatic-v0", "ColregsNav-v0"):
        bad("--curriculum switches scenarios of ColregsNav: use --env ColregsStatic-v0 (or ColregsNav-v0)")
    if args.curriculum_start != 1 and not args.curriculum:
        bad("--curriculum-start needs --curriculum")
    if args.load is not None and not Path(args.load).is_file():
        bad(f"--load: file {args.load} does not exist")
    hp_path = Path(args.hyperparams) if args.hyperparams else _default_hyperparams_path(args.algo)
    try:
        args.hp = load_hyperparams(hp_path, args.env)
    except ValueError as exc:
        bad(str(exc))
    args.hp_path = str(hp_path)
    return args


def resolve_model_kwargs(args: argparse.Namespace) -> tuple[dict[str, Any], int, int]:
    """Model kwargs, n_timesteps and n_envs from the YAML entry, the preset and the CLI overrides."""
    hp = dict(args.hp)
    n_timesteps = int(args.n_timesteps or hp.pop("n_timesteps", 100_000))
    hp.pop("n_timesteps", None)
    n_envs = int(args.n_envs or hp.pop("n_envs", 1))
    hp.pop("n_envs", None)
    policy_kwargs = _parse_policy_kwargs(hp.pop("policy_kwargs", None), args.hp_path)
    if args.algo == "tesac":
        from sb3_colregs.nn.extractor import TEFeaturesExtractor
        from sb3_colregs.nn.presets import get_preset

        preset_name = args.preset or hp.pop("preset", "cpu")
        hp.pop("preset", None)
        try:
            preset = get_preset(preset_name)
        except ValueError as exc:
            raise ValueError(f"--preset: {exc}") from exc
        fe_kwargs = dict(preset["features_extractor_kwargs"])
        fe_kwargs.update(policy_kwargs.pop("features_extractor_kwargs", {}))
        if args.encoder == "nognn":
            fe_kwargs["use_gnn"] = False
        elif args.encoder is not None:
            fe_kwargs["encoder"] = args.encoder
        model_kwargs: dict[str, Any] = dict(preset["sac_kwargs"])
        model_kwargs.update(hp)
        model_kwargs["policy_kwargs"] = {
            "features_extractor_class": TEFeaturesExtractor,
            "features_extractor_kwargs": fe_kwargs,
            "net_arch": policy_kwargs.pop("net_arch", preset["net_arch"]),
            **policy_kwargs,
        }
        if args.no_per:
            model_kwargs["prioritized_replay"] = False
        if getattr(args, "bc_alpha", None) is not None:  # tune and zoo build a Namespace without it
            model_kwargs["bc_alpha"] = args.bc_alpha
        model_kwargs["_preset"] = preset_name
    else:
        model_kwargs = hp
        model_kwargs["policy_kwargs"] = policy_kwargs
    if args.learning_starts is not None:
        model_kwargs["learning_starts"] = args.learning_starts
    if args.buffer_size is not None:
        model_kwargs["buffer_size"] = args.buffer_size
    return model_kwargs, n_timesteps, n_envs


def _next_run_dir(root: Path, env_id: str) -> Path:
    root.mkdir(parents=True, exist_ok=True)
    n = 1 + max([int(p.name.rsplit("_", 1)[1]) for p in root.glob(f"{env_id}_*") if p.name.rsplit("_", 1)[1].isdigit()]
                or [0])
    run = root / f"{env_id}_{n}"
    run.mkdir()
    return run


def _versions() -> dict[str, str]:
    import stable_baselines3
    import torch

    versions = {
        "sb3_colregs": sb3_colregs.__version__,
        "stable_baselines3": stable_baselines3.__version__,
        "torch": torch.__version__,
        "gymnasium": gym.__version__,
        "numpy": np.__version__,
        "python": platform.python_version(),
    }
    return {k: str(v) for k, v in versions.items()}


def main(argv: Sequence[str] | None = None) -> Path:
    """Run the CLI; returns the path of the final model zip."""
    args = parse_args(argv)
    import torch
    from stable_baselines3 import SAC
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback, EvalCallback
    from stable_baselines3.common.logger import configure

    from sb3_colregs.tesac import TESAC
    from sb3_colregs.tesac.callbacks import PAPER_PHASES, CurriculumCallback

    if args.threads:
        torch.set_num_threads(args.threads)
    try:
        model_kwargs, n_timesteps, n_envs = resolve_model_kwargs(args)
    except ValueError as exc:
        raise SystemExit(f"error: {exc}") from exc
    preset_name = model_kwargs.pop("_preset", None)
    env_kwargs = dict(args.env_kwargs)
    if args.curriculum:
        if not 1 <= args.curriculum_start <= len(PAPER_PHASES):
            n = len(PAPER_PHASES)
            raise SystemExit(f"error: --curriculum-start must be in 1..{n}, got {args.curriculum_start}")
        env_kwargs.setdefault("scenario", PAPER_PHASES[args.curriculum_start - 1].scenario)

    run_dir = _next_run_dir(Path(args.log_folder) / args.algo, args.env)
    flatten = args.algo == "sac"
    # Fail fast: one env reset and the model construction happen before anything is trained.
    try:
        env = build_vec_env(args.env, n_envs, args.seed, env_kwargs, str(run_dir / "monitor"), flatten, args.vec_env)
        eval_env = build_vec_env(args.env, 1, args.seed + 1_000_000, env_kwargs, None, flatten, "dummy")
    except Exception as exc:
        raise SystemExit(f"error: could not create {args.env} with {env_kwargs}: {exc}") from exc
    (run_dir / "monitor").mkdir(exist_ok=True)
    algo_cls = TESAC if args.algo == "tesac" else SAC
    policy = model_kwargs.pop("policy", "MultiInputPolicy" if args.algo == "tesac" else "MlpPolicy")
    try:
        if args.load is not None:
            # Architecture and hyperparameters come from the checkpoint; the replay buffer starts empty.
            model = algo_cls.load(args.load, env=env, device=args.device, verbose=args.verbose,
                                  buffer_size=model_kwargs.get("buffer_size", 300_000))
        else:
            model = algo_cls(policy, env, seed=args.seed, device=args.device, verbose=args.verbose, **model_kwargs)
    except (TypeError, ValueError) as exc:
        env.close()
        raise SystemExit(f"error: invalid hyperparameters or checkpoint for {args.algo}: {exc}") from exc
    model.set_logger(configure(str(run_dir), ["stdout", "csv"] if args.verbose else ["csv"]))
    demo_stats = None
    if args.demo_episodes:
        from sb3_colregs.tesac.demonstrations import seed_replay_buffer

        demo_env = gym.make(args.env, **env_kwargs).unwrapped
        demo_stats = seed_replay_buffer(model, demo_env, args.demo_episodes, seed=args.seed + 3_000_000)
        if args.bc_steps:
            from sb3_colregs.tesac.demonstrations import pretrain_actor

            losses = pretrain_actor(model, args.bc_steps, batch_size=model.batch_size)
            demo_stats.update(bc_steps=args.bc_steps, bc_loss_first=losses[0],
                              bc_loss_last=float(np.mean(losses[-50:])))
        if args.critic_warmup:
            from sb3_colregs.tesac.demonstrations import pretrain_critic

            losses = pretrain_critic(model, args.critic_warmup, batch_size=model.batch_size)
            demo_stats.update(critic_warmup=args.critic_warmup, critic_loss_last=float(np.mean(losses[-50:])))
        print(f"replay buffer seeded with {demo_stats}")

    config = {
        "command": " ".join([Path(sys.executable).name, "-m", "sb3_colregs.train", *(argv or sys.argv[1:])]),
        "algo": args.algo,
        "env": args.env,
        "env_kwargs": env_kwargs,
        "preset": preset_name,
        "encoder": args.encoder,
        "seed": args.seed,
        "n_timesteps": n_timesteps,
        "n_envs": n_envs,
        "curriculum": args.curriculum,
        "curriculum_start": args.curriculum_start,
        "load": args.load,
        "demo_episodes": args.demo_episodes,
        "bc_steps": args.bc_steps,
        "critic_warmup": args.critic_warmup,
        "bc_alpha": args.bc_alpha,
        "demonstrations": demo_stats,
        "hyperparams_file": args.hp_path,
        "model_kwargs": {k: (v if isinstance(v, (int, float, str, bool, type(None))) else repr(v))
                         for k, v in model_kwargs.items()},
        "versions": _versions(),
    }
    (run_dir / "config.yml").write_text(yaml.safe_dump(config, sort_keys=False), encoding="utf-8")

    callbacks = []
    if args.save_freq:
        callbacks.append(CheckpointCallback(max(args.save_freq // n_envs, 1), str(run_dir / "checkpoints"),
                                            name_prefix=args.algo))
    if args.eval_freq:
        callbacks.append(EvalCallback(eval_env, n_eval_episodes=args.eval_episodes,
                                      eval_freq=max(args.eval_freq // n_envs, 1), log_path=str(run_dir),
                                      best_model_save_path=str(run_dir), deterministic=True, verbose=args.verbose))
    if args.curriculum:
        cur_eval = build_vec_env(args.env, 1, args.seed + 2_000_000, env_kwargs, None, flatten, "dummy")
        cur_freq = max((args.eval_freq or 10_000) // n_envs, 1)
        callbacks.append(CurriculumCallback(cur_eval, PAPER_PHASES[args.curriculum_start - 1:], eval_freq=cur_freq,
                                            n_eval_episodes=args.eval_episodes, log_path=run_dir,
                                            verbose=args.verbose))

    start = time.perf_counter()
    try:
        # A loaded model restarts its step counter: learning_starts refills the (empty) replay buffer first.
        model.learn(n_timesteps, callback=CallbackList(callbacks), progress_bar=args.progress)
    except BaseException:
        model.save(run_dir / "interrupted.zip")
        print(f"training stopped; model saved to {run_dir / 'interrupted.zip'}", file=sys.stderr)
        raise
    finally:
        env.close()
        eval_env.close()
    elapsed = time.perf_counter() - start
    final = run_dir / f"{args.env}.zip"
    model.save(final)
    summary = {"training_time_s": elapsed, "timesteps": int(model.num_timesteps), "model": str(final)}
    (run_dir / "summary.json").write_text(json.dumps(summary, indent=2), encoding="utf-8")
    print(f"Saved final model to {final}")
    return final


if __name__ == "__main__":
    main()
