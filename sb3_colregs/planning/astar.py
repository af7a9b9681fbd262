"""A* from scratch on the planners' grid graph: the baseline D* Lite is compared against.

Hart, Nilsson & Raphael, "A Formal Basis for the Heuristic Determination of Minimum Cost Paths", IEEE Trans.
SSC 4(2), 1968. Forward search with the same edge costs (directed with a current) and the same consistent
heuristic as :class:`~sb3_colregs.planning.dstar_lite.DStarLite`, a closed set, lazy deletion, and ties on ``f``
broken towards larger ``g`` (deeper vertices first), the usual choice that keeps plateaus of equal ``f`` cheap.
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Sequence

import numpy as np

from sb3_colregs.planning.grid_graph import INF, GridGraph

Cell = tuple[int, int]


class AStar:
    """A* planner over a :class:`GridGraph`.

    :param cost_grid: (rows, cols) multipliers, ``inf`` = blocked, finite values ``≥ 1``.
    :param connectivity: 4 or 8.
    :param current: optional (rows, cols, 2) current (north, east) in m/s.
    :param speed: speed through the water (m/s); required with ``current``.
    :param cell_size: cell edge length (m).
    """

    def __init__(
        self,
        cost_grid: np.ndarray,
        connectivity: int = 8,
        current: np.ndarray | None = None,
        speed: float | None = None,
        cell_size: float = 1.0,
    ) -> None:
        self._graph = GridGraph(cost_grid, connectivity=connectivity, current=current, speed=speed, cell_size=cell_size)
        self.expansions = 0

    @classmethod
    def from_graph(cls, graph: GridGraph) -> AStar:
        """A* on an existing (shared) :class:`GridGraph`."""
        planner = cls.__new__(cls)
        planner._graph = graph
        planner.expansions = 0
        return planner

    @property
    def graph(self) -> GridGraph:
        """The grid graph searched."""
        return self._graph

    def update_costs(
        self, cells: Sequence[tuple[int, int]] | np.ndarray, new_costs: Sequence[float] | np.ndarray
    ) -> None:
        """Change cell cost multipliers (validated like :meth:`GridGraph.set_costs`)."""
        self._graph.set_costs(cells, new_costs)

    def search(self, start: Sequence[int], goal: Sequence[int]) -> tuple[list[Cell], float]:
        """Optimal path from ``start`` to ``goal``.

        :param start: start cell (row, col).
        :param goal: goal cell (row, col).
        :return: (path of cells from start to goal, its cost = sum of step costs); ``([], inf)`` if unreachable.
        :raises ValueError: if a cell is outside the grid.
        """
        graph = self._graph
        cost = graph.cost
        width = graph.width
        s0 = graph.index(start)
        goal_idx = graph.index(goal)
        if cost[s0] == INF or cost[goal_idx] == INF:
            self.expansions = 0
            return [], INF
        dirs = list(zip(graph.offsets, graph.side, graph.factor))
        hs = graph.h_scale
        hx = graph.h_scale * graph.diag_extra
        gr, gc = divmod(goal_idx, width)
        g = [INF] * graph.size
        parent = [-1] * graph.size
        closed = bytearray(graph.size)
        heappush = heapq.heappush
        heappop = heapq.heappop
        g[s0] = 0.0
        heap = [(0.0, 0.0, s0)]
        expanded = 0
        found = False
        while heap:
            _, neg_g, u = heappop(heap)
            if closed[u] or -neg_g > g[u]:
                continue
            closed[u] = 1
            expanded += 1
            if u == goal_idx:
                found = True
                break
            gu = g[u]
            cu = cost[u]
            for off, (s1, s2), fac in dirs:
                t = u + off
                ct = cost[t]
                if ct == INF or closed[t] or cost[u + s1] == INF or cost[u + s2] == INF:
                    continue
                v = gu + fac[u] * (cu + ct)
                if v < g[t]:
                    g[t] = v
                    parent[t] = u
                    r, c = divmod(t, width)
                    dr = r - gr if r > gr else gr - r
                    dc = c - gc if c > gc else gc - c
                    heappush(heap, (v + (hs * dr + hx * dc if dr > dc else hs * dc + hx * dr), -v, t))
        self.expansions = expanded
        if not found:
            return [], INF
        flat = [goal_idx]
        while flat[-1] != s0:
            flat.append(parent[flat[-1]])
        flat.reverse()
        cells = [(r - 1, c - 1) for r, c in (divmod(i, width) for i in flat)]
        steps = []
        for a, b in itertools.pairwise(flat):
            d = graph.offsets.index(b - a)
            steps.append(graph.factor[d][a] * (cost[a] + cost[b]))
        return cells, math.fsum(steps)
