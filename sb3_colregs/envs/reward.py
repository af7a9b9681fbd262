"""Reward of the ColregsNav environments (Chen et al. 2025, Sec. 3.4.1).

``R = α·R_safety + β·R_compliance + γ·R_efficiency`` with α = 1.5, β = 1.0, γ = 0.3 (paper defaults).

Safety
    ``−C_coll`` on a collision with a vessel or land, and on leaving the area (a failed mission: without that
    penalty, driving off the chart would end a stream of negative rewards for free). Otherwise, for every target at
    risk (closing, TCPA > 0, inside the COLREGs range), ``−exp(1 − DCPA/D_safe)`` when ``0 ≤ DCPA ≤ D_safe`` and 0
    beyond, summed over targets. This is the paper's shape; note ``exp(1 − x)`` is bounded on [0, 1]: each target
    contributes a value in [−e, −1] inside D_safe (−e at DCPA 0), so the term is bounded by ``−M·e`` for M targets,
    and it jumps from −1 to 0 when DCPA crosses D_safe (we keep the paper's discontinuity: it marks the
    safe-distance boundary sharply).
Compliance (per target with a latched role; Δχ = own course change since the role was latched, positive to
starboard, ΔU/U = relative speed change)
    * head-on and crossing give-way (Rules 14, 15, 16): ``C_gw · clip(Δχ/Δχ_ref, −1, 1)`` — a starboard turn is
      rewarded, a port turn penalised;
    * overtaking give-way (Rules 13, 16): ``C_ot · min(1, |Δχ|/Δχ_ref)`` — any clear course change;
    * stand-on roles (Rule 17): ``−C_so · min(1, |Δχ|/Δχ_ref + |ΔU/U|/ΔU_ref)``; the penalty is waived once the
      give-way ship has clearly failed to act (range inside the stage-3 range and DCPA below D_safe: Rule 17(a)(ii));
    * 0 without risk. Δχ_ref = 30° is the Rule 8 "readily apparent" course change (``docs/reference/colregs.md``).
    * ``compliance="rules"`` (not the paper's; :mod:`sb3_colregs.envs.rule_reward`): the term above becomes the
      potential of a potential-based shaping, and every encounter is paid once with the COLREGs scorer's
      verdict and continuous score, the logic that evaluates the controller.
Efficiency
    goal progress ``(d(t−1) − d(t))/progress_scale`` − ``C_path·|CTE|/cte_scale`` − ``C_control·(|δ|/δ_max +
    |U'|/a_max)`` − ``C_energy·E/E_cruise`` + ``R_goal`` on arrival. The paper writes the control-effort term
    multiplied by the cross-track error, which makes the effort free on the path; we read it as a typo and
    penalise effort everywhere. The energy part (not in the paper's reward; 0 by default) charges the step's
    propulsion energy E (:mod:`sb3_colregs.world.energy`) in units of E_cruise, the energy of the same step at
    the scenario's cruise speed with the rudder amidships: sailing faster than cruise costs more per metre (the
    resistance grows with U²), so the agent can trade time for energy, which the paper claims it does.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import numpy as np

from sb3_colregs.colregs import Encounter
from sb3_colregs.units import wrap_to_pi

#: Values of :attr:`RewardConfig.compliance`.
COMPLIANCE_MODES: tuple[str, ...] = ("paper", "rules")


@dataclass(frozen=True)
class RewardConfig:
    """Weights and constants of the reward; every field is validated (finite, non-negative).

    :param alpha: weight of the safety term (paper: 1.5).
    :param beta: weight of the compliance term (paper: 1.0).
    :param gamma: weight of the efficiency term (paper: 0.3).
    :param c_collision: C_coll, penalty for a collision or grounding.
    :param d_safe: D_safe in m, the DCPA below which the safety penalty applies.
    :param c_give_way: C_gw, scale of the give-way course-change reward.
    :param c_overtake: C_ot, scale of the overtaking course-change reward.
    :param c_stand_on: C_so, scale of the stand-on deviation penalty.
    :param course_change_ref: Δχ_ref in rad (Rule 8: 30°).
    :param speed_change_ref: ΔU_ref as a fraction of the speed at latching (Rule 8: 0.5).
    :param stage3_range: range in m inside which a stand-on ship may act (small-craft stage 3: 1100 m).
    :param progress_scale: metres of goal progress per unit reward.
    :param c_path: C_path, penalty per ``cte_scale`` metres of cross-track error.
    :param cte_scale: metres of cross-track error per unit of path penalty.
    :param c_control: C_control, control-effort penalty.
    :param r_goal: terminal reward on reaching the goal.
    :param compliance: ``"paper"`` (the per-step term above) or ``"rules"`` (shaping + the scorer's verdict per
        encounter, :mod:`sb3_colregs.envs.rule_reward`).
    :param c_verdict: ``"rules"``: reward of a compliant encounter, penalty of a failed one.
    :param c_rule_score: ``"rules"``: weight of the continuous score's shortfall ``score − 1``.
    :param shaping_gamma: ``"rules"``: discount of the potential-based shaping (the agent's γ, 0.99), in (0, 1].
    :param verdict_delay: ``"rules"``: s after a release before the encounter is scored (the scorer's 10 s
        course filter).
    :param c_energy: C_energy, weight of the step's propulsion energy in units of the cruise-speed step energy.
    """

    alpha: float = 1.5
    beta: float = 1.0
    gamma: float = 0.3
    c_collision: float = 100.0
    d_safe: float = 200.0
    c_give_way: float = 0.5
    c_overtake: float = 0.5
    c_stand_on: float = 0.5
    course_change_ref: float = math.radians(30.0)
    speed_change_ref: float = 0.5
    stage3_range: float = 1100.0
    progress_scale: float = 10.0
    c_path: float = 0.1
    cte_scale: float = 100.0
    c_control: float = 0.05
    r_goal: float = 100.0
    compliance: str = "paper"
    c_verdict: float = 20.0
    c_rule_score: float = 20.0
    shaping_gamma: float = 0.99
    verdict_delay: float = 10.0
    c_energy: float = 0.0

    def __post_init__(self) -> None:
        if self.compliance not in COMPLIANCE_MODES:
            raise ValueError(f"RewardConfig.compliance must be one of {COMPLIANCE_MODES}, got {self.compliance!r}")
        positive = {"d_safe", "course_change_ref", "speed_change_ref", "progress_scale", "cte_scale", "stage3_range",
                    "shaping_gamma"}
        for f in fields(self):
            if f.name == "compliance":
                continue
            value = getattr(self, f.name)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"RewardConfig.{f.name} must be a finite number, got {value!r}")
            if f.name in positive and value <= 0:
                raise ValueError(f"RewardConfig.{f.name} must be > 0, got {value}")
            if value < 0:
                raise ValueError(f"RewardConfig.{f.name} must be >= 0, got {value}")
        if self.shaping_gamma > 1.0:
            raise ValueError(f"RewardConfig.shaping_gamma must be in (0, 1], got {self.shaping_gamma}")

    def to_dict(self) -> dict[str, float | str]:
        """Plain dict of all constants (for logs and Optuna studies)."""
        return asdict(self)


_GIVE_WAY_TURN = np.array([c in (Encounter.HEAD_ON, Encounter.CROSSING_GIVE_WAY) for c in range(6)])
_OVERTAKING = np.array([c == Encounter.OVERTAKING_GIVE_WAY for c in range(6)])
_STAND_ON = np.array([c in (Encounter.CROSSING_STAND_ON, Encounter.OVERTAKEN_STAND_ON) for c in range(6)])


def safety_term(cfg: RewardConfig, collided: bool, dcpa: np.ndarray, at_risk: np.ndarray) -> float:
    """Safety term R_safety (before the α weight).

    :param cfg: reward constants.
    :param collided: a collision with a vessel or land happened this step.
    :param dcpa: (M,) predicted DCPA per target in m.
    :param at_risk: (M,) bool, target closing (TCPA > 0) inside the COLREGs range.
    :return: the safety term.
    """
    if collided:
        return -cfg.c_collision
    if not at_risk.any():  # the usual case (no closing target inside the COLREGs range): skip the mask
        return 0.0
    inside = at_risk & (dcpa <= cfg.d_safe)
    if not inside.any():
        return 0.0
    return -float(np.exp(1.0 - dcpa[inside] / cfg.d_safe).sum())


class RoleReference:
    """The own ship's course and speed at the moment each target's role was latched.

    The compliance term measures Δχ and ΔU/U from these references, so the env keeps one per episode: a role
    that is latched anew (a change of role included) takes the own ship's course over ground and speed of that
    step; the reference speed is at least 0.1 m/s so that ΔU/U stays finite.

    :param n_targets: number of targets.
    """

    def __init__(self, n_targets: int) -> None:
        self.course = np.zeros(n_targets)
        self.speed = np.ones(n_targets)
        self._roles = [int(Encounter.NONE)] * n_targets

    def update(self, roles: np.ndarray, course: float, speed: float) -> None:
        """Latch the references of the targets whose role is new this step.

        :param roles: (M,) latched ``Encounter`` codes.
        :param course: own course over ground, rad.
        :param speed: own speed over ground, m/s.
        """
        # A list compare per step instead of four numpy calls: the roles change a few times an episode.
        now = roles.tolist()
        if now != self._roles:
            new = [i for i, (code, was) in enumerate(zip(now, self._roles)) if code != was and code != Encounter.NONE]
            if new:
                self.course[new] = course
                self.speed[new] = max(speed, 0.1)
            self._roles = now

    def changes(self, course: float, speed: float) -> tuple[np.ndarray, np.ndarray]:
        """(M,) course change (rad, + to starboard) and relative speed change since each reference."""
        course_change = wrap_to_pi(course - self.course) if self.course.size else self.course
        return course_change, (speed - self.speed) / np.maximum(self.speed, 0.1)


def compliance_term(
    cfg: RewardConfig,
    roles: np.ndarray,
    course_change: np.ndarray,
    speed_change: np.ndarray,
    dcpa: np.ndarray,
    ranges: np.ndarray,
) -> float:
    """Compliance term R_compliance (before the β weight).

    :param cfg: reward constants.
    :param roles: (M,) latched ``Encounter`` codes of the own ship towards each target.
    :param course_change: (M,) own course change since the role was latched, rad, positive to starboard.
    :param speed_change: (M,) own relative speed change since latching (ΔU/U).
    :param dcpa: (M,) predicted DCPA in m.
    :param ranges: (M,) current ranges in m.
    :return: the compliance term.
    """
    if not roles.any():
        return 0.0
    ref = cfg.course_change_ref
    turn = course_change / ref
    total = cfg.c_give_way * float(np.clip(turn[_GIVE_WAY_TURN[roles]], -1.0, 1.0).sum())
    total += cfg.c_overtake * float(np.minimum(1.0, np.abs(turn[_OVERTAKING[roles]])).sum())
    stand = _STAND_ON[roles] & ~((ranges < cfg.stage3_range) & (dcpa < cfg.d_safe))
    if stand.any():
        dev = np.abs(turn[stand]) + np.abs(speed_change[stand]) / cfg.speed_change_ref
        total -= cfg.c_stand_on * float(np.minimum(1.0, dev).sum())
    return total


# Below this many selected targets numpy's sum is a plain loop from 0.0 (pairwise summation starts at 8 terms), which
# compliance_from_references reproduces with floats; with more it calls compliance_term itself.
_SEQUENTIAL_SUM = 8
_GIVE_WAY_CODES = frozenset(np.flatnonzero(_GIVE_WAY_TURN).tolist())
_OVERTAKING_CODES = frozenset(np.flatnonzero(_OVERTAKING).tolist())
_STAND_ON_CODES = frozenset(np.flatnonzero(_STAND_ON).tolist())


def compliance_from_references(
    cfg: RewardConfig, roles: np.ndarray, reference: RoleReference, course: float, speed: float, dcpa: np.ndarray,
    ranges: np.ndarray,
) -> float:
    """``compliance_term(cfg, roles, *reference.changes(course, speed), dcpa, ranges)``, bit for bit, in floats.

    The env's hot path: a handful of targets, so a loop over Python floats instead of ~15 numpy calls (the same IEEE
    operations: Python's float ``%`` and ``np.remainder`` both take ``fmod`` and add the divisor on a sign
    mismatch; the sums run from 0.0 in target order as numpy's do below 8 terms).

    :param cfg: reward constants.
    :param roles: (M,) latched ``Encounter`` codes.
    :param reference: the course and speed references of the roles.
    :param course: own course over ground now, rad.
    :param speed: own speed over ground now, m/s.
    :param dcpa: (M,) DCPA, m.
    :param ranges: (M,) ranges, m.
    :return: the compliance term.
    """
    codes = roles.tolist()
    if not any(codes):
        return 0.0
    ref = cfg.course_change_ref
    give_way, overtaking, stand = [], [], []
    two_pi = 2.0 * math.pi
    courses, speeds = reference.course.tolist(), reference.speed.tolist()
    for code, c_ref, s_ref, d, r in zip(codes, courses, speeds, dcpa.tolist(), ranges.tolist()):
        if code in _GIVE_WAY_CODES:
            turn = (((course - c_ref) + math.pi) % two_pi - math.pi) / ref
            give_way.append(-1.0 if turn < -1.0 else (1.0 if turn > 1.0 else turn))
        elif code in _OVERTAKING_CODES:
            a = abs((((course - c_ref) + math.pi) % two_pi - math.pi) / ref)
            overtaking.append(1.0 if a > 1.0 else a)
        elif code in _STAND_ON_CODES and not (r < cfg.stage3_range and d < cfg.d_safe):
            turn = (((course - c_ref) + math.pi) % two_pi - math.pi) / ref
            ds = (speed - s_ref) / (0.1 if s_ref < 0.1 else s_ref)
            dev = abs(turn) + abs(ds) / cfg.speed_change_ref
            stand.append(1.0 if dev > 1.0 else dev)
    if max(len(give_way), len(overtaking), len(stand)) >= _SEQUENTIAL_SUM:
        return compliance_term(cfg, roles, *reference.changes(course, speed), dcpa, ranges)
    total = 0.0
    for v in give_way:
        total += v
    total = cfg.c_give_way * total
    acc = 0.0
    for v in overtaking:
        acc += v
    total += cfg.c_overtake * acc
    if stand:
        acc = 0.0
        for v in stand:
            acc += v
        total -= cfg.c_stand_on * acc
    return total


def efficiency_term(
    cfg: RewardConfig, progress_m: float, cte_m: float, rudder_frac: float, accel_frac: float, reached_goal: bool,
    energy_frac: float = 0.0,
) -> float:
    """Efficiency term R_efficiency (before the γ weight).

    :param cfg: reward constants.
    :param progress_m: d(t−1) − d(t), metres of progress towards the goal this step.
    :param cte_m: cross-track error from the global path in m.
    :param rudder_frac: |δ|/δ_max in [0, 1].
    :param accel_frac: |U'|/a_max in [0, 1].
    :param reached_goal: the goal was reached this step.
    :param energy_frac: E/E_cruise, the step's propulsion energy over that of a cruise-speed step (module docstring).
    :return: the efficiency term.
    """
    value = progress_m / cfg.progress_scale - cfg.c_path * abs(cte_m) / cfg.cte_scale
    value -= cfg.c_control * (abs(rudder_frac) + abs(accel_frac)) + cfg.c_energy * energy_frac
    if reached_goal:
        value += cfg.r_goal
    return value


def total_reward(cfg: RewardConfig, safety: float, compliance: float, efficiency: float) -> float:
    """``α·safety + β·compliance + γ·efficiency``."""
    return cfg.alpha * safety + cfg.beta * compliance + cfg.gamma * efficiency
