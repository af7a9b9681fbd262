"""The heuristic team policies do what they claim, on constructed situations, against independent oracles."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from sb3_colregs.teams import intercept_point, layout_from_ships, make_heuristic, make_team_env, steer
from sb3_colregs.teams.heuristics import FlankSplit, GapRunner, SplitRush
from sb3_colregs.world.spec import TargetSpec

C = 3000.0
EAST, NORTH = math.pi / 2, 0.0
RNG = np.random.default_rng(0)


def _bearing(a, b) -> float:
    return math.atan2(float(b[1] - a[1]), float(b[0] - a[0]))


def _roots_intercept(own, speed, target, vel):
    """Oracle: the smallest non-negative real root of |d + v t|² = s² t² by numpy.roots."""
    d = np.asarray(target, float) - np.asarray(own, float)
    v = np.asarray(vel, float)
    roots = np.roots([v @ v - speed ** 2, 2 * d @ v, d @ d])
    real = sorted(r.real for r in roots if abs(r.imag) < 1e-9 and r.real >= 0)
    return np.asarray(target, float) + v * real[0], real[0]


def _env(task, blue, red, *, opponent="hold_course", **kw):
    extra = {"area_defense": {"zone": ((C, C), 300.0)}, "pursuit_evasion": {"escape": ((C, C), 2800.0)}}.get(task, {})
    extra.update(kw.pop("layout_kwargs", {}))
    layout = layout_from_ships(task, blue=blue, red=red, **extra)
    return make_team_env(task, layout=layout, opponent=opponent, window=1, **kw)


@settings(max_examples=60, derandomize=True, deadline=None)
@given(speed=st.floats(1.0, 10.0), tn=st.floats(-3000, 3000), te=st.floats(-3000, 3000),
       vn=st.floats(-8, 8), ve=st.floats(-8, 8))
def test_intercept_point_is_the_first_meeting_of_a_brute_force_search(speed, tn, te, vn, ve):
    target, vel = np.array([tn, te]), np.array([vn, ve])
    if math.hypot(tn, te) < 1.0:
        return
    got = intercept_point(np.zeros(2), speed, target, vel)

    def gap(t: float) -> float:  # > 0 while the interceptor cannot be there yet
        return math.hypot(tn + vn * t, te + ve * t) - speed * t

    grid = np.linspace(0.0, 5000.0, 20001)
    g = np.array([gap(t) for t in grid])
    below = np.flatnonzero(g <= 0.0)
    if not len(below):
        assert got is None or got[1] > 5000.0 - 1.0
        return
    k = int(below[0])
    t_oracle = brentq(gap, grid[k - 1], grid[k]) if k > 0 else 0.0
    assert got is not None
    point, t = got
    assert t == pytest.approx(t_oracle, rel=1e-6, abs=1e-6)
    np.testing.assert_allclose(point, target + vel * t, atol=1e-9)
    assert math.hypot(*point) == pytest.approx(speed * t, rel=1e-9, abs=1e-6)


def test_no_intercept_point_when_the_closing_speed_vanishes():
    # Equal speeds (a = 0) and a target crossing almost square to the line of sight: b is a subnormal negative
    # number, so -c/b overflows to infinity; that meeting never happens.
    got = intercept_point(np.zeros(2), 4.0, np.array([1000.0, 0.0]), np.array([-1e-320, 4.0]))
    assert got is None
    assert intercept_point(np.zeros(2), 4.0, np.array([1000.0, 0.0]), np.array([-4.0, 0.0]))[1] == pytest.approx(125.0)


def test_greedy_pursuit_closes_the_range_monotonically_on_a_straight_running_target():
    # Evader runs east at 4 m/s; the pursuer starts 1 km away, pointing at it.
    env = _env("pursuit_evasion", blue=[(C - 800.0, C - 600.0, math.atan2(600.0, 800.0), 4.0)],
               red=[(C, C, EAST, 4.0)], time_limit=1000.0)
    env.reset(seed=0)
    policy = make_heuristic("greedy_pursuit")
    ranges = []
    while env.agents:
        view = env.team_view("blue")
        ranges.append(math.hypot(*(view.opp_position[0] - view.position[0])))
        env.step(policy.act(view, RNG))
    assert env.outcome() == "win" and env.reason == "opponents_out"
    assert np.all(np.diff(ranges) < 0.0)
    assert ranges[-1] <= 150.0 + 8.0 + 4.0  # captured inside the radius within one step


def test_interceptor_aims_at_the_closed_form_intercept_point():
    # Pursuer at its top speed (8 m/s) 1.5 km south-west of an evader crossing east at 4 m/s.
    env = _env("pursuit_evasion", blue=[(C - 1500.0, C, NORTH, 8.0)], red=[(C, C - 1500.0, EAST, 4.0)],
               time_limit=1000.0)
    env.reset(seed=0)
    policy = make_heuristic("intercept")
    view = env.team_view("blue")
    point, _ = _roots_intercept(view.position[0], 8.0, view.opp_position[0], view.opp_velocity[0])
    (heading, speed), = policy.commands(view, RNG)
    assert heading == pytest.approx(_bearing(view.position[0], point), abs=1e-9)
    assert speed == 8.0
    for _ in range(60):
        env.step(policy.act(env.team_view("blue"), RNG))
    view = env.team_view("blue")
    point_now, _ = _roots_intercept(view.position[0], 8.0, view.opp_position[0], view.opp_velocity[0])
    err = math.remainder(float(view.heading[0]) - _bearing(view.position[0], point_now), 2 * math.pi)
    assert abs(math.degrees(err)) < 2.0  # the ship has turned onto the intercept course and holds it
    np.testing.assert_allclose(point_now, point, atol=60.0)  # a straight target keeps the meeting point in place


def test_flank_split_sends_two_ships_to_opposite_flanks():
    # An evader runs west along the line north = C towards two pursuers 2.5 km ahead, 50 m either side of its track.
    blue = [(C - 50.0, C - 2500.0, EAST, 4.0), (C + 50.0, C - 2500.0, EAST, 4.0)]
    env = _env("pursuit_evasion", blue=blue, red=[(C, C, -EAST, 4.0)], time_limit=1000.0)
    env.reset(seed=0)
    policy: FlankSplit = make_heuristic("flank_split")
    view = env.team_view("blue")
    aims = policy.aim_points(view)
    track = np.array([0.0, -1.0])  # west
    side = [float(track[0] * (a - view.opp_position[0])[1] - track[1] * (a - view.opp_position[0])[0]) for a in aims]
    assert side[0] * side[1] < 0  # one aim point on each side of the target's track...
    assert side[0] < 0 < side[1]  # ...each on the ship's own side (no crossing)
    for a in aims:
        assert abs(float(a[0] - view.opp_position[0][0])) == pytest.approx(policy.flank_offset)
    for _ in range(160):
        env.step(policy.act(env.team_view("blue"), RNG))
    view = env.team_view("blue")
    assert view.position[0][0] < C - 250.0 < C + 250.0 < view.position[1][0]  # split to the two flanks
    while env.agents:
        env.step(policy.act(env.team_view("blue"), RNG))
    assert env.outcome() == "win"


def test_zone_guard_holds_the_perimeter_point_in_the_attackers_bearing():
    bearing = math.radians(60.0)
    attacker = (C + 3000.0 * math.cos(bearing) * 0.8, C + 3000.0 * math.sin(bearing) * 0.8, 0.0, 0.0)
    env = _env("area_defense", blue=[(C - 300.0, C - 200.0, NORTH, 0.0)], red=[attacker], time_limit=1000.0)
    env.reset(seed=0)
    policy = make_heuristic("zone_guard")
    for _ in range(300):
        env.step(policy.act(env.team_view("blue"), RNG))
    view = env.team_view("blue")
    guard = np.array([C, C]) + (300.0 + policy.guard_margin) * np.array([math.cos(bearing), math.sin(bearing)])
    assert math.hypot(*(view.position[0] - guard)) < 60.0
    assert float(view.water_speed[0]) < 2.5  # it holds the point rather than circling at speed


def test_zone_guard_intercepts_an_attacker_close_to_its_guard_point():
    env = _env("area_defense", blue=[(C + 600.0, C, NORTH, 0.0)], red=[(C + 1200.0, C + 300.0, math.pi, 5.0)])
    env.reset(seed=0)
    policy = make_heuristic("zone_guard")
    view = env.team_view("blue")
    point, _ = _roots_intercept(view.position[0], 8.0, view.opp_position[0], view.opp_velocity[0])
    (heading, speed), = policy.commands(view, RNG)
    assert (heading, speed) == (pytest.approx(_bearing(view.position[0], point), abs=1e-9), 8.0)


def test_escort_screen_keeps_stations_and_sends_the_nearest_escort():
    escorted = ((C - 1000.0, C, NORTH, 3.0), (C + 2000.0, C))
    blue = [(C - 700.0, C, NORTH, 3.0), (C - 1300.0, C, NORTH, 3.0)]
    env = _env("escort", blue=blue, red=[(C + 2500.0, C + 2500.0, NORTH, 0.0)],
               layout_kwargs={"escorted": escorted})
    env.reset(seed=0)
    policy = make_heuristic("escort_screen")
    view = env.team_view("blue")
    stations = policy.stations(view)
    # Two stations: 300 m ahead (north) and 300 m astern of the escorted ship.
    np.testing.assert_allclose(stations, [[C - 700.0, C], [C - 1300.0, C]], atol=1e-6)
    # An attacker 900 m east of the escorted ship: the nearer escort (the first, ahead) intercepts it.
    env = _env("escort", blue=blue, red=[(C - 900.0, C + 900.0, -math.pi / 2, 5.0)],
               layout_kwargs={"escorted": escorted})
    env.reset(seed=0)
    view = env.team_view("blue")
    cmds = policy.commands(view, RNG)
    point, _ = _roots_intercept(view.position[0], 8.0, view.opp_position[0], view.opp_velocity[0])
    assert cmds[0] == (pytest.approx(_bearing(view.position[0], point), abs=1e-9), 8.0)
    aim = stations[1] + 30.0 * view.escorted_velocity
    assert cmds[1][0] == pytest.approx(_bearing(view.position[1], aim), abs=1e-9)


def test_split_rush_spreads_the_approach_bearings():
    policy: SplitRush = make_heuristic("split_rush")
    # Attackers at bearings 30°, 0°, -30° from the zone centre, 2 km out: slots 50° apart around 0°, in bearing order.
    red = [(C + 2000.0 * math.cos(b), C + 2000.0 * math.sin(b), math.pi, 4.0) for b in map(math.radians,
                                                                                        (30.0, 0.0, -30.0))]
    env = _env("area_defense", blue=[(C - 1000.0, C, NORTH, 0.0)], red=red, learning_team="red")
    env.reset(seed=0)
    view = env.team_view("red")
    np.testing.assert_allclose(np.degrees(policy.slots(view)), [50.0, 0.0, -50.0], atol=1e-9)
    for (heading, _), b, pos in zip(policy.commands(view, RNG), (50.0, 0.0, -50.0), view.position):
        aim = np.array([C, C]) + policy.approach_radius * np.array([math.cos(math.radians(b)),
                                                                    math.sin(math.radians(b))])
        assert heading == pytest.approx(_bearing(pos, aim), abs=1e-9)


def test_gap_runner_takes_the_largest_gap():
    # Pursuers at bearings 0°, 90°, 180° from the arena centre: the largest gap is 180°..360°, its middle 270°.
    blue = [(C + 1000.0, C, NORTH, 0.0), (C, C + 1000.0, NORTH, 0.0), (C - 1000.0, C, NORTH, 0.0)]
    env = _env("pursuit_evasion", blue=blue, red=[(C + 100.0, C + 50.0, NORTH, 0.0)], learning_team="red")
    env.reset(seed=0)
    view = env.team_view("red")
    policy: GapRunner = make_heuristic("gap_runner")
    assert math.degrees(policy.gap_bearing(view, 0)) == pytest.approx(-90.0)
    (heading, _), = policy.commands(view, RNG)
    aim = np.array([C, C - 3000.0])  # escape radius 2800 + 200 m along 270°
    assert heading == pytest.approx(_bearing(view.position[0], aim), abs=1e-9)


def test_evasive_is_pushed_off_by_a_close_pursuer_and_feints_deterministically():
    # A pursuer 300 m straight ahead on the evader's way out (north): the evasive course bends away from it.
    blue = [(C + 300.0, C + 20.0, math.pi, 0.0)]
    env = _env("pursuit_evasion", blue=blue, red=[(C + 10.0, C, NORTH, 4.0)], learning_team="red")
    env.reset(seed=0)
    view = env.team_view("red")
    policy = make_heuristic("evasive")
    direct = _bearing(view.position[0], np.array([C + 3000.0, C]))
    assert abs(math.degrees(policy.heading(view, 0) - direct)) > 30.0
    assert policy.heading(view, 0) < direct  # away from a pursuer on the starboard bow: to port

    def feints(seed: int) -> list[float]:
        rng = np.random.default_rng(seed)
        env = _env("pursuit_evasion", blue=[(C - 2000.0, C, NORTH, 0.0)], red=[(C + 10.0, C, NORTH, 4.0)],
                   learning_team="red", time_limit=300.0)
        env.reset(seed=0)
        p = make_heuristic("evasive")
        p.reset(env.team_view("red"), rng)
        out = []
        for _ in range(200):
            if not env.agents:
                break
            view = env.team_view("red")
            (h, _), = p.commands(view, rng)
            out.append(math.degrees(math.remainder(h - p.heading(view, 0), 2 * math.pi)))
            env.step(p.act(view, rng))
        return out

    a, b, c = feints(1), feints(1), feints(2)
    assert a == b
    assert a != c
    offsets = {round(abs(x)) for x in a}
    assert offsets <= {0, 40} and 40 in offsets  # feints swing exactly feint_angle


def test_steer_turns_to_starboard_for_a_neutral_on_a_collision_course_only():
    neutral = TargetSpec(name="n0", vessel_class="viknes830", north=C + 500.0, east=C, course=math.pi, speed=4.0)
    layout = layout_from_ships("pursuit_evasion", blue=[(C, C, NORTH, 5.0)], red=[(C - 2000.0, C, NORTH, 0.0)],
                               neutrals=[neutral], escape=((C, C), 2800.0))
    env = make_team_env("pursuit_evasion", layout=layout, opponent="hold_course", window=1)
    env.reset(seed=0)
    view = env.team_view("blue")
    # Closing at 9 m/s from 500 m: CPA 0 m in 56 s < 90 s: the command turns 45° to starboard.
    np.testing.assert_array_equal(steer(view, 0, NORTH, 5.0), steer(view, 0, math.radians(45.0), 5.0, avoid=False))
    # Heading west the neutral passes 500 m off: no change.
    west = -math.pi / 2
    np.testing.assert_array_equal(steer(view, 0, west, 5.0), steer(view, 0, west, 5.0, avoid=False))


def test_heuristics_refuse_a_side_or_task_they_do_not_play():
    with pytest.raises(ValueError, match="zone_guard"):
        make_team_env("escort", learning_team="red", opponent="zone_guard")
    with pytest.raises(ValueError, match="direct_rush"):
        make_team_env("escort", learning_team="red", opponent="direct_rush")
    with pytest.raises(ValueError, match="unknown heuristic"):
        make_heuristic("kamikaze")
