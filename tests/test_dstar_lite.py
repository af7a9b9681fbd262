"""D* Lite and A* against an independent Dijkstra (scipy.sparse.csgraph) built here from the edge-cost definition."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from conftest import MOVES4, MOVES8, grid_dijkstra

from sb3_colregs.planning.astar import AStar
from sb3_colregs.planning.dstar_lite import DStarLite

#: Every test on both D* Lite backends (the ``dstar_backend`` fixture of ``tests/conftest.py``).
pytestmark = pytest.mark.usefixtures("dstar_backend")


def edge_weight(cost: np.ndarray, a: tuple[int, int], b: tuple[int, int], cell: float = 1.0) -> float:
    """Brief's definition: step length × (cost[a] + cost[b]) / 2, inf past a blocked corner."""
    di, dj = b[0] - a[0], b[1] - a[1]
    if di and dj and (np.isinf(cost[a[0] + di, a[1]]) or np.isinf(cost[a[0], a[1] + dj])):
        return math.inf
    return math.hypot(di, dj) * cell * (cost[a] + cost[b]) / 2.0


def oracle_cost(cost: np.ndarray, start, goal, connectivity: int, cell: float = 1.0) -> float:
    return grid_dijkstra(cost.shape, lambda a, b: edge_weight(cost, a, b, cell), start, goal, connectivity)


def check_path(path, cost_value, grid, start, goal, connectivity, cell: float = 1.0) -> None:
    """Contiguous, in the grid, through free cells, corner rule respected, cost = sum of step costs."""
    assert path[0] == tuple(start) and path[-1] == tuple(goal)
    moves = MOVES8 if connectivity == 8 else MOVES4
    total = 0.0
    for a, b in itertools.pairwise(path):
        assert (b[0] - a[0], b[1] - a[1]) in moves
        assert np.isfinite(grid[a]) and np.isfinite(grid[b])
        step = edge_weight(grid, a, b, cell)
        assert math.isfinite(step), f"corner cut {a}->{b}"
        total += step
    assert cost_value == pytest.approx(total, rel=1e-12)


def random_map(rng: np.random.Generator, shape=(18, 24), uniform: bool = False):
    grid = np.ones(shape)
    if not uniform:
        grid += rng.integers(0, 4, size=shape) * rng.random(shape)
    grid[rng.random(shape) < rng.uniform(0.05, 0.35)] = np.inf
    free = np.argwhere(np.isfinite(grid))
    start, goal = (tuple(int(v) for v in free[k]) for k in rng.choice(len(free), 2, replace=False))
    return grid, start, goal


def octile(a, b) -> float:
    dx, dy = abs(a[0] - b[0]), abs(a[1] - b[1])
    return max(dx, dy) + (math.sqrt(2.0) - 1.0) * min(dx, dy)


@pytest.mark.parametrize("connectivity", [8, 4])
def test_initial_plan_matches_dijkstra(connectivity: int) -> None:
    rng = np.random.default_rng(1234 + connectivity)
    for trial in range(40):
        # Every third map has uniform costs: plateaus of equal keys (the float-tie trap).
        grid, start, goal = random_map(rng, uniform=trial % 3 == 0)
        cell = 1.0 if trial % 2 else 7.5
        expected = oracle_cost(grid, start, goal, connectivity, cell)
        planner = DStarLite(grid, start, goal, connectivity=connectivity, cell_size=cell)
        path, cost = planner.plan()
        astar_path, astar_cost = AStar(grid, connectivity=connectivity, cell_size=cell).search(start, goal)
        if math.isinf(expected):
            assert (path, cost) == ([], math.inf)
            assert planner.rhs_value(start) == math.inf
            assert (astar_path, astar_cost) == ([], math.inf)
            continue
        assert cost == pytest.approx(expected, rel=1e-9)
        assert astar_cost == pytest.approx(expected, rel=1e-9)
        check_path(path, cost, grid, start, goal, connectivity, cell)
        check_path(astar_path, astar_cost, grid, start, goal, connectivity, cell)
        assert planner.stats["tie_rescans"] == 0


