"""Heuristic-vs-heuristic baselines of a team task: win / loss / draw rates with 95 % Wilson intervals.

    python benchmarks/team_baseline.py --task area_defense --n-blue 2 --n-red 2 --episodes 20 \\
        --out benchmarks/results/teams

Every blue heuristic of the task (plus ``random``: uniform actions) plays every red heuristic on the same seeded
episodes (episode i of every pairing is ``reset(seed=seed + i)``: the same layout and neutral traffic). The blue
side drives the env's agents through ``policy.act(env.team_view("blue"), rng)``, the red side is the env's
opponent. Rates are blue's. Writes ``baseline_<task>_<n>v<m>.json`` (per pairing: counts, rates, Wilson intervals,
mean collisions, compliance towards neutrals, energy, duration; per episode: seed, outcome, reason) and ``.md``,
prints the markdown, and pictures one episode (``--picture BLUE:RED``, seed ``--seed``) as a PNG.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from sb3_colregs.envs.metrics import pooled_compliance_rate
from sb3_colregs.teams import heuristics_for, make_heuristic, make_team_env, outcome_rates
from sb3_colregs.teams.plot import save_team_episode_plot


class RandomTeam:
    """Uniform random actions from the generator it is given (a chance baseline)."""

    name = "random"

    def act(self, view: Any, rng: np.random.Generator) -> dict[str, np.ndarray]:
        return {a: rng.uniform(-1.0, 1.0, 2).astype(np.float32) for a in view.agents}


def _blue(name: str) -> Any:
    return RandomTeam() if name == "random" else make_heuristic(name)


def run_episode(env: Any, blue: Any, seed: int) -> Any:
    """One episode of ``blue`` against the env's opponent; returns the env (ended)."""
    env.reset(seed=seed)
    rng = np.random.default_rng(seed + 1_000_003)  # the blue side's own draws (random); the env keeps its own
    reset = getattr(blue, "reset", None)
    if callable(reset):
        reset(env.team_view("blue"), rng)
    while env.agents:
        env.step(blue.act(env.team_view("blue"), rng))
    return env


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--task", default="area_defense")
    p.add_argument("--n-blue", type=int, default=2)
    p.add_argument("--n-red", type=int, default=2)
    p.add_argument("--episodes", type=int, default=20)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--time-limit", type=float, default=600.0)
    p.add_argument("--blue", nargs="*", default=None, help="blue heuristics (default: all of the task + random)")
    p.add_argument("--red", nargs="*", default=None, help="red heuristics (default: all of the task)")
    p.add_argument("--picture", default=None, help="BLUE:RED pairing to picture (episode --seed)")
    p.add_argument("--opt", action="append", default=[], metavar="KEY=VALUE",
                   help="more make_team_env options, numbers parsed as floats (e.g. red_speed=8)")
    p.add_argument("--out", type=Path, default=Path("benchmarks/results/teams"))
    args = p.parse_args()

    blues = args.blue or [*(h for h in heuristics_for(args.task, "blue") if h != "hold_course"), "random"]
    reds = args.red or [h for h in heuristics_for(args.task, "red") if h != "hold_course"]
    sizes = {"n_blue": args.n_blue, "n_red": args.n_red}
    opts = {k: _number(v) for k, v in (o.split("=", 1) for o in args.opt)}
    env = make_team_env(args.task, time_limit=args.time_limit, **sizes, **opts)
    results: dict[str, Any] = {"task": args.task, **sizes, "episodes": args.episodes, "seed": args.seed,
                               "time_limit": args.time_limit, "options": opts, "pairings": []}
    t0 = time.perf_counter()
    for b in blues:
        for r in reds:
            env.set_opponent(r)
            eps = []
            for i in range(args.episodes):
                run_episode(env, _blue(b), args.seed + i)
                m = env.episode_metrics().to_dict()
                m["seed"] = args.seed + i
                eps.append(m)
            rates = outcome_rates(eps)
            results["pairings"].append({
                "blue": b, "red": r, **rates,
                "collisions_per_episode": float(np.mean([e["collisions"] for e in eps])),
                "neutral_collisions": int(sum(e["neutral_collisions"] for e in eps)),
                "opponent_neutral_collisions": int(sum(e["opponent_neutral_collisions"] for e in eps)),
                "compliance_rate": pooled_compliance_rate(eps),
                "n_encounters": int(sum(e["n_encounters"] for e in eps)),
                "energy_mj": float(np.mean([e["energy_mj"] for e in eps])),
                "duration_s": float(np.mean([e["duration_s"] for e in eps])),
                "reasons": {k: sum(e["reason"] == k for e in eps) for k in sorted({e["reason"] for e in eps})},
                "per_episode": [{"seed": e["seed"], "outcome": e["outcome"], "reason": e["reason"]} for e in eps],
            })
            w = rates["win"]
            print(f"{b:>15} v {r:<12} win {w['k']:>2}/{rates['n']}  ({time.perf_counter() - t0:.0f} s)", flush=True)
    results["wall_s"] = time.perf_counter() - t0
    stem = f"baseline_{args.task}_{args.n_blue}v{args.n_red}" + "".join(f"_{k}{v:g}" for k, v in opts.items())
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / f"{stem}.json").write_text(json.dumps(results, indent=1))
    md = markdown(results)
    (args.out / f"{stem}.md").write_text(md)
    print(md)
    if args.picture:
        b, r = args.picture.split(":")
        env.set_opponent(r)
        run_episode(env, _blue(b), args.seed)
        path = save_team_episode_plot(args.out / f"episode_{args.task}_{b}_vs_{r}_seed{args.seed}.png", env)
        print(f"picture: {path} ({env.outcome()}, {env.reason})")


def _number(text: str) -> float | str:
    try:
        return float(text)
    except ValueError:
        return text


def _ci(x: dict[str, Any]) -> str:
    lo, hi = x["ci95"]
    return f"{100 * x['rate']:.0f} % [{100 * lo:.0f}, {100 * hi:.0f}]"


def markdown(results: dict[str, Any]) -> str:
    """The table of one baseline run (blue's win / loss / draw rates, 95 % Wilson intervals)."""
    opts = "".join(f", {k} = {v:g}" for k, v in results.get("options", {}).items())
    head = "| blue \\ red | win | loss | draw | collisions / ep. | COLREGs compliant (blue v neutrals) | main reasons |"
    lines = [f"{results['task']} {results['n_blue']} v {results['n_red']}{opts}, {results['episodes']} episodes per "
             f"pairing (seeds {results['seed']}..{results['seed'] + results['episodes'] - 1}), blue's rates:", "",
             head,
             "|---|---|---|---|---|---|---|"]
    for p in results["pairings"]:
        comp = "–" if p["compliance_rate"] is None else f"{100 * p['compliance_rate']:.0f} % of {p['n_encounters']}"
        top = ", ".join(f"{k} {v}" for k, v in sorted(p["reasons"].items(), key=lambda kv: -kv[1])[:3])
        lines.append(f"| {p['blue']} v {p['red']} | {_ci(p['win'])} | {_ci(p['loss'])} | {_ci(p['draw'])} | "
                     f"{p['collisions_per_episode']:.2f} | {comp} | {top} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main()
