"""D* Lite + ORCA baseline (Chen et al. 2025, Table 5): ORCA velocity selection turned into Nomoto commands.

Each decision step:

1. *Preferred velocity* (ground frame): toward the line-of-sight point ``lookahead`` m ahead on the D* Lite
   route (:func:`~sb3_colregs.navigation.steering.lookahead_point`) at the cruise speed.
2. *ORCA* (:mod:`sb3_colregs.control.orca`, RVO2 semantics) for the own ship only, against the targets within
   ``neighbour_range``, with ``responsibility = 1.0``: targets follow their own rules and do not reciprocate,
   so the own ship takes the whole avoidance. Radii: own ship ``L_os/2 + safety_margin``, targets ``L_j/2``,
   so ORCA keeps the passing distance at or above ``(L_os + L_j)/2 + safety_margin``. The default margin,
   150 m, is the safe passing distance R_min = 100 m of the COLREGs scorer (``ColregsConfig.r_min``,
   ``docs/reference/colregs.md``) plus 50 m for the lag of the heading loop (the ship cannot take the new velocity
   at once). The default time horizon, 120 s, starts the avoidance 1.2 km before a head-on meeting at 2 × 5
   m/s, inside the scorer's stage-3 range of 1.1 km … 2.5 km where action is expected. The velocity disc is
   ``U_max`` (ground speed). ORCA knows no COLREGs: it passes on whichever side is nearer, which is what the
   paper's compliance figure for this baseline reflects.
3. *Commands*: the chosen ground velocity minus the current at the own ship is the velocity through water;
   its direction is the heading command of the :class:`~sb3_colregs.navigation.steering.HeadingController`
   (turn-rate cap and rudder saturation respected), its magnitude, clipped to [U_min, U_max], is the speed
   command.

With the role-aware navigation stack (``NavConfig(coordination="role_aware")``) the preferred velocity of step 1
is the active COLREGs manoeuvre's course over ground and speed while one is active (``NavigationStack.manoeuvre``):
the stack decides *what* the rules ask (stand on, turn to starboard ≥ 30°, pass astern), ORCA keeps the
velocity-obstacle safety layer on top.

Land is not an ORCA constraint here: the route keeps the ship clear of it (``orca.py`` has no obstacle lines).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sb3_colregs.control.base import ClassicalController
from sb3_colregs.control.orca import orca_lines, solve_orca
from sb3_colregs.navigation.manoeuvre import Manoeuvre
from sb3_colregs.navigation.steering import HeadingController, lookahead_point

_STOP = 1e-6  # m/s: below this the ORCA velocity is "stop" and the heading command is kept


@dataclass(frozen=True)
class ORCAConfig:
    """Settings of :class:`ORCAController` (SI units; defaults justified in the module docstring).

    :param safety_margin: m added to the own ship's radius L_os/2, >= 0.
    :param time_horizon: τ of the velocity obstacles in s, > 0.
    :param lookahead: line-of-sight distance along the route in m, > 0.
    :param neighbour_range: targets farther than this (m) are ignored, > 0.
    :param cruise_speed: preferred speed in m/s (> 0), or None for the scenario's initial own speed.
    :param rate_time_constant: τ_r of the heading controller (s) or None for its default.
    :param heading_time_constant: τ_ψ of the heading controller (s) or None for its default.
    """

    safety_margin: float = 150.0
    time_horizon: float = 120.0
    lookahead: float = 300.0
    neighbour_range: float = 3000.0
    cruise_speed: float | None = None
    rate_time_constant: float | None = None
    heading_time_constant: float | None = None

    def __post_init__(self) -> None:
        checks = (("safety_margin", self.safety_margin, 0.0, True), ("time_horizon", self.time_horizon, 0.0, False),
                  ("lookahead", self.lookahead, 0.0, False), ("neighbour_range", self.neighbour_range, 0.0, False))
        for name, v, low, closed in checks:
            ok = isinstance(v, (int, float)) and math.isfinite(v) and (v >= low if closed else v > low)
            if not ok:
                op = ">=" if closed else ">"
                raise ValueError(f"ORCAConfig.{name}: must be a finite number {op} {low}, got {v!r}")
        for name in ("cruise_speed", "rate_time_constant", "heading_time_constant"):
            v = getattr(self, name)
            if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"ORCAConfig.{name}: must be a finite number > 0 or None, got {v!r}")


class ORCAController(ClassicalController):
    """D* Lite guidance + ORCA + Nomoto heading control (module docstring).

    :param config: settings (defaults if None).
    """

    name = "orca"

    def __init__(self, config: ORCAConfig | None = None) -> None:
        self.config = config if config is not None else ORCAConfig()
        if not isinstance(self.config, ORCAConfig):
            raise ValueError(f"config: must be an ORCAConfig, got {type(self.config).__name__}")
        super().__init__(self.config.cruise_speed)
        self.heading_controller: HeadingController | None = None
        self.dt = 1.0
        #: The last ORCA ground velocity (north, east) in m/s and the preferred one, for inspection.
        self.last_velocity = np.zeros(2)
        self.last_preferred = np.zeros(2)
        #: The last heading command (rad).
        self.last_heading_cmd = 0.0

    def setup(self, params, dt: float) -> None:  # type: ignore[no-untyped-def]
        cfg = self.config
        self.params = params
        self.dt = dt
        self.heading_controller = HeadingController(params, cfg.rate_time_constant, cfg.heading_time_constant)

    def preferred_velocity(self, position: np.ndarray, route: np.ndarray, along_track: float) -> np.ndarray:
        """Cruise-speed ground velocity toward the line-of-sight point (zero on top of it).

        :param position: (2,) own-ship position.
        :param route: (k, 2) route.
        :param along_track: progress along the route (m).
        """
        d = lookahead_point(route, along_track, self.config.lookahead) - position
        n = math.hypot(float(d[0]), float(d[1]))
        return d * (self.cruise_speed / n) if n > 1e-9 else np.zeros(2)

    def commands(self, world, route: np.ndarray, along_track: float,  # type: ignore[no-untyped-def]
                 manoeuvre: Manoeuvre | None = None) -> tuple[float, float]:
        if self.heading_controller is None:
            raise RuntimeError("ORCAController: call reset(env) (or setup(params, dt)) before commands()")
        cfg, p = self.config, self.params
        fleet = world.fleet
        pos = fleet.position
        vel = world.velocity
        own = pos[0]
        if manoeuvre is not None:
            speed = manoeuvre.speed_factor * self.cruise_speed
            pref = speed * np.array([math.cos(manoeuvre.course), math.sin(manoeuvre.course)])
        else:
            pref = self.preferred_velocity(own, route, along_track)
        near = np.flatnonzero(world.ranges <= cfg.neighbour_range) + 1 if world.n_targets else np.zeros(0, int)
        if near.size:
            lines = orca_lines(own, vel[0], 0.5 * p.length + cfg.safety_margin, pos[near], vel[near],
                               0.5 * world.lengths[near], cfg.time_horizon, self.dt, responsibility=1.0)
            v = solve_orca(lines, pref, p.U_max)
        else:
            v = pref
        self.last_velocity, self.last_preferred = v, pref
        if not world.current.is_zero:
            v = v - world.current.velocity(own[None])[0]
        speed = math.hypot(float(v[0]), float(v[1]))
        psi = float(fleet.heading[0])
        heading_cmd = math.atan2(float(v[1]), float(v[0])) if speed > _STOP else psi
        self.last_heading_cmd = heading_cmd
        rudder = float(self.heading_controller.rudder(heading_cmd, psi, float(fleet.yaw_rate[0]),
                                                      float(fleet.speed[0])))
        return rudder, float(min(max(speed, p.U_min), p.U_max))
