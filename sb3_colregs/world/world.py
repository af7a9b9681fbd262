"""The vessel world: own ship + targets, chart, current, traffic, COLREGs roles, events, one step at a time.

:class:`World` is built from a :class:`~sb3_colregs.world.spec.ScenarioSpec`. Row 0 of its
:class:`~sb3_colregs.world.dynamics.VesselBatch` is the own ship (OS), rows 1..m the targets (TS), in
the spec's order.

*Controlled ships.* ``World(..., controlled=(0, 2))`` names the fleet rows driven by external
rudder/speed commands: always row 0 (the own ship, which has no traffic behaviour), optionally some
target rows too (their behaviour in the spec is then ignored; their initial state is kept). The
other targets follow their behaviours. With one controlled ship (the default) :meth:`World.step`
takes scalars and runs exactly the single-ship path; with several it takes one command per
controlled ship, in the order of :attr:`World.controlled`.

Each :meth:`World.step`:

1. asks :class:`~sb3_colregs.world.traffic.Traffic` for the heading/speed commands of the targets it
   drives (the non-controlled ones) and turns the headings into rudder commands with their heading
   autopilot;
2. integrates all vessels at once with the controlled ships' rudder/speed commands and the current at
   each vessel's position (held over the step);
3. updates, vectorised over targets, the range, DCPA/TCPA (``docs/reference/colregs.md``: TCPA =
   −(p·v)/|v|², DCPA = |p × v|/|v|, |v| = 0 ⇒ TCPA 0, DCPA = range; ground velocities), the latched
   COLREGs roles (:class:`~sb3_colregs.colregs.tracker.RoleTracker`; the stateless classification
   is available on demand as :attr:`World.encounters`), the realised minimum range, and the events.

All of these, and the energy, are the own ship's (row 0's) point of view. :meth:`World.relative`
gives ranges and DCPA/TCPA from any vessel's point of view (on demand, the same formulas; what a
per-ship navigation stack reads).

Events of the own ship:

- *collision* with target j when the range, minimised over the step along the straight segment
  between the relative positions at the step's start and end (so a fast pass between two samples is
  not missed), falls below ``(L_os + L_j)/2 + collision_margin``: the hulls' bounding circles touch.
  For slender hulls this is conservative (the true hulls touch only when aligned end to end).
- *grounding* when the own ship is on land or closer to it than half its length plus
  ``grounding_margin`` (``Chart.distance_to_land``).
- *out of area* when the own ship leaves the chart area.

Events of every controlled ship (``ship_collided``, ``collided_pairs``, ``ship_grounded``,
``ship_out_of_area``): the same tests for each controlled ship, collision with any other vessel
(controlled or not) at ``(L_i + L_j)/2 + collision_margin``. With one controlled ship they are just
the own ship's events (computed on demand, nothing on the hot path). With several, the pairs not
involving the own ship are tested after each step, vectorised over pairs, with the own ship's swept
test and its gate (the swept test runs when some such pair ends the step within the largest
collision distance + 100 m, i.e. it assumes relative displacements below 100 m per step); the own
ship's pairs are taken from its own test, so ``ship_collided[0] == collision`` always.

The world records a :class:`~sb3_colregs.colregs.trajectory.Trajectory` (preallocated, doubling
buffers; a few µs per step) unless ``record=False``. :meth:`snapshot`/:meth:`restore` copy the
complete state (vessels, traffic behaviours and their random generator, role tracker, energy, time,
events of every controlled ship, recording) so that stepping after a restore repeats the original
future bit for bit.
"""

from __future__ import annotations

import copy
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from sb3_colregs.colregs.encounters import ColregsConfig, classify
from sb3_colregs.colregs.tracker import RoleTracker
from sb3_colregs.colregs.trajectory import Trajectory
from sb3_colregs.world.autopilot import HeadingAutopilot
from sb3_colregs.world.chart import Chart
from sb3_colregs.world.current import CurrentField
from sb3_colregs.world.dynamics import VesselBatch
from sb3_colregs.world.energy import EnergyMeter
from sb3_colregs.world.spec import ScenarioSpec
from sb3_colregs.world.traffic import Traffic
from sb3_colregs.world.vessel import get_vessel_class
from sb3_colregs.world.waves import WaveMotion, sea_state

_EPS_V2 = 1e-12  # (m/s)²: below this the relative velocity is treated as zero (CPA convention)


