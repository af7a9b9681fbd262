"""Give-way verdicts and the continuous rule scores at points of each ramp, the Rule 14(c) band in the scorer, and
the episode aggregates of the continuous scores. Trajectories and hand geometry as in ``test_scoring.py``."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_scoring import CR_TS_STBD, HO_TS, STAND_ON, make_traj, only

from sb3_colregs.colregs import RULES, ColregsConfig, Encounter, EpisodeCompliance, contact_angle, score_episode
from sb3_colregs.colregs import relative_bearing as rel_brg

E = Encounter


def _head_on_turn(deg: float, t_turn: float = 300.0):
    """OS north 5 m/s, a starboard turn of ``deg`` at 3°/s from ``t_turn`` (range 2000 m at 300 s)."""
    return ((0.0, 0.0), 0.0, [(t_turn, 0.0, 5.0), (deg / 3.0, 3.0, 5.0), (1.0, 0.0, 5.0)])


def test_give_way_turn_of_15_degrees_fails_rule_8():
    # Head-on, 15° to starboard at 2 km: early, starboard (≥ 10°), port-to-port, safe — but not readily apparent
    # (< 30°). Rule-8 score = magnitude 15/30 × timing 1 = 0.5; encounter score (0.5 + 1 + 1)/3.
    e = only(score_episode(make_traj(800, _head_on_turn(15.0), HO_TS)))
    assert e.role == E.HEAD_ON and e.failed_rules == ("8",)
    assert math.degrees(e.max_starboard) == pytest.approx(15.0)
    assert e.rule_scores == {"8": pytest.approx(0.5), "14": 1.0, "safety": 1.0}
    assert e.score == pytest.approx(2.5 / 3.0)


@pytest.mark.parametrize("deg, rule8, rule14", [(6.0, 0.2, 0.6), (15.0, 0.5, 1.0), (24.0, 0.8, 1.0), (45.0, 1.0, 1.0)])
def test_rule_8_and_14_ramps(deg, rule8, rule14):
    # Rule 8 magnitude = min(1, Δχ/30°); Rule 14 = min(1, starboard/10°) with port-to-port kept. The 6° turn starts
    # at 260 s (earlier, so that the passing stays port-to-port and outside R_min).
    e = only(score_episode(make_traj(800, _head_on_turn(deg, 260.0 if deg < 10 else 300.0), HO_TS)))
    assert e.role == E.HEAD_ON and e.beta_at_cpa < 0.0
    assert e.rule_scores["8"] == pytest.approx(rule8)
    assert e.rule_scores["14"] == pytest.approx(rule14)
    assert ("8" in e.failed_rules) == (deg < 30.0) and ("14" in e.failed_rules) == (deg < 10.0)


def test_speed_reduction_ramp():
    # Crossing give-way slowing from 5 to 3.5 m/s at 60 s: reduction 30 % of U0, magnitude 0.3/0.5 = 0.6, not
    # readily apparent (< 50 %): Rule 8 fails, 15 and 16 pass.
    os_ = ((0.0, 0.0), 0.0, [(60.0, 0.0, 5.0), (1.0, 0.0, 3.5)])
    e = only(score_episode(make_traj(1200, os_, CR_TS_STBD)))
    assert e.role == E.CROSSING_GIVE_WAY and e.failed_rules == ("8",)
    assert e.max_speed_reduction == pytest.approx(0.3)
    assert e.rule_scores == {"8": pytest.approx(0.6), "15": 1.0, "16": 1.0, "safety": 1.0}


def test_late_give_way_turn_timing_ramp_scores_rules_8_and_16():
    # Crossing give-way, 70° to starboard from 280 s (inside stage 3, 1100 m at 245 s): the manoeuvre is dated
    # at the first sample where the filtered course exceeds 2°; timing = (range there − 200)/(1100 − 200), which
    # is both the Rule-16 score and (× magnitude 1) the Rule-8 score.
    os_ = ((0.0, 0.0), 0.0, [(280.0, 0.0, 5.0), (20.0, 3.5, 5.0), (1.0, 0.0, 5.0)])
    tr = make_traj(1200, os_, CR_TS_STBD)
    e = only(score_episode(tr))
    assert e.failed_rules == ("8", "16")
    # 3.5°/s ramp from 280 s through the 10 s boxcar: 3.5 (t − 275)²/20 > 2 ⇔ t − 275 > 3.38 s → t = 279 s.
    assert e.maneuver_start == 279.0
    r = float(np.hypot(*(tr.position[279, 1] - tr.position[279, 0])))
    timing = (r - 200.0) / 900.0
    assert e.rule_scores["16"] == pytest.approx(timing) and e.rule_scores["8"] == pytest.approx(timing)


# The audit's near-reciprocal target: on the own port bow (β ≈ 345°), seeing the OS on its port bow (α ≈ 354°),
# course 171° (9° from reciprocal), both 5 m/s, from 2600 m: straight tracks, so the realised CPA is the DCPA,
# 273.35 m · 2600/1500 = 473.8 m (test_classify.py has the hand DCPA at 1500 m).
_B0 = math.radians(-15.0)
NEAR_RECIPROCAL = ((2600.0 * math.cos(_B0), 2600.0 * math.sin(_B0)), 171.0, [(1.0, 0.0, 5.0)])


def test_near_reciprocal_target_is_scored_head_on():
    tr = make_traj(800, STAND_ON, NEAR_RECIPROCAL)
    e = only(score_episode(tr))
    assert e.role == E.HEAD_ON and e.head_on_doubt
    i0 = int(np.flatnonzero(tr.time == e.t_start)[0])
    beta = math.degrees(rel_brg(tr.position[i0, 0], tr.course[i0, 0], tr.position[i0, 1]))
    alpha = math.degrees(contact_angle(tr.position[i0, 0], tr.position[i0, 1], tr.course[i0, 1]))
    assert 341.0 <= beta <= 348.0 and 351.0 <= alpha <= 356.0  # inside the audit's band at the latch
    assert e.cpa_range == pytest.approx(473.8, abs=0.1)
    # Holding course is no Rule-14 action: 8 and 14 fail (safe passing at 474 m).
    assert e.failed_rules == ("8", "14")
    # Without the band (θ_doubt = θ_HO) the same target never gets a role.
    assert score_episode(tr, ColregsConfig(theta_ho_doubt=math.radians(12.0))).n_encounters == 0


def test_near_reciprocal_target_starboard_turn_is_compliant():
    # "Assume head-on and act accordingly": 35° to starboard at 40–50 s passes port to port, compliant.
    os_ = ((0.0, 0.0), 0.0, [(40.0, 0.0, 5.0), (10.0, 3.5, 5.0), (1.0, 0.0, 5.0)])
    e = only(score_episode(make_traj(800, os_, NEAR_RECIPROCAL)))
    assert e.role == E.HEAD_ON and e.head_on_doubt and e.compliant
    assert e.beta_at_cpa < 0.0 and e.score == 1.0


def test_clear_head_on_is_not_flagged_doubt():
    e = only(score_episode(make_traj(800, _head_on_turn(39.0), HO_TS)))
    assert e.role == E.HEAD_ON and not e.head_on_doubt


def test_episode_aggregates_of_the_continuous_scores():
    # Two encounters: the 15° head-on turn (8: 0.5, 14: 1, safety: 1; fails 8) and a compliant 70° crossing
    # give-way (8, 15, 16, safety all 1).
    ho = only(score_episode(make_traj(800, _head_on_turn(15.0), HO_TS)))
    cr = only(score_episode(make_traj(900, ((0.0, 0.0), 0.0, [(60.0, 0.0, 5.0), (20.0, 3.5, 5.0), (1.0, 0.0, 5.0)]),
                                      CR_TS_STBD)))
    res = EpisodeCompliance.from_encounters([ho, cr])
    assert res.compliance_rate == 0.5
    assert res.mean_score == pytest.approx((2.5 / 3.0 + 1.0) / 2.0)
    assert res.rule_failures == {r: int(r == "8") for r in RULES}
    assert res.rule_mean_scores == pytest.approx({"8": 0.75, "14": 1.0, "15": 1.0, "16": 1.0, "safety": 1.0})
    d = res.to_dict()
    assert d["rule_failures"]["8"] == 1 and d["encounters"][0]["rule_scores"]["8"] == pytest.approx(0.5)
    assert d["encounters"][0]["overridden_by"] == [] and d["encounters"][0]["head_on_doubt"] is False
    empty = EpisodeCompliance.from_encounters([])
    assert empty.mean_score is None and empty.rule_failures == dict.fromkeys(RULES, 0) and empty.rule_mean_scores == {}
