"""Neutral traffic of the team tasks: the ``neutral_behaviours`` mix, its seeding, and give-way neutrals that keep
the rules towards every vessel (team ships and other neutrals, not only fleet row 0)."""

from __future__ import annotations

import math
import warnings
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pettingzoo.test import parallel_api_test, parallel_seed_test
from shapely.geometry import LineString, Point

from sb3_colregs.scenarios._common import draw_behaviours
from sb3_colregs.teams import TaskParams, generate_layout, layout_from_ships, make_heuristic, make_team_env
from sb3_colregs.world.spec import TargetSpec

C = 3000.0
TASKS = ("area_defense", "escort", "pursuit_evasion")
MIX = {"give_way": 0.4, "waypoints": 0.3, "erratic": 0.2}


def _neutral_specs(layout):
    return [layout.spec.targets[r - 1] for r in layout.neutrals]


def _rng_state(rng):
    return rng.bit_generator.state["state"]


@pytest.mark.parametrize("task", TASKS)
def test_default_mix_draws_nothing_and_keeps_the_constant_layout(task):
    base = TaskParams.for_task(task, n_islands=1)
    states, specs = [], []
    for shares in ({}, {"constant": 1.0}, {"give_way": 0.0, "waypoints": 0.0, "erratic": 0.0}):
        rng = np.random.default_rng(11)
        specs.append(generate_layout(replace(base, neutral_behaviours=shares), rng).spec)
        states.append(_rng_state(rng))
    assert specs[0] == specs[1] == specs[2]
    assert states[0] == states[1] == states[2]  # not one extra draw
    assert all(t.behaviour == "constant" for t in _neutral_specs(generate_layout(base, np.random.default_rng(11))))
    # The state comparison can see a draw: a non-zero share costs one uniform per neutral.
    rng = np.random.default_rng(11)
    generate_layout(replace(base, neutral_behaviours={"give_way": 0.5}), rng)
    assert _rng_state(rng) != states[0]


def _episode(seed, **kwargs):
    env = make_team_env("area_defense", n_defenders=2, n_attackers=2, time_limit=60.0, window=1, opponent="evasive",
                        **kwargs)
    env.reset(seed=seed)
    policy, rng = make_heuristic("zone_guard"), np.random.default_rng(0)
    while env.agents:
        env.step(policy.act(env.team_view("blue"), rng))
    return env


def test_default_episode_equals_the_explicit_all_constant_one_and_neutrals_hold_course():
    a = _episode(3)
    b = _episode(3, neutral_behaviours={"constant": 1.0})
    np.testing.assert_array_equal(a.world.trajectory().position, b.world.trajectory().position)
    assert _rng_state(a._rng) == _rng_state(b._rng)  # the evasive feints drew the same numbers
    # Oracle of "holding course": each neutral is where a straight track at its start course and speed puts it.
    traj = a.world.trajectory()
    for row in a.layout.neutrals:
        t = a.layout.spec.targets[row - 1]
        straight = np.array(t.position) + traj.time[:, None] * t.speed * np.array([math.cos(t.course),
                                                                                  math.sin(t.course)])
        np.testing.assert_allclose(traj.position[:, row], straight, atol=1e-6)


@settings(max_examples=6, derandomize=True, deadline=None)
@given(seed=st.integers(0, 10_000), task=st.sampled_from(TASKS))
def test_drawn_kinds_are_draw_behaviours_of_the_layout_generator(seed, task):
    params = TaskParams.for_task(task, n_neutrals=6, neutral_behaviours=MIX)
    layout = generate_layout(params, np.random.default_rng(seed))
    # Recompute: the team placement draws what a layout without neutrals draws, then the kinds are drawn.
    rng = np.random.default_rng(seed)
    no_neutrals = generate_layout(replace(params, n_neutrals=0), rng)
    expected = draw_behaviours(rng, 6, MIX)
    assert [t.behaviour for t in _neutral_specs(layout)] == expected
    # The team starts of a seed do not depend on the mix.
    team = layout.n_blue + layout.n_red
    starts = [layout.spec.own_ship.start] + [t.position for t in layout.spec.targets[: team - 1]]
    plain = [no_neutrals.spec.own_ship.start] + [t.position for t in no_neutrals.spec.targets[: team - 1]]
    assert starts == plain


@settings(max_examples=6, derandomize=True, deadline=None)
@given(seed=st.integers(0, 10_000), task=st.sampled_from(TASKS))
def test_waypoint_neutrals_turn_30_to_90_degrees_inside_the_area_clear_of_the_team_starts(seed, task):
    params = TaskParams.for_task(task, n_neutrals=3, neutral_behaviours={"waypoints": 1.0})
    layout = generate_layout(params, np.random.default_rng(seed))
    team = layout.n_blue + layout.n_red
    starts = [layout.spec.own_ship.start] + [t.position for t in layout.spec.targets[: team - 1]]
    for t in _neutral_specs(layout):
        assert t.behaviour == "waypoints" and len(t.waypoints) == 2
        start, w1, w2 = (np.array(p) for p in (t.position, *t.waypoints))
        assert all(300.0 - 1e-6 <= x <= params.area_size - 300.0 + 1e-6 for w in (w1, w2) for x in w)
        leg1, leg2 = w1 - start, w2 - w1
        turn = math.degrees(abs(math.remainder(math.atan2(leg2[1], leg2[0]) - math.atan2(leg1[1], leg1[0]),
                                               2 * math.pi)))
        assert 30.0 - 1e-6 <= turn <= 90.0 + 1e-6
        assert math.degrees(abs(math.remainder(math.atan2(leg1[1], leg1[0]) - t.course, 2 * math.pi))) < 1e-6
        # The planned route (and on along the last leg) keeps neutral_clearance from every team start (shapely).
        horizon = 2.0 * params.area_size / params.neutral_speed[0]
        rest = t.speed * horizon - np.hypot(*leg1) - np.hypot(*leg2)
        end = w2 + max(rest, 0.0) * leg2 / np.hypot(*leg2)
        route = LineString([start, w1, w2, end])
        assert min(route.distance(Point(*s)) for s in starts) >= params.neutral_clearance - 1e-6


