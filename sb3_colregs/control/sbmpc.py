"""Scenario-based MPC (SB-MPC): choose a course offset and a speed factor by simulating a few fixed behaviours.

After T. A. Johansen, T. Perez, A. Cristofaro, "Ship collision avoidance and COLREGS compliance using
simulation-based control behavior selection with predictive hazard assessment", *IEEE Trans. Intelligent
Transportation Systems* 17(12), 2016. Each decision:

1. *Scenarios.* Every pair of a course offset χ_ca ∈ {−90°, −75°, …, +90°} (relative to the nominal course: the
   COLREGs manoeuvre or the route's line-of-sight course) and a speed factor P ∈ {1, 0.5, 0} (of the nominal
   speed) is one control behaviour, held over the horizon.
2. *Prediction.* The own ship's course follows the commanded one as a first-order lag of the heading loop's time
   constant τ_ψ, limited to the turn-rate cap, its speed as a first-order lag of T_U, the current held at its
   present value (stepped over the first 5 max(τ_ψ, T_U), straight lines after); targets keep their ground
   velocity (straight lines), as in the paper.
3. *Cost* of a behaviour, every term dimensionless:

   - collision risk ``max_i max_t w(t) C_i ((d_safe,i / d_i(t))² − 1)⁺`` with w(t) = 1 / (1 + t / t_ref) (the
     paper's 1/t^p weighting without its singularity at t = 0), C_i = 1 + (|v_rel| / U_nom)² (the paper's
     K_coll |v_rel|²: a fast closing costs more), d_safe = ``safe_factor`` × R_min_eff;
   - a hard term ``k_hard · w(t)`` where a predicted range falls below the hull contact distance +
     ``hard_margin``, or the first ``land_horizon`` seconds reach land (closer than ``land_margin``) or leave
     the area; a soft land term within ``land_soft`` of the margin;
   - COLREGs penalties (the paper's μ): a port offset while giving way or while a ship crosses from port
     (Rules 14, 15, 17(c)); any offset or speed change while a stand-on course is being kept (Rule 17(a)(i));
     for a crossing give-way target, a closest approach with its contact angle in the scorer's fail window
     (−25°, 165°), i.e. crossing ahead of it (Rule 15);
   - deviation from the nominal behaviour ``k_course (χ_ca / 90°)²`` (``k_course_port`` for port offsets) +
     ``k_speed (1 − P)`` and a change term ``k_change (Δχ_c / 90°)²`` against the previous command (the
     paper's hysteresis, against chattering).

   A target for which a stand-on course is being kept counts only through the hard term and only within
   ``keep_emergency_time``: until Rule 17(a)(ii) or (b) applies, its risk is the give-way ship's to resolve
   (likewise a give-way target whose manoeuvre waits for a more pressing stand-on duty).
4. *Decision.* The behaviour of least cost; ties go to the first in the order above (the smallest offset).

A decision simulates 39 behaviours × ``horizon / step`` steps against every target in a few vectorised numpy
operations (~1–2 ms).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sb3_colregs.units import check_nonnegative, check_positive, wrap_to_pi

__all__ = ["MPCDecision", "SBMPCConfig", "ScenarioMPC"]


@dataclass(frozen=True)
class SBMPCConfig:
    """Settings of the :class:`ScenarioMPC` (angles in degrees where named so, else SI units).

    :param offsets_deg: course offsets χ_ca, degrees (+ = starboard).
    :param speed_factors: speed factors P of the nominal speed, in [0, 1].
    :param horizon: prediction horizon, s (240 s: a head-on closing at 2 × 5 m/s from the 2.5 km COLREGs range).
    :param step: prediction step, s.
    :param land_horizon: s of the prediction checked against land and the area boundary (the route keeps the
        ship clear of land beyond it).
    :param safe_factor: d_safe = safe_factor × R_min_eff.
    :param hard_margin: m beyond the hull contact distance that counts as a collision.
    :param t_ref: time scale of the risk weighting w(t), s.
    :param k_hard: weight of the hard term.
    :param k_course: weight of a starboard offset.
    :param k_course_port: weight of a port offset.
    :param k_speed: weight of a speed reduction.
    :param k_change: weight of a change of the course offset.
    :param k_port: penalty of a port offset (per 90°) while giving way or with a ship crossing from port.
    :param k_keep: penalty of any offset or speed change while a stand-on course is being kept.
    :param k_ahead: penalty of crossing ahead of a crossing give-way target.
    :param land_margin: m of clearance from land (beyond half the ship's length) below which a behaviour is hard.
    :param land_soft: m beyond that margin over which the soft land term fades.
    :param k_land: weight of the soft land term.
    :param keep_emergency_time: s within which a kept stand-on target's predicted collision still counts.
    """

    offsets_deg: tuple[float, ...] = (-90.0, -75.0, -60.0, -45.0, -30.0, -15.0, 0.0, 15.0, 30.0, 45.0, 60.0, 75.0,
                                      90.0)
    speed_factors: tuple[float, ...] = (1.0, 0.5, 0.0)
    horizon: float = 240.0
    step: float = 5.0
    land_horizon: float = 90.0
    safe_factor: float = 1.5
    hard_margin: float = 20.0
    t_ref: float = 60.0
    k_hard: float = 100.0
    k_course: float = 1.0
    k_course_port: float = 1.5
    k_speed: float = 1.0
    k_change: float = 0.3
    k_port: float = 1.0
    k_keep: float = 10.0
    k_ahead: float = 2.0
    land_margin: float = 10.0
    land_soft: float = 100.0
    k_land: float = 1.0
    keep_emergency_time: float = 30.0

    def __post_init__(self) -> None:
        if not self.offsets_deg or not all(math.isfinite(o) and -180.0 < o < 180.0 for o in self.offsets_deg):
            raise ValueError(f"SBMPCConfig.offsets_deg must be finite degrees in (-180, 180), got {self.offsets_deg!r}")
        if 0.0 not in self.offsets_deg:
            raise ValueError("SBMPCConfig.offsets_deg must contain 0 (the nominal course)")
        if not self.speed_factors or not all(0.0 <= p <= 1.0 for p in self.speed_factors):
            raise ValueError(f"SBMPCConfig.speed_factors must be in [0, 1], got {self.speed_factors!r}")
        for name in ("horizon", "step", "land_horizon", "safe_factor", "t_ref", "land_soft"):
            check_positive(f"SBMPCConfig.{name}", getattr(self, name))
        for name in ("hard_margin", "k_hard", "k_course", "k_course_port", "k_speed", "k_change", "k_port", "k_keep",
                     "k_ahead", "land_margin", "k_land", "keep_emergency_time"):
            check_nonnegative(f"SBMPCConfig.{name}", getattr(self, name))
        if self.step > self.horizon:
            raise ValueError("SBMPCConfig.step must be <= horizon")


@dataclass
class MPCDecision:
    """One SB-MPC decision.

    :param course: commanded course over ground, rad.
    :param speed: commanded speed through water, m/s.
    :param index: index of the chosen behaviour.
    :param offsets: (K,) course offsets of the behaviours, rad.
    :param factors: (K,) their speed factors.
    :param cost: (K,) total costs.
    :param risk: (K,) collision-risk terms.
    :param hard: (K,) hard terms.
    :param positions: (N, K, 2) predicted own positions.
    """

    course: float
    speed: float
    index: int
    offsets: np.ndarray
    factors: np.ndarray
    cost: np.ndarray
    risk: np.ndarray
    hard: np.ndarray
    positions: np.ndarray


class ScenarioMPC:
    """SB-MPC for one own ship (module docstring).

    :param tau: time constant of the course response, s (the heading controller's τ_ψ).
    :param rate_cap: turn-rate cap, rad/s.
    :param speed_time_constant: T_U of the speed response, s.
    :param length: own length, m.
    :param config: settings (defaults if None).
    """

    def __init__(self, tau: float, rate_cap: float, speed_time_constant: float, length: float,
                 config: SBMPCConfig | None = None) -> None:
        self.config = config if config is not None else SBMPCConfig()
        if not isinstance(self.config, SBMPCConfig):
            raise ValueError(f"config must be an SBMPCConfig, got {type(self.config).__name__}")
        cfg = self.config
        self.tau, self.rate_cap, self.t_u, self.length = float(tau), float(rate_cap), float(speed_time_constant), \
            float(length)
        offs = np.radians(np.asarray(cfg.offsets_deg, dtype=np.float64))
        fac = np.asarray(cfg.speed_factors, dtype=np.float64)
        self.offsets = np.tile(offs, fac.size)
        self.factors = np.repeat(fac, offs.size)
        self.n_steps = max(1, round(cfg.horizon / cfg.step))
        self.times = cfg.step * np.arange(1, self.n_steps + 1)
        self._n_land = max(1, min(self.n_steps, round(cfg.land_horizon / cfg.step)))
        self._n_transient = min(self.n_steps, math.ceil(5.0 * max(self.tau, self.t_u) / cfg.step))
        self._w = 1.0 / (1.0 + self.times / cfg.t_ref)

    def predict(self, position: np.ndarray, course: float, speed: float, current: np.ndarray, courses: np.ndarray,
                speeds: np.ndarray) -> np.ndarray:
        """(N, K, 2) own positions under each commanded (course, speed) (module docstring, item 2).

        :param position: (2,) own position, m.
        :param course: own course over ground now, rad.
        :param speed: own speed through water now, m/s.
        :param current: (2,) current at the own ship, m/s.
        :param courses: (K,) commanded courses, rad.
        :param speeds: (K,) commanded speeds through water, m/s.
        """
        h = self.config.step
        a_chi = 1.0 - math.exp(-h / self.tau)
        a_u = 1.0 - math.exp(-h / self.t_u) if self.t_u > 0 else 1.0
        cap = self.rate_cap * h
        chi = np.full(courses.shape, float(course))
        u = np.full(courses.shape, float(speed))
        pos = np.empty((self.n_steps, courses.size, 2))
        pn = np.full(courses.shape, float(position[0]))
        pe = np.full(courses.shape, float(position[1]))
        cn, ce = float(current[0]), float(current[1])
        two_pi = 2.0 * math.pi
        for k in range(self._n_transient):
            err = (courses - chi + math.pi) % two_pi - math.pi
            chi_new = chi + np.minimum(np.maximum(err * a_chi, -cap), cap)
            u_new = u + (speeds - u) * a_u
            # Trapezoidal position update over the step.
            cm = 0.5 * (chi + chi_new)
            um = 0.5 * (u + u_new)
            pn = pn + h * (um * np.cos(cm) + cn)
            pe = pe + h * (um * np.sin(cm) + ce)
            chi, u = chi_new, u_new
            pos[k, :, 0] = pn
            pos[k, :, 1] = pe
        rest = self.n_steps - self._n_transient
        if rest > 0:
            # After 5 time constants the course and speed have settled (e^-5 < 1 %): straight lines from there.
            t = h * np.arange(1, rest + 1)[:, None]
            pos[self._n_transient:, :, 0] = pn + t * (speeds * np.cos(courses) + cn)
            pos[self._n_transient:, :, 1] = pe + t * (speeds * np.sin(courses) + ce)
        return pos

    def choose(
        self,
        *,
        position: np.ndarray,
        course: float,
        speed: float,
        current: np.ndarray,
        nominal_course: float,
        nominal_speed: float,
        previous_offset: float | None,
        ts_pos: np.ndarray,
        ts_vel: np.ndarray,
        contact: np.ndarray,
        safe: np.ndarray,
        keep: np.ndarray,
        crossing_give_way: np.ndarray,
        defer: np.ndarray | None = None,
        give_way: bool,
        port_crosser: bool,
        chart: object | None = None,
    ) -> MPCDecision:
        """The behaviour of least cost (module docstring).

        :param position: (2,) own position, m.
        :param course: own course over ground, rad.
        :param speed: own speed through water, m/s.
        :param current: (2,) current at the own ship, m/s.
        :param nominal_course: the course the offsets are relative to, rad.
        :param nominal_speed: the speed the factors scale, m/s.
        :param previous_offset: the offset of the last decision (rad) or None.
        :param ts_pos: (m, 2) target positions, m.
        :param ts_vel: (m, 2) target ground velocities, m/s.
        :param contact: (m,) hull contact distances, m.
        :param safe: (m,) R_min_eff per target, m (d_safe = safe_factor × this).
        :param keep: (m,) bool, targets for which a stand-on course is being kept (any offset or speed change is
            penalised, and they count only through the imminent hard term).
        :param defer: (m,) bool, further targets that count only through the imminent hard term (a give-way duty
            waiting for a more pressing stand-on one); default none.
        :param crossing_give_way: (m,) bool, crossing give-way duty targets (the crossing-ahead penalty).
        :param give_way: some give-way duty is active (port offsets penalised).
        :param port_crosser: a ship crossing from port is latched stand-on (port offsets penalised, Rule 17(c)).
        :param chart: the chart (land, area), or None.
        """
        cfg = self.config
        courses = wrap_to_pi(nominal_course + self.offsets)
        speeds = self.factors * nominal_speed
        pos = self.predict(position, course, speed, current, courses, speeds)
        k_all = courses.size
        risk = np.zeros(k_all)
        hard = np.zeros(k_all)
        penalty = np.zeros(k_all)
        m = ts_pos.shape[0]
        if m:
            tp = ts_pos[None] + self.times[:, None, None] * ts_vel[None]  # (N, m, 2)
            dn = pos[:, :, None, 0] - tp[:, None, :, 0]
            de = pos[:, :, None, 1] - tp[:, None, :, 1]
            d = np.sqrt(dn * dn + de * de)  # (N, K, m)
            v_own = np.stack([speeds * np.cos(courses), speeds * np.sin(courses)], axis=-1) + current
            v_rel = np.linalg.norm(v_own[:, None, :] - ts_vel[None], axis=-1)  # (K, m)
            c = 1.0 + (v_rel / max(nominal_speed, 0.5)) ** 2
            d_safe = cfg.safe_factor * safe
            r = np.clip((d_safe / np.maximum(d, 1.0)) ** 2 - 1.0, 0.0, None)
            quiet = keep if defer is None else keep | defer
            r = np.where(quiet[None, None, :], 0.0, r)
            risk = (self._w[:, None, None] * c[None] * r).max(axis=(0, 2))
            hit = d < (contact + cfg.hard_margin)
            hit &= ~quiet[None, None, :] | (self.times <= cfg.keep_emergency_time)[:, None, None]
            hard = cfg.k_hard * (self._w[:, None, None] * hit).max(axis=(0, 2))
            for j in np.flatnonzero(crossing_give_way):
                i = np.argmin(d[:, :, j], axis=0)  # (K,) step of the closest approach
                rel = pos[i, np.arange(k_all)] - tp[i, j]  # own relative to the target there
                alpha = wrap_to_pi(np.arctan2(rel[:, 1], rel[:, 0]) - math.atan2(ts_vel[j, 1], ts_vel[j, 0]))
                ahead = (alpha > math.radians(-25.0)) & (alpha < math.radians(165.0))
                penalty += cfg.k_ahead * ahead
        if chart is not None:
            land_hard, land_soft = self._land(pos, chart)
            hard = np.maximum(hard, land_hard)
            penalty += land_soft
        off_deg = self.offsets / math.radians(90.0)
        dev = np.where(self.offsets >= 0.0, cfg.k_course, cfg.k_course_port) * off_deg ** 2
        dev += cfg.k_speed * (1.0 - self.factors)
        if give_way or port_crosser:
            penalty += cfg.k_port * np.clip(-off_deg, 0.0, None)
        if keep.any():
            penalty += cfg.k_keep * ((np.abs(self.offsets) > 1e-9) | (self.factors < 1.0))
        if previous_offset is not None:
            dev += cfg.k_change * ((self.offsets - previous_offset) / math.radians(90.0)) ** 2
        cost = risk + hard + penalty + dev
        best = int(np.argmin(cost))
        return MPCDecision(course=float(courses[best]), speed=float(speeds[best]), index=best, offsets=self.offsets,
                           factors=self.factors, cost=cost, risk=risk, hard=hard, positions=pos)

    def _land(self, pos: np.ndarray, chart: object) -> tuple[np.ndarray, np.ndarray]:
        """(K,) hard and soft terms of land and the area boundary over the land horizon."""
        cfg = self.config
        near = pos[: self._n_land]
        flat = near.reshape(-1, 2)
        k_all = pos.shape[1]
        w = self._w[: self._n_land, None]
        inside = np.asarray(chart.in_area(flat), dtype=bool).reshape(near.shape[:2])  # type: ignore[attr-defined]
        hard = cfg.k_hard * (w * ~inside).max(axis=0)
        soft = np.zeros(k_all)
        if getattr(chart, "islands", None):
            clear = chart.distance_to_land(flat).reshape(near.shape[:2]) - 0.5 * self.length  # type: ignore[attr-defined]
            hard = np.maximum(hard, cfg.k_hard * (w * (clear < cfg.land_margin)).max(axis=0))
            worst = clear.min(axis=0)
            soft = cfg.k_land * np.clip(1.0 - (worst - cfg.land_margin) / cfg.land_soft, 0.0, 1.0)
        return hard, soft
