"""Tests of the global-local coordinator: guidance values, CTE feedback, replan requests, errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from sb3_colregs.planning.coordinator import Coordinator, CoordinatorConfig, UnreachableGoalError
from sb3_colregs.world.chart import Chart
from sb3_colregs.world.current import CurrentField

RES = 25.0
START = np.array([1012.5, 2012.5])  # cell centres: the grid path is one straight column
GOAL = np.array([7012.5, 2012.5])


@pytest.fixture(scope="module")
def open_chart() -> Chart:
    return Chart([], area=(0.0, 8000.0, 0.0, 4000.0), resolution=RES)


def _sample(route: np.ndarray, step: float = 2.0) -> np.ndarray:
    seg = np.diff(route, axis=0)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(seg[:, 0], seg[:, 1]))])
    ss = np.arange(0.0, s[-1], step)
    return np.stack([np.interp(ss, s, route[:, 0]), np.interp(ss, s, route[:, 1])], axis=1)


def test_guidance_on_straight_route_matches_hand_values(open_chart: Chart) -> None:
    co = Coordinator(open_chart, CoordinatorConfig(waypoint_spacing=100.0, n_lookahead=3, acceptance_radius=50.0))
    route = co.plan(START, GOAL)
    np.testing.assert_allclose(route[:, 1], START[1])  # straight north along the column
    np.testing.assert_array_equal(route[[0, -1]], [START, GOAL])
    g = co.update(np.array([3000.0, 2100.0]), 0.1, 0.0)
    assert g.cross_track_error == pytest.approx(87.5)  # 87.5 m east of a northbound route: starboard
    assert g.heading_error == pytest.approx(-0.1)
    assert g.course == pytest.approx(0.0)
    assert g.along_track == pytest.approx(3000.0 - 1012.5)
    assert g.distance_to_goal == pytest.approx(math.hypot(4012.5, 87.5))
    assert g.route_length == pytest.approx(6000.0)
    # Next waypoints: ahead of the ship's projection, 100 m apart on the route (the one at 3012.5 is
    # 88 m away, outside the 50 m acceptance radius).
    np.testing.assert_allclose(g.waypoints[:, 0], [3012.5, 3112.5, 3212.5])
    np.testing.assert_allclose(g.waypoints[:, 1], START[1])
    assert not g.replanned
    g = co.update(np.array([3050.0, 1950.0]), -3.0, 1.0)
    assert g.cross_track_error == pytest.approx(-62.5)  # west = port
    assert g.heading_error == pytest.approx(3.0)  # 0 − (−3) = 3 < π: turn 3 rad to starboard
    g = co.update(np.array([3100.0, 1950.0]), -3.2, 2.0)
    assert g.heading_error == pytest.approx(3.2 - 2 * math.pi)  # 3.2 > π wraps to the port turn


def test_heading_error_wraps_and_port_side_on_southbound_route(open_chart: Chart) -> None:
    co = Coordinator(open_chart)
    co.plan(GOAL, START)  # southbound: course π
    g = co.update(np.array([4000.0, 2112.5]), -3.1, 0.0)
    assert abs(g.course) == pytest.approx(math.pi)
    # Route course π, heading −3.1: π − (−3.1) = 6.2416 → wrapped −0.04159.
    assert g.heading_error == pytest.approx(math.pi + 3.1 - 2 * math.pi)
    # 100 m east of a southbound route is on its port side.
    assert g.cross_track_error == pytest.approx(-100.0)
    assert g.along_track == pytest.approx(7012.5 - 4000.0)


def test_lookahead_pads_with_goal_and_segment_advances(open_chart: Chart) -> None:
    co = Coordinator(open_chart, CoordinatorConfig(n_lookahead=4, acceptance_radius=30.0))
    co.plan(START, GOAL)
    g = co.update(np.array([6990.0, 2012.5]), 0.0, 0.0)
    np.testing.assert_allclose(g.waypoints, np.repeat(GOAL[None], 4, axis=0))
    assert g.distance_to_goal == pytest.approx(22.5)


def _held_off(co: Coordinator, position: np.ndarray, t_end: float) -> list[float]:
    return [t for t in np.arange(0.0, t_end, 1.0) if co.update(position, 0.0, float(t)).replanned]


def test_sustained_cross_track_error_inflates_once_and_new_route_leaves_the_area(open_chart: Chart) -> None:
    cfg = CoordinatorConfig(cte_max=100.0, cte_time=30.0, inflation_radius=250.0, inflation_factor=4.0,
                            replan_cooldown=10.0)
    co = Coordinator(open_chart, cfg)
    co.plan(START, GOAL)
    ship = np.array([3000.0, 2162.5])  # CTE +150 m > cte_max
    # Held off for 29 s: nothing happens yet.
    assert _held_off(co, ship, 30.0) == []
    assert np.all(co.route_multipliers == 1.0)
    # Keep holding: exactly one inflation + replan at t = cte_time, none after (new route starts here).
    replans = [t for t in np.arange(30.0, 200.0) if co.update(ship, 0.0, float(t)).replanned]
    assert replans == [30.0]
    assert [r for _, r in co.replan_log] == ["initial", "cross-track error"]
    # Inflated cells = capsule of radius 250 m around the route stretch s ∈ [s0 − 250, s0 + 250],
    # s0 = 1987.5 m (the ship never moved): north 2750..3250 m on the route line (independent geometry).
    mult = co.route_multipliers
    rows, cols = np.meshgrid(np.arange(open_chart.shape[0]), np.arange(open_chart.shape[1]), indexing="ij")
    centres = open_chart.cell_center(rows.ravel(), cols.ravel())
    n_clamped = np.clip(centres[:, 0], 2750.0, 3250.0)
    dist = np.hypot(centres[:, 0] - n_clamped, centres[:, 1] - START[1])
    inflated = mult.ravel() > 1.0
    assert np.all(inflated[dist <= 249.0]) and not np.any(inflated[dist > 250.0])
    assert np.all(mult.ravel()[inflated] == 4.0)
    # The new route starts at the ship and leaves the inflated area for good, much sooner than the
    # straight line to the goal (what an open-sea replan gives without the inflation) would.
    route = co.route
    np.testing.assert_array_equal(route[0], ship)
    pts = _sample(route)
    inside = mult[open_chart.cell_of(pts)] > 1.0
    last_inside = np.flatnonzero(inside).max()
    assert np.all(inside[: last_inside + 1]) and not np.any(inside[last_inside + 1 :])
    straight = _sample(np.stack([ship, GOAL]))
    assert inside.sum() < 0.7 * np.sum(mult[open_chart.cell_of(straight)] > 1.0)


def test_intermittent_cross_track_error_does_not_accumulate(open_chart: Chart) -> None:
    co = Coordinator(open_chart, CoordinatorConfig(cte_max=100.0, cte_time=30.0))
    co.plan(START, GOAL)
    off, on = np.array([3000.0, 2162.5]), np.array([3000.0, 2012.5])
    for t in range(120):
        # 20 s off, 1 s back on the route: never 30 s continuously.
        assert not co.update(off if t % 21 < 20 else on, 0.0, float(t)).replanned
    assert len(co.replan_log) == 1


@pytest.mark.parametrize("planner", ["dstar", "two_level"])
def test_request_replan_avoids_predicted_obstacle_and_respects_cooldown(open_chart: Chart, planner: str) -> None:
    cfg = CoordinatorConfig(obstacle_radius=300.0, obstacle_factor=10.0, replan_cooldown=20.0, planner=planner)
    co = Coordinator(open_chart, cfg)
    co.plan(START, GOAL)
    ship = np.array([2000.0, 2012.5])
    target = np.array([4000.0, 2012.5])  # predicted to lie still on the route
    assert np.min(np.hypot(*(_sample(co.route) - target).T)) < 1.0
    co.set_predicted_obstacles(np.repeat(target[None, None], 10, axis=1), dt=10.0)
    assert not co.update(ship, 0.0, 0.0).replanned  # costs alone do not replan
    co.request_replan("DCPA below safe distance")
    g = co.update(ship, 0.0, 1.0)
    assert g.replanned and co.replan_log[-1] == (1.0, "DCPA below safe distance")
    # The smoothed route rounds corners by less than a cell.
    assert np.min(np.hypot(*(_sample(co.route) - target).T)) > 300.0 - RES
    # A second request within the cooldown waits for it to end.
    co.request_replan("again")
    assert [t for t in np.arange(2.0, 30.0) if co.update(ship, 0.0, float(t)).replanned] == [21.0]
    # Clearing the layer and replanning gives the straight route back.
    co.set_predicted_obstacles(np.zeros((0, 10, 2)), dt=10.0, replan=True)
    assert co.update(ship, 0.0, 50.0).replanned
    np.testing.assert_allclose(co.route[:, 1], START[1], atol=1e-6)
    np.testing.assert_array_equal(co.costs, co.base_costs)


def test_uniform_current_keeps_the_straight_route(open_chart: Chart) -> None:
    """In a uniform current the time-optimal track between two points is the straight line."""
    current = CurrentField(uniform=(0.0, 1.0))
    co = Coordinator(open_chart, CoordinatorConfig(planner="two_level"), current=current, ship_speed=5.0)
    route = co.plan(START, GOAL)
    np.testing.assert_allclose(route[:, 1], START[1], atol=1e-6)
    with pytest.raises(ValueError, match="ship_speed"):
        Coordinator(open_chart, current=current)


def test_unreachable_goal_raises_at_plan_time() -> None:
    ring = shapely.Point(5000.0, 2000.0).buffer(800.0).difference(shapely.Point(5000.0, 2000.0).buffer(500.0))
    chart = Chart([ring], area=(0.0, 8000.0, 0.0, 4000.0), resolution=RES)
    co = Coordinator(chart)
    with pytest.raises(UnreachableGoalError, match="no sea route"):
        co.plan(START, np.array([5000.0, 2000.0]))  # inside the ring
    with pytest.raises(UnreachableGoalError, match="land"):
        co.plan(START, np.array([5000.0, 2650.0]))  # on the ring
    with pytest.raises(UnreachableGoalError, match="outside"):
        co.plan(START, np.array([9000.0, 2000.0]))
    assert issubclass(UnreachableGoalError, ValueError)
    with pytest.raises(RuntimeError, match="plan"):
        Coordinator(chart).update(START, 0.0, 0.0)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("cte_max", 0.0),
        ("cte_time", -1.0),
        ("inflation_factor", 1.0),
        ("replan_cooldown", float("nan")),
        ("n_lookahead", 0),
        ("min_turn_radius", float("inf")),
        ("connectivity", 6),
        ("planner", "rrt"),
        ("obstacle_factor", 0.5),
    ],
)
def test_invalid_config_raises_naming_the_field(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=field):
        CoordinatorConfig(**{field: value})
