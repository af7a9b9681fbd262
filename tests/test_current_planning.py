"""Current-aware (travel-time) planning against a directed Dijkstra built here from the definition."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from conftest import MOVES8, grid_dijkstra
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from sb3_colregs.planning.astar import AStar
from sb3_colregs.planning.dstar_lite import DStarLite
from sb3_colregs.planning.grid_graph import GridGraph

#: Every test on both D* Lite backends (the ``dstar_backend`` fixture of ``tests/conftest.py``).
pytestmark = pytest.mark.usefixtures("dstar_backend")


def ground_speed(c: np.ndarray, u: np.ndarray, speed: float) -> float:
    """Largest G > 0 with |G u − c| = V (water velocity of magnitude V makes the ground track u).

    |G u − c|² = V²  ⇔  G² − 2 G (c·u) + |c|² − V² = 0; the ship can hold the track iff the larger root exists,
    is positive and the discriminant is positive (V > c_perp). Written from the quadratic, not from the brief's
    c_par/c_perp decomposition, so it checks the implementation independently.
    """
    b = float(c @ u)
    disc = b * b - float(c @ c) + speed * speed
    if disc <= 0.0:
        return 0.0
    return b + math.sqrt(disc)


def travel_time(cost, current, speed, a, b, cell) -> float:
    di, dj = b[0] - a[0], b[1] - a[1]
    if np.isinf(cost[a]) or np.isinf(cost[b]):
        return math.inf
    if di and dj and (np.isinf(cost[a[0] + di, a[1]]) or np.isinf(cost[a[0], a[1] + dj])):
        return math.inf
    length = math.hypot(di, dj) * cell
    ground = ground_speed(0.5 * (current[a] + current[b]), np.array([di, dj]) / math.hypot(di, dj), speed)
    if ground <= 0.0:
        return math.inf
    return length / ground * (cost[a] + cost[b]) / 2.0


def oracle_cost(cost, current, speed, start, goal, connectivity=8, cell=1.0) -> float:
    return grid_dijkstra(cost.shape, lambda a, b: travel_time(cost, current, speed, a, b, cell), start, goal,
                         connectivity)


def path_time(path, cost, current, speed, cell=1.0) -> float:
    return sum(travel_time(cost, current, speed, a, b, cell) for a, b in itertools.pairwise(path))


def random_current(rng: np.random.Generator, shape, peak: float) -> np.ndarray:
    """Smooth random field: uniform part plus a vortex, scaled to the given peak speed."""
    rows, cols = shape
    ii, jj = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    ci, cj = rng.uniform(0, rows), rng.uniform(0, cols)
    r2 = (ii - ci) ** 2 + (jj - cj) ** 2 + 1.0
    swirl = np.stack([-(jj - cj), ii - ci], axis=-1) / r2[..., None] * rows
    field = swirl + rng.normal(size=2)
    return field / np.abs(field).max() * peak


@pytest.mark.parametrize("connectivity", [8, 4])
def test_current_aware_plan_matches_directed_dijkstra(connectivity: int) -> None:
    rng = np.random.default_rng(7 + connectivity)
    for _ in range(20):
        shape = (14, 17)
        grid = 1.0 + rng.integers(0, 3, shape) * rng.random(shape)
        grid[rng.random(shape) < 0.2] = np.inf
        speed = 2.0
        # Peaks above V make some edges impassable (V <= c_perp or G <= 0).
        current = random_current(rng, shape, peak=rng.uniform(0.5, 2.6))
        free = np.argwhere(np.isfinite(grid))
        start, goal = (tuple(int(v) for v in free[k]) for k in rng.choice(len(free), 2, replace=False))
        cell = 10.0
        expected = oracle_cost(grid, current, speed, start, goal, connectivity, cell)
        planner = DStarLite(grid, start, goal, connectivity, current=current, speed=speed, cell_size=cell)
        path, cost = planner.plan()
        a_path, a_cost = AStar(grid, connectivity, current=current, speed=speed, cell_size=cell).search(start, goal)
        if math.isinf(expected):
            assert (path, cost) == ([], math.inf) and planner.rhs_value(start) == math.inf
            assert (a_path, a_cost) == ([], math.inf)
            continue
        assert cost == pytest.approx(expected, rel=1e-9)
        assert a_cost == pytest.approx(expected, rel=1e-9)
        assert cost == pytest.approx(path_time(path, grid, current, speed, cell), rel=1e-12)
        assert a_cost == pytest.approx(path_time(a_path, grid, current, speed, cell), rel=1e-12)
        # Direction dependence: the reverse trip is a different directed problem.
        back = DStarLite(grid, goal, start, connectivity, current=current, speed=speed, cell_size=cell).plan()[1]
        assert back == pytest.approx(oracle_cost(grid, current, speed, goal, start, connectivity, cell), rel=1e-9)


def test_current_aware_incremental_updates_match_directed_dijkstra() -> None:
    rng = np.random.default_rng(21)
    shape = (15, 18)
    for _ in range(6):
        grid = 1.0 + rng.random(shape) * 2.0
        grid[rng.random(shape) < 0.15] = np.inf
        current = random_current(rng, shape, peak=1.5)
        free = np.argwhere(np.isfinite(grid))
        start, goal = (tuple(int(v) for v in free[k]) for k in rng.choice(len(free), 2, replace=False))
        planner = DStarLite(grid, start, goal, current=current, speed=1.8, cell_size=5.0)
        path, _ = planner.plan()
        for _ in range(8):
            if len(path) > 2:
                planner.move_start(path[1])
            m = int(rng.integers(1, 8))
            cells = np.column_stack([rng.integers(0, shape[0], m), rng.integers(0, shape[1], m)])
            if len(path) > 3:
                cells = np.vstack([cells, np.array(path)[rng.integers(1, len(path) - 1, 2)]])
            cells = cells[[tuple(c) not in (planner.start, goal) for c in cells]]
            new = np.where(rng.random(len(cells)) < 0.5, np.inf, 1.0 + rng.random(len(cells)) * 3.0)
            grid[cells[:, 0], cells[:, 1]] = new
            planner.update_costs(cells, new)
            path, cost = planner.plan()
            expected = oracle_cost(grid, current, 1.8, planner.start, goal, 8, 5.0)
            if math.isinf(expected):
                assert (path, cost) == ([], math.inf)
            else:
                assert cost == pytest.approx(expected, rel=1e-9)
                assert cost == pytest.approx(path_time(path, grid, current, 1.8, 5.0), rel=1e-12)


def test_strong_current_band_changes_route_and_saves_time() -> None:
    """West→east transit with a 1.5 m/s eastward jet 8 rows north of the direct line (V = 2 m/s)."""
    rows, cols, cell, speed = 40, 60, 50.0, 2.0
    grid = np.ones((rows, cols))
    current = np.zeros((rows, cols, 2))
    current[26:31, :, 1] = 1.5
    start, goal = (18, 1), (18, 58)
    plain_path, plain_cost = DStarLite(grid, start, goal, cell_size=cell).plan()
    assert plain_cost == pytest.approx(57 * cell)  # straight along row 18
    path, t_current = DStarLite(grid, start, goal, current=current, speed=speed, cell_size=cell).plan()
    assert path != plain_path
    assert max(r for r, _ in path) >= 26  # it rides the jet
    t_plain = path_time(plain_path, grid, current, speed, cell)
    assert t_plain == pytest.approx(57 * cell / speed)  # still water on row 18
    assert t_current == pytest.approx(path_time(path, grid, current, speed, cell), rel=1e-12)
    assert t_current < 0.85 * t_plain
    assert t_current == pytest.approx(oracle_cost(grid, current, speed, start, goal, 8, cell), rel=1e-9)


def test_hand_computed_ground_speeds() -> None:
    """Cross current 1 m/s on a north edge at V = 2: G = √3; head current 1: G = 1; cross current ≥ V: blocked."""
    grid = np.ones((2, 1))
    east = np.zeros((2, 1, 2))
    east[..., 1] = 1.0
    graph = GridGraph(grid, current=east, speed=2.0, cell_size=10.0)
    assert graph.step_cost((0, 0), (1, 0)) == pytest.approx(10.0 / math.sqrt(3.0))
    south = np.zeros((2, 1, 2))
    south[..., 0] = -1.0
    graph = GridGraph(grid, current=south, speed=2.0, cell_size=10.0)
    assert graph.step_cost((0, 0), (1, 0)) == pytest.approx(10.0)  # against: G = 2 − 1
    assert graph.step_cost((1, 0), (0, 0)) == pytest.approx(10.0 / 3.0)  # with: G = 2 + 1
    strong = east * 2.0
    graph = GridGraph(grid, current=strong, speed=2.0, cell_size=10.0)
    assert graph.step_cost((0, 0), (1, 0)) == math.inf  # V <= c_perp
    head = south * 2.5
    graph = GridGraph(grid, current=head, speed=2.0, cell_size=10.0)
    assert graph.step_cost((0, 0), (1, 0)) == math.inf  # G = 2 − 2.5 < 0
    # The planner reports no path on such a grid, and still-water travel time with speed only.
    assert DStarLite(grid, (0, 0), (1, 0), current=head, speed=2.0).plan() == ([], math.inf)
    assert DStarLite(grid, (0, 0), (1, 0), speed=2.0, cell_size=10.0).plan()[1] == pytest.approx(5.0)


def test_heuristic_is_admissible_under_current() -> None:
    """h(start, s) ≤ true travel time to every reachable s (directed Dijkstra from the start, reversed roles)."""
    rng = np.random.default_rng(3)
    shape = (12, 13)
    grid = np.ones(shape)
    current = random_current(rng, shape, peak=1.2)
    graph = GridGraph(grid, current=current, speed=1.5, cell_size=20.0)
    src, dst, w = [], [], []
    for i in range(shape[0]):
        for j in range(shape[1]):
            for di, dj in MOVES8:
                k, m = i + di, j + dj
                if 0 <= k < shape[0] and 0 <= m < shape[1]:
                    c = travel_time(grid, current, 1.5, (i, j), (k, m), 20.0)
                    if math.isfinite(c):
                        src.append(i * shape[1] + j)
                        dst.append(k * shape[1] + m)
                        w.append(c)
    dist = dijkstra(csr_matrix((w, (src, dst)), shape=(grid.size, grid.size)), directed=True)
    for a in range(grid.size):
        for b in range(0, grid.size, 7):
            h = graph.heuristic_index(graph.index(divmod(a, shape[1])), graph.index(divmod(b, shape[1])))
            assert h <= dist[a, b] * (1 + 1e-12)
