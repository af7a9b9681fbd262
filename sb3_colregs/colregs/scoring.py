"""Per-encounter COLREGs compliance scoring of a recorded episode.

After Woerner, "Quantifying protocol evaluation for autonomous collision avoidance" (Autonomous
Robots 2019), with the thresholds of the NTNU re-implementation (``docs/reference/colregs.md``). Every
quantity is computed from the :class:`~sb3_colregs.colregs.trajectory.Trajectory` (vessel 0 = own ship,
course and speed over ground).

Encounters. Each target is run through the same latch as the env (:func:`latch_intervals`, the
offline twin of :class:`RoleTracker`): a role is latched when :func:`classify` first gives one after
the target enters r_colregs (usually at detection; later if the risk gate only opens later), and it
holds until the target is past and clear. A target yields at most one scored encounter per entry
into the detection range (it must leave r_colregs·(1 + latch_hysteresis) to produce another one).

Per encounter, with the role latched at sample ``start`` (reference own course χ0 and speed U0 taken
there) and the realised CPA at the sample of minimum true range within the latch:

- **safety**: fail if realised CPA < R_min_eff (domain violation; ``collision`` if < R_col_eff).
  Score 1 above R_min_eff, 1 − 0.4 (R_min − r)/(R_min − R_nm) down to R_nm, then
  0.6 − 0.6 (R_nm − r)/(R_nm − R_col) down to R_col, 0 below (effective distances, size margin).
- **manoeuvre** (own course/speed from ``start`` to the CPA): it starts at the first sample where
  |χ − χ0| > detect_course or |U − U0| > detect_speed; it is *readily apparent* if max |χ − χ0| ≥
  rule8_course_change (30°) or the speed fell by ≥ rule8_speed_reduction (50 %) of U0.
  Deadline: the time the range reaches stage 3. For an encounter latched already inside stage 3 the
  deadline is stage 4, and inside stage 4 the CPA (a late-detected encounter can only be judged on
  what was still possible); if the range never reaches stage 3 the deadline is the CPA.
- Give-way roles (head-on counts as give-way for both ships):

  - "8" (Rule 8, all give-way roles): a readily apparent manoeuvre started before the deadline;
  - "16" (Rule 16, crossing and overtaking give-way): early action, i.e. a detectable manoeuvre
    started before the deadline (the "substantial" part is Rule 8);
  - "14" (head-on): max starboard alteration ≥ head_on_starboard_min (+10°), no port alteration
    beyond head_on_port_max (−10°), and a port-to-port passing (target on the own port side, β at CPA
    in (180°, 360°), from the own heading);
  - "15" (crossing give-way): fail if α at CPA ∈ (−25°, 165°), i.e. the own ship crossed ahead of
    the stand-on ship (α from the target heading);
  - "13" (overtaking give-way): fail if |α at CPA| < 45°, i.e. passed ahead of the overtaken ship.
- Stand-on roles, "17": course within stand_on_course_tol (2°) and speed within stand_on_speed_tol
  (0.2 m/s) of the reference from ``start`` until stage 4 (Rule 17(b) in extremis; until the CPA if
  stage 4 is never reached). Rule 17(a)(ii) exemption: when the predicted DCPA stayed below R_min_eff
  from ``start`` until stage 3 (the give-way ship visibly did not act), the stand-on ship may act from
  stage 3 on, so the check ends there. Rule 17(c), crossing only: fail on any port alteration beyond
  detect_course between ``start`` and the CPA (no turn to port for a ship on the own port side).
  Rule 8 is not scored for stand-on roles.

Continuous scores in [0, 1]: ``safety_score`` (above); ``rule8_score`` (give-way roles) =
magnitude × timing, magnitude = min(1, max(max|Δχ|/30°, ΔU/(0.5 U0))), timing 1 if started before
the deadline, else the range at the start mapped linearly from stage 3 (1) to stage 4 (0), 0 with no
manoeuvre; ``rule_score``: head-on min(1, max starboard/10°)·[no port beyond −10°]·[port-to-port],
crossing/overtaking give-way 1/0 for Rule 15/13, stand-on
(1 − excess course deviation ramp from the 2° tolerance to 30°) × (same for speed, from 0.2 m/s to
50 % of U0) × [no port turn, crossing]; ``score`` = mean of the available scores.

Compliance rate = compliant encounters / encounters with a role. With no encounter it is ``None``
(as are the mean score and the per-rule rates), and ``n_encounters`` is 0.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from sb3_colregs.colregs.encounters import ColregsConfig, Encounter, _classify_core
from sb3_colregs.colregs.geometry import contact_angle, cpa, relative_bearing
from sb3_colregs.colregs.tracker import latch_intervals
from sb3_colregs.colregs.trajectory import Trajectory
from sb3_colregs.units import wrap_to_pi

__all__ = ["RULES", "EncounterResult", "EpisodeCompliance", "safety_score", "score_episode"]

#: Rule keys in reporting order.
RULES: tuple[str, ...] = ("8", "13", "14", "15", "16", "17", "safety")
_APPLICABLE: dict[Encounter, tuple[str, ...]] = {
    Encounter.HEAD_ON: ("8", "14", "safety"),
    Encounter.CROSSING_GIVE_WAY: ("8", "15", "16", "safety"),
    Encounter.OVERTAKING_GIVE_WAY: ("8", "13", "16", "safety"),
    Encounter.CROSSING_STAND_ON: ("17", "safety"),
    Encounter.OVERTAKEN_STAND_ON: ("17", "safety"),
}


def safety_score(r: float, r_col: float, r_nm: float, r_min: float) -> float:
    """Woerner's piecewise-linear safety score of a realised CPA ``r`` (``docs/reference/colregs.md``).

    :param r: realised CPA (minimum true range), m.
    :param r_col: collision radius (effective), m.
    :param r_nm: near-miss radius (effective), m.
    :param r_min: safety-domain radius (effective), m.
    :return: 1 above R_min, 0.6 at R_nm, 0 at and below R_col, linear in between.
    """
    if r >= r_min:
        return 1.0
    if r >= r_nm:
        return 1.0 - 0.4 * (r_min - r) / (r_min - r_nm)
    if r > r_col:
        return 0.6 - 0.6 * (r_nm - r) / (r_nm - r_col)
    return 0.0


@dataclass
class EncounterResult:
    """Compliance of the own ship in one encounter. Angles in rad, distances m, times s."""

    target: int
    role: Encounter
    compliant: bool
    failed_rules: tuple[str, ...]
    applicable_rules: tuple[str, ...]
    t_start: float
    t_end: float
    complete: bool
    cpa_range: float
    t_cpa: float
    min_dcpa: float
    collision: bool
    r_col_eff: float
    r_nm_eff: float
    r_min_eff: float
    t_stage2: float | None
    t_stage3: float | None
    t_stage4: float | None
    deadline: float
    maneuver_start: float | None
    max_course_change: float
    max_starboard: float
    max_port: float
    max_speed_reduction: float
    beta_at_cpa: float
    alpha_at_cpa: float
    stand_on_exempt: bool
    safety_score: float
    rule8_score: float | None
    rule_score: float
    score: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-able dict (role as its name, tuples as lists)."""
        d = asdict(self)
        d["role"] = self.role.name
        d["failed_rules"] = list(self.failed_rules)
        d["applicable_rules"] = list(self.applicable_rules)
        return d


