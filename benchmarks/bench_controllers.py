"""Benchmark of the classical controllers' decision time per call on the 5-ship crossing (paper Table 5).

    python benchmarks/bench_controllers.py [--episodes 2] [--steps 600] [--warmup 20] [--controllers orca dwa]
        [--backend auto] [--backend python numba]

For each controller (D* Lite + ORCA, D* Lite + DWA) and each of ``episodes`` seeded crossings
(``ColregsCrossing-v0``, reset seeds 0, 1, …), the env is reset, ``warmup`` controller calls are made and
discarded, then every ``Controller.act`` call of the next ``steps`` env steps (or until the episode ends) is
timed with ``time.perf_counter``. Reported: p50, p95 and mean over all timed calls in ms, and for context the
env step time (µs, p50). The paper's figures (their hardware): ORCA 25 ms, DWA 42 ms.

``--backend`` runs every controller under each of the given compiled-code settings
(``dstar_lite.set_default_backend``): ``python`` runs no compiled code at all (the DWA's numpy rollouts, the
oracle), ``numba`` the compiled kernels (the DWA's rollouts in ``control/_dwa_numba.py``), ``auto`` numba where it
is importable and reproduces numpy. The backends take turns episode by episode, so that each sees the same machine
load, and the decisions (bit-identical) are made in the same states; with several backends the speedup of each
(the first backend's p50 over its p50) is printed too. The load average of the machine before and after is
printed, since the timings are only comparable within a run.
"""

from __future__ import annotations

import argparse
import os
import time

import gymnasium as gym
import numpy as np

import sb3_colregs  # noqa: F401  (registers the envs)
from sb3_colregs.control import load_controller
from sb3_colregs.planning import dstar_lite


def bench_episode(kind: str, seed: int, steps: int, warmup: int) -> tuple[list[float], list[float]]:
    """Per-call decision times and env step times (s) of one controller on one seeded crossing."""
    env = gym.make("ColregsCrossing-v0")
    ctrl = load_controller(kind)
    calls, env_steps = [], []
    perf = time.perf_counter
    obs, _ = env.reset(seed=seed)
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
    return calls, env_steps


def bench(kind: str, episodes: int, steps: int, warmup: int,
          backends: list[str]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Decision and env step times (s) of one controller per backend, the backends taking turns by episode."""
    out: dict[str, tuple[list[float], list[float]]] = {b: ([], []) for b in backends}
    for ep in range(episodes):
        for backend in backends:
            dstar_lite.set_default_backend(backend)
            calls, env_steps = bench_episode(kind, ep, steps, warmup)
            out[backend][0].extend(calls)
            out[backend][1].extend(env_steps)
    dstar_lite.set_default_backend("auto")
    return {b: (np.asarray(c), np.asarray(e)) for b, (c, e) in out.items()}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--episodes", type=int, default=2)
    p.add_argument("--steps", type=int, default=600)
    p.add_argument("--warmup", type=int, default=20)
    p.add_argument("--controllers", nargs="+", default=["orca", "dwa"])
    p.add_argument("--backend", nargs="+", choices=dstar_lite.BACKENDS, default=["auto"],
                   help="compiled-code setting(s) (dstar_lite.set_default_backend), taking turns by episode")
    args = p.parse_args()
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())} ({os.cpu_count()} CPUs)")
    print(f"{'controller':<10} {'backend':<7} {'calls':>6} {'p50 ms':>8} {'p95 ms':>8} {'mean ms':>8} "
          f"{'env step µs':>12} {'speedup':>10}")
    for kind in args.controllers:
        results = bench(kind, args.episodes, args.steps, args.warmup, args.backend)
        first = np.percentile(1e3 * results[args.backend[0]][0], 50)
        for backend, (calls, env_steps) in results.items():
            ms = 1e3 * calls
            p50 = np.percentile(ms, 50)
            ratio = f"{first / p50:>9.1f}x" if len(args.backend) > 1 else ""
            print(f"{kind:<10} {backend:<7} {ms.size:>6} {p50:>8.2f} {np.percentile(ms, 95):>8.2f} {ms.mean():>8.2f} "
                  f"{1e6 * np.median(env_steps):>12.0f} {ratio:>10}")
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
