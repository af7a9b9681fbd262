"""Evaluate team policies against named opponents: ``python -m sb3_colregs.evaluate_team``.

Each ``--learner`` (a model zip, ``random`` or a heuristic of the learning side) plays ``--episodes`` seeded
episodes against each ``--opponents`` heuristic; the table gives win / loss / draw rates with 95 % Wilson
intervals, and ``--out`` writes them as JSON (:func:`sb3_colregs.teams_training.evaluation.evaluate_team`).
Reset seeds are ``--seed + i``, as in the training evaluations and the shipped checkpoint's card.

``python -m sb3_colregs.evaluate --env <team id> --controller ... --opponents ...`` is the full team path of the
evaluation harness: the same rates per learner and opponent plus collisions, compliance, energy and episode length
as ``results.md`` / ``results.json`` / ``results.csv``, every episode written as it ends, a win-rate plot and
episode pictures (its module docstring, "Team tasks").
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from pathlib import Path


def _pct(x: dict) -> str:
    lo, hi = x["ci95"]
    return f"{100 * x['rate']:5.1f} [{100 * lo:4.1f}, {100 * hi:5.1f}]"


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m sb3_colregs.evaluate_team", description=__doc__)
    parser.add_argument("--task", default="ColregsAreaDefense2v2-v0", help="team task or registered id")
    parser.add_argument("--learner", nargs="+", required=True, help="model zips, 'random' or heuristic names")
    parser.add_argument("--opponents", nargs="+", required=True, help="heuristics or model zips of the other side")
    parser.add_argument("--episodes", type=int, default=30, help="episodes per learner and opponent")
    parser.add_argument("--seed", type=int, default=1000, help="reset seed of episode 0 (held out from training)")
    parser.add_argument("--env-kwargs", type=json.loads, default={}, help="JSON: make_team_env options")
    parser.add_argument("--threads", type=int, default=1, help="torch intra-op threads")
    parser.add_argument("--held-out", nargs="*", default=[],
                        help="opponents not met in training: prints the strategy degradation against them")
    parser.add_argument("--out", default=None, help="JSON file of the results")
    args = parser.parse_args(argv)

    from sb3_colregs.teams_training.evaluation import evaluate_team, learner_policy, strategy_degradation

    if any(spec.endswith(".zip") for spec in args.learner):
        import torch

        torch.set_num_threads(args.threads)
    results = {}
    print(f"{'learner':<28} {'opponent':<14} {'win % [95% CI]':<22} {'loss %':<22} {'draw %':<22}")
    for spec in args.learner:
        res = evaluate_team(learner_policy(spec, args.seed), args.task, args.opponents, args.episodes, args.seed,
                            **args.env_kwargs)
        results[spec] = res
        for opp, r in res.items():
            print(f"{Path(spec).name:<28} {opp:<14} {_pct(r['win']):<22} {_pct(r['loss']):<22} {_pct(r['draw']):<22}")
        seen = [o for o in args.opponents if o not in args.held_out]
        if args.held_out and seen:
            d = strategy_degradation(res, seen, args.held_out)
            res["strategy_degradation"] = d
            print(f"{Path(spec).name:<28} win rate seen {100 * d['seen_win_rate']:.1f} %, held out "
                  f"{100 * d['unseen_win_rate']:.1f} %: drop {100 * d['drop']:.1f} points")
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(json.dumps({"task": args.task, "episodes": args.episodes, "seed": args.seed,
                                              "env_kwargs": args.env_kwargs, "results": results}, indent=1),
                                  encoding="utf-8")


if __name__ == "__main__":
    main()
