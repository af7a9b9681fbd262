"""D* Lite + DWA baseline (Chen et al. 2025, Table 5): a dynamic window approach for a Nomoto vessel.

After Fox, Burgard & Thrun, "The dynamic window approach to collision avoidance", IEEE Robotics & Automation
Magazine 4(1), 1997, with the vessel's own model instead of unicycle arcs (as Loe 2008 did for the Viknes 830
USV, ``docs/reference/vessels.md``). Each decision step:

1. *Dynamic window.* Candidate commands are what the actuators can reach within this decision period ``dt``:
   rudder ``δ_c ∈ [δ − δ'_max dt, δ + δ'_max dt] ∩ [−δ_max, δ_max]`` (``n_rudder`` values, plus exactly the
   current rudder and 0 when inside) and speed ``U_c ∈ [U − decel_max dt, U + accel_max dt] ∩ [U_min, U_max]``
   (``n_speed`` values, plus the cruise speed and U when inside); every pair is one candidate
   (41 × 9 + extras ≈ 400 by default).
2. *Rollout.* All candidates are integrated at once with the exact Nomoto model
   (``VesselBatch.repeat(0, M)``, the current at each clone's position) over ``horizon`` s: the candidate
   command is held for ``commit_time`` s, after which the clone holds the heading it has reached (the
   :class:`~sb3_colregs.navigation.steering.HeadingController`), i.e. each candidate is a *manoeuvre* — a turn of
   a size set by δ_c, then a straight leg — not an endless circle (a held rudder above ~6° turns the Viknes
   at its 15°/s cap). Defaults: horizon ``max(60 s, 3 T)``, commit time ``T`` (T = T1 + T2 − T3, the yaw time
   constant: 10 s and 60 s for the Viknes 830, 107 s and 322 s for the Mariner).
3. *Prediction.* Targets move at their current ground velocity (constant-velocity prediction).
4. *Admissibility.* A rollout is rejected when it comes closer than ``(L_os + L_j)/2 + vessel_margin`` to a
   predicted target, closer than ``L_os/2 + land_margin`` to land (``Chart.distance_to_land`` of all rollout
   points in one call, every ``land_stride``-th step; the margin covers the skipped steps) or leaves the area.
   If every candidate is rejected the one with the largest clearance is taken (least-bad emergency choice).
5. *Score* of the admissible rollouts, every term in [0, 1] (absolute scales, not normalised over the window):
   ``w_heading·(1 + cos e)/2`` with e the angle between the rollout's final heading and the bearing from its
   end to the aim point (the route point ``lookahead`` m beyond the distance the ship covers at cruise speed in
   the horizon) — once that point is the goal, ``w_heading·(1 − d_min/d_0)`` instead, with d_min the rollout's
   closest approach to the goal and d_0 the ship's distance to it (the heading at the end of a rollout that
   runs past the goal points back at it, and the ship would circle the goal);
   ``w_clearance·min(1, c_v/vessel_clearance_cap, c_l/land_clearance_cap)`` with c_v, c_l the smallest
   clearances beyond the rejection distances; ``w_speed·(1 − |U_c − U_cruise|/U_max)``; minus
   ``w_change·|δ_c − δ_prev|/(2 δ_max)``, a small smoothness term against chattering. Defaults: heading 1.0,
   clearance 1.0, speed 1.0, change 0.05; caps 200 m (vessels; twice the scorer's R_min = 100 m) and 100 m
   (land). With a lighter speed weight (0.3) the DWA prefers to stop dead in front of a head-on ship rather
   than turn (slowing shortens every rollout and so buys clearance); with 1.0 it slows and turns, keeping a
   head-on target at 158 m in the head-on case of ``tests/test_dwa.py``. Ties go to the starboard-most
   candidate (COLREGs Rules 8 and 14 prefer turns to starboard).

With the role-aware navigation stack (``NavConfig(coordination="role_aware")``) the aim point of item 5 lies
along the active COLREGs manoeuvre's course over ground (same distance ahead of the own ship) and the preferred
speed is the manoeuvre's, while one is active (``NavigationStack.manoeuvre``); the window, rollouts and
admissibility stay the safety layer.

*Backends.* The rollouts (2 s steps, so 30 steps of ~400 clones for the Viknes, plus one land query) run either in
numpy (``backend="python"``: ``VesselBatch.repeat(0, M)`` stepped as one batch, the heading hold and the clearances
vectorised; the oracle) or compiled (``backend="numba"``: :mod:`sb3_colregs.control._dwa_numba`, the same arithmetic
clone by clone, with each speed command's surge and, without speed scaling, each rudder command's heading track
integrated once; the same decisions bit for bit, ``tests/test_dwa_numba.py``). ``backend="auto"`` (the default
through ``dstar_lite.default_backend()``, so ``dstar_lite.set_default_backend("python")`` switches it off with the
other compiled kernels) compiles unless numba cannot be imported, its ``exp``/``sin``/… differ from numpy's ufuncs on
the machine (checked once per process: numpy's own AVX-512 loops), or the current has vortices (the kernel has a
uniform current only). Measured on the 5-ship crossing with ``python benchmarks/bench_controllers.py --controllers
dwa --backend python numba`` (2 × 600 decisions, a 2-core machine with both cores busy with other jobs, load ~2.9):
median 6.7 ms per decision in numpy, 0.63 ms compiled (10.6x); a role-aware crossing episode (1,772 decisions) costs
1.4 s of DWA decisions instead of 13 s.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from types import ModuleType

import numpy as np

from sb3_colregs.control.base import ClassicalController
from sb3_colregs.navigation.manoeuvre import Manoeuvre
from sb3_colregs.navigation.steering import HeadingController, lookahead_point
from sb3_colregs.planning import dstar_lite
from sb3_colregs.world.vessel import VesselParams

#: Backends of :class:`DWAPlanner` (module docstring): as ``dstar_lite.BACKENDS``.
BACKENDS: tuple[str, ...] = dstar_lite.BACKENDS
# The kernel module once imported and checked, or the reason it cannot be used (one attempt per process).
_kernel: ModuleType | str | None = None


def _rollout_kernel(required: bool) -> ModuleType | None:
    """:mod:`._dwa_numba`, or None (with a warning unless numba is merely missing) when it cannot give the numpy
    path's bits here; ``required`` (``backend="numba"``) raises instead."""
    global _kernel
    if _kernel is None:
        try:
            # Imported on first use: numba's import costs ~0.5 s in every process.
            from sb3_colregs.control import _dwa_numba
        except ImportError as err:
            _kernel = f"numba failed to import ({err})"
        else:
            _kernel = _dwa_numba if _dwa_numba.libm_matches_numpy() else (
                "numba's exp/expm1/log/sin/cos differ from numpy's ufuncs on this machine (numpy's own SIMD loops)")
            if isinstance(_kernel, str):
                warnings.warn(f"{_kernel}: the DWA runs its numpy rollouts, whose decisions the compiled ones would "
                              "not reproduce bit for bit", RuntimeWarning, stacklevel=3)
    if isinstance(_kernel, ModuleType):
        return _kernel
    if required:
        raise ImportError(f"DWAPlanner(backend='numba'): {_kernel}; use backend='python' or 'auto'")
    return None


