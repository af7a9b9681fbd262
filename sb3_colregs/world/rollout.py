"""Run a controller in a :class:`~sb3_colregs.world.world.World` to the end of an episode, score it, plot it.

:func:`rollout` steps the world with a controller ``f(world) -> (rudder_cmd rad, speed_cmd m/s)``
until the own ship reaches its goal, collides, runs aground, leaves the area, or the time/step limit
is hit; then it scores COLREGs compliance on the recorded trajectory
(:func:`~sb3_colregs.colregs.scoring.score_episode`). :func:`plot_rollout` draws the result.
:func:`goal_seeking_controller` is a *demo* controller (line of sight to the goal through the own
ship's heading autopilot, no collision avoidance at all): a baseline that shows what happens when
nobody gives way.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sb3_colregs.colregs.encounters import Encounter
from sb3_colregs.colregs.scoring import EpisodeCompliance, score_episode
from sb3_colregs.colregs.trajectory import Trajectory
from sb3_colregs.world.spec import ScenarioSpec
from sb3_colregs.world.world import World, WorldConfig

#: A controller maps the world (read-only by convention) to (rudder command rad, speed command m/s).
Controller = Callable[[World], tuple[float, float]]

#: Terminal outcomes, in the order they are checked after each step.
OUTCOMES: tuple[str, ...] = ("collision", "grounding", "out_of_area", "goal", "time_limit", "max_steps")


@dataclass
class RolloutResult:
    """What happened in one rollout.

    :param spec: the scenario.
    :param trajectory: the recorded trajectory (vessel 0 = own ship).
    :param outcome: one of :data:`OUTCOMES`.
    :param steps: number of steps taken.
    :param events: ``{"time", "step", "kind", "target"}`` per event (collision per target, grounding,
        out of area, goal), in time order; a continuing contact is reported once, at its start.
    :param energy_mj: own-ship propulsion energy in MJ.
    :param min_range: (m,) realised minimum range to each target in m.
    :param roles: per target, the latched roles seen during the episode (in order of appearance).
    :param compliance: COLREGs scoring of the trajectory.
    """

    spec: ScenarioSpec
    trajectory: Trajectory
    outcome: str
    steps: int
    events: list[dict[str, Any]]
    energy_mj: float
    min_range: np.ndarray
    roles: list[list[Encounter]]
    compliance: EpisodeCompliance
    target_names: list[str] = field(default_factory=list)

    def summary(self) -> dict[str, Any]:
        """JSON-able summary (used by the CLI)."""
        return {
            "scenario": self.spec.name,
            "outcome": self.outcome,
            "steps": self.steps,
            "time_s": float(self.trajectory.time[-1]),
            "energy_mj": self.energy_mj,
            "min_range_m": {n: float(r) for n, r in zip(self.target_names, self.min_range)},
            "roles": {n: [r.name for r in rs] for n, rs in zip(self.target_names, self.roles)},
            "events": self.events,
            "compliance": self.compliance.to_dict(),
        }


def rollout(
    spec_or_world: ScenarioSpec | World,
    controller: Controller,
    max_steps: int = 10_000,
    dt: float = 1.0,
    rng: np.random.Generator | None = None,
    goal_radius: float = 50.0,
    config: WorldConfig | None = None,
) -> RolloutResult:
    """Run ``controller`` until a terminal outcome (see :data:`OUTCOMES`).

    :param spec_or_world: a scenario (a new :class:`World` is built with ``rng``) or a fresh world
        (recording on).
    :param controller: ``f(world) -> (rudder_cmd, speed_cmd)``.
    :param max_steps: step limit (> 0).
    :param dt: step length in s.
    :param rng: random generator for the traffic; required with a spec.
    :param goal_radius: the goal is reached within this distance in m.
    :param config: world options when building from a spec.
    :return: the :class:`RolloutResult`.
    """
    if isinstance(spec_or_world, World):
        world = spec_or_world
    elif isinstance(spec_or_world, ScenarioSpec):
        if rng is None:
            raise ValueError("rng: a numpy.random.Generator is required to build a World from a spec")
        world = World(spec_or_world, rng, config)
    else:
        raise ValueError(f"spec_or_world: must be a ScenarioSpec or a World, got {type(spec_or_world).__name__}")
    if world.config.record is False:
        raise ValueError("spec_or_world: the World must record its trajectory (WorldConfig(record=True))")
    if not (isinstance(max_steps, int) and max_steps > 0):
        raise ValueError(f"max_steps: must be an int > 0, got {max_steps!r}")
    if not (math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt: must be a finite number > 0, got {dt!r}")
    time_limit = world.spec.time_limit if world.spec.time_limit is not None else math.inf
    names = world.names[1:]
    events: list[dict[str, Any]] = []
    roles: list[list[Encounter]] = [[] for _ in names]
    in_contact = np.zeros(world.n_targets, dtype=bool)
    outcome = "max_steps"

    def note_roles() -> None:
        for j, code in enumerate(world.roles):
            if code and (not roles[j] or roles[j][-1] != code):
                roles[j].append(Encounter(int(code)))

    note_roles()
    for _ in range(max_steps):
        rudder, speed = controller(world)
        world.step(rudder, speed, dt)
        note_roles()
        for j in np.flatnonzero(world.collided & ~in_contact):
            events.append({"time": world.time, "step": world.n_steps, "kind": "collision", "target": names[j]})
        in_contact = world.collided.copy()
        if world.collision:
            outcome = "collision"
            break
        if world.grounded:
            events.append({"time": world.time, "step": world.n_steps, "kind": "grounding", "target": None})
            outcome = "grounding"
            break
        if world.out_of_area:
            events.append({"time": world.time, "step": world.n_steps, "kind": "out_of_area", "target": None})
            outcome = "out_of_area"
            break
        if world.goal_distance <= goal_radius:
            events.append({"time": world.time, "step": world.n_steps, "kind": "goal", "target": None})
            outcome = "goal"
            break
        if world.time >= time_limit - 1e-9:
            outcome = "time_limit"
            break
    traj = world.trajectory()
    return RolloutResult(
        spec=world.spec,
        trajectory=traj,
        outcome=outcome,
        steps=world.n_steps,
        events=events,
        energy_mj=world.energy_mj,
        min_range=world.min_range.copy(),
        roles=roles,
        compliance=score_episode(traj, world.config.colregs),
        target_names=list(names),
    )


def goal_seeking_controller(world: World, speed: float | None = None) -> Controller:
    """Demo controller: steer straight at the goal (line of sight) at constant speed; no avoidance.

    The heading command is the bearing from the own ship to the goal; the own ship's heading
    autopilot (the same PD law the targets use) turns it into a rudder command.

    :param world: the world to control (its own-ship parameters size the autopilot).
    :param speed: speed command in m/s; default the scenario's initial own speed.
    :return: the controller.
    """
    from sb3_colregs.world.world import _make_autopilot

    pilot = _make_autopilot(world.params[:1])
    u = float(world.spec.own_ship.speed if speed is None else speed)

    def control(w: World) -> tuple[float, float]:
        n, e = float(w.fleet.north[0]), float(w.fleet.east[0])
        psi_d = math.atan2(w.goal[1] - e, w.goal[0] - n)
        return float(pilot.rudder(np.array([psi_d]), w.fleet, 1.0, rows=slice(0, 1))[0]), u

    return control


def plot_rollout(result: RolloutResult, path: str | Path, title: str | None = None) -> Path:
    """Draw the rollout: islands filled, one track per vessel, start ○, end ☆, goal ✕, events.

    Axes are east (x) and north (y) in km with equal aspect, so the map reads north-up.

    :param result: a :class:`RolloutResult`.
    :param path: PNG file to write.
    :param title: figure title; default scenario name, outcome and compliance rate.
    :return: the path written.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    spec, traj = result.spec, result.trajectory
    fig, ax = plt.subplots(figsize=(7.5, 7.5))
    for isl in spec.islands:
        v = np.asarray(isl.vertices) / 1000.0
        ax.fill(v[:, 1], v[:, 0], color="#c8b98a", edgecolor="#7a6a3a", linewidth=0.8, zorder=1)
    colours = plt.get_cmap("tab10")
    names = traj.names or [f"v{i}" for i in range(traj.n_vessels)]
    for i in range(traj.n_vessels):
        p = traj.position[:, i, :] / 1000.0
        c = "black" if i == 0 else colours((i - 1) % 10)
        ax.plot(p[:, 1], p[:, 0], color=c, linewidth=2.0 if i == 0 else 1.3, label=names[i], zorder=3)
        ax.plot(p[0, 1], p[0, 0], "o", mfc="white", mec=c, ms=7, zorder=4)
        ax.plot(p[-1, 1], p[-1, 0], "*", color=c, ms=12, zorder=4)
    g = np.asarray(spec.own_ship.goal) / 1000.0
    ax.plot(g[1], g[0], "X", color="green", ms=11, label="goal", zorder=4)
    for ev in result.events:
        if ev["kind"] in ("collision", "grounding"):
            k = int(np.searchsorted(traj.time, ev["time"]))
            k = min(k, traj.n_steps - 1)
            p = traj.position[k, 0] / 1000.0
            ax.plot(p[1], p[0], "x", color="red", ms=14, mew=3, zorder=5)
    n0, n1, e0, e1 = (a / 1000.0 for a in spec.area)
    ax.set_xlim(e0, e1)
    ax.set_ylim(n0, n1)
    ax.set_aspect("equal")
    ax.set_xlabel("east (km)")
    ax.set_ylabel("north (km)")
    rate = result.compliance.compliance_rate
    rate_s = "n/a" if rate is None else f"{100 * rate:.0f} %"
    ax.set_title(title or f"{spec.name}: {result.outcome}, COLREGs compliance {rate_s}")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    path = Path(path)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path
