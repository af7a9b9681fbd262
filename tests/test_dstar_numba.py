"""The numba backend of D* Lite against the pure-Python backend (the oracle): bit-identical state and results.

Every comparison is exact (``==`` on floats, ``np.array_equal`` on arrays): ``g``/``rhs`` of every vertex, the live
queue entries, ``km``, ``stats``, paths, costs and the outcome of budgeted repairs, after random charts (with and
without a current), cost updates, start moves, budgets and resets drawn by Hypothesis.
"""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sb3_colregs.planning import dstar_lite
from sb3_colregs.planning.dstar_lite import DStarLite
from sb3_colregs.planning.grid_graph import GridGraph
from sb3_colregs.planning.two_level import TwoLevelConfig, TwoLevelPlanner

pytest.importorskip("numba")


def live_entries(planner: DStarLite) -> set[tuple[float, float, int]]:
    """The live queue entries ``(k1, k2, vertex)`` of either backend (k1 as a float: the numba heap stores it so)."""
    if planner.backend == "python":
        entries = planner._entry
        return {(float(e[0]), e[1], e[2]) for e in planner._heap if entries[e[2]] is e}
    nb = planner._nb
    rows = nb._heap[: nb._n]
    return {(k1, k2, int(v)) for k1, k2, v, ver in rows.tolist() if nb._cur[int(v)] == ver}


def assert_same_state(py: DStarLite, nb: DStarLite) -> None:
    assert py.backend == "python" and nb.backend == "numba"
    assert np.array_equal(np.asarray(py._g), nb._nb.g)
    assert np.array_equal(np.asarray(py._rhs), nb._nb.rhs)
    assert live_entries(py) == live_entries(nb)
    assert py.km == nb.km
    assert py.stats == nb.stats
    assert py.start == nb.start


def random_chart(rng: np.random.Generator, rows: int, cols: int, p_block: float, uniform: bool, with_current: bool):
    grid = np.ones((rows, cols))
    if not uniform:
        grid += rng.integers(0, 4, size=grid.shape) * rng.random(grid.shape)
    grid[rng.random(grid.shape) < p_block] = np.inf
    free = np.argwhere(np.isfinite(grid))
    if len(free) < 2:
        grid[0, 0] = grid[-1, -1] = 1.0
        free = np.argwhere(np.isfinite(grid))
    start, goal = (tuple(int(v) for v in free[k]) for k in rng.choice(len(free), 2, replace=False))
    kwargs: dict = {"cell_size": float(rng.choice([1.0, 7.5]))}
    if with_current:
        # Strong enough that some edges are impassable (c_perp >= V or ground speed <= 0).
        kwargs["current"] = rng.normal(0.0, 0.8, size=(rows, cols, 2))
        kwargs["speed"] = 1.5
    return grid, start, goal, kwargs


def random_update(rng: np.random.Generator, grid: np.ndarray, protect: set[tuple[int, int]], path: list):
    m = int(rng.integers(1, 10))
    cells = np.column_stack([rng.integers(0, grid.shape[0], m), rng.integers(0, grid.shape[1], m)])
    if path and rng.random() < 0.5:  # hit the current route
        cells = np.vstack([cells, np.array(path)[rng.integers(0, len(path), 3)]])
    cells = cells[[tuple(c) not in protect for c in cells]]
    kind = rng.integers(3)
    if kind == 0:
        new = np.full(len(cells), np.inf)
    elif kind == 1:
        new = 1.0 + 3.0 * rng.random(len(cells))
    else:
        new = np.where(rng.random(len(cells)) < 0.4, np.inf, 1.0 + rng.integers(0, 3, len(cells)).astype(float))
    return cells, new


def run_both(seed: int, rows: int, cols: int, connectivity: int, p_block: float, uniform: bool, with_current: bool,
             n_ops: int) -> None:
    rng = np.random.default_rng(seed)
    grid, start, goal, kwargs = random_chart(rng, rows, cols, p_block, uniform, with_current)
    py = DStarLite(grid, start, goal, connectivity=connectivity, backend="python", **kwargs)
    nb = DStarLite(grid, start, goal, connectivity=connectivity, backend="numba", **kwargs)
    assert_same_state(py, nb)
    path = py.plan()[0]
    assert nb.plan()[0] == path
    assert_same_state(py, nb)
    for _ in range(n_ops):
        op = rng.integers(6)
        if op == 0:  # cost update
            cells, new = random_update(rng, grid, {py.start, goal}, path)
            py.update_costs(cells, new)
            nb.update_costs(cells, new)
        elif op == 1:  # the ship advances along its path (or jumps to a random cell, possibly blocked)
            if len(path) > 1 and rng.random() < 0.8:
                nxt = path[int(rng.integers(1, min(4, len(path))))]
            else:
                nxt = (int(rng.integers(rows)), int(rng.integers(cols)))
            py.move_start(nxt)
            nb.move_start(nxt)
        elif op == 2:  # a budgeted repair (TwoLevelPlanner's use), budgets from 0 up
            budget = int(rng.integers(0, 40))
            assert py.repair(budget) == nb.repair(budget)
        elif op == 3 and rng.random() < 0.3:  # a fresh search cut short by a budget
            py.reset()
            nb.reset()
            budget = int(rng.integers(0, rows * cols))
            assert py.repair(budget) == nb.repair(budget)
        else:
            result = py.plan()
            assert nb.plan() == result
            path = result[0]
        assert_same_state(py, nb)
    result = py.plan()
    assert nb.plan() == result
    assert_same_state(py, nb)
    assert py.stats["tie_rescans"] == 0


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**32 - 1),
    rows=st.integers(1, 14),
    cols=st.integers(2, 16),
    connectivity=st.sampled_from([8, 4]),
    p_block=st.floats(0.0, 0.45),
    uniform=st.booleans(),
    with_current=st.booleans(),
    n_ops=st.integers(0, 25),
)
def test_random_sequences_bit_identical(seed, rows, cols, connectivity, p_block, uniform, with_current, n_ops):
    run_both(seed, rows, cols, connectivity, p_block, uniform, with_current, n_ops)


