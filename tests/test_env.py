"""ColregsNav environments: API conformance, determinism, observation windows, reward terms, episode ends."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import sb3_colregs  # noqa: F401  (registers the envs)
from sb3_colregs.colregs import Encounter
from sb3_colregs.envs.nav import ColregsNavEnv
from sb3_colregs.world.spec import IslandSpec, OwnShipSpec, ScenarioSpec, TargetSpec

ENV_IDS = ["ColregsNav-v0", "ColregsStatic-v0", "ColregsDynamic-v0", "ColregsCrossing-v0", "ColregsImazu-v0"]


def _two_ship(ts_north: float, ts_east: float, ts_course_deg: float, ts_speed: float = 5.0,
              time_limit: float | None = None) -> ScenarioSpec:
    """Open water, own ship at (1000, 5000) heading north at 5 m/s towards (9000, 5000), one target."""
    return ScenarioSpec(
        name="two_ship",
        own_ship=OwnShipSpec(start=(1000.0, 5000.0), heading=0.0, speed=5.0, goal=(9000.0, 5000.0)),
        targets=[TargetSpec("ts", "viknes830", ts_north, ts_east, math.radians(ts_course_deg), ts_speed)],
        time_limit=time_limit,
    )


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_env_checkers(env_id):
    env = gym.make(env_id)
    gym_check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(gym.make(env_id).unwrapped, warn=True)


def _rollout(env, seed, actions):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    rewards = []
    for a in actions:
        obs, r, term, trunc, _ = env.step(a)
        out.append(obs)
        rewards.append(r)
        if term or trunc:
            break
    return out, rewards


def test_same_seed_same_episode_bit_for_bit():
    actions = np.random.default_rng(0).uniform(-1, 1, (60, 2))
    a, ra = _rollout(gym.make("ColregsCrossing-v0"), 3, actions)
    b, rb = _rollout(gym.make("ColregsCrossing-v0"), 3, actions)
    assert ra == rb
    for oa, ob in zip(a, b):
        for key in oa:
            np.testing.assert_array_equal(oa[key], ob[key])
    c, _ = _rollout(gym.make("ColregsCrossing-v0"), 4, actions)
    assert not np.array_equal(a[0]["nodes"], c[0]["nodes"])


def test_window_padding_sliding_and_fresh_arrays():
    env = gym.make("ColregsCrossing-v0").unwrapped
    obs0, _ = env.reset(seed=1)
    k = env.config.window
    for val in obs0.values():
        assert val.shape[0] == k
        for j in range(1, k):  # reset: k copies of the first frame
            np.testing.assert_array_equal(val[j], val[0])
    keep = {key: val.copy() for key, val in obs0.items()}
    obs1, *_ = env.step(np.array([0.3, 0.0]))
    obs2, *_ = env.step(np.array([0.3, 0.0]))
    for key in obs0:
        np.testing.assert_array_equal(obs0[key], keep[key])  # earlier observations are not overwritten
        np.testing.assert_array_equal(obs1[key][:-1], obs0[key][1:])  # the window slides by one frame
        np.testing.assert_array_equal(obs2[key][:-1], obs1[key][1:])
        assert not np.shares_memory(obs1[key], obs2[key])
    obs2["nodes"][:] = 123.0  # a user writing into an observation must not corrupt the env's window
    obs3, *_ = env.step(np.array([0.0, 0.0]))
    assert not np.any(obs3["nodes"] == 123.0)


def test_nan_action_rejected_and_state_unchanged():
    env = gym.make("ColregsCrossing-v0").unwrapped
    env.reset(seed=0)
    env.step(np.array([0.1, 0.2]))
    before = env.world.fleet.get_state().copy()
    t = env.world.time
    for bad in (np.array([np.nan, 0.0]), np.array([0.0, np.inf])):
        with pytest.raises(ValueError, match="finite"):
            env.step(bad)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(3))
    np.testing.assert_array_equal(env.world.fleet.get_state(), before)
    assert env.world.time == t


def test_out_of_range_action_is_clipped():
    a = gym.make("ColregsCrossing-v0").unwrapped
    b = gym.make("ColregsCrossing-v0").unwrapped
    a.reset(seed=5)
    b.reset(seed=5)
    oa, ra, *_ = a.step(np.array([7.0, -3.0]))
    ob, rb, *_ = b.step(np.array([1.0, -1.0]))
    assert ra == rb
    np.testing.assert_array_equal(oa["ego"], ob["ego"])


def test_action_command_mapping_round_trip():
    env = gym.make("ColregsStatic-v0").unwrapped
    env.reset(seed=0)
    p = env.own_params
    assert env.action_to_commands(np.array([1.0, -1.0])) == pytest.approx((p.delta_max, p.U_min))
    assert env.action_to_commands(np.array([-0.5, 1.0])) == pytest.approx((-0.5 * p.delta_max, p.U_max))
    np.testing.assert_allclose(env.commands_to_action(*env.action_to_commands(np.array([0.25, 0.4]))),
                               [0.25, 0.4], atol=1e-6)


def _compliance_after(spec, rudder, steps):
    env = ColregsNavEnv(scenario=spec)
    env.reset(seed=0)
    terms = []
    for _ in range(steps):
        _, _, term, trunc, info = env.step(np.array([rudder, 0.0]))
        terms.append(info["reward_terms"]["compliance"])
        assert not (term or trunc)
    return env, terms


def test_head_on_starboard_turn_rewarded_port_turn_penalised():
    # Target 2 km dead ahead, reciprocal course: head-on (Rule 14) from the first step.
    spec = _two_ship(3000.0, 5000.0, 180.0)
    # Gentle rudder for a few seconds: a course change well inside ±180° (the USV turns up to 15°/s).
    env, stbd = _compliance_after(spec, 0.1, 6)
    assert env.world.roles[0] == Encounter.HEAD_ON
    _, port = _compliance_after(spec, -0.1, 6)
    _, straight = _compliance_after(spec, 0.0, 6)
    assert stbd[-1] > 0.0 and port[-1] < 0.0
    assert straight[-1] == pytest.approx(0.0, abs=1e-3)
    # Starboard course change reward scales with the change: c_gw · Δχ/30° (below the 30° saturation).
    own_course_change = math.degrees(float(env.world.fleet.cog[0]))
    expected = env.config.reward.c_give_way * min(own_course_change / 30.0, 1.0)
    assert stbd[-1] == pytest.approx(expected, rel=1e-6)


def test_stand_on_deviation_penalised():
    # Target crossing from port (west) at 4 m/s, meeting point 300 s ahead: own ship stand-on (Rule 17).
    spec = _two_ship(1000.0 + 5.0 * 300, 5000.0 - 4.0 * 300, 90.0, ts_speed=4.0)
    env, kept = _compliance_after(spec, 0.0, 10)
    assert env.world.roles[0] == Encounter.CROSSING_STAND_ON
    _, turned = _compliance_after(spec, 0.1, 10)
    assert kept[-1] == pytest.approx(0.0, abs=1e-3)
    assert turned[-1] < -0.1


def test_collision_ends_episode_with_c_coll():
    spec = _two_ship(1600.0, 5000.0, 180.0)  # 600 m dead ahead, closing at 10 m/s
    env = ColregsNavEnv(scenario=spec)
    env.reset(seed=0)
    for _ in range(200):
        _, _, term, trunc, info = env.step(np.array([0.0, 0.0]))
        if term or trunc:
            break
    assert term and not trunc
    assert info["reward_terms"]["safety"] == -env.config.reward.c_collision
    m = info["episode_metrics"]
    assert m["collision"] and not m["success"]
    assert m["min_range_m"] < (env.world.lengths[0] + env.world.lengths[1]) / 2
    # the facts the replay priority is derived from: a collision is inside the near-miss range, on the chart
    assert info["near_miss"] is True and info["out_of_area"] is False


def test_time_limit_truncates_and_reports_metrics():
    spec = _two_ship(9000.0, 1000.0, 90.0, time_limit=20.0)
    env = ColregsNavEnv(scenario=spec)
    env.reset(seed=0)
    n_steps = 0
    for _ in range(100):
        _, _, term, trunc, info = env.step(np.array([0.0, 1.0]))
        n_steps += 1
        if term or trunc:
            break
    assert trunc and not term and n_steps == 20
    m = info["episode_metrics"]
    assert m["timeout"] and not m["success"]
    # Straight run from rest at 5 m/s accelerating: path length equals the own-ship displacement.
    traj = env.world.trajectory()
    assert m["path_length_m"] == pytest.approx(np.linalg.norm(traj.position[-1, 0] - traj.position[0, 0]), rel=1e-9)


def test_goal_walled_off_is_reported_at_reset():
    # An L-shaped island sealing the north-east corner; the goal sits in the pocket.
    wall = IslandSpec([(8500.0, 10000.0), (8500.0, 8500.0), (10000.0, 8500.0), (10000.0, 8800.0),
                       (8800.0, 8800.0), (8800.0, 10000.0)])
    spec = ScenarioSpec(
        name="walled", own_ship=OwnShipSpec(start=(1000.0, 1000.0), heading=0.0, speed=5.0, goal=(9500.0, 9500.0)),
        islands=[wall],
    )
    env = ColregsNavEnv(scenario=spec)
    with pytest.raises(ValueError, match="no route"):
        env.reset(seed=0)


def test_goal_reached_is_success():
    spec = ScenarioSpec(
        name="short", own_ship=OwnShipSpec(start=(1000.0, 5000.0), heading=0.0, speed=5.0, goal=(1400.0, 5000.0)),
    )
    env = ColregsNavEnv(scenario=spec)
    env.reset(seed=0)
    for _ in range(200):
        _, _, term, trunc, info = env.step(np.array([0.0, 0.0]))
        if term or trunc:
            break
    assert term and info["is_success"] and info["episode_metrics"]["success"]
    assert info["episode_metrics"]["min_range_m"] is None  # no targets
    assert info["reward_terms"]["efficiency"] > env.config.reward.r_goal * 0.99


def test_bad_arguments_fail_at_construction():
    with pytest.raises(ValueError, match="scenario"):
        ColregsNavEnv(scenario="no-such-generator")
    with pytest.raises(ValueError, match="unknown ColregsNav"):
        ColregsNavEnv(scenario="static", windw=3)
    with pytest.raises(ValueError, match="case"):
        ColregsNavEnv(scenario="imazu", case=23)
    with pytest.raises(ValueError, match="window"):
        ColregsNavEnv(scenario="static", window=0)


def test_set_scenario_switches_generator():
    env = ColregsNavEnv(scenario="static")
    env.reset(seed=0)
    assert env.world.n_targets == 0
    env.set_scenario("crossing")
    env.reset(seed=0)
    assert env.world.n_targets == 4


def test_imazu_case_and_render():
    env = gym.make("ColregsImazu-v0", case=5, render_mode="rgb_array")
    env.reset(seed=0)
    assert env.unwrapped.world.n_targets == 2
    env.step(np.zeros(2))
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.std() > 0  # something was drawn
    env.close()


def test_min_dcpa_metric_uses_the_imminent_approach():
    from sb3_colregs.colregs.trajectory import Trajectory
    from sb3_colregs.envs.metrics import IMMINENT_TCPA_S, episode_metrics

    # Own ship north at 5 m/s; target starts 2 km ahead on a reciprocal course 300 m to starboard, then (from
    # t = 50 s on) moves 1 m/s eastwards as well: DCPA 300 m before, then growing as it sidesteps.
    t = np.arange(0.0, 201.0)
    own = np.stack([5.0 * t, np.zeros_like(t)], axis=1)
    east = 300.0 + np.maximum(t - 50.0, 0.0)
    ts = np.stack([2000.0 - 5.0 * t, east], axis=1)
    vel_e = np.where(t >= 50.0, 1.0, 0.0)
    pos = np.stack([own, ts], axis=1)
    course = np.stack([np.zeros_like(t), np.arctan2(vel_e, -5.0)], axis=1)
    speed = np.stack([np.full_like(t, 5.0), np.hypot(vel_e, 5.0)], axis=1)
    traj = Trajectory(time=t, position=pos, heading=course, course=course, speed=speed, length=np.array([8.0, 8.0]))
    m = episode_metrics(traj, success=False, collision=False, grounding=False, timeout=True, energy_mj=0.0).to_dict()
    # Independent CPA of the straight-line relative motion at every sample, restricted to 0 <= TCPA <= 120 s.
    rel_p = ts - own
    rel_v = np.stack([np.full_like(t, -10.0), vel_e], axis=1)
    tcpa = -(rel_p * rel_v).sum(1) / (rel_v**2).sum(1)
    dcpa = np.abs(rel_p[:, 0] * rel_v[:, 1] - rel_p[:, 1] * rel_v[:, 0]) / np.hypot(rel_v[:, 0], rel_v[:, 1])
    imminent = (tcpa >= 0) & (tcpa <= IMMINENT_TCPA_S)
    assert m["min_dcpa_m"][0] == pytest.approx(dcpa[imminent].min(), rel=1e-12)
    assert m["min_dcpa_m"][0] > 300.0  # the early 300 m prediction (TCPA > 120 s) does not count
    assert m["min_range_m"] == pytest.approx(np.hypot(rel_p[:, 0], rel_p[:, 1]).min(), rel=1e-12)


def test_leaving_the_area_is_penalised_like_a_collision():
    spec = ScenarioSpec(
        name="edge", own_ship=OwnShipSpec(start=(9900.0, 5000.0), heading=0.0, speed=5.0, goal=(1000.0, 5000.0)),
    )
    env = ColregsNavEnv(scenario=spec)
    env.reset(seed=0)
    for _ in range(100):
        _, _, term, trunc, info = env.step(np.array([0.0, 1.0]))  # keep heading north, off the chart
        if term or trunc:
            break
    assert term and env.world.out_of_area
    assert info["reward_terms"]["safety"] == -env.config.reward.c_collision
    assert info["episode_metrics"]["out_of_area"] and not info["episode_metrics"]["success"]
