"""ORCA and DWA on both navigation stacks: the role-agnostic route follower and the role-aware manoeuvre follower.

With a :class:`~sb3_colregs.navigation.manoeuvre.Manoeuvre` the classical controllers take its course over ground
and speed as their preferred motion and keep their own avoidance as the safety layer; without one they follow
the route. Constructed encounters as in ``tests/test_colregs_stack.py`` (Viknes 830 own ship northbound at 5 m/s
from (1000, 5000); small-craft COLREGs set: R_min 100 m), scored by ``score_episode``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sb3_colregs.colregs import Encounter, score_episode
from sb3_colregs.control import DWAController, ORCAController
from sb3_colregs.navigation import Manoeuvre, NavigationConfig, NavigationStack
from sb3_colregs.world.spec import OwnShipSpec, ScenarioSpec, TargetSpec
from sb3_colregs.world.world import World

START = np.array([1000.0, 5000.0])
U = 5.0


def _target(course_deg: float, speed: float, t_cpa: float) -> TargetSpec:
    """A target that meets the own ship (straight north at 5 m/s) at t_cpa."""
    c = math.radians(course_deg)
    p = START + np.array([U * t_cpa, 0.0]) - speed * t_cpa * np.array([math.cos(c), math.sin(c)])
    return TargetSpec(name="ts", vessel_class="viknes830", north=float(p[0]), east=float(p[1]), course=c,
                      speed=speed)


def _world(*targets: TargetSpec) -> World:
    spec = ScenarioSpec(name="case", own_ship=OwnShipSpec(start=tuple(START), heading=0.0, speed=U,
                                                          goal=(5000.0, 5000.0)), targets=list(targets),
                        time_limit=2500.0)
    return World(spec, np.random.default_rng(0))


def _controller(kind: str, world: World) -> ORCAController | DWAController:
    ctrl = ORCAController() if kind == "orca" else DWAController()
    ctrl.cruise_speed = U
    ctrl.setup(world.params[0], 1.0)
    return ctrl


def _drive(kind: str, coordination: str, *targets: TargetSpec, t_max: float = 1500.0) -> World:
    world = _world(*targets)
    stack = NavigationStack(NavigationConfig(coordination=coordination))
    stack.reset(world, np.random.default_rng(1), cruise_speed=U)
    ctrl = _controller(kind, world)
    while world.time < t_max and world.goal_distance > 50.0:
        world.step(*ctrl.commands(world, stack.route, stack.guidance.along_track, stack.manoeuvre), 1.0)
        stack.update(world)
        assert not world.collision
    return world


def _manoeuvre(course_deg: float, speed_factor: float = 1.0) -> Manoeuvre:
    return Manoeuvre(kind="give_way", course=math.radians(course_deg), speed_factor=speed_factor, targets=(0,),
                     roles=(Encounter.HEAD_ON,), started=0.0, reference_course=0.0)


# ----------------------------------------------------------------------------- the manoeuvre is the preference
def test_orca_prefers_the_manoeuvre_course_and_speed_over_the_route():
    world = _world()  # no targets: ORCA's chosen velocity is the preferred one
    ctrl = _controller("orca", world)
    route = np.array([[1000.0, 5000.0], [5000.0, 5000.0]])  # due north
    ctrl.commands(world, route, 0.0)
    np.testing.assert_allclose(ctrl.last_preferred, [U, 0.0], atol=1e-9)
    ctrl.commands(world, route, 0.0, _manoeuvre(35.0, 0.8))
    expected = 0.8 * U * np.array([math.cos(math.radians(35.0)), math.sin(math.radians(35.0))])
    np.testing.assert_allclose(ctrl.last_preferred, expected, atol=1e-9)
    assert ctrl.last_heading_cmd == pytest.approx(math.radians(35.0))


def test_dwa_aims_along_the_manoeuvre_course_and_turns_to_it():
    world = _world()
    ctrl = _controller("dwa", world)
    route = np.array([[1000.0, 5000.0], [5000.0, 5000.0]])
    rudder, _ = ctrl.commands(world, route, 0.0, _manoeuvre(40.0))
    aim = ctrl.last_plan.aim - START
    assert math.degrees(math.atan2(aim[1], aim[0])) == pytest.approx(40.0)
    assert math.hypot(*aim) == pytest.approx(U * ctrl.planner.horizon + ctrl.config.lookahead)
    assert rudder > 0.0  # to starboard, toward 40°
    rudder, _ = ctrl.commands(world, route, 0.0)  # the route: straight ahead, no turn wanted
    assert abs(math.degrees(rudder)) < 1.0


# ----------------------------------------------------------------------------- both stacks in closed loop
@pytest.mark.parametrize(("kind", "stacks"), [("orca", ("role_aware", "role_agnostic")), ("dwa", ("role_aware",))])
def test_head_on_role_aware_is_compliant_role_agnostic_is_not_readily_apparent(kind, stacks):
    """Head-on at DCPA 0, meeting after 420 s. On the role-aware stack the controller follows the stack's
    starboard alteration of >= 30 deg (Rules 8(b), 14(a)) and passes port to port; on the route alone its own
    avoidance turns less than the 30 deg of a readily apparent alteration, which the scorer fails under Rule 8
    (DWA on the route alone: the crossing and Imazu tables of docs/results.md; 20x dearer than ORCA to run here)."""
    aware = score_episode(_drive(kind, "role_aware", _target(180.0, 5.0, 420.0)).trajectory())
    (e,) = aware.encounters
    assert e.role == Encounter.HEAD_ON and e.compliant, e.failed_rules
    assert e.max_starboard >= math.radians(30.0) and e.beta_at_cpa < 0.0  # target on our port side: port to port
    if "role_agnostic" in stacks:
        agnostic = score_episode(_drive(kind, "role_agnostic", _target(180.0, 5.0, 420.0)).trajectory())
        (e,) = agnostic.encounters
        assert e.role == Encounter.HEAD_ON and not e.compliant
        assert e.max_starboard < math.radians(30.0)


# ORCA only: DWA follows the manoeuvre the same way (the head-on test above) at 20x the cost.
@pytest.mark.parametrize("kind", ["orca"])
def test_crossing_give_way_role_aware_passes_astern(kind):
    world = _drive(kind, "role_aware", _target(270.0, 4.5, 500.0))  # from starboard, heading west
    (e,) = score_episode(world.trajectory()).encounters
    assert e.role == Encounter.CROSSING_GIVE_WAY and e.compliant, e.failed_rules
    assert not -25.0 < math.degrees(e.alpha_at_cpa) < 165.0  # astern of her (Rule 15)
    assert world.goal_distance <= 50.0