def _cpa_arrays(pn: np.ndarray, pe: np.ndarray, wn: np.ndarray, we: np.ndarray, ranges: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """(DCPA, TCPA) of vessels at relative positions ``(pn, pe)`` moving at relative velocities ``(wn, we)``: the
    array formula of :meth:`World.relative` (and the oracle of ``World._cpa_now``'s loop).

    :param pn: (m,) north positions relative to the observer, m.
    :param pe: (m,) east, m.
    :param wn: (m,) north velocities relative to the observer, m/s.
    :param we: (m,) east, m/s.
    :param ranges: (m,) ranges, m (the DCPA of a vessel without relative motion).
    """
    v2 = wn * wn + we * we
    moving = v2 > _EPS_V2
    safe = np.where(moving, v2, 1.0)
    tcpa = np.where(moving, -(pn * wn + pe * we) / safe, 0.0)
    dcpa = np.where(moving, np.abs(pn * we - pe * wn) / np.sqrt(safe), ranges)
    return dcpa, tcpa


@dataclass(frozen=True)
class WorldConfig:
    """Options of the :class:`World`.

    :param colregs: thresholds of the role tracker and the classification.
    :param collision_margin: m added to (L_os + L_ts)/2 for the collision test (>= 0).
    :param grounding_margin: m added to L_os/2 for the grounding test (>= 0).
    :param record: record a :class:`Trajectory` of every step.
    :param sea_state: Douglas sea state 0–3 (:mod:`sb3_colregs.world.waves`): wave-frequency yaw and surge of
        every vessel; 0 (the default) has no waves and draws nothing.
    """

    colregs: ColregsConfig = field(default_factory=ColregsConfig)
    collision_margin: float = 0.0
    grounding_margin: float = 0.0
    record: bool = True
    sea_state: int = 0

    def __post_init__(self) -> None:
        if not isinstance(self.colregs, ColregsConfig):
            raise ValueError(f"colregs: must be a ColregsConfig, got {type(self.colregs).__name__}")
        for name in ("collision_margin", "grounding_margin"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name}: must be a finite number >= 0 (m), got {v!r}")
        sea_state(self.sea_state)  # raises ValueError naming the field


@dataclass(frozen=True, eq=False)
class RelativeKinematics:
    """The other vessels seen from one fleet row (:meth:`World.relative`); fresh arrays.

    :param ship: the fleet row of the observer.
    :param rows: (k,) fleet rows of the other vessels, increasing (k = n − 1).
    :param position: (k, 2) their ground positions (north, east) in m.
    :param velocity: (k, 2) their ground velocities (north, east) in m/s, current included.
    :param ranges: (k,) ranges from the observer in m.
    :param dcpa: (k,) DCPA in m (straight-line prediction, ground velocities).
    :param tcpa: (k,) TCPA in s (negative: the CPA is past).
    """

    ship: int
    rows: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    ranges: np.ndarray
    dcpa: np.ndarray
    tcpa: np.ndarray


def _check_controlled(controlled: Any, n: int) -> tuple[int, ...]:
    """``controlled`` as a tuple of fleet rows: integers, increasing, 0 first, all < n."""
    try:
        rows = list(controlled)
    except TypeError:
        rows = None
    if (
        rows is None
        or not rows
        or not all(isinstance(r, (int, np.integer)) and not isinstance(r, bool) for r in rows)
        or rows[0] != 0
        or any(b <= a for a, b in itertools.pairwise(rows))
        or rows[-1] >= n
    ):
        raise ValueError(
            f"controlled: must be increasing, unique fleet rows starting with 0 (the own ship), each < {n} "
            f"(the number of vessels), got {controlled!r}"
        )
    return tuple(int(r) for r in rows)


class _Recorder:
    """Preallocated trajectory buffers that double when full."""

    _FIELDS = ("time", "position", "heading", "course", "speed")

    def __init__(self, n: int, capacity: int) -> None:
        self.n = n
        self.size = 0
        self._allocate(max(16, capacity))

    def _allocate(self, cap: int) -> None:
        self.time = np.empty(cap)
        self.position = np.empty((cap, self.n, 2))
        self.heading = np.empty((cap, self.n))
        self.course = np.empty((cap, self.n))
        self.speed = np.empty((cap, self.n))

    def _grow(self, cap: int) -> None:
        keep = self.state()
        self._allocate(cap)
        for name, arr in zip(self._FIELDS, keep):
            getattr(self, name)[: arr.shape[0]] = arr

    def append(
        self, t: float, north: np.ndarray, east: np.ndarray, heading: np.ndarray, cog: np.ndarray, sog: np.ndarray
    ) -> None:
        k = self.size
        if k == self.time.shape[0]:
            self._grow(2 * k)
        self.time[k] = t
        pos = self.position[k]
        pos[:, 0] = north
        pos[:, 1] = east
        self.heading[k] = heading
        self.course[k] = cog
        self.speed[k] = sog
        self.size = k + 1

    def state(self) -> tuple[np.ndarray, ...]:
        """Copies of the recorded rows."""
        k = self.size
        return tuple(getattr(self, name)[:k].copy() for name in self._FIELDS)

    def set_state(self, state: tuple[np.ndarray, ...]) -> None:
        k = state[0].shape[0]
        if self.time.shape[0] < k:
            self._allocate(2 * k)
        for name, arr in zip(self._FIELDS, state):
            getattr(self, name)[:k] = arr
        self.size = k


class World:
    """Own ship + targets on a chart with current and traffic; see the module docstring.

    Attributes updated by every :meth:`step` (and set at construction; arrays are fresh objects each
    step, so a reference taken earlier keeps its values):

    - ``time`` (s), ``n_steps``;
    - ``fleet``: the :class:`VesselBatch` (row 0 own ship);
    - ``controlled``: the fleet rows driven by :meth:`step`'s commands (row 0 first);
    - ``ranges``, ``dcpa``, ``tcpa``: (m,) per target, m and s;
    - ``roles``: (m,) int8 latched :class:`~sb3_colregs.colregs.encounters.Encounter` codes;
    - ``min_range``: (m,) realised minimum range so far (swept over each step), m;
    - ``collided``: (m,) bool, collision with that target in the last step; ``collision``: any;
    - ``grounded``, ``out_of_area``: bool; ``land_distance`` (m, own ship); ``goal_distance`` (m);
    - per controlled ship (properties, fresh copies): ``ship_collided``, ``ship_grounded``,
      ``ship_out_of_area`` ((c,) bool), ``ship_land_distance`` ((c,), m) and ``collided_pairs``.

    :param spec: the scenario.
    :param rng: random generator for the traffic behaviours (the only randomness of the world).
    :param config: world options.
    :param controlled: fleet rows driven by external commands: increasing, unique, starting with 0
        (the own ship), each < n; the targets among them ignore their behaviour in ``spec``.
    :param give_way_to: fleet rows the ``give_way`` targets apply the rules towards (``Traffic``'s
        ``give_way_to``; e.g. every vessel in the team tasks); default None: the own ship only.
    """

    def __init__(
        self,
        spec: ScenarioSpec,
        rng: np.random.Generator,
        config: WorldConfig | None = None,
        controlled: Sequence[int] = (0,),
        give_way_to: Sequence[int] | None = None,
    ) -> None:
        if not isinstance(spec, ScenarioSpec):
            raise ValueError(f"spec: must be a ScenarioSpec, got {type(spec).__name__}")
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng: must be a numpy.random.Generator, got {type(rng).__name__}")
        self.spec = spec
        self.config = config or WorldConfig()
        cfg = self.config
        os_ = spec.own_ship
        targets = spec.targets
        self.names: list[str] = ["own_ship"] + [t.name for t in targets]
        self.params = [get_vessel_class(os_.vessel_class)] + [get_vessel_class(t.vessel_class) for t in targets]
        self.n = len(self.params)
        self.n_targets = self.n - 1
        self.controlled: tuple[int, ...] = _check_controlled(controlled, self.n)
        self._multi = len(self.controlled) > 1
        # Rows driven by the traffic behaviours + autopilot: the targets not controlled from outside.
        auto = [r for r in range(1, self.n) if r not in self.controlled]
        self._n_auto = len(auto)
        self.fleet = VesselBatch(
            self.params,
            north=np.array([os_.start[0]] + [t.north for t in targets]),
            east=np.array([os_.start[1]] + [t.east for t in targets]),
            heading=np.array([os_.heading] + [t.course for t in targets]),
            speed=np.array([os_.speed] + [t.speed for t in targets]),
        )
        self.chart = Chart(spec.island_polygons(), area=spec.area, resolution=spec.resolution)
        self.current = CurrentField(
            uniform=spec.current.uniform,
            vortices=list(spec.current.vortices),
        )
        if give_way_to is not None and not all(isinstance(r, (int, np.integer)) and 0 <= r < self.n
                                               for r in give_way_to):
            raise ValueError(f"give_way_to: must be fleet rows in [0, {self.n}), got {give_way_to!r}")
        self.traffic = _make_traffic(spec, rng, cfg.colregs, auto if self._multi else None, give_way_to) \
            if auto else None
        self.autopilot = _make_autopilot([self.params[r] for r in auto]) if auto else None
        # Slice 1..n with one controlled ship (views: exactly today's indexing), row indices otherwise.
        self._auto_rows: slice | np.ndarray = np.array(auto, dtype=np.intp) if self._multi else slice(1, self.n)
        self.energy = EnergyMeter(self.params[:1])
        self.tracker = RoleTracker(
            self.n_targets,
            cfg.colregs,
            own_length=self.params[0].length,
            ts_length=np.array([p.length for p in self.params[1:]]),
        )
        self.goal = np.array(os_.goal, dtype=np.float64)
        self.lengths = np.array([p.length for p in self.params])
        self.collision_distance = 0.5 * (self.lengths[0] + self.lengths[1:]) + cfg.collision_margin
        self.grounding_distance = 0.5 * self.lengths[0] + cfg.grounding_margin
        self._area = spec.area
        # Hot-path constants.
        self._current_kind = "none" if self.current.is_zero else ("uniform" if not self.current.vortices else "field")
        self._uniform = np.broadcast_to(np.asarray(self.current.uniform, dtype=np.float64), (self.n, 2)).copy()
        self._rudder_cmd = np.zeros(self.n)
        self._speed_cmd = np.zeros(self.n)
        self._r_idle = cfg.colregs.r_colregs * (1.0 + 1e-9)
        # Shared read-only "nothing happening" arrays (attributes are never written in place).
        self._no_roles = np.zeros(self.n_targets, dtype=np.int8)
        self._no_roles.setflags(write=False)
        self._no_collision = np.zeros(self.n_targets, dtype=bool)
        self._no_collision.setflags(write=False)
        self._has_land = bool(self.chart.islands)
        self._goal_n, self._goal_e = float(os_.goal[0]), float(os_.goal[1])
        p0 = self.params[0]
        self._energy_coef = (
            p0.resistance_linear,
            p0.resistance_quadratic,
            p0.rudder_drag,
            1.0 / p0.propulsive_efficiency,
        )
        self.land_distance = math.inf
        self.grounded = False
        self.ranges = np.zeros(0)
        self.roles = self._no_roles
        self.collided = self._no_collision
        self.collision = False
        self._pn = self._pe = np.zeros(0)
        self._near = float(self.collision_distance.max(initial=0.0)) + 100.0  # swept test below this range
        # Start with at most an hour of rows and double as needed: a 10-day time limit must not reserve
        # gigabytes up front.
        self._recorder = _Recorder(self.n, int(min(spec.time_limit or 3600.0, 3600.0) + 2)) if cfg.record else None
        self._init_ships()
        # Waves draw from a child generator seeded from ``rng``: snapshot/restore copy it with the wave state.
        self.waves: WaveMotion | None = None
        if cfg.sea_state:
            child = np.random.default_rng(int(rng.integers(0, 2**63 - 1)))
            self.waves = WaveMotion(cfg.sea_state, self.lengths, child)
        # Before the first step the fleet knows no current: ground velocity = water velocity + current.
        self._vel0 = None
        if self._current_kind != "none":
            self._vel0 = self._current_at()
        self.time = 0.0
        self.n_steps = 0
        self.min_range = np.full(self.n_targets, np.inf)
        self._update(first=True)

    def _init_ships(self) -> None:
        """Constants and state of the per-controlled-ship events (only used with several controlled ships)."""
        c = len(self.controlled)
        self._ship_collided: np.ndarray | None = None
        self._collided_pairs: list[tuple[int, int]] | None = None
        self._ship_grounded: np.ndarray | None = None
        self._ship_out_of_area: np.ndarray | None = None
        self._ship_land_distance: np.ndarray | None = None
        self._ppn = self._ppe = self._prev_ppn = self._prev_ppe = np.zeros(0)
        ctrl = np.array(self.controlled, dtype=np.intp)
        self._ctrl = ctrl
        if not self._multi:
            return
        is_ctrl = np.zeros(self.n, dtype=bool)
        is_ctrl[ctrl] = True
        # Pairs (i, j), i < j, with a controlled ship, in lexicographic order. The own ship's pairs (0, j) come
        # first and are taken from its own test; the rest ((i, j), i >= 1) are tested here.
        i, j = np.triu_indices(self.n, k=1)
        keep = is_ctrl[i] | is_ctrl[j]
        i, j = i[keep], j[keep]
        self._pair_i, self._pair_j = i, j
        rest = i >= 1
        self._rest_i, self._rest_j = i[rest], j[rest]
        self._rest_cd = 0.5 * (self.lengths[self._rest_i] + self.lengths[self._rest_j]) + self.config.collision_margin
        self._rest_near = float(self._rest_cd.max(initial=0.0)) + 100.0  # the own ship's gate, for these pairs
        self._ship_grounding_distance = 0.5 * self.lengths[ctrl] + self.config.grounding_margin
        self._ship_collided = np.zeros(c, dtype=bool)
        self._collided_pairs = []
        self._ship_grounded = np.zeros(c, dtype=bool)
        self._ship_out_of_area = np.zeros(c, dtype=bool)
        self._ship_land_distance = np.full(c, math.inf)

    @classmethod
    def from_spec(
        cls,
        spec: ScenarioSpec,
        rng: np.random.Generator,
        config: WorldConfig | None = None,
        controlled: Sequence[int] = (0,),
        give_way_to: Sequence[int] | None = None,
    ) -> World:
        """Build a world from a scenario (same as the constructor)."""
        return cls(spec, rng, config, controlled, give_way_to)

    # ------------------------------------------------------------------ stepping
    def _current_at(self) -> np.ndarray | None:
        """(n, 2) current at every vessel now, or None without current."""
        if self._current_kind == "none":
            return None
        if self._current_kind == "uniform":
            return self._uniform
        return self.current.velocity(self.fleet.position)

    def step(self, rudder_cmd: ArrayLike, speed_cmd: ArrayLike, dt: float = 1.0) -> None:
        """Advance the world by ``dt`` seconds.

        :param rudder_cmd: rudder command(s) in rad (saturated at each vessel's δ_max): a scalar for the own
            ship when it is the only controlled ship, else one per controlled ship, shape
            ``(len(controlled),)`` in the order of :attr:`controlled`.
        :param speed_cmd: speed command(s) through water in m/s (clipped to [U_min, U_max]), as ``rudder_cmd``.
        :param dt: step length in s (> 0).
        :raises ValueError: when a command has the wrong shape.
        """
        fleet = self.fleet
        rudder, speed = self._rudder_cmd, self._speed_cmd
        if self._n_auto:
            hdg_cmd, spd_cmd = self.traffic.commands(self.time, fleet)  # type: ignore[union-attr]
            rows = self._auto_rows
            rudder[rows] = self.autopilot.rudder(hdg_cmd, fleet, dt, rows=rows)  # type: ignore[union-attr]
            speed[rows] = spd_cmd
        if self._multi:
            self._set_commands(rudder_cmd, speed_cmd)
        else:
            try:  # the hot path: two scalar stores (a try block costs nothing until it raises)
                rudder[0] = rudder_cmd
                speed[0] = speed_cmd
            except (TypeError, ValueError):
                self._set_commands(rudder_cmd, speed_cmd)  # shape (1,) is fine too; anything else raises
        self._prev_pn = self._pn
        self._prev_pe = self._pe
        self._prev_ppn = self._ppn
        self._prev_ppe = self._ppe
        fleet.step(rudder, speed, self._current_at(), dt)
        if self.waves is not None:
            fleet.displace(*self.waves.step(dt))
        # Own-ship P·dt in plain floats: the formula of energy.brake_power (tested equal), ~1 µs instead of
        # ~10 µs for EnergyMeter.update's array checks on one vessel.
        u, d = abs(float(fleet.speed[0])), float(fleet.rudder[0])
        c1, c2, cd, inv_eta = self._energy_coef
        self.energy.energy_j[0] += (c1 * u + (c2 + cd * d * d) * u * u) * u * inv_eta * dt
        self.energy.elapsed += dt
        self.time += dt
        self.n_steps += 1
        self._vel0 = None
        self._update(first=False)

    def _set_commands(self, rudder_cmd: ArrayLike, speed_cmd: ArrayLike) -> None:
        """Write one rudder and one speed command per controlled ship into the fleet's command arrays."""
        c = len(self.controlled)
        rows = self._ctrl
        commands = (("rudder_cmd", rudder_cmd, self._rudder_cmd), ("speed_cmd", speed_cmd, self._speed_cmd))
        for name, value, out in commands:
            try:
                arr = np.asarray(value, dtype=np.float64)
            except (TypeError, ValueError) as exc:
                raise ValueError(
                    f"{name}: must be numbers, shape ({c},) (one per controlled ship), got {value!r}"
                ) from exc
            if arr.shape != (c,) and not (c == 1 and arr.shape == ()):
                raise ValueError(
                    f"{name}: must have shape ({c},), one command per controlled ship {self.controlled}, got shape "
                    f"{arr.shape}"
                )
            out[rows] = arr

    def _update(self, first: bool) -> None:
        """Derived quantities after a step; kept to a few numpy calls per quantity (the hot path)."""
        fleet = self.fleet
        north, east = fleet.north, fleet.east
        if self._vel0 is None:
            vn, ve, cog, sog = fleet.vel_north, fleet.vel_east, fleet.cog, fleet.sog
        else:
            vn = fleet.vel_north + self._vel0[:, 0]
            ve = fleet.vel_east + self._vel0[:, 1]
            cog = -np.arctan2(0.0 - ve, vn)  # atan2 in [-π, π) as the fleet's cog
            sog = np.hypot(vn, ve)
        self._vn, self._ve = vn, ve  # views of the fleet state: valid until the next step
        self._cpa = None
        on, oe = float(north[0]), float(east[0])
        if self.n_targets:
            pn = north[1:] - on
            pe = east[1:] - oe
            rng = np.hypot(pn, pe)
            rmin = float(rng.min())
            self.ranges = rng
            self._pn, self._pe = pn, pe
            if first or rmin >= self._near:
                self.min_range = np.minimum(self.min_range, rng)
                self.collided = self._no_collision
                self.collision = False
            else:
                swept = self._swept_min(pn, pe)
                self.min_range = np.minimum(self.min_range, swept)
                self.collided = swept < self.collision_distance
                self.collision = bool(self.collided.any())
            if rmin > self._r_idle and not self.tracker._busy:
                # Exactly what the tracker would return: nothing latched or cleared, and no target inside the
                # detection range can pass its gate (the margin covers |z| vs hypot rounding).
                self.roles = self._no_roles
            else:
                self.roles = self.tracker.update(
                    (on, oe), float(cog[0]), float(sog[0]), fleet.position[1:], cog[1:], sog[1:]
                )
        n0, n1, e0, e1 = self._area
        self.out_of_area = not (n0 <= on <= n1 and e0 <= oe <= e1)
        if self._has_land:
            self.land_distance = float(self.chart.distance_to_land(np.array(((on, oe),)))[0])
            self.grounded = self.land_distance < self.grounding_distance
        self.goal_distance = math.hypot(self._goal_n - on, self._goal_e - oe)
        if self._multi:
            self._update_ships(first)
        if self._recorder is not None:
            self._recorder.append(self.time, north, east, fleet.heading, cog, sog)

    def _swept_min(self, pn: np.ndarray, pe: np.ndarray) -> np.ndarray:
        """Minimum range over the last step along the segment between the previous and new relative positions."""
        return _swept(self._prev_pn, self._prev_pe, pn, pe)

    def _update_ships(self, first: bool) -> None:
        """Events of every controlled ship (several controlled ships only); after the own ship's update."""
        fleet = self.fleet
        north, east = fleet.north, fleet.east
        ri, rj = self._rest_i, self._rest_j
        n_own = self.n_targets  # pairs (0, j) first, then the rest
        touch = np.zeros(n_own + ri.size, dtype=bool)
        if n_own:
            touch[:n_own] = self.collided  # the own ship's own test: ship_collided[0] == collision
        if ri.size:
            pn = north[rj] - north[ri]
            pe = east[rj] - east[ri]
            if not first and float(np.hypot(pn, pe).min()) < self._rest_near:
                swept = _swept(self._prev_ppn, self._prev_ppe, pn, pe)
                touch[n_own:] = swept < self._rest_cd
            self._ppn, self._ppe = pn, pe
        if touch.any():
            hit = np.zeros(self.n, dtype=bool)
            hit[self._pair_i[touch]] = True
            hit[self._pair_j[touch]] = True
            self._ship_collided = hit[self._ctrl]
            self._collided_pairs = [(int(a), int(b)) for a, b in zip(self._pair_i[touch], self._pair_j[touch])]
        else:
            self._ship_collided = np.zeros(len(self.controlled), dtype=bool)
            self._collided_pairs = []
        ctrl = self._ctrl
        cn, ce = north[ctrl], east[ctrl]
        n0, n1, e0, e1 = self._area
        out = ~((n0 <= cn) & (cn <= n1) & (e0 <= ce) & (ce <= e1))
        out[0] = self.out_of_area
        self._ship_out_of_area = out
        if self._has_land:
            land = np.empty(len(ctrl))
            land[0] = self.land_distance
            land[1:] = self.chart.distance_to_land(np.stack((cn[1:], ce[1:]), axis=-1))
            grounded = land < self._ship_grounding_distance
            grounded[0] = self.grounded
            self._ship_land_distance = land
            self._ship_grounded = grounded

    # ------------------------------------------------------------------ read-only views
    def _cpa_now(self) -> tuple[np.ndarray, np.ndarray]:
        if self._cpa is None:
            # On demand (the env reads it every step, World.step never): a loop over the targets in floats, the
            # same IEEE operations as the array formula of :func:`_cpa_arrays` (the oracle in the tests) for a
            # third of its ~12 µs of numpy calls on a handful of targets.
            vn, ve = self._vn.tolist(), self._ve.tolist()
            vn0, ve0 = vn[0], ve[0]
            dcpa, tcpa = [], []
            for pn, pe, r, vni, vei in zip(self._pn.tolist(), self._pe.tolist(), self.ranges.tolist(), vn[1:], ve[1:]):
                wn = vni - vn0
                we = vei - ve0
                v2 = wn * wn + we * we
                if v2 > _EPS_V2:
                    tcpa.append(-(pn * wn + pe * we) / v2)
                    dcpa.append(abs(pn * we - pe * wn) / math.sqrt(v2))
                else:
                    tcpa.append(0.0)
                    dcpa.append(r)
            self._cpa = (np.array(dcpa, dtype=np.float64), np.array(tcpa, dtype=np.float64))
        return self._cpa

    @property
    def dcpa(self) -> np.ndarray:
        """(m,) DCPA of every target now in m (straight-line prediction, ground velocities)."""
        return self._cpa_now()[0].copy()

    @property
    def tcpa(self) -> np.ndarray:
        """(m,) TCPA of every target now in s (negative: the CPA is past)."""
        return self._cpa_now()[1].copy()

    @property
    def velocity(self) -> np.ndarray:
        """(n, 2) ground velocities (north, east) in m/s, current included (fresh array)."""
        out = np.empty((self.n, 2))  # np.stack's values and layout, without its ~3 µs of Python
        out[:, 0] = self._vn
        out[:, 1] = self._ve
        return out

    def relative(self, ship: int) -> RelativeKinematics:
        """The other vessels from fleet row ``ship``'s point of view (computed on demand, fresh arrays).

        Ground positions/velocities of the others, their ranges and DCPA/TCPA relative to ``ship`` with the
        formulas of the own-ship quantities; for ``ship == 0`` exactly :attr:`ranges`, :attr:`dcpa`,
        :attr:`tcpa`, ``fleet.position[1:]`` and ``velocity[1:]``.

        :param ship: a fleet row, 0 <= ship < n.
        :raises ValueError: when ``ship`` is not a fleet row.
        """
        if isinstance(ship, bool) or not isinstance(ship, (int, np.integer)) or not 0 <= ship < self.n:
            raise ValueError(f"ship: must be a fleet row in [0, {self.n}), got {ship!r}")
        ship = int(ship)
        vn, ve = self._vn, self._ve
        if ship == 0:  # the cached own-ship arrays (bit for bit what the own-ship attributes hold)
            dcpa, tcpa = self._cpa_now()
            return RelativeKinematics(
                ship=0,
                rows=np.arange(1, self.n),
                position=self.fleet.position[1:],
                velocity=np.stack((vn[1:], ve[1:]), axis=-1),
                ranges=self.ranges.copy(),
                dcpa=dcpa.copy(),
                tcpa=tcpa.copy(),
            )
        others = np.delete(np.arange(self.n), ship)
        north, east = self.fleet.north, self.fleet.east
        pn = north[others] - north[ship]
        pe = east[others] - east[ship]
        ranges = np.hypot(pn, pe)
        dcpa, tcpa = _cpa_arrays(pn, pe, vn[others] - vn[ship], ve[others] - ve[ship], ranges)
        return RelativeKinematics(
            ship=ship,
            rows=others,
            position=np.stack((north[others], east[others]), axis=-1),
            velocity=np.stack((vn[others], ve[others]), axis=-1),
            ranges=ranges,
            dcpa=dcpa,
            tcpa=tcpa,
        )

    # Per-controlled-ship events: stored with several controlled ships, the own ship's otherwise (on demand).
    @property
    def ship_collided(self) -> np.ndarray:
        """(c,) bool per controlled ship: its hull circle touched any other vessel in the last step."""
        if self._multi:
            return self._ship_collided.copy()  # type: ignore[union-attr]
        return np.array([self.collision])

    @property
    def collided_pairs(self) -> list[tuple[int, int]]:
        """Sorted fleet-row pairs (i, j), i < j, with a controlled ship, that touched in the last step."""
        if self._multi:
            return list(self._collided_pairs)  # type: ignore[arg-type]
        return [(0, int(j) + 1) for j in np.flatnonzero(self.collided)]

    @property
    def ship_grounded(self) -> np.ndarray:
        """(c,) bool per controlled ship: on land or within half its length + ``grounding_margin`` of it."""
        if self._multi:
            return self._ship_grounded.copy()  # type: ignore[union-attr]
        return np.array([self.grounded])

    @property
    def ship_out_of_area(self) -> np.ndarray:
        """(c,) bool per controlled ship: outside the chart area."""
        if self._multi:
            return self._ship_out_of_area.copy()  # type: ignore[union-attr]
        return np.array([self.out_of_area])

    @property
    def ship_land_distance(self) -> np.ndarray:
        """(c,) distance to land per controlled ship in m (inf on a chart without land)."""
        if self._multi:
            return self._ship_land_distance.copy()  # type: ignore[union-attr]
        return np.array([self.land_distance])

    @property
    def encounters(self) -> np.ndarray:
        """(m,) stateless COLREGs classification of every target now (computed on demand)."""
        f = self.fleet
        vel = self.velocity
        course = np.arctan2(vel[:, 1], vel[:, 0])
        speed = np.hypot(vel[:, 0], vel[:, 1])
        return classify(f.position[0], course[0], speed[0], f.position[1:], course[1:], speed[1:], self.config.colregs)

    @property
    def energy_mj(self) -> float:
        """Own-ship propulsion energy so far in MJ."""
        return float(self.energy.energy_mj[0])

    def trajectory(self) -> Trajectory:
        """The recorded trajectory so far (copies).

        :raises RuntimeError: when the world was built with ``record=False``.
        """
        if self._recorder is None:
            raise RuntimeError("trajectory: this World was built with WorldConfig(record=False)")
        t, pos, hdg, cog, sog = self._recorder.state()
        return Trajectory(
            time=t, position=pos, heading=hdg, course=cog, speed=sog, length=self.lengths.copy(), names=list(self.names)
        )

    # ------------------------------------------------------------------ snapshot / restore
    _DERIVED = (
        "_cpa",
        "ranges",
        "roles",
        "min_range",
        "collided",
        "collision",
        "grounded",
        "out_of_area",
        "land_distance",
        "goal_distance",
        "_pn",
        "_pe",
        "_vn",
        "_ve",
        "_vel0",
        "time",
        "n_steps",
        "_ship_collided",
        "_collided_pairs",
        "_ship_grounded",
        "_ship_out_of_area",
        "_ship_land_distance",
        "_ppn",
        "_ppe",
    )

    def snapshot(self) -> dict[str, Any]:
        """A complete copy of the mutable state (see :meth:`restore`)."""
        return {
            "fleet": self.fleet.get_state(),
            "traffic": copy.deepcopy(self.traffic),
            "autopilot": copy.deepcopy(self.autopilot),
            "tracker": copy.deepcopy(self.tracker),
            "waves": copy.deepcopy(self.waves),
            "energy": (self.energy.energy_j.copy(), self.energy.elapsed),
            "recorder": None if self._recorder is None else self._recorder.state(),
            "derived": {k: copy.copy(getattr(self, k)) for k in self._DERIVED},
        }

    def restore(self, snap: dict[str, Any]) -> None:
        """Return exactly to the state of :meth:`snapshot` (the snapshot itself stays reusable)."""
        self.fleet.set_state(snap["fleet"])
        self.traffic = copy.deepcopy(snap["traffic"])
        self.autopilot = copy.deepcopy(snap["autopilot"])
        self.tracker = copy.deepcopy(snap["tracker"])
        self.waves = copy.deepcopy(snap["waves"])
        self.energy.energy_j[:] = snap["energy"][0]
        self.energy.elapsed = snap["energy"][1]
        if self._recorder is not None:
            self._recorder.set_state(snap["recorder"])
        for k, v in snap["derived"].items():
            setattr(self, k, copy.copy(v))


def _swept(an: np.ndarray, ae: np.ndarray, pn: np.ndarray, pe: np.ndarray) -> np.ndarray:
    """Minimum range along the straight segments from the relative positions (an, ae) to (pn, pe)."""
    dn, de = pn - an, pe - ae
    d2 = dn * dn + de * de
    s = np.minimum(np.maximum(-(an * dn + ae * de) / np.where(d2 > 0.0, d2, 1.0), 0.0), 1.0)
    return np.hypot(an + s * dn, ae + s * de)


def _make_traffic(
    spec: ScenarioSpec, rng: np.random.Generator, colregs_config: ColregsConfig, rows: list[int] | None = None,
    give_way_to: Sequence[int] | None = None,
) -> Traffic:
    """The traffic of the targets at fleet ``rows`` (default: all targets, rows 1..m)."""
    if rows is None:
        return Traffic([t.behaviour_spec() for t in spec.targets], rng, colregs_config, give_way_to=give_way_to)
    return Traffic([spec.targets[r - 1].behaviour_spec() for r in rows], rng, colregs_config, rows=rows,
                   give_way_to=give_way_to)


def _make_autopilot(params: list[Any]) -> HeadingAutopilot:
    return HeadingAutopilot(params)
