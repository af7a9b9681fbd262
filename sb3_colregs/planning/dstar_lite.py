"""D* Lite (optimised version) on the chart grid, with current-aware (travel-time) edge costs.

Koenig & Likhachev, "D* Lite", AAAI 2002, Fig. 4 "D* Lite (optimized version)", and "Fast Replanning for
Navigation in Unknown Terrain", IEEE T-RO 21(3), 2005. The search runs backward from the goal, so after the
ship moves only the heuristic offset ``km`` changes and vertices near the goal keep their ``g`` values. Edge costs
and the heuristic come from :class:`~sb3_colregs.planning.grid_graph.GridGraph` (directed when a current field is
given: the backward search relaxes predecessor edges with ``c(pred → succ)``).

Keys are ``[min(g, rhs) + h(s_start, s) + km, min(g, rhs)]``. Floating-point trap: with octile (√2) heuristics
and travel times, first key components that are mathematically equal differ by a few ulps, and an exact
lexicographic ``<`` would then ignore the second component: the search stops before all vertices on the
optimal path are consistent (wrong costs, or a looping path extraction). We therefore quantise the first
component to integer multiples of ``KEY_QUANTUM`` (``1e-6`` of the heuristic's cost per cell): values closer than
that are ties decided by ``k2``, in the heap and in the termination test alike, so both use one total order.
Floating-point noise on keys is ~1e-13 of a cell, far below the quantum. If two mathematically equal values
nevertheless straddle a quantum boundary, path extraction detects the inconsistent vertex it would step on and
the search continues through the next quantum before extracting again (``stats["tie_rescans"]`` counts this;
it never happened in the tests). Real key differences below the quantum are 1e-6 cell-costs, far below any
tolerance of interest.

Implementation notes (pure Python, hot loops): flat padded integer indices, per-direction offset tuples, Python
lists for ``g``/``rhs``/costs, ``heapq`` with lazy deletion (an entry is live iff it is the vertex's current
entry, stale entries are compacted once they dominate), local-variable binding and an inlined ``UpdateVertex``.
Path extraction re-uses the tail of the previous path from the first vertex after which nothing changed, so a
replan while the ship advances walks only the part of the route in front of the change.

Backends: ``backend="python"`` runs the methods of this module; ``backend="numba"`` runs the same algorithm
compiled (:mod:`sb3_colregs.planning._dstar_numba`: ComputeShortestPath, path extraction and the ``rhs`` repair
of :meth:`DStarLite.update_costs`), with numpy arrays for the state. The compiled kernels do the same float
operations in the same order, so both give bit-identical ``g``/``rhs``, paths, costs and ``stats``, budgets
included (``tests/test_dstar_numba.py``; the Python backend is the oracle). ``backend="auto"`` (the default,
see :func:`set_default_backend`) uses numba, or, if numba cannot be imported, the Python backend with a
``RuntimeWarning``: numba is a declared dependency, but its wheels lag new CPython releases by months, and the
Python backend computes the very same numbers, only slower (a search 30-50x), so falling back is safe and the
warning says why the planner is slow. ``backend="numba"`` raises ``ImportError`` instead. The first numba planner
after an install or an edit of the kernels compiles them (~20 s of CPU on the development machine);
``cache=True`` keeps the machine code in ``__pycache__`` (keyed on the source's hash), so later processes pay ~1 s
(numba's import and the cache load), once per process.
"""

from __future__ import annotations

import heapq
import math
import warnings
from collections.abc import Sequence
from types import ModuleType

import numpy as np

from sb3_colregs.planning.grid_graph import INF, GridGraph

#: Quantum of the first key component, in units of the heuristic's cost of one straight cell.
KEY_QUANTUM: float = 1e-6
#: Heap size below which stale entries are never compacted away.
_COMPACT_MIN = 1 << 16

Cell = tuple[int, int]

