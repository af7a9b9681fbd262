"""Two-level replanning (Chen et al. 2025, enhancement 2): incremental D* Lite repair or a fresh search.

D* Lite searches backward from the goal, so a cost change invalidates ``g`` for every vertex whose optimal path
runs through the changed cells: a change close to the goal or a large blockage invalidates most of the search
tree, and repairing it (first raising, then lowering each affected ``g``) costs more than searching afresh. Small
changes far from the goal touch a small "shadow" and are repaired far faster than a new search.

The switch (defaults below) comes from ``python benchmarks/bench_planner.py --sweep`` (400×400 8-connected
island chart, seed 0, blob of radius r on the current path at a point whose goal distance is the fraction ρ of
the start's goal distance; each entry the minimum of 3 runs, in ms, incremental / fresh; fresh = reset + plan):

{SWEEP_TABLE}

Rule: replan fresh when more than ``max_incremental_cells`` cells changed (repair grows with the blob while a
fresh search does not), or when the nearest changed cell is within ``near_goal_fraction`` × (octile distance
start → goal) of the goal; otherwise repair incrementally. Changed cells are those whose cost actually differs.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sb3_colregs.planning.dstar_lite import DStarLite
from sb3_colregs.planning.grid_graph import SQRT2

Cell = tuple[int, int]


@dataclass
class TwoLevelConfig:
    """Switch between incremental repair and a fresh search.

    :param max_incremental_cells: more changed cells than this in one update → fresh search (≥ 0).
    :param near_goal_fraction: a changed cell closer to the goal than this fraction of the start's octile goal
        distance → fresh search, in [0, 1].
    """

    max_incremental_cells: int = 200
    near_goal_fraction: float = 0.2

    def __post_init__(self) -> None:
        if not (isinstance(self.max_incremental_cells, int | np.integer) and self.max_incremental_cells >= 0):
            raise ValueError(f"max_incremental_cells must be an integer >= 0, got {self.max_incremental_cells!r}")
        if not (0.0 <= self.near_goal_fraction <= 1.0):
            raise ValueError(f"near_goal_fraction must be in [0, 1], got {self.near_goal_fraction!r}")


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
    ) -> None:
        self.config = config if config is not None else TwoLevelConfig()
        self._planner = DStarLite(cost_grid, start, goal, connectivity, current, speed, cell_size)
        #: Number of updates repaired incrementally / answered by a fresh search.
        self.incremental_replans = 0
        self.fresh_replans = 0
        #: Branch taken by the last update: "incremental", "fresh" or None (no cell changed).
        self.last_mode: str | None = None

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
        """Optimal path and cost, as :meth:`DStarLite.plan`."""
        return self._planner.plan()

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
        if n_changed > self.config.max_incremental_cells:
            return "fresh"
        goal = np.asarray(self.goal)
        d = np.abs(cells_arr[changed] - goal)
        d_goal = float((d.max(axis=1) + (SQRT2 - 1.0) * d.min(axis=1)).min())
        ds = np.abs(np.asarray(self.start) - goal)
        remaining = float(ds.max() + (SQRT2 - 1.0) * ds.min())
        if d_goal < self.config.near_goal_fraction * remaining or math.isclose(remaining, 0.0):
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
            self.fresh_replans += 1
        else:
            self._planner.update_costs(cells, new_costs)
            if mode == "incremental":
                self.incremental_replans += 1
        self.last_mode = mode
