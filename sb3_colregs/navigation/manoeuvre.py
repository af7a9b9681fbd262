"""COLREGs manoeuvres of the role-aware coordination: the :class:`Manoeuvre` record, its settings and the course search.

A manoeuvre is a course over ground to hold (and a speed factor), chosen once when a duty begins and kept until
it ends, so that the own ship's track is a few straight legs whose course changes are readily apparent (Rule 8(b))
instead of a detour that bends continuously. :func:`choose_course` searches the candidate courses in order of
preference (the smallest starboard alteration first) and returns the first one whose straight-line predictions
(own ship on the candidate course at its present speed, every target at its present ground velocity, as in the
CPA of ``docs/reference/colregs.md``) satisfy every requirement:

- the *duty* targets (the ones the manoeuvre is for) pass at ``pass_distance`` or more, on the side the rules
  want: head-on port to port (target on the own port side at the CPA, Rule 14(a)); crossing give-way astern of
  the stand-on ship (contact angle α at the CPA outside the scorer's fail window (−25°, 165°), widened by
  ``side_margin``, Rule 15); overtaking not ahead of the overtaken ship (|α| ≥ 45° + margin, Rule 13);
- every other target within the COLREGs range passes at the safe distance R_min_eff or more (the manoeuvre for
  one ship must not create a close-quarters situation with another, Rule 8(d));
- the first ``land_check_distance`` metres of the leg stay ``land_margin`` clear of land and inside the area.

When no candidate satisfies them all, the one with the largest worst-case margin is returned (least bad).
The candidates at reduced speed come after all the full-speed ones: Rule 8(e) allows slackening speed, but a
course alteration is what the other ship sees first (Rule 8(b)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sb3_colregs.colregs import Encounter
from sb3_colregs.units import check_nonnegative, check_positive, wrap_to_pi

__all__ = ["AVOIDING_KINDS", "MANOEUVRE_KINDS", "Manoeuvre", "RoleAwareConfig", "choose_course", "cpa_of_courses"]

#: Kinds of :class:`Manoeuvre`, in the order of their precedence.
MANOEUVRE_KINDS: tuple[str, ...] = ("in_extremis", "stand_on_action", "give_way", "stand_on", "rejoin")
#: The kinds that are avoiding actions (the others keep a course: stand on, or return to the route).
AVOIDING_KINDS: tuple[str, ...] = ("in_extremis", "stand_on_action", "give_way")


@dataclass(frozen=True)
class Manoeuvre:
    """The active COLREGs manoeuvre of a ship (``NavigationStack.manoeuvre``); None there means "follow the route".

    :param kind: ``"stand_on"`` (keep course and speed, Rule 17(a)(i): not an avoiding action),
        ``"give_way"`` (Rules 8, 13–16), ``"stand_on_action"`` (Rule 17(a)(ii): the give-way ship is evidently
        not acting), ``"in_extremis"`` (Rule 17(b): the best action to avoid collision) or ``"rejoin"`` (the
        return towards the route after a manoeuvre, held where turning further would make a new close-quarters
        situation, Rule 8(d)).
    :param course: course over ground to hold, rad (clockwise from north).
    :param speed_factor: speed to hold as a fraction of the cruise speed.
    :param targets: the other vessels it is for (indices into ``World.relative(ship).rows``).
    :param roles: their latched :class:`~sb3_colregs.colregs.Encounter` codes, in the same order.
    :param started: simulation time at which it began, s.
    :param reference_course: own course over ground when it began, rad.
    """

    kind: str
    course: float
    speed_factor: float
    targets: tuple[int, ...]
    roles: tuple[int, ...]
    started: float
    reference_course: float

    def __post_init__(self) -> None:
        if self.kind not in MANOEUVRE_KINDS:
            raise ValueError(f"Manoeuvre.kind must be one of {MANOEUVRE_KINDS}, got {self.kind!r}")

    @property
    def avoiding(self) -> bool:
        """Whether it is an avoiding action (:data:`AVOIDING_KINDS`)."""
        return self.kind in AVOIDING_KINDS

    @property
    def alteration(self) -> float:
        """Course alteration from the reference course, rad (+ = starboard)."""
        return float(wrap_to_pi(self.course - self.reference_course))


@dataclass(frozen=True)
class RoleAwareConfig:
    """Settings of the role-aware coordination (angles in rad, distances m, times s).

    Distances given as None are derived per target pair from the world's ``ColregsConfig`` (small-craft or
    ship-scale set alike), so that the manoeuvres scale with the scorer's thresholds.

    :param min_alteration: smallest alteration of a give-way or stand-on-action manoeuvre: 35°, the "readily
        apparent" 30° of Rule 8(b) in Woerner 2019 / NTNU (``ColregsConfig.rule8_course_change``) plus 5°: the
        scorer measures the change on a 10 s centred average of the course over ground, whose value at the latch
        already holds the first seconds of the turn (about 3° for the Viknes 830).
    :param max_alteration: largest starboard alteration searched for a give-way manoeuvre.
    :param recent_window: the alteration of a new manoeuvre is measured from the starboard-most course over ground
        of the last this many seconds, s (10 s: the scorer's course filter window, so a turn under way at the
        latch does not eat into it).
    :param max_stand_on_alteration: largest starboard alteration searched for a stand-on action (a ship
        crossing from port is best escaped by turning with it, which can take more than 90°).
    :param alteration_step: spacing of the candidate alterations.
    :param reduced_speed: speed factor of the second set of candidates (Rule 8(e)).
    :param pass_distance: CPA the duty targets must keep, m; None: clear_factor × R_min_eff (200 m for two
        Viknes 830 with the small-craft set), the range at which the role tracker releases a passed target.
    :param clear_range: a duty ends when its target is past (TCPA ≤ 0) and beyond this range, m; None: the same
        clear_factor × R_min_eff ("past and clear", Rule 13(d), as ``RoleTracker`` releases roles).
    :param act_dcpa: Rule 17(a)(ii): a stand-on ship acts from stage 3 on when the predicted DCPA is still below
        this, m; None: R_min_eff (the scorer's exemption test, ``docs/reference/colregs.md``).
    :param hold_dcpa_factor: a held give-way course is increased when a duty target's predicted DCPA falls
        below this × R_min_eff (the target manoeuvred).
    :param max_duty_tcpa: a latched role gives a duty only while the target's TCPA is at most this, s (15 min:
        three times the time two Viknes 830 at 5 m/s closing head-on need from the 2.5 km detection range to their
        CPA; a CPA further ahead is a slow convergence, no pressing risk of collision, Rule 7).
    :param min_hold: s an overtaking manoeuvre's course is held, once reached, before it may be relaxed (so that
        the alteration is readily apparent, not a blip).
    :param side_margin: margin on the passing-side windows (contact angle / relative bearing at the CPA).
    :param land_check_distance: length of the leg checked for land and the area boundary, m.
    :param land_margin: clearance from land the checked leg must keep beyond half the ship's length, m.
    :param rejoin_cte: when the return to the route begins, the route is replanned from the ship if she is farther
        than this from it, m.
    :param rejoin_wait: the return towards the route's course waits at most this long for the other ships to
        leave it clear, s.
    :param los_lookahead: line-of-sight distance along the route of the nominal course (the course the
        overtaking relaxation turns back towards), m.
    """

    min_alteration: float = math.radians(35.0)
    max_alteration: float = math.radians(90.0)
    max_stand_on_alteration: float = math.radians(120.0)
    recent_window: float = 10.0
    alteration_step: float = math.radians(5.0)
    reduced_speed: float = 0.5
    pass_distance: float | None = None
    clear_range: float | None = None
    act_dcpa: float | None = None
    hold_dcpa_factor: float = 1.2
    max_duty_tcpa: float = 900.0
    min_hold: float = 60.0
    side_margin: float = math.radians(10.0)
    land_check_distance: float = 1000.0
    land_margin: float = 50.0
    rejoin_cte: float = 50.0
    rejoin_wait: float = 180.0
    los_lookahead: float = 300.0

    def __post_init__(self) -> None:
        for name in ("min_alteration", "max_alteration", "max_stand_on_alteration", "alteration_step",
                     "reduced_speed", "hold_dcpa_factor", "max_duty_tcpa", "min_hold", "land_check_distance",
                     "los_lookahead", "rejoin_wait", "recent_window"):
            check_positive(f"RoleAwareConfig.{name}", getattr(self, name))
        for name in ("side_margin", "land_margin", "rejoin_cte"):
            check_nonnegative(f"RoleAwareConfig.{name}", getattr(self, name))
        for name in ("pass_distance", "clear_range", "act_dcpa"):
            if getattr(self, name) is not None:
                check_positive(f"RoleAwareConfig.{name}", getattr(self, name))
        if not self.min_alteration <= self.max_alteration <= math.pi:
            raise ValueError("RoleAwareConfig: need min_alteration <= max_alteration <= π")
        if not self.min_alteration <= self.max_stand_on_alteration <= math.pi:
            raise ValueError("RoleAwareConfig: need min_alteration <= max_stand_on_alteration <= π")
        if self.reduced_speed > 1.0:
            raise ValueError(f"RoleAwareConfig.reduced_speed must be <= 1, got {self.reduced_speed!r}")


def cpa_of_courses(
    own_pos: np.ndarray, speed: np.ndarray, courses: np.ndarray, ts_pos: np.ndarray, ts_vel: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """CPA of every target for every candidate own velocity (straight lines; ``docs/reference/colregs.md``).

    :param own_pos: (2,) own position, m.
    :param speed: (k,) own speeds over ground of the candidates, m/s.
    :param courses: (k,) own courses over ground of the candidates, rad.
    :param ts_pos: (m, 2) target positions, m.
    :param ts_vel: (m, 2) target ground velocities, m/s.
    :return: ``(dcpa, tcpa, own_at_cpa, ts_at_cpa)``: (k, m) m and s (TCPA clipped at 0: a past CPA is now),
        (k, m, 2) positions at the CPA.
    """
    v_own = np.stack([speed * np.cos(courses), speed * np.sin(courses)], axis=-1)  # (k, 2)
    p = (ts_pos - own_pos)[None]  # (1, m, 2)
    w = ts_vel[None] - v_own[:, None]  # (k, m, 2)
    w2 = np.einsum("kmi,kmi->km", w, w)
    moving = w2 > 1e-12
    tcpa = np.where(moving, -np.einsum("kmi,kmi->km", np.broadcast_to(p, w.shape), w) / np.where(moving, w2, 1.0),
                    0.0)
    tcpa = np.maximum(tcpa, 0.0)
    rel = p + tcpa[..., None] * w
    dcpa = np.hypot(rel[..., 0], rel[..., 1])
    own_at = own_pos + tcpa[..., None] * v_own[:, None]
    ts_at = ts_pos[None] + tcpa[..., None] * ts_vel[None]
    return dcpa, tcpa, own_at, ts_at


def _side_ok(role: int, courses: np.ndarray, ts_course: float, own_at: np.ndarray, ts_at: np.ndarray,
             margin: float) -> np.ndarray:
    """(k,) whether the passing at the CPA is on the side the rules want for ``role`` (module docstring)."""
    d = ts_at - own_at  # own → target at the CPA
    if role == Encounter.HEAD_ON:
        beta = wrap_to_pi(np.arctan2(d[:, 1], d[:, 0]) - courses)  # target bearing from the own course
        return (beta < -margin) & (beta > -math.pi + margin)
    if role in (Encounter.CROSSING_GIVE_WAY, Encounter.OVERTAKING_GIVE_WAY):
        alpha = wrap_to_pi(np.arctan2(-d[:, 1], -d[:, 0]) - ts_course)  # own bearing from the target's bow
        if role == Encounter.CROSSING_GIVE_WAY:
            lo, hi = math.radians(-25.0) - margin, math.radians(165.0) + margin
            return ~((alpha > lo) & (alpha < hi))
        return np.abs(alpha) >= math.radians(45.0) + margin
    return np.ones(courses.shape, dtype=bool)


def choose_course(
    *,
    own_pos: np.ndarray,
    speed: float,
    reference: float,
    alterations: np.ndarray,
    speed_factors: tuple[float, ...],
    ts_pos: np.ndarray,
    ts_vel: np.ndarray,
    duty: np.ndarray,
    roles: np.ndarray,
    others: np.ndarray,
    pass_distance: np.ndarray,
    safe_distance: np.ndarray,
    side_margin: float,
    land_ok: np.ndarray | None = None,
) -> tuple[float, float, bool]:
    """The first candidate course (and speed factor) that meets the requirements of the module docstring.

    :param own_pos: (2,) own position, m.
    :param speed: own speed over ground, m/s (scaled by each speed factor).
    :param reference: course the alterations are measured from, rad.
    :param alterations: (a,) candidate alterations in order of preference, rad (+ = starboard).
    :param speed_factors: speed factors in order of preference.
    :param ts_pos: (m, 2) target positions, m.
    :param ts_vel: (m, 2) target ground velocities, m/s.
    :param duty: (m,) bool, the targets the manoeuvre is for.
    :param roles: (m,) their latched codes (the passing side of the duty targets).
    :param others: (m,) bool, the other targets that must keep the safe distance.
    :param pass_distance: (m,) CPA the duty targets must keep, m.
    :param safe_distance: (m,) CPA the other targets must keep, m.
    :param max_duty_tcpa: a latched role gives a duty only while the target's TCPA is at most this, s (15 min:
        three times the time two Viknes 830 at 5 m/s closing head-on need from the 2.5 km detection range to their
        CPA; a CPA further ahead is a slow convergence, no pressing risk of collision, Rule 7).
    :param min_hold: s an overtaking manoeuvre's course is held, once reached, before it may be relaxed (so that
        the alteration is readily apparent, not a blip).
    :param side_margin: margin of the passing-side windows, rad.
    :param land_ok: (a,) bool, the alterations whose leg is clear of land and inside the area (None: all).
    :return: ``(course, speed_factor, feasible)``; ``feasible`` is False for the least-bad fallback.
    """
    courses = wrap_to_pi(reference + np.asarray(alterations, dtype=np.float64))
    land = np.ones(courses.shape, dtype=bool) if land_ok is None else np.asarray(land_ok, dtype=bool)
    ts_course = np.arctan2(ts_vel[:, 1], ts_vel[:, 0])
    best: tuple[float, float, float] = (-math.inf, float(courses[0]), speed_factors[0])
    for factor in speed_factors:
        dcpa, _, own_at, ts_at = cpa_of_courses(own_pos, np.full(courses.shape, speed * factor), courses, ts_pos,
                                                ts_vel)
        # Margin of each requirement (>= 0 when met); the fallback maximises the worst one.
        margin = np.where(land, 0.0, -1e6)
        for j in np.flatnonzero(duty):
            side = _side_ok(int(roles[j]), courses, float(ts_course[j]), own_at[:, j], ts_at[:, j], side_margin)
            margin = np.minimum(margin, np.where(side, dcpa[:, j] - pass_distance[j], -1e3 + dcpa[:, j]))
        for j in np.flatnonzero(others & ~duty):
            margin = np.minimum(margin, dcpa[:, j] - safe_distance[j])
        ok = np.flatnonzero(margin >= 0.0)
        if ok.size:
            return float(courses[ok[0]]), float(factor), True
        k = int(np.argmax(margin))
        if margin[k] > best[0]:
            best = (float(margin[k]), float(courses[k]), float(factor))
    return best[1], best[2], False
