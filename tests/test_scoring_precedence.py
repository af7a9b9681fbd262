"""Precedence of concurrent encounters (Rule 2(b)): a give-way manoeuvre for A suspends the stand-on duty towards B
from its start until A is past and clear, when A's predicted CPA at the start of the manoeuvre was not later than B's.

Own ship (OS) north at 5 m/s from the origin. A crosses from starboard (from (2000, 2000) heading 270°, 5 m/s): the
OS gives way. B crosses from port (from (2000, −2000) heading 090°, 5 m/s) and never gives way: the OS is the
stand-on ship. All three would meet at (2000, 0) at t = 400 s (the Imazu case-11 pattern). Both roles latch at
t = 47 s (first sample inside the 2500 m detection range: √2 (2000 − 5t) < 2500 ⇔ t > 46.4 s).
"""

from __future__ import annotations

import math

import pytest
from test_scoring import make_traj

from sb3_colregs.colregs import ColregsConfig, Encounter, score_episode

E = Encounter
A = ((2000.0, 2000.0), 270.0, [(1.0, 0.0, 5.0)])
B = ((2000.0, -2000.0), 90.0, [(1.0, 0.0, 5.0)])
# Give way to A: 70° to starboard at 60–80 s (3.5°/s), then hold 070°.
GIVE_WAY_TO_A = ((0.0, 0.0), 0.0, [(60.0, 0.0, 5.0), (20.0, 3.5, 5.0), (1.0, 0.0, 5.0)])


def _by_target(res):
    return {e.target: e for e in res.encounters}


def test_give_way_turn_for_a_does_not_fail_rule_17_towards_b():
    res = score_episode(make_traj(1500, GIVE_WAY_TO_A, A, B))
    enc = _by_target(res)
    a, b = enc[1], enc[2]
    assert (a.role, b.role) == (E.CROSSING_GIVE_WAY, E.CROSSING_STAND_ON)
    assert a.t_start == b.t_start == 47.0
    assert a.compliant  # 70° early, passes astern of A
    # A's window is [59 s, 264 s): the manoeuvre is detected at 59 s (filtered 3.5°/s ramp from 60 s:
    # 3.5 (t − 55)²/20 > 2° ⇔ t > 58.4 s), when both predicted CPAs lie 341 s ahead (a tie gives precedence), and
    # A is past and clear at 264 s. B's duty runs to its CPA at 1165 s: judged are 47–54 s (straight, up to 5 s
    # before the window) and from 264 + 5 s on, where the OS holds 070°, the course she had when A was cleared.
    assert a.maneuver_start == 59.0 and a.t_end == 264.0 and b.t_cpa == 1165.0
    assert b.overridden_by == (1,)
    assert b.compliant and b.failed_rules == ()
    assert b.stand_on_course_dev == pytest.approx(0.0, abs=1e-9) and b.rule_scores["17"] == 1.0
    assert res.n_compliant == res.n_encounters == 2


def test_without_a_the_same_turn_fails_rule_17_towards_b():
    # B alone: the same 70° turn is a stand-on ship's course change before stage 3 (17(a)(i)); score 0 (≥ 30°).
    e = score_episode(make_traj(1500, GIVE_WAY_TO_A, B)).encounters[0]
    assert e.role == E.CROSSING_STAND_ON and e.overridden_by == ()
    assert e.failed_rules == ("17",)
    assert math.degrees(e.stand_on_course_dev) == pytest.approx(70.0)
    assert e.rule_scores["17"] == 0.0


def test_the_precedence_ends_when_a_is_past_and_clear():
    # After A is cleared (264 s) the OS turns back to 000° at 380–400 s while B's duty still runs (B's stage 4 is
    # never reached; its CPA is at 655 s): that return is a new 70° alteration towards B, judged against the
    # 070° held from 269 s on.
    os_ = ((0.0, 0.0), 0.0, [(60.0, 0.0, 5.0), (20.0, 3.5, 5.0), (300.0, 0.0, 5.0), (20.0, -3.5, 5.0),
                             (1.0, 0.0, 5.0)])
    enc = _by_target(score_episode(make_traj(1500, os_, A, B)))
    assert enc[1].compliant
    b = enc[2]
    assert b.overridden_by == (1,) and b.t_cpa == 655.0
    assert b.failed_rules == ("17",)
    assert math.degrees(b.stand_on_course_dev) == pytest.approx(70.0)