@pytest.mark.parametrize(("start", "goal", "connectivity"), [((1, 1), (13, 13), 8), ((7, 0), (7, 14), 8),
                                                              ((0, 3), (12, 11), 4)])
def test_budget_cut_inside_key_ties(start, goal, connectivity) -> None:
    """Symmetric uniform charts: many vertices share ``(k1, k2)`` and only the vertex index orders them, so a
    budget that stops the search among them tests the tie order of the heap; every cut point is compared."""
    grid = np.ones((15, 15))
    py = DStarLite(grid, start, goal, connectivity=connectivity, backend="python")
    nb = DStarLite(grid, start, goal, connectivity=connectivity, backend="numba")
    assert py.plan() == nb.plan()
    total = py.stats["last_expansions"]
    for budget in range(total + 1):
        py.reset()
        nb.reset()
        assert py.repair(budget) == nb.repair(budget) == (budget >= total)
        assert_same_state(py, nb)
        assert py.plan() == nb.plan()
        assert_same_state(py, nb)


@pytest.mark.parametrize("seed", range(4))
def test_larger_chart_with_moving_blob_bit_identical(seed: int) -> None:
    """A 60×70 chart, a blob sweeping across the route while the ship advances (the benchmark's pattern)."""
    rng = np.random.default_rng(seed)
    grid = np.ones((60, 70)) + (rng.random((60, 70)) < 0.2)
    grid[rng.random(grid.shape) < 0.1] = np.inf
    start, goal = (2, 3), (55, 66)
    grid[start] = grid[goal] = 1.0
    py = DStarLite(grid, start, goal, backend="python")
    nb = DStarLite(grid, start, goal, backend="numba")
    path, cost = py.plan()
    assert nb.plan() == (path, cost)
    blob: list[tuple[int, int]] = []
    for step in range(20):
        new_blob = [(r, c) for r in range(10 + step, 14 + step) for c in range(30, 34)]
        freed = [c for c in blob if c not in new_blob]
        cells = freed + [c for c in new_blob if c not in blob]
        values = [float(grid[c]) for c in freed] + [np.inf] * (len(cells) - len(freed))
        blob = new_blob
        if len(path) > 1 and path[1] not in cells:
            py.move_start(path[1])
            nb.move_start(path[1])
        py.update_costs(cells, values)
        nb.update_costs(cells, values)
        path, cost = py.plan()
        assert nb.plan() == (path, cost)
        assert_same_state(py, nb)


@pytest.mark.parametrize("budget_fraction", [None, 0.25, 1e-9])
def test_two_level_planner_same_on_both_backends(budget_fraction) -> None:
    rng = np.random.default_rng(7)
    grid, start, goal, _ = random_chart(rng, 24, 28, 0.15, False, False)
    config = TwoLevelConfig(max_incremental_cells=4, near_goal_fraction=0.2, far_fraction=1.0,
                            budget_fraction=budget_fraction)
    planners = [TwoLevelPlanner(grid, start, goal, config=config, backend=b) for b in ("python", "numba")]
    assert [p.planner.backend for p in planners] == ["python", "numba"]
    path = planners[0].plan()[0]
    assert planners[1].plan()[0] == path
    for _ in range(30):
        cells, new = random_update(rng, grid, {planners[0].start, goal}, path)
        nxt = path[1] if len(path) > 2 else None
        results = []
        for p in planners:
            if nxt is not None:
                p.move_start(nxt)
            p.update_costs(cells, new)
            results.append((p.plan(), p.last_mode, p.budget_fallbacks, p.planner.stats))
        assert results[0] == results[1]
        assert_same_state(planners[0].planner, planners[1].planner)
        path = results[0][0][0]


