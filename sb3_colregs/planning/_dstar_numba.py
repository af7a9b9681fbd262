"""numba kernels of :class:`~sb3_colregs.planning.dstar_lite.DStarLite`'s compiled backend (``backend="numba"``).

Each kernel is a line-by-line translation of the pure-Python method it replaces (``_compute_shortest_path``,
``_extract`` and the ``rhs`` repair of ``update_costs``), with the same floating-point operations in the same order
and the same neighbour order, so the results are bit-identical: numba compiles without ``fastmath``, and LLVM then
neither reassociates nor fuses ``a * b + c`` into an FMA, so every operation is an IEEE double operation exactly as
in CPython. The pure-Python methods stay the oracle (``tests/test_dstar_numba.py`` compares both backends).

Representation (the Python backend's lists and tuples, as arrays):

* ``g``, ``rhs``: float64 per padded vertex; ``stamp``: int64 ticks of the path cache.
* The heap is a binary min-heap in a (capacity, 4) float64 array, one row ``(k1, k2, vertex, version)`` per entry,
  ordered lexicographically by ``(k1, k2, vertex)`` exactly as Python orders the tuples ``(k1, k2, vertex)``.
  ``k1`` is the quantised first key component ``trunc(x)`` stored as a float: ``trunc`` of a double is exact, so
  the float holds the same integer as Python's ``int(x)`` and every comparison gives the same answer, without an
  int64 overflow for huge keys (the test ``k1 > ks1 + e`` is done as ``k1 - ks1 > e``, exact for integer-valued
  doubles and small ``e``). Vertex and version are integers below 2**53, exact in a double.
* ``cur[v]`` is the version of ``v``'s live entry (-1: none); an entry whose version differs is stale. This
  replaces the Python backend's identity test ``entries[v] is entry``.
* The order in which entries of equal ``(k1, k2, vertex)`` leave the heap differs from ``heapq``'s, but at most
  one of them is live, so the sequence of expanded (live) entries is the same: it is fixed by the total order.
* Stale entries are compacted away when the heap array is full (before it grows), not after a plan as in the
  Python backend; this changes the memory only, never the order.

First call after an install or an edit of this file: ~20 s of CPU to compile the three kernels (13 s of it for
ComputeShortestPath); ``cache=True`` stores the machine code in ``__pycache__``, keyed on this file's hash, and a
later process loads it in ~1 s, numba's import included.
"""

from __future__ import annotations

import numpy as np
from numba import njit

_INF = np.inf


@njit(cache=True, inline="always")
def _less(heap: np.ndarray, i: int, k1: float, k2: float, v: float) -> bool:
    """Whether heap row ``i`` orders before the entry ``(k1, k2, v)`` (Python tuple order)."""
    a = heap[i, 0]
    if a != k1:
        return a < k1
    a = heap[i, 1]
    if a != k2:
        return a < k2
    return heap[i, 2] < v


@njit(cache=True, inline="always")
def _greater(heap: np.ndarray, i: int, k1: float, k2: float, v: float) -> bool:
    """Whether heap row ``i`` orders after the entry ``(k1, k2, v)``."""
    a = heap[i, 0]
    if a != k1:
        return a > k1
    a = heap[i, 1]
    if a != k2:
        return a > k2
    return heap[i, 2] > v


@njit(cache=True)
def _sift_down(heap: np.ndarray, n: int, i: int, k1: float, k2: float, v: float, ver: float) -> None:
    """Place the entry ``(k1, k2, v, ver)`` at hole ``i`` and move it down to its place in a heap of ``n`` rows."""
    while True:
        child = 2 * i + 1
        if child >= n:
            break
        right = child + 1
        if right < n and _less(heap, right, heap[child, 0], heap[child, 1], heap[child, 2]):
            child = right
        if not _less(heap, child, k1, k2, v):
            break
        heap[i, 0] = heap[child, 0]
        heap[i, 1] = heap[child, 1]
        heap[i, 2] = heap[child, 2]
        heap[i, 3] = heap[child, 3]
        i = child
    heap[i, 0] = k1
    heap[i, 1] = k2
    heap[i, 2] = v
    heap[i, 3] = ver


@njit(cache=True)
def _pop(heap: np.ndarray, n: int) -> int:
    """Remove the root of a heap of ``n`` rows; return the new size."""
    n -= 1
    if n > 0:
        _sift_down(heap, n, 0, heap[n, 0], heap[n, 1], heap[n, 2], heap[n, 3])
    return n


