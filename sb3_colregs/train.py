"""Training CLI: ``python -m sb3_colregs.train --algo tesac``.

Trains TE-SAC (:class:`sb3_colregs.tesac.TESAC` with the GAT + Transformer extractor) or the plain-SAC
baseline (``--algo sac``: an MLP on the flattened observation window) on a ColregsNav environment, with
evaluation and checkpoint callbacks and, optionally, the paper's curriculum. Hyperparameters come from
``hyperparams/<algo>.yml`` (rl-zoo3 layout, one entry per env id) and the ``--preset``.

Everything is validated before any training starts (arguments, the hyperparameter file, one env reset, the
model construction). Results land in ``<log-folder>/<algo>/<env-id>_<n>/``: ``config.yml`` (the resolved
configuration and versions), ``monitor/`` (episode CSVs), ``progress.csv``, ``evaluations.npz`` and
``best_model.zip`` (EvalCallback), ``checkpoints/`` and the final ``<env-id>.zip``, whose path is printed.
An exception or Ctrl-C during training saves ``interrupted.zip`` first, so finished work is never lost; the first
Ctrl-C or SIGTERM during training stops at the end of the current rollout, a second one at once.

Resuming: ``--save-replay-buffer`` writes a resume bundle ``<name>.resume`` next to every checkpoint,
``interrupted.zip`` and the final zip (replay buffer with its priorities, demonstrations, curriculum state,
random states, the envs' current episodes). ``--resume RUN_DIR_OR_ZIP`` continues that run (a run folder: its
latest bundle): the step counter, the schedules, the replay buffer and the curriculum phase go on where they were
and only the remaining steps of ``--n-timesteps`` are trained, into a new run folder that records
``resumed_from``. The run's own options are used; flags given with ``--resume`` may change the budget, logging,
evaluation, saving and the device (``sb3_colregs.training.RESUME_FREE_FIELDS``), any other flag must repeat the
run's value. ``--load`` stays what it was: a new run (step 0, empty buffer) from a zip's weights.

This module only turns the command line into a :class:`sb3_colregs.training.TrainConfig`; the recipe is
:func:`sb3_colregs.training.train`.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from dataclasses import fields
from pathlib import Path
from typing import Any

from sb3_colregs.tesac.demonstrations import BC_LOSSES
from sb3_colregs.training import (
    ALGOS,
    DEMO_CONTROLLERS,
    ENCODERS,
    RESUME_FREE_FIELDS,
    VEC_ENVS,
    SetupError,
    TrainConfig,
    TrainConfigError,
    find_resume_point,
    train,
)

#: Flag of each TrainConfig field, for the messages of TrainConfigError (the rest is ``--<field-with-dashes>``).
FLAGS: dict[str, str] = {
    **{f.name: "--" + f.name.replace("_", "-") for f in fields(TrainConfig)},
    "env_id": "--env",
    "prioritized_replay": "--no-per",
    "no_per": "--no-per",
}
#: TrainConfig field of each argparse destination that is not the field's own name.
_FIELD_OF_DEST = {"env": "env_id", "no_per": "prioritized_replay"}


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (one flag per :class:`~sb3_colregs.training.TrainConfig` field, same defaults)."""
    p = argparse.ArgumentParser(prog="python -m sb3_colregs.train", description=__doc__.split("\n\n")[0])
    p.add_argument("--algo", choices=ALGOS, required=True, help="tesac (GAT+Transformer SAC with PER) or sac (MLP)")
    p.add_argument("--env", default="ColregsStatic-v0", help="registered env id (default ColregsStatic-v0)")
    p.add_argument("--preset", default=None, help="extractor/SAC preset for tesac: cpu or paper (default: YAML)")
    p.add_argument("--encoder", choices=ENCODERS, default=None, help="temporal encoder ablation (tesac only)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--n-timesteps", type=int, default=None, help="training steps (default: YAML)")
    p.add_argument("--n-envs", type=int, default=None, help="parallel envs (default: YAML or 1)")
    p.add_argument("--vec-env", choices=VEC_ENVS, default="auto")
    p.add_argument("--log-folder", default="logs")
    p.add_argument("--hyperparams", default=None, help="rl-zoo3-style YAML (default hyperparams/<algo>.yml)")
    p.add_argument("--eval-freq", type=int, default=10_000, help="evaluate every N env steps (0 = never)")
    p.add_argument("--eval-episodes", type=int, default=20)
    p.add_argument("--save-freq", type=int, default=50_000, help="checkpoint every N env steps (0 = never)")
    p.add_argument("--curriculum", action="store_true", help="paper Table 4 curriculum (starts at 'static')")
    p.add_argument("--curriculum-start", type=int, default=1,
                   help="curriculum phase to start in (1 = static, 2 = dynamic, 3 = encounters), e.g. after --load")
    p.add_argument("--load", default=None,
                   help="start a new run from this checkpoint's weights (.zip of the same --algo; step 0, empty "
                        "replay buffer)")
    p.add_argument("--resume", default=None, metavar="RUN_DIR_OR_ZIP",
                   help="continue a run saved with --save-replay-buffer: a checkpoint zip or a run folder (its "
                        "latest resume bundle); the run's options are reused")
    p.add_argument("--save-replay-buffer", action="store_true",
                   help="write a resume bundle (replay buffer, priorities, curriculum, random states) next to every "
                        "checkpoint, interrupted.zip and the final zip, for --resume")
    p.add_argument("--demo-episodes", type=int, default=0,
                   help="seed the replay buffer with N noisy demonstration episodes (tesac only; off by default; "
                        "spread over the --n-envs envs)")
    p.add_argument("--demo-controller", choices=DEMO_CONTROLLERS, default="route",
                   help="demonstrator of --demo-episodes: route (D* Lite route follower, default) or a classical "
                        "controller, e.g. colregs (the rule-based COLREGs expert)")
    p.add_argument("--bc-alpha", type=float, default=None,
                   help="TD3+BC-style actor regulariser towards the demonstrations with this α (e.g. 2.5; needs "
                        "--demo-episodes)")
    p.add_argument("--critic-warmup", type=int, default=0,
                   help="critic-only SAC steps on the demonstrations after --bc-steps (needs --demo-episodes)")
    p.add_argument("--bc-steps", type=int, default=0,
                   help="behaviour-clone the demonstrations into the actor for N steps before SAC (needs "
                        "--demo-episodes)")
    p.add_argument("--dagger-rounds", type=int, default=0,
                   help="DAgger rounds after --bc-steps: the cloned actor drives, the --demo-controller labels its "
                        "states, the actor is cloned again on all labelled data (needs --bc-steps)")
    p.add_argument("--dagger-episodes", type=int, default=0,
                   help="episodes per DAgger round (default: --demo-episodes)")
    p.add_argument("--dagger-beta", type=float, default=0.5,
                   help="probability that a step of DAgger round 1 executes the demonstrator's action; round i "
                        "uses beta**i (default 0.5)")
    p.add_argument("--bc-labels", choices=("executed", "clean"), default="executed",
                   help="cloning targets on the demonstrations: the executed (noisy) actions, default, or the "
                        "demonstrator's clean actions")
    p.add_argument("--bc-loss", choices=BC_LOSSES, default="nll",
                   help="cloning loss: the likelihood under the actor's squashed Gaussian (default), or the squared "
                        "error of the deterministic action with the spread fitted by likelihood (mean held)")
    p.add_argument("--no-per", action="store_true", help="uniform replay instead of PER (ablation)")
    p.add_argument("--learning-starts", type=int, default=None)
    p.add_argument("--buffer-size", type=int, default=None)
    p.add_argument("--device", default="auto")
    p.add_argument("--threads", type=int, default=1,
                   help="torch threads (default 1: on a 2-core machine shared with the env, more threads are slower; "
                        "0 = torch default)")
    p.add_argument("--env-kwargs", default=None, help='JSON dict passed to gymnasium.make, e.g. \'{"case": 5}\'')
    p.add_argument("--obs-noise", type=float, default=0.0, metavar="EPS",
                   help="perturb the training envs' observations by EPS (observation units: 0.05 = 50 m, 0.5 m/s; "
                        "sb3_colregs.envs.perturbation); 0 = none (default)")
    p.add_argument("--obs-noise-kind", choices=("gaussian", "uniform", "worst_case"), default="gaussian",
                   help="gaussian (σ = EPS), uniform (±EPS) or worst_case (bounded sign steps of size EPS)")
    p.add_argument("--obs-noise-model", default=None, metavar="ZIP",
                   help="with worst_case: the checkpoint whose critic the steps attack (FGSM); default random signs")
    p.add_argument("--progress", action="store_true", help="rich progress bar")
    p.add_argument("-v", "--verbose", type=int, default=1)
    return p


