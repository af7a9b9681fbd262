"""The per-ship navigation stack: radar sweeps, the risk-replan trigger, and a stack navigating a second ship."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import open_water

from sb3_colregs.navigation import NavigationConfig, NavigationStack, Radar, RiskMonitor
from sb3_colregs.world.world import World


def test_radar_sweeps_once_per_period_and_draws_only_then():
    radar = Radar(period=2.0, std=8.0, max_range=1000.0)
    ranges = np.array([500.0, 1500.0, 900.0])
    pos = np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]])
    vel = np.array([[0.5, 0.0], [0.0, 0.5], [1.0, 1.0]])
    rng, oracle = np.random.default_rng(7), np.random.default_rng(7)
    fix = radar.sweep(0.0, ranges, pos, vel, rng)
    assert fix.ids == [0, 2]  # the vessel at 1.5 km is beyond max_range
    np.testing.assert_array_equal(fix.position, pos[[0, 2]] + oracle.normal(0.0, 8.0, (2, 2)))
    np.testing.assert_array_equal(fix.velocity, vel[[0, 2]])
    state = rng.bit_generator.state
    assert radar.sweep(1.0, ranges, pos, vel, rng) is None  # not due: nothing drawn
    assert rng.bit_generator.state == state
    assert radar.sweep(2.0, ranges, pos, vel, rng) is not None
    empty = radar.sweep(4.0, np.array([2000.0]), pos[:1], vel[:1], rng)
    assert empty.ids == [] and empty.position.shape == (0, 2)  # an empty sweep still advances the trackers
    assert radar.sweep(5.0, np.zeros(0), np.zeros((0, 2)), np.zeros((0, 2)), rng) is None  # no other vessel
    with pytest.raises(ValueError, match="std"):
        Radar(period=1.0, std=0.0, max_range=1.0)


def test_risk_monitor_triggers_after_sustained_danger_once_per_approach():
    mon = RiskMonitor(replan_time=3.0, d_safe=500.0, r_colregs=2500.0, dt=1.0)
    mon.reset(2)
    ranges, dcpa = np.array([2000.0, 2000.0]), np.array([100.0, 900.0])  # only vessel 0 is dangerous
    closing = np.array([60.0, 60.0])
    assert mon.update(ranges, dcpa, closing) is None
    assert mon.update(ranges, dcpa, closing) is None
    danger = mon.update(ranges, dcpa, closing)  # third second of danger: due
    np.testing.assert_array_equal(danger, [True, False])
    mon.mark_replanned([0])
    mon.restart()
    for _ in range(5):  # vessel 0 does not trigger again while it is still approaching
        assert mon.update(ranges, dcpa, closing) is None
    mon.update(ranges, dcpa, np.array([-1.0, 60.0]))  # past: it may trigger on a new approach
    assert [mon.update(ranges, dcpa, closing) for _ in range(3)][-1] is not None
    # Outside the COLREGs range nothing is dangerous, and the clock restarts.
    assert mon.update(np.array([3000.0, 3000.0]), dcpa, closing) is None and mon.risk_time == 0.0


def test_stack_navigates_a_second_controlled_ship_to_its_own_goal():
    # Own ship idles at the south; target 1 (controlled) starts at (2000, 2000) heading east, goal 4 km east.
    spec = open_water([(2000.0, 2000.0, math.pi / 2, 5.0)], start=(1000.0, 8000.0), time_limit=2000.0)
    world = World(spec, np.random.default_rng(0), controlled=(0, 1))
    stack = NavigationStack(NavigationConfig())
    goal = np.array([2000.0, 6000.0])
    g = stack.reset(world, np.random.default_rng(1), ship=1, goal=goal, cruise_speed=5.0)
    route = stack.route
    np.testing.assert_allclose(route[0], [2000.0, 2000.0], atol=30.0)
    np.testing.assert_allclose(route[-1], goal)
    assert g.distance_to_goal == pytest.approx(4000.0)
    assert abs(g.heading_error) < math.radians(5)  # the route runs east, the ship heads east
    for _ in range(200):
        world.step(np.array([0.0, 0.0]), np.array([0.0, 5.0]), 1.0)
        g = stack.update(world)
    # Ship 1 held course at ~5 m/s for 200 s: ~1 km along its route, and the guidance follows ship 1, not row 0.
    assert g.along_track == pytest.approx(float(world.fleet.position[1, 1]) - 2000.0, abs=30.0)
    assert g.distance_to_goal == pytest.approx(float(np.hypot(*(goal - world.fleet.position[1]))))
    with pytest.raises(ValueError, match="ship"):
        NavigationStack().reset(World(spec, np.random.default_rng(0)), np.random.default_rng(1), ship=1,
                                goal=goal, cruise_speed=5.0)


def test_env_uses_the_navigation_stack():
    import gymnasium as gym

    import sb3_colregs  # noqa: F401

    env = gym.make("ColregsCrossing-v0").unwrapped
    env.reset(seed=0)
    assert env.coordinator is env.navigation.coordinator
    assert env.navigation.config == env.config.navigation()
    _, _, _, _, info = env.step(np.zeros(2, dtype=np.float32))
    assert env.guidance is env.navigation.guidance
    assert {"roles", "near_miss", "out_of_area"} <= set(info) and "per_level" not in info
