"""Shared grid graph of the planners: neighbour offsets, edge costs, heuristic.

The chart grid follows the chart convention of ``docs/design.md``: cell ``(i, j)`` = (row, column), row ``i``
increases northward (x), column ``j`` eastward (y), so the unit vector of a move ``(di, dj)`` is ``(di, dj)/|·|``
in (north, east) components.

Edge model (the planners' "step cost"):

* ``cost_grid`` holds ``inf`` for a blocked cell and a multiplier ``≥ 1`` otherwise.
* A move ``a → b`` (4 or 8 neighbours, step length ``L = 1`` or ``√2`` cells) costs
  ``L · cell_size · (cost[a] + cost[b]) / 2``. A diagonal move is forbidden when either orthogonal cell beside
  it is blocked (no corner cutting).
* With a current field ``c`` (rows, cols, 2) in m/s and a speed through the water ``V`` the cost is the travel
  time ``L · cell_size / G · (cost[a] + cost[b]) / 2``, where ``G`` is the ground speed along the edge of a ship
  that crabs to stay on it (Chen et al. 2025, enhancement 1): with ``u`` the unit edge direction and ``c`` the
  mean current of the two cells, ``c_par = c·u``, ``c_perp = |c − c_par u|``, ``G = c_par + sqrt(V² − c_perp²)``.
  The edge is impassable when ``V ≤ c_perp`` or ``G ≤ 0``. These costs are direction dependent (a directed graph).
  ``speed`` without ``current`` means still water (``G = V``): costs are travel times.

Internally the grid is padded with one ring of blocked cells and flattened, so a neighbour is ``index + offset``
without bounds checks; per direction ``d`` a list ``factor[d][a] = L · cell_size / (2 G)`` makes the edge cost
``factor[d][a] · (cost[a] + cost[b])`` (``inf`` when impassable).

Heuristic: octile distance (Manhattan for 4-connectivity, which is the exact free-space metric there and still
consistent) times ``cell_size``, divided by ``V + |c|_max`` for travel times (``G ≤ V + |c|`` on every edge, so it
stays admissible and consistent, ``docs/design.md``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

INF = math.inf
SQRT2 = math.sqrt(2.0)

#: Neighbour moves (di, dj): the 4 orthogonal ones first, then the diagonals.
MOVES_4: tuple[tuple[int, int], ...] = ((1, 0), (0, 1), (-1, 0), (0, -1))
MOVES_8: tuple[tuple[int, int], ...] = (*MOVES_4, (1, 1), (1, -1), (-1, 1), (-1, -1))


def _validate_cost_grid(cost_grid: np.ndarray) -> np.ndarray:
    grid = np.asarray(cost_grid, dtype=np.float64)
    if grid.ndim != 2 or grid.shape[0] < 1 or grid.shape[1] < 1:
        raise ValueError(f"cost_grid must be a non-empty 2-D array, got shape {grid.shape}")
    check_cost_values(grid, "cost_grid")
    return grid


def check_cost_values(values: np.ndarray, name: str) -> None:
    """Raise ``ValueError`` unless every value is ``inf`` (blocked) or finite and ``≥ 1``.

    :param values: array of cost multipliers.
    :param name: the field name used in the message.
    """
    if np.isnan(values).any():
        raise ValueError(f"{name} contains NaN; allowed: finite values >= 1 or inf (blocked)")
    bad = values < 1.0
    if bad.any():
        raise ValueError(
            f"{name} contains values < 1 (e.g. {values[bad].ravel()[0]!r}); allowed: finite values >= 1 or inf"
        )


class GridGraph:
    """Padded, flattened grid with the planners' edge-cost model (see the module docstring).

    :param cost_grid: (rows, cols) multipliers, ``inf`` = blocked, finite values ``≥ 1``.
    :param connectivity: 4 or 8.
    :param current: optional (rows, cols, 2) current (north, east) in m/s; needs ``speed``.
    :param speed: speed through the water V (m/s); with it edge costs are travel times (s).
    :param cell_size: edge length of a cell (m, or 1 for cell units).
    """

    def __init__(
        self,
        cost_grid: np.ndarray,
        connectivity: int = 8,
        current: np.ndarray | None = None,
        speed: float | None = None,
        cell_size: float = 1.0,
    ) -> None:
        grid = _validate_cost_grid(cost_grid)
        if connectivity not in (4, 8):
            raise ValueError(f"connectivity must be 4 or 8, got {connectivity!r}")
        if not (math.isfinite(cell_size) and cell_size > 0.0):
            raise ValueError(f"cell_size must be finite and > 0, got {cell_size!r}")
        if speed is not None and not (math.isfinite(speed) and speed > 0.0):
            raise ValueError(f"speed must be finite and > 0 (m/s), got {speed!r}")
        if current is not None:
            if speed is None:
                raise ValueError("speed (m/s through the water) is required when current is given")
            current = np.asarray(current, dtype=np.float64)
            if current.shape != (*grid.shape, 2):
                raise ValueError(f"current must have shape {(*grid.shape, 2)}, got {current.shape}")
            if not np.isfinite(current).all():
                raise ValueError("current must be finite (m/s)")
        self.rows, self.cols = grid.shape
        self.connectivity = connectivity
        self.cell_size = float(cell_size)
        self.speed = None if speed is None else float(speed)
        self.moves = MOVES_8 if connectivity == 8 else MOVES_4
        #: Padded width: flat index of padded cell (r, c) is r * width + c; grid cell (i, j) is (i + 1, j + 1).
        self.width = width = self.cols + 2
        self.size = (self.rows + 2) * width
        padded = np.full((self.rows + 2, width), np.inf)
        padded[1:-1, 1:-1] = grid
        #: Flat padded cost multipliers (Python floats for fast scalar access).
        self.cost: list[float] = padded.ravel().tolist()
        #: The same as a float64 array for compiled code; :meth:`set_costs` keeps both in step (write costs only
        #: through it: a graph may be shared by several planners).
        self.cost_np: np.ndarray = padded.ravel()
        self.offsets: list[int] = [di * width + dj for di, dj in self.moves]
        # Orthogonal cells beside a diagonal move; for orthogonal moves the target cell itself (checked anyway).
        self.side: list[tuple[int, int]] = [
            (di * width, dj) if di and dj else (di * width + dj, di * width + dj) for di, dj in self.moves
        ]
        self.opposite: list[int] = [self.moves.index((-di, -dj)) for di, dj in self.moves]
        factor_np = self._edge_factors(current)
        #: (directions, size) edge factors ``factor_np[d, a]`` for compiled code (never change after construction).
        self.factor_np: np.ndarray = factor_np
        #: Per direction, the edge factors as Python floats (``factor[d][a] = factor_np[d, a]``).
        self.factor: list[list[float]] = [
            [float(row[0])] * self.size if row.min() == row.max() else row.tolist() for row in factor_np
        ]
        if self.speed is None:
            self.h_scale = self.cell_size
        else:
            cmax = 0.0 if current is None else float(np.sqrt((current**2).sum(axis=-1)).max())
            self.h_scale = self.cell_size / (self.speed + cmax)
        # h = h_scale * (max(|di|,|dj|) + diag_extra * min(|di|,|dj|)): octile (8) or Manhattan (4).
        self.diag_extra = SQRT2 - 1.0 if connectivity == 8 else 1.0

    # ------------------------------------------------------------------ construction helpers
    def _edge_factors(self, current: np.ndarray | None) -> np.ndarray:
        """Per direction, ``L · cell_size / (2 G)`` for the edge leaving each padded cell (inf if impassable)."""
        factors = np.empty((len(self.moves), self.size))
        for d, (di, dj) in enumerate(self.moves):
            length = math.hypot(di, dj) * self.cell_size
            if self.speed is None:
                factors[d] = 0.5 * length
                continue
            if current is None:
                factors[d] = 0.5 * length / self.speed
                continue
            fac = np.full((self.rows + 2, self.width), np.inf)
            # Cells a whose neighbour b = a + (di, dj) is inside the grid.
            a_rows = slice(max(0, -di), self.rows - max(0, di))
            a_cols = slice(max(0, -dj), self.cols - max(0, dj))
            b_rows = slice(max(0, di), self.rows + min(0, di))
            b_cols = slice(max(0, dj), self.cols + min(0, dj))
            mid = 0.5 * (current[a_rows, a_cols] + current[b_rows, b_cols])
            un, ue = di / math.hypot(di, dj), dj / math.hypot(di, dj)
            c_par = mid[..., 0] * un + mid[..., 1] * ue
            c_perp = np.abs(mid[..., 0] * ue - mid[..., 1] * un)
            disc = self.speed**2 - c_perp**2
            with np.errstate(invalid="ignore"):
                ground = c_par + np.sqrt(np.where(disc > 0.0, disc, 0.0))
            ok = (disc > 0.0) & (ground > 0.0)
            with np.errstate(divide="ignore"):
                inner = np.where(ok, 0.5 * length / np.where(ok, ground, 1.0), np.inf)
            fac[1 + a_rows.start : 1 + a_rows.stop, 1 + a_cols.start : 1 + a_cols.stop] = inner
            factors[d] = fac.ravel()
        return factors

    # ------------------------------------------------------------------ indices
    def index(self, cell: Sequence[int] | np.ndarray) -> int:
        """Flat padded index of a grid cell.

        :param cell: (row, col).
        :return: flat index.
        :raises ValueError: if the cell is outside the grid.
        """
        i, j = int(cell[0]), int(cell[1])
        if not (0 <= i < self.rows and 0 <= j < self.cols):
            raise ValueError(f"cell {(i, j)} is outside the {self.rows}x{self.cols} grid")
        return (i + 1) * self.width + j + 1

    def cell(self, index: int) -> tuple[int, int]:
        """Grid cell (row, col) of a flat padded index."""
        r, c = divmod(index, self.width)
        return r - 1, c - 1

    def is_blocked(self, cell: Sequence[int]) -> bool:
        """Whether a grid cell is blocked (cost ``inf``)."""
        return self.cost[self.index(cell)] == INF

    # ------------------------------------------------------------------ costs
    def edge_cost_index(self, a: int, direction: int) -> float:
        """Cost of the move from flat index ``a`` in neighbour direction ``direction`` (inf if not allowed)."""
        cost = self.cost
        b = a + self.offsets[direction]
        s1, s2 = self.side[direction]
        if cost[a + s1] == INF or cost[a + s2] == INF:
            return INF
        return self.factor[direction][a] * (cost[a] + cost[b])

    def step_cost(self, a: Sequence[int], b: Sequence[int]) -> float:
        """Cost of a single move between neighbouring grid cells ``a → b``.

        :raises ValueError: if the cells are not neighbours under the connectivity.
        """
        move = (int(b[0]) - int(a[0]), int(b[1]) - int(a[1]))
        if move not in self.moves:
            raise ValueError(f"cells {tuple(a)} and {tuple(b)} are not {self.connectivity}-neighbours")
        return self.edge_cost_index(self.index(a), self.moves.index(move))

    def path_cost(self, path: Sequence[Sequence[int]]) -> float:
        """Sum of the step costs along a path of grid cells (0 for a single cell, inf for an empty path)."""
        if len(path) == 0:
            return INF
        return math.fsum(self.step_cost(path[k], path[k + 1]) for k in range(len(path) - 1))

    def heuristic_index(self, a: int, b: int) -> float:
        """Admissible, consistent lower bound of the cost between two flat indices."""
        ra, ca = divmod(a, self.width)
        rb, cb = divmod(b, self.width)
        dr = abs(ra - rb)
        dc = abs(ca - cb)
        if dr < dc:
            dr, dc = dc, dr
        return self.h_scale * (dr + self.diag_extra * dc)

    def set_costs(
        self, cells: Sequence[Sequence[int]] | np.ndarray, new_costs: Sequence[float] | np.ndarray
    ) -> list[int]:
        """Validate and write new cost multipliers.

        :param cells: (m, 2) grid cells.
        :param new_costs: (m,) new multipliers (``inf`` = blocked, else ``≥ 1``).
        :return: flat indices of the cells whose cost actually changed (in input order, later entries win).
        """
        cells_arr = np.asarray(cells, dtype=np.int64)
        if cells_arr.size == 0:
            cells_arr = cells_arr.reshape(0, 2)
        if cells_arr.ndim != 2 or cells_arr.shape[1] != 2:
            raise ValueError(f"cells must have shape (m, 2), got {cells_arr.shape}")
        costs_arr = np.asarray(new_costs, dtype=np.float64).reshape(-1)
        if cells_arr.shape[0] != costs_arr.shape[0]:
            raise ValueError(
                f"cells and new_costs must have the same length, got {cells_arr.shape[0]} and {costs_arr.shape[0]}"
            )
        check_cost_values(costs_arr, "new_costs")
        rows, cols = cells_arr[:, 0], cells_arr[:, 1]
        outside = (rows < 0) | (rows >= self.rows) | (cols < 0) | (cols >= self.cols)
        if outside.any():
            k = int(np.argmax(outside))
            raise ValueError(f"cell {(int(rows[k]), int(cols[k]))} is outside the {self.rows}x{self.cols} grid")
        flat = ((rows + 1) * self.width + cols + 1).tolist()
        cost = self.cost
        cost_np = self.cost_np
        changed: dict[int, None] = {}
        for idx, value in zip(flat, costs_arr.tolist()):
            if cost[idx] != value:
                cost[idx] = value
                cost_np[idx] = value
                changed[idx] = None
        return list(changed)

    def cost_array(self) -> np.ndarray:
        """The current cost multipliers as a (rows, cols) array (a copy)."""
        return np.asarray(self.cost).reshape(self.rows + 2, self.width)[1:-1, 1:-1].copy()
