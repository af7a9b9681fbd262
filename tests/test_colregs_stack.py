"""Role-aware coordination of the navigation stack: duties per latched role → COLREGs manoeuvres (constructed cases).

A minimal follower steers the manoeuvre's course (else the route's line-of-sight course) with the heading
controller, so these tests check the stack alone; ``tests/test_colregs_expert.py`` checks the expert built on it.
Own ship: Viknes 830 northbound at 5 m/s from (1000, 5000); small-craft COLREGs distances (R_min 100 m, stage 3
1100 m, stage 4 200 m).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sb3_colregs.colregs import ColregsConfig, Encounter
from sb3_colregs.navigation import (
    HeadingController,
    Manoeuvre,
    NavigationConfig,
    NavigationStack,
    RoleAwareConfig,
    lookahead_point,
)
from sb3_colregs.navigation.manoeuvre import choose_course, cpa_of_courses
from sb3_colregs.units import wrap_to_pi
from sb3_colregs.world.spec import OwnShipSpec, ScenarioSpec, TargetSpec
from sb3_colregs.world.vessel import VIKNES_830
from sb3_colregs.world.world import World

CC = ColregsConfig()
START = np.array([1000.0, 5000.0])
U = 5.0


def _target(course_deg: float, speed: float, t_cpa: float, offset=(0.0, 0.0), behaviour: str = "constant",
            name: str = "ts") -> TargetSpec:
    """A target that meets the own ship (straight north at 5 m/s) at t_cpa, shifted by ``offset`` (m)."""
    c = math.radians(course_deg)
    meet = START + np.array([U * t_cpa, 0.0])
    p = meet - speed * t_cpa * np.array([math.cos(c), math.sin(c)]) + np.asarray(offset)
    return TargetSpec(name=name, vessel_class="viknes830", north=float(p[0]), east=float(p[1]), course=c, speed=speed,
                      behaviour=behaviour)


def _world(*targets: TargetSpec, goal=(8000.0, 5000.0), controlled=(0,)) -> World:
    spec = ScenarioSpec(name="case", own_ship=OwnShipSpec(start=tuple(START), heading=0.0, speed=U, goal=goal),
                        targets=list(targets), time_limit=2500.0)
    return World(spec, np.random.default_rng(0), controlled=controlled)


def _stack(world: World, coordination: str = "role_aware", ship: int = 0, goal=None) -> NavigationStack:
    stack = NavigationStack(NavigationConfig(coordination=coordination))
    stack.reset(world, np.random.default_rng(1), ship=ship, goal=goal, cruise_speed=U)
    return stack


def _follow(stack: NavigationStack, world: World, ship: int, hc: HeadingController) -> tuple[float, float]:
    """Rudder and speed that hold the manoeuvre's course over ground, else the route's line-of-sight course."""
    m = stack.manoeuvre
    vel = world.velocity[ship]
    pos = world.fleet.position[ship]
    cog = math.atan2(vel[1], vel[0])
    if m is not None:
        course, speed = m.course, U * m.speed_factor
    else:
        aim = lookahead_point(stack.route, stack.guidance.along_track, 300.0) - pos
        course, speed = math.atan2(aim[1], aim[0]), U
    psi = float(world.fleet.heading[ship])
    heading_cmd = psi + float(wrap_to_pi(course - cog))
    return float(hc.rudder(heading_cmd, psi, float(world.fleet.yaw_rate[ship]), speed)[()]), speed


def _run(world: World, stack: NavigationStack, t_max: float) -> dict[str, list]:
    hc = HeadingController(VIKNES_830)
    log: dict[str, list] = {"t": [], "kind": [], "course": [], "ref": [], "range": [], "role": [], "dcpa": [],
                            "tcpa": [], "cte": []}
    while world.time < t_max and not world.collision and world.goal_distance > 50.0:
        world.step(*_follow(stack, world, 0, hc), 1.0)
        stack.update(world)
        m = stack.manoeuvre
        log["t"].append(world.time)
        log["kind"].append(None if m is None else m.kind)
        log["course"].append(None if m is None else m.course)
        log["ref"].append(None if m is None else m.reference_course)
        log["range"].append(float(world.ranges[0]))
        log["role"].append(int(world.roles[0]))
        log["dcpa"].append(float(world.dcpa[0]))
        log["tcpa"].append(float(world.tcpa[0]))
        log["cte"].append(float(stack.guidance.cross_track_error))
    return log


def _first(log: dict[str, list], pred) -> int:
    return next(i for i in range(len(log["t"])) if pred(i))


# ----------------------------------------------------------------------------- configuration
def test_default_is_role_agnostic_and_has_no_manoeuvre():
    assert NavigationConfig().coordination == "role_agnostic"
    with pytest.raises(ValueError, match="coordination"):
        NavigationConfig(coordination="colregs")
    with pytest.raises(ValueError, match="min_alteration"):
        RoleAwareConfig(min_alteration=0.0)
    world = _world(_target(180.0, 5.0, 300.0))
    stack = _stack(world, "role_agnostic")
    assert stack.duties is None
    log = _run(world, stack, 400.0)
    assert all(k is None for k in log["kind"])


def test_manoeuvre_record():
    m = Manoeuvre(kind="give_way", course=math.radians(40.0), speed_factor=1.0, targets=(0,), roles=(1,), started=5.0,
                  reference_course=math.radians(5.0))
    assert m.avoiding and m.alteration == pytest.approx(math.radians(35.0))
    assert not Manoeuvre("stand_on", 0.0, 1.0, (0,), (3,), 0.0, 0.0).avoiding
    with pytest.raises(ValueError, match="kind"):
        Manoeuvre("dodge", 0.0, 1.0, (), (), 0.0, 0.0)


# ----------------------------------------------------------------------------- the course search
def test_cpa_of_courses_matches_the_relative_motion_formulas():
    # Own ship north at 5 m/s; target 2 km north heading south at 5 m/s, 100 m east: DCPA 100 m at t = 200 s.
    dcpa, tcpa, own_at, ts_at = cpa_of_courses(np.zeros(2), np.array([5.0]), np.array([0.0]),
                                               np.array([[2000.0, 100.0]]), np.array([[-5.0, 0.0]]))
    assert dcpa[0, 0] == pytest.approx(100.0) and tcpa[0, 0] == pytest.approx(200.0)
    np.testing.assert_allclose(own_at[0, 0], [1000.0, 0.0])
    np.testing.assert_allclose(ts_at[0, 0], [1000.0, 100.0])


def test_choose_course_turns_to_starboard_for_a_head_on_and_astern_of_a_crosser():
    alterations = np.radians(np.arange(35.0, 91.0, 5.0))
    common = dict(own_pos=np.zeros(2), speed=5.0, reference=0.0, alterations=alterations, speed_factors=(1.0,),
                  others=np.ones(1, dtype=bool), pass_distance=np.array([200.0]), safe_distance=np.array([100.0]),
                  side_margin=math.radians(10.0), duty=np.ones(1, dtype=bool))
    course, _, ok = choose_course(ts_pos=np.array([[2400.0, 0.0]]), ts_vel=np.array([[-5.0, 0.0]]),
                                  roles=np.array([Encounter.HEAD_ON]), **common)
    assert ok and course == pytest.approx(math.radians(35.0))
    # Crosser from starboard (heading west, 4.5 m/s) meeting us in 360 s: the smallest starboard alteration that
    # passes 200 m astern of her, i.e. with our bearing from her bow outside (−25° − 10°, 165° + 10°).
    ts_pos, ts_vel = np.array([[1800.0, 1620.0]]), np.array([[0.0, -4.5]])
    course, _, ok = choose_course(ts_pos=ts_pos, ts_vel=ts_vel, roles=np.array([Encounter.CROSSING_GIVE_WAY]),
                                  **common)
    assert ok and course >= math.radians(35.0)
    dcpa, _, own_at, ts_at = cpa_of_courses(np.zeros(2), np.array([5.0]), np.array([course]), ts_pos, ts_vel)
    d = own_at[0, 0] - ts_at[0, 0]
    alpha = math.degrees(wrap_to_pi(math.atan2(d[1], d[0]) + math.pi / 2))  # own bearing from her bow (270°)
    assert dcpa[0, 0] >= 200.0 and not -35.0 < alpha < 175.0


# ----------------------------------------------------------------------------- give-way roles
def test_head_on_starboard_alteration_at_the_latch_then_route_rejoined():
    world = _world(_target(180.0, 5.0, 420.0))
    stack = _stack(world)
    log = _run(world, stack, 2000.0)
    latch = _first(log, lambda i: log["role"][i] == Encounter.HEAD_ON)
    assert log["kind"][latch] == "give_way"  # at the very step of the latch (Rule 16: early)
    alteration = wrap_to_pi(log["course"][latch] - log["ref"][latch])
    assert alteration >= math.radians(30.0)  # Rule 8(b), to starboard (Rule 14)
    cpa = int(np.argmin(log["range"]))
    assert log["range"][cpa] >= 2 * CC.r_min - 20.0 and not world.collision
    # Held until past and clear, then back to the route (after a return leg) and on to the goal.
    end = _first(log, lambda i: i > latch and log["kind"][i] not in ("give_way",))
    assert log["tcpa"][end] <= 0.0 and log["range"][end] > 2 * CC.r_min
    assert log["kind"][-1] is None and world.goal_distance <= 50.0
    back = _first(log, lambda i: i > end and log["kind"][i] is None)
    assert max(abs(c) for c in log["cte"][back + 60:]) < 30.0  # on the (replanned) route again


def test_overtaking_turns_out_then_runs_parallel():
    world = _world(_target(0.0, 2.0, 700.0, offset=(0.0, -30.0)))
    stack = _stack(world)
    log = _run(world, stack, 2500.0)
    latch = _first(log, lambda i: log["role"][i] == Encounter.OVERTAKING_GIVE_WAY)
    assert log["kind"][latch] == "give_way" and wrap_to_pi(log["course"][latch]) >= math.radians(30.0)
    courses = [c for c, k in zip(log["course"], log["kind"]) if k == "give_way"]
    # Relaxed to a parallel leg (never towards her track while she is ahead): no course to port of hers (000°).
    assert min(courses) >= -1e-9 and min(courses) < math.radians(30.0)
    assert min(log["range"]) >= CC.r_min and world.goal_distance <= 50.0


# ----------------------------------------------------------------------------- stand-on roles
def test_stand_on_with_an_acting_give_way_ship_keeps_course_and_issues_no_manoeuvre():
    # From port, heading east: she has us on her starboard side, gives way (traffic behaviour give_way).
    world = _world(_target(90.0, 4.5, 700.0, behaviour="give_way"))
    stack = _stack(world)
    log = _run(world, stack, 900.0)
    latch = _first(log, lambda i: log["role"][i] == Encounter.CROSSING_STAND_ON)
    cpa = _first(log, lambda i: i > latch and log["tcpa"][i] <= 0.0)
    assert {log["kind"][i] for i in range(latch, cpa)} == {"stand_on"}
    assert len({log["course"][i] for i in range(latch, cpa)}) == 1  # the course over ground of the latch
    assert stack.n_replans == 0  # no replan around the give-way ship (the role-agnostic stack replans here)


def test_stand_on_with_a_passive_give_way_ship_acts_to_starboard_from_stage_3():
    world = _world(_target(90.0, 4.5, 700.0))  # constant course and speed: she never gives way
    stack = _stack(world)
    log = _run(world, stack, 1000.0)
    latch = _first(log, lambda i: log["role"][i] == Encounter.CROSSING_STAND_ON)
    act = _first(log, lambda i: log["kind"][i] not in (None, "stand_on"))
    stage3 = _first(log, lambda i: log["range"][i] < CC.stage3_range)
    assert act == stage3 and log["kind"][act] == "stand_on_action"  # Rule 17(a)(ii) applies at stage 3
    assert {log["kind"][i] for i in range(latch, act)} == {"stand_on"}
    assert wrap_to_pi(log["course"][act] - log["ref"][act]) >= math.radians(30.0)  # starboard (Rule 17(c))
    assert min(log["range"]) >= CC.r_min and not world.collision


def test_role_agnostic_replans_around_the_stand_on_target_role_aware_does_not():
    replans = {}
    for coordination in ("role_agnostic", "role_aware"):
        world = _world(_target(90.0, 4.5, 700.0))
        stack = _stack(world, coordination)
        _run(world, stack, 650.0)
        replans[coordination] = sum(r == "predicted obstacles" for _, r in stack.coordinator.replan_log)
    assert replans["role_agnostic"] >= 1 and replans["role_aware"] == 0


# ----------------------------------------------------------------------------- another controlled ship
def test_two_role_aware_ships_head_on_both_turn_to_starboard():
    # Ship 1 is controlled too (its own stack latches its roles with a RoleTracker): both alter to starboard.
    world = _world(_target(180.0, 5.0, 400.0), controlled=(0, 1))
    stacks = [_stack(world), _stack(world, ship=1, goal=np.array([1000.0, 5000.0]))]
    hc = HeadingController(VIKNES_830)
    kinds: list[set] = [set(), set()]
    alterations = [0.0, 0.0]
    for _ in range(700):
        cmds = [_follow(s, world, i, hc) for i, s in enumerate(stacks)]
        world.step(np.array([c[0] for c in cmds]), np.array([c[1] for c in cmds]), 1.0)
        for i, s in enumerate(stacks):
            s.update(world)
            m = s.manoeuvre
            if m is not None:
                kinds[i].add(m.kind)
                alterations[i] = max(alterations[i], m.alteration)
    assert kinds[0] >= {"give_way"} and kinds[1] >= {"give_way"}
    assert min(alterations) >= math.radians(30.0)
    assert not world.ship_collided.any() and world.min_range[0] >= 2 * CC.r_min


def test_role_aware_config_names_a_negative_or_non_finite_margin():
    for bad in (-1.0, math.inf, True):
        with pytest.raises(ValueError, match=r"RoleAwareConfig\.side_margin"):
            RoleAwareConfig(side_margin=bad)
    assert RoleAwareConfig(side_margin=0.0).side_margin == 0.0  # zero is allowed (>= 0)