def parse_args(argv: Sequence[str] | None = None) -> TrainConfig:
    """Parse and validate the command line (raises ``SystemExit`` with a message on bad input).

    :param argv: the arguments (default ``sys.argv[1:]``).
    :return: the run's :class:`~sb3_colregs.training.TrainConfig`.
    """
    p = build_parser()
    args = p.parse_args(argv)
    env_kwargs: Any = {}  # TrainConfig checks that it is a JSON object
    if args.env_kwargs is not None:
        try:
            env_kwargs = json.loads(args.env_kwargs)
        except json.JSONDecodeError as exc:
            p.error(f"--env-kwargs is not JSON: {exc}")
    values: dict[str, Any] = dict(
        algo=args.algo, env_id=args.env, preset=args.preset, encoder=args.encoder, seed=args.seed,
        n_timesteps=args.n_timesteps, n_envs=args.n_envs, vec_env=args.vec_env, log_folder=Path(args.log_folder),
        hyperparams=args.hyperparams, eval_freq=args.eval_freq, eval_episodes=args.eval_episodes,
        save_freq=args.save_freq, curriculum=args.curriculum, curriculum_start=args.curriculum_start,
        load=args.load, demo_episodes=args.demo_episodes, demo_controller=args.demo_controller,
        bc_alpha=args.bc_alpha,
        critic_warmup=args.critic_warmup, bc_steps=args.bc_steps,
        dagger_rounds=args.dagger_rounds, dagger_episodes=args.dagger_episodes, dagger_beta=args.dagger_beta,
        bc_labels=args.bc_labels, bc_loss=args.bc_loss, prioritized_replay=not args.no_per,
        learning_starts=args.learning_starts, buffer_size=args.buffer_size, device=args.device,
        threads=args.threads, env_kwargs=env_kwargs, progress=args.progress, verbose=args.verbose,
        save_replay_buffer=args.save_replay_buffer, resume=args.resume, obs_noise=args.obs_noise,
        obs_noise_kind=args.obs_noise_kind, obs_noise_model=args.obs_noise_model,
    )
    if args.resume is not None:
        values = _resumed_values(p, argv, values)
    try:
        return TrainConfig(**values)
    except TrainConfigError as exc:
        p.error(exc.render(FLAGS))
        raise  # p.error exits; this keeps type checkers from seeing a path without a return value