def test_open_plateau_large_uniform_grid() -> None:
    """A 60×80 obstacle-free uniform grid: every cell of the start–goal parallelogram has the same key."""
    grid = np.ones((60, 80))
    start, goal = (3, 2), (51, 77)
    path, cost = DStarLite(grid, start, goal).plan()
    dx, dy = 48, 75
    assert cost == pytest.approx((dy - dx) + math.sqrt(2.0) * dx, rel=1e-12)
    check_path(path, cost, grid, start, goal, 8)


@pytest.mark.parametrize("connectivity", [8, 4])
def test_incremental_updates_and_start_moves_match_dijkstra(connectivity: int) -> None:
    rng = np.random.default_rng(99 + connectivity)
    for trial in range(10):
        grid, start, goal = random_map(rng, shape=(16, 20), uniform=trial % 2 == 0)
        planner = DStarLite(grid, start, goal, connectivity=connectivity)
        path, cost = planner.plan()
        km = 0.0
        for _ in range(12):
            kind = rng.integers(5)
            m = int(rng.integers(1, 12))
            cells = np.column_stack([rng.integers(0, grid.shape[0], m), rng.integers(0, grid.shape[1], m)])
            cells = cells[[tuple(c) not in (planner.start, goal) for c in cells]]
            if kind == 0:  # cost increases
                new = np.where(np.isfinite(grid[cells[:, 0], cells[:, 1]]),
                               grid[cells[:, 0], cells[:, 1]] * rng.uniform(1.0, 4.0, len(cells)), np.inf)
            elif kind == 1:  # cost decreases (never below 1)
                new = np.maximum(1.0, grid[cells[:, 0], cells[:, 1]] * rng.uniform(0.2, 1.0, len(cells)))
                new[np.isinf(new)] = np.inf
            elif kind == 2:  # new blockages, preferably on the current path
                if path:
                    on_path = np.array(path[1:-1] or [path[0]])[rng.integers(0, max(1, len(path) - 2), 2)]
                    cells = np.vstack([cells, on_path])
                    cells = cells[[tuple(c) not in (planner.start, goal) for c in cells]]
                new = np.full(len(cells), np.inf)
            elif kind == 3:  # removals of blockages
                blocked = np.argwhere(np.isinf(grid))
                cells = blocked[rng.choice(len(blocked), min(m, len(blocked)), replace=False)]
                new = 1.0 + rng.random(len(cells)) * 3.0
            else:  # the ship moves along its path, then something changes
                if len(path) > 2:
                    steps = int(rng.integers(1, min(5, len(path) - 1)))
                    for nxt in path[1 : steps + 1]:
                        km += octile(planner.start, nxt) if connectivity == 8 else (
                            abs(planner.start[0] - nxt[0]) + abs(planner.start[1] - nxt[1]))
                        planner.move_start(nxt)
                new = 1.0 + rng.random(len(cells))
            grid[cells[:, 0], cells[:, 1]] = new
            planner.update_costs(cells, new)
            assert planner.km == pytest.approx(km, rel=1e-12, abs=1e-12)
            path, cost = planner.plan()
            start = planner.start
            expected = oracle_cost(grid, start, goal, connectivity)
            if math.isinf(expected):
                assert (path, cost) == ([], math.inf)
                assert planner.rhs_value(start) == math.inf
            else:
                assert cost == pytest.approx(expected, rel=1e-9)
                check_path(path, cost, grid, start, goal, connectivity)
        assert planner.stats["tie_rescans"] == 0