@njit(cache=True)
def _compact(heap: np.ndarray, n: int, cur: np.ndarray) -> int:
    """Drop stale entries and re-heapify in place; return the new size."""
    m = 0
    for i in range(n):
        if cur[np.int64(heap[i, 2])] == heap[i, 3]:
            if m != i:
                heap[m, 0] = heap[i, 0]
                heap[m, 1] = heap[i, 1]
                heap[m, 2] = heap[i, 2]
                heap[m, 3] = heap[i, 3]
            m += 1
    for i in range(m // 2 - 1, -1, -1):
        _sift_down(heap, m, i, heap[i, 0], heap[i, 1], heap[i, 2], heap[i, 3])
    return m


@njit(cache=True)
def _push(heap: np.ndarray, n: int, k1: float, k2: float, v: int, ver: int, cur: np.ndarray
          ) -> tuple[np.ndarray, int]:
    """Push an entry; when the array is full, compact it first and grow it if it is still over half full."""
    if n == heap.shape[0]:
        n = _compact(heap, n, cur)
        if 2 * n > heap.shape[0]:
            grown = np.empty((2 * heap.shape[0], 4))
            grown[:n] = heap[:n]
            heap = grown
    i = n
    fv = float(v)
    while i > 0:
        parent = (i - 1) >> 1
        if not _greater(heap, parent, k1, k2, fv):
            break
        heap[i, 0] = heap[parent, 0]
        heap[i, 1] = heap[parent, 1]
        heap[i, 2] = heap[parent, 2]
        heap[i, 3] = heap[parent, 3]
        i = parent
    heap[i, 0] = k1
    heap[i, 1] = k2
    heap[i, 2] = fv
    heap[i, 3] = float(ver)
    return heap, n + 1


@njit(cache=True, inline="always")
def _key1(m: float, u: int, width: int, sr: int, sc: int, hs: float, hx: float, km: float, invq: float) -> float:
    """Quantised first key component, ``int((m + h(start, u) + km) * invq)`` of the Python backend, as a float."""
    r = u // width
    c = u - r * width
    dr = r - sr if r > sr else sr - r
    dc = c - sc if c > sc else sc - c
    if dr > dc:
        h = hs * dr + hx * dc
    else:
        h = hs * dc + hx * dr
    return np.trunc((m + h + km) * invq)


@njit(cache=True)
def compute_shortest_path(
    cost: np.ndarray, factor: np.ndarray, offsets: np.ndarray, side1: np.ndarray, side2: np.ndarray,
    opposite: np.ndarray, orth: np.ndarray, diag: np.ndarray,
    g: np.ndarray, rhs: np.ndarray, cur: np.ndarray, stamp: np.ndarray, heap: np.ndarray, n: int, next_ver: int,
    width: int, start: int, goal: int, sr: int, sc: int, km: float, invq: float, hs: float, hx: float,
    tick: int, extra_buckets: int, max_expansions: int,
) -> tuple[bool, int, np.ndarray, int, int]:
    """``DStarLite._compute_shortest_path`` (Python backend), translated statement by statement.

    :param cost: (size,) flat padded cost multipliers.
    :param factor: (directions, size) edge factors, ``factor[d, a]`` for the edge leaving ``a`` in direction ``d``.
    :param offsets: (directions,) flat neighbour offsets.
    :param side1: (directions,) first side offset of each direction (the target itself for orthogonal moves).
    :param side2: (directions,) second side offset.
    :param opposite: (directions,) the opposite direction.
    :param orth: orthogonal directions, in the graph's direction order.
    :param diag: diagonal directions, in the graph's direction order.
    :param g: (size,) ``g`` values (updated in place).
    :param rhs: (size,) ``rhs`` values (updated in place).
    :param cur: (size,) version of each vertex's live heap entry, -1 for none (updated in place).
    :param stamp: (size,) path-cache ticks (updated in place).
    :param heap: (capacity, 4) heap rows ``(k1, k2, vertex, version)``; may be replaced by a larger array.
    :param n: number of heap rows in use.
    :param next_ver: next free entry version.
    :param width: padded grid width.
    :param start: start vertex.
    :param goal: goal vertex.
    :param sr: start row (padded).
    :param sc: start column (padded).
    :param km: heuristic offset.
    :param invq: inverse key quantum.
    :param hs: heuristic cost of a straight cell.
    :param hx: extra heuristic cost of a diagonal cell.
    :param tick: current path-cache tick.
    :param extra_buckets: 0 or 1, as in the Python backend.
    :param max_expansions: expansion budget (negative: none).
    :return: ``(done, expansions, heap, n, next_ver)``.
    """
    changed = np.empty(offsets.shape[0] + 1, np.int64)
    n_orth = orth.shape[0]
    n_diag = diag.shape[0]
    expanded = 0
    done = True
    while n > 0:
        u = np.int64(heap[0, 2])
        if cur[u] != heap[0, 3]:
            n = _pop(heap, n)
            continue
        g_start = g[start]
        if g_start == rhs[start] and g_start < _INF:
            ks1 = np.trunc((g_start + km) * invq)
            k1 = heap[0, 0]
            if extra_buckets:
                # k1 > ks1 + extra_buckets on integers; exact as a difference of integer-valued doubles.
                if k1 - ks1 > extra_buckets:
                    break
            elif k1 > ks1 or (k1 == ks1 and heap[0, 1] >= g_start):
                break
        if expanded == max_expansions:
            done = False
            break
        gu = g[u]
        ru = rhs[u]
        mu = gu if gu < ru else ru
        k_new = _key1(mu, u, width, sr, sc, hs, hx, km, invq)
        if heap[0, 0] < k_new:
            # heapreplace with the re-keyed entry.
            cur[u] = next_ver
            _sift_down(heap, n, 0, k_new, mu, float(u), float(next_ver))
            next_ver += 1
            continue
        n = _pop(heap, n)
        cur[u] = -1
        expanded += 1
        stamp[u] = tick
        cu = cost[u]
        nch = 0
        if gu > ru:
            # Overconsistent: g = rhs, then rhs(s) = min(rhs(s), c(s, u) + g(u)) for the predecessors.
            g[u] = ru
            if cu == _INF:
                continue
            for k in range(n_orth):
                d = orth[k]
                s = u + offsets[d]
                cs = cost[s]
                if cs == _INF:
                    continue
                v = factor[opposite[d], s] * (cs + cu) + ru
                if v < rhs[s]:
                    rhs[s] = v
                    changed[nch] = s
                    nch += 1
            for k in range(n_diag):
                d = diag[k]
                s = u + offsets[d]
                cs = cost[s]
                if cs == _INF or cost[u + side1[d]] == _INF or cost[u + side2[d]] == _INF:
                    continue
                v = factor[opposite[d], s] * (cs + cu) + ru
                if v < rhs[s]:
                    rhs[s] = v
                    changed[nch] = s
                    nch += 1
        else:
            # Underconsistent: g = inf; predecessors whose rhs came through u look for their next best.
            g[u] = _INF
            changed[0] = u
            nch = 1
            if cu < _INF:
                for k in range(n_orth):
                    d = orth[k]
                    s = u + offsets[d]
                    cs = cost[s]
                    if cs == _INF or s == goal or rhs[s] != factor[opposite[d], s] * (cs + cu) + gu:
                        continue
                    changed[nch] = s
                    nch += 1
                for k in range(n_diag):
                    d = diag[k]
                    s = u + offsets[d]
                    cs = cost[s]
                    if (cs == _INF or s == goal or cost[u + side1[d]] == _INF or cost[u + side2[d]] == _INF
                            or rhs[s] != factor[opposite[d], s] * (cs + cu) + gu):
                        continue
                    changed[nch] = s
                    nch += 1
                for j in range(1, nch):
                    s = changed[j]
                    cs = cost[s]
                    best = _INF
                    for k in range(n_orth):
                        d = orth[k]
                        t = s + offsets[d]
                        v = factor[d, s] * (cs + cost[t]) + g[t]
                        if v < best:
                            best = v
                    for k in range(n_diag):
                        d = diag[k]
                        if cost[s + side1[d]] == _INF or cost[s + side2[d]] == _INF:
                            continue
                        t = s + offsets[d]
                        v = factor[d, s] * (cs + cost[t]) + g[t]
                        if v < best:
                            best = v
                    rhs[s] = best
        # UpdateVertex for every vertex whose rhs (or g) changed.
        for j in range(nch):
            s = changed[j]
            gs = g[s]
            v = rhs[s]
            if gs != v:
                m = gs if gs < v else v
                cur[s] = next_ver
                heap, n = _push(heap, n, _key1(m, s, width, sr, sc, hs, hx, km, invq), m, s, next_ver, cur)
                next_ver += 1
            elif cur[s] != -1:
                cur[s] = -1
    return done, expanded, heap, n, next_ver


@njit(cache=True)
def repair_rhs(
    cost: np.ndarray, factor: np.ndarray, offsets: np.ndarray, side1: np.ndarray, side2: np.ndarray,
    g: np.ndarray, rhs: np.ndarray, cur: np.ndarray, stamp: np.ndarray, mark: np.ndarray,
    heap: np.ndarray, n: int, next_ver: int, changed_cells: np.ndarray,
    width: int, goal: int, sr: int, sc: int, km: float, invq: float, hs: float, hx: float, tick: int,
) -> tuple[np.ndarray, int, int]:
    """The ``rhs`` repair of ``DStarLite.update_costs`` (Python backend) after the costs were written.

    Every changed cell and each of its neighbours (the tails of the changed edges) is stamped, then every tail but
    the goal gets ``rhs = min over successors of c + g`` and an ``UpdateVertex``.

    :param mark: (size,) scratch array, all -1 on entry and on return (deduplicates the tails).
    :param changed_cells: flat indices of the cells whose cost changed.
    :return: ``(heap, n, next_ver)``; the other parameters as in :func:`compute_shortest_path`.
    """
    n_dir = offsets.shape[0]
    tails = np.empty(changed_cells.shape[0] * (n_dir + 1), np.int64)
    n_tails = 0
    for x in changed_cells:
        for k in range(-1, n_dir):
            s = x if k < 0 else x + offsets[k]
            if mark[s] < 0:
                mark[s] = 1
                tails[n_tails] = s
                n_tails += 1
    for j in range(n_tails):
        s = tails[j]
        mark[s] = -1
        stamp[s] = tick
    for j in range(n_tails):
        s = tails[j]
        if s == goal:
            continue
        # _best_successor(s)[0]
        cs = cost[s]
        best = _INF
        if cs != _INF:
            for d in range(n_dir):
                t = s + offsets[d]
                if cost[s + side1[d]] == _INF or cost[s + side2[d]] == _INF:
                    continue
                v = factor[d, s] * (cs + cost[t]) + g[t]
                if v < best:
                    best = v
        rhs[s] = best
        # _update_vertex(s)
        gs = g[s]
        if gs != best:
            m = gs if gs < best else best
            cur[s] = next_ver
            heap, n = _push(heap, n, _key1(m, s, width, sr, sc, hs, hx, km, invq), m, s, next_ver, cur)
            next_ver += 1
        else:
            cur[s] = -1
    return heap, n, next_ver


@njit(cache=True)
def extract(
    cost: np.ndarray, factor: np.ndarray, offsets: np.ndarray, side1: np.ndarray, side2: np.ndarray,
    g: np.ndarray, rhs: np.ndarray, stamp: np.ndarray, mark: np.ndarray, start: int, goal: int,
    old_path: np.ndarray, old_steps: np.ndarray, old_tick: int, has_cache: bool,
) -> tuple[int, np.ndarray, np.ndarray]:
    """``DStarLite._extract`` (Python backend) after its ``rhs(start) = inf`` test: greedy walk with the path cache.

    :param mark: (size,) scratch array, all -1 on entry and on return (index of a clean cached-path vertex).
    :param old_path: the cached path (flat indices), ignored unless ``has_cache``.
    :param old_steps: its step costs.
    :param old_tick: its tick.
    :param has_cache: whether there is a cached path.
    :return: ``(ok, path, steps)``; ``ok`` is 0 when the walk met an inconsistent vertex (Python: ``None``).
    """
    first_clean = 0
    n_old = old_path.shape[0] if has_cache else 0
    for k in range(n_old - 1, -1, -1):
        if stamp[old_path[k]] > old_tick:
            first_clean = k + 1
            break
    for k in range(first_clean, n_old):
        mark[old_path[k]] = k  # later entries win, as in the Python dict
    n_dir = offsets.shape[0]
    path = np.empty(64, np.int64)
    steps = np.empty(64)
    path[0] = start
    n_path = 1
    n_steps = 0
    ok = 1
    s = start
    # g strictly decreases along consistent vertices (positive edge costs), so this cannot loop.
    while s != goal:
        k = mark[s]
        if k >= 0:
            if g[s] != rhs[s]:
                ok = 0
                break
            n_path -= 1
            need = n_path + n_old - k
            if need > path.shape[0]:
                grown = np.empty(need, np.int64)
                grown[:n_path] = path[:n_path]
                path = grown
                grown_steps = np.empty(need)
                grown_steps[:n_steps] = steps[:n_steps]
                steps = grown_steps
            for j in range(k, n_old):
                path[n_path] = old_path[j]
                n_path += 1
            for j in range(k, old_steps.shape[0]):
                steps[n_steps] = old_steps[j]
                n_steps += 1
            break
        gs = g[s]
        if gs != rhs[s]:
            ok = 0
            break
        cs = cost[s]
        best = _INF
        t_best = -1
        c_best = _INF
        for d in range(n_dir):
            t = s + offsets[d]
            if cost[s + side1[d]] == _INF or cost[s + side2[d]] == _INF:
                continue
            c = factor[d, s] * (cs + cost[t])
            v = c + g[t]
            if v < best:
                best = v
                t_best = t
                c_best = c
        if t_best < 0 or not g[t_best] < gs:
            ok = 0
            break
        if n_path == path.shape[0]:
            grown = np.empty(2 * n_path, np.int64)
            grown[:n_path] = path[:n_path]
            path = grown
            grown_steps = np.empty(2 * n_path)
            grown_steps[:n_steps] = steps[:n_steps]
            steps = grown_steps
        path[n_path] = t_best
        n_path += 1
        steps[n_steps] = c_best
        n_steps += 1
        s = t_best
    for k in range(first_clean, n_old):
        mark[old_path[k]] = -1
    return ok, path[:n_path].copy(), steps[:n_steps].copy()
