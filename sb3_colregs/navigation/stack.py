"""One navigation stack per controlled ship: sensors → tracker (EKF) → global–local coordinator → guidance.

:class:`NavigationStack` is everything between the world and a ship's local controller (TE-SAC, ORCA, DWA, a
person): at :meth:`~NavigationStack.reset` it plans the global route with the enhanced D* Lite
(:class:`~sb3_colregs.planning.coordinator.Coordinator`), and each :meth:`~NavigationStack.update`

1. takes a radar sweep when one is due (:class:`~sb3_colregs.navigation.sensors.Radar`) and queues it for the
   EKF (:class:`~sb3_colregs.navigation.tracking.TargetTracking`); with ``NavigationConfig.sensing`` it then runs
   the radar, camera and AIS models and their fusion (:class:`~sb3_colregs.navigation.sensing.SensorSuite`) into
   :attr:`~NavigationStack.tracks`;
2. asks the :class:`~sb3_colregs.navigation.risk.RiskMonitor` whether a sustained small DCPA calls for a replan,
   and if so fuses the queued fixes and puts the EKF-predicted tracks of the dangerous vessels into the
   planner's costs (paper Sec. 3.5);
3. returns the coordinator's :class:`~sb3_colregs.planning.coordinator.Guidance` for the ship's pose (route
   waypoints, cross-track and heading errors, progress; the coordinator replans itself on a sustained
   cross-track error).

Two coordinations (``NavigationConfig.coordination``):

- ``"role_agnostic"`` (the default, the paper's): step 2 as above, whatever the ship's COLREGs duty;
- ``"role_aware"``: step 2 becomes :class:`~sb3_colregs.navigation.coordination.RoleAwareCoordination`: the
  latched roles (``world.roles`` for the own ship, a :class:`~sb3_colregs.colregs.RoleTracker` of the stack's own
  for another controlled ship) give duties, and the duties a :class:`~sb3_colregs.navigation.manoeuvre.Manoeuvre`
  (:attr:`NavigationStack.manoeuvre`: a course over ground to hold, or None to follow the route) that the local
  controller follows: stand on without replanning, give way with a readily apparent starboard alteration held
  until past and clear, then rejoin the route (a replan from the ship's position). The risk replan around
  predicted tracks is kept only for vessels without a role while no manoeuvre is active.

The stack reads the world through ``World.relative(ship)`` and the fleet arrays only; it never writes to the
world. Its randomness (radar noise) comes from the generator passed to :meth:`~NavigationStack.reset`, drawn in
a fixed order, so a seeded episode repeats bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, NamedTuple

import numpy as np

from sb3_colregs.colregs import ColregsConfig, RoleTracker
from sb3_colregs.navigation.coordination import RoleAwareCoordination
from sb3_colregs.navigation.fusion import Tracks
from sb3_colregs.navigation.manoeuvre import Manoeuvre, RoleAwareConfig
from sb3_colregs.navigation.risk import RiskMonitor
from sb3_colregs.navigation.sensing import SensingConfig, SensorSuite
from sb3_colregs.navigation.sensors import Radar
from sb3_colregs.navigation.steering import lookahead_point
from sb3_colregs.navigation.tracking import TargetTracking
from sb3_colregs.planning.coordinator import Coordinator, CoordinatorConfig, Guidance
from sb3_colregs.units import check_positive

__all__ = ["COORDINATIONS", "NavigationConfig", "NavigationStack"]


class _OwnRisk(NamedTuple):
    """What the risk monitor reads of ``World.relative(0)``: the own ship's ranges, DCPA and TCPA (read only)."""

    ranges: np.ndarray
    dcpa: np.ndarray
    tcpa: np.ndarray

#: Values of ``NavigationConfig.coordination`` (module docstring).
COORDINATIONS: tuple[str, ...] = ("role_agnostic", "role_aware")