def test_float_key_ties_under_blockages_and_start_moves() -> None:
    """Uniform costs (keys equal up to ulps) with blockages on the path and start moves: the float-tie trap.

    With exact lexicographic key comparison this configuration gives wrong costs / a non-terminating path walk on
    several of the ~240 replans (checked by setting ``KEY_QUANTUM`` to 1e-18); with the quantised keys none.
    """
    rng = np.random.default_rng(2)
    for _ in range(25):
        grid, start, goal = random_map(rng, shape=(14, 18), uniform=True)
        grid[np.isinf(grid) & (rng.random(grid.shape) < 0.7)] = 1.0
        planner = DStarLite(grid, start, goal)
        path, _ = planner.plan()
        for _ in range(10):
            m = int(rng.integers(1, 6))
            cells = np.column_stack([rng.integers(0, 14, m), rng.integers(0, 18, m)])
            if len(path) > 3:
                cells = np.vstack([cells, np.array(path)[rng.integers(1, len(path) - 1, 2)]])
            cells = cells[[tuple(c) not in (planner.start, goal) for c in cells]]
            new = np.where(rng.random(len(cells)) < 0.5, np.inf, 1.0)
            if len(path) > 2 and rng.random() < 0.5:
                planner.move_start(path[1])
            grid[cells[:, 0], cells[:, 1]] = new
            planner.update_costs(cells, new)
            path, cost = planner.plan()
            expected = oracle_cost(grid, planner.start, goal, 8)
            if math.isinf(expected):
                assert (path, cost) == ([], math.inf)
            else:
                assert cost == pytest.approx(expected, rel=1e-9)
                check_path(path, cost, grid, planner.start, goal, 8)
        assert planner.stats["tie_rescans"] == 0


def test_moving_obstacle_sequence_matches_dijkstra() -> None:
    """A blob sweeping across the route while the ship advances one cell per step (the benchmark's pattern)."""
    grid = np.ones((30, 40))
    grid[5:12, 15:18] = np.inf
    start, goal = (15, 1), (15, 38)
    planner = DStarLite(grid, start, goal)
    path, _ = planner.plan()
    blob: list[tuple[int, int]] = []
    for step in range(24):
        old = list(blob)
        blob = [(r, c) for r in range(step, step + 3) for c in range(20, 23)]
        freed = [c for c in old if c not in blob]
        cells = freed + blob
        values = [1.0] * len(freed) + [np.inf] * len(blob)
        for c, v in zip(cells, values):
            grid[c] = v
        planner.move_start(path[1])
        planner.update_costs(cells, values)
        path, cost = planner.plan()
        assert cost == pytest.approx(oracle_cost(grid, planner.start, goal, 8), rel=1e-9)
        check_path(path, cost, grid, planner.start, goal, 8)


def test_corner_rule_blocks_diagonal_and_update_reopens_it() -> None:
    grid = np.ones((2, 2))
    grid[0, 1] = np.inf
    planner = DStarLite(grid, (0, 0), (1, 1))
    path, cost = planner.plan()
    assert path == [(0, 0), (1, 0), (1, 1)] and cost == pytest.approx(2.0)
    planner.update_costs([(0, 1)], [1.0])  # the diagonal becomes legal
    path, cost = planner.plan()
    assert path == [(0, 0), (1, 1)] and cost == pytest.approx(math.sqrt(2.0))
    planner.update_costs(np.array([[1, 0]]), np.array([np.inf]))  # blocked again from the other side
    path, cost = planner.plan()
    assert path == [(0, 0), (0, 1), (1, 1)] and cost == pytest.approx(2.0)


def test_hand_computed_cost_multipliers() -> None:
    # Straight row: 1 → 3 → 1 costs (1+3)/2 + (3+1)/2 = 4; the detour over the top row costs 2√2·1 = 2.83.
    grid = np.array([[1.0, 1.0, 1.0], [1.0, 3.0, 1.0]])
    path, cost = DStarLite(grid, (1, 0), (1, 2)).plan()
    assert path == [(1, 0), (0, 1), (1, 2)] and cost == pytest.approx(2.0 * math.sqrt(2.0))
    _, cost4 = DStarLite(grid, (1, 0), (1, 2), connectivity=4).plan()
    assert cost4 == pytest.approx(4.0)  # straight (4.0) ties the detour (1+1+1+1 = 4.0)


def test_unreachable_goal_and_recovery() -> None:
    grid = np.ones((10, 10))
    grid[:, 5] = np.inf
    planner = DStarLite(grid, (2, 1), (7, 8))
    assert planner.plan() == ([], math.inf)
    assert planner.rhs_value((2, 1)) == math.inf
    planner.update_costs([(9, 5)], [1.0])
    _, cost = planner.plan()
    assert cost == pytest.approx(oracle_cost(grid_with(grid, (9, 5), 1.0), (2, 1), (7, 8), 8), rel=1e-9)
    planner.update_costs([(9, 5)], [np.inf])
    assert planner.plan() == ([], math.inf)
    assert planner.rhs_value((2, 1)) == math.inf


