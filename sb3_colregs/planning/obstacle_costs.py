"""Predicted target positions (from :mod:`sb3_colregs.planning.ekf`) as D* Lite cost updates.

The grid planner has no time axis, so moving targets enter it as temporary cost multipliers on the
cells around their predicted positions (paper enhancement 3); every update also restores the cells
the previous prediction inflated. Grid geometry follows ``world.chart.Chart``.
"""

from __future__ import annotations

import numpy as np

from sb3_colregs.units import check_positive


class GridGeometry:
    """Row/column geometry of a planning grid, the subset of ``world.chart.Chart`` used here.

    Row ``i`` is centred at north ``n_min + (i + 0.5)·resolution``, column ``j`` at east
    ``e_min + (j + 0.5)·resolution`` (the ``Chart`` convention).

    :param n_min: north edge of the grid (m).
    :param e_min: west edge (m).
    :param resolution: cell size (m).
    :param shape: ``(rows, cols)``.
    """

    def __init__(self, n_min: float, e_min: float, resolution: float, shape: tuple[int, int]) -> None:
        self.n_min, self.e_min = float(n_min), float(e_min)
        self.resolution = check_positive("resolution", resolution)
        if len(shape) != 2 or min(shape) < 1:
            raise ValueError(f"shape must be (rows >= 1, cols >= 1), got {shape}")
        self.shape = (int(shape[0]), int(shape[1]))

    @classmethod
    def of(cls, grid: object) -> GridGeometry:
        """The geometry of a ``GridGeometry`` or of any object with ``cell_center``, ``resolution`` and
        ``shape`` (a ``Chart``)."""
        if isinstance(grid, GridGeometry):
            return grid
        res = float(grid.resolution)  # type: ignore[attr-defined]
        c00 = np.asarray(grid.cell_center(np.array([0]), np.array([0])), dtype=np.float64)  # type: ignore[attr-defined]
        c00 = c00.reshape(-1, 2)[0]
        return cls(c00[0] - 0.5 * res, c00[1] - 0.5 * res, res, tuple(grid.shape))  # type: ignore[attr-defined]

    def cell_of(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Row and column of each point (m, 2); not clipped (use :meth:`inside`)."""
        points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        rows = np.floor((points[:, 0] - self.n_min) / self.resolution).astype(np.intp)
        cols = np.floor((points[:, 1] - self.e_min) / self.resolution).astype(np.intp)
        return rows, cols

    def cell_center(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """Centres (m, 2) of the given cells."""
        return np.stack(
            [
                self.n_min + (np.asarray(rows) + 0.5) * self.resolution,
                self.e_min + (np.asarray(cols) + 0.5) * self.resolution,
            ],
            axis=-1,
        )

    def inside(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """Whether each cell index lies on the grid."""
        return (rows >= 0) & (rows < self.shape[0]) & (cols >= 0) & (cols < self.shape[1])


def cells_in_disks(
    geometry: GridGeometry, points: np.ndarray, radius_m: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Grid cells covered by disks of ``radius_m`` around points.

    A cell is covered when its centre is within ``radius_m`` of the point, and the cell containing
    the point is always covered (so a radius below half a cell still marks one cell).

    :return: ``(rows, cols, point_index)`` of every (cell, point) pair, on-grid cells only; a cell
        covered by several points appears several times.
    """
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    reach = int(np.ceil(radius_m / geometry.resolution)) + 1
    off = np.arange(-reach, reach + 1)
    d_rows, d_cols = (a.ravel() for a in np.meshgrid(off, off, indexing="ij"))
    r0, c0 = geometry.cell_of(points)
    rows = (r0[:, None] + d_rows[None]).ravel()
    cols = (c0[:, None] + d_cols[None]).ravel()
    idx = np.repeat(np.arange(points.shape[0]), d_rows.size)
    centres = geometry.cell_center(rows, cols)
    dist2 = np.sum((centres - points[idx]) ** 2, axis=1)
    own = np.tile((d_rows == 0) & (d_cols == 0), points.shape[0])
    keep = ((dist2 <= radius_m**2) | own) & geometry.inside(rows, cols)
    return rows[keep], cols[keep], idx[keep]


def max_per_cell(
    geometry: GridGeometry, rows: np.ndarray, cols: np.ndarray, values: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Reduce repeated cells to one entry with the largest value.

    :return: ``(cells (c, 2) int, values (c,))`` sorted by linear index.
    """
    lin = rows * geometry.shape[1] + cols
    order = np.lexsort((-values, lin))
    lin, values = lin[order], values[order]
    first = np.ones(lin.size, dtype=bool)
    first[1:] = lin[1:] != lin[:-1]
    lin = lin[first]
    return np.stack([lin // geometry.shape[1], lin % geometry.shape[1]], axis=1), values[first]


def obstacle_multipliers(
    grid: object,
    predicted_positions: np.ndarray,
    radius_m: float,
    factor: float,
    dt: float,
    decay_s: float = 60.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Cost multipliers of the cells covered by predicted target positions.

    Sample ``j`` (time ``t = (j + 1)·dt`` ahead, as from :meth:`TargetEKF.predict_positions`) gets the
    multiplier ``1 + (factor − 1)·exp(−t / decay_s)``; a cell covered by several samples keeps the
    largest. The multiplier decays with prediction time because (1) the prediction's uncertainty
    grows (CV position σ grows like t^1.5), so far-ahead samples are less likely to be occupied, and
    (2) the grid planner has no time axis: a cell occupied at time t conflicts only if own ship gets
    there at about t, and nearby (early) cells are the ones reached early; full weight on the whole
    horizon would wall off the target's entire track and force needless detours.

    :param grid: a ``Chart`` or :class:`GridGeometry`.
    :param predicted_positions: (m, k, 2) positions of m targets at k times.
    :param radius_m: radius around each position (m), e.g. the safe passing distance.
    :param factor: multiplier at t = 0 (> 1, finite).
    :param dt: sample spacing (s).
    :param decay_s: e-folding time of the multiplier (s); ``inf`` for no decay.
    :return: ``(cells (c, 2) int, multipliers (c,))``.
    """
    geometry = GridGeometry.of(grid)
    pos = np.asarray(predicted_positions, dtype=np.float64)
    if pos.ndim != 3 or pos.shape[2] != 2 or not np.all(np.isfinite(pos)):
        raise ValueError(f"predicted_positions must be finite (m, k, 2), got shape {pos.shape}")
    check_positive("radius_m", radius_m)
    factor = float(factor)
    if not np.isfinite(factor) or factor <= 1.0:
        raise ValueError(f"factor must be finite and > 1, got {factor}")
    dt = check_positive("dt", dt)
    decay_s = float(decay_s)
    if not decay_s > 0.0:
        raise ValueError(f"decay_s must be > 0 (inf allowed), got {decay_s}")
    if pos.shape[0] == 0 or pos.shape[1] == 0:
        return np.zeros((0, 2), dtype=np.intp), np.zeros(0)
    t = dt * np.arange(1, pos.shape[1] + 1)
    mult = np.tile(1.0 + (factor - 1.0) * np.exp(-t / decay_s), pos.shape[0])
    rows, cols, idx = cells_in_disks(geometry, pos.reshape(-1, 2), radius_m)
    return max_per_cell(geometry, rows, cols, mult[idx])


def _check_base(geometry: GridGeometry, base_costs: np.ndarray) -> np.ndarray:
    base = np.asarray(base_costs, dtype=np.float64)
    if base.shape != geometry.shape:
        raise ValueError(f"base_costs must have the grid shape {geometry.shape}, got {base.shape}")
    if np.any(np.isnan(base)) or np.any(base < 1.0):
        raise ValueError("base_costs must be >= 1 (inf = blocked), without NaN")
    return base


def _inflate_and_restore(
    geometry: GridGeometry,
    predicted_positions: np.ndarray,
    radius_m: float,
    factor: float,
    base: np.ndarray,
    dt: float,
    decay_s: float,
    previous_cells: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray, int]:
    cells, mult = obstacle_multipliers(geometry, predicted_positions, radius_m, factor, dt, decay_s)
    costs = base[cells[:, 0], cells[:, 1]] * mult
    if previous_cells is None or len(previous_cells) == 0:
        return cells, costs, cells.shape[0]
    prev = np.asarray(previous_cells, dtype=np.intp).reshape(-1, 2)
    ncols = geometry.shape[1]
    prev = prev[~np.isin(prev[:, 0] * ncols + prev[:, 1], cells[:, 0] * ncols + cells[:, 1])]
    out_cells = np.concatenate([cells, prev])
    return out_cells, np.concatenate([costs, base[prev[:, 0], prev[:, 1]]]), cells.shape[0]


def predicted_obstacle_costs(
    grid: object,
    predicted_positions: np.ndarray,
    radius_m: float,
    factor: float,
    base_costs: np.ndarray,
    dt: float,
    decay_s: float = 60.0,
    previous_cells: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Cost update for D* Lite ``update_costs``: inflated cells plus the restore of stale ones.

    :param grid: a ``Chart`` or :class:`GridGeometry`.
    :param predicted_positions: (m, k, 2), see :func:`obstacle_multipliers`.
    :param radius_m: radius around each predicted position (m).
    :param factor: multiplier at t = 0.
    :param base_costs: (rows, cols) costs without targets (≥ 1, inf = blocked; blocked stays blocked).
    :param dt: sample spacing (s).
    :param decay_s: multiplier e-folding time (s).
    :param previous_cells: (p, 2) cells inflated by the previous call; those not covered now are
        returned with their base cost.
    :return: ``(cells (c, 2) int, costs (c,))``; the newly inflated cells first (as many as
        :func:`obstacle_multipliers` returns), then the restored ones.
    """
    geometry = GridGeometry.of(grid)
    base = _check_base(geometry, base_costs)
    cells, costs, _ = _inflate_and_restore(
        geometry, predicted_positions, radius_m, factor, base, dt, decay_s, previous_cells
    )
    return cells, costs


class ObstacleCostLayer:
    """Remembers which cells the last prediction inflated so each update also restores stale ones.

    :param grid: a ``Chart`` or :class:`GridGeometry`.
    :param base_costs: (rows, cols) costs without targets.
    :param radius_m: radius around each predicted position (m).
    :param factor: multiplier at t = 0.
    :param dt: sample spacing of the predictions (s).
    :param decay_s: multiplier e-folding time (s).
    """

    def __init__(
        self,
        grid: object,
        base_costs: np.ndarray,
        radius_m: float,
        factor: float,
        dt: float,
        decay_s: float = 60.0,
    ) -> None:
        self.geometry = GridGeometry.of(grid)
        self.base_costs = _check_base(self.geometry, base_costs)
        self.radius_m, self.factor, self.dt, self.decay_s = radius_m, factor, dt, decay_s
        # Validate the parameters now rather than at the first update.
        obstacle_multipliers(self.geometry, np.zeros((0, 1, 2)), radius_m, factor, dt, decay_s)
        self._cells = np.zeros((0, 2), dtype=np.intp)

    @property
    def cells(self) -> np.ndarray:
        """Cells currently inflated (copy)."""
        return self._cells.copy()

    def update(self, predicted_positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cost update ``(cells, costs)`` for the new predictions (inflation + restore)."""
        cells, costs, n_new = _inflate_and_restore(
            self.geometry,
            predicted_positions,
            self.radius_m,
            self.factor,
            self.base_costs,
            self.dt,
            self.decay_s,
            self._cells,
        )
        self._cells = cells[:n_new].copy()
        return cells, costs

    def clear(self) -> tuple[np.ndarray, np.ndarray]:
        """Restore every inflated cell: ``(cells, base costs)``."""
        cells, self._cells = self._cells, np.zeros((0, 2), dtype=np.intp)
        return cells, self.base_costs[cells[:, 0], cells[:, 1]]
