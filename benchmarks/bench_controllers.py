"""Benchmark of the classical controllers' decision time per call on the 5-ship crossing (paper Table 5).

    python benchmarks/bench_controllers.py [--episodes 2] [--steps 600] [--warmup 20]

For each controller (D* Lite + ORCA, D* Lite + DWA) and each of ``episodes`` seeded crossings
(``ColregsCrossing-v0``, reset seeds 0, 1, …), the env is reset, ``warmup`` controller calls are made and
discarded, then every ``Controller.act`` call of the next ``steps`` env steps (or until the episode ends) is
timed with ``time.perf_counter``. Reported: p50, p95 and mean over all timed calls in ms, and for context the
env step time (µs, p50). The paper's figures (their hardware): ORCA 25 ms, DWA 42 ms.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import sb3_colregs  # noqa: F401  (registers the envs)
from sb3_colregs.control import load_controller


def bench(kind: str, episodes: int, steps: int, warmup: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-call decision times and env step times (s) of one controller."""
    env = gym.make("ColregsCrossing-v0")
    ctrl = load_controller(kind)
    calls, env_steps = [], []
    perf = time.perf_counter
    for ep in range(episodes):
        obs, _ = env.reset(seed=ep)
        ctrl.reset(env)
        for k in range(warmup + steps):
            t0 = perf()
            action = ctrl.act(env, obs)
            t1 = perf()
            obs, _, terminated, truncated, _ = env.step(action)
            t2 = perf()
            if k >= warmup:
                calls.append(t1 - t0)
                env_steps.append(t2 - t1)
            if terminated or truncated:
                break
    env.close()
    return np.asarray(calls), np.asarray(env_steps)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--episodes", type=int, default=2)
    p.add_argument("--steps", type=int, default=600)
    p.add_argument("--warmup", type=int, default=20)
    p.add_argument("--controllers", nargs="+", default=["orca", "dwa"])
    args = p.parse_args()
    print(f"{'controller':<10} {'calls':>6} {'p50 ms':>8} {'p95 ms':>8} {'mean ms':>8} {'env step µs':>12}")
    for kind in args.controllers:
        calls, env_steps = bench(kind, args.episodes, args.steps, args.warmup)
        ms = 1e3 * calls
        print(f"{kind:<10} {ms.size:>6} {np.percentile(ms, 50):>8.2f} {np.percentile(ms, 95):>8.2f} {ms.mean():>8.2f} "
              f"{1e6 * np.median(env_steps):>12.0f}")


if __name__ == "__main__":
    main()
