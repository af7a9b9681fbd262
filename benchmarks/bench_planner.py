"""Benchmark: optimised D* Lite vs A* from scratch on a 400×400 8-connected chart grid with random islands.

Cases (each D* Lite timing is compared, in the same run, with A* from scratch on the same costs):

* ``initial``: first plan (D* Lite construction reported separately).
* ``blob on path``: a small blob (radius 3 cells) appears on the route mid-way; incremental replan.
* ``blob next to path``: the same blob 6 cells beside the route (the route is unchanged).
* ``moving obstacle``: a blob crosses the route ahead of the ship; per step the ship advances one cell along its
  path, the blob's old cells are freed and its new cells blocked, and the planner replans.

Usage: ``python benchmarks/bench_planner.py --seed 0 --repeats 5 [--backend numba python]``. Reports medians and p90
of wall-clock time (``time.perf_counter``) after one warm-up run, and node expansions, per D* Lite backend (all
backends in one run, one after the other, each with its own warm-up; the A* times are measured alongside each).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Callable

import numpy as np

from sb3_colregs.planning import dstar_lite
from sb3_colregs.planning.astar import AStar
from sb3_colregs.planning.dstar_lite import DStarLite

Cell = tuple[int, int]


def island_grid(rng: np.random.Generator, size: int = 400, n_islands: int = 40, halo: int = 2) -> np.ndarray:
    """Cost grid with random blob islands: inf on land, 2 in a ``halo``-cell safety margin, 1 on open water.

    Each island is a disc of random radius with a radially perturbed outline (a few Fourier terms).
    """
    ii, jj = np.meshgrid(np.arange(size), np.arange(size), indexing="ij")
    land = np.zeros((size, size), dtype=bool)
    for _ in range(n_islands):
        ci, cj = rng.uniform(0, size, 2)
        radius = rng.uniform(6, 28)
        ang = np.arctan2(ii - ci, jj - cj)
        outline = radius * (1 + sum(rng.uniform(-0.25, 0.25) * np.cos(k * ang + rng.uniform(0, 6.3))
                                    for k in (2, 3, 5)))
        land |= (ii - ci) ** 2 + (jj - cj) ** 2 <= outline**2
    near = land.copy()
    for _ in range(halo):  # dilation by one cell per pass (8-neighbourhood)
        grown = near.copy()
        grown[1:] |= near[:-1]
        grown[:-1] |= near[1:]
        grown[:, 1:] |= near[:, :-1]
        grown[:, :-1] |= near[:, 1:]
        near = grown
    grid = np.where(near, 2.0, 1.0)
    grid[land] = np.inf
    return grid


def clear_disc(grid: np.ndarray, centre: Cell, radius: int) -> None:
    ii, jj = np.ogrid[: grid.shape[0], : grid.shape[1]]
    grid[(ii - centre[0]) ** 2 + (jj - centre[1]) ** 2 <= radius**2] = 1.0


def blob_cells(centre: tuple[float, float], radius: float, shape: tuple[int, int]) -> list[Cell]:
    """Grid cells within ``radius`` of ``centre``."""
    r0, c0 = centre
    out = []
    for r in range(int(np.floor(r0 - radius)), int(np.ceil(r0 + radius)) + 1):
        for c in range(int(np.floor(c0 - radius)), int(np.ceil(c0 + radius)) + 1):
            if 0 <= r < shape[0] and 0 <= c < shape[1] and (r - r0) ** 2 + (c - c0) ** 2 <= radius**2:
                out.append((r, c))
    return out


def timed(fn: Callable[[], object]) -> tuple[float, object]:
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def beside(path: list[Cell], k: int, offset: float) -> tuple[float, float]:
    """Point ``offset`` cells to the left of the path at index k (perpendicular to the local direction)."""
    a, b = path[max(0, k - 3)], path[min(len(path) - 1, k + 3)]
    d = np.array([b[0] - a[0], b[1] - a[1]], dtype=float)
    d /= np.linalg.norm(d)
    return path[k][0] - d[1] * offset, path[k][1] + d[0] * offset


def run(seed: int, repeats: int, steps: int) -> dict[str, dict[str, list[float]]]:
    rng = np.random.default_rng(seed)
    grid = island_grid(rng)
    start, goal = (12, 15), (385, 330)
    clear_disc(grid, start, 8)
    clear_disc(grid, goal, 8)
    res: dict[str, dict[str, list[float]]] = {}

    def add(case: str, key: str, value: float) -> None:
        res.setdefault(case, {}).setdefault(key, []).append(value)

    astar = AStar(grid)
    for rep in range(repeats + 1):  # the first repetition is a warm-up and is discarded
        keep = rep > 0
        # ---------------- initial plan
        t_build, planner = timed(lambda: DStarLite(grid, start, goal))
        t_plan, (path, cost) = timed(planner.plan)
        t_astar, (_, a_cost) = timed(lambda: astar.search(start, goal))
        assert abs(cost - a_cost) <= 1e-9 * cost, (cost, a_cost)
        if keep:
            add("initial", "dstar", t_plan)
            add("initial", "construct", t_build)
            add("initial", "astar", t_astar)
            add("initial", "dstar_exp", planner.stats["last_expansions"])
            add("initial", "astar_exp", astar.expansions)
        base = path
        # ---------------- blob on / next to the path (fresh planner state each time)
        for case, offset in (("blob on path", 0.0), ("blob next to path", 6.0)):
            planner = DStarLite(grid, start, goal)
            planner.plan()
            k = len(base) // 2 + int(rng.integers(-20, 20))
            cells = [c for c in blob_cells(beside(base, k, offset), 3.0, grid.shape) if c not in (start, goal)]
            old = grid[tuple(np.array(cells).T)].copy()
            blocked = [np.inf] * len(cells)
            t_rep, (_, cost) = timed(lambda cells=cells, blocked=blocked, planner=planner: (
                planner.update_costs(cells, blocked), planner.plan())[1])
            astar.update_costs(cells, blocked)
            t_astar, (_, a_cost) = timed(lambda: astar.search(start, goal))
            astar.update_costs(cells, old)
            assert abs(cost - a_cost) <= 1e-9 * a_cost, (case, cost, a_cost)
            if keep:
                add(case, "dstar", t_rep)
                add(case, "astar", t_astar)
                add(case, "dstar_exp", planner.stats["last_expansions"])
                add(case, "astar_exp", astar.expansions)
        # ---------------- moving obstacle crossing the route ahead of the ship
        planner = DStarLite(grid, start, goal)
        path, _ = planner.plan()
        k_cross = 60 + int(rng.integers(0, 30))
        centre = np.array(beside(base, k_cross, 14.0))
        a, b = base[k_cross - 3], base[k_cross + 3]
        d = np.array([b[0] - a[0], b[1] - a[1]], dtype=float)
        normal = np.array([d[1], -d[0]]) / np.linalg.norm(d)  # from the left side across to the right
        blob: list[Cell] = []
        saved: dict[Cell, float] = {}
        for step in range(steps):
            pos = centre + normal * step
            new_blob = [c for c in blob_cells(tuple(pos), 2.5, grid.shape) if c != goal]
            freed = [c for c in blob if c not in new_blob]
            fresh = [c for c in new_blob if c not in blob]
            for c in fresh:
                saved.setdefault(c, float(grid[c]))
            cells = freed + fresh
            values = [saved[c] for c in freed] + [np.inf] * len(fresh)
            blob = new_blob
            nxt = path[1] if len(path) > 1 else planner.start
            if nxt in fresh:  # the ship never sails into the obstacle: it waits this step
                nxt = planner.start
            astar.update_costs(cells, values)

            def replan(cells=cells, values=values, nxt=nxt, planner=planner):
                planner.move_start(nxt)
                planner.update_costs(cells, values)
                return planner.plan()

            t_rep, (path, cost) = timed(replan)
            t_astar, (_, a_cost) = timed(lambda nxt=nxt: astar.search(nxt, goal))
            assert abs(cost - a_cost) <= 1e-9 * a_cost or cost == a_cost, ("moving", step, cost, a_cost)
            if keep:
                add("moving obstacle (per step)", "dstar", t_rep)
                add("moving obstacle (per step)", "astar", t_astar)
                add("moving obstacle (per step)", "dstar_exp", planner.stats["last_expansions"])
                add("moving obstacle (per step)", "astar_exp", astar.expansions)
        astar.update_costs(blob, [saved[c] for c in blob])
    return res


def octile(a: Cell, b: Cell) -> float:
    dr, dc = abs(a[0] - b[0]), abs(a[1] - b[1])
    return max(dr, dc) + (np.sqrt(2.0) - 1.0) * min(dr, dc)


def sweep(seed: int, repeats: int) -> None:
    """Incremental repair vs fresh search for blobs of radius r on the path at goal-distance fraction ρ.

    For each ρ, three path points (the one whose octile goal distance is closest to ρ × the start's, and the
    points 15 cells before and after it) are used; an entry is the mean over them of the minimum over repeats.
    """
    rng = np.random.default_rng(seed)
    grid = island_grid(rng)
    start, goal = (12, 15), (385, 330)
    clear_disc(grid, start, 8)
    clear_disc(grid, goal, 8)
    path, _ = DStarLite(grid, start, goal).plan()
    remaining = octile(start, goal)
    fractions = (0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.7, 0.9)
    radii = (1, 3, 5, 8, 12)
    print(f"seed {seed}: ms, mean over 3 path points of the min of {repeats} runs, incremental / fresh "
          "(reset + plan); columns: blob radius (cells changed)")
    header = "".join(f" r={r:<2d}({len(blob_cells((200.0, 200.0), r, grid.shape)):3d})   " for r in radii)
    print(f"{'rho':>5s} {header}")
    for frac in fractions:
        k0 = int(np.argmin([abs(octile(p, goal) / remaining - frac) for p in path]))
        points = [path[min(max(k, 1), len(path) - 2)] for k in (k0 - 15, k0, k0 + 15)]
        row = []
        for radius in radii:
            inc, fresh = [], []
            for centre in points:
                cells = [c for c in blob_cells(centre, radius, grid.shape) if c not in (start, goal)]
                blocked = [np.inf] * len(cells)
                t_inc, t_fresh = [], []
                for _ in range(repeats):
                    planner = DStarLite(grid, start, goal)
                    planner.plan()
                    t, (_, c_inc) = timed(lambda p=planner, c=cells, b=blocked: (p.update_costs(c, b), p.plan())[1])
                    t_inc.append(t)
                    planner = DStarLite(grid, start, goal)
                    planner.plan()
                    t, (_, c_fresh) = timed(lambda p=planner, c=cells, b=blocked: (
                        p.graph.set_costs(c, b), p.reset(), p.plan())[2])
                    t_fresh.append(t)
                    assert c_inc == c_fresh or abs(c_inc - c_fresh) <= 1e-9 * c_fresh
                inc.append(min(t_inc))
                fresh.append(min(t_fresh))
            row.append(f"{1e3 * np.mean(inc):6.1f}/{1e3 * np.mean(fresh):5.1f}  ")
        print(f"{frac:5.2f} " + "".join(row), flush=True)


def p90(values: list[float]) -> float:
    return float(np.percentile(values, 90))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0, help="map and scenario seed")
    parser.add_argument("--repeats", type=int, default=5, help="timed repetitions (after one warm-up)")
    parser.add_argument("--steps", type=int, default=30, help="moving-obstacle steps per repetition")
    parser.add_argument("--sweep", action="store_true", help="incremental-vs-fresh sweep for TwoLevelPlanner")
    parser.add_argument("--backend", nargs="+", choices=dstar_lite.BACKENDS, default=["auto"],
                        help="D* Lite backend(s), measured one after the other in this run")
    args = parser.parse_args(argv)
    for backend in args.backend:
        dstar_lite.set_default_backend(backend)
        warm = DStarLite(np.ones((2, 2)), (0, 0), (1, 1))  # compile or load the numba kernels untimed
        warm.update_costs([(0, 1)], [2.0])
        warm.plan()
        name = warm.backend
        if args.sweep:
            print(f"D* Lite backend: {name}")
            sweep(args.seed, args.repeats)
            continue
        report(run(args.seed, args.repeats, args.steps), args, name)
    return 0


def report(res: dict[str, dict[str, list[float]]], args: argparse.Namespace, backend: str) -> None:
    print(f"400x400 8-connected, seed {args.seed}, {args.repeats} repeats, D* Lite backend {backend}; "
          "times in ms (median / p90)")
    print(f"{'case':28s} {'D* Lite':>17s} {'A* scratch':>17s} {'ratio':>7s} {'exp D*':>8s} {'exp A*':>8s}")
    for case, r in res.items():
        d, a = [1e3 * v for v in r["dstar"]], [1e3 * v for v in r["astar"]]
        print(f"{case:28s} {statistics.median(d):8.2f} /{p90(d):7.2f} {statistics.median(a):8.2f} /{p90(a):7.2f} "
              f"{statistics.median(a) / statistics.median(d):7.1f} {statistics.median(r['dstar_exp']):8.0f} "
              f"{statistics.median(r['astar_exp']):8.0f}")
    if "construct" in res.get("initial", {}):
        print(f"D* Lite construction (grid padding, lists): {1e3 * statistics.median(res['initial']['construct']):.2f}"
              " ms median")


if __name__ == "__main__":
    sys.exit(main())