def grid_with(grid: np.ndarray, cell, value: float) -> np.ndarray:
    out = grid.copy()
    out[cell] = value
    return out


def test_start_equals_goal_and_blocked_start_after_update() -> None:
    grid = np.ones((4, 4))
    assert DStarLite(grid, (1, 1), (1, 1)).plan() == ([(1, 1)], 0.0)
    planner = DStarLite(grid, (0, 0), (3, 3))
    planner.plan()
    planner.update_costs([(0, 0)], [np.inf])
    assert planner.plan() == ([], math.inf)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"cost_grid": np.ones(5)}, "2-D"),
        ({"cost_grid": np.full((3, 3), 0.5)}, "< 1"),
        ({"cost_grid": np.where(np.eye(3) > 0, np.nan, 1.0)}, "NaN"),
        ({"connectivity": 6}, "connectivity"),
        ({"start": (5, 0)}, "start"),
        ({"goal": (0, -1)}, "goal"),
        ({"start": (1, 1)}, "blocked"),
        ({"goal": (1, 1)}, "blocked"),
        ({"cell_size": 0.0}, "cell_size"),
        ({"current": np.zeros((3, 3, 2))}, "speed"),
        ({"current": np.zeros((3, 2, 2)), "speed": 1.0}, "shape"),
        ({"speed": -1.0}, "speed"),
    ],
)
def test_constructor_value_errors(kwargs, match) -> None:
    grid = np.ones((3, 3))
    grid[1, 1] = np.inf
    args = {"cost_grid": grid, "start": (0, 0), "goal": (2, 2), **kwargs}
    with pytest.raises(ValueError, match=match):
        DStarLite(**args)


def test_update_value_errors() -> None:
    planner = DStarLite(np.ones((3, 3)), (0, 0), (2, 2))
    with pytest.raises(ValueError, match="outside"):
        planner.update_costs([(3, 0)], [2.0])
    with pytest.raises(ValueError, match="same length"):
        planner.update_costs([(1, 0), (1, 1)], [2.0])
    with pytest.raises(ValueError, match="< 1"):
        planner.update_costs([(1, 0)], [0.0])
    with pytest.raises(ValueError, match="NaN"):
        planner.update_costs([(1, 0)], [np.nan])
    with pytest.raises(ValueError, match="outside"):
        planner.move_start((0, 9))


# ---------------------------------------------------------------------------------------------- TwoLevelPlanner
def test_two_level_takes_documented_branch_and_stays_optimal() -> None:
    from sb3_colregs.planning.two_level import TwoLevelConfig, TwoLevelPlanner

    grid = np.ones((30, 30))
    grid[10:20, 14] = np.inf
    start, goal = (2, 2), (27, 27)
    config = TwoLevelConfig(near_goal_fraction=0.25, max_incremental_cells=6, far_fraction=0.9,
                            far_max_incremental_cells=12)
    planner = TwoLevelPlanner(grid, start, goal, config=config)
    path, cost = planner.plan()
    assert cost == pytest.approx(oracle_cost(grid, start, goal, 8), rel=1e-9)
    # (cells, new costs, documented branch, range of rho = nearest goal distance / start goal distance)
    cases = [
        ([(8, 8), (8, 9), (9, 8)], [np.inf] * 3, "incremental", (0.25, 0.9)),  # 3 <= 6 cells
        ([(5, c) for c in range(4, 12)], [5.0] * 8, "fresh", (0.25, 0.9)),  # 8 > 6 cells, rho < far_fraction
        ([(24, 25)], [np.inf], "fresh", (0.0, 0.25)),  # near the goal
        ([(24, 25)], [np.inf], None, (0.0, 0.25)),  # nothing changes
        ([(8, 8), (8, 9), (9, 8)], [1.0] * 3, "incremental", (0.25, 0.9)),
        ([(0, c) for c in range(10)], [3.0] * 10, "incremental", (0.9, 9.0)),  # far: 10 <= 12 cells
        ([(1, c) for c in range(14)], [3.0] * 14, "fresh", (0.9, 9.0)),  # far: 14 > 12 cells
    ]
    for cells, values, mode, (rho_lo, rho_hi) in cases:
        planner.move_start(path[1])
        rho = min(octile(c, goal) for c in cells) / octile(planner.start, goal)
        assert rho_lo <= rho < rho_hi
        for c, v in zip(cells, values):
            grid[c] = v
        assert planner.choose_mode(cells, values) == mode
        planner.update_costs(cells, values)
        assert planner.last_mode == mode
        path, cost = planner.plan()
        assert cost == pytest.approx(oracle_cost(grid, planner.start, goal, 8), rel=1e-9)
        check_path(path, cost, grid, planner.start, goal, 8)
    assert (planner.incremental_replans, planner.fresh_replans) == (3, 3)


