"""Target-ship behaviours: heading and speed commands for every target, each step.

:class:`Traffic` owns the behaviour of the targets it drives (by default fleet rows 1..m; row 0 is
the own ship; a :class:`~sb3_colregs.world.world.World` with several externally controlled ships
passes the remaining target rows) and returns ``(heading_cmd, speed_cmd)`` for them; a
:class:`~sb3_colregs.world.autopilot.HeadingAutopilot` turns the headings into rudder commands.
Behaviours (vectorised over the targets of each kind):

- ``"constant"``: hold a course over ground and a speed through water.
- ``"waypoints"``: lookahead line-of-sight guidance (Fossen 2011, ch. 12) along the route from the
  start position through the waypoints, then hold the course of the last leg. A waypoint is reached
  inside ``acceptance_radius`` or when passed along the leg.
- ``"give_way"``: a simple COLREGs-abiding target. Its role towards the own ship (row 0) is latched by
  one :class:`sb3_colregs.colregs.RoleTracker` per target, with the target as "own" ship and the OS as its
  target: the role is fixed when the classification first gives one inside r_colregs and kept until the
  two ships are past and clear (Rule 13(d): a later change of bearing, e.g. an overtaken ship that drifts
  into the crossing sector near the CPA, does not change the duty). While the latched role is a give-way
  role (head-on, crossing with the OS on its starboard side, overtaking) the target alters course by
  ``turn`` (default 30°, Rule 8's readily apparent alteration) at the step of latching and holds that
  course until past and clear (the tracker has released the role, the ships are opening, TCPA <= 0, and
  the range exceeds ``clear_range``), then resumes its base course (or its route, if it has waypoints).
  The alteration is to starboard (Rules 14 and 15), except when overtaking a ship that lies on its own
  starboard bow: then it turns to port, away from her (Rule 13 leaves the side open, and a starboard turn
  would cut across the bow of the ship being overtaken). While the latched role is a stand-on role
  (Rule 17) it holds the course it had at latching and its speed, even where its route would turn.
  With ``give_way_to`` (several vessels, e.g. the ships of the team tasks and the other targets) the target
  latches one role per vessel and the rules combine: it alters (by the same ``turn``, from its base course)
  as soon as any of them latches a give-way role and keeps the alteration until *every* vessel it gave way to
  is past and clear; otherwise it stands on while any vessel latches a stand-on role (a give-way duty towards
  one vessel overrides a stand-on role towards another, Rule 17(a) yields to Rules 15 and 16).
- ``"erratic"``: course and speed set-points change at random times (exponential intervals of mean
  ``mean_interval``) by uniform amounts (at most ±``course_change`` and ±``speed_change`` about the
  base speed), and the commanded values move towards them at bounded rates (``turn_rate``,
  ``accel``). All draws come from the Generator given to :class:`Traffic`.

Courses are over ground: the heading command is ψ + wrap(χ_d − χ) (χ the course over ground), which
holds χ = χ_d in a steady current. Angles in rad (``*_deg`` variants of the angle parameters are
accepted in :class:`BehaviourSpec`), distances m, speeds m/s, times s.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sb3_colregs.colregs import ColregsConfig, Encounter, RoleTracker, is_give_way, is_stand_on
from sb3_colregs.units import wrap_to_pi
from sb3_colregs.world.dynamics import VesselBatch

KINDS: tuple[str, ...] = ("constant", "waypoints", "give_way", "erratic")

_ROUTE = ("lookahead", "acceptance_radius")
_ALLOWED: dict[str, tuple[str, ...]] = {
    "constant": ("course", "speed"),
    "waypoints": ("speed", *_ROUTE),
    "give_way": ("course", "speed", "turn", "clear_range", *_ROUTE),
    "erratic": ("course", "speed", "mean_interval", "course_change", "speed_change", "turn_rate", "accel"),
}
_ANGLES = ("course", "turn", "course_change", "turn_rate")
# (lower, upper, lower inclusive) per parameter
_RANGES: dict[str, tuple[float, float, bool]] = {
    "course": (-math.inf, math.inf, True),
    "speed": (0.0, math.inf, True),
    "lookahead": (0.0, math.inf, False),
    "acceptance_radius": (0.0, math.inf, False),
    "turn": (0.0, math.pi / 2, False),
    "clear_range": (0.0, math.inf, False),
    "mean_interval": (0.0, math.inf, False),
    "course_change": (0.0, math.pi, False),
    "speed_change": (0.0, math.inf, True),
    "turn_rate": (0.0, math.inf, False),
    "accel": (0.0, math.inf, False),
}


@dataclass(frozen=True)
class BehaviourSpec:
    """The behaviour of one target.

    :param kind: one of :data:`KINDS`.
    :param waypoints: (K, 2) route (north, east) in m, K >= 1; required for ``"waypoints"``, optional
        for ``"give_way"`` (its route when not avoiding), not allowed otherwise.
    :param params: behaviour parameters (numbers). ``constant``: course (default: the course over
        ground at the first call), speed (default: the speed then). ``waypoints``: speed, lookahead
        (default 2 × the vessel's turning radius U_ref/r_max, at least 2 L), acceptance_radius
        (default the turning radius, at least 2 L). ``give_way``: course, speed, turn (default 30°,
        in (0, 90°]), clear_range (default the classification's d_risk), lookahead,
        acceptance_radius. ``erratic``: course, speed, mean_interval (default 120 s),
        course_change (default 45°, in (0, 180°]), speed_change (default 30 % of the base speed),
        turn_rate (default half the vessel's r_max), accel (default half its accel_max). Angles in
        rad, or in degrees with the suffix ``_deg`` (e.g. ``turn_deg``).
    """

    kind: str
    waypoints: Any = None
    params: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"BehaviourSpec.kind must be one of {KINDS}, got {self.kind!r}")
        if self.waypoints is not None:
            if self.kind not in ("waypoints", "give_way"):
                raise ValueError(f"BehaviourSpec.waypoints is only allowed for 'waypoints' and 'give_way', "
                                 f"not {self.kind!r}")
            wp = np.array(self.waypoints, dtype=np.float64)
            if wp.ndim != 2 or wp.shape[1] != 2 or wp.shape[0] < 1 or not np.isfinite(wp).all():
                raise ValueError(f"BehaviourSpec.waypoints must be a finite (K >= 1, 2) array, got shape {wp.shape}")
            wp.setflags(write=False)
            object.__setattr__(self, "waypoints", wp)
        elif self.kind == "waypoints":
            raise ValueError("BehaviourSpec.waypoints is required for kind 'waypoints'")
        if not isinstance(self.params, dict):
            raise ValueError(f"BehaviourSpec.params must be a dict, got {type(self.params).__name__}")
        allowed = _ALLOWED[self.kind]
        resolved: dict[str, float] = {}
        for key, value in self.params.items():
            name = key[:-4] if isinstance(key, str) and key.endswith("_deg") and key[:-4] in _ANGLES else key
            if name not in allowed:
                extra = [a + "_deg" for a in allowed if a in _ANGLES]
                raise ValueError(f"BehaviourSpec.params: unknown key {key!r} for kind {self.kind!r}; allowed: "
                                 f"{sorted(allowed + tuple(extra))}")
            if name in resolved:
                raise ValueError(f"BehaviourSpec.params: {name!r} given twice (rad and degrees)")
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"BehaviourSpec.params[{key!r}] must be a finite number, got {value!r}")
            v = math.radians(value) if name != key else float(value)
            lo, hi, incl = _RANGES[name]
            if not ((v >= lo if incl else v > lo) and v <= hi):
                lo_s = "[" if incl else "("
                raise ValueError(f"BehaviourSpec.params[{key!r}] must be in {lo_s}{lo:g}, {hi:g}] (rad for "
                                 f"angles), got {value!r}")
            resolved[name] = v
        object.__setattr__(self, "_resolved", resolved)

    def get(self, name: str, default: float) -> float:
        """A parameter in SI units (angles in rad), or ``default``."""
        return self._resolved.get(name, default)  # type: ignore[attr-defined]


class _Route:
    """Lookahead-LOS guidance along polyline routes for a group of targets (vectorised)."""

    def __init__(self, starts: np.ndarray, routes: list[np.ndarray], lookahead: np.ndarray, radius: np.ndarray):
        k_max = max(len(r) for r in routes) + 1
        pts = np.empty((len(routes), k_max, 2))
        for i, (s, r) in enumerate(zip(starts, routes)):
            full = np.vstack([s[None, :], r])
            pts[i, : len(full)] = full
            pts[i, len(full):] = full[-1]
        self.points = pts
        self.last = np.array([len(r) for r in routes])  # index of the final point
        self.seg = np.zeros(len(routes), dtype=np.intp)  # current leg: points[seg] -> points[seg + 1]
        self.lookahead = lookahead
        self.radius = radius
        d = np.diff(pts, axis=1)
        self.leg_course = np.arctan2(d[..., 1], d[..., 0])
        self.leg_length = np.hypot(d[..., 0], d[..., 1])
        # the course of the last leg of positive length, held after the route ends
        self.final_course = np.array(
            [self._final(self.leg_course[i, : self.last[i]], self.leg_length[i, : self.last[i]]) for i in
             range(len(routes))]
        )

    @staticmethod
    def _final(course: np.ndarray, length: np.ndarray) -> float:
        nz = np.flatnonzero(length > 0.0)
        return float(course[nz[-1]]) if nz.size else math.nan

    def _load_legs(self) -> None:
        """Cache the current leg of every target (start, end, unit tangent, length)."""
        rows = np.arange(len(self.seg))
        s = np.minimum(self.seg, self.leg_course.shape[1] - 1)
        self._start = self.points[rows, self.seg]
        self._end = self.points[rows, np.minimum(self.seg + 1, self.points.shape[1] - 1)]
        chi = self.leg_course[rows, s]
        self._chi = chi
        self._cos = np.cos(chi)
        self._sin = np.sin(chi)
        self._len = self.leg_length[rows, s]
        self._active = self.seg < self.last
        self._done = np.where(np.isnan(self.final_course), np.nan, self.final_course)

    def course(self, pos: np.ndarray, fallback: np.ndarray) -> np.ndarray:
        """Desired course over ground for each target at ``pos`` (k, 2); advances the legs.

        :param fallback: (k,) course to hold where a route has no leg of positive length.
        """
        if not hasattr(self, "_start"):
            self._load_legs()
        for _ in range(self.points.shape[1]):  # advance past every waypoint already reached
            rel = pos - self._start
            along = rel[:, 0] * self._cos + rel[:, 1] * self._sin
            to_end = pos - self._end
            reached = self._active & ((np.hypot(to_end[:, 0], to_end[:, 1]) <= self.radius) | (along >= self._len))
            if not reached.any():
                break
            self.seg = self.seg + reached
            self._load_legs()
        cross = rel[:, 1] * self._cos - rel[:, 0] * self._sin  # > 0: starboard of the leg
        los = self._chi - np.arctan(cross / self.lookahead)
        done = np.where(np.isnan(self._done), fallback, self._done)
        return np.where(self._active, los, done)


class Traffic:
    """Behaviours of m targets; see the module docstring.

    :param specs: one :class:`BehaviourSpec` per target, in the order of ``rows``.
    :param rng: the random generator of the erratic behaviour (the only randomness).
    :param colregs_config: classification thresholds for the give-way behaviour; default
        :class:`~sb3_colregs.colregs.ColregsConfig`.
    :param rows: the fleet rows of the m targets, increasing, all >= 1 (row 0 is the own ship, which
        the give-way behaviour keeps giving way to); default rows 1..m of a fleet of exactly m + 1
        vessels. Other rows of the fleet (vessels driven from outside) are only read.
    :param give_way_to: fleet rows the ``give_way`` targets apply the rules towards (each target skips its
        own row; module docstring); default None: the own ship (row 0) only, the single-ship behaviour.
    """

    def __init__(
        self,
        specs: Sequence[BehaviourSpec],
        rng: np.random.Generator,
        colregs_config: ColregsConfig | None = None,
        rows: Sequence[int] | None = None,
        give_way_to: Sequence[int] | None = None,
    ) -> None:
        specs = tuple(specs)
        if not all(isinstance(s, BehaviourSpec) for s in specs):
            raise ValueError("specs must be BehaviourSpec instances")
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        self.specs = specs
        self.m = len(specs)
        self._default_rows = rows is None
        if rows is None:
            self.rows = np.arange(1, self.m + 1)
        else:
            r = list(rows)
            integral = all(isinstance(i, (int, np.integer)) and not isinstance(i, bool) for i in r)
            if not integral or len(r) != self.m or (r and r[0] < 1) or any(b <= a for a, b in itertools.pairwise(r)):
                raise ValueError(f"rows must be {self.m} increasing integer fleet rows >= 1 (one per spec), "
                                 f"got {rows!r}")
            self.rows = np.array(r, dtype=np.intp)
        # The rows as a slice where contiguous (always for the default): views instead of gathers, and the
        # same values either way.
        contiguous = self.m > 0 and int(self.rows[-1]) - int(self.rows[0]) == self.m - 1
        self._sel: slice | np.ndarray = (
            slice(int(self.rows[0]), int(self.rows[0]) + self.m) if contiguous else self.rows
        )
        self._give_way_to: np.ndarray | None = None
        if give_way_to is not None:
            g = list(give_way_to)
            if not g or not all(isinstance(i, (int, np.integer)) and not isinstance(i, bool) and i >= 0 for i in g) \
                    or len(set(g)) != len(g):
                raise ValueError(f"give_way_to must be unique integer fleet rows >= 0, got {give_way_to!r}")
            self._give_way_to = np.array(sorted(g), dtype=np.intp)
        self.rng = rng
        self.colregs_config = colregs_config or ColregsConfig()
        kinds = np.array([s.kind for s in specs], dtype=object)
        self._idx = {k: np.flatnonzero(kinds == k) for k in KINDS}
        self._started = False
        self._t_last = 0.0

    # ------------------------------------------------------------------ set-up at the first call
    def _start(self, t: float, fleet: VesselBatch) -> None:
        if self._default_rows and fleet.n != self.m + 1:
            raise ValueError(f"fleet must have 1 + {self.m} rows (own ship + targets), got {fleet.n}")
        if self.m and fleet.n <= int(self.rows[-1]):
            raise ValueError(f"fleet must have more than {int(self.rows[-1])} rows (Traffic rows), got {fleet.n}")
        if self._give_way_to is not None and fleet.n <= int(self._give_way_to[-1]):
            raise ValueError(f"fleet must have more than {int(self._give_way_to[-1])} rows (give_way_to), got "
                             f"{fleet.n}")
        rows = self.rows
        cog = self._course(fleet)[self._sel]
        speed = fleet.speed[rows].copy()
        params = [fleet.params[i] for i in rows]
        self.base_course = np.array([s.get("course", c) for s, c in zip(self.specs, cog)])
        self.base_speed = np.array([s.get("speed", u) for s, u in zip(self.specs, speed)])
        pos = fleet.position[self._sel]

        def route_defaults(i: int) -> tuple[float, float]:
            p = params[i]
            radius = max(p.turning_radius, 2.0 * p.length)
            return self.specs[i].get("lookahead", 2.0 * radius), self.specs[i].get("acceptance_radius", radius)

        self._routes: dict[str, tuple[np.ndarray, _Route] | None] = {}
        for kind in ("waypoints", "give_way"):
            sel = np.array([i for i in self._idx[kind] if self.specs[i].waypoints is not None], dtype=np.intp)
            if sel.size:
                la, ra = np.array([route_defaults(i) for i in sel]).T
                self._routes[kind] = (sel, _Route(pos[sel], [self.specs[i].waypoints for i in sel], la, ra))
            else:
                self._routes[kind] = None
        gw = self._idx["give_way"]
        cfg = self.colregs_config
        own_length = np.array([fleet.params[0].length])
        if self._give_way_to is None:
            # One latch per give-way target, from its own point of view (it is the "own" ship, row 0 its target).
            self._trackers = [RoleTracker(1, cfg, own_length=params[i].length, ts_length=own_length) for i in gw]
        else:
            #: per give-way target, the fleet rows it applies the rules towards (give_way_to less its own row)
            self.towards = [self._give_way_to[self._give_way_to != self.rows[i]] for i in gw]
            lengths = np.array([p.length for p in fleet.params])
            self._trackers = [RoleTracker(len(t), cfg, own_length=params[i].length, ts_length=lengths[t])
                              for i, t in zip(gw, self.towards)]
            #: per give-way target, (k,) int8 latched role towards each vessel of ``towards``
            self.pair_roles = [np.zeros(len(t), dtype=np.int8) for t in self.towards]
            # per give-way target, (k,) bool: the vessels whose give-way role keeps the alteration going
            self._gave_way = [np.zeros(len(t), dtype=bool) for t in self.towards]
        #: (g,) int8 latched Encounter code of each give-way target towards the own ship (with ``give_way_to``: the
        #: role that governs it, a give-way role if it has one, else a stand-on role; all in ``pair_roles``).
        self.roles = np.zeros(gw.size, dtype=np.int8)
        #: (g,) bool, True while the target is altering course for the own ship.
        self.avoiding = np.zeros(gw.size, dtype=bool)
        self.avoid_course = np.zeros(gw.size)
        self.hold_course = np.zeros(gw.size)
        # Beyond the re-arm range a tracker update only confirms "armed, no role" (the tracker's docstring),
        # so a target whose last update was already out there is not updated again: the step stays cheap
        # while nothing is near. The margin keeps the skip on the safe side of the tracker's own test.
        self._r_skip = cfg.r_colregs * (1.0 + cfg.latch_hysteresis) * (1.0 + 1e-6)
        self._far = np.ones(gw.size, dtype=bool)  # last update beyond _r_skip (a fresh tracker is in that state)
        self._turn = np.array([self.specs[i].get("turn", math.radians(30.0)) for i in gw])
        self._clear = np.array([self.specs[i].get("clear_range", self.colregs_config.d_risk) for i in gw])
        er = self._idx["erratic"]
        sp = [self.specs[i] for i in er]
        self._interval = np.array([s.get("mean_interval", 120.0) for s in sp])
        self._dchi = np.array([s.get("course_change", math.radians(45.0)) for s in sp])
        self._du = np.array([s.get("speed_change", 0.3 * self.base_speed[i]) for s, i in zip(sp, er)])
        self._rate = np.array([s.get("turn_rate", 0.5 * params[i].r_max) for s, i in zip(sp, er)])
        self._accel = np.array([s.get("accel", 0.5 * params[i].accel_max) for s, i in zip(sp, er)])
        self._rate_accel = np.stack([self._rate, self._accel]) if er.size else np.zeros((2, 0))
        self._u_lim = np.array([(params[i].U_min, params[i].U_max) for i in er]).reshape(-1, 2)
        self.erratic_goal = np.stack([self.base_course[er], self.base_speed[er]]) if er.size else np.zeros((2, 0))
        self.erratic_cmd = self.erratic_goal.copy()
        self.next_change = t + self.rng.exponential(self._interval) if er.size else np.zeros(0)
        self._t_last = t
        self._started = True

    @staticmethod
    def _course(fleet: VesselBatch) -> np.ndarray:
        """Course over ground, or the heading where the vessel is (nearly) stopped over ground."""
        return np.where(fleet.sog > 1e-3, fleet.cog, fleet.heading)

    # ------------------------------------------------------------------ commands
    def commands(self, t: float, fleet: VesselBatch) -> tuple[np.ndarray, np.ndarray]:
        """Heading and speed commands for the targets at time ``t``.

        :param t: simulation time (s), non-decreasing between calls.
        :param fleet: the vessels, row 0 the own ship, the targets at :attr:`rows`.
        :return: (heading_cmd (m,), speed_cmd (m,)) in rad and m/s (fresh arrays).
        """
        if not math.isfinite(t):
            raise ValueError(f"t must be finite, got {t}")
        if not self._started:
            self._start(t, fleet)
        elif t < self._t_last:
            raise ValueError(f"t must not decrease: {t} after {self._t_last}")
        dt = t - self._t_last
        self._t_last = t
        speed = self.base_speed.copy()
        cog = self._course(fleet)
        wp = self._routes["waypoints"]
        gw = self._idx["give_way"]
        er = self._idx["erratic"]
        if wp is None and not gw.size and not er.size:
            chi_d = self.base_course  # only constant courses (the common case): nothing to write, no copy
        else:
            chi_d = self.base_course.copy()
            pos = fleet.position
            if wp is not None:
                sel, route = wp
                chi_d[sel] = route.course(pos[self.rows[sel]], self.base_course[sel])
            if gw.size:
                chi_d[gw] = self._give_way(fleet, pos, cog)
            if er.size:
                chi_d[er], speed[er] = self._erratic(t, dt)
        # ψ + wrap(χ_d − χ), wrapped: one wrap suffices since wrapping is modulo 2π
        heading_cmd = chi_d - cog[self._sel]
        heading_cmd += fleet.heading[self._sel]
        heading_cmd += math.pi
        heading_cmd %= 2.0 * math.pi
        heading_cmd -= math.pi
        return heading_cmd, speed

    def _give_way(self, fleet: VesselBatch, pos: np.ndarray, cog: np.ndarray) -> np.ndarray:
        gw = self._idx["give_way"]
        base = self.base_course[gw].copy()
        rt = self._routes["give_way"]
        if rt is not None:
            sel, route = rt
            local = np.searchsorted(gw, sel)
            base[local] = route.course(pos[self.rows[sel]], base[local])
        if self._give_way_to is not None:
            return self._give_way_many(fleet, pos, cog, base)
        gw_rows = self.rows[gw]
        rel = pos[0] - pos[gw_rows]  # OS relative to each target
        rng_ = np.hypot(rel[:, 0], rel[:, 1])
        sog = fleet.sog
        far = rng_ > self._r_skip
        for j in np.flatnonzero(~(far & self._far)):
            row = int(gw_rows[j])
            role = int(self._trackers[j].update(pos[row], cog[row], sog[row], pos[:1], cog[:1], sog[:1])[0])
            if role != self.roles[j] and role != Encounter.NONE:
                # A new latch (a latched role never changes into another one: it is released first). Act on it
                # now, from the course the target had: the alteration is relative to that, not to the OS.
                if is_give_way(role):
                    self.avoiding[j] = True
                    self.avoid_course[j] = float(wrap_to_pi(base[j] + self._turn_side(row, role, pos, cog)
                                                            * self._turn[j]))
                else:
                    self.hold_course[j] = base[j]
            self.roles[j] = role
        self._far = far
        vn, ve = fleet.vel_north, fleet.vel_east
        closing = rel[:, 0] * (vn[0] - vn[gw_rows]) + rel[:, 1] * (ve[0] - ve[gw_rows]) < 0.0  # TCPA > 0
        # Past and clear: the latch has been released (Rule 13(d)), the ships are opening and beyond clear_range.
        self.avoiding &= (self.roles != Encounter.NONE) | closing | (rng_ <= self._clear)
        standing = is_stand_on(self.roles) & ~self.avoiding
        return np.where(self.avoiding, self.avoid_course, np.where(standing, self.hold_course, base))

    def _give_way_many(self, fleet: VesselBatch, pos: np.ndarray, cog: np.ndarray, base: np.ndarray) -> np.ndarray:
        """Courses of the give-way targets towards several vessels (``give_way_to``; module docstring)."""
        gw_rows = self.rows[self._idx["give_way"]]
        sog, vn, ve = fleet.sog, fleet.vel_north, fleet.vel_east
        standing = np.zeros(gw_rows.size, dtype=bool)
        for j, row in enumerate(gw_rows.tolist()):
            t = self.towards[j]
            if not t.size:
                continue
            rel = pos[t] - pos[row]  # the other vessels relative to this target
            rng_ = np.hypot(rel[:, 0], rel[:, 1])
            far = bool(np.all(rng_ > self._r_skip))
            if not (far and self._far[j]):  # the single-ship skip, for all of them at once
                roles = self._trackers[j].update(pos[row], cog[row], sog[row], pos[t], cog[t], sog[t])
                for k in np.flatnonzero((roles != self.pair_roles[j]) & (roles != Encounter.NONE)):
                    if is_give_way(int(roles[k])):
                        self._gave_way[j][k] = True
                        self.avoid_course[j] = float(wrap_to_pi(
                            base[j] + self._turn_side(row, int(roles[k]), pos, cog, int(t[k])) * self._turn[j]))
                    else:
                        self.hold_course[j] = base[j]
                self.pair_roles[j] = roles
            self._far[j] = far
            closing = rel[:, 0] * (vn[t] - vn[row]) + rel[:, 1] * (ve[t] - ve[row]) < 0.0
            self._gave_way[j] &= (self.pair_roles[j] != Encounter.NONE) | closing | (rng_ <= self._clear[j])
            self.avoiding[j] = bool(self._gave_way[j].any())
            pr = self.pair_roles[j]
            duty = pr[is_give_way(pr)]
            stand = pr[is_stand_on(pr)]
            self.roles[j] = duty[0] if duty.size else (stand[0] if stand.size else Encounter.NONE)
            standing[j] = bool(stand.size) and not self.avoiding[j]
        return np.where(self.avoiding, self.avoid_course, np.where(standing, self.hold_course, base))

    @staticmethod
    def _turn_side(row: int, role: int, pos: np.ndarray, cog: np.ndarray, other: int = 0) -> float:
        """+1 (starboard) or −1 (port): the direction of the alteration of the give-way target at fleet ``row``
        towards the vessel at fleet row ``other``."""
        if role != Encounter.OVERTAKING_GIVE_WAY:
            return 1.0  # Rules 14 and 15: alter to starboard
        d = pos[other] - pos[row]
        beta = wrap_to_pi(math.atan2(d[1], d[0]) - cog[row])  # bearing of the OS from the target's bow
        return -1.0 if beta > 0.0 else 1.0  # away from the ship being overtaken

    def _erratic(self, t: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
        er = self._idx["erratic"]
        change = t >= self.next_change
        if change.any():
            i = np.flatnonzero(change)
            k = i.size
            goal = self.erratic_goal
            goal[0, i] = wrap_to_pi(goal[0, i] + self._dchi[i] * self.rng.uniform(-1.0, 1.0, k))
            base_u = self.base_speed[er][i]
            goal[1, i] = np.clip(base_u + self._du[i] * self.rng.uniform(-1.0, 1.0, k), *self._u_lim[i].T)
            self.next_change[i] = t + self.rng.exponential(self._interval[i])
        cmd = self.erratic_cmd
        if dt > 0.0:
            step = self._rate_accel * dt
            delta = self.erratic_goal - cmd
            delta[0] = wrap_to_pi(delta[0])
            cmd += np.minimum(np.maximum(delta, -step), step)
            cmd[0] = wrap_to_pi(cmd[0])
        return cmd[0].copy(), cmd[1].copy()