def _crossing(give_way_to: str, behaviour: str):
    """A neutral running north crosses the track of a ship running west from its starboard bow: on straight tracks
    both reach (C, C) at t = 300 s. ``give_way_to`` is the red team ship (fleet row 1, not the world's row 0) or a
    second neutral; blue 0 lies still far away."""
    neutral = TargetSpec(name="n0", vessel_class="viknes830", north=C - 1500.0, east=C, course=0.0, speed=5.0,
                         behaviour=behaviour)
    other = (C, C + 1500.0, -math.pi / 2, 5.0)
    red = other if give_way_to == "team_ship" else (C + 1800.0, C - 1800.0, 0.0, 0.0)
    neutrals = [neutral]
    if give_way_to == "neutral":
        neutrals.append(TargetSpec(name="n1", vessel_class="viknes830", north=other[0], east=other[1],
                                   course=other[2], speed=other[3]))
    layout = layout_from_ships("pursuit_evasion", blue=[(500.0, 500.0, 0.0, 0.0)], red=[red], neutrals=neutrals,
                               escape=((C, C), 2800.0))
    stand_on = make_heuristic("hold_course", avoid_neutrals=False)
    env = make_team_env("pursuit_evasion", layout=layout, opponent=stand_on, window=1, time_limit=450.0)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    while env.agents:
        env.step(stand_on.act(env.team_view("blue"), rng))
    traj = env.world.trajectory()
    other_row = 1 if give_way_to == "team_ship" else 3
    ranges = np.hypot(*(traj.position[:, 2] - traj.position[:, other_row]).T)
    return env, traj.heading[:, 2], ranges


def _dcpa(p, v_own, v_other):
    """Closed-form DCPA of two straight tracks, ``p`` the other ship relative to the own."""
    w = np.asarray(v_other) - np.asarray(v_own)
    t = -float(np.dot(p, w)) / float(np.dot(w, w))
    return float(np.hypot(*(np.asarray(p) + w * max(t, 0.0))))


@pytest.mark.parametrize("give_way_to", ["team_ship", "neutral"])
def test_give_way_neutral_alters_to_starboard_for_the_stand_on_vessel_on_its_starboard_bow(give_way_to):
    p, v_other = np.array([1500.0, 1500.0]), np.array([0.0, -5.0])
    straight = _dcpa(p, [5.0, 0.0], v_other)
    turned = _dcpa(p, 5.0 * np.array([math.cos(math.radians(30)), math.sin(math.radians(30))]), v_other)
    assert straight == pytest.approx(0.0, abs=1e-9) and turned == pytest.approx(549.04, abs=0.01)  # by hand
    env, heading, ranges = _crossing(give_way_to, "give_way")
    assert env.reason == "time_limit" and all(s == "active" for s in env.status.values())
    # A 30° alteration (the behaviour's default turn) to starboard (positive heading change), never to port.
    assert math.degrees(heading.max()) == pytest.approx(30.0, abs=0.5)
    assert math.degrees(heading.min()) > -0.5
    # The passing distance is that of the altered track, less the few seconds the turn takes.
    assert 0.9 * turned <= ranges.min() <= turned + 1.0
    # The control: the same neutral holding course runs into the other ship (the straight-track DCPA of 0).
    _, heading_c, ranges_c = _crossing(give_way_to, "constant")
    assert ranges_c.min() < 10.0 and np.ptp(heading_c) == 0.0


def test_parallel_api_and_seed_tests_pass_with_the_mix_on():
    kwargs = {"n_attackers": 2, "n_neutrals": 4, "time_limit": 40.0, "window": 2,
              "neutral_behaviours": {"give_way": 0.25, "waypoints": 0.25, "erratic": 0.5}}
    env = make_team_env("area_defense", n_defenders=2, **kwargs)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        parallel_api_test(env, num_cycles=40)
    assert not [str(w.message) for w in caught if "pettingzoo" in str(w.filename)]
    assert {t.behaviour for t in _neutral_specs(env.layout)} <= {"constant", "give_way", "waypoints", "erratic"}
    # The erratic neutrals draw from the env's generator: a seed still fixes the episode.
    parallel_seed_test(lambda: make_team_env("escort", n_escorts=2, **kwargs), num_cycles=20)


def test_registered_ids_take_the_mix():
    env = make_team_env("ColregsAreaDefense2v2-v0", n_neutrals=3, neutral_behaviours={"give_way": 1.0})
    env.reset(seed=1)
    assert [t.behaviour for t in _neutral_specs(env.layout)] == ["give_way"] * 3
    assert env.params.neutral_behaviours == {"give_way": 1.0}


@pytest.mark.parametrize(("shares", "message"), [
    ({"zigzag": 0.5}, "unknown behaviour"),
    ({"give_way": 1.5}, r"neutral_behaviours\['give_way'\]"),
    ({"give_way": 0.6, "erratic": 0.6}, "sum to at most 1"),
    ({"give_way": True}, r"neutral_behaviours\['give_way'\]"),
    ([("give_way", 0.5)], "must be a dict"),
])
def test_bad_mixes_raise_naming_the_field(shares, message):
    with pytest.raises(ValueError, match=message):
        make_team_env("area_defense", neutral_behaviours=shares)
