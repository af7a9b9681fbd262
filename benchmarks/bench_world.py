"""Benchmark of ``World.step``: dynamics + traffic/autopilot + CPA + role tracking + land check, one process.

    python benchmarks/bench_world.py [--steps 2000] [--repeats 7]

Scenarios: the 5-ship crossing (4 targets, open water), the same with islands added (own ship land
check through the chart), and a 20-vessel random encounter (19 targets). Each repeat builds the world
once, warms up 50 steps, then times ``steps`` steps of a fixed own-ship command (the controller is
not timed) with ``time.perf_counter``; reported: the median over repeats of steps/s and µs/step.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from sb3_colregs.scenarios.generators import generate
from sb3_colregs.world.spec import IslandSpec, ScenarioSpec
from sb3_colregs.world.world import World, WorldConfig


def _with_islands(spec: ScenarioSpec) -> ScenarioSpec:
    islands = [
        IslandSpec([(3000.0, 6000.0), (3000.0, 7000.0), (3800.0, 6800.0), (3600.0, 5800.0)]),
        IslandSpec([(6500.0, 2500.0), (6200.0, 3500.0), (7000.0, 3600.0)]),
    ]
    return ScenarioSpec(
        name=spec.name + "+islands",
        own_ship=spec.own_ship,
        area=spec.area,
        islands=islands,
        targets=spec.targets,
        time_limit=spec.time_limit,
    )


def bench(spec: ScenarioSpec, steps: int, repeats: int, record: bool) -> tuple[float, float]:
    """Median steps/s and µs/step over ``repeats`` runs."""
    rates = []
    for r in range(repeats):
        world = World(spec, np.random.default_rng(r), WorldConfig(record=record))
        for _ in range(50):
            world.step(0.02, 5.0)
        t0 = time.perf_counter()
        for _ in range(steps):
            world.step(0.02, 5.0)
        rates.append(steps / (time.perf_counter() - t0))
    med = statistics.median(rates)
    return med, 1e6 / med


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=int, default=2000)
    p.add_argument("--repeats", type=int, default=7)
    args = p.parse_args()
    cases = {
        "crossing (5 vessels)": generate("crossing", np.random.default_rng(0)),
        "crossing + islands (5 vessels)": _with_islands(generate("crossing", np.random.default_rng(0))),
        "random (20 vessels)": generate("random", np.random.default_rng(0), n_targets=19),
    }
    print(f"World.step, {args.steps} steps x {args.repeats} repeats (median)")
    for name, spec in cases.items():
        for record in (True, False):
            rate, us = bench(spec, args.steps, args.repeats, record)
            print(f"  {name:32s} record={record!s:5s}  {rate:9.0f} steps/s  {us:7.1f} µs/step")


if __name__ == "__main__":
    main()
