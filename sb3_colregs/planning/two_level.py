"""Two-level replanning (Chen et al. 2025, enhancement 2): incremental D* Lite repair or a fresh search.

D* Lite searches backward from the goal, so a cost change invalidates ``g`` for every vertex whose optimal path
runs through the changed cells: a change close to the goal or a large blockage invalidates most of the search
tree, and repairing it (first raising, then lowering each affected ``g``) costs more than searching afresh. Small
changes far from the goal touch a small "shadow" and are repaired far faster than a new search.

The switch (defaults of :class:`TwoLevelConfig`) comes from ``python benchmarks/bench_planner.py --sweep``:
400×400 8-connected island chart (seed 0), start (12, 15), goal (385, 330), a blob of radius r (changed cells in
brackets) blocked on the current path at points whose octile goal distance is the fraction ρ of the start's;
mean over 3 path points of the best of 2 runs, ms, incremental repair / fresh search (reset + plan) on a busy
2-core machine (noisy; a repeat run gave the same pattern):

====  ===========  ===========  ===========  ===========  ===========
 ρ     r=1 (5)      r=3 (29)     r=5 (81)     r=8 (197)    r=12 (441)
====  ===========  ===========  ===========  ===========  ===========
0.05  442 / 98     529 / 100    569 / 110    506 / 59     417 / 69
0.10  368 / 88     480 / 102    429 / 105    1013 / 234   1253 / 273
0.20  767 / 134    620 / 135    586 / 149    728 / 204    735 / 224
0.30  205 / 101    216 / 108    162 / 121    133 / 89     142 / 89
0.40  128 / 92     280 / 96     331 / 110    365 / 108    436 / 105
0.50  26 / 68      25 / 41      39 / 46      110 / 52     186 / 85
0.70  6.6 / 67     31 / 77      46 / 98      67 / 78      83 / 94
0.90  0.9 / 78     1.5 / 66     2.9 / 71     12 / 79      14 / 96
====  ===========  ===========  ===========  ===========  ===========

Larger blobs: ρ = 0.8: 441 cells 57 / 96, 1257 cells 83 / 78, 2821 cells 141 / 122; ρ = 0.9: 1257 cells 13 / 45,
2821 cells 239 / 256. The same sweep on the seed-1 chart (a fresh search there expands 53.7k vertices, not 11.7k,
and costs 250-350 ms) moves the crossover towards the goal: at ρ = 0.05 fresh wins (680-1146 / 204-415), but
at ρ = 0.1-0.4 small blobs are repaired faster (e.g. ρ = 0.4: 33 / 253 for 5 cells, 68 / 237 for 81 cells)
and large ones lose (ρ = 0.2: 1354 / 715 for 197 cells). A repair expansion costs 2.5-9× a fresh one (it
raises, then lowers, and recomputes rhs from all successors), so the break-even is at a repair of ~0.2-0.3×
the fresh search's expansions (measured pairs, expansion ratio → time ratio: 0.08 → 0.69, 0.17 → 0.87,
0.23 → 0.44, 0.83 → 2.76, 1.36 → 3.97, 2.27 → 5.18).

The crossover thus depends on the chart, and distance alone cannot predict it. Rule:

1. With ρ = (octile distance of the changed cell nearest to the goal) / (octile distance start → goal), search
   fresh when ρ < ``near_goal_fraction`` (0.15: both charts lose at ρ ≈ 0.05), or when more than
   ``max_incremental_cells`` (150) cells changed and ρ < ``far_fraction`` (0.8), or when more than
   ``far_max_incremental_cells`` (1200) changed. Changed cells are those whose cost actually differs.
2. Otherwise repair incrementally, with a budget of ``budget_fraction`` (0.25) × the expansions of the last
   search from scratch; a repair that needs more is abandoned (``budget_fallbacks``) and the search restarts
   from scratch, which bounds a mispredicted repair to 2-3× a fresh search.

Check of the defaults (blobs r = 3 and 8 at ρ = 0.05, 0.2, 0.3, 0.4, 0.5, 0.7, 0.9; sum of 14 replans, ms):
seed 0: always incremental 3506, always fresh 1551, two-level 1495; seed 1: 3936, 4375, 2215.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sb3_colregs.planning.dstar_lite import DStarLite
from sb3_colregs.planning.grid_graph import SQRT2

Cell = tuple[int, int]


@dataclass
class TwoLevelConfig:
    """Switch between incremental repair and a fresh search (measured defaults, module docstring).

    :param near_goal_fraction: ρ below this → fresh search, in [0, 1].
    :param max_incremental_cells: more changed cells than this with ρ < ``far_fraction`` → fresh search (≥ 0).
    :param far_fraction: from this ρ on, ``far_max_incremental_cells`` applies instead, in [near_goal_fraction, 1].
    :param far_max_incremental_cells: more changed cells than this → fresh search (≥ max_incremental_cells).
    :param budget_fraction: an incremental repair may expand at most this fraction of the vertices the last
        search from scratch expanded before it is abandoned for a fresh search (> 0; None: no budget).
    """

    near_goal_fraction: float = 0.15
    max_incremental_cells: int = 150
    far_fraction: float = 0.8
    far_max_incremental_cells: int = 1200
    budget_fraction: float | None = 0.25

    def __post_init__(self) -> None:
        if not (0.0 <= self.near_goal_fraction <= 1.0):
            raise ValueError(f"near_goal_fraction must be in [0, 1], got {self.near_goal_fraction!r}")
        for name in ("max_incremental_cells", "far_max_incremental_cells"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 0:
                raise ValueError(f"{name} must be an integer >= 0, got {value!r}")
        if not (self.near_goal_fraction <= self.far_fraction <= 1.0):
            raise ValueError(f"far_fraction must be in [near_goal_fraction, 1] = [{self.near_goal_fraction}, 1], "
                             f"got {self.far_fraction!r}")
        if self.budget_fraction is not None and not (self.budget_fraction > 0.0):
            raise ValueError(f"budget_fraction must be > 0 or None, got {self.budget_fraction!r}")
        if self.far_max_incremental_cells < self.max_incremental_cells:
            raise ValueError(f"far_max_incremental_cells must be >= max_incremental_cells "
                             f"({self.max_incremental_cells}), got {self.far_max_incremental_cells!r}")


class TwoLevelPlanner:
    """D* Lite with a fresh search for large or near-goal changes; same API as :class:`DStarLite`.

    :param cost_grid: (rows, cols) multipliers, ``inf`` = blocked, finite values ``≥ 1``.
    :param start: start cell (row, col).
    :param goal: goal cell (row, col).
    :param connectivity: 4 or 8.
    :param current: optional (rows, cols, 2) current (north, east) m/s.
    :param speed: speed through the water (m/s); required with ``current``.
    :param cell_size: cell edge length (m).
    :param config: switch thresholds (:class:`TwoLevelConfig`).
    :param backend: D* Lite backend, as in :class:`DStarLite` (None: the process default).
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
        config: TwoLevelConfig | None = None,
        backend: str | None = None,
    ) -> None:
        self.config = config if config is not None else TwoLevelConfig()
        self._planner = DStarLite(cost_grid, start, goal, connectivity, current, speed, cell_size, backend=backend)
        #: Number of updates repaired incrementally / answered by a fresh search.
        self.incremental_replans = 0
        self.fresh_replans = 0
        #: Incremental repairs abandoned for a fresh search because they exceeded the expansion budget.
        self.budget_fallbacks = 0
        #: Branch taken by the last update: "incremental", "fresh" or None (no cell changed).
        self.last_mode: str | None = None
        # Expansions of the last search from scratch (None until the first plan), and whether the state was
        # reset (or never searched) since, so that the next plan is a search from scratch.
        self._fresh_expansions: int | None = None
        self._from_scratch = True
        self._repair_pending = False

    @property
    def planner(self) -> DStarLite:
        """The wrapped D* Lite planner."""
        return self._planner

    @property
    def start(self) -> Cell:
        """Current start cell."""
        return self._planner.start

    @property
    def goal(self) -> Cell:
        """Goal cell."""
        return self._planner.goal

    def plan(self) -> tuple[list[Cell], float]:
        """Optimal path and cost, as :meth:`DStarLite.plan`.

        A pending incremental repair gets ``budget_fraction ×`` the expansions of the last search from scratch;
        if it needs more, the state is reset and the search restarts from scratch (``budget_fallbacks``).
        """
        planner = self._planner
        budget = self.config.budget_fraction
        if self._repair_pending and budget is not None and self._fresh_expansions is not None:
            if not planner.repair(int(budget * self._fresh_expansions)):
                planner.reset()
                self._from_scratch = True
                self.budget_fallbacks += 1
        self._repair_pending = False
        result = planner.plan()
        if self._from_scratch:
            self._fresh_expansions = planner.stats["last_expansions"]
            self._from_scratch = False
        return result

    def move_start(self, cell: tuple[int, int]) -> None:
        """Move the start, as :meth:`DStarLite.move_start`."""
        self._planner.move_start(cell)

    def choose_mode(
        self, cells: Sequence[tuple[int, int]] | np.ndarray, new_costs: Sequence[float] | np.ndarray
    ) -> str | None:
        """The branch an update would take: ``"incremental"``, ``"fresh"`` or ``None`` if no cost changes.

        :param cells: (m, 2) cells.
        :param new_costs: (m,) new multipliers.
        :return: the mode.
        """
        graph = self._planner.graph
        cells_arr = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
        costs_arr = np.asarray(new_costs, dtype=np.float64).reshape(-1)
        if cells_arr.shape[0] != costs_arr.shape[0] or cells_arr.shape[0] == 0:
            return None  # let update_costs validate (it raises on a length mismatch)
        rows, cols = cells_arr[:, 0], cells_arr[:, 1]
        inside = (rows >= 0) & (rows < graph.rows) & (cols >= 0) & (cols < graph.cols)
        if not inside.all():
            return None
        cost = graph.cost
        current = np.array([cost[i] for i in ((rows + 1) * graph.width + cols + 1).tolist()])
        changed = current != costs_arr
        n_changed = int(changed.sum())
        if n_changed == 0:
            return None
        cfg = self.config
        if n_changed > cfg.far_max_incremental_cells:
            return "fresh"
        goal = np.asarray(self.goal)
        d = np.abs(cells_arr[changed] - goal)
        d_goal = float((d.max(axis=1) + (SQRT2 - 1.0) * d.min(axis=1)).min())
        ds = np.abs(np.asarray(self.start) - goal)
        remaining = float(ds.max() + (SQRT2 - 1.0) * ds.min())
        if remaining == 0.0:
            return "fresh"
        rho = d_goal / remaining
        if rho < cfg.near_goal_fraction or (rho < cfg.far_fraction and n_changed > cfg.max_incremental_cells):
            return "fresh"
        return "incremental"

    def update_costs(
        self, cells: Sequence[tuple[int, int]] | np.ndarray, new_costs: Sequence[float] | np.ndarray
    ) -> None:
        """Apply cost changes, repairing incrementally or discarding the search state (see the module docstring).

        :param cells: (m, 2) cells.
        :param new_costs: (m,) new multipliers (``inf`` = blocked, finite ``≥ 1``).
        :raises ValueError: as :meth:`DStarLite.update_costs`.
        """
        mode = self.choose_mode(cells, new_costs)
        if mode == "fresh":
            self._planner.graph.set_costs(cells, new_costs)
            self._planner.reset()
            self._from_scratch = True
            self._repair_pending = False
            self.fresh_replans += 1
        else:
            self._planner.update_costs(cells, new_costs)
            if mode == "incremental":
                self.incremental_replans += 1
                self._repair_pending = not self._from_scratch
        self.last_mode = mode
