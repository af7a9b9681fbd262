"""DWA for a Nomoto vessel: dynamic window, batched rollouts, land and vessel admissibility, closed-loop behaviour."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon

from sb3_colregs.control.dwa import DWAConfig, DWAController, DWAPlanner
from sb3_colregs.navigation.steering import HeadingController
from sb3_colregs.world.spec import IslandSpec, OwnShipSpec, ScenarioSpec, TargetSpec
from sb3_colregs.world.vessel import VIKNES_830
from sb3_colregs.world.world import World

# docs/reference/vessels.md, Viknes 830: δ_max 30°, δ'_max 20°/s, accel 13100/3980, decel 6550/3980 m/s², U 0..10 m/s.
DELTA_MAX = math.radians(30.0)
DELTA_RATE = math.radians(20.0)
ACCEL = 13100.0 / 3980.0
DECEL = 6550.0 / 3980.0

# A 300 m wide channel running north between two islands (east 4850 .. 5150 m, north 500 .. 4000 m).
WEST = [(500.0, 4000.0), (4000.0, 4000.0), (4000.0, 4850.0), (500.0, 4850.0)]
EAST = [(500.0, 5150.0), (4000.0, 5150.0), (4000.0, 6000.0), (500.0, 6000.0)]


def _world(start=(1000.0, 5000.0), heading=0.0, targets=(), islands=(), rudder=None) -> World:
    spec = ScenarioSpec(
        name="dwa-test",
        own_ship=OwnShipSpec(start=start, heading=heading, speed=5.0, goal=(9000.0, 5000.0)),
        targets=[TargetSpec(name=f"ts{k}", vessel_class="viknes830", north=n, east=e, course=c, speed=s)
                 for k, (n, e, c, s) in enumerate(targets)],
        islands=[IslandSpec(vertices=v) for v in islands],
        time_limit=3000.0,
    )
    w = World(spec, np.random.default_rng(0))
    if rudder is not None:
        w.fleet.rudder[0] = rudder
    return w


def test_window_is_what_rudder_rate_and_thrust_allow_in_one_step():
    planner = DWAPlanner(VIKNES_830, dt=1.0)
    rud, spd = planner.window(math.radians(25.0), 5.0, cruise_speed=5.0)
    # rudder: 25° ± 20°, clipped at 30°; speed: 5 − 1.646 .. 5 + 3.291 m/s.
    assert rud.min() == pytest.approx(math.radians(5.0))
    assert rud.max() == pytest.approx(DELTA_MAX)
    assert spd.min() == pytest.approx(5.0 - DECEL)
    assert spd.max() == pytest.approx(5.0 + ACCEL)
    assert rud.size == spd.size >= 41 * 9  # the full grid plus the current rudder / cruise speed
    # Near the bottom of the speed range the window is clipped at U_min = 0.
    _, spd = planner.window(0.0, 1.0, cruise_speed=5.0)
    assert spd.min() == 0.0 and spd.max() == pytest.approx(1.0 + ACCEL)


@pytest.mark.parametrize("seed", range(5))
def test_chosen_command_respects_the_rudder_rate_window(seed):
    rng = np.random.default_rng(seed)
    rudder0 = rng.uniform(-DELTA_MAX, DELTA_MAX)
    world = _world(heading=rng.uniform(-1.0, 1.0), rudder=rudder0,
                   targets=[(1800.0, 5000.0 + rng.uniform(-200, 200), math.pi, 5.0)])
    plan = DWAPlanner(VIKNES_830, dt=1.0).plan(world, np.array([9000.0, 5000.0]), 5.0)
    assert abs(plan.rudder_cmd - rudder0) <= DELTA_RATE * 1.0 + 1e-12
    assert abs(plan.rudder_cmd) <= DELTA_MAX + 1e-12
    assert 5.0 - DECEL - 1e-12 <= plan.speed_cmd <= 5.0 + ACCEL + 1e-12


def test_rollouts_match_a_sequential_simulation_of_one_candidate():
    world = _world(heading=0.3)
    planner = DWAPlanner(VIKNES_830, dt=1.0)
    plan = planner.plan(world, np.array([9000.0, 5000.0]), 5.0)
    i = plan.rudder.size // 3
    one = world.fleet.repeat(0, 1)
    hc = HeadingController(VIKNES_830)
    hold = None
    for k in range(planner.n_steps):
        if k == planner.commit_steps:
            hold = one.heading.copy()
        cmd = np.array([plan.rudder[i]]) if hold is None else hc.rudder(hold, one.heading, one.yaw_rate, one.speed)
        one.step(cmd, np.array([plan.speed[i]]), None, planner.config.rollout_dt)
        np.testing.assert_allclose(plan.positions[k, i], one.position[0], rtol=0, atol=1e-9)
    # Horizon at least 3 yaw time constants (T = 10.1 s) and the default 60 s.
    assert planner.horizon == pytest.approx(max(60.0, 3 * VIKNES_830.T1))


def test_stays_on_course_with_no_obstacle():
    world = _world()
    planner = DWAPlanner(VIKNES_830, dt=1.0)
    aim = np.array([9000.0, 5000.0])
    plan = planner.plan(world, aim, 5.0)
    assert plan.rudder_cmd == 0.0 and plan.speed_cmd == 5.0
    prev = None
    for _ in range(300):
        plan = planner.plan(world, aim, 5.0, prev)
        prev = plan.rudder_cmd
        world.step(plan.rudder_cmd, plan.speed_cmd, 1.0)
    assert abs(world.fleet.east[0] - 5000.0) < 1.0
    assert abs(world.fleet.heading[0]) < math.radians(0.5)
    assert world.fleet.north[0] == pytest.approx(1000.0 + 5.0 * 300.0, abs=5.0)


def test_heads_straight_into_the_goal_instead_of_circling_it():
    # 250 m short of the goal and heading at it: the run-in takes 40 s at 5 m/s to the 50 m goal radius. A
    # heading-at-rollout-end score would reject running past the goal (the end heading points away from it).
    world = _world(start=(8750.0, 5000.0))
    ctrl = DWAController()
    ctrl.cruise_speed = 5.0
    ctrl.setup(VIKNES_830, 1.0)
    route = np.array([[1000.0, 5000.0], [9000.0, 5000.0]])
    for _ in range(50):
        world.step(*ctrl.commands(world, route, float(world.fleet.north[0]) - 1000.0), 1.0)
        assert abs(world.fleet.east[0] - 5000.0) < 5.0
        if world.goal_distance <= 50.0:
            break
    assert world.goal_distance <= 50.0  # within 50 s (without the goal score: 95 s, slowing to a crawl)


def test_turns_back_to_the_route_after_a_heading_offset():
    world = _world(heading=math.radians(30.0))
    planner = DWAPlanner(VIKNES_830, dt=1.0)
    aim = np.array([9000.0, 5000.0])
    first = planner.plan(world, aim, 5.0)
    assert first.rudder_cmd < 0  # to port, toward the aim
    for _ in range(200):
        plan = planner.plan(world, aim, 5.0)
        world.step(plan.rudder_cmd, plan.speed_cmd, 1.0)
    bearing = math.atan2(aim[1] - world.fleet.east[0], aim[0] - world.fleet.north[0])
    assert abs(world.fleet.heading[0] - bearing) < math.radians(3.0)


def test_turns_away_from_a_target_on_a_collision_course():
    # Reciprocal courses at 5 m/s, 1 km apart: DCPA 0, collision at t = 100 s if nobody moves.
    world = _world(targets=[(2000.0, 5000.0, math.pi, 5.0)])
    assert world.dcpa[0] == pytest.approx(0.0, abs=1e-9)
    ctrl = DWAController()
    ctrl.cruise_speed = 5.0
    ctrl.setup(VIKNES_830, 1.0)
    route = np.array([[1000.0, 5000.0], [9000.0, 5000.0]])
    first_turn, closest = None, (math.inf, 0.0)
    for _ in range(250):
        rudder, speed = ctrl.commands(world, route, float(world.fleet.north[0]) - 1000.0)
        if first_turn is None and abs(rudder) > math.radians(1.0):
            first_turn = world.time
            # At that moment holding the rudder amidships (at any speed) scores worse than the chosen turn.
            plan = ctrl.last_plan
            assert plan.score[plan.rudder == 0.0].max() < plan.score[plan.index]
        world.step(rudder, speed, 1.0)
        assert not world.collision
        if world.ranges[0] <= closest[0]:
            closest = (world.ranges[0], world.fleet.east[0] - world.fleet.east[1])
    assert first_turn is not None and first_turn < 100.0
    # The geometry is mirror-symmetric, so the side comes from the tie rule: starboard, i.e. the own ship passes
    # east of the southbound target (port to port, Rule 14).
    assert closest[1] > 0
    # Rollouts closer than the contact distance + 50 m are rejected; the executed path keeps the scorer's
    # near-miss distance R_nm = 50 m.
    assert world.min_range[0] >= 50.0


def test_never_chooses_a_rollout_that_hits_land_in_a_channel():
    land = shapely.union_all([Polygon(WEST), Polygon(EAST)])
    planner = DWAPlanner(VIKNES_830, dt=1.0)
    aim = np.array([2500.0, 7000.0])  # beyond the east island: the heading term pulls into the wall
    rng = np.random.default_rng(1)
    rejected_for_land = 0
    for _ in range(12):
        world = _world(start=(1500.0, rng.uniform(4900.0, 5100.0)), heading=rng.uniform(-0.25, 0.25),
                       islands=[WEST, EAST], rudder=rng.uniform(-0.5 * DELTA_MAX, 0.5 * DELTA_MAX))
        plan = planner.plan(world, aim, 5.0)
        assert plan.admissible.any()
        chosen = plan.positions[:, plan.index]
        exact = shapely.distance(land, shapely.points(chosen))  # shapely oracle, not the chart's distance field
        assert exact.min() >= 0.5 * VIKNES_830.length + planner.config.land_margin - 1e-6
        rejected_for_land += int((plan.land_clearance < planner.config.land_margin).sum())
    assert rejected_for_land > 0  # land was within reach: the test exercised the rejection
    # Closed loop through the channel: never aground.
    world = _world(start=(1000.0, 5000.0), islands=[WEST, EAST])
    for _ in range(200):
        plan = planner.plan(world, aim, 5.0)
        world.step(plan.rudder_cmd, plan.speed_cmd, 1.0)
        assert not world.grounded


def test_config_validation_names_the_field():
    with pytest.raises(ValueError, match="n_rudder"):
        DWAConfig(n_rudder=0)
    with pytest.raises(ValueError, match="w_heading"):
        DWAConfig(w_heading=-1.0)
    with pytest.raises(ValueError, match="horizon"):
        DWAConfig(horizon=0.5, rollout_dt=1.0)
    with pytest.raises(ValueError, match="dt"):
        DWAPlanner(VIKNES_830, dt=0.0)