#: Backend names accepted by :class:`DStarLite` (module docstring).
BACKENDS: tuple[str, ...] = ("auto", "numba", "python")
_default_backend = "auto"
# The numba kernels module once imported, or the ImportError of the one attempt per process.
_kernels: ModuleType | ImportError | None = None


def set_default_backend(backend: str) -> None:
    """Set the backend of planners built without an explicit ``backend`` (e.g. inside an env's coordinator).

    The other numba kernels of the env step follow it (the smoothing's segment costs, the observation frame):
    ``"python"`` runs no compiled code at all, with the same results.

    :param backend: ``"auto"``, ``"numba"`` or ``"python"`` (module docstring).
    :raises ValueError: for another name.
    """
    global _default_backend
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    _default_backend = backend


def default_backend() -> str:
    """The backend used when a planner is built with ``backend=None``."""
    return _default_backend


def _numba_kernels(required: bool) -> ModuleType | None:
    """The compiled kernels, or None (with a warning) when numba is missing and not ``required``."""
    global _kernels
    if _kernels is None:
        try:
            # Imported on first use, not with this module: numba's import costs ~0.5 s in every process.
            from sb3_colregs.planning import _dstar_numba

            _kernels = _dstar_numba
        except ImportError as err:
            _kernels = err
    if isinstance(_kernels, ModuleType):
        return _kernels
    err = _kernels
    if required:
        raise ImportError(f"DStarLite(backend='numba') needs numba, which failed to import ({err}); "
                          "install it (pip install numba) or use backend='python'") from err
    warnings.warn(f"numba failed to import ({err}): DStarLite runs its pure-Python backend (the same results, "
                  "a search 30-50x slower); install numba (pip install numba) to compile it", RuntimeWarning,
                  stacklevel=4)
    return None


