"""COLREGs encounter classification: responsibility codes, thresholds and the stateless geometric rule.

The rule set is the standard one of ``docs/reference/colregs.md`` (Rules 13–15 of the COLREGs, sectors
after Woerner 2019 and MOOS-IvP ``BHV_AvdColregsV22``): gate on risk, then first match wins among
overtaking, being overtaken, head-on, crossing give-way, crossing stand-on, then the Rule 14(c) doubt
band (head-on), else none. It uses both the relative bearing β of the target from the own-ship (OS) bow
and the contact angle α (bearing of the OS from the target (TS) bow), with course and speed over ground.

Rule 14(c): "When a vessel is in any doubt as to whether such a situation exists she shall assume that
it does exist and act accordingly." The clear head-on case is |β̃| ≤ θ_HO and |α̃| ≤ θ_HO (12°,
MOOS-IvP). A target that none of the clear cases claims (e.g. both ships see each other 12°–30° on the
same bow: a near-reciprocal port-to-port or starboard-to-starboard passing inside the risk gate) but
with |β̃| ≤ θ_doubt and |α̃| ≤ θ_doubt is classified HEAD_ON. θ_doubt = 30° is the head-on bound of the
NTNU AutoVerification evaluator (Hagen et al. 2022, ``alpha_critical_14``), the widest evaluator
head-on band the package cites: a geometry that one published evaluator already calls head-on is one
the rule tells the navigator to treat as head-on when in doubt. The band never overrides a crossing or
overtaking role, so the clear cases and the role-swap symmetry are unchanged.

Note on the paper (Chen et al. 2025, Table 2): it assigns "crossing stand-on" to
112.5° < β < 247.5°. That sector is the OS's stern sector — a target there is overtaking the OS,
which is *being overtaken* (Rules 13 and 17), not a port-side crossing (247.5° < β < 360°). We use
the standard sectors; the regression test ``test_faster_ship_from_astern_is_overtaken_stand_on``
guards against the table's mistake.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from enum import IntEnum

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["ColregsConfig", "Encounter", "classify", "is_give_way", "is_stand_on"]


class Encounter(IntEnum):
    """Responsibility code of the own ship towards one target (the one-hot ``rules`` observation).

    The integer values index the one-hot vector of the observation and must not change.
    """

    NONE = 0
    #: Head-on (Rule 14): both ships give way, each alters to starboard.
    HEAD_ON = 1
    #: Crossing, target on the OS starboard side (Rules 15, 16): OS keeps out of the way.
    CROSSING_GIVE_WAY = 2
    #: Crossing, target on the OS port side (Rules 15, 17): OS keeps course and speed.
    CROSSING_STAND_ON = 3
    #: OS overtaking the target (Rules 13, 16): OS keeps out of the way.
    OVERTAKING_GIVE_WAY = 4
    #: OS being overtaken by the target (Rules 13, 17): OS keeps course and speed.
    OVERTAKEN_STAND_ON = 5


N_ENCOUNTERS: int = len(Encounter)

_GIVE_WAY = np.zeros(N_ENCOUNTERS, dtype=bool)
_GIVE_WAY[[Encounter.HEAD_ON, Encounter.CROSSING_GIVE_WAY, Encounter.OVERTAKING_GIVE_WAY]] = True
_STAND_ON = np.zeros(N_ENCOUNTERS, dtype=bool)
_STAND_ON[[Encounter.CROSSING_STAND_ON, Encounter.OVERTAKEN_STAND_ON]] = True
#: Role of the other ship for each code (the OS ↔ TS swap): give-way ↔ stand-on, head-on kept.
SWAPPED = np.array([0, 1, 3, 2, 5, 4], dtype=np.int8)


def is_give_way(code: ArrayLike) -> np.ndarray | bool:
    """Whether the code obliges the own ship to keep out of the way (head-on counts as give-way).

    :param code: an :class:`Encounter` or an int array of codes.
    :return: bool, or a bool array of the same shape.
    """
    out = _GIVE_WAY[np.asarray(code, dtype=np.intp)]
    return bool(out) if out.ndim == 0 else out


def is_stand_on(code: ArrayLike) -> np.ndarray | bool:
    """Whether the code obliges the own ship to stand on (Rule 17).

    :param code: an :class:`Encounter` or an int array of codes.
    :return: bool, or a bool array of the same shape.
    """
    out = _STAND_ON[np.asarray(code, dtype=np.intp)]
    return bool(out) if out.ndim == 0 else out


def _deg(x: float) -> float:
    return math.radians(x)


@dataclass(frozen=True)
class ColregsConfig:
    """Thresholds of the COLREGs classification, role latch and compliance scoring.

    Angles in rad, distances in m, speeds in m/s. The defaults are the NTNU small-craft set
    (``docs/reference/colregs.md``; R_min/R_nm/R_col and stage ranges as re-implemented from Woerner 2019
    in the NTNU evaluation code), suited to a USV own ship of a few metres; :meth:`ship_scale` gives
    Hagen's set for ships.

    Vessel size: all distances are between vessel centres, but two hulls of lengths L_os and L_ts
    touch at (L_os + L_ts)/2 in the worst case. The effective thresholds of a pair
    (:meth:`effective_distances`) add the margin m = max(0, (L_os + L_ts)/2 − R_col) to R_col, R_nm
    and R_min, so R_col_eff = max(R_col, (L_os + L_ts)/2) and the score bands keep their width.
    """

    theta_ho: float = _deg(12.0)
    """Head-on half-angle θ_HO: |β̃| ≤ θ_HO and |α̃| ≤ θ_HO. 12° is MOOS-IvP BHV_AvdColregsV22;
    values in use elsewhere are 5–6° (TUD_RL/Xu) and 13° (NTNU evaluator). Range (0, 45°]."""
    theta_ho_doubt: float = _deg(30.0)
    """Rule 14(c) "in doubt, assume head-on" half-angle θ_doubt: a target that no clear case claims
    (it would be NONE) with |β̃| ≤ θ_doubt and |α̃| ≤ θ_doubt is HEAD_ON. 30° is the head-on bound of the
    NTNU AutoVerification evaluator (Hagen et al. 2022, ``alpha_critical_14``). θ_doubt = θ_HO switches
    the band off. Range [theta_ho, 45°]."""
    abaft_beam: float = _deg(112.5)
    """Sector bound 22.5° abaft the beam (COLREGs Rule 13(b), sternlight arc): the stern sector is
    abaft_beam < angle < 2π − abaft_beam. Range (90°, 180°)."""
    d_risk: float = 500.0
    """Risk gate: classify only when DCPA < d_risk. 500 m ≈ R_min + r_colregs·sin 9.2°: the DCPA error
    that a ~9° course/bearing estimate error causes at detection range (IMO MSC.192(79) radar bearing
    tolerance 2° plus the course error of a short target track), so a target whose true CPA would
    violate the safety domain is not gated out at detection. Range > 0."""
    r_colregs: float = 2500.0
    """Detection range: roles are assigned only inside it (= stage-2 range of the NTNU small-craft set).
    Range > 0."""
    r_min: float = 100.0
    """R_min, safety-domain radius (Woerner 2019; NTNU small craft 100 m). Range > r_nm."""
    r_nm: float = 50.0
    """R_nm, near-miss radius (NTNU small craft 50 m). Range (r_col, r_min)."""
    r_col: float = 30.0
    """R_col, collision radius before the size margin (NTNU small craft 30 m). Range (0, r_nm)."""
    stage2_range: float = 2500.0
    """Stage 2 begins (encounter under evaluation) when range < stage2_range (NTNU small craft)."""
    stage3_range: float = 1100.0
    """Stage 3: a give-way manoeuvre must have started before range reaches it (Rule 8, Rule 16);
    a stand-on ship may act from here when Rule 17(a)(ii) applies. Range (stage4_range, stage2_range)."""
    stage4_range: float = 200.0
    """Stage 4 (in extremis, Rule 17(b)): the stand-on ship must keep course and speed until here.
    Range (0, stage3_range)."""
    rule8_course_change: float = _deg(30.0)
    """Rule 8(b) "readily apparent" course alteration (Woerner 2019 / NTNU: 30°). Range (0, 180°]."""
    rule8_speed_reduction: float = 0.5
    """Rule 8(b) "readily apparent" speed reduction as a fraction of the speed at detection (50 %).
    Range (0, 1]."""
    detect_course: float = _deg(2.0)
    """Minimum detectable course change Δχ_md that marks the start of a manoeuvre (Woerner: 2–4°; NTNU
    AutoVerification ``delta_psi_md`` = 2°), on the filtered course. Range (0, rule8_course_change)."""
    detect_speed: float = 0.2
    """Minimum detectable speed change (m/s) that marks the start of a manoeuvre (NTNU AutoVerification
    ``delta_speed_md`` = 0.2 m/s), on the filtered speed. Range > 0."""
    stand_on_course_tol: float = _deg(2.0)
    """Rule 17(a)(i) stand-on course tolerance, on the filtered course (``course_filter_window``): the
    binary check fails above it, and the continuous Rule-17 course penalty ramps from it (0) to
    rule8_course_change (full). 2° = Δχ_md: Woerner's stand-on course penalty (Alg. 16, as implemented in
    NTNU AutoVerification ``penalty_course_change``) is zero below the minimum detectable change and
    grows from there to the readily-apparent 30°, so a change beyond 2° is the one the sources penalise;
    below it the give-way ship cannot see a change. Range (0, rule8_course_change)."""
    stand_on_speed_tol: float = 0.2
    """Rule 17(a)(i) stand-on speed tolerance in m/s, on the filtered speed (NTNU AutoVerification: the
    stand-on speed penalties start at ``delta_speed_md`` = 0.2 m/s). The continuous penalty ramps from it
    to rule8_speed_reduction · U0. Range > 0."""
    course_filter_window: float = 10.0
    """Width W (s) of the centred moving average applied to the own course and speed over ground before
    any manoeuvre is measured (give-way start and magnitude, stand-on deviation), so that yaw wobble of a
    course-keeping ship is not counted as a course change. 10 s ≈ one yaw period of the Viknes 830
    (Nomoto T = 10.1 s, ``docs/reference/vessels.md``): a boxcar of one period cancels a sinusoid of that
    period exactly and leaves ≤ 42 % of the amplitude of periods 7–15 s, while a held course change is passed
    unchanged W/2 = 5 s after it ends (stage 3 → 4 is 900 m: ≥ 45 s even at a 20 m/s closing speed). The
    NTNU evaluation code smooths COG/SOG the same way (colav-simulator ``vessel_data.py``: Gaussian, σ = 2
    samples of 1 s). 0 = no filtering. Range [0, 600]."""
    head_on_starboard_min: float = _deg(10.0)
    """Rule 14: the head-on alteration must reach ≥ +10° to starboard (docs/reference/colregs.md). Range (0, 90°]."""
    head_on_port_max: float = _deg(10.0)
    """Rule 14: no port component beyond −10° during a head-on encounter. Range [0, 90°]."""
    crossing_fail_alpha_min: float = _deg(-25.0)
    """Rule 15: crossing give-way fails if α at CPA ∈ (crossing_fail_alpha_min, crossing_fail_alpha_max)
    (α wrapped to [−180°, 180°)): the OS crossed ahead of the stand-on ship (Woerner 2019). Lower bound,
    range [−180°, crossing_fail_alpha_max)."""
    crossing_fail_alpha_max: float = _deg(165.0)
    """Upper bound of the Rule-15 fail window of α at CPA. Range (crossing_fail_alpha_min, 180°]."""
    overtaking_fail_alpha: float = _deg(45.0)
    """Rule 13: overtaking give-way fails if |α̃ at CPA| < this, i.e. the OS passed ahead of the
    overtaken ship (Woerner 2019). Range (0, 180°)."""
    clear_factor: float = 2.0
    """Rule 13(d) "past and clear": a latched role is released once TCPA ≤ 0 and range >
    clear_factor·R_min_eff. Range ≥ 1."""
    latch_hysteresis: float = 0.1
    """After a release the target is re-armed (may latch a new role) only once range >
    r_colregs·(1 + latch_hysteresis), i.e. it left and re-entered the detection range. Range [0, 10]."""

    def __post_init__(self) -> None:
        for f in fields(self):
            val = getattr(self, f.name)
            if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val):
                raise ValueError(f"ColregsConfig.{f.name} must be a finite number, got {val!r}")
        pi = math.pi
        rules: list[tuple[str, bool, str]] = [
            ("theta_ho", 0.0 < self.theta_ho <= pi / 4, "(0, π/4]"),
            ("theta_ho_doubt", self.theta_ho <= self.theta_ho_doubt <= pi / 4, f"[theta_ho={self.theta_ho}, π/4]"),
            ("abaft_beam", pi / 2 < self.abaft_beam < pi, "(π/2, π)"),
            ("d_risk", self.d_risk > 0.0, "(0, inf)"),
            ("r_colregs", self.r_colregs > 0.0, "(0, inf)"),
            ("r_col", 0.0 < self.r_col < self.r_nm, f"(0, r_nm={self.r_nm})"),
            ("r_nm", self.r_col < self.r_nm < self.r_min, f"(r_col={self.r_col}, r_min={self.r_min})"),
            ("r_min", self.r_min > self.r_nm, f"(r_nm={self.r_nm}, inf)"),
            ("stage4_range", 0.0 < self.stage4_range < self.stage3_range, f"(0, stage3_range={self.stage3_range})"),
            ("stage3_range", self.stage4_range < self.stage3_range < self.stage2_range,
             f"(stage4_range={self.stage4_range}, stage2_range={self.stage2_range})"),
            ("stage2_range", self.stage2_range > self.stage3_range, f"(stage3_range={self.stage3_range}, inf)"),
            ("rule8_course_change", 0.0 < self.rule8_course_change <= pi, "(0, π]"),
            ("rule8_speed_reduction", 0.0 < self.rule8_speed_reduction <= 1.0, "(0, 1]"),
            ("detect_course", 0.0 < self.detect_course < self.rule8_course_change, "(0, rule8_course_change)"),
            ("detect_speed", self.detect_speed > 0.0, "(0, inf)"),
            ("stand_on_course_tol", 0.0 < self.stand_on_course_tol < self.rule8_course_change,
             "(0, rule8_course_change)"),
            ("stand_on_speed_tol", self.stand_on_speed_tol > 0.0, "(0, inf)"),
            ("course_filter_window", 0.0 <= self.course_filter_window <= 600.0, "[0, 600]"),
            ("head_on_starboard_min", 0.0 < self.head_on_starboard_min <= pi / 2, "(0, π/2]"),
            ("head_on_port_max", 0.0 <= self.head_on_port_max <= pi / 2, "[0, π/2]"),
            ("crossing_fail_alpha_min", -pi <= self.crossing_fail_alpha_min < self.crossing_fail_alpha_max,
             "[-π, crossing_fail_alpha_max)"),
            ("crossing_fail_alpha_max", self.crossing_fail_alpha_min < self.crossing_fail_alpha_max <= pi,
             "(crossing_fail_alpha_min, π]"),
            ("overtaking_fail_alpha", 0.0 < self.overtaking_fail_alpha < pi, "(0, π)"),
            ("clear_factor", self.clear_factor >= 1.0, "[1, inf)"),
            ("latch_hysteresis", 0.0 <= self.latch_hysteresis <= 10.0, "[0, 10]"),
        ]
        for name, ok, allowed in rules:
            if not ok:
                raise ValueError(f"ColregsConfig.{name}={getattr(self, name)!r} is outside the allowed range {allowed}")
        # Cached constants of the hot path (not fields: excluded from eq/repr, rebuilt by replace()).
        object.__setattr__(self, "_edges", _sector_edges(self.theta_ho, self.theta_ho_doubt, self.abaft_beam))
        object.__setattr__(self, "_d_risk", np.array(self.d_risk))
        object.__setattr__(self, "_r_colregs", np.array(self.r_colregs))

    @classmethod
    def small_craft(cls, **overrides: float) -> ColregsConfig:
        """NTNU small-craft set (the default): R_min 100 m, R_nm 50 m, R_col 30 m, stages 2500/1100/200 m."""
        return cls(**overrides)

    @classmethod
    def ship_scale(cls, **overrides: float) -> ColregsConfig:
        """Hagen's ship-scale set (``docs/reference/colregs.md``): R_min/R_nm/R_col 1000/800/200 m, stages
        7000/3000/400 m, r_colregs = 7000 m; d_risk = 2000 m ≈ R_min + 7000 m · sin 8.2° (same reasoning
        as the small-craft default)."""
        base: dict[str, float] = {
            "r_min": 1000.0,
            "r_nm": 800.0,
            "r_col": 200.0,
            "stage2_range": 7000.0,
            "stage3_range": 3000.0,
            "stage4_range": 400.0,
            "r_colregs": 7000.0,
            "d_risk": 2000.0,
        }
        base.update(overrides)
        return cls(**base)

    def size_margin(self, own_length: ArrayLike, ts_length: ArrayLike) -> np.ndarray:
        """Size margin m = max(0, (L_os + L_ts)/2 − R_col) added to R_col, R_nm and R_min.

        :param own_length: own-ship length(s) in m.
        :param ts_length: target length(s) in m, broadcastable.
        :return: the margin in m.
        """
        half = 0.5 * (np.asarray(own_length, dtype=np.float64) + np.asarray(ts_length, dtype=np.float64))
        return np.maximum(0.0, half - self.r_col)

    def effective_distances(
        self, own_length: ArrayLike, ts_length: ArrayLike
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Effective (R_col, R_nm, R_min) of a vessel pair, see the class docstring.

        :param own_length: own-ship length(s) in m.
        :param ts_length: target length(s) in m, broadcastable.
        :return: ``(r_col_eff, r_nm_eff, r_min_eff)`` in m.
        """
        m = self.size_margin(own_length, ts_length)
        return self.r_col + m, self.r_nm + m, self.r_min + m