def test_huge_keys_compare_exactly() -> None:
    """Cost multipliers of 1e15 make quantised keys ~1e21, beyond int64: the float keys still match Python's ints."""
    grid = np.full((6, 7), 1e15)
    grid[2, 1:5] = np.inf
    grid[0, 0] = 1.0
    py = DStarLite(grid, (0, 0), (5, 6), backend="python")
    nb = DStarLite(grid, (0, 0), (5, 6), backend="numba")
    assert py.plan() == nb.plan()
    py.update_costs([(4, 3), (1, 5)], [np.inf, 2e15])
    nb.update_costs([(4, 3), (1, 5)], [np.inf, 2e15])
    assert py.plan() == nb.plan()
    assert_same_state(py, nb)


def test_shared_graph_mirror_follows_set_costs() -> None:
    graph = GridGraph(np.ones((5, 5)))
    graph.set_costs([(1, 2), (3, 3)], [np.inf, 4.0])
    assert graph.cost_np.tolist() == graph.cost
    assert np.array_equal(graph.factor_np, np.asarray(graph.factor))
    planner = DStarLite.from_graph(graph, (0, 0), (4, 4), backend="numba")
    assert planner.backend == "numba" and planner.graph is graph
    assert planner.plan() == DStarLite.from_graph(graph, (0, 0), (4, 4), backend="python").plan()


def test_numba_planner_pickles_mid_search() -> None:
    rng = np.random.default_rng(3)
    grid, start, goal, kwargs = random_chart(rng, 20, 20, 0.2, False, True)
    planners = [DStarLite(grid, start, goal, backend=b, **kwargs) for b in ("python", "numba")]
    for p in planners:
        p.plan()
        p.update_costs([(5, 5), (10, 12)], [np.inf, 3.0])
        p.repair(3)
    copies = [pickle.loads(pickle.dumps(p)) for p in planners]
    assert_same_state(*copies)
    assert copies[0].plan() == copies[1].plan() == planners[1].plan()


def test_backend_selection_and_missing_numba(monkeypatch: pytest.MonkeyPatch) -> None:
    grid = np.ones((4, 4))
    with pytest.raises(ValueError, match="backend"):
        DStarLite(grid, (0, 0), (3, 3), backend="cython")
    with pytest.raises(ValueError, match="backend"):
        dstar_lite.set_default_backend("fast")
    assert DStarLite(grid, (0, 0), (3, 3)).backend == "numba"
    monkeypatch.setattr(dstar_lite, "_default_backend", "auto")
    dstar_lite.set_default_backend("python")
    assert dstar_lite.default_backend() == "python"
    assert DStarLite(grid, (0, 0), (3, 3)).backend == "python"
    assert DStarLite(grid, (0, 0), (3, 3), backend="numba").backend == "numba"
    # numba failing to import: "auto" falls back with a warning, "numba" refuses.
    monkeypatch.setattr(dstar_lite, "_kernels", ImportError("No module named 'numba'"))
    with pytest.warns(RuntimeWarning, match="pure-Python backend"):
        planner = DStarLite(grid, (0, 0), (3, 3), backend="auto")
    assert planner.backend == "python"
    assert planner.plan() == ([(0, 0), (1, 1), (2, 2), (3, 3)], pytest.approx(3.0 * math.sqrt(2.0)))
    with pytest.raises(ImportError, match="needs numba"):
        DStarLite(grid, (0, 0), (3, 3), backend="numba")


def test_tiny_key_quantum_rescans_and_failures_identical(monkeypatch: pytest.MonkeyPatch) -> None:
    """With a quantum of 1e-18 (exact float keys: the trap of the module docstring) key ties become ulp-noise, so
    the extraction meets inconsistent vertices and the ``extra_buckets=1`` rescan (or its RuntimeError) runs: both
    backends take the same branches. Keys are then ~1e19-1e20, beyond int64, as Python's ints allow."""
    monkeypatch.setattr(dstar_lite, "KEY_QUANTUM", 1e-18)
    rng = np.random.default_rng(2)
    rescans = 0
    for _ in range(25):
        grid, start, goal = random_chart(rng, 14, 18, 0.2, True, False)[:3]
        grid[np.isinf(grid) & (rng.random(grid.shape) < 0.7)] = 1.0
        pair = [DStarLite(grid, start, goal, backend=b) for b in ("python", "numba")]
        path: list = []
        for _ in range(10):
            outcomes = []
            for p in pair:
                try:
                    outcomes.append(p.plan())
                except RuntimeError as err:
                    outcomes.append(str(err))
            assert outcomes[0] == outcomes[1]
            assert_same_state(*pair)
            if isinstance(outcomes[0], str):
                break
            path = outcomes[0][0]
            cells, new = random_update(rng, grid, {pair[0].start, goal}, path)
            nxt = path[1] if len(path) > 2 and rng.random() < 0.5 else None
            for p in pair:
                if nxt is not None:
                    p.move_start(nxt)
                p.update_costs(cells, new)
        rescans += pair[0].stats["tie_rescans"]
    assert rescans > 0