@dataclass(frozen=True)
class NavigationConfig:
    """Options of a :class:`NavigationStack` (SI units).

    :param dt: decision period, s (the risk clock advances by it per update).
    :param radar_period: s between radar sweeps.
    :param radar_std: σ of the radar position fixes, m (NTNU colav-simulator radar: 8 m,
        ``docs/reference/vessels.md``).
    :param radar_range: range of the fixes fed to the tracker, m. Only vessels that can trigger a risk replan
        need tracks, so the env uses min(sensor range, 1.2 × the COLREGs range).
    :param risk_replan_time: s that some vessel's DCPA must stay below ``risk_dcpa`` (closing, inside
        ``r_colregs``) before a replan around the predicted tracks.
    :param risk_dcpa: the safe DCPA of that test, m.
    :param r_colregs: COLREGs range of that test, m.
    :param prediction_horizon: s of EKF prediction turned into planner costs.
    :param current_aware_planning: plan in travel time through the current (when the scenario has one).
    :param coordinator: settings of the global–local coordinator.
    :param coordination: ``"role_agnostic"`` (the paper's risk replan, the default) or ``"role_aware"`` (COLREGs
        duties per latched role, module docstring).
    :param role_aware: settings of the role-aware coordination.
    :param sensing: radar, camera and AIS fused into tracks (:mod:`sb3_colregs.navigation.sensing`), run every
        update after the radar fix; None (the default): no such sensing (and no draws for it).
    """

    dt: float = 1.0
    radar_period: float = 2.0
    radar_std: float = 8.0
    radar_range: float = 3000.0
    risk_replan_time: float = 30.0
    risk_dcpa: float = 500.0
    r_colregs: float = 2500.0
    prediction_horizon: float = 120.0
    current_aware_planning: bool = True
    coordinator: CoordinatorConfig = field(default_factory=lambda: CoordinatorConfig(n_lookahead=3,
                                                                                     planner="two_level"))
    coordination: str = "role_agnostic"
    role_aware: RoleAwareConfig = field(default_factory=RoleAwareConfig)
    sensing: SensingConfig | None = None

    def __post_init__(self) -> None:
        for name in ("dt", "radar_period", "radar_std", "radar_range", "risk_replan_time", "risk_dcpa", "r_colregs",
                     "prediction_horizon"):
            check_positive(f"NavigationConfig.{name}", getattr(self, name))
        if not isinstance(self.coordinator, CoordinatorConfig):
            raise ValueError("NavigationConfig.coordinator must be a CoordinatorConfig")
        if self.coordination not in COORDINATIONS:
            raise ValueError(f"NavigationConfig.coordination must be one of {COORDINATIONS}, got {self.coordination!r}")
        if not isinstance(self.role_aware, RoleAwareConfig):
            raise ValueError("NavigationConfig.role_aware must be a RoleAwareConfig")
        if self.sensing is not None and not isinstance(self.sensing, SensingConfig):
            raise ValueError("NavigationConfig.sensing must be a SensingConfig or None")

    @property
    def obstacle_step(self) -> float:
        """s between the predicted positions put into the planner costs (five radar periods)."""
        return self.radar_period * 5