@dataclass(frozen=True)
class DWAConfig:
    """Settings of the DWA (SI units; defaults justified in the module docstring).

    :param n_rudder: rudder samples across the window, >= 1.
    :param n_speed: speed samples across the window, >= 1.
    :param horizon: rollout length in s (> 0) or None for ``max(60, 3 T)``.
    :param commit_time: s the candidate command is held before the heading hold (> 0) or None for T.
    :param rollout_dt: rollout step in s, > 0.
    :param w_heading: weight of the heading term, >= 0.
    :param w_clearance: weight of the clearance term, >= 0.
    :param w_speed: weight of the speed term, >= 0.
    :param w_change: weight of the rudder-change penalty, >= 0.
    :param vessel_margin: m beyond the hull-circle contact distance that a rollout must keep from targets, >= 0.
    :param land_margin: m beyond the grounding distance that a rollout must keep from land, >= 0.
    :param vessel_clearance_cap: clearance (m) beyond which vessels no longer matter to the score, > 0.
    :param land_clearance_cap: same for land, > 0.
    :param lookahead: m of the aim point beyond the cruise distance of the horizon, >= 0.
    :param land_stride: check land at every ``land_stride``-th rollout step, >= 1.
    :param cruise_speed: preferred speed (m/s, > 0) or None for the scenario's initial own speed.
    """

    n_rudder: int = 41
    n_speed: int = 9
    horizon: float | None = None
    commit_time: float | None = None
    rollout_dt: float = 2.0
    w_heading: float = 1.0
    w_clearance: float = 1.0
    w_speed: float = 1.0
    w_change: float = 0.05
    vessel_margin: float = 50.0
    land_margin: float = 10.0
    vessel_clearance_cap: float = 200.0
    land_clearance_cap: float = 100.0
    lookahead: float = 300.0
    land_stride: int = 1
    cruise_speed: float | None = None

    def __post_init__(self) -> None:
        for name in ("n_rudder", "n_speed", "land_stride"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"DWAConfig.{name}: must be an int >= 1, got {v!r}")
        for name in ("rollout_dt", "vessel_clearance_cap", "land_clearance_cap"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"DWAConfig.{name}: must be a finite number > 0, got {v!r}")
        for name in ("w_heading", "w_clearance", "w_speed", "w_change", "vessel_margin", "land_margin", "lookahead"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"DWAConfig.{name}: must be a finite number >= 0, got {v!r}")
        for name in ("horizon", "commit_time", "cruise_speed"):
            v = getattr(self, name)
            if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"DWAConfig.{name}: must be a finite number > 0 or None, got {v!r}")
        if self.horizon is not None and self.horizon < self.rollout_dt:
            raise ValueError(f"DWAConfig.horizon: must be >= rollout_dt = {self.rollout_dt}, got {self.horizon}")


