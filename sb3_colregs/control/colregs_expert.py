"""The rule-based COLREGs expert: role-aware navigation stack + scenario-based MPC + Nomoto course control.

``load_controller("colregs")``; the third classical baseline and the demonstrator of the learned controllers.
Each decision step:

1. *Duties.* A role-aware :class:`~sb3_colregs.navigation.NavigationStack` (``coordination="role_aware"``,
   :mod:`sb3_colregs.navigation.coordination`) turns the own ship's latched COLREGs roles into a
   :class:`~sb3_colregs.navigation.Manoeuvre`: keep course and speed as the stand-on ship, a readily apparent
   starboard alteration held until past and clear as the give-way ship, the Rule 17(a)(ii)/(b) actions, or none
   (follow the D* Lite route). The env's own stack is used when it is role-aware; otherwise the expert runs one
   of its own, built from the env's navigation settings with ``coordination="role_aware"`` and a private
   generator for its radar (so the env's random stream is untouched).
2. *Nominal behaviour.* The manoeuvre's course and speed, or the line-of-sight course ``lookahead`` m ahead on the
   route at the cruise speed.
3. *Safety and the rules' fine print* by the :class:`~sb3_colregs.control.sbmpc.ScenarioMPC` (Johansen et al.
   2016): a set of course offsets and speed factors around the nominal behaviour, each simulated against
   straight-line target predictions, land and the area; the cost adds collision risk, COLREGs penalties
   (port turns while giving way, any deviation while standing on, crossing ahead of a crossing ship) and the
   deviation from the nominal behaviour. Normally the nominal behaviour wins; the MPC departs from it only when
   it is predicted unsafe (a ship that manoeuvred, a ship without a role, land near a manoeuvre leg).
4. *Commands.* The chosen course over ground becomes the heading command ψ + wrap(χ_c − χ) of the
   :class:`~sb3_colregs.navigation.steering.HeadingController` (the course loop, as the traffic ships steer),
   the chosen speed the speed command.

Why rule manoeuvres + SB-MPC rather than SB-MPC alone: the scored protocol (Woerner 2019) judges *when* and
*how much* the course changes relative to the latch (30° before stage 3, 2° stand-on tolerance), which a
cost-weighted MPC meets only by tuning; the manoeuvres state these rules directly and the MPC keeps the
guarantee that matters most, no collision, with the same prediction model as the paper's SB-MPC.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from sb3_colregs.colregs import ColregsConfig, Encounter
from sb3_colregs.control.base import ClassicalController
from sb3_colregs.control.sbmpc import MPCDecision, SBMPCConfig, ScenarioMPC
from sb3_colregs.navigation import NavigationConfig, NavigationStack, RoleAwareConfig
from sb3_colregs.navigation.steering import HeadingController, course_over_ground
from sb3_colregs.units import check_positive

__all__ = ["ColregsExpert", "ColregsExpertConfig"]



@dataclass(frozen=True)
class ColregsExpertConfig:
    """Settings of :class:`ColregsExpert` (SI units).

    :param mpc: the scenario-based MPC.
    :param role_aware: the role-aware coordination of the expert's own stack.
    :param lookahead: line-of-sight distance along the route, m (as ORCA's).
    :param neighbour_range: targets farther than this are not simulated, m.
    :param cruise_speed: preferred speed, m/s, or None for the scenario's initial own speed.
    :param rate_time_constant: τ_r of the heading controller (s) or None for its default.
    :param heading_time_constant: τ_ψ of the heading controller (s) or None for its default.
    :param radar_seed: seed of the private radar-noise generator of the expert's own stack.
    """

    mpc: SBMPCConfig = field(default_factory=SBMPCConfig)
    role_aware: RoleAwareConfig = field(default_factory=RoleAwareConfig)
    lookahead: float = 300.0
    neighbour_range: float = 3000.0
    cruise_speed: float | None = None
    rate_time_constant: float | None = None
    heading_time_constant: float | None = None
    radar_seed: int = 0

    def __post_init__(self) -> None:
        if not isinstance(self.mpc, SBMPCConfig):
            raise ValueError("ColregsExpertConfig.mpc must be an SBMPCConfig")
        if not isinstance(self.role_aware, RoleAwareConfig):
            raise ValueError("ColregsExpertConfig.role_aware must be a RoleAwareConfig")
        for name in ("lookahead", "neighbour_range"):
            check_positive(f"ColregsExpertConfig.{name}", getattr(self, name))
        for name in ("cruise_speed", "rate_time_constant", "heading_time_constant"):
            if getattr(self, name) is not None:
                check_positive(f"ColregsExpertConfig.{name}", getattr(self, name))


class ColregsExpert(ClassicalController):
    """Role-aware stack + SB-MPC + course control (module docstring).

    With an env: ``reset(env)`` then ``act(env, obs)``. On a bare :class:`~sb3_colregs.world.world.World`:
    :meth:`start` then :meth:`commands` after every ``world.step``.

    :param config: settings (defaults if None).
    """

    name = "colregs"

    def __init__(self, config: ColregsExpertConfig | None = None) -> None:
        self.config = config if config is not None else ColregsExpertConfig()
        if not isinstance(self.config, ColregsExpertConfig):
            raise ValueError(f"config: must be a ColregsExpertConfig, got {type(self.config).__name__}")
        super().__init__(self.config.cruise_speed)
        self.stack: NavigationStack | None = None
        self.heading_controller: HeadingController | None = None
        self.mpc: ScenarioMPC | None = None
        self.colregs = ColregsConfig()
        self.dt = 1.0
        self._own_stack = True
        self._stack_time = -math.inf
        #: The last MPC decision and the last commanded course over ground (rad), for inspection.
        self.last_decision: MPCDecision | None = None
        self.last_course: float | None = None
        #: Nominal course (rad) and speed (m/s) of the last decision.
        self.last_nominal: tuple[float, float] = (0.0, 0.0)

    # ------------------------------------------------------------------ set-up
    def setup(self, params: Any, dt: float) -> None:
        cfg = self.config
        self.params, self.dt = params, float(dt)
        self.heading_controller = HeadingController(params, cfg.rate_time_constant, cfg.heading_time_constant)
        self.mpc = ScenarioMPC(self.heading_controller.tau_psi, float(params.r_max), float(params.T_U),
                               float(params.length), cfg.mpc)
        self.last_decision, self.last_course = None, None
        self._last_offset: float | None = None

    def reset(self, env: Any) -> None:
        super().reset(env)
        u = env.unwrapped
        world = u.world
        env_stack = getattr(u, "navigation", None)
        if env_stack is not None and env_stack.config.coordination == "role_aware":
            self._attach(world, env_stack, own=False)
            return
        base = u.config.navigation() if hasattr(u.config, "navigation") else NavigationConfig()
        base = replace(base, sensing=None)  # the expert reads the world, not the env's fused tracks
        self.start(world, self.cruise_speed, float(u.dt), navigation=base)

    def start(self, world: Any, cruise_speed: float, dt: float = 1.0, navigation: NavigationConfig | None = None
              ) -> None:
        """Prepare to drive the own ship of a bare world (its own role-aware stack; plans the route).

        :param world: the :class:`~sb3_colregs.world.world.World` (row 0 is driven).
        :param cruise_speed: preferred speed, m/s.
        :param dt: decision period, s.
        :param navigation: navigation settings (made role-aware here); default ``NavigationConfig()``.
        """
        if not (math.isfinite(cruise_speed) and cruise_speed > 0):
            raise ValueError(f"cruise_speed: must be a finite number > 0 (m/s), got {cruise_speed!r}")
        self.cruise_speed = float(self.cruise_speed_override or cruise_speed)
        self.setup(world.params[0], dt)
        base = navigation if navigation is not None else NavigationConfig(dt=dt)
        stack = NavigationStack(replace(base, coordination="role_aware", role_aware=self.config.role_aware))
        stack.reset(world, np.random.default_rng(self.config.radar_seed), cruise_speed=self.cruise_speed)
        self._attach(world, stack, own=True)

    def _attach(self, world: Any, stack: NavigationStack, own: bool) -> None:
        self.stack, self._own_stack = stack, own
        self._stack_time = float(world.time)
        self.colregs = getattr(getattr(world, "config", None), "colregs", None) or ColregsConfig()

    # ------------------------------------------------------------------ decisions
    def act(self, env: Any, obs: Any) -> np.ndarray:
        u = env.unwrapped
        rudder, speed = self.commands(u.world, None, 0.0)  # type: ignore[arg-type]
        if u.config.action == "course":
            # The chosen course itself, so that the env's course loop steers exactly as commands() did.
            return u.course_to_action(float(self.last_course), speed)
        return u.commands_to_action(rudder, speed)

    def commands(self, world: Any, route: np.ndarray | None = None, along_track: float = 0.0,
                 manoeuvre: Any = None) -> tuple[float, float]:
        """Rudder (rad) and speed (m/s) commands for the world's present state.

        The route and the manoeuvre are the expert's own stack's (``route``, ``along_track`` and ``manoeuvre``
        are accepted for the :class:`ClassicalController` interface and ignored).
        """
        stack, hc, mpc = self.stack, self.heading_controller, self.mpc
        if stack is None or hc is None or mpc is None:
            raise RuntimeError("ColregsExpert: call reset(env) or start(world, ...) before commands()")
        if self._own_stack and world.time > self._stack_time:
            stack.update(world)
            self._stack_time = float(world.time)
        fleet = world.fleet
        own = fleet.position[0]
        vel = world.velocity[0]
        psi = float(fleet.heading[0])
        cog = course_over_ground(psi, float(vel[0]), float(vel[1]))
        current = world.current.velocity(own[None])[0] if not world.current.is_zero else np.zeros(2)
        nominal, factor = stack.nominal(own, cog, self.config.lookahead)
        nominal_speed = factor * self.cruise_speed
        decision = self._decide(world, stack, own, cog, float(fleet.speed[0]), current, nominal, nominal_speed)
        self.last_decision, self.last_course, self.last_nominal = decision, decision.course, (nominal, nominal_speed)
        self._last_offset = float(decision.offsets[decision.index])
        rudder = hc.course_rudder(decision.course, psi, float(fleet.yaw_rate[0]), float(fleet.speed[0]),
                                  float(vel[0]), float(vel[1]))
        p = self.params
        return rudder, float(min(max(decision.speed, p.U_min), p.U_max))

    def _decide(self, world: Any, stack: NavigationStack, own: np.ndarray, cog: float, speed: float,
                current: np.ndarray, nominal: float, nominal_speed: float) -> MPCDecision:
        assert self.mpc is not None
        n = world.n_targets
        duties = stack.duties
        roles = np.asarray(world.roles, dtype=np.int64) if n else np.zeros(0, dtype=np.int64)
        near = np.flatnonzero(world.ranges <= self.config.neighbour_range) if n else np.zeros(0, dtype=np.intp)
        keep = duties.keeping[near] if duties is not None else np.zeros(near.size, dtype=bool)
        defer = duties.waiting[near] if duties is not None else np.zeros(near.size, dtype=bool)
        give_way = duties.give_way if duties is not None else np.zeros(n, dtype=bool)
        crossing = (give_way & (roles == Encounter.CROSSING_GIVE_WAY))[near]
        port_crosser = bool(((roles == Encounter.CROSSING_STAND_ON) & (world.tcpa > 0.0)).any()) if n else False
        lengths = world.lengths
        safe = np.asarray(self.colregs.effective_distances(lengths[0], lengths[1:][near])[2], dtype=np.float64)
        return self.mpc.choose(
            position=own, course=cog, speed=speed, current=current, nominal_course=nominal,
            nominal_speed=nominal_speed, previous_offset=self._last_offset, ts_pos=world.fleet.position[1:][near],
            ts_vel=world.velocity[1:][near], contact=world.collision_distance[near],
            safe=np.broadcast_to(safe, (near.size,)), keep=keep, defer=defer, crossing_give_way=crossing,
            give_way=bool(give_way.any()), port_crosser=port_crosser, chart=world.chart,
        )