# Sector indices of an angle in [0, 2π] from np.searchsorted(edges, angle, side="right"), i.e. the
# number of edges ≤ angle. Inclusive bounds use nextafter so that every test is "edge ≤ angle":
# 0: angle == 0 (dead ahead)   1: (0, θ_HO]   2: (θ_HO, θ_D]   3: (θ_D, abaft)   4: angle == abaft
# 5: (abaft, 2π − abaft) astern   6: == 2π − abaft   7: (2π − abaft, 2π − θ_D)   8: [2π − θ_D, 2π − θ_HO)
# 9: [2π − θ_HO, 2π]. With θ_D = θ_HO sectors 2 and 8 are empty.
_ASTERN = (5,)
_HO = (0, 1, 9)
_DOUBT = (0, 1, 2, 8, 9)  # wrapped |angle| ≤ θ_D (the Rule 14(c) band, clear head-on included)
_STBD = (1, 2, 3)
_PORT = (7, 8, 9)
_N_SECTORS = 10
# Speed code s = number of edges of [0, 0⁺] ≤ U_TS − U_OS: 0 OS faster, 1 equal, 2 TS faster.
_SPEED_EDGES = np.array([0.0, math.nextafter(0.0, math.inf)])
_OS_FASTER, _SPEED_EQ, _TS_FASTER = 0, 1, 2
# Table index = b·_STRIDE_B + a·_STRIDE_A + s·2 + gate.
_STRIDE_S = 2
_STRIDE_A = 3 * _STRIDE_S
_STRIDE_B = _N_SECTORS * _STRIDE_A