@dataclass
class DWAPlan:
    """One DWA decision, with everything needed to inspect it.

    :param rudder_cmd: chosen rudder command (rad).
    :param speed_cmd: chosen speed command (m/s).
    :param index: index of the chosen candidate.
    :param rudder: (M,) candidate rudder commands.
    :param speed: (M,) candidate speed commands.
    :param positions: (S, M, 2) rollout positions after each rollout step.
    :param times: (S,) times of those positions after now (s).
    :param vessel_clearance: (M,) smallest distance to a predicted target minus the contact distance (m; inf
        without targets).
    :param land_clearance: (M,) smallest distance to land minus L_os/2 (m; inf without land; −inf when the
        rollout leaves the area).
    :param admissible: (M,) not rejected.
    :param score: (M,) total score (−inf for rejected candidates unless none is admissible).
    :param aim: (2,) the aim point.
    """

    rudder_cmd: float
    speed_cmd: float
    index: int
    rudder: np.ndarray
    speed: np.ndarray
    positions: np.ndarray
    times: np.ndarray
    vessel_clearance: np.ndarray
    land_clearance: np.ndarray
    admissible: np.ndarray
    score: np.ndarray
    aim: np.ndarray


class DWAPlanner:
    """The dynamic window, rollouts and scoring for one own-ship class (module docstring).

    :param params: own-ship parameters.
    :param dt: decision period in s (the width of the dynamic window), > 0.
    :param config: settings (defaults if None).
    :param backend: ``"auto"`` (the compiled rollouts where they reproduce numpy's, else numpy), ``"numba"``
        (compiled, or ``ImportError``) or ``"python"`` (numpy, the oracle); None: ``dstar_lite.default_backend()``
        (module docstring).
    """

    def __init__(self, params: VesselParams, dt: float = 1.0, config: DWAConfig | None = None,
                 backend: str | None = None) -> None:
        if backend is None:
            backend = dstar_lite.default_backend()
        if backend not in BACKENDS:
            raise ValueError(f"backend: must be one of {BACKENDS}, got {backend!r}")
        if not isinstance(params, VesselParams):
            raise ValueError(f"params: must be a VesselParams, got {type(params).__name__}")
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt: must be a finite number > 0 (s), got {dt!r}")
        cfg = config if config is not None else DWAConfig()
        if not isinstance(cfg, DWAConfig):
            raise ValueError(f"config: must be a DWAConfig, got {type(cfg).__name__}")
        self.params, self.dt, self.config = params, float(dt), cfg
        t_eq = params.T_equivalent
        self.horizon = float(cfg.horizon) if cfg.horizon is not None else max(60.0, 3.0 * t_eq)
        self.n_steps = max(1, round(self.horizon / cfg.rollout_dt))
        commit = float(cfg.commit_time) if cfg.commit_time is not None else t_eq
        self.commit_steps = min(self.n_steps, max(1, round(commit / cfg.rollout_dt)))
        self.times = cfg.rollout_dt * np.arange(1, self.n_steps + 1)
        self.heading_controller = HeadingController(params)
        self._land_rows = np.arange(cfg.land_stride - 1, self.n_steps, cfg.land_stride)
        if self._land_rows.size == 0 or self._land_rows[-1] != self.n_steps - 1:
            self._land_rows = np.append(self._land_rows, self.n_steps - 1)
        # A flag, not the module: a planner stays picklable (the module is the process's, ``_kernel``).
        self._compiled = backend != "python" and _rollout_kernel(required=backend == "numba") is not None
        hc = self.heading_controller
        self._ctrl = np.array([params.K, t_eq, params.r_max, 1.0 if params.speed_scaling else 0.0, params.U_ref,
                               hc.tau_r, hc.tau_psi, params.delta_max])
        # The model constants of the own ship's clones, per fleet (its VesselBatch's values, read once an episode).
        self._const: tuple[object, np.ndarray] | None = None

    @property
    def backend(self) -> str:
        """The backend that runs the rollouts: ``"numba"`` or ``"python"``."""
        return "numba" if self._compiled else "python"

    def window(self, rudder: float, speed: float, cruise_speed: float) -> tuple[np.ndarray, np.ndarray]:
        """Candidate commands reachable within one decision period (module docstring, item 1).

        :param rudder: current rudder angle δ (rad).
        :param speed: current speed through water U (m/s).
        :param cruise_speed: preferred speed (m/s).
        :return: (M,) rudder and (M,) speed commands, starboard-most rudder first.
        """
        rud, spd = self._window_axes(rudder, speed, cruise_speed)
        return np.repeat(rud, spd.size), np.tile(spd, rud.size)

    def _window_axes(self, rudder: float, speed: float, cruise_speed: float) -> tuple[np.ndarray, np.ndarray]:
        """The window's rudder values (starboard-most first) and speed values (increasing), whose grid it is."""
        p, cfg, dt = self.params, self.config, self.dt
        r_lo, r_hi = max(-p.delta_max, rudder - p.delta_rate_max * dt), min(p.delta_max, rudder + p.delta_rate_max * dt)
        u_lo, u_hi = max(p.U_min, speed - p.decel_max * dt), min(p.U_max, speed + p.accel_max * dt)
        r_lo, r_hi = min(r_lo, r_hi), max(r_lo, r_hi)  # a rudder beyond δ_max (never in the model) stays valid
        u_lo, u_hi = min(u_lo, u_hi), max(u_lo, u_hi)
        rud = np.linspace(r_hi, r_lo, cfg.n_rudder) if cfg.n_rudder > 1 else np.array([0.5 * (r_lo + r_hi)])
        extra_r = [v for v in (rudder, 0.0) if r_lo <= v <= r_hi]
        rud = np.unique(np.concatenate([rud, extra_r]))[::-1]
        if cfg.n_speed > 1:
            spd = np.linspace(u_lo, u_hi, cfg.n_speed)
        else:
            spd = np.array([min(max(cruise_speed, u_lo), u_hi)])
        extra_u = [v for v in (cruise_speed, speed) if u_lo <= v <= u_hi]
        spd = np.unique(np.concatenate([spd, extra_u]))
        return np.ascontiguousarray(rud), spd

    def plan(self, world, aim: np.ndarray, cruise_speed: float, previous_rudder: float | None = None,  # type: ignore[no-untyped-def]
             goal: bool = False) -> DWAPlan:
        """Choose the commands for the world's current state.

        :param world: a :class:`~sb3_colregs.world.world.World` (read only; row 0 is the own ship).
        :param aim: (2,) aim point (north, east).
        :param cruise_speed: preferred speed (m/s).
        :param previous_rudder: last rudder command (rad) for the smoothness term; default the current rudder.
        :param goal: the aim point is the goal (the end of the route): score progress toward it instead of the
            heading (module docstring, item 5).
        :return: the :class:`DWAPlan`.
        """
        cfg, p = self.config, self.params
        fleet = world.fleet
        rudder0 = float(fleet.rudder[0])
        rud_axis, spd_axis = self._window_axes(rudder0, float(fleet.speed[0]), cruise_speed)
        rud, spd = np.repeat(rud_axis, spd_axis.size), np.tile(spd_axis, rud_axis.size)
        # (a planner unpickled where the kernel cannot be used falls back to numpy as well)
        nb = _rollout_kernel(required=False) if self._compiled and not world.current.vortices else None
        if nb is not None:
            pos, heading, vessel_clear = self._rollouts_compiled(nb, world, rud_axis, spd_axis)
        else:
            pos, heading = self._rollouts(world, rud, spd)
            vessel_clear = self._vessel_clearance(world, pos)
        land_clear = self._land_clearance(world, pos)
        admissible = (vessel_clear >= cfg.vessel_margin) & (land_clear >= cfg.land_margin)

        if goal:
            d0 = max(math.hypot(aim[0] - float(fleet.north[0]), aim[1] - float(fleet.east[0])), 1.0)
            d_min = np.hypot(pos[..., 0] - aim[0], pos[..., 1] - aim[1]).min(axis=0)
            heading_term = np.clip(1.0 - d_min / d0, 0.0, 1.0)
        else:
            end = pos[-1]
            bearing = np.arctan2(aim[1] - end[:, 1], aim[0] - end[:, 0])
            heading_term = 0.5 * (1.0 + np.cos(bearing - heading))
        clear_term = np.minimum((vessel_clear - cfg.vessel_margin) / cfg.vessel_clearance_cap,
                                (land_clear - cfg.land_margin) / cfg.land_clearance_cap)
        clear_term = np.clip(clear_term, 0.0, 1.0)
        speed_term = 1.0 - np.abs(spd - cruise_speed) / p.U_max
        prev = rudder0 if previous_rudder is None else float(previous_rudder)
        change = np.abs(rud - prev) / (2.0 * p.delta_max)
        score = (cfg.w_heading * heading_term + cfg.w_clearance * clear_term + cfg.w_speed * speed_term
                 - cfg.w_change * change)
        if admissible.any():
            score = np.where(admissible, score, -np.inf)
            best = int(np.argmax(score))
        else:
            best = int(np.argmax(np.minimum(vessel_clear - cfg.vessel_margin, land_clear - cfg.land_margin)))
        return DWAPlan(
            rudder_cmd=float(rud[best]), speed_cmd=float(spd[best]), index=best, rudder=rud, speed=spd,
            positions=pos, times=self.times, vessel_clearance=vessel_clear, land_clearance=land_clear,
            admissible=admissible, score=score, aim=np.asarray(aim, dtype=np.float64),
        )

    def _rollouts(self, world, rud: np.ndarray, spd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # type: ignore[no-untyped-def]
        """The numpy rollouts (the oracle of the compiled ones): (S, M, 2) positions and (M,) final headings."""
        m = rud.size
        clones = world.fleet.repeat(0, m)
        pos = np.empty((self.n_steps, m, 2))
        current = world.current
        uniform = None if current.vortices else np.broadcast_to(np.asarray(current.uniform, float), (m, 2)).copy()
        still = current.is_zero
        cmd = rud
        hold = None
        h = self.config.rollout_dt
        ctrl = self.heading_controller
        for k in range(self.n_steps):
            if k == self.commit_steps:
                hold = clones.heading.copy()
            if hold is not None:
                cmd = ctrl.rudder(hold, clones.heading, clones.yaw_rate, clones.speed)
            cur = None if still else (uniform if uniform is not None else current.velocity(clones.position))
            clones.step(cmd, spd, cur, h)
            pos[k, :, 0] = clones.north
            pos[k, :, 1] = clones.east
        return pos, clones.heading

    def _rollouts_compiled(self, nb: ModuleType, world, rud: np.ndarray,  # type: ignore[no-untyped-def]
                           spd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`_rollouts` and :meth:`_vessel_clearance` of the grid ``rud × spd`` (the window's axes) in one call
        of the numba kernel ``nb`` (uniform or no current only): positions, final headings, vessel clearances."""
        fleet = world.fleet
        if self._const is None or self._const[0] is not fleet:
            consts = fleet.model_constants(0)
            self._const = (fleet, np.array([consts[name] for name in nb.CONSTANT_NAMES]))
        state = fleet.integrator_state(0)
        m = rud.size * spd.size
        pos = np.empty((self.n_steps, m, 2))
        heading = np.empty(m)
        clear = np.empty(m)
        if world.n_targets:
            pred = world.fleet.position[1:][None] + self.times[:, None, None] * world.velocity[1:][None]
            contact = np.asarray(world.collision_distance, dtype=np.float64)
        else:
            pred, contact = np.empty((self.n_steps, 0, 2)), np.empty(0)
        cur_n, cur_e = world.current.uniform
        nb.rollout(np.array([state[name] for name in nb.STATE_NAMES]), self._const[1], rud, spd, float(cur_n),
                   float(cur_e), not world.current.is_zero, float(self.config.rollout_dt), int(self.commit_steps),
                   self._ctrl, pred, contact, pos, heading, clear)
        return pos, heading, clear

    def _vessel_clearance(self, world, pos: np.ndarray) -> np.ndarray:  # type: ignore[no-untyped-def]
        """(M,) min over steps and targets of range to the constant-velocity prediction minus contact distance."""
        m = pos.shape[1]
        if not world.n_targets:
            return np.full(m, np.inf)
        tp = world.fleet.position[1:]
        tv = world.velocity[1:]
        pred = tp[None] + self.times[:, None, None] * tv[None]  # (S, n, 2)
        dn = pos[:, :, None, 0] - pred[:, None, :, 0]
        de = pos[:, :, None, 1] - pred[:, None, :, 1]
        d = np.sqrt(dn * dn + de * de)  # (S, M, n)
        d -= world.collision_distance
        return d.min(axis=(0, 2))

    def _land_clearance(self, world, pos: np.ndarray) -> np.ndarray:  # type: ignore[no-untyped-def]
        """(M,) min distance to land minus L_os/2 over the checked steps; −inf when a rollout leaves the area."""
        m = pos.shape[1]
        pts = pos[self._land_rows].reshape(-1, 2)
        n0, n1, e0, e1 = world.chart.area
        inside = ((pts[:, 0] >= n0) & (pts[:, 0] <= n1) & (pts[:, 1] >= e0) & (pts[:, 1] <= e1)).reshape(-1, m)
        if world.chart.islands:
            d = world.chart.distance_to_land(pts).reshape(-1, m).min(axis=0) - 0.5 * self.params.length
        else:
            d = np.full(m, np.inf)
        return np.where(inside.all(axis=0), d, -np.inf)


class DWAController(ClassicalController):
    """D* Lite guidance + :class:`DWAPlanner` (module docstring).

    :param config: settings (defaults if None).
    :param backend: the planner's rollout backend (:class:`DWAPlanner`); None: ``dstar_lite.default_backend()`` when
        each episode's planner is built.
    """

    name = "dwa"

    def __init__(self, config: DWAConfig | None = None, backend: str | None = None) -> None:
        self.config = config if config is not None else DWAConfig()
        if not isinstance(self.config, DWAConfig):
            raise ValueError(f"config: must be a DWAConfig, got {type(self.config).__name__}")
        if backend is not None and backend not in BACKENDS:
            raise ValueError(f"backend: must be one of {BACKENDS}, got {backend!r}")
        self.backend = backend
        super().__init__(self.config.cruise_speed)
        self.planner: DWAPlanner | None = None
        self.last_plan: DWAPlan | None = None
        self._prev_rudder: float | None = None

    def setup(self, params, dt: float) -> None:  # type: ignore[no-untyped-def]
        self.planner = DWAPlanner(params, dt, self.config, self.backend)
        self.last_plan = None
        self._prev_rudder = None

    def aim_point(self, route: np.ndarray, along_track: float) -> tuple[np.ndarray, bool]:
        """Route point ``cruise_speed × horizon + lookahead`` m beyond the own ship's progress, and whether that
        distance reaches the end of the route (the aim is then the goal)."""
        assert self.planner is not None
        distance = self.cruise_speed * self.planner.horizon + self.config.lookahead
        seg = np.diff(np.asarray(route, dtype=np.float64).reshape(-1, 2), axis=0)
        at_goal = along_track + distance >= float(np.hypot(seg[:, 0], seg[:, 1]).sum())
        return lookahead_point(route, along_track, distance), at_goal

    def manoeuvre_aim(self, world, manoeuvre: Manoeuvre) -> np.ndarray:  # type: ignore[no-untyped-def]
        """Point ``cruise_speed × horizon + lookahead`` m from the own ship along the manoeuvre's course."""
        assert self.planner is not None
        distance = self.cruise_speed * self.planner.horizon + self.config.lookahead
        own = world.fleet.position[0]
        return own + distance * np.array([math.cos(manoeuvre.course), math.sin(manoeuvre.course)])

    def commands(self, world, route: np.ndarray, along_track: float,  # type: ignore[no-untyped-def]
                 manoeuvre: Manoeuvre | None = None) -> tuple[float, float]:
        if self.planner is None:
            raise RuntimeError("DWAController: call reset(env) (or setup(params, dt)) before commands()")
        if manoeuvre is not None:
            aim, at_goal = self.manoeuvre_aim(world, manoeuvre), False
            cruise = manoeuvre.speed_factor * self.cruise_speed
        else:
            (aim, at_goal), cruise = self.aim_point(route, along_track), self.cruise_speed
        plan = self.planner.plan(world, aim, cruise, self._prev_rudder, goal=at_goal)
        self.last_plan = plan
        self._prev_rudder = plan.rudder_cmd
        return plan.rudder_cmd, plan.speed_cmd
