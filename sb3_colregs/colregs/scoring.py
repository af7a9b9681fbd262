"""Per-encounter COLREGs compliance scoring of a recorded episode: a binary verdict and continuous scores.

After Woerner, "Quantifying protocol evaluation for autonomous collision avoidance" (Autonomous
Robots 2019), with the thresholds of the NTNU re-implementations (AutoVerification, Hagen et al. 2022;
``docs/reference/colregs.md``, "Compliance scoring"). Every quantity is computed from the
:class:`~sb3_colregs.colregs.trajectory.Trajectory` (vessel 0 = own ship, course and speed over ground).

Encounters. Each target is run through the same latch as the env (:func:`latch_intervals`, the
offline twin of :class:`RoleTracker`): a role is latched when :func:`classify` first gives one after
the target enters r_colregs (usually at detection; later if the risk gate only opens later), and it
holds until the target is past and clear. A target yields at most one scored encounter per entry
into the detection range (it must leave r_colregs·(1 + latch_hysteresis) to produce another one).
Near-reciprocal targets that no clear case claims are HEAD_ON by Rule 14(c) (``theta_ho_doubt``).

Filtered own motion. Before anything is measured the own course (unwrapped) and speed over ground are
smoothed by a centred moving average of width W = ``course_filter_window`` (10 s ≈ one yaw period of the
Viknes 830; the window shrinks symmetrically at the ends of the record). Yaw wobble of a ship that holds
her course therefore does not count as a course change, while a held alteration keeps its full size.
Below, χ and U are these filtered values. Being centred, the average dates a give-way manoeuvre up to
W/2 early (1.35 s for a 3°/s turn against the 2° detection threshold). The stand-on checks, for the same
reason, do not judge the samples within W/2 before a point from which the ship may act (stage 3 under
17(a)(ii), stage 4, the CPA, the start of another target's give-way window) or within W/2 after such a
window: there the centred window would carry the permitted action into the judged course.

Per encounter, with the role latched at sample ``start`` (reference own course χ0 and speed U0 taken
there) and the realised CPA at the sample of minimum true range within the latch:

- **safety**: fail if realised CPA < R_min_eff (domain violation; ``collision`` if < R_col_eff).
- **manoeuvre** (own course/speed from ``start`` to the CPA): it starts at the first sample where
  |χ − χ0| > detect_course (2°) or |U − U0| > detect_speed (0.2 m/s); it is *readily apparent* if
  max |χ − χ0| ≥ rule8_course_change (30°) or the speed fell by ≥ rule8_speed_reduction (50 %) of U0.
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

Precedence of concurrent encounters (Rule 2(b): a departure from the rules where it is necessary to avoid
immediate danger; here, the give-way duty is the one that keeps ships apart). A give-way manoeuvre for target A
is under way from its start (the first detectable change after A's latch, as for A's Rule 8/16 checks) until A
is past and clear (its release; Rule 8(d): the action is checked until the other ship is finally past and
clear). It suspends the stand-on duty towards another target B when A's predicted CPA was not later than B's
(TCPA_A ≤ TCPA_B) at the moment both duties first coexisted during the manoeuvre (the later of its start and
B's latch): the more pressing or equally pressing give-way duty
comes first, while a manoeuvre for a give-way target whose CPA lies beyond B's was not needed yet and
counts against B. The samples of such windows are left out of B's Rule-17 checks (keep course and speed,
and 17(c)). Outside the windows B's checks run as above, on runs of samples each referenced to the course
and speed at its first judged sample: the first run to χ0/U0 at B's latch, a run after a window to the
course and speed the ship has when A is cleared (from then on she must keep *that* course; a later return
to her route is a new alteration). The targets whose windows applied are listed in ``overridden_by``. B's
safety check is never suspended, and give-way checks are not affected by other encounters.

Continuous scores in [0, 1], one per applicable rule (``rule_scores``; sources in
``docs/reference/colregs.md``, "Continuous scores"):

- ``safety`` [Woerner; Hagen ``score_safety``, γ_nm = 0.4, γ_col = 0.6]: 1 for r ≥ R_min,
  1 − 0.4 (R_min − r)/(R_min − R_nm) down to R_nm, 0.6 − 0.6 (R_nm − r)/(R_nm − R_col) down to R_col,
  0 below (effective distances).
- ``8`` = magnitude × timing. Magnitude = min(1, max(max|Δχ|/30°, ΔU_red/(0.5 U0))): linear from no
  change to the readily-apparent 30° / 50 % [Woerner; Hagen ``delta_chi_apparent``,
  ``delta_speed_reduction_apparent``]. Timing: 1 if the manoeuvre started before the deadline, else the
  range at its start mapped linearly from stage 3 (1) to stage 4 (0); 0 without a manoeuvre.
- ``16`` = the timing factor alone (early action).
- ``14`` = min(1, max starboard / 10°) · [no port beyond −10°] · [port-to-port].
- ``15``, ``13``: 1 or 0 (the ahead-passing test).
- ``17`` = (1 − ramp(dev, 2°, 30°)) · (1 − ramp(ΔU, 0.2 m/s, 0.5 U0)) · [no 17(c) port turn], with
  ramp(x, a, b) = clip((x − a)/(b − a), 0, 1): Woerner's Alg. 16 course penalty (Hagen
  ``penalty_course_change``: zero below Δχ_md = 2°, linear to Δχ_app = 30°); dev and ΔU the largest
  filtered course and speed deviations of the Rule-17 runs above.

``score`` = mean of the encounter's rule scores. The binary verdict fails a rule exactly where its check
above fails; for safety and 17 that is where the continuous score first drops below 1.

Episode: compliance rate = compliant encounters / encounters with a role; compliance score
(``mean_score``) = mean ``score`` over the encounters; per rule the pass rate, the mean continuous score
and the failure count. With no encounter the rate and the scores are ``None`` and ``n_encounters`` is 0.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from sb3_colregs.colregs.encounters import ColregsConfig, Encounter, _classify_core, is_give_way
from sb3_colregs.colregs.geometry import contact_angle, cpa, relative_bearing
from sb3_colregs.colregs.tracker import latch_intervals
from sb3_colregs.colregs.trajectory import Trajectory
from sb3_colregs.units import wrap_to_pi

__all__ = ["RULES", "EncounterResult", "EpisodeCompliance", "centred_mean", "safety_score", "score_episode"]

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


def centred_mean(time: np.ndarray, x: np.ndarray, window: float) -> np.ndarray:
    """Centred moving average of a sampled signal over a time window (the continuous boxcar).

    The signal is taken as piecewise linear between the samples and averaged over [t − h, t + h] with
    h = min(window/2, t − t_0, t_end − t): the window shrinks symmetrically at the ends of the record, so
    a straight ramp passes unchanged (no lag, no end bias). With uniform sampling and window/2 a multiple
    of the step this is the trapezoid-weighted average [½, 1, …, 1, ½]; over exactly one period it cancels
    a sinusoid.

    :param time: (T,) strictly increasing sample times, s.
    :param x: (T,) samples (an angle must be unwrapped first).
    :param window: width W of the window, s; 0 returns a copy of ``x``.
    :return: (T,) the filtered samples.
    """
    x = np.asarray(x, dtype=np.float64)
    t = np.asarray(time, dtype=np.float64)
    if window <= 0.0 or t.size < 2:
        return x.copy()
    dt = np.diff(t)
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (x[1:] + x[:-1]) * dt)])
    slope = np.diff(x) / dt

    def integral(tau: np.ndarray) -> np.ndarray:
        # ∫_{t0}^{tau} of the piecewise-linear interpolant.
        i = np.clip(np.searchsorted(t, tau, side="right") - 1, 0, t.size - 2)
        u = tau - t[i]
        return cum[i] + x[i] * u + 0.5 * slope[i] * u * u

    h = np.minimum(0.5 * window, np.minimum(t - t[0], t[-1] - t))
    out = x.copy()
    inner = h > 0.0
    if inner.any():
        tk, hk = t[inner], h[inner]
        out[inner] = (integral(tk + hk) - integral(tk - hk)) / (2.0 * hk)
    return out


@dataclass
class EncounterResult:
    """Compliance of the own ship in one encounter. Angles in rad, distances m, times s.

    Course and speed quantities are measured on the filtered own motion (module docstring). Fields
    added after ``score``: ``rule_scores`` (continuous score per applicable rule), ``head_on_doubt``
    (HEAD_ON by the Rule 14(c) band, not the clear one, at the latch), ``overridden_by`` (targets whose
    give-way windows suspended parts of this stand-on encounter's Rule-17 checks), ``stand_on_course_dev``
    and ``stand_on_speed_dev`` (largest filtered deviations the Rule-17 check saw; 0 for give-way roles).
    """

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
    rule_scores: dict[str, float] = field(default_factory=dict)
    head_on_doubt: bool = False
    overridden_by: tuple[int, ...] = ()
    stand_on_course_dev: float = 0.0
    stand_on_speed_dev: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        """JSON-able dict (role as its name, tuples as lists)."""
        d = asdict(self)
        d["role"] = self.role.name
        d["failed_rules"] = list(self.failed_rules)
        d["applicable_rules"] = list(self.applicable_rules)
        d["overridden_by"] = list(self.overridden_by)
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
    :param mean_score: the compliance score, mean continuous ``score`` over the encounters, or None
        without encounters.
    :param n_collisions: encounters whose realised CPA was below R_col_eff.
    :param rule_failures: per rule key of :data:`RULES` (all present), the number of encounters failing it.
    :param rule_mean_scores: per rule key, mean continuous rule score over the encounters where it applies
        (rules that never applied are absent).
    """

    encounters: list[EncounterResult] = field(default_factory=list)
    n_encounters: int = 0
    n_compliant: int = 0
    compliance_rate: float | None = None
    rule_pass_rates: dict[str, float] = field(default_factory=dict)
    mean_score: float | None = None
    n_collisions: int = 0
    rule_failures: dict[str, int] = field(default_factory=lambda: dict.fromkeys(RULES, 0))
    rule_mean_scores: dict[str, float] = field(default_factory=dict)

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
        means: dict[str, float] = {}
        for rule in RULES:
            app = [e for e in encounters if rule in e.applicable_rules]
            if app:
                rates[rule] = sum(rule not in e.failed_rules for e in app) / len(app)
                means[rule] = float(np.mean([e.rule_scores[rule] for e in app]))
        return cls(
            encounters=list(encounters),
            n_encounters=n,
            n_compliant=n_ok,
            compliance_rate=n_ok / n,
            rule_pass_rates=rates,
            mean_score=float(np.mean([e.score for e in encounters])),
            n_collisions=sum(e.collision for e in encounters),
            rule_failures={rule: sum(rule in e.failed_rules for e in encounters) for rule in RULES},
            rule_mean_scores=means,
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
            "rule_failures": dict(self.rule_failures),
            "rule_mean_scores": dict(self.rule_mean_scores),
        }


def _first(mask: np.ndarray) -> int | None:
    idx = np.flatnonzero(mask)
    return int(idx[0]) if idx.size else None


def _ramp_keep(excess: float, tol: float, full: float) -> float:
    """1 within the tolerance, falling linearly to 0 at ``full``."""
    if full <= tol:
        return 1.0 if excess <= tol else 0.0
    return float(1.0 - np.clip((excess - tol) / (full - tol), 0.0, 1.0))


@dataclass(frozen=True)
class _OwnMotion:
    """Filtered own course (unwrapped, rad) and speed (m/s) over ground, one value per sample."""

    course: np.ndarray
    speed: np.ndarray


def _own_motion(traj: Trajectory, cfg: ColregsConfig) -> _OwnMotion:
    chi = np.unwrap(traj.course[:, 0])
    return _OwnMotion(centred_mean(traj.time, chi, cfg.course_filter_window),
                      centred_mean(traj.time, traj.speed[:, 0], cfg.course_filter_window))


def _judged_runs(
    time: np.ndarray, lo: int, hi: int, windows: list[tuple[int, int, int]], half: float
) -> list[np.ndarray]:
    """Sample indices of lo ≤ i ≤ hi that a stand-on check judges, as runs outside the give-way windows.

    A run is a maximal stretch of samples not covered by any window (target, start, stop). Where the ship
    is free to act at the other side of a run boundary (a window, or the end ``hi`` of the checked
    interval) the samples within ``half`` = W/2 of that boundary are not judged: their centred filter
    window reaches across it and would carry the permitted action into the judged course. The start
    ``lo`` (the latch) is not such a boundary.

    :return: one index array per run (runs left empty by the margins are dropped).
    """
    if hi < lo:
        return []
    free = np.ones(hi - lo + 1, dtype=bool)
    for _, a, b in windows:
        a0, b0 = max(a, lo), min(b, hi + 1)
        if b0 > a0:
            free[a0 - lo:b0 - lo] = False
    edges = np.flatnonzero(np.diff(np.concatenate([[False], free, [False]]).astype(np.int8)))
    out: list[np.ndarray] = []
    for a, b in zip(edges[::2] + lo, edges[1::2] + lo):
        t_from = time[a] + half if a > lo else -np.inf
        t_to = (time[b] if b <= hi else time[hi]) - half
        idx = np.arange(a, b)
        idx = idx[(time[idx] >= t_from) & (time[idx] <= t_to)]
        if idx.size:
            out.append(idx)
    return out


def _run_deviation(motion: _OwnMotion, runs: list[np.ndarray]) -> tuple[float, float, float]:
    """Largest |course deviation|, port deviation (≥ 0) and |speed deviation| over runs, each run referenced
    to its first judged sample."""
    dev = port = dspeed = 0.0
    for idx in runs:
        d = wrap_to_pi(motion.course[idx] - motion.course[idx[0]])
        dev = max(dev, float(np.max(np.abs(d))))
        port = max(port, float(-np.min(d)))
        dspeed = max(dspeed, float(np.max(np.abs(motion.speed[idx] - motion.speed[idx[0]]))))
    return dev, port, dspeed


def _maneuver_start(motion: _OwnMotion, cfg: ColregsConfig, start: int, i_cpa: int) -> int | None:
    """First sample in [start, i_cpa] where the filtered course or speed has left its value at ``start`` by more
    than the minimum detectable change (detect_course, detect_speed), or None."""
    seg = slice(start, i_cpa + 1)
    dev = wrap_to_pi(motion.course[seg] - motion.course[start])
    du = motion.speed[seg] - motion.speed[start]
    i = _first((np.abs(dev) > cfg.detect_course) | (np.abs(du) > cfg.detect_speed))
    return None if i is None else start + i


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
    dcpa, tcpa = cpa(pos[:, 1:] - pos[:, :1], vel[:, 1:] - vel[:, :1])
    r_rearm = cfg.r_colregs * (1.0 + cfg.latch_hysteresis)
    motion = _own_motion(traj, cfg)
    latched: list[tuple[int, int, int, Encounter, tuple[float, float, float]]] = []
    for k in range(traj.n_vessels - 1):
        radii = tuple(float(x) for x in cfg.effective_distances(traj.length[0], traj.length[k + 1]))
        r_exit = cfg.clear_factor * radii[2]
        for start, stop, role in latch_intervals(codes[:, k], pv[:, k] >= 0.0, rng[:, k], r_exit, r_rearm):
            latched.append((k, start, stop, Encounter(role), radii))  # type: ignore[arg-type]
    # Give-way windows (target, manoeuvre start, release) for the precedence rule (module docstring).
    give_way: list[tuple[int, int, int]] = []
    for k, start, stop, role, _ in latched:
        if is_give_way(role):
            i_man = _maneuver_start(motion, cfg, start, start + int(np.argmin(rng[start:stop, k])))
            if i_man is not None:
                give_way.append((k + 1, i_man, stop))

    def precedence(k: int, role: Encounter, start: int) -> list[tuple[int, int, int]]:
        # The windows that suspend a stand-on duty towards target k + 1 latched at `start`: another target's
        # give-way manoeuvre whose predicted CPA was not later than this target's when both duties first
        # coexisted during it (the later of the manoeuvre's start and this latch).
        if is_give_way(role):
            return []
        out = []
        for w in give_way:
            i_c = max(w[1], start)
            if w[0] != k + 1 and i_c < w[2] and tcpa[i_c, w[0] - 1] <= tcpa[i_c, k]:
                out.append(w)
        return out

    results = [
        _score_one(traj, cfg, motion, k + 1, role, start, stop, rng[:, k], pv[:, k], dcpa[:, k], radii,
                   precedence(k, role, start))
        for k, start, stop, role, radii in latched
    ]
    results.sort(key=lambda e: (e.t_start, e.target))
    return EpisodeCompliance.from_encounters(results)


def _score_one(
    traj: Trajectory,
    cfg: ColregsConfig,
    motion: _OwnMotion,
    j: int,
    role: Encounter,
    start: int,
    stop: int,
    rng: np.ndarray,
    pv: np.ndarray,
    dcpa: np.ndarray,
    radii: tuple[float, float, float],
    windows: list[tuple[int, int, int]],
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
    # Own manoeuvre relative to the (filtered) course/speed at the latch, up to the CPA.
    seg = slice(start, i_cpa + 1)
    chi0, u0 = motion.course[start], motion.speed[start]
    dev = wrap_to_pi(motion.course[seg] - chi0)
    du = motion.speed[seg] - u0
    i_man = _maneuver_start(motion, cfg, start, i_cpa)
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
    scores: dict[str, float] = {}
    if cpa_range < r_min:
        failed.add("safety")
    rule8: float | None = None
    exempt = False
    doubt = False
    overridden: tuple[int, ...] = ()
    keep_dev = keep_du = 0.0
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
        scores["8"] = rule8
        if role == Encounter.HEAD_ON:
            stbd_ok = max_stbd >= cfg.head_on_starboard_min
            port_ok = max_port <= cfg.head_on_port_max
            port_to_port = beta < 0.0  # target on the own port side at CPA
            if not (stbd_ok and port_ok and port_to_port):
                failed.add("14")
            rule_score = min(1.0, max_stbd / cfg.head_on_starboard_min) * float(port_ok and port_to_port)
            scores["14"] = rule_score
            # Latched by the Rule 14(c) band rather than the clear one (course over ground, as classify).
            p0, q0 = traj.position[start, 0], traj.position[start, j]
            b0 = abs(float(wrap_to_pi(relative_bearing(p0, traj.course[start, 0], q0))))
            a0 = abs(float(wrap_to_pi(contact_angle(p0, q0, traj.course[start, j]))))
            doubt = max(b0, a0) > cfg.theta_ho
        else:
            if not early:
                failed.add("16")
            scores["16"] = timing
            if role == Encounter.CROSSING_GIVE_WAY:
                ok = not (cfg.crossing_fail_alpha_min < alpha < cfg.crossing_fail_alpha_max)
                key = "15"
            else:
                ok = abs(alpha) >= cfg.overtaking_fail_alpha
                key = "13"
            if not ok:
                failed.add(key)
            rule_score = float(ok)
            scores[key] = rule_score
    else:  # stand-on: Rule 17
        i_keep = i4 if i4 is not None else i_cpa
        if i3 is not None and float(np.max(dcpa[start:i3 + 1])) < r_min:
            exempt = True  # Rule 17(a)(ii): the give-way ship did not act by stage 3
            i_keep = min(i_keep, i3)
        # Precedence: samples inside another target's give-way window do not count (module docstring).
        active = [w for w in windows if w[1] <= i_cpa and w[2] > start]
        overridden = tuple(sorted({w[0] for w in active}))
        half = 0.5 * cfg.course_filter_window
        keep_dev, _, keep_du = _run_deviation(motion, _judged_runs(time, start, i_keep, active, half))
        _, port_17c, _ = _run_deviation(motion, _judged_runs(time, start, i_cpa, active, half))
        port_turn = role == Encounter.CROSSING_STAND_ON and port_17c > cfg.detect_course
        if keep_dev > cfg.stand_on_course_tol or keep_du > cfg.stand_on_speed_tol or port_turn:
            failed.add("17")
        rule_score = (
            _ramp_keep(keep_dev, cfg.stand_on_course_tol, cfg.rule8_course_change)
            * _ramp_keep(keep_du, cfg.stand_on_speed_tol, cfg.rule8_speed_reduction * u0)
            * float(not port_turn)
        )
        scores["17"] = rule_score
    s_safe = safety_score(cpa_range, r_col, r_nm, r_min)
    scores["safety"] = s_safe
    applicable = _APPLICABLE[role]

    def t(i: int | None) -> float | None:
        return None if i is None else float(time[i])

    return EncounterResult(
        target=j,
        role=role,
        compliant=not failed,
        failed_rules=tuple(r for r in RULES if r in failed),
        applicable_rules=applicable,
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
        score=float(np.mean([scores[r] for r in applicable])),
        rule_scores={r: float(scores[r]) for r in applicable},
        head_on_doubt=doubt,
        overridden_by=overridden,
        stand_on_course_dev=keep_dev,
        stand_on_speed_dev=keep_du,
    )