def _sector_edges(theta_ho: float, theta_doubt: float, abaft: float) -> np.ndarray:
    two_pi = 2.0 * math.pi
    inf = math.inf
    return np.array([
        math.nextafter(0.0, inf), math.nextafter(theta_ho, inf), math.nextafter(theta_doubt, inf), abaft,
        math.nextafter(abaft, inf), two_pi - abaft, math.nextafter(two_pi - abaft, inf), two_pi - theta_doubt,
        two_pi - theta_ho,
    ])


def _role_table() -> np.ndarray:
    """Encounter code for every (β sector, α sector, speed code, gate) by the first-match rule."""
    table = np.zeros(_N_SECTORS * _STRIDE_B, dtype=np.int8)
    for b in range(_N_SECTORS):
        for a in range(_N_SECTORS):
            for s in (_SPEED_EQ, _OS_FASTER, _TS_FASTER):
                if a in _ASTERN and s == _OS_FASTER:
                    code = Encounter.OVERTAKING_GIVE_WAY
                elif b in _ASTERN and s == _TS_FASTER:
                    code = Encounter.OVERTAKEN_STAND_ON
                elif b in _HO and a in _HO:
                    code = Encounter.HEAD_ON
                elif b in _STBD and a in _PORT:
                    code = Encounter.CROSSING_GIVE_WAY
                elif b in _PORT and a in _STBD:
                    code = Encounter.CROSSING_STAND_ON
                elif b in _DOUBT and a in _DOUBT:
                    code = Encounter.HEAD_ON  # Rule 14(c): in doubt, assume head-on (after the clear cases)
                else:
                    code = Encounter.NONE
                table[b * _STRIDE_B + a * _STRIDE_A + s * _STRIDE_S + 1] = int(code)  # gate closed (+0) stays NONE
    return table


