"""What one team sees at a decision step, and the interface of a team policy (the opponent inside the env).

:class:`TeamView` is the ground-truth picture of one side (its ships, the other side's, the neutrals and the task
geometry) that :meth:`ColregsTeamEnv.team_view <sb3_colregs.teams.env.ColregsTeamEnv.team_view>` builds each
step; ``observations`` adds the per-agent graph-window observations (the learning agents' layout) when the
policy asks for them.

A *team policy* is any object with

- ``act(view: TeamView, rng: numpy.random.Generator) -> dict[str, numpy.ndarray]``: one action per agent name of
  ``view.agents`` (``Box(-1, 1, (2,))``: rudder / δ_max, speed mapped to [U_min, ``view.max_speed``]); a missing
  agent gets rudder 0 and its last speed command;
- optionally ``reset(view, rng) -> None``, called at the start of every episode;
- optionally ``needs_observations = True``: the env then runs a navigation stack and an observation window for
  every ship of that side and puts the graph-window observations into ``view.observations`` (what a snapshot of a
  learned policy needs; the heuristics read the ground truth only and leave it False, which is cheaper).

``rng`` is the env's generator: a policy that draws from it (e.g. the feints of
:class:`~sb3_colregs.teams.heuristics.Evasive`) stays deterministic given the reset seed.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from sb3_colregs.world.chart import Chart
from sb3_colregs.world.vessel import VesselParams

__all__ = ["TeamPolicy", "TeamView"]


@dataclass(frozen=True, eq=False)
class TeamView:
    """Ground truth of one side at one decision step (SI units, NED; arrays are fresh copies).

    :param task: the task name.
    :param side: ``"blue"`` or ``"red"``.
    :param agents: this side's agent names, in the order of the arrays below.
    :param time: simulated time, s.
    :param dt: decision period, s.
    :param time_limit: the episode's time limit, s.
    :param position: (n, 2) this side's positions, m.
    :param velocity: (n, 2) their ground velocities, m/s.
    :param heading: (n,) headings, rad.
    :param yaw_rate: (n,) yaw rates, rad/s.
    :param water_speed: (n,) speeds through water, m/s.
    :param active: (n,) False for a ship out of play (captured, collided, grounded, escaped or off the chart).
    :param params: the vessel parameters of each ship.
    :param max_speed: (n,) speed cap of each ship (the action's top speed), m/s.
    :param opp_position: (m, 2) the other side's positions, m.
    :param opp_velocity: (m, 2) their ground velocities, m/s.
    :param opp_active: (m,) whether each is still in play.
    :param neutral_position: (q, 2) the neutral vessels' positions, m.
    :param neutral_velocity: (q, 2) their ground velocities, m/s.
    :param capture_radius: a red ship this close to an active blue ship is captured, m.
    :param strike_radius: escort: a red ship this close to the escorted ship has struck it, m.
    :param zone_centre: area defense: (2,) centre of the defended zone (else None).
    :param zone_radius: area defense: its radius, m.
    :param escorted_position: escort: (2,) the escorted ship's position.
    :param escorted_velocity: escort: (2,) its ground velocity.
    :param escorted_goal: escort: (2,) its destination.
    :param escape_centre: pursuit–evasion: (2,) the arena centre.
    :param escape_radius: pursuit–evasion: the escape distance, m.
    :param observations: graph-window observations per agent (only for a policy with ``needs_observations``).
    :param chart: the world's chart (land; shared, not a copy: read it only), None where there is none.
    """

    task: str
    side: str
    agents: tuple[str, ...]
    time: float
    dt: float
    time_limit: float
    position: np.ndarray
    velocity: np.ndarray
    heading: np.ndarray
    yaw_rate: np.ndarray
    water_speed: np.ndarray
    active: np.ndarray
    params: tuple[VesselParams, ...]
    max_speed: np.ndarray
    opp_position: np.ndarray
    opp_velocity: np.ndarray
    opp_active: np.ndarray
    neutral_position: np.ndarray
    neutral_velocity: np.ndarray
    capture_radius: float
    strike_radius: float
    zone_centre: np.ndarray | None = None
    zone_radius: float | None = None
    escorted_position: np.ndarray | None = None
    escorted_velocity: np.ndarray | None = None
    escorted_goal: np.ndarray | None = None
    escape_centre: np.ndarray | None = None
    escape_radius: float | None = None
    observations: Mapping[str, dict[str, np.ndarray]] | None = None
    chart: Chart | None = None

    @property
    def n(self) -> int:
        """Ships of this side."""
        return len(self.agents)


@runtime_checkable
class TeamPolicy(Protocol):
    """The interface of a team policy (module docstring); ``reset`` and ``needs_observations`` are optional."""

    def act(self, view: TeamView, rng: np.random.Generator) -> dict[str, Any]:
        """One action per agent of ``view.agents``."""
        ...
