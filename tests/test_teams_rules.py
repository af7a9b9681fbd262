"""Win / loss / draw rules of the team tasks on constructed episodes (ships placed by hand).

Every ship runs straight at a constant speed (initial speed = speed command, rudder 0), so the step at which a
capture radius, the zone, the strike radius or the escape circle is reached is computed by hand from
``distance(k) = d0 − closing_speed · k · dt``; the start distances are chosen 2–5 m off the exact boundaries so
that rounding cannot move the step.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sb3_colregs.teams import layout_from_ships, make_heuristic, make_team_env
from sb3_colregs.world.spec import TargetSpec

STOP = np.array([0.0, -1.0], dtype=np.float32)  # rudder 0, speed U_min = 0
SOUTH, NORTH = math.pi, 0.0
C = 3000.0


def _hold_action(speed: float, cap: float) -> np.ndarray:
    """Rudder 0 and the speed command ``speed`` (U_min = 0) for a ship with speed cap ``cap``."""
    return np.array([0.0, 2.0 * speed / cap - 1.0], dtype=np.float32)


def make_hold():
    """``hold_course`` without the neutral safety layer: straight ahead whatever comes."""
    return make_heuristic("hold_course", avoid_neutrals=False)


def _run(env, actions_fn, max_steps: int = 2000):
    """Step until the end; returns (steps, last rewards, terminations, truncations, infos)."""
    env.reset(seed=0)
    infos: dict = {}
    k = 0
    while env.agents:
        _obs, rew, term, trunc, infos = env.step(actions_fn(k))
        k += 1
        assert k <= max_steps
    return k, rew, term, trunc, infos


def test_area_defense_capture_of_the_last_attacker_is_a_win_at_the_hand_computed_step():
    # Attacker 1002 m north of a stopped defender, running south at 5 m/s: 1002 - 5k <= 150  <=>  k >= 170.4.
    layout = layout_from_ships("area_defense", blue=[(C, C, NORTH, 0.0)], red=[(C + 1002.0, C, SOUTH, 5.0)],
                               zone=((C - 1000.0, C), 300.0))
    env = make_team_env("area_defense", layout=layout, opponent="hold_course", time_limit=1000.0, window=1)
    steps, _rew, term, trunc, infos = _run(env, lambda k: {"defender_0": STOP})
    assert steps == 171
    info = infos["defender_0"]
    assert (info["outcome"], info["reason"]) == ("win", "opponents_out")
    assert term == {"defender_0": True} and trunc == {"defender_0": False}
    assert env.status == {"defender_0": "active", "attacker_0": "captured"}
    cfg = env.config
    assert info["reward_terms"]["objective"] == pytest.approx(cfg.r_win + cfg.c_capture)
    m = info["episode_metrics"]
    assert (m["win"], m["loss"], m["draw"], m["opponents_out"], m["team_lost"]) == (True, False, False, 1, 0)
    assert m["duration_s"] == pytest.approx(171.0)


def test_area_defense_breach_is_a_loss_at_the_hand_computed_step():
    # Attacker 1002 m from the zone centre, radius 300, at 5 m/s: 1002 - 5k <= 300  <=>  k >= 140.4.
    layout = layout_from_ships("area_defense", blue=[(C, C + 2000.0, NORTH, 0.0)],
                               red=[(C + 1002.0, C, SOUTH, 5.0)], zone=((C, C), 300.0))
    env = make_team_env("area_defense", layout=layout, opponent="hold_course", time_limit=1000.0, window=1)
    steps, _, term, _, infos = _run(env, lambda k: {"defender_0": STOP})
    assert steps == 141
    assert (infos["defender_0"]["outcome"], infos["defender_0"]["reason"]) == ("loss", "zone_breached")
    assert term["defender_0"]
    assert infos["defender_0"]["reward_terms"]["objective"] == pytest.approx(-env.config.r_loss)


def test_a_capture_in_the_step_of_the_breach_comes_first():
    # The attacker enters the zone (radius 300) at step 141 (1002 - 5k <= 300), at 297 m from the centre; the
    # defender 149 m north of the centre is then 148 m away (153 m a step before): captured in the same step.
    layout = layout_from_ships("area_defense", blue=[(C + 149.0, C, NORTH, 0.0)],
                               red=[(C + 1002.0, C, SOUTH, 5.0)], zone=((C, C), 300.0))
    env = make_team_env("area_defense", layout=layout, opponent="hold_course", time_limit=1000.0, window=1)
    steps, _, _, _, infos = _run(env, lambda k: {"defender_0": STOP})
    assert steps == 141
    assert (infos["defender_0"]["outcome"], infos["defender_0"]["reason"]) == ("win", "opponents_out")


def test_time_limit_is_a_draw_and_a_truncation():
    layout = layout_from_ships("area_defense", blue=[(C, C, NORTH, 0.0)], red=[(C + 2000.0, C, SOUTH, 0.0)],
                               zone=((C - 1000.0, C), 300.0))
    env = make_team_env("area_defense", layout=layout, opponent="hold_course", time_limit=37.0, window=1)
    steps, _, term, trunc, infos = _run(env, lambda k: {"defender_0": STOP})
    assert steps == 37
    assert (infos["defender_0"]["outcome"], infos["defender_0"]["reason"]) == ("draw", "time_limit")
    assert trunc == {"defender_0": True} and term == {"defender_0": False}


def test_escort_strike_is_a_loss_and_arrival_is_a_win():
    # Escorted ship north at 3 m/s, attacker 1000 m ahead running south at 5: 1000 - 8k <= 100  <=>  k >= 112.5.
    escorted = ((C - 1000.0, C, NORTH, 3.0), (C + 2000.0, C))
    layout = layout_from_ships("escort", blue=[(C - 1000.0, C + 1500.0, NORTH, 0.0)], red=[(C, C, SOUTH, 5.0)],
                               escorted=escorted)
    env = make_team_env("escort", layout=layout, opponent="hold_course", time_limit=1000.0, window=1)
    steps, _, _, _, infos = _run(env, lambda k: {"escort_0": STOP})
    assert steps == 113
    assert (infos["escort_0"]["outcome"], infos["escort_0"]["reason"]) == ("loss", "escorted_struck")
    # Arrival: 600 m to go at 3 m/s, arrival radius 100: 600 - 3k <= 100  <=>  k >= 166.7; the attacker is idle.
    escorted = ((C - 1000.0, C, NORTH, 3.0), (C - 400.0, C))
    layout = layout_from_ships("escort", blue=[(C - 1000.0, C + 1500.0, NORTH, 0.0)],
                               red=[(C, C + 2500.0, SOUTH, 0.0)], escorted=escorted)
    env = make_team_env("escort", layout=layout, opponent="hold_course", time_limit=1000.0, window=1)
    steps, _, _, _, infos = _run(env, lambda k: {"escort_0": STOP})
    assert steps == 167
    assert (infos["escort_0"]["outcome"], infos["escort_0"]["reason"]) == ("win", "escorted_arrived")


def test_pursuit_escape_is_a_loss_for_the_pursuers_and_a_win_for_the_evaders():
    # Evader 2 m north of the centre at 5 m/s, escape radius 1000: 2 + 5k >= 1000  <=>  k >= 199.6.
    kwargs = dict(blue=[(C - 1500.0, C, NORTH, 0.0)], red=[(C + 2.0, C, NORTH, 5.0)], escape=((C, C), 1000.0))
    layout = layout_from_ships("pursuit_evasion", **kwargs)
    env = make_team_env("pursuit_evasion", layout=layout, opponent="hold_course", time_limit=1000.0, window=1)
    steps, _, _, _, infos = _run(env, lambda k: {"pursuer_0": STOP})
    assert steps == 200
    assert (infos["pursuer_0"]["outcome"], infos["pursuer_0"]["reason"]) == ("loss", "evader_escaped")
    # The same episode with the evaders learning (the pursuer stopped by hold_course): a win for them.
    env = make_team_env("pursuit_evasion", layout=layout, learning_team="evaders", opponent="hold_course",
                        time_limit=1000.0, window=1)
    steps, _rew, _, _, infos = _run(env, lambda k: {"evader_0": _hold_action(5.0, 6.0)})
    assert steps == 200
    assert (infos["evader_0"]["outcome"], infos["evader_0"]["reason"]) == ("win", "evader_escaped")
    assert env.status["evader_0"] == "escaped"
    assert infos["evader_0"]["reward_terms"]["objective"] == pytest.approx(env.config.r_win)  # an escape is no loss


def _ramming_layout():
    """Pursuer A rams a stopped neutral 500 m ahead (contact 8.45 m: 500 - 5k < 8.45 <=> k >= 98.3) while pursuer
    B captures the only evader (642.5 - 5k <= 150 <=> k >= 98.5): both at step 99."""
    neutral = TargetSpec(name="neutral0", vessel_class="viknes830", north=C + 500.0, east=C, course=0.0, speed=0.0)
    return layout_from_ships("pursuit_evasion", blue=[(C, C, NORTH, 5.0), (C, C + 1000.0, NORTH, 5.0)],
                             red=[(C + 642.5, C + 1000.0, NORTH, 0.0)], neutrals=[neutral],
                             escape=((C, C + 500.0), 2000.0))


def test_ramming_a_neutral_is_not_a_win_even_when_the_last_evader_is_captured_in_that_step():
    env = make_team_env("pursuit_evasion", layout=_ramming_layout(), opponent="hold_course", time_limit=1000.0,
                        window=1)
    go = _hold_action(5.0, 8.0)
    steps, _, _, _, infos = _run(env, lambda k: {"pursuer_0": go, "pursuer_1": go})
    assert steps == 99
    assert env.status == {"pursuer_0": "collided", "pursuer_1": "active", "evader_0": "captured"}
    info = infos["pursuer_0"]
    assert (info["outcome"], info["reason"]) == ("loss", "neutral_collision")
    assert info["reward_terms"]["safety"] == -env.config.reward.c_collision
    # One evader removed, one pursuer lost, the loss penalty.
    assert info["reward_terms"]["objective"] == pytest.approx(-env.config.r_loss)
    m = info["episode_metrics"]
    assert (m["collisions"], m["neutral_collisions"], m["win"], m["loss"]) == (1, 1, False, True)
    assert m["per_ship"][0]["neutral_collisions"] == 1 and m["per_ship"][1]["neutral_collisions"] == 0


def test_being_rammed_by_a_neutral_counts_too_and_an_opponent_ramming_one_is_a_win():
    # A neutral runs into a stopped defender: 402 - 5k < 8.45 <=> k >= 78.8.
    neutral = TargetSpec(name="n0", vessel_class="viknes830", north=C + 402.0, east=C, course=SOUTH, speed=5.0)
    layout = layout_from_ships("area_defense", blue=[(C, C, NORTH, 0.0)], red=[(C + 2500.0, C + 2000.0, SOUTH, 0.0)],
                               neutrals=[neutral], zone=((C - 1500.0, C), 300.0))
    env = make_team_env("area_defense", layout=layout, opponent="hold_course", time_limit=1000.0, window=1)
    steps, _, _, _, infos = _run(env, lambda k: {"defender_0": STOP})
    assert steps == 79
    assert (infos["defender_0"]["outcome"], infos["defender_0"]["reason"]) == ("loss", "neutral_collision")
    # The attacker, holding its course without the heuristics' neutral safety layer, rams a stopped neutral
    # (402 - 5k < 8.45): a win for the defenders.
    neutral = TargetSpec(name="n0", vessel_class="viknes830", north=C + 1600.0, east=C + 2000.0, course=0.0,
                         speed=0.0)
    layout = layout_from_ships("area_defense", blue=[(C, C, NORTH, 0.0)], red=[(C + 2002.0, C + 2000.0, SOUTH, 5.0)],
                               neutrals=[neutral], zone=((C - 1500.0, C), 300.0))
    env = make_team_env("area_defense", layout=layout, opponent=make_hold(),
                        time_limit=1000.0, window=1)
    steps, _, _, _, infos = _run(env, lambda k: {"defender_0": STOP})
    assert steps == math.ceil((402.0 - 8.45) / 5.0)
    assert (infos["defender_0"]["outcome"], infos["defender_0"]["reason"]) == ("win", "neutral_collision")
    assert infos["defender_0"]["episode_metrics"]["opponent_neutral_collisions"] == 1


def test_both_teams_out_of_play_is_a_draw_and_a_lone_team_out_is_a_loss():
    # Two ships head-on at 5 m/s each, 402 m apart, capture radius below the contact distance: they collide
    # (402 - 10k < 8.45 <=> k >= 39.4) and both are out of play in the same step.
    layout = layout_from_ships("pursuit_evasion", blue=[(C, C, NORTH, 5.0)], red=[(C + 402.0, C, SOUTH, 5.0)],
                               escape=((C, C), 2000.0))
    env = make_team_env("pursuit_evasion", layout=layout, opponent=make_hold(), capture_radius=1.0,
                        time_limit=1000.0, window=1)
    go = _hold_action(5.0, 8.0)
    steps, _, _, _, infos = _run(env, lambda k: {"pursuer_0": go})
    assert steps == 40
    assert (infos["pursuer_0"]["outcome"], infos["pursuer_0"]["reason"]) == ("draw", "both_out")
    assert env.status == {"pursuer_0": "collided", "evader_0": "collided"}


def test_stepping_after_the_end_and_bad_actions_raise():
    layout = layout_from_ships("area_defense", blue=[(C, C, NORTH, 0.0)], red=[(C + 2000.0, C, SOUTH, 0.0)],
                               zone=((C - 1000.0, C), 300.0))
    env = make_team_env("area_defense", layout=layout, opponent="hold_course", time_limit=2.0, window=1)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="unknown agent"):
        env.step({"attacker_0": STOP})
    with pytest.raises(ValueError, match=r"actions\['defender_0'\]"):
        env.step({"defender_0": np.array([np.nan, 0.0])})
    env.step({"defender_0": STOP})
    env.step({"defender_0": STOP})
    assert env.agents == []
    with pytest.raises(RuntimeError, match="reset"):
        env.step({"defender_0": STOP})


def test_reward_terms_of_a_straight_closing_step_by_hand():
    # A pursuer at 5 m/s straight at a stopped evader 1002 m ahead, no neutrals: each step closes 5 m, so the
    # efficiency term is progress / progress_scale = 0.5 with no rudder, no acceleration and no energy weight;
    # safety and compliance are 0 (no neutral), the objective 0 until the capture.
    layout = layout_from_ships("pursuit_evasion", blue=[(C, C, NORTH, 5.0)], red=[(C + 1002.0, C, NORTH, 0.0)],
                               escape=((C, C), 2500.0))
    env = make_team_env("pursuit_evasion", layout=layout, opponent="hold_course", time_limit=1000.0, window=1)
    env.reset(seed=0)
    rc = env.config.reward
    go = _hold_action(5.0, 8.0)
    for _ in range(5):
        _, rew, _, _, infos = env.step({"pursuer_0": go})
        terms = infos["pursuer_0"]["reward_terms"]
        assert terms == {"safety": 0.0, "compliance": 0.0, "efficiency": pytest.approx(5.0 / rc.progress_scale),
                         "objective": 0.0}
        assert rew["pursuer_0"] == pytest.approx(rc.gamma * 5.0 / rc.progress_scale)