class DStarLite:
    """Incremental shortest paths from a moving start to a fixed goal on a grid (optimised D* Lite).

    :param cost_grid: (rows, cols) cost multipliers; ``inf`` = blocked, finite values ``≥ 1``.
    :param start: start cell (row, col); row ↔ north, column ↔ east.
    :param goal: goal cell (row, col).
    :param connectivity: 4 or 8 neighbours (8: no corner cutting past blocked cells).
    :param current: optional (rows, cols, 2) current (north, east) in m/s; edge costs become travel times.
    :param speed: ship speed through the water (m/s); required with ``current``.
    :param cell_size: cell edge length (m).
    :param backend: ``"auto"`` (numba if importable, else Python with a warning), ``"numba"`` or ``"python"``
        (module docstring); None: :func:`default_backend`.
    :raises ValueError: invalid grid values, connectivity, current/speed, backend, or a start/goal outside the grid
        or blocked.
    :raises ImportError: ``backend="numba"`` without an importable numba.
    """

    def __init__(
        self,
        cost_grid: np.ndarray,
        start: tuple[int, int],
        goal: tuple[int, int],
        connectivity: int = 8,
        current: np.ndarray | None = None,
        speed: float | None = None,
        cell_size: float = 1.0,
        backend: str | None = None,
    ) -> None:
        graph = GridGraph(cost_grid, connectivity=connectivity, current=current, speed=speed, cell_size=cell_size)
        self._init_from_graph(graph, start, goal, backend)

    @classmethod
    def from_graph(
        cls, graph: GridGraph, start: tuple[int, int], goal: tuple[int, int], backend: str | None = None
    ) -> DStarLite:
        """Planner on an existing :class:`GridGraph` (shared, not copied: cost updates go through this planner).

        :param graph: the grid graph.
        :param start: start cell.
        :param goal: goal cell.
        :param backend: as in the constructor.
        :return: a planner with a fresh search state.
        """
        planner = cls.__new__(cls)
        planner._init_from_graph(graph, start, goal, backend)
        return planner

    def _init_from_graph(
        self, graph: GridGraph, start: Sequence[int], goal: Sequence[int], backend: str | None = None
    ) -> None:
        if backend is None:
            backend = _default_backend
        if backend not in BACKENDS:
            raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
        kernels = None if backend == "python" else _numba_kernels(required=backend == "numba")
        self._graph = graph
        start_idx = self._free_index(start, "start")
        self._goal = self._free_index(goal, "goal")
        self._invq = 1.0 / (KEY_QUANTUM * graph.h_scale)
        self._h_straight = graph.h_scale
        self._h_extra = graph.h_scale * graph.diag_extra
        # Per direction: (offset, side offset 1, side offset 2, factor of the forward edge, factor of the reverse
        # edge as seen from the neighbour). The reverse factor list belongs to the opposite direction.
        self._dirs = [
            (off, side[0], side[1], graph.factor[d], graph.factor[graph.opposite[d]])
            for d, (off, side) in enumerate(zip(graph.offsets, graph.side))
        ]
        # Orthogonal moves need no corner check; diagonal moves keep the two side offsets.
        self._orth = [(off, fwd, rev) for (off, _, _, fwd, rev), (di, dj) in zip(self._dirs, graph.moves)
                      if not (di and dj)]
        self._diag = [d for d, (di, dj) in zip(self._dirs, graph.moves) if di and dj]
        self.stats: dict[str, int] = {"expansions": 0, "last_expansions": 0, "tie_rescans": 0, "plans": 0}
        self._nb: _NumbaState | None = None if kernels is None else _NumbaState(graph)
        self._set_start_index(start_idx)
        self.reset()

    def _free_index(self, cell: Sequence[int], name: str) -> int:
        try:
            idx = self._graph.index(cell)
        except ValueError as err:
            raise ValueError(f"{name} {tuple(int(c) for c in cell)} is outside the grid: {err}") from None
        if self._graph.cost[idx] == INF:
            raise ValueError(f"{name} {tuple(int(c) for c in cell)} is a blocked cell")
        return idx

    def _set_start_index(self, idx: int) -> None:
        self._start = idx
        self._start_rc = divmod(idx, self._graph.width)

    def reset(self) -> None:
        """Discard the search state (``g``, ``rhs``, queue, ``km``): the next :meth:`plan` searches from scratch."""
        if self._nb is not None:
            self._km = 0.0
            self._tick = 1
            self._nb.reset(self._goal, int(self._h(self._goal) * self._invq))
            return
        n = self._graph.size
        self._g: list[float] = [INF] * n
        self._rhs: list[float] = [INF] * n
        self._entry: list[tuple[int, float, int] | None] = [None] * n
        self._heap: list[tuple[int, float, int]] = []
        self._km = 0.0
        # Path cache for extraction: (flat path, step costs, tick); vertices stamped with a later tick changed g or
        # an outgoing edge cost.
        self._stamp: list[int] = [0] * n
        self._tick = 1
        self._cache: tuple[list[int], list[float], int] | None = None
        self._compact_at = _COMPACT_MIN
        goal = self._goal
        self._rhs[goal] = 0.0
        entry = (int(self._h(goal) * self._invq), 0.0, goal)
        self._entry[goal] = entry
        self._heap.append(entry)

    # ------------------------------------------------------------------ public API
    @property
    def backend(self) -> str:
        """The backend that runs the search: ``"numba"`` or ``"python"``."""
        return "python" if self._nb is None else "numba"

    @property
    def graph(self) -> GridGraph:
        """The grid graph (edge-cost model) the planner searches."""
        return self._graph

    @property
    def start(self) -> Cell:
        """Current start cell."""
        return self._graph.cell(self._start)

    @property
    def goal(self) -> Cell:
        """Goal cell."""
        return self._graph.cell(self._goal)

    @property
    def km(self) -> float:
        """Accumulated heuristic offset: the sum of ``h(previous start, new start)`` over start moves."""
        return self._km

    def g_value(self, cell: Sequence[int]) -> float:
        """``g`` of a cell (cost-to-goal estimate of the last expansion)."""
        if self._nb is not None:
            return float(self._nb.g[self._graph.index(cell)])
        return self._g[self._graph.index(cell)]

    def rhs_value(self, cell: Sequence[int]) -> float:
        """``rhs`` of a cell (one-step look-ahead cost to the goal; ``inf`` at the start means no path)."""
        if self._nb is not None:
            return float(self._nb.rhs[self._graph.index(cell)])
        return self._rhs[self._graph.index(cell)]

    def step_cost(self, a: Sequence[int], b: Sequence[int]) -> float:
        """Cost of the move ``a → b`` under the current costs."""
        return self._graph.step_cost(a, b)

    def move_start(self, cell: tuple[int, int]) -> None:
        """Move the start (the ship) to ``cell``; ``km`` grows by ``h(old start, new start)``.

        A start that is blocked (e.g. by a later cost update) is allowed and gives no path.

        :param cell: new start cell.
        :raises ValueError: if the cell is outside the grid.
        """
        idx = self._graph.index(cell)
        if idx == self._start:
            return
        self._km += self._h(idx)
        self._set_start_index(idx)

    def update_costs(
        self, cells: Sequence[tuple[int, int]] | np.ndarray, new_costs: Sequence[float] | np.ndarray
    ) -> None:
        """Change cell cost multipliers and repair ``rhs`` of every vertex with a changed outgoing edge.

        Changing cell ``x`` changes the edges into and out of ``x`` and, through the corner rule, the diagonal
        edges between its orthogonal neighbours; all of them leave ``x`` or one of its neighbours, so those are
        the vertices whose ``rhs`` is recomputed (Fig. 4, lines 39'-46', applied per vertex).

        :param cells: (m, 2) cells.
        :param new_costs: (m,) new multipliers (``inf`` = blocked, finite ``≥ 1``).
        :raises ValueError: cells outside the grid, mismatched lengths, NaN or values < 1.
        """
        changed = self._graph.set_costs(cells, new_costs)
        if not changed:
            return
        if self._nb is not None:
            self._nb.repair_rhs(changed, self._goal, self._start_rc, self._km, self._tick)
            return
        offsets = self._graph.offsets
        tails = set(changed)
        for x in changed:
            tails.update([x + off for off in offsets])
        stamp = self._stamp
        tick = self._tick
        for s in tails:
            stamp[s] = tick
        tails.discard(self._goal)
        for s in tails:
            self._rhs[s] = self._best_successor(s)[0]
            self._update_vertex(s)

    def plan(self) -> tuple[list[Cell], float]:
        """Repair the search and extract the optimal path.

        :return: ``(path, cost)`` with the path from start to goal as (row, col) cells and its cost (sum of step
            costs); ``([], inf)`` when the goal is unreachable (``rhs(start) = inf``).
        """
        self.stats["plans"] += 1
        before = self.stats["expansions"]
        self._compute_shortest_path(extra_buckets=0)
        found = self._extract()
        if found is None:
            # A quantum-boundary straddle left a vertex of the optimal path inconsistent (module docstring).
            self.stats["tie_rescans"] += 1
            self._compute_shortest_path(extra_buckets=1)
            found = self._extract()
            if found is None:
                raise RuntimeError("D* Lite path extraction met an inconsistent vertex after a rescan")
        self.stats["last_expansions"] = self.stats["expansions"] - before
        self._maybe_compact()
        path, steps = found
        if len(path) == 0:
            return [], INF
        width = self._graph.width
        if isinstance(path, np.ndarray):
            rows, cols = np.divmod(path, width)
            return list(zip((rows - 1).tolist(), (cols - 1).tolist())), math.fsum(steps.tolist())
        cells = [(r - 1, c - 1) for r, c in (divmod(i, width) for i in path)]
        return cells, math.fsum(steps)

    # ------------------------------------------------------------------ internals
    def _h(self, s: int) -> float:
        """Heuristic from the current start to flat index ``s``."""
        r, c = divmod(s, self._graph.width)
        sr, sc = self._start_rc
        dr = r - sr if r > sr else sr - r
        dc = c - sc if c > sc else sc - c
        if dr > dc:
            return self._h_straight * dr + self._h_extra * dc
        return self._h_straight * dc + self._h_extra * dr

    def _best_successor(self, s: int) -> tuple[float, int]:
        """``(min over successors s' of c(s, s') + g(s'), argmin)``; ``(inf, -1)`` when none is finite."""
        cost = self._graph.cost
        g = self._g
        cs = cost[s]
        best = INF
        arg = -1
        if cs == INF:
            return best, arg
        for off, s1, s2, fwd, _ in self._dirs:
            t = s + off
            if cost[s + s1] == INF or cost[s + s2] == INF:
                continue
            v = fwd[s] * (cs + cost[t]) + g[t]
            if v < best:
                best = v
                arg = t
        return best, arg

    def _update_vertex(self, s: int) -> None:
        gs = self._g[s]
        rs = self._rhs[s]
        if gs != rs:
            m = gs if gs < rs else rs
            entry = (int((m + self._h(s) + self._km) * self._invq), m, s)
            self._entry[s] = entry
            heapq.heappush(self._heap, entry)
        else:
            self._entry[s] = None

    def repair(self, max_expansions: int) -> bool:
        """Run the search repair (ComputeShortestPath) for at most ``max_expansions`` vertex expansions.

        The state stays valid when the budget runs out: a later :meth:`repair` or :meth:`plan` continues it, or
        :meth:`reset` discards it (this is how :class:`~sb3_colregs.planning.two_level.TwoLevelPlanner` bounds a
        repair that turns out dearer than a fresh search).

        :param max_expansions: expansion budget (≥ 0).
        :return: whether the repair finished within the budget.
        """
        if max_expansions < 0:
            raise ValueError(f"max_expansions must be >= 0, got {max_expansions!r}")
        before = self.stats["expansions"]
        done = self._compute_shortest_path(extra_buckets=0, max_expansions=max_expansions)
        self.stats["last_expansions"] = self.stats["expansions"] - before
        return done

    def _compute_shortest_path(self, extra_buckets: int, max_expansions: int = -1) -> bool:
        """Fig. 4, ComputeShortestPath, with quantised first key components (module docstring).

        ``UpdateVertex`` and the successor minimum of line 26' are inlined, and orthogonal and diagonal
        neighbours are separate loops (only diagonals need the corner rule): this loop is the planner's cost.

        :param extra_buckets: with 0, stop as soon as the top key is not below the start's key; with 1, also
            expand every vertex whose quantised first key component is at most one quantum above the start's.
        :param max_expansions: stop after this many expansions (negative: no limit).
        :return: False if stopped by ``max_expansions`` before the search was complete.
        """
        if self._nb is not None:
            done, expanded = self._nb.compute(self._start, self._goal, self._start_rc, self._km, self._tick,
                                              extra_buckets, max_expansions)
            self.stats["expansions"] += expanded
            return done
        cost = self._graph.cost
        width = self._graph.width
        orth = self._orth
        diag = self._diag
        g = self._g
        rhs = self._rhs
        entries = self._entry
        heap = self._heap
        heappop = heapq.heappop
        heappush = heapq.heappush
        heapreplace = heapq.heapreplace
        km = self._km
        invq = self._invq
        hs = self._h_straight
        hx = self._h_extra
        start = self._start
        goal = self._goal
        sr, sc = self._start_rc
        stamp = self._stamp
        tick = self._tick
        expanded = 0
        done = True
        while heap:
            top = heap[0]
            u = top[2]
            if entries[u] is not top:
                heappop(heap)
                continue
            g_start = g[start]
            if g_start == rhs[start] and g_start < INF:
                ks1 = int((g_start + km) * invq)
                k1 = top[0]
                if extra_buckets:
                    if k1 > ks1 + extra_buckets:
                        break
                elif k1 > ks1 or (k1 == ks1 and top[1] >= g_start):
                    break
            if expanded == max_expansions:
                done = False
                break
            gu = g[u]
            ru = rhs[u]
            mu = gu if gu < ru else ru
            r, c = divmod(u, width)
            dr = r - sr if r > sr else sr - r
            dc = c - sc if c > sc else sc - c
            k_new = int((mu + (hs * dr + hx * dc if dr > dc else hs * dc + hx * dr) + km) * invq)
            if top[0] < k_new:
                entry = (k_new, mu, u)
                entries[u] = entry
                heapreplace(heap, entry)
                continue
            heappop(heap)
            entries[u] = None
            expanded += 1
            stamp[u] = tick
            cu = cost[u]
            if gu > ru:
                # Overconsistent: g = rhs, then rhs(s) = min(rhs(s), c(s, u) + g(u)) for the predecessors.
                g[u] = ru
                if cu == INF:
                    continue
                lowered = []
                for off, _, rev in orth:
                    s = u + off
                    cs = cost[s]
                    if cs == INF:
                        continue
                    v = rev[s] * (cs + cu) + ru
                    if v < rhs[s]:  # rhs(goal) = 0 < v: the goal is never touched
                        rhs[s] = v
                        lowered.append(s)
                for off, s1, s2, _, rev in diag:
                    s = u + off
                    cs = cost[s]
                    if cs == INF or cost[u + s1] == INF or cost[u + s2] == INF:
                        continue
                    v = rev[s] * (cs + cu) + ru
                    if v < rhs[s]:
                        rhs[s] = v
                        lowered.append(s)
                changed = lowered
            else:
                # Underconsistent: g = inf; predecessors whose rhs came through u look for their next best.
                g[u] = INF
                changed = [u]
                if cu < INF:
                    for off, _, rev in orth:
                        s = u + off
                        cs = cost[s]
                        if cs == INF or s == goal or rhs[s] != rev[s] * (cs + cu) + gu:
                            continue
                        changed.append(s)
                    for off, s1, s2, _, rev in diag:
                        s = u + off
                        cs = cost[s]
                        if (cs == INF or s == goal or cost[u + s1] == INF or cost[u + s2] == INF
                                or rhs[s] != rev[s] * (cs + cu) + gu):
                            continue
                        changed.append(s)
                    for s in changed[1:]:
                        cs = cost[s]
                        best = INF
                        for off, fwd, _ in orth:
                            t = s + off
                            v = fwd[s] * (cs + cost[t]) + g[t]
                            if v < best:
                                best = v
                        for off, s1, s2, fwd, _ in diag:
                            if cost[s + s1] == INF or cost[s + s2] == INF:
                                continue
                            t = s + off
                            v = fwd[s] * (cs + cost[t]) + g[t]
                            if v < best:
                                best = v
                        rhs[s] = best
            # UpdateVertex for every vertex whose rhs (or g) changed.
            for s in changed:
                gs = g[s]
                v = rhs[s]
                if gs != v:
                    m = gs if gs < v else v
                    r, c = divmod(s, width)
                    dr = r - sr if r > sr else sr - r
                    dc = c - sc if c > sc else sc - c
                    entry = (int((m + (hs * dr + hx * dc if dr > dc else hs * dc + hx * dr) + km) * invq), m, s)
                    entries[s] = entry
                    heappush(heap, entry)
                elif entries[s] is not None:
                    entries[s] = None
        self.stats["expansions"] += expanded
        return done

    def _maybe_compact(self) -> None:
        """Drop stale (lazily deleted) heap entries once they dominate the heap (the numba heap does it itself)."""
        if self._nb is not None:
            return
        heap = self._heap
        if len(heap) > self._compact_at:
            entries = self._entry
            live = [e for e in heap if entries[e[2]] is e]
            heapq.heapify(live)
            self._heap = live
            self._compact_at = max(_COMPACT_MIN, 4 * len(live))

    def _extract(self) -> tuple[list[int], list[float]] | tuple[np.ndarray, np.ndarray] | None:
        """Path from the start: greedy ``argmin c + g`` walk, re-using the still valid tail of the last path.

        The walk stops at the goal or at a vertex of the cached path from which on no vertex changed ``g`` and no
        edge changed cost since that path was extracted: that suffix costs the unchanged, correct ``g`` of the
        vertex and is therefore still optimal.

        :return: (flat indices, step costs), ``([], [])`` if unreachable, ``None`` on an inconsistent vertex (the
            numba backend returns arrays).
        """
        if self._nb is not None:
            tick = self._tick
            self._tick = tick + 1
            return self._nb.extract(self._start, self._goal, tick)
        g = self._g
        rhs = self._rhs
        s = self._start
        tick = self._tick
        self._tick = tick + 1
        if rhs[s] == INF:
            self._cache = None
            return [], []
        goal = self._goal
        cache = self._cache
        clean: dict[int, int] = {}
        if cache is not None:
            old_path, old_steps, old_tick = cache
            stamp = self._stamp
            first_clean = 0
            for k in range(len(old_path) - 1, -1, -1):
                if stamp[old_path[k]] > old_tick:
                    first_clean = k + 1
                    break
            clean = {v: k for k, v in enumerate(old_path[first_clean:], first_clean)}
        cost = self._graph.cost
        dirs = self._dirs
        path = [s]
        steps: list[float] = []
        # g strictly decreases along consistent vertices (positive edge costs), so this cannot loop.
        while s != goal:
            if s in clean:
                if g[s] != rhs[s]:
                    return None
                k = clean[s]
                path.pop()
                path.extend(old_path[k:])
                steps.extend(old_steps[k:])
                break
            gs = g[s]
            if gs != rhs[s]:
                return None
            cs = cost[s]
            best = INF
            t_best = -1
            c_best = INF
            for off, s1, s2, fwd, _ in dirs:
                t = s + off
                if cost[s + s1] == INF or cost[s + s2] == INF:
                    continue
                c = fwd[s] * (cs + cost[t])
                v = c + g[t]
                if v < best:
                    best = v
                    t_best = t
                    c_best = c
            if t_best < 0 or not g[t_best] < gs:
                return None
            path.append(t_best)
            steps.append(c_best)
            s = t_best
        self._cache = (path, steps, tick)
        return path, steps