@dataclass
class EpisodeCompliance:
    """Compliance summary of one episode.

    :param encounters: one :class:`EncounterResult` per scored encounter, in order of start time.
    :param n_encounters: number of encounters with a role.
    :param n_compliant: number of compliant encounters.
    :param compliance_rate: n_compliant / n_encounters, or None without encounters.
    :param rule_pass_rates: per rule key, passes / encounters where the rule applies (rules that never
        applied are absent).
    :param mean_score: mean continuous score, or None without encounters.
    :param n_collisions: encounters whose realised CPA was below R_col_eff.
    """

    encounters: list[EncounterResult] = field(default_factory=list)
    n_encounters: int = 0
    n_compliant: int = 0
    compliance_rate: float | None = None
    rule_pass_rates: dict[str, float] = field(default_factory=dict)
    mean_score: float | None = None
    n_collisions: int = 0

    @classmethod
    def from_encounters(cls, encounters: list[EncounterResult]) -> EpisodeCompliance:
        """Aggregate encounter results (also usable to pool several episodes).

        :param encounters: the encounter results.
        :return: the summary.
        """
        n = len(encounters)
        if n == 0:
            return cls()
        n_ok = sum(e.compliant for e in encounters)
        rates: dict[str, float] = {}
        for rule in RULES:
            app = [e for e in encounters if rule in e.applicable_rules]
            if app:
                rates[rule] = sum(rule not in e.failed_rules for e in app) / len(app)
        return cls(
            encounters=list(encounters),
            n_encounters=n,
            n_compliant=n_ok,
            compliance_rate=n_ok / n,
            rule_pass_rates=rates,
            mean_score=float(np.mean([e.score for e in encounters])),
            n_collisions=sum(e.collision for e in encounters),
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-able dict."""
        return {
            "n_encounters": self.n_encounters,
            "n_compliant": self.n_compliant,
            "compliance_rate": self.compliance_rate,
            "rule_pass_rates": dict(self.rule_pass_rates),
            "mean_score": self.mean_score,
            "n_collisions": self.n_collisions,
            "encounters": [e.to_dict() for e in self.encounters],
        }


def _first(mask: np.ndarray) -> int | None:
    idx = np.flatnonzero(mask)
    return int(idx[0]) if idx.size else None


def _ramp_keep(excess: float, tol: float, full: float) -> float:
    """1 within the tolerance, falling linearly to 0 at ``full``."""
    if full <= tol:
        return 1.0 if excess <= tol else 0.0
    return float(1.0 - np.clip((excess - tol) / (full - tol), 0.0, 1.0))


def score_episode(traj: Trajectory, config: ColregsConfig | None = None) -> EpisodeCompliance:
    """Score every encounter of the own ship (vessel 0) in a recorded episode.

    :param traj: the episode (course and speed over ground are used for roles and manoeuvres, headings
        for the passing side at CPA).
    :param config: thresholds; default :class:`ColregsConfig` (small craft).
    :return: the per-encounter results and the episode summary (see the module docstring).
    """
    cfg = config or ColregsConfig()
    if traj.n_vessels < 2 or traj.n_steps == 0:
        return EpisodeCompliance()
    pos, course, speed = traj.position, traj.course, traj.speed
    codes, pv, rng = _classify_core(
        pos[:, 0], course[:, 0], speed[:, 0], pos[:, 1:], course[:, 1:], speed[:, 1:], cfg
    )
    vel = traj.ground_velocity
    dcpa, _ = cpa(pos[:, 1:] - pos[:, :1], vel[:, 1:] - vel[:, :1])
    r_rearm = cfg.r_colregs * (1.0 + cfg.latch_hysteresis)
    results: list[EncounterResult] = []
    for k in range(traj.n_vessels - 1):
        r_col, r_nm, r_min = (float(x) for x in cfg.effective_distances(traj.length[0], traj.length[k + 1]))
        r_exit = cfg.clear_factor * r_min
        for start, stop, role in latch_intervals(codes[:, k], pv[:, k] >= 0.0, rng[:, k], r_exit, r_rearm):
            results.append(
                _score_one(traj, cfg, k + 1, Encounter(role), start, stop, rng[:, k], pv[:, k], dcpa[:, k],
                           (r_col, r_nm, r_min))
            )
    results.sort(key=lambda e: (e.t_start, e.target))
    return EpisodeCompliance.from_encounters(results)


def _score_one(
    traj: Trajectory,
    cfg: ColregsConfig,
    j: int,
    role: Encounter,
    start: int,
    stop: int,
    rng: np.ndarray,
    pv: np.ndarray,
    dcpa: np.ndarray,
    radii: tuple[float, float, float],
) -> EncounterResult:
    r_col, r_nm, r_min = radii
    time = traj.time
    i_cpa = start + int(np.argmin(rng[start:stop]))
    cpa_range = float(rng[i_cpa])

    def stage(r_stage: float) -> int | None:
        i = _first(rng[start:stop] < r_stage)
        return None if i is None else start + i

    i2, i3, i4 = stage(cfg.stage2_range), stage(cfg.stage3_range), stage(cfg.stage4_range)
    # Deadline for the start of a give-way manoeuvre (see the module docstring).
    if i3 is not None and i3 > start:
        i_dead = i3
    elif i4 is not None and i4 > start:
        i_dead = i4
    else:
        i_dead = i_cpa
    # Own manoeuvre relative to the course/speed at the latch, up to the CPA.
    seg = slice(start, i_cpa + 1)
    chi0, u0 = traj.course[start, 0], traj.speed[start, 0]
    dev = wrap_to_pi(traj.course[seg, 0] - chi0)
    du = traj.speed[seg, 0] - u0
    i_man = _first((np.abs(dev) > cfg.detect_course) | (np.abs(du) > cfg.detect_speed))
    i_man = None if i_man is None else start + i_man
    max_dev = float(np.max(np.abs(dev)))
    max_stbd = float(max(0.0, np.max(dev)))
    max_port = float(max(0.0, -np.min(dev)))
    red = float(max(0.0, -np.min(du)) / u0) if u0 > 0.0 else 0.0
    apparent = max_dev >= cfg.rule8_course_change or red >= cfg.rule8_speed_reduction
    # With the CPA as deadline (stage 3 never reached, or latched in extremis) any manoeuvre counts.
    early = i_man is not None and (i_man < i_dead or i_dead == i_cpa)
    own_p, ts_p = traj.position[i_cpa, 0], traj.position[i_cpa, j]
    beta = float(wrap_to_pi(relative_bearing(own_p, traj.heading[i_cpa, 0], ts_p)))
    alpha = float(wrap_to_pi(contact_angle(own_p, ts_p, traj.heading[i_cpa, j])))

    failed: set[str] = set()
    if cpa_range < r_min:
        failed.add("safety")
    rule8: float | None = None
    exempt = False
    if role in (Encounter.HEAD_ON, Encounter.CROSSING_GIVE_WAY, Encounter.OVERTAKING_GIVE_WAY):
        if not (apparent and early):
            failed.add("8")
        magnitude = min(1.0, max(max_dev / cfg.rule8_course_change, red / cfg.rule8_speed_reduction))
        if i_man is None:
            timing = 0.0
        elif early:
            timing = 1.0
        else:
            timing = float(np.clip((rng[i_man] - cfg.stage4_range) / (cfg.stage3_range - cfg.stage4_range), 0, 1))
        rule8 = magnitude * timing
        if role == Encounter.HEAD_ON:
            stbd_ok = max_stbd >= cfg.head_on_starboard_min
            port_ok = max_port <= cfg.head_on_port_max
            port_to_port = beta < 0.0  # target on the own port side at CPA
            if not (stbd_ok and port_ok and port_to_port):
                failed.add("14")
            rule_score = min(1.0, max_stbd / cfg.head_on_starboard_min) * float(port_ok and port_to_port)
        else:
            if not early:
                failed.add("16")
            if role == Encounter.CROSSING_GIVE_WAY:
                ok = not (cfg.crossing_fail_alpha_min < alpha < cfg.crossing_fail_alpha_max)
                key = "15"
            else:
                ok = abs(alpha) >= cfg.overtaking_fail_alpha
                key = "13"
            if not ok:
                failed.add(key)
            rule_score = float(ok)
    else:  # stand-on: Rule 17
        i_keep = i4 if i4 is not None else i_cpa
        if i3 is not None and float(np.max(dcpa[start:i3 + 1])) < r_min:
            exempt = True  # Rule 17(a)(ii): the give-way ship did not act by stage 3
            i_keep = min(i_keep, i3)
        keep = slice(start, i_keep + 1)
        dev_k = float(np.max(np.abs(wrap_to_pi(traj.course[keep, 0] - chi0))))
        du_k = float(np.max(np.abs(traj.speed[keep, 0] - u0)))
        port_turn = role == Encounter.CROSSING_STAND_ON and max_port > cfg.detect_course
        if dev_k > cfg.stand_on_course_tol or du_k > cfg.stand_on_speed_tol or port_turn:
            failed.add("17")
        rule_score = (
            _ramp_keep(dev_k, cfg.stand_on_course_tol, cfg.rule8_course_change)
            * _ramp_keep(du_k, cfg.stand_on_speed_tol, cfg.rule8_speed_reduction * u0)
            * float(not port_turn)
        )
    s_safe = safety_score(cpa_range, r_col, r_nm, r_min)
    parts = [s_safe, rule_score] + ([] if rule8 is None else [rule8])

    def t(i: int | None) -> float | None:
        return None if i is None else float(time[i])

    return EncounterResult(
        target=j,
        role=role,
        compliant=not failed,
        failed_rules=tuple(r for r in RULES if r in failed),
        applicable_rules=_APPLICABLE[role],
        t_start=float(time[start]),
        t_end=float(time[stop - 1]) if stop == traj.n_steps else float(time[stop]),
        complete=stop < traj.n_steps or bool(pv[stop - 1] >= 0.0),
        cpa_range=cpa_range,
        t_cpa=float(time[i_cpa]),
        min_dcpa=float(np.min(dcpa[start:i_cpa + 1])),
        collision=cpa_range < r_col,
        r_col_eff=r_col,
        r_nm_eff=r_nm,
        r_min_eff=r_min,
        t_stage2=t(i2),
        t_stage3=t(i3),
        t_stage4=t(i4),
        deadline=float(time[i_dead]),
        maneuver_start=t(i_man),
        max_course_change=max_dev,
        max_starboard=max_stbd,
        max_port=max_port,
        max_speed_reduction=red,
        beta_at_cpa=beta,
        alpha_at_cpa=alpha,
        stand_on_exempt=exempt,
        safety_score=s_safe,
        rule8_score=rule8,
        rule_score=float(rule_score),
        score=float(np.mean(parts)),
    )
