"""Benchmark of the full ``env.step`` (world, coordinator, EKF radar fixes, reward, observation window, metrics).

    python benchmarks/bench_env.py [--steps 2000] [--repeats 5] [--warmup 200] [--case crossing random20]
        [--backend numba python] [--opt observation=fused --opt sea_state=2 ...] [--ratio]

Cases: ``crossing`` is ``gymnasium.make("ColregsCrossing-v0")`` (5 vessels, max_vessels 8);
``random20`` is ``gymnasium.make("ColregsNav-v0", scenario="random", scenario_kwargs={"n_targets": 19},
max_vessels=21)`` (20 vessels, all observed). The env is used as ``gymnasium.make`` returns it (with its
default wrappers, as SB3 sees it) unless ``--unwrapped``. ``--opt KEY=VALUE`` (YAML value, repeatable) adds
``gymnasium.make`` keyword arguments to every case, e.g. ``--opt observation=fused`` for the fused observation.

The actions come from a line-of-sight heading controller on the env's guidance (rudder ∝ heading error)
plus uniform noise from a fixed-seed ``numpy.random.Generator`` (``--noise``), so that episodes last and
the COLREGs machinery sees realistic encounters; ``--controller random`` uses uniform random actions
instead. When an episode ends the env is reset; the reset is not part of the step timing (``time.perf_counter``
around each ``env.step`` only) but is timed and reported separately. Each repeat builds a fresh env (reset seed
= repeat index), runs ``--warmup`` untimed steps, then ``--steps`` timed steps. Reported: the median (and min)
over repeats of steps/s (also without the steps in which the coordinator replanned the global route, which
cost ~0.1-1 s each), and the median reset time over every reset of the run. ``--backend`` runs the whole
benchmark once per D* Lite backend of the coordinator's planner, one after the other in this process (``python``
also turns off the other compiled kernels: the smoothing's segment costs and the observation frame).

``--ratio`` (issue #13's measure: env step ≤ 3× world step) also times ``World.step`` of the 5-ship crossing exactly
as ``bench_world.py`` does (its ``bench``: scenario ``generate("crossing", default_rng(0))``, trajectory recorded as
the env records it, fixed own-ship command, 50 warm-up steps, ``--steps`` timed), once before each env repeat, so
that both see the same machine load; it prints the medians of both and the ratio of the µs per step.
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import Any

import gymnasium as gym
import numpy as np
import yaml

import sb3_colregs  # noqa: F401  (registers the envs)
from sb3_colregs.planning import dstar_lite
from sb3_colregs.scenarios.generators import generate

CASES: dict[str, dict[str, Any]] = {
    "crossing": {"id": "ColregsCrossing-v0"},
    "random20": {"id": "ColregsNav-v0", "scenario": "random", "scenario_kwargs": {"n_targets": 19}, "max_vessels": 21},
}


def _action(env: gym.Env, rng: np.random.Generator, controller: str, noise: float) -> np.ndarray:
    """Heading controller on the route guidance (+ noise), or uniform random actions."""
    if controller == "random":
        return rng.uniform(-1.0, 1.0, 2).astype(np.float32)
    g = env.unwrapped.guidance
    rudder = float(np.clip(g.heading_error / 0.35, -1.0, 1.0))
    a = np.array([rudder, 0.0]) + rng.uniform(-noise, noise, 2)
    return np.clip(a, -1.0, 1.0).astype(np.float32)


def bench(case: str, steps: int, repeats: int, warmup: int, controller: str, noise: float, unwrapped: bool,
          opts: dict[str, Any] | None = None, first: int = 0
          ) -> tuple[list[float], list[float], int, list[float], int]:
    """Steps/s per repeat, every reset time (s), the number of episodes that ended during timing, steps/s per
    repeat without the steps that replanned the global route, and the number of those steps (repeats ``first``,
    ``first + 1``, …: reset seed and action seed follow the repeat index)."""
    kwargs = {**CASES[case], **(opts or {})}
    env_id = kwargs.pop("id")
    rates: list[float] = []
    resets: list[float] = []
    episodes = 0
    calm: list[float] = []
    replans = 0
    for r in range(first, first + repeats):
        env: gym.Env = gym.make(env_id, **kwargs)
        if unwrapped:
            env = env.unwrapped
        rng = np.random.default_rng(1000 + r)
        t0 = time.perf_counter()
        env.reset(seed=r)
        resets.append(time.perf_counter() - t0)
        step_time = 0.0
        replan_time = 0.0
        n_replan = 0
        for i in range(warmup + steps):
            a = _action(env, rng, controller, noise)
            t0 = time.perf_counter()
            _, _, terminated, truncated, info = env.step(a)
            dt = time.perf_counter() - t0
            if i >= warmup:
                step_time += dt
                if info["replanned"]:
                    replan_time += dt
                    n_replan += 1
            if terminated or truncated:
                episodes += i >= warmup
                t0 = time.perf_counter()
                env.reset()
                resets.append(time.perf_counter() - t0)
        rates.append(steps / step_time)
        calm.append((steps - n_replan) / (step_time - replan_time))
        replans += n_replan
        env.close()
    return rates, resets, episodes, calm, replans


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--case", nargs="+", choices=sorted(CASES), default=["crossing", "random20"])
    p.add_argument("--steps", type=int, default=2000)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--warmup", type=int, default=200)
    p.add_argument("--controller", choices=("heading", "random"), default="heading")
    p.add_argument("--noise", type=float, default=0.1, help="uniform action noise of the heading controller")
    p.add_argument("--unwrapped", action="store_true", help="time env.unwrapped.step (no gymnasium wrappers)")
    p.add_argument("--backend", nargs="+", choices=dstar_lite.BACKENDS, default=["auto"],
                   help="D* Lite backend(s) of the coordinator's planner, measured one after the other")
    p.add_argument("--ratio", action="store_true",
                   help="also time World.step of the crossing (bench_world.py) before each env repeat; print the ratio")
    p.add_argument("--opt", action="append", default=[], metavar="KEY=VALUE",
                   help="gymnasium.make keyword argument (YAML value), repeatable, e.g. --opt observation=fused")
    args = p.parse_args()
    args.opts = {}
    for item in args.opt:
        if "=" not in item:
            p.error(f"--opt expects KEY=VALUE, got {item!r}")
        k, v = item.split("=", 1)
        args.opts[k.strip()] = yaml.safe_load(v)
    for backend in args.backend:
        dstar_lite.set_default_backend(backend)
        # Compile (or load the cached) numba kernels before timing anything, resets included.
        warm = dstar_lite.DStarLite(np.ones((2, 2)), (0, 0), (1, 1))
        warm.update_costs([(0, 1)], [2.0])
        warm.plan()
        run_cases(args, warm.backend)


def run_ratio(args: argparse.Namespace, case: str) -> None:
    """World.step and env.step interleaved, one repeat of each in turn; medians and the ratio of µs/step."""
    from bench_world import bench as bench_world  # benchmarks/ is sys.path[0] when this file runs as a script

    spec = generate("crossing", np.random.default_rng(0))
    world_rates, env_rates, calm_rates = [], [], []
    replans = 0
    for r in range(args.repeats):
        world_rates.append(bench_world(spec, args.steps, 1, record=True)[0])
        rates, _, _, calm, n_replan = bench(case, args.steps, 1, args.warmup, args.controller, args.noise,
                                            args.unwrapped, args.opts, first=r)
        env_rates += rates
        calm_rates += calm
        replans += n_replan
    world, env, calm = (statistics.median(x) for x in (world_rates, env_rates, calm_rates))
    print(f"  World.step crossing (record=True) {world:8.0f} steps/s  {1e6 / world:7.1f} µs/step")
    print(f"  env.step   {case:23s} {env:8.0f} steps/s  {1e6 / env:7.1f} µs/step  "
          f"({calm:.0f} steps/s without the {replans} steps that replanned)")
    print(f"  ratio env/world: {world / env:.2f}x  (without the replanning steps {world / calm:.2f}x)")


def run_cases(args: argparse.Namespace, backend: str) -> None:
    print(f"env.step, {args.steps} steps x {args.repeats} repeats after {args.warmup} warm-up steps, "
          f"controller={args.controller}{' (unwrapped)' if args.unwrapped else ''}, D* Lite backend {backend}"
          f"{', options ' + str(args.opts) if args.opts else ''}")
    if args.ratio:
        for case in args.case:
            run_ratio(args, case)
        return
    for case in args.case:
        rates, resets, episodes, calm, replans = bench(case, args.steps, args.repeats, args.warmup, args.controller,
                                                       args.noise, args.unwrapped, args.opts)
        med = statistics.median(rates)
        print(f"  {case:10s} {med:8.0f} steps/s (min {min(rates):6.0f})  {1e6 / med:7.1f} µs/step   "
              f"reset {1e3 * statistics.median(resets):7.1f} ms (median of {len(resets)}), "
              f"{episodes} episode ends while timed")
        print(f"  {'':10s} {statistics.median(calm):8.0f} steps/s without the {replans} steps that replanned the route")


if __name__ == "__main__":
    main()
