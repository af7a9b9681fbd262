"""Demo CLI: run a scenario with a goal-seeking own ship and plot it.

    python -m sb3_colregs.rollout --scenario crossing --seed 0 --out runs/demo
    python -m sb3_colregs.rollout --scenario imazu --opt case=13 --out runs/imazu13
    python -m sb3_colregs.rollout --scenario path/to/my_scenario.yaml --out runs/mine

``--scenario`` is a generator name (:data:`sb3_colregs.scenarios.generators.GENERATORS`) or a YAML/JSON
scenario file. The own ship is driven by
:func:`~sb3_colregs.world.rollout.goal_seeking_controller`, a *demo* controller that steers at the
goal and never gives way, so the run shows the scenario's encounters and how the COLREGs scorer
judges a ship that ignores them. Writes ``<out>/<name>_seed<seed>.png``, ``summary.json`` and the
scenario as ``scenario.yaml`` (reload it with ``--scenario <out>/scenario.yaml``).

The PNG is the episode picture of :mod:`sb3_colregs.evaluation.episode_plot`: islands, the line from the start
to the goal (the demo controller's route), every ship's track, a collision or grounding marked, and for each
scored encounter the target's track highlighted, the CPA of both ships marked and joined, and a label with the
target, its role, the verdict with the failed rules and the CPA range (compliant green, failed red).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from sb3_colregs.evaluation.episode_plot import save_episode_plot
from sb3_colregs.scenarios.generators import GENERATORS, generate
from sb3_colregs.world.rollout import RolloutResult, goal_seeking_controller, rollout
from sb3_colregs.world.spec import ScenarioSpec
from sb3_colregs.world.world import World


def _parse_opts(items: list[str]) -> dict[str, Any]:
    opts: dict[str, Any] = {}
    for item in items:
        if "=" not in item:
            raise SystemExit(f"--opt expects key=value, got {item!r}")
        key, value = item.split("=", 1)
        opts[key.strip()] = yaml.safe_load(value)
    return opts


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (exposed for the docs and the tests)."""
    p = argparse.ArgumentParser(prog="python -m sb3_colregs.rollout", description=__doc__.split("\n\n")[0])
    p.add_argument("--scenario", default="crossing", help=f"generator {sorted(GENERATORS)} or a .yaml/.json file")
    p.add_argument("--seed", type=int, default=0, help="seed of the scenario generator and the traffic")
    p.add_argument("--out", type=Path, default=Path("rollout_out"), help="output folder")
    p.add_argument("--max-steps", type=int, default=20_000, help="step limit")
    p.add_argument("--dt", type=float, default=1.0, help="step length in s")
    p.add_argument("--speed", type=float, default=None, help="own speed command in m/s (default: scenario)")
    p.add_argument("--opt", action="append", default=[], metavar="KEY=VALUE", help="generator option (repeatable)")
    return p


def run(args: argparse.Namespace) -> RolloutResult:
    """Generate or load the scenario, roll it out, write the outputs, print the summary."""
    rng = np.random.default_rng(args.seed)
    opts = _parse_opts(args.opt)
    if args.scenario in GENERATORS:
        spec = generate(args.scenario, rng, **opts)
    else:
        if opts:
            raise SystemExit("--opt applies to generators only, not to scenario files")
        spec = ScenarioSpec.load(args.scenario)
    world = World(spec, rng)
    result = rollout(world, goal_seeking_controller(world, args.speed), max_steps=args.max_steps, dt=args.dt)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    spec.save(out / "scenario.yaml")
    (out / "summary.json").write_text(json.dumps(result.summary(), indent=2, default=_json_default) + "\n")
    # The picture last: the summary and the scenario are written whatever happens to the drawing.
    png = save_episode_plot(out / f"{spec.name}_seed{args.seed}.png", result.trajectory, result.compliance,
                            islands=world.chart.islands, route=[spec.own_ship.start, spec.own_ship.goal],
                            goal=spec.own_ship.goal, outcome=result.outcome, title=f"{spec.name}, seed {args.seed}: "
                            f"{result.outcome} after {result.trajectory.time[-1]:.0f} s")
    _print_summary(result, png)
    return result


def _json_default(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, float) and not math.isfinite(o):
        return None
    raise TypeError(f"not JSON-able: {type(o).__name__}")


def _print_summary(result: RolloutResult, png: Path) -> None:
    from rich.console import Console
    from rich.table import Table

    console = Console()
    comp = result.compliance
    rate = "n/a (no encounter)" if comp.compliance_rate is None else f"{100 * comp.compliance_rate:.0f} %"
    console.print(
        f"[bold]{result.spec.name}[/bold]: outcome [bold]{result.outcome}[/bold] after {result.steps} steps "
        f"({result.trajectory.time[-1]:.0f} s); own-ship energy {result.energy_mj:.2f} MJ; "
        f"COLREGs compliance {rate} ({comp.n_compliant}/{comp.n_encounters})"
    )
    table = Table(title="targets")
    for col in ("target", "min range (m)", "roles seen", "scored", "failed rules"):
        table.add_column(col)
    scored = {e.target: e for e in comp.encounters}
    for j, name in enumerate(result.target_names):
        enc = scored.get(j + 1)
        table.add_row(
            name,
            f"{result.min_range[j]:.0f}",
            ", ".join(r.name for r in result.roles[j]) or "-",
            "-" if enc is None else ("compliant" if enc.compliant else "violation"),
            "-" if enc is None else (", ".join(enc.failed_rules) or "none"),
        )
    console.print(table)
    for ev in result.events:
        console.print(f"  t={ev['time']:.0f} s: {ev['kind']}" + (f" with {ev['target']}" if ev["target"] else ""))
    console.print(f"trajectory plot: {png}")


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``python -m sb3_colregs.rollout``."""
    run(build_parser().parse_args(argv))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