def test_safety_towards_b_is_never_suspended():
    # The OS "gives way" to A by slowing to 4.7 m/s at t = 60 s (not readily apparent: Rule 8 fails for A). The
    # speed change towards B is suspended while A is latched, but the realised CPA with B is judged as always.
    # Hand CPA with B from t = 60 s: p(t) = (1982 − 4.7 t, −2000 + 5 t), v = (−4.7, 5); DCPA = |1982·5 −
    # (−2000)(−4.7)| / |v| = 510 / 6.8622 = 74.32 m at t* = 19315.4 / 47.09 = 410.2 s (A is B's mirror image).
    os_ = ((0.0, 0.0), 0.0, [(60.0, 0.0, 5.0), (1.0, 0.0, 4.7)])
    enc = _by_target(score_episode(make_traj(1500, os_, A, B)))
    b = enc[2]
    assert b.role == E.CROSSING_STAND_ON and b.overridden_by == (1,)
    assert b.cpa_range == pytest.approx(510.0 / math.hypot(4.7, 5.0), abs=0.05) and b.t_cpa == 410.0
    assert b.failed_rules == ("safety",)
    assert b.safety_score == pytest.approx(1.0 - 0.4 * (100.0 - b.cpa_range) / 50.0)
    assert enc[1].failed_rules == ("8", "safety")
    # Without A the 0.3 m/s speed change fails Rule 17 towards B too: score 1 − (0.3 − 0.2)/(2.5 − 0.2).
    alone = score_episode(make_traj(1500, os_, B)).encounters[0]
    assert alone.failed_rules == ("17", "safety")
    assert alone.rule_scores["17"] == pytest.approx(1.0 - 0.1 / 2.3)


def test_give_way_roles_are_not_affected_by_other_encounters():
    # The give-way encounter with A scores the same with and without B.
    with_b = _by_target(score_episode(make_traj(1500, GIVE_WAY_TO_A, A, B)))[1]
    alone = score_episode(make_traj(1500, GIVE_WAY_TO_A, A)).encounters[0]
    assert with_b.failed_rules == alone.failed_rules and with_b.rule_scores == alone.rule_scores
    assert with_b.overridden_by == ()


def test_unfiltered_scoring_keeps_the_precedence():
    # The precedence does not depend on the filter (W = 0: no margins either).
    enc = _by_target(score_episode(make_traj(1500, GIVE_WAY_TO_A, A, B), ColregsConfig(course_filter_window=0.0)))
    assert enc[2].compliant and enc[2].overridden_by == (1,)


def test_no_precedence_for_a_give_way_target_whose_cpa_comes_later():
    # A is now a slow ship 1500 m ahead (2 m/s, 30 m to starboard of the track): the OS overtakes it and alters
    # 30° to starboard at 60 s — early, compliant for A. But then A's predicted CPA lies (1500 − 3·59)/3 ≈ 441 s
    # ahead and B's ≈ 341 s: the stand-on duty towards B is the more pressing one, nothing made the departure
    # necessary (Rule 2(b)), and the turn fails Rule 17 towards B.
    slow_a = ((1500.0, 30.0), 0.0, [(1.0, 0.0, 2.0)])
    os_ = ((0.0, 0.0), 0.0, [(60.0, 0.0, 5.0), (10.0, 3.0, 5.0), (1.0, 0.0, 5.0)])
    enc = _by_target(score_episode(make_traj(1500, os_, slow_a, B)))
    a, b = enc[1], enc[2]
    assert a.role == E.OVERTAKING_GIVE_WAY and a.compliant
    assert b.role == E.CROSSING_STAND_ON and b.overridden_by == ()
    assert b.failed_rules == ("17",)
    assert math.degrees(b.stand_on_course_dev) == pytest.approx(30.0) and b.rule_scores["17"] == 0.0
