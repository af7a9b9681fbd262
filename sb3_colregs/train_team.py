"""Train a TE-SAC team against the adversary pool: ``python -m sb3_colregs.train_team --task ... --out ...``.

A thin command line over :func:`sb3_colregs.teams_training.train_team` (README, "Team training").
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from pathlib import Path


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m sb3_colregs.train_team", description=__doc__)
    parser.add_argument("--task", default="ColregsAreaDefense2v2-v0", help="team task or registered id")
    parser.add_argument("--out", required=True, help="run folder (a folder with a pool/ resumes that pool)")
    parser.add_argument("--n-timesteps", type=int, default=60_000, help="timesteps (agent transitions)")
    parser.add_argument("--opponents", nargs="+", default=["direct_rush", "split_rush", "evasive"],
                        help="heuristics of the pool")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--preset", default="cpu")
    parser.add_argument("--n-copies", type=int, default=1)
    parser.add_argument("--checkpoint-freq", type=int, default=2500, help="vector steps between checkpoints")
    parser.add_argument("--snapshot-freq", type=int, default=0, help="timesteps between learner snapshots")
    parser.add_argument("--pfsp-p", type=float, default=2.0)
    parser.add_argument("--pfsp-floor", type=float, default=0.05)
    parser.add_argument("--env-kwargs", type=json.loads, default={}, help="JSON: make_team_env options")
    parser.add_argument("--sac-kwargs", type=json.loads, default={}, help="JSON: TESAC options")
    parser.add_argument("--threads", type=int, default=1, help="torch intra-op threads")
    parser.add_argument("--init-model", default=None,
                        help="start from this team model zip's weights (same spaces and network, e.g. 2 v 2 -> 5 v 5)")
    parser.add_argument("--curriculum", action="store_true",
                        help="team curriculum phases 2-4 (--task is then a task name, e.g. area_defense)")
    parser.add_argument("--eval-freq", type=int, default=5000, help="curriculum: vector steps between evaluations")
    parser.add_argument("--eval-episodes", type=int, default=5, help="curriculum: episodes per eval opponent")
    demo = parser.add_argument_group("demonstrations (README, Team training)")
    demo.add_argument("--demo-heuristic", default=None,
                      help="heuristic of the learning team's side that drives the demonstrations (e.g. zone_guard)")
    demo.add_argument("--demo-episodes", type=int, default=0, help="demonstration episodes in the replay buffer")
    demo.add_argument("--bc-steps", type=int, default=0, help="behaviour-cloning steps of the actor on them")
    demo.add_argument("--critic-warmup", type=int, default=0, help="critic steps on them after the cloning")
    demo.add_argument("--bc-alpha", type=float, default=None, help="TD3+BC-style actor pull towards them in SAC")
    demo.add_argument("--bc-loss", default="mse", help="cloning loss: mse (default) or nll")
    demo.add_argument("--dagger-rounds", type=int, default=0,
                      help="DAgger rounds after the cloning: the cloned team drives, the heuristic labels")
    demo.add_argument("--dagger-episodes", type=int, default=0, help="episodes per DAgger round (0: --demo-episodes)")
    demo.add_argument("--dagger-beta", type=float, default=0.5,
                      help="DAgger's beta of round 1 (round i follows the heuristic with probability beta**i)")
    args = parser.parse_args(argv)

    from sb3_colregs.teams_training.recipe import check_demo_options

    demo_options = dict(demo_heuristic=args.demo_heuristic, demo_episodes=args.demo_episodes,
                        bc_steps=args.bc_steps, critic_warmup=args.critic_warmup, bc_alpha=args.bc_alpha,
                        bc_loss=args.bc_loss, dagger_rounds=args.dagger_rounds, dagger_episodes=args.dagger_episodes,
                        dagger_beta=args.dagger_beta)
    if args.curriculum and any(v for k, v in demo_options.items() if k not in ("bc_loss", "dagger_beta")):
        parser.error("--demo-heuristic / --demo-episodes / --bc-steps / --critic-warmup / --bc-alpha / --dagger-*: "
                     "not with --curriculum")
    if args.init_model is not None and args.curriculum:
        parser.error("--init-model: not with --curriculum")
    if args.init_model is not None and not Path(args.init_model).is_file():
        parser.error(f"--init-model: no such file {args.init_model!r}")
    try:
        check_demo_options(args.task, args.env_kwargs, cli=True, **demo_options)
    except ValueError as exc:
        parser.error(str(exc))

    import torch

    from sb3_colregs.teams_training import TeamCurriculumCallback, team_phases, train_team, train_team_curriculum

    torch.set_num_threads(args.threads)
    if args.curriculum:
        curriculum = TeamCurriculumCallback(team_phases(args.task), eval_opponents=args.opponents,
                                            eval_freq=args.eval_freq, n_eval_episodes=args.eval_episodes,
                                            env_kwargs=args.env_kwargs, log_path=args.out)
        train_team_curriculum(args.out, args.n_timesteps, curriculum, args.opponents, seed=args.seed,
                              preset=args.preset, n_copies=args.n_copies, checkpoint_freq=args.checkpoint_freq,
                              pfsp_p=args.pfsp_p, pfsp_floor=args.pfsp_floor, env_kwargs=args.env_kwargs,
                              sac_overrides=args.sac_kwargs, verbose=1)
        return
    train_team(args.task, args.out, args.n_timesteps, args.opponents, seed=args.seed, preset=args.preset,
               n_copies=args.n_copies, checkpoint_freq=args.checkpoint_freq, snapshot_freq=args.snapshot_freq,
               pfsp_p=args.pfsp_p, pfsp_floor=args.pfsp_floor, env_kwargs=args.env_kwargs,
               sac_overrides=args.sac_kwargs, init_model=args.init_model, **demo_options)


if __name__ == "__main__":
    main()