class _NumbaState:
    """Search state of the numba backend (arrays) and the glue to the kernels of :mod:`._dstar_numba`.

    The kernels are looked up on each call (a ``sys.modules`` hit), not stored: the state holds arrays only and
    pickles like the Python backend's.

    :param graph: the grid graph (its numpy mirrors ``cost_np`` and ``factor_np`` are read, never written).
    """

    #: Initial heap rows (the heap grows by doubling, after compacting stale entries).
    _HEAP_ROWS = 4096

    def __init__(self, graph: GridGraph) -> None:
        self._graph = graph
        moves = graph.moves
        self._offsets = np.asarray(graph.offsets, dtype=np.int64)
        self._side1 = np.asarray([s[0] for s in graph.side], dtype=np.int64)
        self._side2 = np.asarray([s[1] for s in graph.side], dtype=np.int64)
        self._opposite = np.asarray(graph.opposite, dtype=np.int64)
        self._orth = np.asarray([d for d, (di, dj) in enumerate(moves) if not (di and dj)], dtype=np.int64)
        self._diag = np.asarray([d for d, (di, dj) in enumerate(moves) if di and dj], dtype=np.int64)
        self._invq = 1.0 / (KEY_QUANTUM * graph.h_scale)
        self._hs = float(graph.h_scale)
        self._hx = float(graph.h_scale * graph.diag_extra)
        size = graph.size
        self.g = np.full(size, INF)
        self.rhs = np.full(size, INF)
        self._cur = np.full(size, -1, dtype=np.int64)
        self._stamp = np.zeros(size, dtype=np.int64)
        self._mark = np.full(size, -1, dtype=np.int64)
        self._heap = np.empty((self._HEAP_ROWS, 4))
        self._n = 0
        self._next_ver = 0
        self._no_path = np.empty(0, dtype=np.int64)
        self._no_steps = np.empty(0)
        self._cache: tuple[np.ndarray, np.ndarray, int] | None = None

    def reset(self, goal: int, goal_key: int) -> None:
        """Fresh state: all ``g``/``rhs`` infinite, ``rhs(goal) = 0``, the goal alone in the heap.

        :param goal: goal vertex.
        :param goal_key: its quantised first key component (a Python int).
        """
        self.g.fill(INF)
        self.rhs.fill(INF)
        self._cur.fill(-1)
        self._stamp.fill(0)
        self._cache = None
        self.rhs[goal] = 0.0
        self._heap[0] = (float(goal_key), 0.0, float(goal), 0.0)
        self._cur[goal] = 0
        self._n = 1
        self._next_ver = 1

    def compute(self, start: int, goal: int, start_rc: tuple[int, int], km: float, tick: int, extra_buckets: int,
                max_expansions: int) -> tuple[bool, int]:
        """Run the compiled ComputeShortestPath; return ``(done, expansions)`` (arguments as the Python method)."""
        from sb3_colregs.planning import _dstar_numba

        graph = self._graph
        done, expanded, self._heap, self._n, self._next_ver = _dstar_numba.compute_shortest_path(
            graph.cost_np, graph.factor_np, self._offsets, self._side1, self._side2, self._opposite, self._orth,
            self._diag, self.g, self.rhs, self._cur, self._stamp, self._heap, self._n, self._next_ver,
            graph.width, start, goal, start_rc[0], start_rc[1], float(km), self._invq, self._hs, self._hx,
            tick, int(extra_buckets), int(max_expansions))
        return bool(done), int(expanded)

    def repair_rhs(self, changed: list[int], goal: int, start_rc: tuple[int, int], km: float, tick: int) -> None:
        """Stamp and repair ``rhs`` of the tails of every edge changed by the cells ``changed`` (flat indices)."""
        from sb3_colregs.planning import _dstar_numba

        graph = self._graph
        self._heap, self._n, self._next_ver = _dstar_numba.repair_rhs(
            graph.cost_np, graph.factor_np, self._offsets, self._side1, self._side2, self.g, self.rhs, self._cur,
            self._stamp, self._mark, self._heap, self._n, self._next_ver, np.asarray(changed, dtype=np.int64),
            graph.width, goal, start_rc[0], start_rc[1], float(km), self._invq, self._hs, self._hx, tick)

    def extract(self, start: int, goal: int, tick: int) -> tuple[np.ndarray, np.ndarray] | None:
        """Compiled path extraction with the path cache; as ``DStarLite._extract`` (``tick`` already advanced)."""
        if self.rhs[start] == INF:
            self._cache = None
            return self._no_path, self._no_steps
        from sb3_colregs.planning import _dstar_numba

        graph = self._graph
        cache = self._cache
        old_path, old_steps, old_tick = (self._no_path, self._no_steps, 0) if cache is None else cache
        ok, path, steps = _dstar_numba.extract(
            graph.cost_np, graph.factor_np, self._offsets, self._side1, self._side2, self.g, self.rhs, self._stamp,
            self._mark, start, goal, old_path, old_steps, old_tick, cache is not None)
        if not ok:
            return None
        self._cache = (path, steps, tick)
        return path, steps
