"""The ``give_way`` traffic behaviour latches its role (Rule 13(d)) and acts only on a latched give-way role."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from sb3_colregs.colregs import ColregsConfig, Encounter, RoleTracker, classify
from sb3_colregs.world.autopilot import HeadingAutopilot
from sb3_colregs.world.dynamics import VesselBatch
from sb3_colregs.world.spec import OwnShipSpec, ScenarioSpec, TargetSpec
from sb3_colregs.world.traffic import BehaviourSpec, Traffic
from sb3_colregs.world.vessel import VIKNES_830
from sb3_colregs.world.world import World

L = VIKNES_830.length


def _fleet(targets, os_course=0.0, os_speed=5.0):
    """Own ship at the origin + targets [(north, east, heading, speed)]."""
    rows = [(0.0, 0.0, os_course, os_speed), *targets]
    n, e, h, u = (np.array(c, dtype=float) for c in zip(*rows))
    return VesselBatch([VIKNES_830] * len(rows), n, e, h, u)


def _run(fleet, traffic, t_end):
    """Step the targets with their behaviour and the own ship straight; record states before each command."""
    pilot = HeadingAutopilot(fleet.params[1:])
    rudder, speed = np.zeros(fleet.n), fleet.speed.copy()
    states, cmds, roles = [], [], []
    for k in range(t_end):
        states.append((fleet.position.copy(), fleet.cog.copy(), fleet.sog.copy()))
        hdg, spd = traffic.commands(float(k), fleet)
        cmds.append(hdg.copy())
        roles.append(traffic.roles.copy())
        rudder[1:] = pilot.rudder(hdg, fleet, 1.0)
        speed[1:] = spd
        fleet.step(rudder, speed, None, 1.0)
    return states, np.array(cmds), np.array(roles)


def _wrap(a):
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi


def test_overtaken_target_stays_stand_on_when_the_geometry_turns_into_a_crossing() -> None:
    """The audit's case: the own ship overtakes a give-way target on its starboard side. A stateless
    classification from the target's view turns into "crossing give-way" near the CPA (the own ship draws
    forward of 22.5° abaft the beam); the latched role stays "overtaken, stand on" and the target holds on."""
    fleet = _fleet([(600.0, -100.0, 0.0, 3.0)], os_course=math.radians(4.0))
    tr = Traffic([BehaviourSpec("give_way")], np.random.default_rng(0))
    states, cmds, roles = _run(fleet, tr, 800)
    assert set(roles[:, 0].tolist()) == {int(Encounter.NONE), int(Encounter.OVERTAKEN_STAND_ON)}
    assert roles[0, 0] == Encounter.OVERTAKEN_STAND_ON
    # the trap exists: statelessly, the target would be crossing give-way while the latch says stand-on
    cfg = ColregsConfig()
    stateless = [int(classify(p[1], c[1], u[1], p[:1], c[:1], u[:1], cfg)[0]) for p, c, u in states]
    latched = roles[:, 0] == Encounter.OVERTAKEN_STAND_ON
    assert np.any(np.array(stateless)[latched] == Encounter.CROSSING_GIVE_WAY)
    # ... and the target never alters: course commands and course over ground stay on 000°
    assert np.abs(_wrap(cmds[:, 0])).max() < 1e-9
    assert max(abs(_wrap(c[1])) for _, c, _ in states) < math.radians(0.2)
    assert not tr.avoiding[0]


def test_crossing_give_way_turns_to_starboard_at_the_latch_and_resumes_after_past_and_clear() -> None:
    # Target from the own ship's port side heading east: the own ship is on the target's starboard bow, so the
    # target is the give-way vessel. It starts outside r_colregs (2828 m), so the latch happens during the run.
    course0 = math.pi / 2
    fleet = _fleet([(2000.0, -2000.0, course0, 5.0)])
    tr = Traffic([BehaviourSpec("give_way", params={"clear_range": 400.0})], np.random.default_rng(0))
    states, cmds, roles = _run(fleet, tr, 1500)
    r = roles[:, 0]
    k_latch = int(np.flatnonzero(r)[0])
    assert k_latch > 10 and r[k_latch] == Encounter.CROSSING_GIVE_WAY
    # An independent tracker (target as own ship, the own ship as its target) latches at the same step.
    ref = RoleTracker(1, ColregsConfig(), own_length=L, ts_length=np.array([L]))
    ref_roles = np.array([int(ref.update(p[1], c[1], u[1], p[:1], c[:1], u[:1])[0]) for p, c, u in states])
    np.testing.assert_array_equal(ref_roles, r)
    # The alteration is commanded at the latch step and not before: 30° to starboard of the base course.
    dev_cmd = _wrap(cmds[:, 0] - course0)
    assert np.abs(dev_cmd[:k_latch]).max() < 1e-9
    assert dev_cmd[k_latch] == pytest.approx(math.radians(30.0), abs=math.radians(0.5))
    cog = np.array([c[1] for _, c, _ in states])
    dev = _wrap(cog - course0)
    assert dev.max() == pytest.approx(math.radians(30.0), abs=math.radians(2.0))
    assert dev.min() > -math.radians(0.5)  # never to port
    # Held until past and clear: the role is released (TCPA <= 0, range > 2 R_min), the ships open and the
    # range exceeds clear_range; then back to the base course.
    k_release = k_latch + int(np.flatnonzero(r[k_latch:] == 0)[0])
    rng = np.array([math.dist(p[0], p[1]) for p, _, _ in states])
    assert np.abs(dev_cmd[k_latch:k_release] - math.radians(30.0)).max() < math.radians(0.5)
    k_resume = k_latch + int(np.flatnonzero(np.abs(dev_cmd[k_latch:]) < 1e-9)[0])
    assert k_resume >= k_release and rng[k_resume] > 400.0
    assert abs(dev[-1]) < math.radians(1.0) and not tr.avoiding[0]
    # The own ship passed ahead of the target: it crossed astern of the own ship (Rule 15).
    assert rng.min() > 150.0


def test_stand_on_target_with_a_route_holds_its_course_until_past_and_clear() -> None:
    # Target from the own ship's starboard side heading west (the own ship on its port bow: it stands on). Its
    # route turns north 800 m along its track; while stand-on it holds 270° instead, and follows the route after.
    fleet = _fleet([(1000.0, 1000.0, -math.pi / 2, 5.0)])
    spec = BehaviourSpec("give_way", waypoints=[(1000.0, 200.0), (4000.0, 200.0)])
    tr = Traffic([spec], np.random.default_rng(0))
    states, _, roles = _run(fleet, tr, 900)
    r = roles[:, 0]
    assert r[0] == Encounter.CROSSING_STAND_ON
    k_release = int(np.flatnonzero(r == 0)[0])
    cog = np.array([c[1] for _, c, _ in states])
    assert np.abs(_wrap(cog[:k_release] + math.pi / 2)).max() < math.radians(0.5)
    east = np.array([p[1, 1] for p, _, _ in states])
    assert east[k_release] < 200.0 - 20.0  # it went on past the turning point
    assert abs(_wrap(cog[-1])) < math.radians(5.0)  # and then took up its route north
    assert not tr.avoiding.any()


def test_overtaking_target_turns_away_from_the_ship_it_overtakes() -> None:
    # A faster target from astern with the own ship fine on its starboard bow turns to port, away from her.
    fleet = _fleet([(-1500.0, -60.0, 0.0, 8.0)])
    tr = Traffic([BehaviourSpec("give_way")], np.random.default_rng(0))
    states, cmds, roles = _run(fleet, tr, 600)
    assert roles[0, 0] == Encounter.OVERTAKING_GIVE_WAY
    assert _wrap(cmds[0, 0]) == pytest.approx(-math.radians(30.0))
    rng = np.array([math.dist(p[0], p[1]) for p, _, _ in states])
    assert rng.min() > 200.0


def _scenario() -> ScenarioSpec:
    targets = [
        TargetSpec("ho", "viknes830", 4000.0, 5000.0, math.pi, 5.0, behaviour="give_way"),
        TargetSpec("cross", "viknes830", 2500.0, 3200.0, math.pi / 2, 5.0, behaviour="give_way"),
        TargetSpec("wander", "viknes830", 3000.0, 7000.0, -math.pi / 2, 3.0, behaviour="erratic",
                   behaviour_params={"mean_interval": 30.0}),
    ]
    own = OwnShipSpec(start=(1000.0, 5000.0), heading=0.0, speed=5.0, goal=(9000.0, 5000.0))
    return ScenarioSpec(name="gw", own_ship=own, targets=targets, time_limit=3000.0)


def _drive(w: World, n: int, k0: int = 0) -> None:
    for k in range(k0, k0 + n):
        w.step(0.02 * math.sin(0.01 * k), 5.0)


def test_world_snapshot_restore_repeats_give_way_traffic_bit_for_bit() -> None:
    spec = _scenario()
    a = World(spec, np.random.default_rng(7))
    _drive(a, 150)
    assert a.traffic.avoiding.any()  # mid-encounter: a latched give-way target is altering course
    snap = a.snapshot()
    _drive(a, 400, 150)
    first = (a.trajectory(), a.roles.copy(), a.traffic.roles.copy(), a.traffic.avoiding.copy())
    a.restore(snap)
    _drive(a, 400, 150)
    second = (a.trajectory(), a.roles.copy(), a.traffic.roles.copy(), a.traffic.avoiding.copy())
    for name in ("time", "position", "heading", "course", "speed"):
        np.testing.assert_array_equal(getattr(first[0], name), getattr(second[0], name))
    for x, y in zip(first[1:], second[1:]):
        np.testing.assert_array_equal(x, y)
    # a deep copy of the Traffic alone continues identically too
    b = World(spec, np.random.default_rng(7))
    _drive(b, 150)
    tr = copy.deepcopy(b.traffic)
    for k in range(150, 400):
        np.testing.assert_array_equal(tr.commands(b.time, b.fleet)[0], b.traffic.commands(b.time, b.fleet)[0])
        _drive(b, 1, k)


@pytest.mark.parametrize("many", [False, True], ids=["own_ship_rules", "many_vessel_rules"])
def test_far_targets_skip_the_tracker_without_changing_anything(many: bool) -> None:
    """Targets beyond the re-arm range are not re-tracked every step; updating them anyway gives the same run
    (for the single-ship rules and for the rules towards every vessel, ``give_way_to``)."""
    spec = _scenario()
    kw = {"give_way_to": list(range(1 + len(spec.targets)))} if many else {}
    a, b = World(spec, np.random.default_rng(3), **kw), World(spec, np.random.default_rng(3), **kw)
    _drive(a, 1)
    _drive(b, 1)
    b.traffic._r_skip = math.inf  # never skip
    _drive(a, 1200, 1)
    _drive(b, 1200, 1)
    np.testing.assert_array_equal(a.trajectory().position, b.trajectory().position)
    np.testing.assert_array_equal(a.traffic.roles, b.traffic.roles)


def test_give_way_to_the_own_ship_alone_reproduces_the_single_ship_rules_bit_for_bit() -> None:
    """The rules towards several vessels (``give_way_to``) reduce to the single-ship ones with one vessel: the
    single-ship implementation is the oracle."""
    spec = _scenario()
    a, b = World(spec, np.random.default_rng(5)), World(spec, np.random.default_rng(5), give_way_to=[0])
    altered = False
    for k in range(1500):
        _drive(a, 1, k)
        _drive(b, 1, k)
        np.testing.assert_array_equal(a.traffic.roles, b.traffic.roles)
        np.testing.assert_array_equal(a.traffic.avoiding, b.traffic.avoiding)
        np.testing.assert_array_equal(b.traffic.roles, [p[0] for p in b.traffic.pair_roles])
        altered |= bool(b.traffic.avoiding.any())
    assert altered  # the comparison covers give-way alterations, not only straight running
    np.testing.assert_array_equal(a.trajectory().position, b.trajectory().position)


def test_give_way_to_rejects_bad_rows() -> None:
    with pytest.raises(ValueError, match="give_way_to"):
        World(_scenario(), np.random.default_rng(0), give_way_to=[0, 9])
    with pytest.raises(ValueError, match="give_way_to"):
        Traffic([BehaviourSpec("give_way")], np.random.default_rng(0), give_way_to=[0, 0])
