"""The heuristics' land / teammate clearance layer: around an island, clear of a teammate aimed at the same point,
a no-op in open water, a faithful turn model, deterministic given the seed."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pytest
from shapely.geometry import LineString, Point

from sb3_colregs.teams import layout_from_ships, make_heuristic, make_team_env
from sb3_colregs.teams.avoidance import Clearance, candidate_offsets, clear_heading, rollout
from sb3_colregs.teams.heuristics import Heuristic
from sb3_colregs.world.spec import IslandSpec
from sb3_colregs.world.vessel import VIKNES_830

C = 3000.0
L = VIKNES_830.length


def _play(env, policy, seed=0):
    env.reset(seed=seed)
    rng = np.random.default_rng(0)
    while env.agents:
        env.step(policy.act(env.team_view("blue"), rng))
    return env.world.trajectory()


ISLAND = Point(C - 500.0, C).buffer(250.0, 8)  # a 250 m island 1 km north of (C − 1500, C)
ISLANDS = [IslandSpec(vertices=[(float(x), float(y)) for x, y in ISLAND.exterior.coords[:-1]])]


def _island_on_the_line():
    blue, red = (C - 1500.0, C, 0.0, 4.0), (C + 600.0, C, 0.0, 3.0)  # the evader runs north, away
    layout = layout_from_ships("pursuit_evasion", blue=[blue], red=[red], escape=((C, C), 2800.0), islands=ISLANDS)
    env = make_team_env("pursuit_evasion", layout=layout, opponent="hold_course", window=1, time_limit=900.0)
    return env, ISLAND, LineString([blue[:2], red[:2]])


@pytest.mark.parametrize("avoid_land", [False, True])
def test_a_pursuer_goes_around_the_island_on_its_line_to_the_target(avoid_land):
    env, island, line = _island_on_the_line()
    assert line.intersects(island)  # the construction: pure pursuit leads over the island
    traj = _play(env, make_heuristic("greedy_pursuit", avoid_land=avoid_land))
    land = env.world.chart.distance_to_land(traj.position[:, 0])
    if not avoid_land:  # the old steering: straight on to the beach
        assert env.status["pursuer_0"] == "grounded" and env.outcome() == "loss"
        return
    assert env.status == {"pursuer_0": "active", "evader_0": "captured"} and env.outcome() == "win"
    assert land.min() >= 0.9 * Clearance().land_clearance  # kept its clearance, far from grounding (L/2)
    # Around, not through: it left the line by more than the island's radius on the way.
    lateral = np.abs(traj.position[:, 0, 1] - C)
    assert lateral.max() > 250.0


@dataclass
class _ToPoint(Heuristic):
    """Every ship heads for ``point`` at full speed (two ships on mirrored courses meet there)."""

    name: ClassVar[str] = "to_point"
    point: tuple[float, float] = (C + 400.0, C)

    def commands(self, view, rng):
        return [(math.atan2(self.point[1] - view.position[i, 1], self.point[0] - view.position[i, 0]),
                 float(view.max_speed[i])) for i in range(view.n)]


@pytest.mark.parametrize("avoid_teammates", [False, True])
def test_teammates_aimed_at_the_same_point_do_not_collide(avoid_teammates):
    # Mirrored starts 400 √2 m from P = (C + 400, C), both heading for it at 8 m/s: on straight lines both are at
    # P at t = 400 √2 / 8 = 70.7 s, a separation of 0 (by hand).
    p = np.array([C + 400.0, C])
    blue = [(C, C - 400.0, math.radians(45.0), 8.0), (C, C + 400.0, math.radians(-45.0), 8.0)]
    t_meet = [math.hypot(*(p - b[:2])) / 8.0 for b in blue]
    assert t_meet[0] == t_meet[1] == pytest.approx(70.71, abs=0.01)
    layout = layout_from_ships("pursuit_evasion", blue=blue, red=[(C - 2000.0, C, 0.0, 0.0)],
                               escape=((C, C), 2800.0))
    env = make_team_env("pursuit_evasion", layout=layout, opponent="hold_course", window=1, time_limit=200.0)
    traj = _play(env, _ToPoint(avoid_teammates=avoid_teammates, point=(float(p[0]), float(p[1]))))
    sep = np.hypot(*(traj.position[:, 0] - traj.position[:, 1]).T)
    if not avoid_teammates:  # the old steering ran them into each other
        assert env.status["pursuer_0"] == env.status["pursuer_1"] == "collided"
        return
    assert all(env.status[a] == "active" for a in ("pursuer_0", "pursuer_1"))
    assert sep.min() > L  # the collision distance (L_i + L_j) / 2 + margin 0
    assert sep.min() > 0.8 * Clearance().team_distance
    # Still going for the point: each of them got there (within 100 m) in the episode.
    assert all(np.hypot(*(traj.position[:, k] - p).T).min() < 100.0 for k in (0, 1))


def test_candidates_alternate_starboard_first_up_to_half_a_turn():
    got = np.degrees(candidate_offsets(math.radians(45.0)))
    np.testing.assert_allclose(got, [0.0, 45.0, -45.0, 90.0, -90.0, 135.0, -135.0, 180.0], atol=1e-9)
    assert len(candidate_offsets(math.radians(10.0))) == 36  # 0, ±10 .. ±170, 180


def test_rollout_predicts_where_the_simulated_ship_goes():
    # Oracle: the world's own integration of a ship steered by the same controller to the same heading.
    env = make_team_env("pursuit_evasion", layout=layout_from_ships(
        "pursuit_evasion", blue=[(C, C, 0.0, 5.0)], red=[(C + 2000.0, C + 2000.0, 0.0, 0.0)],
        escape=((C, C), 2900.0)), opponent="hold_course", window=1, time_limit=100.0)
    env.reset(seed=0)
    from sb3_colregs.teams import steer

    target = math.radians(120.0)
    predicted = rollout(env.team_view("blue"), 0, np.array([target]), 8.0, 40)[0]
    actual = []
    for _ in range(40):
        env.step({"pursuer_0": steer(env.team_view("blue"), 0, target, 8.0, avoid=False, clearance=None)})
        actual.append(env.team_view("blue").position[0].copy())
    err = np.hypot(*(predicted - np.array(actual)).T)
    # The model leaves out the rudder's rate limit and the acceleration caps: within a ship length over a 120°
    # turn and about 300 m of run.
    assert err.max() < L
    assert float(np.hypot(*(np.array(actual)[-1] - (C, C)))) > 250.0


def test_the_layer_bends_only_a_heading_whose_path_meets_land():
    env, _, _ = _island_on_the_line()
    env.reset(seed=0)
    view = env.team_view("blue")
    # 750 m from the island's shore: too far for the look-ahead (400 m), every heading is kept, bit for bit.
    assert clear_heading(view, 0, 0.0, 8.0, Clearance()) == 0.0
    near = layout_from_ships("pursuit_evasion", blue=[(C - 1050.0, C, 0.0, 8.0)], red=[(C + 600.0, C, 0.0, 3.0)],
                             escape=((C, C), 2800.0), islands=ISLANDS)
    env = make_team_env("pursuit_evasion", layout=near, opponent="hold_course", window=1)
    env.reset(seed=0)
    view = env.team_view("blue")
    # 300 m from the shore: away from it or along it is kept; straight at it is bent, starboard first, by the
    # least multiple of 10° whose path keeps 75 m off. A tangent from 550 m to a 250 m circle is 27° off the
    # centre line, so the bend is more than that.
    assert clear_heading(view, 0, math.pi, 8.0, Clearance()) == math.pi
    assert clear_heading(view, 0, math.pi / 2, 8.0, Clearance()) == math.pi / 2
    bent = clear_heading(view, 0, 0.0, 8.0, Clearance())
    assert math.radians(27.0) < bent <= math.radians(90.0)
    assert clear_heading(view, 0, 0.0, 8.0, Clearance(land=False)) == 0.0


def test_heuristics_with_the_layer_are_deterministic_given_the_seed():
    # Two pursuers 120 m apart run at the island towards an evader with random feints (drawn from the env's
    # generator): the layer keeps them off the island and apart, so both its parts are in play.
    layout = layout_from_ships("pursuit_evasion", blue=[(C - 1100.0, C - 60.0, 0.0, 6.0),
                                                        (C - 1100.0, C + 60.0, 0.0, 6.0)],
                               red=[(C + 600.0, C, 0.0, 3.0)], escape=((C, C), 2800.0), islands=ISLANDS)
    feints = make_heuristic("evasive", feint_interval=10.0)

    def run(seed, **kwargs):
        env = make_team_env("pursuit_evasion", layout=layout, time_limit=70.0, window=1, opponent=feints)
        traj = _play(env, make_heuristic("greedy_pursuit", **kwargs), seed=seed)
        return traj.position, env.status

    (a, status), (b, _) = run(4), run(4)
    np.testing.assert_array_equal(a, b)
    assert status["pursuer_0"] == status["pursuer_1"] == "active"
    assert not np.array_equal(a, run(5)[0])  # another seed, other feints
    assert "grounded" in run(4, avoid_land=False)[1].values()  # without the layer the same episode grounds


def test_bad_settings_raise_naming_the_field():
    with pytest.raises(ValueError, match="team_distance"):
        Clearance(team_distance=0.0)
    with pytest.raises(ValueError, match="last_resort"):
        Clearance(last_resort=1.5)
    with pytest.raises(ValueError, match="step"):
        Clearance(step=4.0)
