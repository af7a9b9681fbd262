"""Role-aware global–local coordination: what the latched COLREGs roles oblige a ship to do, step by step.

The role-agnostic coordination of the paper (Sec. 3.5; :class:`~sb3_colregs.navigation.risk.RiskMonitor`)
replans around predicted targets whatever the own ship's duty, and nothing constrains the side, size or return
of the detour: its return leg became both a failed Rule 8 manoeuvre and a failed Rule 17 stand-on (issue 11).
This module replaces it by *duties* per latched role, each turned into a :class:`~.manoeuvre.Manoeuvre`
(a course over ground held until the duty ends) after the mode-based COLREGs behaviours of MOOS-IvP
(Benjamin et al., ``BHV_AvdColregsV22``: give-way, stand-on, head-on and overtaking modes with a starboard
preference) and the protocol that scores them (Woerner et al. 2019, ``docs/reference/colregs.md``):

- **give-way** (head-on, crossing give-way, overtaking): at the latch, a starboard alteration of at least 30°
  (Rule 8(b), readily apparent; ``min_alteration`` = 35° by default, see there; Rule 16, early), measured from
  the starboard-most course of the last ``recent_window`` seconds, the smallest that passes the target at
  ``pass_distance``, port to port for a head-on ship (Rule 14), astern of a crossing ship (Rule 15), clear of the
  overtaken ship (Rule 13) and of every other ship (:func:`~.manoeuvre.choose_course`). The course is held until
  the target is past and clear (Rule 13(d)), then the ship returns to the route (below). An overtaking manoeuvre
  turns back, ``min_hold`` after its course was reached and as far as the straight-line CPA allows, towards the
  route's line-of-sight course but never towards the overtaken ship's track while she is ahead of the beam: a
  parallel leg, instead of a 35° leg held for the many minutes an overtaking takes. A held course is increased
  (again from the present course) when a target's predicted DCPA falls below ``hold_dcpa_factor`` × R_min_eff
  (it manoeuvred into us) or when the held leg comes to run onto land or out of the area;
- **stand-on** (crossing stand-on, being overtaken): keep the course over ground and speed of the latch
  (Rule 17(a)(i)) — no replan, no avoiding action, the route's own turns included — until the target is past
  its CPA; from stage 3 on, when the predicted DCPA is still below ``act_dcpa`` (Rule 17(a)(ii): the give-way
  ship is evidently not acting), a starboard alteration of at least 30° (never to port for a ship on the own
  port side, Rule 17(c)), held until past and clear; the same when the kept leg comes to run onto land or out
  of the area (Rule 2(b));
- **return**: when a manoeuvre is over the route is replanned from the ship (if she is more than ``rejoin_cte``
  off it) and she turns back towards its line-of-sight course only as far as the straight-line DCPA to every
  ship within the re-arm range r_colregs·(1 + latch_hysteresis) stays at d_risk or more (the classifier's risk
  gate: the return makes no new encounter, Rule 8(d)), waiting at most ``rejoin_wait``, and never to port while
  a ship crossing from port is before her CPA (Rule 17(c));
- **in extremis** (any target inside stage 4 with a predicted DCPA below R_min_eff, Rule 17(b)): the course,
  starboard first, with the largest worst DCPA over the targets inside the COLREGs range.

Conflicts (several ships at once; Rule 2(b)): the more pressing duty comes first. A new give-way duty starts
its manoeuvre at once unless a stand-on course is being kept for a ship whose CPA comes earlier; then it waits
until that ship is past her CPA (as the scorer's precedence rule has it, ``colregs.scoring``). The *end* of a
manoeuvre (the return to the route) waits until no stand-on course is being kept, so the return leg never
becomes a stand-on deviation.

A duty is *pressing* while the target's TCPA is at most ``max_duty_tcpa``: a give-way manoeuvre starts and a
stand-on course is kept only then. A latched ship whose CPA lies further ahead (a slow convergence, typically
after a manoeuvre for another ship) is left to the local controller's safety check until it becomes pressing,
instead of holding a course for tens of minutes.

Decisions use the true relative kinematics (``World.relative``), as the world's DCPA, roles and the
role-agnostic risk trigger do; the ship's radar and EKF are unchanged.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import replace
from typing import Any

import numpy as np

from sb3_colregs.colregs import ColregsConfig, Encounter
from sb3_colregs.navigation.manoeuvre import Manoeuvre, RoleAwareConfig, choose_course, cpa_of_courses
from sb3_colregs.units import wrap_to_pi

__all__ = ["RoleAwareCoordination"]

#: Lookup tables by Encounter code: give-way roles (head-on counts) and stand-on roles.
_GIVE_WAY = np.zeros(len(Encounter), dtype=bool)
_GIVE_WAY[[Encounter.HEAD_ON, Encounter.CROSSING_GIVE_WAY, Encounter.OVERTAKING_GIVE_WAY]] = True
_STAND_ON = np.zeros(len(Encounter), dtype=bool)
_STAND_ON[[Encounter.CROSSING_STAND_ON, Encounter.OVERTAKEN_STAND_ON]] = True
# Stand-on phases of a target.
_NONE, _KEEP, _ACT, _DONE = 0, 1, 2, 3
#: s a held course is kept before it may be increased again (the ship needs time to take it up).
_RECHOOSE_TIME = 10.0
#: rad: the ship has taken up a manoeuvre's course when hers is this close to it.
_REACHED = math.radians(2.0)


class RoleAwareCoordination:
    """Duties per latched role and the resulting :class:`~.manoeuvre.Manoeuvre` (module docstring).

    :param config: settings.
    :param colregs: the world's thresholds (stage ranges, R_min, clear factor).
    :param own_length: the ship's length, m.
    :param ts_length: (m,) lengths of the other vessels, m.
    :param chart: the world's chart (land and area of the leg checks).
    :param cruise_speed: the ship's planned speed, m/s (the speed of the predicted own legs).
    """

    def __init__(self, config: RoleAwareConfig, colregs: ColregsConfig, own_length: float, ts_length: np.ndarray,
                 chart: Any, cruise_speed: float) -> None:
        self.config = config
        self.cruise_speed = float(cruise_speed)
        self.colregs = colregs
        self.chart = chart
        self.own_length = float(own_length)
        lengths = np.asarray(ts_length, dtype=np.float64).reshape(-1)
        self.n = lengths.size
        r_min = np.asarray(colregs.effective_distances(own_length, lengths)[2], dtype=np.float64).reshape(-1)
        r_min = np.broadcast_to(r_min, (self.n,)).copy()
        clear = colregs.clear_factor * r_min
        self.r_min = r_min
        self.pass_distance = clear if config.pass_distance is None else np.full(self.n, float(config.pass_distance))
        self.clear_range = clear if config.clear_range is None else np.full(self.n, float(config.clear_range))
        self.act_dcpa = r_min if config.act_dcpa is None else np.full(self.n, float(config.act_dcpa))
        self.roles = np.zeros(self.n, dtype=np.int8)
        self.give_way = np.zeros(self.n, dtype=bool)
        #: (m,) bool, give-way duties latched but waiting for a more pressing stand-on duty (module docstring).
        self.waiting = np.zeros(self.n, dtype=bool)
        self.stand_on = np.zeros(self.n, dtype=np.int8)
        self._pressing = np.ones(self.n, dtype=bool)  # TCPA within max_duty_tcpa
        self._history: deque[tuple[float, float]] = deque()  # (time, course over ground) of the recent window
        self.manoeuvre: Manoeuvre | None = None
        self._reached: float | None = None  # time the ship's course first came within 2° of the manoeuvre's
        #: True on the update at which the return to the route began (the stack then replans from the ship).
        self.rejoining = False
        #: Log of (time, kind or "route", alteration in rad) of every change of the manoeuvre.
        self.log: list[tuple[float, str, float]] = []

    # ------------------------------------------------------------------ queries
    @property
    def keeping(self) -> np.ndarray:
        """(m,) bool, the targets for which a stand-on course is being kept now (Rule 17(a)(i))."""
        return (self.stand_on == _KEEP) & self._pressing

    @property
    def acting(self) -> np.ndarray:
        """(m,) bool, the stand-on targets the ship is acting for (Rule 17(a)(ii))."""
        return self.stand_on == _ACT

    # ------------------------------------------------------------------ step
    def update(self, t: float, own_pos: np.ndarray, own_course: float, own_speed: float, rel: Any,
               roles: np.ndarray, route_course: float) -> Manoeuvre | None:
        """Advance one decision step.

        :param t: simulation time, s.
        :param own_pos: (2,) the ship's position, m.
        :param own_course: its course over ground, rad.
        :param own_speed: its speed over ground, m/s (the candidate legs use the cruise speed, at least this).
        :param rel: the other vessels (``World.relative(ship)``: position, velocity, ranges, dcpa, tcpa).
        :param roles: (m,) their latched codes.
        :param route_course: the route's line-of-sight course, rad (the overtaking relaxation turns towards it).
        :return: the active manoeuvre, or None to follow the route.
        """
        cfg, cc = self.config, self.colregs
        roles = np.asarray(roles, dtype=np.int8)
        rng, dcpa, tcpa = rel.ranges, rel.dcpa, rel.tcpa
        self._history.append((float(t), float(own_course)))
        while self._history and self._history[0][0] < t - cfg.recent_window:
            self._history.popleft()
        new = (roles != 0) & (self.roles == 0)
        new_gw = new & _GIVE_WAY[roles]
        new_so = new & _STAND_ON[roles]
        past_clear = ((tcpa <= 0.0) & (rng > self.clear_range)) | (roles == 0)
        # Stand-on duties: keep → (17(a)(ii)) act → done; keep ends at the CPA.
        so = self.stand_on
        so[new_so] = _KEEP
        so[(roles == 0) & (so != _NONE)] = _NONE
        keep = so == _KEEP
        so[keep & (tcpa <= 0.0)] = _DONE
        self._pressing = tcpa <= cfg.max_duty_tcpa
        new_act = self.keeping & (rng < cc.stage3_range) & (dcpa < self.act_dcpa)
        so[new_act] = _ACT
        so[(so == _ACT) & past_clear] = _DONE
        # Give-way duties: from the latch (or the end of the wait) until past and clear. One whose CPA comes after
        # that of a ship being stood on for waits until she is past her CPA: the more pressing duty first.
        self.waiting = (self.waiting | new_gw) & ~past_clear
        kept = self.keeping
        t_kept = float(tcpa[kept].min()) if kept.any() else math.inf
        new_gw = self.waiting & self._pressing & (tcpa <= t_kept)
        self.waiting &= ~new_gw
        self.give_way = (self.give_way & ~past_clear) | new_gw
        self.roles = roles.copy()
        duty = self.give_way | (so == _ACT)
        near = (rng < cc.r_colregs) & (tcpa > 0.0)
        extremis = near & (rng < cc.stage4_range) & (dcpa < self.r_min)
        m = self.manoeuvre
        self.rejoining = False
        own_speed = max(float(own_speed), self.cruise_speed)
        args = (t, own_pos, own_course, own_speed, rel, near)
        if extremis.any():
            if m is None or m.kind != "in_extremis" or self._min_dcpa(m.course, own_pos, own_speed, rel,
                                                                        extremis) < self.r_min[extremis].min():
                self._set(self._extremis(*args, extremis, roles))
        elif new_gw.any() or new_act.any():
            # Measured from the starboard-most course of the last ``recent_window`` seconds (a turn under way at the
            # latch must not eat into the readily apparent alteration), and never less starboard than a
            # manoeuvre still under way: that is the one the earlier latches need.
            lo = cfg.min_alteration + max(0.0, float(np.max(wrap_to_pi(self._recent_courses() - own_course))))
            if m is not None and m.avoiding:
                lo = max(lo, float(wrap_to_pi(m.course - own_course)))
            self._set(self._avoid(*args, duty, roles, lo))
        elif duty.any() and m is not None and m.avoiding:
            self._maintain(m, *args, duty, roles, route_course)
        elif self.keeping.any():
            if m is None or m.kind == "rejoin":
                # Keep the present course and speed (at the latch: the course over ground of the latch).
                self._set(self._manoeuvre("stand_on", own_course, 1.0, self.keeping, roles, t, own_course))
            elif m.kind != "stand_on" or m.targets != tuple(int(j) for j in np.flatnonzero(self.keeping)):
                # A finished manoeuvre: its course is kept, the return waits (module docstring).
                self._set(self._manoeuvre("stand_on", m.course, 1.0, self.keeping, roles, t, own_course))
            elif t - m.started >= _RECHOOSE_TIME and not self._land_ok(own_pos, np.array([m.course]))[0]:
                # The kept leg runs onto land or out of the area: the stand-on ship must act (Rule 2(b)), to
                # starboard first, as under Rule 17(a)(ii).
                so[self.keeping] = _ACT
                self._set(self._avoid(*args, self.give_way | (so == _ACT), roles, cfg.min_alteration))
        elif m is not None:
            if m.kind != "rejoin":
                self.rejoining = True
                m = self._manoeuvre("rejoin", m.course, 1.0, np.zeros(self.n, dtype=bool), roles, t, own_course)
                self._set(m)
            self._rejoin(m, t, own_pos, own_speed, rel, route_course)
        return self.manoeuvre

    # ------------------------------------------------------------------ internals
    def _set(self, m: Manoeuvre | None) -> None:
        old = self.manoeuvre
        if m is None or old is None or m.course != old.course:
            self._reached = None
        if m != old:
            t = m.started if m is not None else (old.started if old is not None else 0.0)
            self.log.append((t, "route" if m is None else m.kind, 0.0 if m is None else m.alteration))
        self.manoeuvre = m

    def _manoeuvre(self, kind: str, course: float, factor: float, mask: np.ndarray, roles: np.ndarray, t: float,
                   reference: float) -> Manoeuvre:
        ids = tuple(int(j) for j in np.flatnonzero(mask))
        return Manoeuvre(kind=kind, course=float(wrap_to_pi(course)), speed_factor=float(factor), targets=ids,
                         roles=tuple(int(roles[j]) for j in ids), started=float(t), reference_course=float(reference))

    def _recent_courses(self) -> np.ndarray:
        return np.array([c for _, c in self._history])

    def _alterations(self, lo: float, hi: float) -> np.ndarray:
        step = self.config.alteration_step
        n = max(1, math.floor((hi - lo) / step + 1e-9) + 1)
        return lo + step * np.arange(n)

    def _land_ok(self, own_pos: np.ndarray, courses: np.ndarray) -> np.ndarray:
        """(k,) whether the first ``land_check_distance`` m on each course stay clear of land and inside the area."""
        cfg = self.config
        s = np.linspace(0.0, cfg.land_check_distance, 21)[1:]
        pts = own_pos + s[None, :, None] * np.stack([np.cos(courses), np.sin(courses)], axis=-1)[:, None, :]
        flat = pts.reshape(-1, 2)
        ok = np.asarray(self.chart.in_area(flat), dtype=bool).reshape(pts.shape[:2]).all(axis=1)
        if self.chart.islands:
            d = self.chart.distance_to_land(flat).reshape(pts.shape[:2]).min(axis=1)
            ok &= d >= 0.5 * self.own_length + cfg.land_margin
        return ok

    def _min_dcpa(self, course: float, own_pos: np.ndarray, speed: float, rel: Any, mask: np.ndarray) -> float:
        dcpa, *_ = cpa_of_courses(own_pos, np.array([speed]), np.array([course]), rel.position[mask],
                                  rel.velocity[mask])
        return float(dcpa.min())

    def _search(self, own_pos: np.ndarray, own_speed: float, reference: float, alterations: np.ndarray, rel: Any,
                duty: np.ndarray, roles: np.ndarray, near: np.ndarray, allowed: np.ndarray | None = None
                ) -> tuple[float, float, bool]:
        cfg = self.config
        courses = wrap_to_pi(reference + alterations)
        land = self._land_ok(own_pos, courses)
        if allowed is not None:
            land &= allowed
        return choose_course(
            own_pos=own_pos, speed=own_speed, reference=reference, alterations=alterations,
            speed_factors=(1.0, cfg.reduced_speed), ts_pos=rel.position, ts_vel=rel.velocity, duty=duty,
            roles=roles, others=near, pass_distance=self.pass_distance, safe_distance=self.r_min,
            side_margin=cfg.side_margin, land_ok=land,
        )

    def _avoid(self, t: float, own_pos: np.ndarray, own_course: float, own_speed: float, rel: Any, near: np.ndarray,
               duty: np.ndarray, roles: np.ndarray, min_alteration: float) -> Manoeuvre:
        """A starboard alteration of at least ``min_alteration`` from the present course for the duty targets."""
        cfg = self.config
        acting_only = not (duty & self.give_way).any()
        hi = cfg.max_stand_on_alteration if acting_only else cfg.max_alteration
        course, factor, _ = self._search(own_pos, own_speed, own_course, self._alterations(min_alteration, hi), rel,
                                         duty, roles, near)
        kind = "stand_on_action" if acting_only else "give_way"
        return self._manoeuvre(kind, course, factor, duty, roles, t, own_course)

    def _maintain(self, m: Manoeuvre, t: float, own_pos: np.ndarray, own_course: float, own_speed: float, rel: Any,
                  near: np.ndarray, duty: np.ndarray, roles: np.ndarray, route_course: float) -> None:
        """Hold the manoeuvre's course; increase it when a duty target closes in, relax it for an overtaking."""
        cfg = self.config
        speed = own_speed
        if t - m.started >= _RECHOOSE_TIME and not self._land_ok(own_pos, np.array([m.course]))[0]:
            # The held leg now runs onto land or out of the area: a further alteration (to starboard first).
            self._set(self._avoid(t, own_pos, own_course, own_speed, rel, near, duty, roles,
                                  2.0 * cfg.alteration_step))
            return
        closing = duty & (rel.tcpa > 0.0)
        if closing.any() and t - m.started >= _RECHOOSE_TIME:
            dcpa, *_ = cpa_of_courses(own_pos, np.array([speed * m.speed_factor]), np.array([m.course]),
                                      rel.position, rel.velocity)
            if (dcpa[0][closing] < cfg.hold_dcpa_factor * self.r_min[closing]).any():
                self._set(self._avoid(t, own_pos, own_course, own_speed, rel, near, duty, roles,
                                      2.0 * cfg.alteration_step))
                return
        if self._reached is None and abs(float(wrap_to_pi(own_course - m.course))) < _REACHED:
            self._reached = t
        held = self._reached is not None and t - self._reached >= cfg.min_hold
        overtaking = duty & (roles == Encounter.OVERTAKING_GIVE_WAY)
        if held and overtaking.any() and not (duty & ~overtaking).any() and not self.keeping.any():
            # Relax towards the route's course: the candidate nearest to it that still passes clear.
            gap = float(wrap_to_pi(route_course - m.course))
            if abs(gap) >= cfg.alteration_step:
                steps = np.arange(0.0, abs(gap) + 1e-9, cfg.alteration_step)
                alterations = math.copysign(1.0, gap) * (abs(gap) - steps)  # from the route course back to m
                # Never towards an overtaken ship's track while she is ahead of the beam: a parallel leg at most.
                courses = wrap_to_pi(m.course + alterations)
                allowed = np.ones(courses.shape, dtype=bool)
                for j in np.flatnonzero(overtaking & (rel.tcpa > 0.0)):
                    ts_course = math.atan2(float(rel.velocity[j, 1]), float(rel.velocity[j, 0]))
                    d = own_pos - rel.position[j]
                    side = math.copysign(1.0, float(wrap_to_pi(math.atan2(d[1], d[0]) - ts_course)))
                    allowed &= side * wrap_to_pi(courses - ts_course) >= -1e-9
                course, _, ok = self._search(own_pos, speed, m.course, alterations, rel, duty, roles, near, allowed)
                if ok and abs(float(wrap_to_pi(course - m.course))) >= cfg.alteration_step - 1e-9:
                    self._set(self._manoeuvre("give_way", course, m.speed_factor, duty, roles, t, m.reference_course))
                    return
        ids = tuple(int(j) for j in np.flatnonzero(duty))
        if ids != m.targets:
            kind = "give_way" if (duty & self.give_way).any() else "stand_on_action"
            self._set(Manoeuvre(kind=kind, course=m.course, speed_factor=m.speed_factor, targets=ids,
                                roles=tuple(int(roles[j]) for j in ids), started=m.started,
                                reference_course=m.reference_course))

    def _rejoin(self, m: Manoeuvre, t: float, own_pos: np.ndarray, own_speed: float, rel: Any,
                route_course: float) -> None:
        """Return towards the route's course, as far as no new close-quarters situation arises (Rule 8(d))."""
        cfg, cc = self.config, self.colregs
        gap = float(wrap_to_pi(route_course - m.course))
        port_crosser = ((self.roles == Encounter.CROSSING_STAND_ON) & (rel.tcpa > 0.0)).any()
        if gap < -cfg.alteration_step and port_crosser:
            # Rule 17(c): no turn to port for a ship crossing from port before her CPA; the wait restarts.
            if t > m.started:
                self._set(replace(m, started=t))
            return
        if abs(gap) < cfg.alteration_step or t - m.started >= cfg.rejoin_wait:
            self._set(None)
            return
        steps = np.arange(0.0, abs(gap) + 1e-9, cfg.alteration_step)
        alterations = math.copysign(1.0, gap) * (abs(gap) - steps)  # from the route's course back to the held one
        others = (rel.ranges < cc.r_colregs * (1.0 + cc.latch_hysteresis)) & (rel.tcpa > 0.0)
        courses = wrap_to_pi(m.course + alterations)
        course, _, ok = choose_course(
            own_pos=own_pos, speed=own_speed, reference=m.course, alterations=alterations, speed_factors=(1.0,),
            ts_pos=rel.position, ts_vel=rel.velocity, duty=np.zeros(self.n, dtype=bool), roles=self.roles,
            others=others, pass_distance=self.pass_distance, safe_distance=np.full(self.n, cc.d_risk),
            side_margin=cfg.side_margin, land_ok=self._land_ok(own_pos, courses),
        )
        if ok and abs(float(wrap_to_pi(course - route_course))) < 1e-9:
            self._set(None)
        elif ok and abs(float(wrap_to_pi(course - m.course))) >= cfg.alteration_step - 1e-9:
            self._set(Manoeuvre(kind="rejoin", course=course, speed_factor=1.0, targets=(), roles=(),
                                started=m.started, reference_course=m.reference_course))

    def _extremis(self, t: float, own_pos: np.ndarray, own_course: float, own_speed: float, rel: Any,
                  near: np.ndarray, extremis: np.ndarray, roles: np.ndarray) -> Manoeuvre:
        """Rule 17(b): the course with the largest worst DCPA, starboard alterations first (Rule 17(c))."""
        step = self.config.alteration_step
        stbd = self._alterations(0.0, math.pi)
        port = -self._alterations(step, math.pi - step)
        port_crosser = (extremis & (roles == Encounter.CROSSING_STAND_ON)).any()
        best_c, best_d = own_course, -math.inf
        for alterations in (stbd,) if port_crosser else (stbd, port):
            courses = wrap_to_pi(own_course + alterations)
            dcpa, *_ = cpa_of_courses(own_pos, np.full(courses.shape, own_speed), courses, rel.position[near],
                                      rel.velocity[near])
            worst = dcpa.min(axis=1) if dcpa.size else np.full(courses.shape, math.inf)
            land = self._land_ok(own_pos, courses)
            worst = np.where(land, worst, -1.0)
            k = int(np.argmax(worst))
            if worst[k] > best_d + 1.0:  # port only when clearly better
                best_c, best_d = float(courses[k]), float(worst[k])
            if best_d >= self.r_min[extremis].max():
                break
        return self._manoeuvre("in_extremis", best_c, 1.0, extremis, roles, t, own_course)
