"""Reward-weight study CLI: ``python -m sb3_colregs.tune`` (Optuna;
``docs/design.md`` "Optuna reproduces the reward-weight grid search").

Each trial picks the weights α, β, γ of :class:`~sb3_colregs.envs.reward.RewardConfig` (safety, compliance,
efficiency; Chen et al. 2025, Sec. 3.4.1), trains TE-SAC for ``--n-timesteps`` steps on every ``--seeds`` seed
and evaluates each model on held-out episodes. The reward itself depends on the weights, so it cannot rank
trials; the objective is weight-independent (see :func:`sb3_colregs.training.objective_value`)::

    J = S · C − U

* S — success rate: evaluation episodes that reached the goal;
* U — unsafe rate: evaluation episodes that ended in a collision with a vessel or on land;
* C — COLREGs compliance rate: compliant encounters / encounters with a role, pooled over the encounters of all
  evaluation episodes (:func:`sb3_colregs.envs.metrics.pooled_compliance_rate`, the project's one definition:
  an episode with three encounters weighs three times one with a single encounter); 1 when no episode had an
  encounter (no rule could be broken).

S, U and C are pooled over all evaluation episodes of all seeds (S and U: equal episode counts per seed, so
also the mean of the per-seed rates); J lies in [−1, 1]. Every component, the per-seed values and the saved
model paths are stored as trial user attributes.

Samplers: ``grid`` (default) is the paper's grid search. The paper does not give its grid; we use
:data:`~sb3_colregs.training.DEFAULT_GRID` (α ∈ {1.0, 1.5, 2.0}, β ∈ {0.5, 1.0}, γ ∈ {0.1, 0.3, 0.5}: 18 points
around its chosen α = 1.5, β = 1.0, γ = 0.3), changeable with ``--grid-alpha/--grid-beta/--grid-gamma``. ``tpe``
samples the continuous ranges :data:`~sb3_colregs.training.SEARCH_RANGES` (which contain the grid, so one study
may mix both).

Evaluation: training env ``i`` of seed ``s`` is seeded ``s + i``; the evaluation env ``EVAL_SEED_OFFSET + s``
(as ``python -m sb3_colregs.train`` does), so its scenarios come from a different random stream than the
training episodes. It uses the paper's default reward weights, which makes the stored ``eval_mean_reward`` one
scale across trials (informational; not part of J).

Bookkeeping: ``--storage`` is an Optuna RDB URL (``sqlite:///study.db``); ``--trials N`` is the number of
finished trials the study should have, so re-running the same command resumes it and runs only the missing
ones. The study stores its configuration and refuses to resume with a different one (env, seeds, budget,
preset, hyperparameters). A trial that raises is recorded as FAIL with its error (user attrs ``error``,
``traceback``) and counts as finished; the study goes on. A trial interrupted by Ctrl-C, or left RUNNING by a
killed process (detected by Optuna's heartbeat once it is older than
:data:`~sb3_colregs.training.optuna_study.GRACE_PERIOD_S`), is re-queued with the same weights when the study is
resumed. ``DIR/trials.csv``, ``DIR/best.json`` and a rich table are written at the end of every invocation;
models are kept in ``DIR/models/``.

This module only parses the command line; the study is :func:`sb3_colregs.training.run_study`.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym

from sb3_colregs.training import (
    DEFAULT_GRID,
    SetupError,
    TuneConfig,
    default_hyperparams_path,
    load_hyperparams,
    run_study,
)
from sb3_colregs.training.optuna_study import GRACE_PERIOD_S, HEARTBEAT_INTERVAL_S, SAMPLERS
from sb3_colregs.training.weights_study import WEIGHTS, grid_values

__all__ = ["main", "parse_args"]


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    """Parse and validate the command line; nothing is trained before every check has passed.

    :param argv: the arguments (default ``sys.argv[1:]``).
    :return: the namespace, with ``cfg`` (the :class:`~sb3_colregs.training.TuneConfig`) and ``grid`` (the grid
        values per weight) added.
    """
    p = argparse.ArgumentParser(prog="python -m sb3_colregs.tune", description=__doc__.split("\n\n")[0])
    p.add_argument("--env", default="ColregsCrossing-v0", help="registered env id (default ColregsCrossing-v0)")
    p.add_argument("--trials", type=int, required=True, help="finished trials the study should have (resumable)")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], help="training seeds per trial (default 0 1 2)")
    p.add_argument("--n-timesteps", type=int, required=True, help="training steps per seed")
    p.add_argument("--eval-episodes", type=int, default=20, help="held-out evaluation episodes per seed")
    p.add_argument("--storage", required=True,
                   help="Optuna storage: an RDB URL (sqlite:///study.db, postgresql+psycopg2://user@host/db) or "
                        "journal:PATH (journal file)")
    p.add_argument("--study-name", required=True)
    p.add_argument("--out", required=True, help="folder for trials.csv, best.json and models/")
    p.add_argument("--sampler", choices=SAMPLERS, default="grid")
    p.add_argument("--sampler-seed", type=int, default=0,
                   help="sampler seed (grid: only the study's first run's seed is used, see the docs)")
    for name in WEIGHTS:
        p.add_argument(f"--grid-{name}", type=float, nargs="+", default=None,
                       help=f"grid values of {name} (default {' '.join(map(str, DEFAULT_GRID[name]))})")
    p.add_argument("--preset", default="cpu", help="TE-SAC preset: cpu or paper (default cpu)")
    p.add_argument("--hyperparams", default=None, help="rl-zoo3-style YAML (default hyperparams/tesac.yml)")
    p.add_argument("--env-kwargs", default=None, help="JSON dict for gymnasium.make (not 'reward')")
    p.add_argument("--learning-starts", type=int, default=None)
    p.add_argument("--buffer-size", type=int, default=None)
    p.add_argument("--n-envs", type=int, default=None)
    p.add_argument("--device", default="auto")
    p.add_argument("--threads", type=int, default=1, help="torch threads (default 1; 0 = torch default)")
    p.add_argument("--n-workers", type=int, default=1,
                   help="worker processes on this machine (default 1); run the same command on other machines "
                        "with the same --storage to add workers there")
    p.add_argument("--heartbeat-interval", type=int, default=HEARTBEAT_INTERVAL_S,
                   help=f"s between trial heartbeats (RDB storages; default {HEARTBEAT_INTERVAL_S})")
    p.add_argument("--grace-period", type=int, default=GRACE_PERIOD_S,
                   help=f"s without a heartbeat before a trial counts as killed and is retried once "
                        f"(default {GRACE_PERIOD_S})")
    args = p.parse_args(argv)

    if args.trials < 1:
        p.error(f"--trials must be >= 1, got {args.trials}")
    if args.threads < 0:
        p.error("--threads must be >= 0")
    if "://" not in args.storage and not (args.storage.startswith("journal:") and len(args.storage) > 8):
        p.error(f"--storage must be an Optuna RDB URL such as sqlite:///study.db or journal:PATH, got "
                f"{args.storage!r}")
    if args.n_workers < 1:
        p.error(f"--n-workers must be >= 1, got {args.n_workers}")
    if args.heartbeat_interval < 1 or args.grace_period <= args.heartbeat_interval:
        p.error("--heartbeat-interval must be >= 1 and --grace-period larger than it, got "
                f"{args.heartbeat_interval} and {args.grace_period}")
    if not args.study_name.strip():
        p.error("--study-name must not be empty")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        p.error(f"--out {out} exists and is not a folder")
    env_kwargs: Any = {}
    if args.env_kwargs is not None:
        try:
            env_kwargs = json.loads(args.env_kwargs)
        except json.JSONDecodeError as exc:
            p.error(f"--env-kwargs is not JSON: {exc}")
        if not isinstance(env_kwargs, dict):
            p.error("--env-kwargs must be a JSON object")
    args.grid = {}
    for name in WEIGHTS:
        try:
            args.grid[name] = grid_values(name, getattr(args, f"grid_{name}"))
        except ValueError as exc:
            p.error(f"--grid-{name}: {exc}")
    try:
        hp_path = Path(args.hyperparams) if args.hyperparams else default_hyperparams_path("tesac")
        try:
            hp = load_hyperparams(hp_path, args.env) if args.env in gym.registry else {}
        except ValueError as exc:
            raise ValueError(f"--hyperparams: {exc}") from exc
        args.cfg = TuneConfig(env_id=args.env, seeds=tuple(args.seeds), n_timesteps=args.n_timesteps,
                              eval_episodes=args.eval_episodes, preset=args.preset, env_kwargs=env_kwargs,
                              hyperparams=hp, learning_starts=args.learning_starts, buffer_size=args.buffer_size,
                              n_envs=args.n_envs)
    except ValueError as exc:
        p.error(str(exc))
    return args


def main(argv: Sequence[str] | None = None) -> Any:
    """Run (or resume) the study; returns the ``optuna.Study``.

    :param argv: the arguments (default ``sys.argv[1:]``).
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parse_args(argv)
    study_kwargs = dict(storage=args.storage, study_name=args.study_name, out=Path(args.out), trials=args.trials,
                        sampler=args.sampler, sampler_seed=args.sampler_seed, grid=args.grid, device=args.device,
                        threads=args.threads, heartbeat_interval=args.heartbeat_interval,
                        grace_period=args.grace_period)
    workers: list[subprocess.Popen] = []
    try:
        if args.n_workers > 1:
            # Create the study and enqueue the grid once, then start the other workers on it.
            run_study(args.cfg, prepare_only=True, **study_kwargs)
            child = [sys.executable, "-m", "sb3_colregs.tune", *_without_n_workers(argv), "--n-workers", "1"]
            workers = [subprocess.Popen(child) for _ in range(args.n_workers - 1)]
        study = run_study(args.cfg, **study_kwargs)
    except SetupError as exc:
        raise SystemExit(f"error: {exc}") from exc
    finally:
        codes = [w.wait() for w in workers]
    if any(codes):
        print(f"worker exit codes: {codes}", file=sys.stderr)
    if workers:
        from sb3_colregs.training import write_results

        write_results(study, Path(args.out), args.cfg)  # every worker's trials, now that all have finished
    return study


def _without_n_workers(argv: list[str]) -> list[str]:
    out, skip = [], False
    for a in argv:
        if skip:
            skip = False
        elif a == "--n-workers":
            skip = True
        elif not a.startswith("--n-workers="):
            out.append(a)
    return out


if __name__ == "__main__":
    main()
