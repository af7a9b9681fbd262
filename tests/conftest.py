"""Helpers shared by the test modules (``from conftest import ...``; pytest puts ``tests/`` on the path).

- :func:`grid_dijkstra`: scipy's Dijkstra on a grid graph whose edge weights each test defines itself, the
  independent oracle of the D* Lite and A* tests;
- :func:`open_water`: a hand-built scenario with Viknes 830 ships in the default area;
- the ``rng`` and ``one_torch_thread`` fixtures.

It also pins torch to one intra-op thread (see below).
"""

from __future__ import annotations

import math
import os

# One torch thread per test process: pytest -n 2 on a 2-core machine would otherwise run 2 × 2 intra-op threads
# that spin against each other (a checkpoint episode took 3 minutes instead of 10 s). Set before torch loads.
os.environ.setdefault("OMP_NUM_THREADS", "1")

from collections.abc import Callable, Sequence

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from sb3_colregs.world.spec import CurrentSpec, IslandSpec, OwnShipSpec, ScenarioSpec, TargetSpec

MOVES4 = [(1, 0), (0, 1), (-1, 0), (0, -1)]
MOVES8 = [*MOVES4, (1, 1), (1, -1), (-1, 1), (-1, -1)]

EdgeWeight = Callable[[tuple[int, int], tuple[int, int]], float]


def grid_dijkstra(shape: tuple[int, int], weight: EdgeWeight, start, goal, connectivity: int = 8) -> float:
    """Cost of the cheapest start → goal path on a grid graph, by scipy's Dijkstra (the planners' oracle).

    :param shape: (rows, cols) of the grid.
    :param weight: the cost of the directed edge a → b between neighbouring cells (inf: no edge), written by
        each test from its own definition so that the oracle does not share code with the planner.
    :param start: (row, col).
    :param goal: (row, col).
    :param connectivity: 4 or 8.
    """
    rows, cols = shape
    src, dst, w = [], [], []
    for i in range(rows):
        for j in range(cols):
            for di, dj in MOVES8 if connectivity == 8 else MOVES4:
                k, m = i + di, j + dj
                if 0 <= k < rows and 0 <= m < cols:
                    c = weight((i, j), (k, m))
                    if math.isfinite(c):
                        src.append(i * cols + j)
                        dst.append(k * cols + m)
                        w.append(c)
    graph = csr_matrix((w, (src, dst)), shape=(rows * cols, rows * cols))
    return float(dijkstra(graph, directed=True, indices=start[0] * cols + start[1])[goal[0] * cols + goal[1]])


def open_water(
    targets: Sequence[tuple[float, float, float, float]] = (),
    *,
    start: tuple[float, float] = (1000.0, 5000.0),
    heading: float = 0.0,
    speed: float = 5.0,
    goal: tuple[float, float] = (9000.0, 5000.0),
    islands: Sequence[Sequence[tuple[float, float]]] = (),
    current: tuple[float, float] = (0.0, 0.0),
    time_limit: float | None = None,
    name: str = "open-water",
) -> ScenarioSpec:
    """A hand-built scenario in the default 10 km area: a Viknes 830 own ship and Viknes 830 targets.

    :param targets: (north, east, course in rad, speed in m/s) per target, named ts0, ts1, ...
    """
    return ScenarioSpec(
        name=name,
        own_ship=OwnShipSpec(start=start, heading=heading, speed=speed, goal=goal),
        targets=[TargetSpec(name=f"ts{k}", vessel_class="viknes830", north=n, east=e, course=c, speed=s)
                 for k, (n, e, c, s) in enumerate(targets)],
        islands=[IslandSpec(vertices=list(v)) for v in islands],
        current=CurrentSpec(uniform=current),
        time_limit=time_limit,
    )


@pytest.fixture
def rng() -> np.random.Generator:
    """A fresh generator seeded 0."""
    return np.random.default_rng(0)


@pytest.fixture
def one_torch_thread():
    """One torch intra-op thread for the test, whatever OMP_NUM_THREADS says (bit-exact comparisons need it)."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture(params=["python", "numba"])
def dstar_backend(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> str:
    """Run a test on both D* Lite backends (numba: bit-identical to Python, ``tests/test_dstar_numba.py``)."""
    from sb3_colregs.planning import dstar_lite

    if request.param == "numba":
        pytest.importorskip("numba")
    monkeypatch.setattr(dstar_lite, "_default_backend", request.param)
    return request.param
