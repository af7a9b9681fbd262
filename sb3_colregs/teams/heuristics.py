"""Heuristic team policies: opponents inside the env, baselines for the learning side.

Every heuristic is a :class:`~sb3_colregs.teams.view.TeamPolicy` (``act(view, rng)``) that reads the ground truth
of a :class:`~sb3_colregs.teams.view.TeamView` and works for the side(s) and task(s) it names; any of them can
drive either the opponent (``env.set_opponent(name)``) or the learning team (``policy.act(env.team_view(
env.learning_team), rng)``), so heuristic-vs-heuristic baselines run through the same env. They are deterministic
given the env's generator (only :class:`Evasive` draws from it, at its feint times).

Each ship's command is a heading and a speed; :func:`steer` turns them into an action with the Nomoto cascade
:class:`~sb3_colregs.navigation.steering.HeadingController` and, first, a small safety layer towards neutral
vessels: while some neutral's predicted CPA along the intended velocity is closer than ``avoid_distance`` within
``avoid_horizon`` (and it is inside 1.5 km), the heading command turns ``avoid_turn`` to starboard (Rules 8, 16: a
starboard alteration in good time), then a clearance layer (:mod:`sb3_colregs.teams.avoidance`) that bends the
heading only as far as needed to keep the look-ahead clear of the chart's land and the ship clear of its teammates
(who yield by index), so that what a heuristic is for is unchanged in open water. Ships out of play get rudder 0
and speed command U_min.

Blue (the capturing side: defenders, escorts, pursuers):

- :class:`GreedyPursuit` (``"greedy_pursuit"``): every ship heads straight at its nearest active red ship (pure
  pursuit; several may chase the same one).
- :class:`Interceptor` (``"intercept"``): ships are paired one to one with red ships (closest pairs first; spare
  ships take their nearest) and head for the closed-form intercept point :func:`intercept_point` of a target on
  a straight track (pure pursuit when no intercept exists).
- :class:`FlankSplit` (``"flank_split"``): the pairing of ``intercept``, but the ships of one target approach from
  opposite flanks (ordered by the side they are on, so they do not cross each other's way; a lone ship from its
  own side): their aim point is offset ``flank_offset`` to either side of the target's track until they are
  within ``engage_range``, then they intercept.
- :class:`ZoneGuard` (``"zone_guard"``, area defense): each ship guards the point of the zone's perimeter ring
  (``zone_radius + guard_margin``) in the bearing of its paired attacker and intercepts it once the attacker is
  within ``engage_range`` of that point.
- :class:`EscortScreen` (``"escort_screen"``, escort): ships keep stations on a ring around the escorted ship and
  the nearest free escort intercepts each attacker that comes within ``engage_range`` of it.

Red (attackers, evaders). Their *objective* is the zone centre (area defense), the escorted ship (escort; its
intercept point) or the escape circle radially outwards (pursuit–evasion):

- :class:`DirectRush` (``"direct_rush"``): straight at the objective at full speed.
- :class:`SplitRush` (``"split_rush"``): a coordinated split: the ships take approach bearings ``spread`` apart
  around the objective (in the order of their present bearings) and run in from there.
- :class:`Evasive` (``"evasive"``): towards the objective, pushed away from blue ships inside ``threat_range``,
  with feints: at exponential intervals (mean ``feint_interval``) a ship swings ``feint_angle`` to a random side
  for ``feint_duration`` seconds.
- :class:`GapRunner` (``"gap_runner"``): through the largest angular gap between the active blue ships as seen
  from the objective (area defense, escort) or the arena centre (pursuit–evasion).

:class:`HoldCourse` (``"hold_course"``, both sides) keeps every ship's heading and speed: the straight-running
target of the tests and a do-nothing baseline.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from sb3_colregs.navigation.steering import HeadingController
from sb3_colregs.teams.avoidance import Clearance, clear_heading
from sb3_colregs.teams.view import TeamView
from sb3_colregs.units import wrap_to_pi

__all__ = [
    "HEURISTICS",
    "DirectRush",
    "EscortScreen",
    "Evasive",
    "FlankSplit",
    "GapRunner",
    "GreedyPursuit",
    "Heuristic",
    "HoldCourse",
    "Interceptor",
    "SplitRush",
    "ZoneGuard",
    "heuristics_for",
    "intercept_point",
    "make_heuristic",
    "steer",
]

_ALL_TASKS = ("escort", "area_defense", "pursuit_evasion")


def _unit(theta: float) -> np.ndarray:
    return np.array([math.cos(theta), math.sin(theta)])


def _bearing(a: np.ndarray, b: np.ndarray) -> float:
    return math.atan2(float(b[1] - a[1]), float(b[0] - a[0]))


def intercept_point(own: np.ndarray, speed: float, target: np.ndarray, target_velocity: np.ndarray
                    ) -> tuple[np.ndarray, float] | None:
    """Where a ship at ``own`` running at ``speed`` meets a target on a straight track, and when.

    The earliest t >= 0 with |target + v t − own| = speed · t: the smallest non-negative root of
    (v·v − s²) t² + 2 (d·v) t + d·d = 0, d = target − own.

    :param own: (2,) position of the interceptor, m.
    :param speed: its speed, m/s (> 0).
    :param target: (2,) the target's position, m.
    :param target_velocity: (2,) its ground velocity, m/s.
    :return: ``(point, t)``, or None when the target cannot be reached.
    """
    d = np.asarray(target, dtype=np.float64) - np.asarray(own, dtype=np.float64)
    v = np.asarray(target_velocity, dtype=np.float64)
    a = float(v @ v) - speed * speed
    b = 2.0 * float(d @ v)
    c = float(d @ d)
    if c == 0.0:
        return np.array(target, dtype=np.float64), 0.0
    if abs(a) < 1e-12:
        if b >= 0.0:
            return None
        t = -c / b
    else:
        disc = b * b - 4.0 * a * c
        if disc < 0.0:
            return None
        roots = sorted(((-b - math.sqrt(disc)) / (2 * a), (-b + math.sqrt(disc)) / (2 * a)))
        positive = [r for r in roots if r >= 0.0]
        if not positive:
            return None
        t = positive[0]
    if not math.isfinite(t):  # a vanishing closing speed: the meeting is at infinity, i.e. never
        return None
    return np.asarray(target, dtype=np.float64) + v * t, float(t)


def _avoid(view: TeamView, i: int, heading: float, speed: float, distance: float, horizon: float,
           turn: float) -> float:
    """The heading command after the neutral safety layer (module docstring)."""
    if not len(view.neutral_position):
        return heading
    p = view.neutral_position - view.position[i]
    w = view.neutral_velocity - speed * _unit(heading)[None, :]
    w2 = np.einsum("ij,ij->i", w, w)
    moving = w2 > 1e-12
    tcpa = np.where(moving, -np.einsum("ij,ij->i", p, w) / np.where(moving, w2, 1.0), 0.0)
    closest = p + w * np.clip(tcpa, 0.0, horizon)[:, None]
    dcpa = np.hypot(closest[:, 0], closest[:, 1])
    rng = np.hypot(p[:, 0], p[:, 1])
    if np.any((rng < 1500.0) & (tcpa > 0.0) & (tcpa < horizon) & (dcpa < distance)):
        return float(wrap_to_pi(heading + turn))
    return heading


#: The default clearance layer of :func:`steer` (land and teammates on).
CLEARANCE = Clearance()


def steer(view: TeamView, i: int, heading: float, speed: float, *, avoid: bool = True,
          avoid_distance: float = 250.0, avoid_horizon: float = 90.0, avoid_turn: float = math.radians(45.0),
          clearance: Clearance | None = CLEARANCE, planned: dict[int, tuple[float, float]] | None = None
          ) -> np.ndarray:
    """The action of ship ``i`` of ``view`` for a heading and a speed command (module docstring).

    :param view: the side's view.
    :param i: index of the ship in ``view.agents``.
    :param heading: heading command, rad.
    :param speed: speed command through water, m/s (clipped to [U_min, ``view.max_speed[i]``]).
    :param avoid: apply the neutral safety layer.
    :param avoid_distance: m, see the module docstring.
    :param avoid_horizon: s.
    :param avoid_turn: rad to starboard.
    :param clearance: the land / teammate clearance layer (:class:`~sb3_colregs.teams.avoidance.Clearance`),
        None for none.
    :param planned: the (heading, speed) commands already given to teammates this step, by index; the final
        command of ship ``i`` is added to it (so that ships steered in index order see each other's intent).
    :return: (2,) float32 action in [-1, 1].
    """
    p = view.params[i]
    top = float(view.max_speed[i])
    speed = float(np.clip(speed, p.U_min, top))
    if avoid:
        heading = _avoid(view, i, heading, speed, avoid_distance, avoid_horizon, avoid_turn)
    if clearance is not None and (clearance.land or clearance.teammates):
        heading = clear_heading(view, i, heading, speed, clearance, planned)
    if planned is not None:
        planned[i] = (heading, speed)
    rudder = float(HeadingController(p).rudder(heading, float(view.heading[i]), float(view.yaw_rate[i]),
                                               max(float(view.water_speed[i]), 0.1)))
    span = top - p.U_min
    a1 = 2.0 * (speed - p.U_min) / span - 1.0 if span > 0 else -1.0
    return np.clip(np.array([rudder / p.delta_max, a1], dtype=np.float32), -1.0, 1.0)


def _pair(own: np.ndarray, own_active: np.ndarray, other: np.ndarray, other_active: np.ndarray) -> np.ndarray:
    """Target index per own ship (−1: none): closest pairs first, one to one; spare ships take their nearest."""
    out = np.full(len(own), -1, dtype=np.int64)
    mine = np.flatnonzero(own_active)
    theirs = np.flatnonzero(other_active)
    if not len(mine) or not len(theirs):
        return out
    d = np.hypot(own[mine, None, 0] - other[None, theirs, 0], own[mine, None, 1] - other[None, theirs, 1])
    free_own, free_other = set(range(len(mine))), set(range(len(theirs)))
    for flat in np.argsort(d, axis=None, kind="stable"):
        a, b = divmod(int(flat), len(theirs))
        if a in free_own and b in free_other:
            out[mine[a]] = theirs[b]
            free_own.discard(a)
            free_other.discard(b)
            if not free_own or not free_other:
                break
    for a in free_own:
        out[mine[a]] = theirs[int(np.argmin(d[a]))]
    return out


@dataclass
class Heuristic:
    """Base of the heuristics: loops over the active ships of the view and steers each one.

    :param avoid_neutrals: apply :func:`steer`'s neutral safety layer.
    :param avoid_land: keep the ships' look-ahead clear of land (:mod:`~sb3_colregs.teams.avoidance`).
    :param avoid_teammates: keep the ships clear of each other.
    """

    name: ClassVar[str] = ""
    sides: ClassVar[tuple[str, ...]] = ("blue", "red")
    tasks: ClassVar[tuple[str, ...]] = _ALL_TASKS
    needs_observations: ClassVar[bool] = False

    avoid_neutrals: bool = True
    avoid_land: bool = True
    avoid_teammates: bool = True

    def clearance(self) -> Clearance:
        """The clearance layer of this heuristic's :func:`steer` calls."""
        if self.avoid_land and self.avoid_teammates:
            return CLEARANCE
        return Clearance(land=self.avoid_land, teammates=self.avoid_teammates)

    def check(self, view: TeamView) -> None:
        """Raise a ``ValueError`` when this heuristic does not play ``view``'s side or task."""
        if view.side not in self.sides or view.task not in self.tasks:
            raise ValueError(f"opponent: heuristic {self.name!r} plays sides {self.sides} in tasks {self.tasks}, "
                             f"not the {view.side} side of {view.task!r}")

    def reset(self, view: TeamView, rng: np.random.Generator) -> None:
        """Start an episode (checks the side and task)."""
        self.check(view)

    def act(self, view: TeamView, rng: np.random.Generator) -> dict[str, np.ndarray]:
        """One action per agent of ``view`` (module docstring)."""
        commands = self.commands(view, rng)
        clearance = self.clearance()
        planned: dict[int, tuple[float, float]] = {}
        out: dict[str, np.ndarray] = {}
        for i, agent in enumerate(view.agents):
            if not view.active[i] or commands[i] is None:
                out[agent] = np.array([0.0, -1.0], dtype=np.float32)
            else:
                heading, speed = commands[i]
                out[agent] = steer(view, i, heading, speed, avoid=self.avoid_neutrals, clearance=clearance,
                                   planned=planned)
        return out

    def commands(self, view: TeamView, rng: np.random.Generator) -> list[tuple[float, float] | None]:
        """(heading, speed) per ship (None: nothing to do)."""
        raise NotImplementedError


# ---------------------------------------------------------------------------------------------------- both sides
@dataclass
class HoldCourse(Heuristic):
    """Keep every ship's present heading and speed through water."""

    name: ClassVar[str] = "hold_course"

    def commands(self, view: TeamView, rng: np.random.Generator) -> list[tuple[float, float] | None]:
        return [(float(view.heading[i]), float(view.water_speed[i])) for i in range(view.n)]


# ---------------------------------------------------------------------------------------------------- blue
@dataclass
class GreedyPursuit(Heuristic):
    """Pure pursuit of the nearest active red ship at full speed."""

    name: ClassVar[str] = "greedy_pursuit"
    sides: ClassVar[tuple[str, ...]] = ("blue",)

    def commands(self, view: TeamView, rng: np.random.Generator) -> list[tuple[float, float] | None]:
        out: list[tuple[float, float] | None] = [None] * view.n
        theirs = np.flatnonzero(view.opp_active)
        if not len(theirs):
            return out
        for i in range(view.n):
            d = np.hypot(*(view.opp_position[theirs] - view.position[i]).T)
            j = theirs[int(np.argmin(d))]
            out[i] = (_bearing(view.position[i], view.opp_position[j]), float(view.max_speed[i]))
        return out


@dataclass
class Interceptor(Heuristic):
    """One-to-one pairing and the closed-form intercept point of each paired target."""

    name: ClassVar[str] = "intercept"
    sides: ClassVar[tuple[str, ...]] = ("blue",)

    def aim(self, view: TeamView, i: int, j: int) -> np.ndarray:
        """Intercept point of red ship ``j`` for ship ``i`` (its position when there is none)."""
        hit = intercept_point(view.position[i], float(view.max_speed[i]), view.opp_position[j], view.opp_velocity[j])
        return view.opp_position[j] if hit is None else hit[0]

    def commands(self, view: TeamView, rng: np.random.Generator) -> list[tuple[float, float] | None]:
        pairs = _pair(view.position, view.active, view.opp_position, view.opp_active)
        out: list[tuple[float, float] | None] = [None] * view.n
        for i, j in enumerate(pairs):
            if j >= 0:
                out[i] = (_bearing(view.position[i], self.aim(view, i, int(j))), float(view.max_speed[i]))
        return out


@dataclass
class FlankSplit(Interceptor):
    """Pairs as :class:`Interceptor`, approaches from alternate flanks of the target's track.

    :param flank_offset: lateral offset of the aim point from the target's track, m.
    :param engage_range: inside this range of its target a ship intercepts directly, m.
    """

    name: ClassVar[str] = "flank_split"
    flank_offset: float = 600.0
    engage_range: float = 500.0

    @staticmethod
    def _starboard(view: TeamView, i: int, j: int) -> np.ndarray:
        """Unit vector to starboard of red ship ``j``'s track (of the line from ship ``i`` when it is stopped)."""
        vel = view.opp_velocity[j]
        speed = float(np.hypot(*vel))
        los = view.opp_position[j] - view.position[i]
        track = vel / speed if speed > 0.1 else los / max(float(np.hypot(*los)), 1e-9)
        return np.array([-track[1], track[0]])

    def flank_signs(self, view: TeamView, pairs: np.ndarray) -> np.ndarray:
        """+1 (starboard of the target's track) or −1 (port) per ship. The ships of one target, ordered from its
        starboard to its port side, take +1, −1, +1, ...: they split without crossing each other's way; a lone
        ship takes the flank it is on."""
        signs = np.zeros(len(pairs))
        for j in np.unique(pairs[pairs >= 0]):
            mine = np.flatnonzero(pairs == j)
            lateral = np.array([float((view.position[i] - view.opp_position[j]) @ self._starboard(view, i, j))
                                for i in mine])
            if len(mine) == 1:
                signs[mine[0]] = 1.0 if lateral[0] >= 0.0 else -1.0
                continue
            order = mine[np.argsort(-lateral, kind="stable")]
            signs[order] = [1.0 if k % 2 == 0 else -1.0 for k in range(len(mine))]
        return signs

    def aim_points(self, view: TeamView) -> list[np.ndarray | None]:
        """The aim point of every ship (None: no target)."""
        pairs = _pair(view.position, view.active, view.opp_position, view.opp_active)
        signs = self.flank_signs(view, pairs)
        out: list[np.ndarray | None] = [None] * view.n
        for i, j in enumerate(pairs):
            if j < 0:
                continue
            tgt = view.opp_position[j]
            rng_ = float(np.hypot(*(tgt - view.position[i])))
            if rng_ <= self.engage_range:
                out[i] = self.aim(view, i, int(j))
                continue
            out[i] = tgt + signs[i] * min(self.flank_offset, 0.5 * rng_) * self._starboard(view, i, int(j))
        return out

    def commands(self, view: TeamView, rng: np.random.Generator) -> list[tuple[float, float] | None]:
        return [None if a is None else (_bearing(view.position[i], a), float(view.max_speed[i]))
                for i, a in enumerate(self.aim_points(view))]


@dataclass
class ZoneGuard(Interceptor):
    """Guard the zone's perimeter ring in the bearing of the paired attacker; intercept it when it comes close.

    :param guard_margin: the guard ring's distance outside the zone, m.
    :param engage_range: an attacker this close to its guard point is intercepted, m.
    """

    name: ClassVar[str] = "zone_guard"
    tasks: ClassVar[tuple[str, ...]] = ("area_defense",)
    guard_margin: float = 300.0
    engage_range: float = 900.0

    def guard_point(self, view: TeamView, j: int) -> np.ndarray:
        """The guard ring's point in the bearing of red ship ``j`` from the zone centre."""
        c = view.zone_centre
        return c + (float(view.zone_radius) + self.guard_margin) * _unit(_bearing(c, view.opp_position[j]))

    def commands(self, view: TeamView, rng: np.random.Generator) -> list[tuple[float, float] | None]:
        pairs = _pair(view.position, view.active, view.opp_position, view.opp_active)
        out: list[tuple[float, float] | None] = [None] * view.n
        for i, j in enumerate(pairs):
            if j < 0:
                continue
            guard = self.guard_point(view, int(j))
            if float(np.hypot(*(view.opp_position[j] - guard))) <= self.engage_range:
                out[i] = (_bearing(view.position[i], self.aim(view, i, int(j))), float(view.max_speed[i]))
            else:
                d = float(np.hypot(*(guard - view.position[i])))
                # Slow down on the way into the guard point so that the ship holds it instead of circling.
                out[i] = (_bearing(view.position[i], guard), min(float(view.max_speed[i]), d / 30.0))
        return out


@dataclass
class EscortScreen(Interceptor):
    """Stations on a ring around the escorted ship; the nearest free escort intercepts a close attacker.

    :param station_radius: radius of the station ring, m.
    :param engage_range: an attacker this close to the escorted ship is intercepted, m.
    """

    name: ClassVar[str] = "escort_screen"
    tasks: ClassVar[tuple[str, ...]] = ("escort",)
    station_radius: float = 300.0
    engage_range: float = 1200.0

    def stations(self, view: TeamView) -> np.ndarray:
        """(n, 2) the station of every escort (evenly on the ring, the first ahead of the escorted ship)."""
        v = view.escorted_velocity
        course = math.atan2(float(v[1]), float(v[0])) if float(np.hypot(*v)) > 0.1 else 0.0
        theta = course + np.linspace(0.0, 2 * math.pi, view.n, endpoint=False)
        return view.escorted_position[None, :] + self.station_radius * np.stack((np.cos(theta), np.sin(theta)), -1)

    def commands(self, view: TeamView, rng: np.random.Generator) -> list[tuple[float, float] | None]:
        out: list[tuple[float, float] | None] = [None] * view.n
        threat = view.opp_active & (np.hypot(*(view.opp_position - view.escorted_position).T) <= self.engage_range)
        busy = np.zeros(view.n, dtype=bool)
        for j in np.flatnonzero(threat)[np.argsort(np.hypot(*(view.opp_position[threat] -
                                                              view.escorted_position).T), kind="stable")]:
            free = np.flatnonzero(view.active & ~busy)
            if not len(free):
                break
            i = int(free[np.argmin(np.hypot(*(view.position[free] - view.opp_position[j]).T))])
            busy[i] = True
            out[i] = (_bearing(view.position[i], self.aim(view, i, int(j))), float(view.max_speed[i]))
        st = self.stations(view)
        for i in np.flatnonzero(view.active & ~busy):
            aim = st[i] + 30.0 * view.escorted_velocity
            d = float(np.hypot(*(aim - view.position[i])))
            speed = float(np.hypot(*view.escorted_velocity)) + d / 30.0
            out[i] = (_bearing(view.position[i], aim), min(float(view.max_speed[i]), speed))
        return out


# ---------------------------------------------------------------------------------------------------- red
def objective(view: TeamView, i: int) -> np.ndarray:
    """The point red ship ``i`` heads for: the zone centre, the escorted ship's intercept point, or the point of the
    escape circle radially outwards from the arena centre."""
    if view.task == "area_defense":
        return np.array(view.zone_centre)
    if view.task == "escort":
        hit = intercept_point(view.position[i], float(view.max_speed[i]), view.escorted_position,
                              view.escorted_velocity)
        return np.array(view.escorted_position) if hit is None else hit[0]
    c = view.escape_centre
    d = view.position[i] - c
    r = float(np.hypot(*d))
    direction = d / r if r > 1e-6 else _unit(float(view.heading[i]))
    return c + direction * (float(view.escape_radius) + 200.0)


def _centre(view: TeamView) -> np.ndarray:
    """The centre the red ships split around: zone centre, escorted ship, arena centre."""
    if view.task == "area_defense":
        return np.array(view.zone_centre)
    if view.task == "escort":
        return np.array(view.escorted_position)
    return np.array(view.escape_centre)


@dataclass
class DirectRush(Heuristic):
    """Straight at the objective at full speed."""

    name: ClassVar[str] = "direct_rush"
    sides: ClassVar[tuple[str, ...]] = ("red",)

    def commands(self, view: TeamView, rng: np.random.Generator) -> list[tuple[float, float] | None]:
        return [(_bearing(view.position[i], objective(view, i)), float(view.max_speed[i])) for i in range(view.n)]


@dataclass
class SplitRush(Heuristic):
    """Approach bearings ``spread`` apart around the objective, then run in.

    :param spread: angle between neighbouring approach bearings, rad.
    :param approach_radius: distance from the centre of the approach points (area defense, escort), m.
    """

    name: ClassVar[str] = "split_rush"
    sides: ClassVar[tuple[str, ...]] = ("red",)
    spread: float = math.radians(50.0)
    approach_radius: float = 1200.0

    def slots(self, view: TeamView) -> np.ndarray:
        """(n,) approach bearing of every ship around the centre: ``spread`` apart, centred on the team's mean
        bearing, given out in the order of the ships' present bearings."""
        c = _centre(view)
        bearings = np.array([_bearing(c, view.position[i]) for i in range(view.n)])
        mid = math.atan2(float(np.sin(bearings).mean()), float(np.cos(bearings).mean()))
        rel = wrap_to_pi(bearings - mid)
        order = np.argsort(rel, kind="stable")
        out = np.empty(view.n)
        out[order] = mid + self.spread * (np.arange(view.n) - 0.5 * (view.n - 1))
        return out

    def commands(self, view: TeamView, rng: np.random.Generator) -> list[tuple[float, float] | None]:
        c = _centre(view)
        slots = self.slots(view)
        out: list[tuple[float, float] | None] = []
        for i in range(view.n):
            if view.task == "pursuit_evasion":
                aim = c + (float(view.escape_radius) + 200.0) * _unit(float(slots[i]))
            else:
                point = c + self.approach_radius * _unit(float(slots[i]))
                near = float(np.hypot(*(view.position[i] - c))) <= self.approach_radius + 150.0
                aim = objective(view, i) if near else point
            out.append((_bearing(view.position[i], aim), float(view.max_speed[i])))
        return out


@dataclass
class Evasive(Heuristic):
    """Towards the objective, pushed away from close blue ships, with random feints (drawn from the env's rng).

    :param threat_range: blue ships inside this range push the ship away, m.
    :param feint_interval: mean time between feints, s (exponential).
    :param feint_duration: how long a feint is held, s.
    :param feint_angle: swing of a feint, rad.
    """

    name: ClassVar[str] = "evasive"
    sides: ClassVar[tuple[str, ...]] = ("red",)
    threat_range: float = 800.0
    feint_interval: float = 60.0
    feint_duration: float = 20.0
    feint_angle: float = math.radians(40.0)

    def reset(self, view: TeamView, rng: np.random.Generator) -> None:
        super().reset(view, rng)
        self._next = view.time + rng.exponential(self.feint_interval, view.n)
        self._until = np.full(view.n, -np.inf)
        self._sign = np.zeros(view.n)

    def heading(self, view: TeamView, i: int) -> float:
        """The evasive heading of ship ``i`` without feints."""
        goal = objective(view, i) - view.position[i]
        push = goal / max(float(np.hypot(*goal)), 1e-9)
        for j in np.flatnonzero(view.opp_active):
            away = view.position[i] - view.opp_position[j]
            d = float(np.hypot(*away))
            if 1e-9 < d < self.threat_range:
                push = push + (self.threat_range / d - 1.0) * away / d
        return math.atan2(float(push[1]), float(push[0]))

    def commands(self, view: TeamView, rng: np.random.Generator) -> list[tuple[float, float] | None]:
        if not hasattr(self, "_next") or len(self._next) != view.n:
            self.reset(view, rng)
        out: list[tuple[float, float] | None] = []
        for i in range(view.n):
            if view.time >= self._next[i]:
                self._sign[i] = 1.0 if rng.random() < 0.5 else -1.0
                self._until[i] = view.time + self.feint_duration
                self._next[i] = self._until[i] + rng.exponential(self.feint_interval)
            offset = self._sign[i] * self.feint_angle if view.time < self._until[i] else 0.0
            out.append((float(wrap_to_pi(self.heading(view, i) + offset)), float(view.max_speed[i])))
        return out


@dataclass
class GapRunner(Heuristic):
    """Through the largest angular gap between the active blue ships around the centre.

    :param approach_radius: area defense / escort: distance from the centre of the gap point, m.
    """

    name: ClassVar[str] = "gap_runner"
    sides: ClassVar[tuple[str, ...]] = ("red",)
    approach_radius: float = 1200.0

    def gap_bearing(self, view: TeamView, i: int) -> float:
        """Middle of the largest gap between the blue bearings from the centre (ship ``i``'s own bearing when no
        blue ship is active)."""
        c = _centre(view)
        blues = [(_bearing(c, view.opp_position[j])) for j in np.flatnonzero(view.opp_active)]
        if not blues:
            return _bearing(c, view.position[i])
        b = np.sort(np.mod(blues, 2 * math.pi))
        gaps = np.diff(np.concatenate((b, [b[0] + 2 * math.pi])))
        k = int(np.argmax(gaps))
        return float(wrap_to_pi(b[k] + 0.5 * gaps[k]))

    def commands(self, view: TeamView, rng: np.random.Generator) -> list[tuple[float, float] | None]:
        c = _centre(view)
        out: list[tuple[float, float] | None] = []
        for i in range(view.n):
            g = self.gap_bearing(view, i)
            if view.task == "pursuit_evasion":
                aim = c + (float(view.escape_radius) + 200.0) * _unit(g)
            else:
                point = c + self.approach_radius * _unit(g)
                near = float(np.hypot(*(view.position[i] - point))) <= 200.0 or \
                    float(np.hypot(*(view.position[i] - c))) <= self.approach_radius
                aim = objective(view, i) if near else point
            out.append((_bearing(view.position[i], aim), float(view.max_speed[i])))
        return out


#: The heuristics by name.
HEURISTICS: dict[str, type[Heuristic]] = {
    cls.name: cls for cls in (HoldCourse, GreedyPursuit, Interceptor, FlankSplit, ZoneGuard, EscortScreen,
                              DirectRush, SplitRush, Evasive, GapRunner)
}


def heuristics_for(task: str, side: str) -> tuple[str, ...]:
    """Names of the heuristics that play ``side`` in ``task`` (``hold_course`` last)."""
    names = [n for n, c in HEURISTICS.items() if side in c.sides and task in c.tasks and n != "hold_course"]
    return (*names, "hold_course")


def make_heuristic(name: str, **kwargs: Any) -> Heuristic:
    """A heuristic by name with its options.

    :raises ValueError: for an unknown name.
    """
    if name not in HEURISTICS:
        raise ValueError(f"opponent: unknown heuristic {name!r}; known: {sorted(HEURISTICS)}")
    return HEURISTICS[name](**kwargs)
