"""Compliance scoring on hand-built trajectories (straight legs and constant-rate arcs, closed form)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from sb3_colregs.colregs import ColregsConfig, Encounter, EpisodeCompliance, safety_score, score_episode
from sb3_colregs.colregs.trajectory import Trajectory

E = Encounter
DT = 1.0


def legs(p0, course_deg: float, plan: list[tuple[float, float, float]], t: np.ndarray):
    """Closed-form path from ``p0`` with initial course; ``plan`` = [(duration s, turn rate deg/s,
    speed m/s)], the last leg extended to the end. Straight legs: p += U τ (cos χ, sin χ); arcs with
    rate r: n += U/r (sin χ − sin χ0), e −= U/r (cos χ − cos χ0)."""
    pos = np.zeros((t.size, 2))
    chi = np.zeros(t.size)
    spd = np.zeros(t.size)
    p = np.asarray(p0, dtype=float).copy()
    c = math.radians(course_deg)
    t0 = 0.0
    for i, (dur, rate_deg, u) in enumerate(plan):
        last = i == len(plan) - 1
        sel = (t >= t0) & ((t < t0 + dur) | last)
        tau = t[sel] - t0
        r = math.radians(rate_deg)
        if r == 0.0:
            pos[sel] = p + u * tau[:, None] * np.array([math.cos(c), math.sin(c)])
            chi[sel] = c
        else:
            ch = c + r * tau
            pos[sel] = p + (u / r) * np.stack([np.sin(ch) - math.sin(c), -(np.cos(ch) - math.cos(c))], -1)
            chi[sel] = ch
        spd[sel] = u
        if r == 0.0:
            p = p + u * dur * np.array([math.cos(c), math.sin(c)])
        else:
            ce = c + r * dur
            p = p + (u / r) * np.array([math.sin(ce) - math.sin(c), -(math.cos(ce) - math.cos(c))])
            c = ce
        t0 += dur
    return pos, (chi + np.pi) % (2 * np.pi) - np.pi, spd


def make_traj(t_end: float, *ships, lengths=None) -> Trajectory:
    t = np.arange(0.0, t_end, DT)
    paths = [legs(*s, t) for s in ships]
    pos = np.stack([p for p, _, _ in paths], 1)
    chi = np.stack([c for _, c, _ in paths], 1)
    spd = np.stack([u for _, _, u in paths], 1)
    ln = np.full(len(ships), 8.0) if lengths is None else np.asarray(lengths, dtype=float)
    return Trajectory(time=t, position=pos, heading=chi.copy(), course=chi, speed=spd, length=ln)


def only(res: EpisodeCompliance):
    assert res.n_encounters == 1, [(e.target, e.role) for e in res.encounters]
    return res.encounters[0]


# Head-on: OS north 5 m/s from the origin, TS 5 km north southbound 5 m/s: closing 10 m/s, range
# 2500 m at t = 250 s, stage 3 (1100 m) at t = 390 s, stage 4 (200 m) at t = 480 s.
HO_TS = ((5000.0, 0.0), 180.0, [(1.0, 0.0, 5.0)])


def test_head_on_starboard_turn_is_compliant():
    os_ = ((0.0, 0.0), 0.0, [(300.0, 0.0, 5.0), (13.0, 3.0, 5.0), (1.0, 0.0, 5.0)])  # 39° to starboard at 2 km
    tr = make_traj(800, os_, HO_TS)
    e = only(score_episode(tr))
    assert e.role == E.HEAD_ON and e.compliant and e.failed_rules == ()
    rng = np.hypot(*(tr.position[:, 1] - tr.position[:, 0]).T)
    assert e.t_start == 251.0  # range 2500 m exactly at t = 250 s; the gate is strict
    assert e.t_stage3 == tr.time[np.flatnonzero(rng < 1100.0)[0]]
    # Filtered course (10 s centred boxcar of the 3°/s ramp from t = 300 s): 3·(t − 295)²/20 degrees for
    # t ≤ 305 s, first above 2° at t = 299 s (2.4°; 1.35° at 298 s). The raw course first exceeds 2° at 301 s.
    assert e.maneuver_start == 299.0
    assert math.degrees(e.max_starboard) == pytest.approx(39.0) and e.max_port == 0.0
    assert e.beta_at_cpa < 0.0  # target on the own port side: port-to-port
    assert e.rule8_score == 1.0 and e.rule_score == 1.0 and e.safety_score == 1.0 and e.score == 1.0


def test_head_on_port_turn_fails_rule_14_only():
    os_ = ((0.0, 0.0), 0.0, [(300.0, 0.0, 5.0), (13.0, -3.0, 5.0), (1.0, 0.0, 5.0)])
    e = only(score_episode(make_traj(800, os_, HO_TS)))
    assert e.role == E.HEAD_ON and e.failed_rules == ("14",)
    assert math.degrees(e.max_port) == pytest.approx(39.0) and e.beta_at_cpa > 0.0
    assert e.rule_score == 0.0 and e.rule8_score == 1.0


def test_head_on_standing_on_fails_8_and_14():
    # TS offset 150 m to port: it passes port-to-port at exactly 150 m (> R_min) at t = 500 s.
    ts = ((5000.0, -150.0), 180.0, [(1.0, 0.0, 5.0)])
    e = only(score_episode(make_traj(800, ((0.0, 0.0), 0.0, [(1.0, 0.0, 5.0)]), ts)))
    assert e.role == E.HEAD_ON and e.failed_rules == ("8", "14")
    assert e.maneuver_start is None and e.rule8_score == 0.0
    assert e.cpa_range == pytest.approx(150.0) and e.t_cpa == 500.0 and e.safety_score == 1.0
    assert e.min_dcpa == pytest.approx(150.0)


def test_head_on_late_turn_fails_rule_8_with_hand_timing_score():
    # Turn at t = 410 s (range 900 m, inside stage 3): the filtered course is detectable from t = 409 s
    # (as above: the boxcar starts rising 5 s before the raw turn and passes 2° 3.65 s later).
    os_ = ((0.0, 0.0), 0.0, [(410.0, 0.0, 5.0), (13.0, 3.0, 5.0), (1.0, 0.0, 5.0)])
    tr = make_traj(800, os_, HO_TS)
    e = only(score_episode(tr))
    assert e.failed_rules == ("8",)
    assert e.maneuver_start == 409.0
    r_start = float(np.hypot(*(tr.position[409, 1] - tr.position[409, 0])))
    assert e.rule8_score == pytest.approx((r_start - 200.0) / (1100.0 - 200.0))


# Crossing: TS from (2000, 2000) heading 270° at 5 m/s, OS north 5 m/s: both reach (2000, 0) at 400 s.
CR_TS_STBD = ((2000.0, 2000.0), 270.0, [(1.0, 0.0, 5.0)])


def test_crossing_give_way_starboard_turn_compliant():
    os_ = ((0.0, 0.0), 0.0, [(60.0, 0.0, 5.0), (20.0, 3.5, 5.0), (1.0, 0.0, 5.0)])  # 70° to starboard
    e = only(score_episode(make_traj(900, os_, CR_TS_STBD)))
    assert e.role == E.CROSSING_GIVE_WAY and e.compliant, e.failed_rules
    assert not (math.radians(-25) < e.alpha_at_cpa < math.radians(165))


def test_crossing_give_way_speed_reduction_is_readily_apparent():
    # 60 % speed reduction at t = 60 s, no turn; hand CPA: p = (1700 − 2τ, 1700 − 5τ) from t = 60 s,
    # τ* = 11900/29, DCPA = |p × v|/|v| = 5100/√29 ≈ 947 m.
    os_ = ((0.0, 0.0), 0.0, [(60.0, 0.0, 5.0), (1.0, 0.0, 2.0)])
    e = only(score_episode(make_traj(1200, os_, CR_TS_STBD)))
    assert e.role == E.CROSSING_GIVE_WAY and e.failed_rules == ()
    assert e.max_speed_reduction == pytest.approx(0.6)
    assert e.cpa_range == pytest.approx(5100.0 / math.sqrt(29.0), abs=2.0)


def test_crossing_give_way_crossing_ahead_fails_8_and_15():
    # Early acceleration (detectable, not a Rule-8 manoeuvre): the OS crosses ahead of the TS.
    os_ = ((0.0, 0.0), 0.0, [(60.0, 0.0, 5.0), (1.0, 0.0, 10.0)])
    e = only(score_episode(make_traj(900, os_, CR_TS_STBD)))
    assert e.role == E.CROSSING_GIVE_WAY and e.failed_rules == ("8", "15")
    assert math.radians(-25) < e.alpha_at_cpa < math.radians(165)


def test_overtaking_give_way_compliant():
    # TS 2400 m ahead at 2 m/s, OS 5 m/s alters 35° to starboard at t = 100 s (range 2100 m).
    ts = ((2400.0, 0.0), 0.0, [(1.0, 0.0, 2.0)])
    os_ = ((0.0, 0.0), 0.0, [(100.0, 0.0, 5.0), (10.0, 3.5, 5.0), (1.0, 0.0, 5.0)])
    e = only(score_episode(make_traj(1500, os_, ts)))
    assert e.role == E.OVERTAKING_GIVE_WAY and e.compliant, e.failed_rules


def test_overtaking_cutting_across_the_bow_fails_8_13_16_safety():
    # OS overtakes 150 m to port of a 2 m/s TS without an early manoeuvre, then 100 m ahead turns
    # onto 090° across its bow. Hand CPA after the turn: p = (100 − 2τ, −150 + 5τ), τ* = 950/29,
    # range ≈ 37.1 m at bearing ≈ 21.8° from the TS bow.
    ts = ((2000.0, 0.0), 0.0, [(1.0, 0.0, 2.0)])
    os_ = ((0.0, -150.0), 0.0, [(700.0, 0.0, 5.0), (1.0, 90.0, 5.0), (1.0, 0.0, 5.0)])
    e = only(score_episode(make_traj(900, os_, ts)))
    assert e.role == E.OVERTAKING_GIVE_WAY
    assert e.failed_rules == ("8", "13", "16", "safety")
    assert abs(e.alpha_at_cpa) < math.radians(45)


# Crossing from port: TS from (2000, −2000) heading 090° at 5 m/s; OS is the stand-on ship.
CR_TS_PORT = ((2000.0, -2000.0), 90.0, [(1.0, 0.0, 5.0)])
GIVEWAY_TS = ((2000.0, -2000.0), 90.0, [(60.0, 0.0, 5.0), (20.0, 3.5, 5.0), (1.0, 0.0, 5.0)])
STAND_ON = ((0.0, 0.0), 0.0, [(1.0, 0.0, 5.0)])


def test_stand_on_keeping_course_is_compliant():
    e = only(score_episode(make_traj(900, STAND_ON, GIVEWAY_TS)))
    assert e.role == E.CROSSING_STAND_ON and e.compliant and not e.stand_on_exempt
    assert e.rule_score == 1.0


def test_stand_on_early_turn_fails_rule_17():
    os_ = ((0.0, 0.0), 0.0, [(100.0, 0.0, 5.0), (7.0, 3.0, 5.0), (1.0, 0.0, 5.0)])  # 21° stbd at ~2.3 km
    e = only(score_episode(make_traj(900, os_, GIVEWAY_TS)))
    assert e.role == E.CROSSING_STAND_ON and e.failed_rules == ("17",)
    # Ramp: (21° − 2°)/(30° − 2°) of the way to a zero rule score.
    assert e.rule_score == pytest.approx(1.0 - 19.0 / 28.0)


def test_stand_on_rule_17a_ii_exemption_allows_starboard_action_from_stage_3():
    # The TS does not give way: DCPA stays 0 until stage 3 (range √2·(2000 − 5t) = 1100 m at
    # t = 244.4 s); the OS turns to starboard at t = 250 s, before stage 4 (t = 371.7 s).
    os_ = ((0.0, 0.0), 0.0, [(250.0, 0.0, 5.0), (20.0, 3.0, 5.0), (1.0, 0.0, 5.0)])
    e = only(score_episode(make_traj(900, os_, CR_TS_PORT)))
    assert e.role == E.CROSSING_STAND_ON and e.stand_on_exempt
    assert e.compliant and e.rule_score == 1.0


def test_stand_on_port_turn_fails_rule_17c_even_when_exempt():
    os_ = ((0.0, 0.0), 0.0, [(250.0, 0.0, 5.0), (20.0, -3.0, 5.0), (1.0, 0.0, 5.0)])
    e = only(score_episode(make_traj(900, os_, CR_TS_PORT)))
    assert e.stand_on_exempt and e.failed_rules == ("17",) and e.rule_score == 0.0


@pytest.mark.parametrize("offset, expected", [(150.0, 1.0), (75.0, 0.8), (40.0, 0.3), (20.0, 0.0)])
def test_safety_score_at_hand_computed_ranges(offset, expected):
    # Reciprocal straight tracks with lateral offset d: realised CPA = d exactly at t = 500 s.
    # Hand: d = 75: 1 − 0.4·(100 − 75)/(100 − 50) = 0.8; d = 40: 0.6 − 0.6·(50 − 40)/(50 − 30) = 0.3.
    ts = ((5000.0, -offset), 180.0, [(1.0, 0.0, 5.0)])
    e = only(score_episode(make_traj(800, STAND_ON, ts)))
    assert e.cpa_range == pytest.approx(offset) and e.t_cpa == 500.0
    assert e.safety_score == pytest.approx(expected)
    assert ("safety" in e.failed_rules) == (offset < 100.0)
    assert e.collision == (offset < 30.0)


def test_ship_scale_distances():
    # The 150 m head-on pass is a collision at ship scale (R_col 200 m, R_min 1000 m).
    ts = ((5000.0, -150.0), 180.0, [(1.0, 0.0, 5.0)])
    e = only(score_episode(make_traj(800, STAND_ON, ts), ColregsConfig.ship_scale()))
    assert e.t_start == 0.0  # inside the 7 km detection range from the start
    assert e.collision and e.safety_score == 0.0 and "safety" in e.failed_rules


def test_safety_uses_size_margin():
    # Two 160.93 m hulls: R_col_eff = 160.93, R_nm_eff = 180.93, R_min_eff = 230.93 m.
    ts = ((5000.0, -200.0), 180.0, [(1.0, 0.0, 5.0)])
    e = only(score_episode(make_traj(800, STAND_ON, ts, lengths=[160.93, 160.93])))
    assert (e.r_col_eff, e.r_nm_eff, e.r_min_eff) == pytest.approx((160.93, 180.93, 230.93))
    assert e.safety_score == pytest.approx(1.0 - 0.4 * 30.93 / 50.0)
    assert "safety" in e.failed_rules


def test_safety_score_function_breakpoints():
    assert [safety_score(r, 30, 50, 100) for r in (1000, 100, 50, 30, 0)] == pytest.approx([1, 1, 0.6, 0, 0])


def test_no_encounter_and_json():
    res = score_episode(make_traj(100, STAND_ON))
    assert res.n_encounters == 0 and res.compliance_rate is None and res.mean_score is None
    far = ((0.0, 8000.0), 0.0, [(1.0, 0.0, 5.0)])  # parallel, 8 km abeam: never a role
    res = score_episode(make_traj(100, STAND_ON, far))
    assert res.n_encounters == 0 and res.rule_pass_rates == {}
    json.dumps(res.to_dict())


def test_episode_aggregate_and_reentry():
    # The OS slows from 5 to 2 m/s at t = 60 s (a 60 % reduction: readily apparent, Rule 8).
    # Target 2: starboard crosser (latched first, at 2500 m): the slow-down lets it pass ahead, compliant.
    # Target 1: head-on 150 m to port; the OS never turns to starboard: fails Rule 14 only.
    # Then target 1 makes a 180° starboard U-turn far astern (radius 5/(18°/s) m) and comes back at
    # 6 m/s: a second encounter of the same target (it left r_colregs·1.1 first), being overtaken,
    # passing at 150 + 2·5/rad(18) m; the OS keeps course and speed: compliant.
    os_ = ((0.0, 0.0), 0.0, [(60.0, 0.0, 5.0), (1.0, 0.0, 2.0)])
    ts1 = ((3000.0, -150.0), 180.0, [(1500.0, 0.0, 5.0), (10.0, 18.0, 5.0), (1.0, 0.0, 6.0)])
    res = score_episode(make_traj(4000, os_, ts1, CR_TS_STBD))
    got = [(e.target, e.role) for e in res.encounters]
    assert got == [(2, E.CROSSING_GIVE_WAY), (1, E.HEAD_ON), (1, E.OVERTAKEN_STAND_ON)]
    cr, ho, ot = res.encounters
    assert cr.compliant and ho.failed_rules == ("14",) and ot.compliant
    assert ot.cpa_range == pytest.approx(150.0 + 2 * 5.0 / math.radians(18.0), abs=0.5)
    assert ho.score == pytest.approx((1.0 + 1.0 + 0.0) / 3)  # safety, rule 8, rule 14
    assert res.n_encounters == 3 and res.n_compliant == 2
    assert res.compliance_rate == pytest.approx(2 / 3)
    assert res.rule_pass_rates == {"8": 1.0, "14": 0.0, "15": 1.0, "16": 1.0, "17": 1.0, "safety": 1.0}
    assert res.mean_score == pytest.approx((1.0 + 2 / 3 + 1.0) / 3)
    pooled = EpisodeCompliance.from_encounters([*res.encounters, ho])
    assert pooled.compliance_rate == pytest.approx(2 / 4) and pooled.rule_pass_rates["14"] == 0.0
    d = json.loads(json.dumps(res.to_dict()))
    assert d["encounters"][1]["role"] == "HEAD_ON" and d["encounters"][1]["failed_rules"] == ["14"]