def _resumed_values(p: argparse.ArgumentParser, argv: Sequence[str] | None, values: dict[str, Any]) -> dict[str, Any]:
    """The resumed run's own options with the flags given on this command line; argparse errors for flags that
    contradict it (outside ``RESUME_FREE_FIELDS``) and for a missing or unusable bundle."""
    if values["load"] is not None:
        p.error("--resume and --load exclude each other: --load starts a new run from a checkpoint's weights, "
                "--resume continues the run that saved it")
    try:
        point = find_resume_point(values["resume"])
    except SetupError as exc:
        p.error(f"--resume: {exc}")
    # Which flags were given: the same parser with every default suppressed leaves only those in the namespace.
    given_parser = build_parser()
    for action in given_parser._actions:  # set_defaults(SUPPRESS) would not do: argparse converts string defaults
        action.default = argparse.SUPPRESS
    given = {_FIELD_OF_DEST.get(dest, dest) for dest in vars(given_parser.parse_args(argv))}
    # A field the bundle does not record is newer than the run, which therefore ran with its default.
    recorded = {**{f.name: f.default for f in fields(TrainConfig) if f.name not in point.config
                   and isinstance(f.default, (str, int, float, bool, type(None)))}, **point.config}
    for name in sorted(given - set(RESUME_FREE_FIELDS)):
        if json.loads(json.dumps(values[name], default=str)) != json.loads(json.dumps(recorded.get(name))):
            if name == "prioritized_replay":  # only --no-per can be given, so the run used PER
                p.error("--resume: --no-per differs from the run being resumed, which used prioritized replay")
            p.error(f"--resume: {FLAGS[name]} {values[name]!r} differs from the run being resumed "
                    f"({recorded.get(name)!r}); leave it out to continue with the run's own")
    # The bundle found, not the folder: a checkpoint written meanwhile does not change what is resumed.
    return {**recorded, **{name: values[name] for name in given if name in RESUME_FREE_FIELDS},
            "resume": point.bundle}


def main(argv: Sequence[str] | None = None) -> Path:
    """Run the CLI; returns the path of the final model zip.

    :param argv: the arguments (default ``sys.argv[1:]``).
    """
    config = parse_args(argv)
    command = " ".join([Path(sys.executable).name, "-m", "sb3_colregs.train", *(argv or sys.argv[1:])])
    try:
        result = train(config, command=command)
    except SetupError as exc:
        raise SystemExit(f"error: {exc}") from exc
    print(f"Saved final model to {result.model_path}")
    return result.model_path


if __name__ == "__main__":
    main()
