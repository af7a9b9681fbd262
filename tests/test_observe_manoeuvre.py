"""The role-aware stack's manoeuvre in the ego vector (``NavConfig.observe_manoeuvre``)."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import sb3_colregs  # noqa: F401  (registers the ids)
from sb3_colregs.envs import ColregsNavEnv, NavConfig
from sb3_colregs.envs.observation import MANOEUVRE_FEATURES, ObservationBuilder, ego_feature_names


def test_the_option_needs_the_role_aware_stack_and_is_off_by_default():
    assert NavConfig().observe_manoeuvre is False
    with pytest.raises(ValueError, match="observe_manoeuvre needs coordination='role_aware'"):
        NavConfig(observe_manoeuvre=True)
    with pytest.raises(ValueError, match="observe_manoeuvre must be a bool"):
        NavConfig(coordination="role_aware", observe_manoeuvre=1)
    plain = ColregsNavEnv(scenario="crossing", coordination="role_aware")
    seen = ColregsNavEnv(scenario="crossing", coordination="role_aware", observe_manoeuvre=True)
    assert seen.observation_space["ego"].shape[1] == plain.observation_space["ego"].shape[1] + 4
    assert ego_feature_names(3, 12, manoeuvre=True)[-4:] == MANOEUVRE_FEATURES
    assert ego_feature_names(3, 12, manoeuvre=True)[:-4] == ego_feature_names(3, 12)


def test_the_columns_are_the_manoeuvre_relative_to_the_course_over_ground():
    env = gym.make("ColregsCrossing-v0", coordination="role_aware", observe_manoeuvre=True).unwrapped
    obs, _ = env.reset(seed=0)
    n = env.observation_space["ego"].shape[1]
    assert np.array_equal(obs["ego"][-1, n - 4:], np.array([0.0, 1.0, 0.0, 1.0], np.float32))
    checked_active = checked_idle = 0
    for _ in range(400):
        obs, _, terminated, truncated, _ = env.step(np.zeros(2, np.float32))
        m = env.navigation.manoeuvre
        cols = obs["ego"][-1, n - 4:]
        if m is None:
            assert np.array_equal(cols, np.array([0.0, 1.0, 0.0, 1.0], np.float32))
            checked_idle += 1
        else:
            # By hand: the course over ground from the own velocity, the error wrapped to [-pi, pi).
            vn, ve = env.world.velocity[0]
            error = (m.course - math.atan2(ve, vn) + math.pi) % (2 * math.pi) - math.pi
            expected = np.array([1.0, math.cos(error), math.sin(error), m.speed_factor], np.float32)
            np.testing.assert_allclose(cols, expected, atol=1e-6)
            checked_active += 1
        assert not (terminated or truncated)
    assert checked_active > 50 and checked_idle > 50


def test_the_builder_refuses_nothing_new_and_keeps_the_other_columns():
    kwargs = dict(own_position=np.zeros(2), own_heading=0.3, sog=5.0, yaw_rate_frac=0.1, rudder_frac=0.2,
                  speed_cmd_frac=0.0, cte=10.0, heading_error=0.1, waypoints=np.ones((3, 2)) * 100.0,
                  goal=np.array([1000.0, 0.0]), land_ranges=np.full(12, 2000.0), current=np.zeros(2),
                  time_left_frac=0.5)
    base = ObservationBuilder().ego_vector(**kwargs)
    with_m = ObservationBuilder(manoeuvre=True).ego_vector(**kwargs, manoeuvre=(math.pi / 6, 0.5))
    np.testing.assert_array_equal(with_m[:-4], base)
    np.testing.assert_allclose(with_m[-4:], [1.0, math.sqrt(3) / 2, 0.5, 0.5])


def test_the_fine_error_column_is_the_course_error_over_its_scale_clipped():
    scale = math.radians(5.0)
    with pytest.raises(ValueError, match="manoeuvre_error_scale needs observe_manoeuvre=True"):
        NavConfig(coordination="role_aware", manoeuvre_error_scale=scale)
    with pytest.raises(ValueError, match="manoeuvre_error_scale must be a finite number > 0"):
        NavConfig(coordination="role_aware", observe_manoeuvre=True, manoeuvre_error_scale=0.0)
    env = gym.make("ColregsCrossing-v0", coordination="role_aware", observe_manoeuvre=True,
                   manoeuvre_error_scale=scale).unwrapped
    plain = ColregsNavEnv(scenario="crossing", coordination="role_aware", observe_manoeuvre=True)
    assert env.observation_space["ego"].shape[1] == plain.observation_space["ego"].shape[1] + 1
    obs, _ = env.reset(seed=0)
    plain_obs, _ = plain.reset(seed=0)
    seen = set()
    for t in range(400):
        action = np.array([0.3 * math.sin(t / 20.0), 0.0], np.float32)  # weave, so that errors of every size occur
        obs, *_ = env.step(action)
        plain_obs, *_ = plain.step(action)
        np.testing.assert_array_equal(obs["ego"][:, :-1], plain_obs["ego"])  # the other columns as without it
        m = env.navigation.manoeuvre
        fine = float(obs["ego"][-1, -1])
        if m is None:
            assert fine == 0.0
            continue
        vn, ve = env.world.velocity[0]
        error = (m.course - math.atan2(ve, vn) + math.pi) % (2 * math.pi) - math.pi
        assert fine == pytest.approx(min(max(error / scale, -1.0), 1.0), abs=1e-6)
        seen.add(fine)
    assert seen & {-1.0, 1.0} and any(0.0 < abs(v) < 1.0 for v in seen)  # both the clip and the linear part
    builder = ObservationBuilder(manoeuvre=True, manoeuvre_error_scale=scale)
    kwargs = dict(own_position=np.zeros(2), own_heading=0.3, sog=5.0, yaw_rate_frac=0.1, rudder_frac=0.2,
                  speed_cmd_frac=0.0, cte=10.0, heading_error=0.1, waypoints=np.ones((3, 2)) * 100.0,
                  goal=np.array([1000.0, 0.0]), land_ranges=np.full(12, 2000.0), current=np.zeros(2),
                  time_left_frac=0.5)
    assert builder.ego_vector(**kwargs, manoeuvre=(math.radians(2.0), 1.0))[-1] == pytest.approx(0.4)
    assert builder.ego_vector(**kwargs, manoeuvre=(-math.radians(35.0), 1.0))[-1] == -1.0
    assert builder.ego_vector(**kwargs)[-1] == 0.0