_TABLE = _role_table()
_J = np.array(1j)
_PI = np.array(math.pi)
_TWO_PI = np.array(2.0 * math.pi)
_SB = np.array(_STRIDE_B)
_SA = np.array(_STRIDE_A)
_SS = np.array(_STRIDE_S)


def _as_complex(xy: np.ndarray) -> np.ndarray:
    """(…, 2) float64 (north, east) → (…) complex north + i·east, as a view when possible."""
    if xy.shape[-1:] != (2,):
        raise ValueError(f"positions must have a last axis of length 2 (north, east), got shape {xy.shape}")
    if xy.strides[-1] != xy.itemsize:
        xy = np.ascontiguousarray(xy)
    return xy.view(np.complex128)[..., 0]


def _kinematics(
    own_pos: ArrayLike,
    own_course: ArrayLike,
    own_speed: ArrayLike,
    ts_pos: ArrayLike,
    ts_course: ArrayLike,
    ts_speed: ArrayLike,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Relative position z and relative velocity w (complex north + i·east) of the targets.

    :return: ``(z, w, own_course, own_speed, ts_course, ts_speed)``, the own-ship arrays with a target
        axis appended when they have leading dimensions.
    """
    tp = np.asarray(ts_pos, dtype=np.float64)
    tc = np.asarray(ts_course, dtype=np.float64)
    tu = np.asarray(ts_speed, dtype=np.float64)
    oc = np.asarray(own_course, dtype=np.float64)
    ou = np.asarray(own_speed, dtype=np.float64)
    op = np.asarray(own_pos, dtype=np.float64)
    if oc.ndim:  # own ship with leading dimensions: append the target axis
        oc = oc[..., None]
        ou = ou[..., None]
        z = _as_complex(tp) - _as_complex(op)[..., None]
        w = tu * np.exp(_J * tc) - ou * np.exp(_J * oc)
    else:  # the env's hot path: own-ship scalars through math, kept as 0-d arrays (fast operands)
        c = float(oc)
        u = float(ou)
        z = _as_complex(tp) - np.array(complex(op[0], op[1]))
        w = tu * np.exp(_J * tc) - np.array(complex(u * math.cos(c), u * math.sin(c)))
    return z, w, oc, ou, tc, tu


def _gate(z: np.ndarray, w: np.ndarray, cfg: ColregsConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Risk gate: closing (TCPA > 0 ⇔ p·v < 0, which implies |v| > 0), DCPA = |p×v|/|v| < d_risk, range <
    r_colregs.

    :return: ``(p·v, range, gate)``.
    """
    q = z * w.conj()  # real part p·v, imaginary part −p×v
    pv = q.real
    r = np.abs(z)
    gate = (pv < 0.0) & (np.abs(q.imag) < cfg._d_risk * np.abs(w)) & (r < cfg._r_colregs)
    return pv, r, gate


def _codes(
    z: np.ndarray, oc: np.ndarray, ou: np.ndarray, tc: np.ndarray, tu: np.ndarray, gate: np.ndarray,
    cfg: ColregsConfig,
) -> np.ndarray:
    """Encounter codes from the sectors of β and α, the speed order and the gate (one table lookup)."""
    theta = np.arctan2(z.imag, z.real)
    edges = cfg._edges
    b = edges.searchsorted((theta - oc) % _TWO_PI, "right")
    a = edges.searchsorted((theta - tc + _PI) % _TWO_PI, "right")
    s = _SPEED_EDGES.searchsorted(tu - ou, "right")
    idx = b * _SB + a * _SA + s * _SS + gate
    return _TABLE[idx]


def _classify_core(
    own_pos: ArrayLike,
    own_course: ArrayLike,
    own_speed: ArrayLike,
    ts_pos: ArrayLike,
    ts_course: ArrayLike,
    ts_speed: ArrayLike,
    cfg: ColregsConfig,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Shared body of :func:`classify` and the offline scorer.

    Positions and velocities are handled as complex numbers z = north + i·east: z·conj(w) gives
    p·v (real part) and −p×v (imaginary part) in one product, and arg z the line-of-sight bearing.
    Each sector test is a table lookup, which keeps the number of numpy calls (the cost for a few
    targets) small. The role tracker calls the three parts itself, so that it can skip the sector
    lookups on the (most) steps where no unlatched target passes the gate.

    :return: ``(codes int8, p·v, range)``; p·v ≥ 0 ⇔ TCPA ≤ 0 (not closing).
    """
    z, w, oc, ou, tc, tu = _kinematics(own_pos, own_course, own_speed, ts_pos, ts_course, ts_speed)
    pv, r, gate = _gate(z, w, cfg)
    return _codes(z, oc, ou, tc, tu, gate, cfg), pv, r


_DEFAULT = ColregsConfig()


def classify(
    own_pos: ArrayLike,
    own_course: ArrayLike,
    own_speed: ArrayLike,
    ts_pos: ArrayLike,
    ts_course: ArrayLike,
    ts_speed: ArrayLike,
    config: ColregsConfig | None = None,
) -> np.ndarray:
    """Stateless COLREGs encounter classification of M targets (``docs/reference/colregs.md``).

    Gate: closing (TCPA > 0), DCPA < d_risk and range < r_colregs, else NONE. Then the first match
    wins (angles in degrees, α̃/β̃ wrapped to (−180°, 180°]):

    1. OVERTAKING_GIVE_WAY: 112.5° < α < 247.5° and U_OS > U_TS (Rules 13, 16);
    2. OVERTAKEN_STAND_ON: 112.5° < β < 247.5° and U_TS > U_OS (Rules 13, 17);
    3. HEAD_ON: |β̃| ≤ θ_HO and |α̃| ≤ θ_HO (Rule 14);
    4. CROSSING_GIVE_WAY: 0° < β < 112.5° and 247.5° < α < 360° (Rules 15, 16);
    5. CROSSING_STAND_ON: 247.5° < β < 360° and 0° < α < 112.5° (Rules 15, 17);
    6. HEAD_ON by Rule 14(c) ("in doubt, assume head-on"): |β̃| ≤ θ_doubt and |α̃| ≤ θ_doubt (30°);
    7. otherwise NONE (e.g. starboard-to-starboard passings wider than θ_doubt, diverging tracks).

    β and α use course over ground (the direction of motion), speeds are over ground. The paper's
    Table 2 puts crossing stand-on at 112.5° < β < 247.5°, which is the stern sector (being
    overtaken); we use the standard sectors above.

    Shapes: ``ts_pos`` (..., M, 2), ``ts_course`` and ``ts_speed`` (..., M); ``own_pos`` (..., 2),
    ``own_course`` and ``own_speed`` (...) — the own-ship arrays get a target axis appended, so one
    call can classify a whole episode (T, M). Scalar own inputs are the fast path (≈ 10 µs for 4
    targets).

    :param own_pos: own position (north, east), m.
    :param own_course: own course over ground, rad.
    :param own_speed: own speed over ground, m/s.
    :param ts_pos: target positions, m.
    :param ts_course: target courses over ground, rad.
    :param ts_speed: target speeds over ground, m/s.
    :param config: thresholds; default :class:`ColregsConfig`.
    :return: int8 array (..., M) of :class:`Encounter` values (plain ints, not IntEnum members).
    """
    return _classify_core(own_pos, own_course, own_speed, ts_pos, ts_course, ts_speed, config or _DEFAULT)[0]