def test_two_level_random_sequence_optimal_in_both_modes() -> None:
    from sb3_colregs.planning.two_level import TwoLevelConfig, TwoLevelPlanner

    rng = np.random.default_rng(5)
    grid, start, goal = random_map(rng, shape=(20, 24))
    planner = TwoLevelPlanner(grid, start, goal, config=TwoLevelConfig(max_incremental_cells=4,
                                                                       near_goal_fraction=0.3, far_fraction=1.0))
    path, _ = planner.plan()
    for _ in range(30):
        if len(path) > 2:
            planner.move_start(path[1])
        m = int(rng.integers(1, 8))
        cells = np.column_stack([rng.integers(0, 20, m), rng.integers(0, 24, m)])
        cells = cells[[tuple(c) not in (planner.start, goal) for c in cells]]
        new = np.where(rng.random(len(cells)) < 0.5, np.inf, 1.0 + 2.0 * rng.random(len(cells)))
        grid[cells[:, 0], cells[:, 1]] = new
        planner.update_costs(cells, new)
        path, cost = planner.plan()
        expected = oracle_cost(grid, planner.start, goal, 8)
        if math.isinf(expected):
            assert (path, cost) == ([], math.inf)
        else:
            assert cost == pytest.approx(expected, rel=1e-9)
            check_path(path, cost, grid, planner.start, goal, 8)
    assert planner.incremental_replans > 0 and planner.fresh_replans > 0


def test_two_level_budget_fallback_restarts_from_scratch() -> None:
    """A repair that exceeds its expansion budget is abandoned for a search from scratch, still optimal."""
    from sb3_colregs.planning.two_level import TwoLevelConfig, TwoLevelPlanner

    grid = np.ones((25, 25))
    start, goal = (1, 1), (23, 20)
    cells = [(12, c) for c in range(8, 15)]  # on the diagonal route, mid-way, 7 cells
    for budget, fallbacks in ((1e-9, 1), (10.0, 0), (None, 0)):
        planner = TwoLevelPlanner(grid, start, goal, config=TwoLevelConfig(near_goal_fraction=0.0,
                                                                           budget_fraction=budget))
        planner.plan()
        planner.update_costs(cells, [np.inf] * len(cells))
        assert planner.last_mode == "incremental"
        path, cost = planner.plan()
        assert planner.budget_fallbacks == fallbacks
        blocked = grid.copy()
        blocked[tuple(np.array(cells).T)] = np.inf
        assert cost == pytest.approx(oracle_cost(blocked, start, goal, 8), rel=1e-9)
        check_path(path, cost, blocked, start, goal, 8)


def test_two_level_config_validation() -> None:
    from sb3_colregs.planning.two_level import TwoLevelConfig

    with pytest.raises(ValueError, match="max_incremental_cells"):
        TwoLevelConfig(max_incremental_cells=-1)
    with pytest.raises(ValueError, match="near_goal_fraction"):
        TwoLevelConfig(near_goal_fraction=1.5)
    with pytest.raises(ValueError, match="far_fraction"):
        TwoLevelConfig(near_goal_fraction=0.5, far_fraction=0.4)
    with pytest.raises(ValueError, match="far_max_incremental_cells"):
        TwoLevelConfig(max_incremental_cells=10, far_max_incremental_cells=5)
    with pytest.raises(ValueError, match="budget_fraction"):
        TwoLevelConfig(budget_fraction=0.0)
