"""The three team tasks, their sides and the seeded generation of a task layout.

Sides. Every task has two teams: ``"blue"`` (the defending, escorting or pursuing side, the learning side by
default) and ``"red"`` (the attacking or evading side), plus neutral traffic that belongs to neither.

- ``"area_defense"`` (blockade): blue *defenders* (default 5) keep red *attackers* (default 5) out of a circular
  defended zone. Defenders start between the zone and the attackers' approach sector, attackers start 2–2.4 km
  from the zone centre, all inside one half circle.
- ``"escort"``: blue *escorts* (default 4) screen an *escorted ship* (not controlled: it follows its route, a
  ``waypoints`` traffic behaviour, at ``escorted_speed``) against red *attackers* (default 3) that come from one
  side of its route. The escorts start on a ring of ``escort_distance`` around it.
- ``"pursuit_evasion"``: blue *pursuers* (default 3) start on a ring of ``pursuer_ring`` around the arena centre,
  red *evaders* (default 2) within ``evader_spread`` of it; an evader that gets ``escape_radius`` from the centre
  has escaped.

The default sizes are the paper's (Chen et al. 2025, Sec. 4.1: escort 4 v 3, area defense 5 v 5, pursuit–evasion
N v M; we pick 3 v 2). The area is a square of ``area_size`` metres (6 km by default, small enough that the
tests' episodes are short) with the action at its centre. Neutral vessels (default 2) cross it on tracks through
the middle, never closer than ``neutral_clearance`` to a team ship's start or, in the escort task, to the escorted
ship at the same time. By default they hold course (``constant``, the scenario generators' traffic behaviour);
``neutral_behaviours`` gives shares of the other traffic behaviours with the semantics of the ``dynamic``
generator's fractions: each neutral is independently ``give_way`` (COLREGs-following towards every other vessel:
team ships, the escorted ship and the other neutrals), ``waypoints`` (a route that turns 30°–90° to either side
near the middle) or ``erratic`` with its share, else ``constant``, drawn with
:func:`~sb3_colregs.scenarios._common.draw_behaviours` from the layout's generator right before the neutrals are
placed (the team starts of a seed do not depend on the mix; without a mix nothing is drawn, so the layouts are
those drawn before the option existed). The clearance promise holds for the planned track: the straight one of a
``constant``, ``give_way`` or ``erratic`` neutral, the route of a ``waypoints`` one; the reactions of the give-way
and erratic behaviours are not planned. Optional random islands (:func:`~sb3_colregs.scenarios.random_islands`)
keep clear of every start, the zone, the routes and the neutrals' planned tracks.

Fleet rows of the :class:`~sb3_colregs.world.world.World` built from a layout: blue ships first (row 0 is blue 0,
the world's "own ship"), then red, then the escorted ship, then the neutrals; every blue and red row is controlled.
Each team ship has a *station*, the goal of its navigation stack: the zone centre (area defense, both sides), the
escorted ship's destination (escort, both sides), the arena centre for pursuers and the nearest point of the
escape circle for evaders.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields, replace

import numpy as np

from sb3_colregs.scenarios import GenerationError, random_islands
from sb3_colregs.scenarios._common import check_fraction, draw_behaviours
from sb3_colregs.scenarios.generators import min_track_separation
from sb3_colregs.units import check_nonnegative, check_positive, wrap_to_pi
from sb3_colregs.world.spec import BEHAVIOURS, IslandSpec, OwnShipSpec, ScenarioSpec, TargetSpec
from sb3_colregs.world.vessel import get_vessel_class

__all__ = ["SIDES", "TASKS", "TaskParams", "TeamLayout", "generate_layout", "layout_from_ships", "role_names"]

#: The task names of :func:`sb3_colregs.teams.make_team_env`.
TASKS: tuple[str, ...] = ("escort", "area_defense", "pursuit_evasion")
#: The two teams.
SIDES: tuple[str, ...] = ("blue", "red")
#: Agent-name prefix of each side per task (singular; agents are ``"<role>_<i>"``).
_ROLES: dict[str, dict[str, str]] = {
    "area_defense": {"blue": "defender", "red": "attacker"},
    "escort": {"blue": "escort", "red": "attacker"},
    "pursuit_evasion": {"blue": "pursuer", "red": "evader"},
}
#: Keyword of each side's team size per task (``make_team_env(task, n_defenders=...)``).
SIZE_KEYWORDS: dict[str, dict[str, str]] = {
    "area_defense": {"blue": "n_defenders", "red": "n_attackers"},
    "escort": {"blue": "n_escorts", "red": "n_attackers"},
    "pursuit_evasion": {"blue": "n_pursuers", "red": "n_evaders"},
}
#: The paper's team sizes (blue, red); pursuit–evasion's N v M is ours.
DEFAULT_SIZES: dict[str, tuple[int, int]] = {"area_defense": (5, 5), "escort": (4, 3), "pursuit_evasion": (3, 2)}
#: Default speed caps (blue, red) in m/s: the capturing side is faster, else a pure chase never ends.
DEFAULT_SPEEDS: dict[str, tuple[float, float]] = {"area_defense": (8.0, 6.0), "escort": (8.0, 7.0),
                                                   "pursuit_evasion": (8.0, 6.0)}
_MAX_TRIES = 200
#: The behaviours ``neutral_behaviours`` gives shares of, in the order of the draw (the ``dynamic`` generator's:
#: a uniform u below the first share gives ``give_way``, and so on; the rest is ``constant``).
NEUTRAL_KINDS: tuple[str, ...] = ("give_way", "waypoints", "erratic")


def check_task(task: str) -> str:
    """``task`` if it is one of :data:`TASKS`, else a ``ValueError`` naming the field."""
    if task not in TASKS:
        raise ValueError(f"task: must be one of {TASKS}, got {task!r}")
    return task


def role_names(task: str) -> dict[str, str]:
    """The agent-name prefix of each side, e.g. ``{"blue": "defender", "red": "attacker"}``."""
    return dict(_ROLES[check_task(task)])


def _unit(theta: float) -> np.ndarray:
    """Unit vector (north, east) of a bearing clockwise from north."""
    return np.array([math.cos(theta), math.sin(theta)])


def _bearing(a: np.ndarray, b: np.ndarray) -> float:
    return math.atan2(float(b[1] - a[1]), float(b[0] - a[0]))


def _check_shares(shares: object) -> dict[str, float]:
    """``neutral_behaviours`` checked, as a dict of the non-constant kinds in a fixed order (the draw's order)."""
    if not isinstance(shares, dict):
        raise ValueError(f"neutral_behaviours: must be a dict behaviour -> share, got {type(shares).__name__}")
    unknown = sorted(str(k) for k in shares if k not in BEHAVIOURS)
    if unknown:
        raise ValueError(f"neutral_behaviours: unknown behaviour(s) {unknown}; known: {list(BEHAVIOURS)}")
    checked = {k: check_fraction(f"neutral_behaviours[{k!r}]", v) for k, v in shares.items()}
    if sum(checked.values()) > 1.0 + 1e-12:
        raise ValueError(f"neutral_behaviours: shares must sum to at most 1, got {sum(checked.values()):g}")
    return {k: checked[k] for k in NEUTRAL_KINDS if k in checked}


@dataclass(frozen=True)
class TaskParams:
    """Sizes and geometry of a task layout (SI units; module docstring for the meaning).

    :param task: one of :data:`TASKS`.
    :param n_blue: blue team size (defenders, escorts, pursuers), >= 1.
    :param n_red: red team size (attackers, evaders), >= 1.
    :param n_neutrals: neutral vessels, >= 0.
    :param n_islands: random islands, >= 0.
    :param area_size: side of the square area, m.
    :param resolution: chart grid cell, m (the navigation stacks plan on it).
    :param blue_speed: blue speed cap (the action's top speed), m/s, <= the vessel class's U_max.
    :param red_speed: red speed cap, m/s.
    :param start_speed: initial speed of every team ship, m/s.
    :param zone_radius: area defense: radius of the defended zone, m.
    :param attacker_range: area defense / escort: (min, max) start distance of the attackers from the zone centre
        (from the escorted ship), m.
    :param defender_range: area defense: (min, max) start distance of the defenders from the zone centre, m.
    :param escorted_speed: escort: the escorted ship's speed, m/s.
    :param route_length: escort: length of the escorted ship's straight route, m.
    :param escort_distance: escort: radius of the escorts' starting ring around the escorted ship, m.
    :param escape_radius: pursuit–evasion: an evader this far from the arena centre has escaped, m.
    :param pursuer_ring: pursuit–evasion: radius of the pursuers' starting ring, m.
    :param evader_spread: pursuit–evasion: evaders start within this distance of the centre, m.
    :param neutral_speed: (min, max) speed of the neutral vessels, m/s.
    :param neutral_clearance: least distance of a neutral track from a team start (and the escorted route), m.
    :param vessel_class: vessel class of every ship.
    :param neutral_behaviours: share of each traffic behaviour among the neutrals (``"give_way"``,
        ``"waypoints"``, ``"erratic"``; ``"constant"`` may be named too, it is the rest), each in [0, 1],
        summing to at most 1 (module docstring); default none: every neutral holds course.
    """

    task: str
    n_blue: int
    n_red: int
    n_neutrals: int = 2
    n_islands: int = 0
    area_size: float = 6000.0
    resolution: float = 50.0
    blue_speed: float = 8.0
    red_speed: float = 6.0
    start_speed: float = 4.0
    zone_radius: float = 500.0
    attacker_range: tuple[float, float] = (2000.0, 2400.0)
    defender_range: tuple[float, float] = (700.0, 1000.0)
    escorted_speed: float = 3.0
    route_length: float = 2000.0
    escort_distance: float = 300.0
    escape_radius: float = 2000.0
    pursuer_ring: float = 1200.0
    evader_spread: float = 300.0
    neutral_speed: tuple[float, float] = (3.0, 5.0)
    neutral_clearance: float = 400.0
    vessel_class: str = "viknes830"
    neutral_behaviours: dict[str, float] = field(default_factory=dict, hash=False)  # a dict: left out of the hash

    def __post_init__(self) -> None:
        check_task(self.task)
        object.__setattr__(self, "neutral_behaviours", _check_shares(self.neutral_behaviours))
        for name, low in (("n_blue", 1), ("n_red", 1), ("n_neutrals", 0), ("n_islands", 0)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < low:
                raise ValueError(f"{name}: must be an int >= {low}, got {v!r}")
        for name in ("area_size", "resolution", "blue_speed", "red_speed", "zone_radius", "escorted_speed",
                     "route_length", "escort_distance", "escape_radius", "pursuer_ring", "evader_spread"):
            check_positive(name, getattr(self, name))
        check_nonnegative("start_speed", self.start_speed)
        check_nonnegative("neutral_clearance", self.neutral_clearance)
        for name in ("attacker_range", "defender_range", "neutral_speed"):
            lo, hi = getattr(self, name)
            if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo <= hi):
                raise ValueError(f"{name}: must be (min, max) with 0 <= min <= max, got {getattr(self, name)!r}")
        u_max = get_vessel_class(self.vessel_class).U_max
        for name in ("blue_speed", "red_speed", "start_speed", "escorted_speed"):
            if getattr(self, name) > u_max:
                raise ValueError(f"{name}: must be <= U_max = {u_max} m/s of {self.vessel_class}, "
                                 f"got {getattr(self, name)!r}")
        if self.neutral_speed[1] > u_max:
            raise ValueError(f"neutral_speed: must be <= U_max = {u_max} m/s, got {self.neutral_speed!r}")
        half = 0.5 * self.area_size
        reach = {"area_defense": self.attacker_range[1],
                 "escort": max(0.5 * self.route_length + self.escort_distance, self.attacker_range[1]),
                 "pursuit_evasion": self.escape_radius}[self.task]
        if reach + 100.0 > half:
            raise ValueError(f"area_size: {self.area_size} m is too small for the {self.task} layout (needs > "
                             f"{2 * (reach + 100.0):.0f} m)")
        if self.task == "pursuit_evasion" and not self.evader_spread < self.pursuer_ring < self.escape_radius:
            raise ValueError(f"pursuer_ring: must lie between evader_spread ({self.evader_spread}) and "
                             f"escape_radius ({self.escape_radius}), got {self.pursuer_ring}")
        if self.task == "area_defense" and not self.zone_radius < self.defender_range[0]:
            raise ValueError(f"defender_range: must start outside the zone (> zone_radius {self.zone_radius}), "
                             f"got {self.defender_range!r}")

    @classmethod
    def for_task(cls, task: str, **kwargs: object) -> TaskParams:
        """The defaults of ``task`` (paper sizes, speed caps) with ``kwargs`` replacing fields.

        The team sizes may also be given by their task's names (``n_defenders``, ``n_attackers``, ``n_escorts``,
        ``n_pursuers``, ``n_evaders``).

        :raises ValueError: on an unknown keyword.
        """
        check_task(task)
        n_blue, n_red = DEFAULT_SIZES[task]
        blue_speed, red_speed = DEFAULT_SPEEDS[task]
        values: dict[str, object] = {"n_blue": n_blue, "n_red": n_red, "blue_speed": blue_speed,
                                     "red_speed": red_speed}
        names = {f.name for f in fields(cls)} - {"task"}
        aliases = {v: ("n_blue" if side == "blue" else "n_red") for side, v in SIZE_KEYWORDS[task].items()}
        for key, value in kwargs.items():
            if key in aliases:
                values[aliases[key]] = value
            elif key in names:
                values[key] = value
            else:
                raise ValueError(f"unknown {task} option {key!r}; team sizes: {sorted(aliases)}, layout options: "
                                 f"{sorted(names)}")
        return cls(task=task, **values)  # type: ignore[arg-type]

    @property
    def centre(self) -> np.ndarray:
        """(2,) the centre of the area, m."""
        return np.array([0.5 * self.area_size, 0.5 * self.area_size])


@dataclass(frozen=True, eq=False)
class TeamLayout:
    """One episode's task geometry and the scenario the world is built from.

    :param task: one of :data:`TASKS`.
    :param spec: the scenario (row 0 = blue 0; module docstring for the row order).
    :param n_blue: blue ships (rows ``0 .. n_blue − 1``).
    :param n_red: red ships (the next ``n_red`` rows).
    :param stations: (n_blue + n_red, 2) the goal of each team ship's navigation stack, m.
    :param max_speed: (n_blue + n_red,) speed cap of each team ship, m/s (the action's top speed).
    :param escorted: escort: the escorted ship's fleet row (else None).
    :param escorted_goal: escort: (2,) the escorted ship's destination, m.
    :param zone_centre: area defense: (2,) centre of the defended zone, m.
    :param zone_radius: area defense: its radius, m.
    :param escape_centre: pursuit–evasion: (2,) the arena centre, m.
    :param escape_radius: pursuit–evasion: the escape distance from it, m.
    """

    task: str
    spec: ScenarioSpec
    n_blue: int
    n_red: int
    stations: np.ndarray
    max_speed: np.ndarray
    escorted: int | None = None
    escorted_goal: np.ndarray | None = None
    zone_centre: np.ndarray | None = None
    zone_radius: float | None = None
    escape_centre: np.ndarray | None = None
    escape_radius: float | None = None

    def __post_init__(self) -> None:
        check_task(self.task)
        n_team = self.n_blue + self.n_red
        n = 1 + len(self.spec.targets)
        if self.n_blue < 1 or self.n_red < 1 or n_team > n:
            raise ValueError(f"n_blue, n_red: need >= 1 each and n_blue + n_red <= {n} vessels, got "
                             f"{self.n_blue}, {self.n_red}")
        object.__setattr__(self, "stations", np.array(self.stations, dtype=np.float64).reshape(n_team, 2))
        object.__setattr__(self, "max_speed", np.array(self.max_speed, dtype=np.float64).reshape(n_team))
        need = {"area_defense": ("zone_centre", "zone_radius"), "escort": ("escorted", "escorted_goal"),
                "pursuit_evasion": ("escape_centre", "escape_radius")}[self.task]
        for name in need:
            if getattr(self, name) is None:
                raise ValueError(f"{name}: required for the {self.task} task")
        if self.escorted is not None and not n_team <= self.escorted < n:
            raise ValueError(f"escorted: must be a non-team fleet row in [{n_team}, {n}), got {self.escorted}")
        for name in ("escorted_goal", "zone_centre", "escape_centre"):
            v = getattr(self, name)
            if v is not None:
                object.__setattr__(self, name, np.array(v, dtype=np.float64).reshape(2))

    @property
    def n_vessels(self) -> int:
        """Vessels of the fleet (team ships, the escorted ship, the neutrals)."""
        return 1 + len(self.spec.targets)

    @property
    def blue(self) -> tuple[int, ...]:
        """Fleet rows of the blue team."""
        return tuple(range(self.n_blue))

    @property
    def red(self) -> tuple[int, ...]:
        """Fleet rows of the red team."""
        return tuple(range(self.n_blue, self.n_blue + self.n_red))

    @property
    def team_rows(self) -> tuple[int, ...]:
        """Fleet rows of both teams (the world's controlled rows)."""
        return tuple(range(self.n_blue + self.n_red))

    @property
    def neutrals(self) -> tuple[int, ...]:
        """Fleet rows of the neutral vessels."""
        first = self.n_blue + self.n_red + (self.escorted is not None)
        return tuple(range(first, self.n_vessels))

    def side_rows(self, side: str) -> tuple[int, ...]:
        """Fleet rows of ``side`` (``"blue"`` or ``"red"``)."""
        if side not in SIDES:
            raise ValueError(f"side: must be one of {SIDES}, got {side!r}")
        return self.blue if side == "blue" else self.red


# ---------------------------------------------------------------------------------------------------- building
Ship = tuple[float, float, float, float]  # north, east, heading (rad), speed (m/s)


def layout_from_ships(
    task: str,
    blue: Sequence[Ship],
    red: Sequence[Ship],
    *,
    neutrals: Sequence[TargetSpec] = (),
    blue_speed: float = 8.0,
    red_speed: float = 6.0,
    stations: Sequence[tuple[float, float]] | None = None,
    zone: tuple[tuple[float, float], float] | None = None,
    escorted: tuple[Ship, tuple[float, float]] | None = None,
    escape: tuple[tuple[float, float], float] | None = None,
    area: tuple[float, float, float, float] = (0.0, 6000.0, 0.0, 6000.0),
    islands: Sequence[IslandSpec] = (),
    resolution: float = 50.0,
    vessel_class: str = "viknes830",
    name: str | None = None,
) -> TeamLayout:
    """A layout with every ship placed by hand (constructed test episodes, studies of one situation).

    :param task: one of :data:`TASKS`.
    :param blue: (north, east, heading, speed) of each blue ship.
    :param red: the same for each red ship.
    :param neutrals: neutral vessels (any traffic behaviour).
    :param blue_speed: blue speed cap, m/s.
    :param red_speed: red speed cap, m/s.
    :param stations: navigation goal of each team ship (blue then red); default the task's (module docstring); a
        station within 1 m of its ship's start moves 100 m ahead of it.
    :param zone: area defense: ((north, east), radius) of the defended zone.
    :param escorted: escort: ((north, east, heading, speed), destination) of the escorted ship.
    :param escape: pursuit–evasion: ((north, east), radius) of the escape circle.
    :param area: the chart area.
    :param islands: islands of the chart.
    :param resolution: chart grid cell, m.
    :param vessel_class: class of the team ships and the escorted ship.
    :param name: scenario name.
    """
    check_task(task)
    if not blue or not red:
        raise ValueError("blue, red: each team needs at least one ship")
    ships = [tuple(float(x) for x in s) for s in (*blue, *red)]
    targets: list[TargetSpec] = []
    for k, (n, e, h, u) in enumerate(ships[1:], start=1):
        targets.append(TargetSpec(name=f"team{k}", vessel_class=vessel_class, north=n, east=e, course=h, speed=u))
    escorted_row = escorted_goal = None
    if escorted is not None:
        (n, e, h, u), goal = escorted
        escorted_row = len(ships)
        escorted_goal = np.array(goal, dtype=np.float64)
        targets.append(TargetSpec(name="escorted", vessel_class=vessel_class, north=n, east=e, course=h, speed=u,
                                  behaviour="waypoints", waypoints=[tuple(goal)], behaviour_params={"speed": u}))
    targets.extend(neutrals)
    zone_centre = None if zone is None else np.array(zone[0], dtype=np.float64)
    escape_centre = None if escape is None else np.array(escape[0], dtype=np.float64)
    if stations is None:
        stations = [_station(task, np.array(s[:2]), k < len(blue), zone_centre, escorted_goal, escape_centre,
                             None if escape is None else escape[1]) for k, s in enumerate(ships)]
    st = np.array(stations, dtype=np.float64).reshape(len(ships), 2)
    for k, (n, e, h, _) in enumerate(ships):
        if math.hypot(st[k, 0] - n, st[k, 1] - e) < 1.0:  # a route needs a goal apart from the start
            st[k] = (n, e) + 100.0 * _unit(h)
    own = OwnShipSpec(start=(ships[0][0], ships[0][1]), heading=ships[0][2], speed=ships[0][3],
                      goal=(float(st[0, 0]), float(st[0, 1])), vessel_class=vessel_class)
    spec = ScenarioSpec(name=name or f"{task}-constructed", own_ship=own, area=area, islands=list(islands),
                        targets=targets, resolution=resolution)
    speeds = [blue_speed] * len(blue) + [red_speed] * len(red)
    return TeamLayout(task=task, spec=spec, n_blue=len(blue), n_red=len(red), stations=st, max_speed=speeds,
                      escorted=escorted_row, escorted_goal=escorted_goal, zone_centre=zone_centre,
                      zone_radius=None if zone is None else float(zone[1]), escape_centre=escape_centre,
                      escape_radius=None if escape is None else float(escape[1]))


def _station(task: str, pos: np.ndarray, is_blue: bool, zone: np.ndarray | None, escorted_goal: np.ndarray | None,
             escape: np.ndarray | None, escape_radius: float | None) -> np.ndarray:
    """The navigation goal of a team ship (module docstring)."""
    if task == "area_defense":
        return np.array(zone)
    if task == "escort":
        return np.array(escorted_goal)
    if is_blue:
        return np.array(escape)
    d = pos - escape
    r = float(np.hypot(*d))
    direction = d / r if r > 1e-9 else np.array([1.0, 0.0])
    return escape + direction * float(escape_radius)


# ---------------------------------------------------------------------------------------------------- generation
def generate_layout(params: TaskParams, rng: np.random.Generator) -> TeamLayout:
    """A seeded layout of ``params.task`` (same generator state ⇒ the same layout, bit for bit).

    :param params: sizes and geometry.
    :param rng: the random generator (the env's ``np_random``).
    :raises ~sb3_colregs.scenarios.GenerationError: when the constraints cannot be met in ``_MAX_TRIES`` draws.
    """
    if not isinstance(params, TaskParams):
        raise ValueError(f"params: must be a TaskParams, got {type(params).__name__}")
    build = {"area_defense": _area_defense, "escort": _escort, "pursuit_evasion": _pursuit_evasion}[params.task]
    return build(params, rng)


def _ring(rng: np.random.Generator, n: int, centre: np.ndarray, radius: tuple[float, float], mid: float,
          half_width: float, min_gap: float) -> list[np.ndarray]:
    """``n`` points at distance U(radius) from ``centre`` with bearings spread over mid ± half_width, ≥ min_gap
    apart (evenly spaced slots with a jitter of a third of a slot)."""
    for _ in range(_MAX_TRIES):
        slots = np.linspace(-half_width, half_width, n) if n > 1 else np.zeros(1)
        slot = 2 * half_width / max(n - 1, 1)
        theta = mid + slots + rng.uniform(-slot / 3, slot / 3, n) * (n > 1)
        r = rng.uniform(radius[0], radius[1], n)
        pts = [centre + r[i] * _unit(float(theta[i])) for i in range(n)]
        if all(np.hypot(*(a - b)) >= min_gap for i, a in enumerate(pts) for b in pts[i + 1:]):
            return pts
    raise GenerationError(f"could not place {n} ships {min_gap} m apart on the ring {radius}")


def _area_defense(p: TaskParams, rng: np.random.Generator) -> TeamLayout:
    zone = p.centre + rng.uniform(-200.0, 200.0, 2)
    attack = float(rng.uniform(-math.pi, math.pi))
    red = _ring(rng, p.n_red, zone, p.attacker_range, attack, math.radians(60.0), 250.0)
    blue = _ring(rng, p.n_blue, zone, p.defender_range, attack, math.radians(45.0), 150.0)
    blue_ships = [(*b, _bearing(zone, b), p.start_speed) for b in blue]
    red_ships = [(*r, _bearing(r, zone), p.start_speed) for r in red]
    keep = [(zone, p.zone_radius + 100.0)]
    return _finish(p, rng, blue_ships, red_ships, keep, zone=(zone, p.zone_radius))


def _escort(p: TaskParams, rng: np.random.Generator) -> TeamLayout:
    course = float(rng.uniform(-math.pi, math.pi))
    start = p.centre - 0.5 * p.route_length * _unit(course)
    goal = p.centre + 0.5 * p.route_length * _unit(course)
    side = 1.0 if rng.random() < 0.5 else -1.0
    # Attackers come from one beam, spread over 60° around a bearing 45°–135° off the route's course.
    mid = course + side * float(rng.uniform(math.radians(45.0), math.radians(135.0)))
    red = _ring(rng, p.n_red, p.centre, p.attacker_range, mid, math.radians(30.0), 250.0)
    # Escorts on a ring around the escorted ship, evenly spread, the first one ahead.
    theta = course + np.linspace(0.0, 2 * math.pi, p.n_blue, endpoint=False) + rng.uniform(-0.2, 0.2)
    blue = [start + p.escort_distance * _unit(float(t)) for t in theta]
    blue_ships = [(*b, course, p.start_speed) for b in blue]
    red_ships = [(*r, _bearing(r, p.centre), p.start_speed) for r in red]
    route = [(start + s * (goal - start), 150.0) for s in np.linspace(0.0, 1.0, 11)]
    escorted = ((*start, course, p.escorted_speed), (float(goal[0]), float(goal[1])))
    return _finish(p, rng, blue_ships, red_ships, route, escorted=escorted, avoid_route=(start, goal))


def _pursuit_evasion(p: TaskParams, rng: np.random.Generator) -> TeamLayout:
    centre = p.centre
    red = _ring(rng, p.n_red, centre, (0.0, p.evader_spread), float(rng.uniform(-math.pi, math.pi)), math.pi,
                min(100.0, p.evader_spread / max(p.n_red, 1)))
    spin = float(rng.uniform(-math.pi, math.pi))
    half = math.pi * (1.0 - 1.0 / p.n_blue)  # evenly around the circle
    blue = _ring(rng, p.n_blue, centre, (p.pursuer_ring, p.pursuer_ring), spin, half, 150.0)
    blue_ships = [(*b, _bearing(b, centre), p.start_speed) for b in blue]
    red_ships = [(*r, float(rng.uniform(-math.pi, math.pi)), p.start_speed) for r in red]
    return _finish(p, rng, blue_ships, red_ships, [(centre, p.escape_radius * 0.25)],
                   escape=(centre, p.escape_radius))


def _neutrals(p: TaskParams, rng: np.random.Generator, starts: list[np.ndarray],
              avoid_route: tuple[np.ndarray, np.ndarray] | None, horizon: float) -> list[TargetSpec]:
    """Neutral vessels on tracks through the middle of the area (module docstring)."""
    kinds = draw_behaviours(rng, p.n_neutrals, p.neutral_behaviours)
    out: list[TargetSpec] = []
    half = 0.5 * p.area_size
    for k, kind in enumerate(kinds):
        for _ in range(_MAX_TRIES):
            theta = float(rng.uniform(-math.pi, math.pi))
            pos = p.centre + (half - 300.0) * _unit(theta)
            aim = p.centre + rng.uniform(-0.25, 0.25, 2) * half
            course = _bearing(pos, aim)
            speed = float(rng.uniform(*p.neutral_speed))
            waypoints = None
            if kind == "waypoints":
                waypoints = _route(p, rng, pos, aim, course)
                if waypoints is None:
                    continue
            legs = _legs(pos, course, speed, horizon, waypoints)
            if min(_point_segment(s, a, b) for s in starts for a, b, _, _, _ in legs) < p.neutral_clearance:
                continue
            if avoid_route is not None:
                a, b = avoid_route
                esc_course = _bearing(a, b)
                esc_velocity = p.escorted_speed * _unit(esc_course)
                # In time, not in space: the escorted ship's route crosses the middle like every neutral track.
                sep = min(min_track_separation((a + t0 * esc_velocity)[None, :], np.array([esc_course]),
                                               np.array([p.escorted_speed]), start, leg_course, speed, duration)
                          for start, _, t0, duration, leg_course in legs)
                if sep < p.neutral_clearance:
                    continue
            out.append(TargetSpec(name=f"neutral{k}", vessel_class=p.vessel_class, north=float(pos[0]),
                                  east=float(pos[1]), course=course, speed=speed, behaviour=kind,
                                  waypoints=None if waypoints is None else [(float(w[0]), float(w[1]))
                                                                            for w in waypoints]))
            break
        else:
            raise GenerationError(f"could not place neutral {k} clear of the team starts")
    return out


def _route(p: TaskParams, rng: np.random.Generator, pos: np.ndarray, aim: np.ndarray, course: float
           ) -> np.ndarray | None:
    """(2, 2) waypoints of a ``waypoints`` neutral: on towards ``aim`` for 60–100 % of the way, a turn of 30°–90°
    to either side, a second leg of 15–30 % of the area's side; None when a waypoint is within 300 m of the
    edge (the caller draws again)."""
    first = float(np.hypot(*(aim - pos))) * float(rng.uniform(0.6, 1.0))
    turn = (1.0 if rng.random() < 0.5 else -1.0) * float(rng.uniform(math.radians(30.0), math.radians(90.0)))
    second = p.area_size * float(rng.uniform(0.15, 0.3))
    w1 = pos + first * _unit(course)
    w2 = w1 + second * _unit(course + turn)
    wps = np.array([w1, w2])
    inside = (wps >= 300.0) & (wps <= p.area_size - 300.0)
    return wps if bool(inside.all()) else None


Leg = tuple[np.ndarray, np.ndarray, float, float, float]  # start, end, start time (s), duration (s), course


def _legs(pos: np.ndarray, course: float, speed: float, horizon: float, waypoints: np.ndarray | None) -> list[Leg]:
    """The planned track over ``horizon`` as legs: the straight track, or the route through ``waypoints`` and on
    along its last leg."""
    if waypoints is None or speed <= 0.0:
        return [(pos, pos + horizon * speed * _unit(course), 0.0, horizon, course)]
    points = [pos, *waypoints]
    out: list[Leg] = []
    t = 0.0
    for a, b in itertools.pairwise(points):
        duration = float(np.hypot(*(b - a))) / speed
        out.append((a, b, t, duration, _bearing(a, b)))
        t += duration
    rest = max(horizon - t, 0.0)
    last = _bearing(points[-2], points[-1])
    out.append((points[-1], points[-1] + rest * speed * _unit(last), t, rest, last))
    return out


def _point_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    d = b - a
    s = float(np.clip(np.dot(p - a, d) / max(float(np.dot(d, d)), 1e-12), 0.0, 1.0))
    return float(np.hypot(*(p - (a + s * d))))


def _finish(p: TaskParams, rng: np.random.Generator, blue: list[Ship], red: list[Ship],
            keep: list[tuple[np.ndarray, float]], *, zone: tuple[np.ndarray, float] | None = None,
            escorted: tuple[Ship, tuple[float, float]] | None = None,
            escape: tuple[np.ndarray, float] | None = None,
            avoid_route: tuple[np.ndarray, np.ndarray] | None = None) -> TeamLayout:
    """Neutrals, islands and the spec around the placed team ships."""
    starts = [np.array(s[:2]) for s in (*blue, *red)]
    horizon = 2.0 * p.area_size / max(p.neutral_speed[0], 1.0)
    neutrals = _neutrals(p, rng, starts, avoid_route, horizon)
    area = (0.0, p.area_size, 0.0, p.area_size)
    islands: list[IslandSpec] = []
    if p.n_islands:
        discs = [((float(s[0]), float(s[1])), 250.0) for s in starts] + [((float(c[0]), float(c[1])), r)
                                                                         for c, r in keep]
        for t in neutrals:
            if t.waypoints is None:
                v = _unit(t.course)
                for s in np.linspace(0.0, 2.0 * p.area_size, 30):
                    q = np.array(t.position) + s * v
                    discs.append(((float(q[0]), float(q[1])), 250.0))
                continue
            # A route: discs at most 200 m apart along its legs (as dense as the straight track's).
            reach = 2.0 * p.area_size / t.speed if t.speed > 0.0 else 0.0
            for a, b, *_ in _legs(np.array(t.position), t.course, t.speed, reach, np.array(t.waypoints)):
                n = max(2, math.ceil(float(np.hypot(*(b - a))) / 200.0) + 1)
                for q in np.linspace(a, b, n):
                    discs.append(((float(q[0]), float(q[1])), 250.0))
        polys = random_islands(rng, area, p.n_islands, radius_range=(150.0, 350.0), keep_clear=discs)
        islands = [IslandSpec(vertices=[(float(x), float(y)) for x, y in poly.exterior.coords[:-1]])
                   for poly in polys]
    name = f"{p.task}-{p.n_blue}v{p.n_red}"
    layout = layout_from_ships(p.task, blue, red, neutrals=neutrals, blue_speed=p.blue_speed, red_speed=p.red_speed,
                               zone=None if zone is None else ((float(zone[0][0]), float(zone[0][1])), zone[1]),
                               escorted=escorted,
                               escape=None if escape is None else ((float(escape[0][0]), float(escape[0][1])),
                                                                   escape[1]),
                               area=area, islands=islands, resolution=p.resolution, vessel_class=p.vessel_class,
                               name=name)
    return layout


def with_time_limit(layout: TeamLayout, time_limit: float) -> TeamLayout:
    """The layout with its scenario's time limit set (s)."""
    check_positive("time_limit", time_limit)
    return replace(layout, spec=replace(layout.spec, time_limit=float(time_limit)))


def heading_to(a: np.ndarray, b: np.ndarray) -> float:
    """Bearing from ``a`` to ``b`` (rad, clockwise from north, wrapped)."""
    return float(wrap_to_pi(_bearing(np.asarray(a), np.asarray(b))))