class NavigationStack:
    """Sensors, tracker, risk monitor and coordinator of one ship; see the module docstring.

    :param config: the options (defaults if None).
    """

    def __init__(self, config: NavigationConfig | None = None) -> None:
        self.config = config if config is not None else NavigationConfig()
        if not isinstance(self.config, NavigationConfig):
            raise ValueError(f"config must be a NavigationConfig, got {type(self.config).__name__}")
        cfg = self.config
        self.radar = Radar(cfg.radar_period, cfg.radar_std, cfg.radar_range)
        self.tracking = TargetTracking(cfg.radar_period, cfg.radar_std)
        self.risk = RiskMonitor(cfg.risk_replan_time, cfg.risk_dcpa, cfg.r_colregs, cfg.dt)
        self.coordinator: Coordinator | None = None
        self.guidance: Guidance | None = None
        self.ship = 0
        self._rng: np.random.Generator | None = None
        #: The role-aware coordination (duties and manoeuvre) of the present episode; None when role-agnostic.
        self.duties: RoleAwareCoordination | None = None
        self._tracker: RoleTracker | None = None
        #: Radar, camera and AIS fused into tracks (``config.sensing``), else None.
        self.sensing: SensorSuite | None = SensorSuite(cfg.sensing) if cfg.sensing is not None else None
        #: The confirmed tracks of the last update (``config.sensing`` only).
        self.tracks: Tracks | None = None

    def reset(
        self,
        world: Any,
        rng: np.random.Generator,
        *,
        ship: int = 0,
        goal: np.ndarray | None = None,
        cruise_speed: float,
    ) -> Guidance:
        """Plan the route of ``ship`` and start an episode.

        :param world: the :class:`~sb3_colregs.world.world.World`.
        :param rng: generator of the sensor noise (the env's ``np_random``).
        :param ship: fleet row of the ship this stack navigates (must be one of ``world.controlled``).
        :param goal: (2,) goal, m; default ``world.goal`` (the own ship's).
        :param cruise_speed: planned speed through water, m/s (travel-time costs through a current).
        :return: the first guidance.
        :raises ~sb3_colregs.planning.coordinator.UnreachableGoalError: no route from the ship to its goal.
        :raises ValueError: ``ship`` is not a controlled row of the world.
        """
        controlled = getattr(world, "controlled", (0,))
        if ship not in controlled:
            raise ValueError(f"ship: must be a controlled fleet row of the world {tuple(controlled)}, got {ship!r}")
        cfg = self.config
        self.ship, self._rng = int(ship), rng
        current = world.current if (cfg.current_aware_planning and not world.current.is_zero) else None
        self.coordinator = Coordinator(world.chart, cfg.coordinator, current=current,
                                       ship_speed=cruise_speed if current is not None else None)
        self.coordinator.plan(world.fleet.position[self.ship], world.goal if goal is None else np.asarray(goal))
        self.radar.reset()
        self.tracking.reset()
        if self.sensing is not None:
            self.sensing.reset(float(world.time))
        self.risk.reset(world.n - 1)
        self.duties = self._tracker = None
        if cfg.coordination == "role_aware":
            self._start_roles(world, cruise_speed)
        self._sense(world)
        return self._guide(world)

    def update(self, world: Any) -> Guidance:
        """One decision step after ``world.step``: sense, maybe replan around predicted targets, guide.

        :param world: the world this stack was reset on.
        :return: the guidance for the ship's present pose.
        """
        if self.coordinator is None:
            raise RuntimeError("NavigationStack: call reset() first")
        rel = self._sense(world)
        if world.n > 1:
            if self.duties is None:
                self._risk_feedback(rel)
            else:
                self._role_feedback(world, rel)
        return self._guide(world)

    @property
    def manoeuvre(self) -> Manoeuvre | None:
        """The active COLREGs manoeuvre (role-aware coordination; None: follow the route, always None when
        role-agnostic)."""
        return None if self.duties is None else self.duties.manoeuvre

    def nominal(self, position: np.ndarray, fallback_course: float, lookahead: float | None = None
                ) -> tuple[float, float]:
        """The motion the ship's duties ask for: (course over ground in rad, speed as a fraction of the cruise
        speed).

        The active manoeuvre's course and speed while there is one; otherwise the line-of-sight course to the
        route point ``lookahead`` m beyond the ship's progress, at the cruise speed. This is the nominal behaviour
        of the COLREGs expert and the reference of the ``action="course"`` interface of the env.

        :param position: (2,) the ship's (north, east), m.
        :param fallback_course: returned as the course when the ship is on its aim point (rad).
        :param lookahead: line-of-sight distance (m); default ``role_aware.los_lookahead``.
        """
        m = self.manoeuvre
        if m is not None:
            return m.course, m.speed_factor
        return self.line_of_sight_course(position, fallback_course, lookahead), 1.0

    def line_of_sight_course(self, position: np.ndarray, fallback_course: float, lookahead: float | None = None
                             ) -> float:
        """The course (rad) to the route point ``lookahead`` m beyond the ship's progress along the route.

        :param position: (2,) the ship's (north, east), m.
        :param fallback_course: returned when the ship is on that point (rad).
        :param lookahead: line-of-sight distance (m); default ``role_aware.los_lookahead``.
        """
        dist = self.config.role_aware.los_lookahead if lookahead is None else lookahead
        g = self.guidance
        aim = lookahead_point(self._require().route, g.along_track if g is not None else 0.0, dist)
        d = aim - position
        if math.hypot(float(d[0]), float(d[1])) < 1e-6:
            return fallback_course
        return math.atan2(float(d[1]), float(d[0]))

    @property
    def route(self) -> np.ndarray:
        """(k, 2) the current global route."""
        return self._require().route

    @property
    def n_replans(self) -> int:
        """Replans after the initial plan."""
        return sum(reason != "initial" for _, reason in self._require().replan_log)

    # ------------------------------------------------------------------ internals
    def _require(self) -> Coordinator:
        if self.coordinator is None:
            raise RuntimeError("NavigationStack: call reset() first")
        return self.coordinator

    def _relative(self, world: Any) -> Any:
        return world.relative(self.ship)

    def _sense(self, world: Any) -> Any:
        if self.ship == 0 and self.sensing is None and self.duties is None:
            # Only the radar and the risk monitor read the other vessels: the own ship's ranges, CPA, positions and
            # velocities, which World.relative(0) would copy bit for bit into a full view.
            own = _OwnRisk(world.ranges, world.dcpa, world.tcpa)
            if self.radar.due(world.time):
                fix = self.radar.sweep(world.time, own.ranges, world.fleet.position[1:], world.velocity[1:], self._rng)
                if fix is not None:
                    self.tracking.add(fix)
            return own
        rel = self._relative(world)
        fix = self.radar.sweep(world.time, rel.ranges, rel.position, rel.velocity, self._rng)
        if fix is not None:
            self.tracking.add(fix)
        if self.sensing is not None:
            self.tracks = self.sensing.update(world, rel, self.ship, self._rng)
        return rel

    def _risk_feedback(self, rel: Any) -> None:
        danger = self.risk.update(rel.ranges, rel.dcpa, rel.tcpa)
        if danger is None:
            return
        self.tracking.fuse()
        if not len(self.tracking):
            return
        cfg = self.config
        ids, pred, _ = self.tracking.predict_positions(cfg.prediction_horizon, cfg.obstacle_step)
        keep = [k for k, tid in enumerate(ids) if danger[tid]]
        if keep:
            self._require().set_predicted_obstacles(pred[keep], cfg.obstacle_step, replan=True)
            self.risk.mark_replanned([ids[k] for k in keep])
        self.risk.restart()

    def _start_roles(self, world: Any, cruise_speed: float) -> None:
        world_cfg = getattr(world, "config", None)
        colregs = getattr(world_cfg, "colregs", None) or ColregsConfig()
        lengths = np.asarray(world.lengths, dtype=np.float64)
        others = np.delete(lengths, self.ship)
        self.duties = RoleAwareCoordination(self.config.role_aware, colregs, float(lengths[self.ship]), others,
                                           world.chart, cruise_speed)
        if self.ship != 0:  # the world latches the own ship's roles only
            self._tracker = RoleTracker(world.n - 1, colregs, own_length=float(lengths[self.ship]), ts_length=others)

    def _latched_roles(self, world: Any, rel: Any) -> np.ndarray:
        if self._tracker is None:
            return np.asarray(world.roles)
        vel = world.velocity
        cog = np.arctan2(vel[:, 1], vel[:, 0])
        sog = np.hypot(vel[:, 0], vel[:, 1])
        i = self.ship
        return self._tracker.update(world.fleet.position[i], float(cog[i]), float(sog[i]), rel.position,
                                    cog[rel.rows], sog[rel.rows])

    def _role_feedback(self, world: Any, rel: Any) -> None:
        """Role-aware step 2 (module docstring): duties → manoeuvre; rejoin the route when one ends."""
        assert self.duties is not None
        roles = self._latched_roles(world, rel)
        i = self.ship
        vel = world.velocity[i]
        pos = world.fleet.position[i]
        sog = math.hypot(float(vel[0]), float(vel[1]))
        cog = math.atan2(float(vel[1]), float(vel[0])) if sog > 1e-3 else float(world.fleet.heading[i])
        route_course = self._route_course(pos, cog)
        m = self.duties.update(float(world.time), pos, cog, sog, rel, roles, route_course)
        coordinator = self._require()
        if self.duties.rejoining and self.guidance is not None and abs(self.guidance.cross_track_error) > \
                self.config.role_aware.rejoin_cte:
            coordinator.request_replan("rejoin route")
        if m is None:
            # Vessels without a role keep the role-agnostic replan around their tracks (none while manoeuvring).
            self._risk_feedback(replace(rel, dcpa=np.where(roles != 0, np.inf, rel.dcpa)))
        else:
            self.risk.restart()

    def _route_course(self, pos: np.ndarray, fallback: float) -> float:
        """Line-of-sight course to the route point ``los_lookahead`` m ahead of the ship's progress."""
        if self.guidance is None:
            return fallback
        return self.line_of_sight_course(pos, fallback)

    def _guide(self, world: Any) -> Guidance:
        fleet, i = world.fleet, self.ship
        # The ship's (north, east) as two floats: fleet.position would copy every vessel's.
        position = (float(fleet.north[i]), float(fleet.east[i]))
        self.guidance = self._require().update(position, float(fleet.heading[i]), world.time)
        return self.guidance
