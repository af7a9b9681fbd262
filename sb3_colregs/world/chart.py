"""The nautical chart of a scenario: islands, occupancy grid, distance field and fast land queries.

Islands are shapely polygons in (north, east) coordinates (shapely ``x`` = north, ``y`` = east, metres,
``docs/design.md``). They are rasterised once per scenario onto a grid whose row ``i`` / column ``j`` cell has
its centre at ``(north_min + (i + 0.5)·res, east_min + (j + 0.5)·res)``. Every cell gets a class:

* *water* / *land*: the closed cell square does not meet the coastline, so the whole cell is water / land;
* *coast*: the closed square meets the coastline; point queries there go to shapely (exact).

The grid answers the common case (a vessel far from land) in a few microseconds and sends only the
points near a coast to shapely, so :meth:`Chart.is_land` is exact everywhere.

Distance field (:attr:`Chart.distance`, distance from each cell centre to land, 0 inside):

* within ``EXACT_BAND_CELLS`` cells of a coast cell it is exact (``shapely.distance``);
* up to ``KD_BAND_CELLS`` cells it is the distance to the nearest of the coastline samples (spacing
  ``s = res/4``), which overestimates the true distance ``d`` by at most ``sqrt(d² + s²/4) − d``
  (≤ 0.1 m at 25 m resolution, since ``d > 57 m`` there);
* beyond, it is the best of the nearest coastline samples of the four nodes of a ``FAR_STRIDE`` times
  coarser grid that bracket the cell: never below ``d``, above it by at most ``√2·FAR_STRIDE·res + s/2``
  in the worst case (triangle inequality), and in practice by well under 2 m (for convex land the
  supporting half-plane gives ``≤ G²/(2(d − 2G)) + s/2`` with ``G`` the node distance).

All field values are distances to actual coastline points, so they never underestimate.
"""

from __future__ import annotations

import math
from array import array
from collections.abc import Sequence
from typing import Any

import numpy as np
import shapely
from scipy import ndimage
from scipy.spatial import cKDTree
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient

WATER, LAND, COAST = 0, 1, 2
#: Cells (from a coast cell) within which the distance field and point distances are exact.
EXACT_BAND_CELLS: int = 3
#: Cells within which the distance field uses the dense coastline samples (see module docstring).
KD_BAND_CELLS: int = 16
#: Coarsening factor of the node grid used for the far distance field.
FAR_STRIDE: int = 4
#: Below this many points the queries use a scalar loop (numpy call overhead dominates small arrays).
_SMALL: int = 12
_MAX_CELLS: int = 25_000_000


def _as_points(points: Any, name: str = "points") -> np.ndarray:
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"{name} must have shape (m, 2) (north, east), got {pts.shape}")
    return pts


class Chart:
    """Islands rasterised onto an occupancy grid with a distance field, plus exact and fast land queries.

    :param islands: land polygons in (north, east) metres; each must be a valid, non-empty shapely
        ``Polygon`` that intersects the area. Overlapping polygons are merged.
    :param area: ``(north_min, north_max, east_min, east_max)`` in m. The grid has
        ``ceil(extent / resolution)`` cells per axis, so its last row/column may extend past the area.
    :param resolution: cell size in m (> 0).
    """

    def __init__(
        self,
        islands: Sequence[Polygon] = (),
        area: tuple[float, float, float, float] = (0.0, 10000.0, 0.0, 10000.0),
        resolution: float = 25.0,
    ) -> None:
        area_t = tuple(float(a) for a in area)
        if len(area_t) != 4 or not all(math.isfinite(a) for a in area_t):
            raise ValueError(f"area must be 4 finite numbers (north_min, north_max, east_min, east_max), got {area}")
        if not (area_t[0] < area_t[1] and area_t[2] < area_t[3]):
            raise ValueError(f"area must satisfy north_min < north_max and east_min < east_max, got {area}")
        resolution = float(resolution)
        if not (math.isfinite(resolution) and resolution > 0.0):
            raise ValueError(f"resolution must be a finite number > 0 (m), got {resolution}")
        rows = math.ceil((area_t[1] - area_t[0]) / resolution - 1e-9)
        cols = math.ceil((area_t[3] - area_t[2]) / resolution - 1e-9)
        if rows * cols > _MAX_CELLS:
            raise ValueError(f"resolution {resolution} m gives {rows}x{cols} cells; must be ≤ {_MAX_CELLS} cells")
        area_box = shapely.box(area_t[0], area_t[2], area_t[1], area_t[3])
        islands = list(islands)
        for k, poly in enumerate(islands):
            if not isinstance(poly, Polygon):
                raise ValueError(f"islands[{k}] must be a shapely Polygon, got {type(poly).__name__}")
            if poly.is_empty or not poly.is_valid:
                raise ValueError(f"islands[{k}] must be a valid non-empty polygon: {shapely.is_valid_reason(poly)}")
            if not poly.intersects(area_box):
                raise ValueError(f"islands[{k}] must intersect the area {area_t}, bounds {poly.bounds}")
        self.islands: list[Polygon] = islands
        self.area: tuple[float, float, float, float] = area_t  # type: ignore[assignment]
        self.resolution: float = resolution
        self.shape: tuple[int, int] = (rows, cols)
        self._origin = np.array([area_t[0], area_t[2]])
        self._inv_res = 1.0 / resolution
        self._land = shapely.union_all(islands) if islands else shapely.Polygon()
        self._has_land = not self._land.is_empty
        self._boundary = self._land.boundary
        shapely.prepare(self._land)
        shapely.prepare(self._boundary)
        self._rasterise()
        self._build_edges()

    # ------------------------------------------------------------------ rasterisation (once)
    def _centres(self, rows: np.ndarray, cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return (self.area[0] + (rows + 0.5) * self.resolution, self.area[2] + (cols + 0.5) * self.resolution)

    def _rasterise(self) -> None:
        rows, cols = self.shape
        res = self.resolution
        cls = np.zeros(self.shape, dtype=np.uint8)
        occupied = np.zeros(self.shape, dtype=bool)
        dist = np.full(self.shape, np.inf)
        nearest = np.full((rows, cols, 2), np.inf)
        if self._has_land:
            # Interior: cell centres inside land (restricted to the land's bounding box).
            nmin, emin, nmax, emax = self._land.bounds
            r0, r1 = np.clip([math.floor((nmin - self.area[0]) / res), math.ceil((nmax - self.area[0]) / res)], 0, rows)
            c0, c1 = np.clip([math.floor((emin - self.area[2]) / res), math.ceil((emax - self.area[2]) / res)], 0, cols)
            rr, cc = np.meshgrid(np.arange(r0, r1), np.arange(c0, c1), indexing="ij")
            cn, ce = self._centres(rr, cc)
            cls[r0:r1, c0:c1] = shapely.contains_xy(self._land, cn, ce).astype(np.uint8)
            occupied[:] = cls == LAND
            # Coast: sample the coastline at spacing res/4 (< res), so every cell the coastline meets is
            # within one cell of a sample's cell; test the 3x3 neighbourhoods exactly.
            self._spacing = res / 4.0
            samples = shapely.get_coordinates(shapely.segmentize(self._boundary, self._spacing))
            uv = (samples - self._origin) / res
            keep = (uv[:, 0] > -1) & (uv[:, 0] < rows + 1) & (uv[:, 1] > -1) & (uv[:, 1] < cols + 1)
            ij = np.floor(uv[keep]).astype(np.intp)
            off = np.array([(a, b) for a in (-1, 0, 1) for b in (-1, 0, 1)])
            cand = (ij[:, None, :] + off[None]).reshape(-1, 2)
            cand = cand[(cand[:, 0] >= 0) & (cand[:, 0] < rows) & (cand[:, 1] >= 0) & (cand[:, 1] < cols)]
            cand = np.unique(cand[:, 0] * cols + cand[:, 1])
            cr, ccol = np.divmod(cand, cols)
            n_lo, e_lo = self.area[0] + cr * res, self.area[2] + ccol * res
            boxes = shapely.box(n_lo, e_lo, n_lo + res, e_lo + res)
            on_coast = shapely.intersects(self._boundary, boxes)
            cr, ccol, boxes = cr[on_coast], ccol[on_coast], boxes[on_coast]
            cls[cr, ccol] = COAST
            # A coast cell is occupied unless it only touches land along its edge or at a corner.
            occupied[cr, ccol] = ~shapely.touches(self._land, boxes)
            self._fill_distance(cls, dist, nearest, samples)
        self.occupancy: np.ndarray = occupied
        self.distance: np.ndarray = dist
        self._cls = cls
        # Mode for point distances: 0 = far water (use the nearest coastline point), 1 = exact needed.
        # The grid is surrounded by one ring of "exact" cells so that out-of-grid points fall back to shapely.
        band = (cls != WATER) | (self._edt <= EXACT_BAND_CELLS * res) if self._has_land else cls != WATER
        self._cls_pad = np.pad(cls, 1, constant_values=COAST)
        self._mode_pad = np.pad(band, 1, constant_values=True).astype(np.uint8)
        self._near_pad = np.pad(nearest, ((1, 1), (1, 1), (0, 0)))
        self._cls_bytes = self._cls_pad.tobytes()
        self._mode_bytes = self._mode_pad.tobytes()
        self._near_arr = array("d")
        self._near_arr.frombytes(np.ascontiguousarray(self._near_pad).tobytes())
        # Lower bound of the distance to land valid for any point of the cell (for fast clearance decisions).
        half_diag = res / math.sqrt(2.0)
        if self._has_land:
            err = np.where(self._edt <= EXACT_BAND_CELLS * res, 0.0, self._spacing / 2.0)
            far_err = math.sqrt(2.0) * FAR_STRIDE * res + self._spacing / 2.0
            err = np.where(self._edt > KD_BAND_CELLS * res, far_err, err)
            lb = np.where(cls == WATER, dist - err - half_diag, 0.0)
            self._cell_lb = np.maximum(lb, 0.0)
        else:
            self._cell_lb = np.full(self.shape, np.inf)
        self._cell_lb_pad = np.pad(self._cell_lb, 1)

    def _fill_distance(self, cls: np.ndarray, dist: np.ndarray, nearest: np.ndarray, samples: np.ndarray) -> None:
        rows, cols = self.shape
        res = self.resolution
        coast = cls == COAST
        if not coast.any():  # land covers the whole grid
            self._edt = np.zeros(self.shape)
            dist[:] = 0.0
            return
        edt = ndimage.distance_transform_edt(~coast, sampling=res)
        self._edt = edt
        dist[cls == LAND] = 0.0
        exact = (cls != LAND) & (edt <= EXACT_BAND_CELLS * res)
        kd = (cls == WATER) & (edt > EXACT_BAND_CELLS * res) & (edt <= KD_BAND_CELLS * res)
        far = (cls == WATER) & (edt > KD_BAND_CELLS * res)
        r, c = np.nonzero(exact)
        cn, ce = self._centres(r, c)
        dist[r, c] = shapely.distance(self._land, shapely.points(cn, ce))
        tree = cKDTree(samples)
        r, c = np.nonzero(exact | kd)
        _, k = tree.query(np.stack(self._centres(r, c), -1))
        nearest[r, c] = samples[k]
        r, c = np.nonzero(kd)
        dist[r, c] = np.hypot(*(np.stack(self._centres(r, c), -1) - nearest[r, c]).T)
        if far.any():
            # Far from land the nearest coastline point varies slowly: query it on the nodes of a grid
            # FAR_STRIDE times coarser and give each far cell the best of its four bracketing nodes.
            f = FAR_STRIDE
            gr, gc = np.arange(0, rows + f, f), np.arange(0, cols + f, f)
            nr, nc = np.meshgrid(gr, gc, indexing="ij")
            _, k = tree.query(np.stack(self._centres(nr.ravel(), nc.ravel()), -1))
            node_near = samples[k].reshape(len(gr), len(gc), 2)
            # up[i, j] = node (i // f, j // f); shifting by f rows/columns gives the other bracketing nodes.
            up = np.repeat(np.repeat(node_near, f, axis=0), f, axis=1)
            cand = np.stack([up[a : a + rows, b : b + cols] for a in (0, f) for b in (0, f)])  # (4, rows, cols, 2)
            cn, ce = self._centres(np.arange(rows)[:, None], np.arange(cols)[None, :])
            d4 = np.hypot(cand[..., 0] - cn, cand[..., 1] - ce)
            best = d4.argmin(axis=0)[None, ..., None]
            nearest[far] = np.take_along_axis(cand, best, axis=0)[0][far]
            dist[far] = np.take_along_axis(d4, best[..., 0], axis=0)[0][far]

    def _build_edges(self) -> None:
        starts, ends = [], []
        geoms = getattr(self._land, "geoms", [self._land]) if self._has_land else []
        for poly in geoms:
            # Exterior counter-clockwise, holes clockwise in (north, east): land is always left of an edge.
            poly = orient(poly, sign=1.0)
            for ring in (poly.exterior, *poly.interiors):
                xy = np.asarray(ring.coords)
                starts.append(xy[:-1])
                ends.append(xy[1:])
        self._edge_a = np.concatenate(starts) if starts else np.zeros((0, 2))
        self._edge_e = (np.concatenate(ends) if ends else np.zeros((0, 2))) - self._edge_a
        mid = self._edge_a + 0.5 * self._edge_e
        self._edge_mid_n, self._edge_mid_e = mid[:, 0].copy(), mid[:, 1].copy()
        ax, ay, ex, ey = self._edge_a[:, 0], self._edge_a[:, 1], self._edge_e[:, 0], self._edge_e[:, 1]
        self._edge_em = np.stack([ey, -ex])  # o @ em = o × e
        self._edge_axe = ax * ey - ay * ex  # a × e
        self._edge_p = np.concatenate([np.stack([ey, -ex]), np.stack([-ay, ax])], axis=1)  # d @ p = d × e | a × d
        self._edge_half = 0.5 * np.hypot(self._edge_e[:, 0], self._edge_e[:, 1])
        self._ray_cache: dict[tuple[int, int], np.ndarray] = {}

    # ------------------------------------------------------------------ grid geometry
    def cell_of(self, points: Any) -> tuple[np.ndarray, np.ndarray]:
        """Grid cell of each point. Points outside the grid are clipped to the nearest border cell.

        :param points: (m, 2) positions (north, east) in m.
        :return: ``(rows, cols)`` int arrays of shape (m,).
        """
        pts = _as_points(points)
        ij = np.floor((pts - self._origin) * self._inv_res)
        rows = np.clip(ij[:, 0], 0, self.shape[0] - 1).astype(np.intp)
        cols = np.clip(ij[:, 1], 0, self.shape[1] - 1).astype(np.intp)
        return rows, cols

    def cell_center(self, rows: Any, cols: Any) -> np.ndarray:
        """Centres of cells.

        :param rows: (m,) row indices.
        :param cols: (m,) column indices.
        :return: (m, 2) centres (north, east) in m.
        """
        cn, ce = self._centres(np.asarray(rows, dtype=np.float64), np.asarray(cols, dtype=np.float64))
        return np.column_stack([np.atleast_1d(cn), np.atleast_1d(ce)])

    def in_area(self, points: Any) -> np.ndarray:
        """Whether each point lies in the closed area rectangle.

        :param points: (m, 2) positions (north, east) in m.
        :return: (m,) bool.
        """
        pts = _as_points(points)
        n0, n1, e0, e1 = self.area
        return (pts[:, 0] >= n0) & (pts[:, 0] <= n1) & (pts[:, 1] >= e0) & (pts[:, 1] <= e1)

    def _flat_pad(self, pts: np.ndarray) -> np.ndarray:
        """Flat indices into the padded grids; out-of-grid points land in the (exact) padding ring."""
        u = (pts - self._origin) * self._inv_res + 1.0
        np.maximum(u, 0.0, out=u)
        np.minimum(u, (self.shape[0] + 1, self.shape[1] + 1), out=u)
        ij = u.astype(np.intp)
        flat = ij[:, 0] * (self.shape[1] + 2)
        flat += ij[:, 1]
        return flat

    # ------------------------------------------------------------------ point queries
    def is_land(self, points: Any) -> np.ndarray:
        """Exact point-in-land test (the coastline counts as land).

        Points in water or land cells are answered from the grid; points in coast cells or outside the grid
        by ``shapely.intersects_xy``.

        :param points: (m, 2) positions (north, east) in m.
        :return: (m,) bool.
        """
        pts = _as_points(points)
        if len(pts) <= _SMALL:
            out = self._is_land_small(pts)
            if out is not None:
                return out
        cls = self._cls_pad.ravel().take(self._flat_pad(pts))
        out = cls == LAND
        slow = cls == COAST
        if slow.any():
            out[slow] = shapely.intersects_xy(self._land, pts[slow, 0], pts[slow, 1])
        return out

    def _is_land_small(self, pts: np.ndarray) -> np.ndarray | None:
        """Scalar fast path; ``None`` when a point needs the exact test."""
        n0, e0 = self.area[0], self.area[2]
        rows, cols = self.shape
        inv, cb, stride = self._inv_res, self._cls_bytes, cols + 2
        out = []
        for n, e in pts.tolist():
            i = (n - n0) * inv
            j = (e - e0) * inv
            if not (0.0 <= i < rows and 0.0 <= j < cols):
                return None
            c = cb[(int(i) + 1) * stride + int(j) + 1]
            if c == COAST:
                return None
            out.append(c == LAND)
        return np.array(out, dtype=bool)

    def distance_to_land(self, points: Any) -> np.ndarray:
        """Distance (m) from each point to land, 0 on land, ``inf`` on a chart without islands.

        Exact (``shapely.distance``) for points within ``EXACT_BAND_CELLS`` cells of a coast cell (75 m at
        25 m resolution) and outside the grid. Elsewhere it is the distance to the coastline point stored
        for the point's cell (see the module docstring): never below the true distance ``d``; above it by
        at most ``2·|p − centre|`` plus the field's own bound (triangle inequality), and for smooth coasts
        by about ``τ²/(2d)`` with ``τ = |p − centre| ≤ res/√2`` (≤ 2 m at 25 m resolution). Measured on
        random islands: median 0, 99th percentile ≈ 0.5 m; the largest excess (≈ res/√2) occurs on the
        water's medial axis, where two coasts are equally near.

        :param points: (m, 2) positions (north, east) in m.
        :return: (m,) float64 distances.
        """
        pts = _as_points(points)
        if len(pts) <= _SMALL:
            out = self._distance_small(pts)
            if out is not None:
                return out
        flat = self._flat_pad(pts)
        near = self._near_pad.reshape(-1, 2).take(flat, axis=0)
        out = np.hypot(pts[:, 0] - near[:, 0], pts[:, 1] - near[:, 1])
        slow = self._mode_pad.ravel().take(flat).astype(bool)
        if slow.any():
            out[slow] = shapely.distance(self._land, shapely.points(pts[slow])) if self._has_land else np.inf
        return out

    def _distance_small(self, pts: np.ndarray) -> np.ndarray | None:
        n0, e0 = self.area[0], self.area[2]
        rows, cols = self.shape
        inv, mb, near, stride = self._inv_res, self._mode_bytes, self._near_arr, cols + 2
        hypot = math.hypot
        out = []
        for n, e in pts.tolist():
            i = (n - n0) * inv
            j = (e - e0) * inv
            if not (0.0 <= i < rows and 0.0 <= j < cols):
                return None
            k = (int(i) + 1) * stride + int(j) + 1
            if mb[k]:
                return None
            out.append(hypot(n - near[2 * k], e - near[2 * k + 1]))
        return np.array(out)

    # ------------------------------------------------------------------ rays and segments
    def _ray_offsets(self, n_sectors: int, rays_per_sector: int) -> np.ndarray:
        """Relative bearings of the rays, sector by sector (see :meth:`sector_ranges`)."""
        w = 2.0 * math.pi / n_sectors
        k = np.arange(n_sectors)[:, None]
        j = np.arange(rays_per_sector)[None, :]
        return (k * w - 0.5 * w + (j + 0.5) * w / rays_per_sector).ravel()

    def _ray_template(self, n_sectors: int, rays_per_sector: int) -> np.ndarray:
        """(R, 2) unit ray directions for heading 0 (cached); rotate by the heading to use them."""
        key = (n_sectors, rays_per_sector)
        if key not in self._ray_cache:
            a = self._ray_offsets(n_sectors, rays_per_sector)
            self._ray_cache[key] = np.column_stack([np.cos(a), np.sin(a)])
        return self._ray_cache[key]

    def sector_ranges(
        self,
        position: Any,
        heading: float,
        n_sectors: int = 12,
        max_range: float = 2000.0,
        rays_per_sector: int = 3,
    ) -> np.ndarray:
        """Range to land in sectors around the bow, each the minimum over a few rays (exact ray casting).

        Sector ``k`` covers relative bearings ``[k·w − w/2, k·w + w/2)`` with ``w = 2π / n_sectors``
        (sector 0 dead ahead, then clockwise); its rays are at the centres of ``rays_per_sector`` equal
        sub-sectors, so every direction of the sector is within ``w / (2·rays_per_sector)`` of a ray. For a
        straight coast at perpendicular distance ``D`` whose normal lies in the sector the result therefore
        exceeds ``D`` by at most ``D·(sec(w / (2·rays_per_sector)) − 1)`` (0.38 % for 12 sectors, 3 rays).
        Each ray is intersected exactly with the coastline edges facing the position within ``max_range``.

        :param position: (2,) own position (north, east) in m.
        :param heading: heading ψ in rad (clockwise from north).
        :param n_sectors: number of sectors (≥ 1).
        :param max_range: sensor range in m; sectors without land within it read ``max_range``.
        :param rays_per_sector: rays per sector (≥ 1).
        :return: (n_sectors,) ranges in m (0 for every sector if the position is on land).
        """
        if n_sectors < 1 or rays_per_sector < 1:
            raise ValueError(f"n_sectors and rays_per_sector must be ≥ 1, got {n_sectors}, {rays_per_sector}")
        if not max_range > 0.0:
            raise ValueError(f"max_range must be > 0 (m), got {max_range}")
        o = np.asarray(position, dtype=np.float64).reshape(2)
        full = np.full(n_sectors, float(max_range))
        if not self._has_land:
            return full
        i, j = (o - self._origin) * self._inv_res
        cls = COAST  # outside the grid: exact test
        if 0.0 <= i < self.shape[0] and 0.0 <= j < self.shape[1]:
            if self._cell_lb[int(i), int(j)] >= max_range:
                return full
            cls = self._cls[int(i), int(j)]
        if cls == LAND or (cls == COAST and shapely.intersects_xy(self._land, o[0], o[1])):
            return np.zeros(n_sectors)
        # Ray o + t·d against edge a + u·e: with w = a − o, t = (w × e)/(d × e) and u = (w × d)/(d × e).
        t_num = self._edge_axe - o @ self._edge_em  # w × e for every edge
        dn = self._edge_mid_n - o[0]
        de = self._edge_mid_e - o[1]
        dn *= dn
        de *= de
        dn += de
        # Only edges facing the position (w × e < 0: position right of the edge, land left) within range.
        idx = np.flatnonzero((t_num < 0.0) & (dn <= (max_range + self._edge_half) ** 2))
        if idx.size == 0:
            return full
        n = idx.size
        ch, sh = math.cos(heading), math.sin(heading)
        dirs = self._ray_template(n_sectors, rays_per_sector) @ np.array([[ch, sh], [-sh, ch]])
        prod = dirs @ self._edge_p[:, np.concatenate([idx, idx + len(t_num)])]  # d × e | a × d
        denom = prod[:, :n]
        u_num = prod[:, n:] - (dirs @ (-o[1], o[0]))[:, None]  # w × d = a × d − o × d
        # 1/t = (d × e)/(w × e) is positive exactly when d × e < 0; the nearest hit has the largest 1/t.
        inv_t = denom * (1.0 / t_num[idx])
        inv_t = np.where((u_num <= 0.0) & (u_num >= denom), inv_t, 0.0)
        ranges = 1.0 / np.maximum(inv_t.max(axis=1), 1.0 / max_range)
        return ranges.reshape(n_sectors, rays_per_sector).min(axis=1)

    def segments_clear(self, p0: Any, p1: Any, clearance: float = 0.0) -> np.ndarray:
        """Whether each segment ``p0[k] → p1[k]`` stays farther than ``clearance`` from land (exact).

        Segments whose midpoint cell guarantees clearance (distance lower bound minus half the length) are
        decided from the grid; the rest by ``shapely.distance``.

        :param p0: (m, 2) segment starts (north, east) in m.
        :param p1: (m, 2) segment ends.
        :param clearance: required distance to land in m (≥ 0); a segment exactly at it is not clear.
        :return: (m,) bool.
        """
        a, b = _as_points(p0, "p0"), _as_points(p1, "p1")
        if a.shape != b.shape:
            raise ValueError(f"p0 and p1 must have the same shape, got {a.shape} and {b.shape}")
        if not (math.isfinite(clearance) and clearance >= 0.0):
            raise ValueError(f"clearance must be a finite number ≥ 0 (m), got {clearance}")
        if not self._has_land:
            return np.ones(len(a), dtype=bool)
        mid = 0.5 * (a + b)
        half = 0.5 * np.hypot(b[:, 0] - a[:, 0], b[:, 1] - a[:, 1])
        lb = self._cell_lb_pad.ravel().take(self._flat_pad(mid))
        out = lb - half > clearance
        slow = ~out
        if slow.any():
            lines = shapely.linestrings(np.stack([a[slow], b[slow]], axis=1))
            out[slow] = shapely.distance(self._land, lines) > clearance
        return out

    # ------------------------------------------------------------------ planner costs
    def cost_grid(self, inflation_m: float = 250.0, penalty: float = 4.0) -> np.ndarray:
        """Cost multipliers for the grid planner: ``inf`` on occupied cells, else
        ``1 + penalty · max(0, 1 − d / inflation_m)`` with ``d`` the distance field (linear decay to 1 at
        ``inflation_m`` from land, as a costmap inflation layer).

        :param inflation_m: distance in m over which the penalty decays (≥ 0; 0 = no penalty).
        :param penalty: extra cost multiplier next to land (≥ 0).
        :return: (rows, cols) float64, a new array.
        """
        if not (math.isfinite(inflation_m) and inflation_m >= 0.0):
            raise ValueError(f"inflation_m must be a finite number ≥ 0 (m), got {inflation_m}")
        if not (math.isfinite(penalty) and penalty >= 0.0):
            raise ValueError(f"penalty must be a finite number ≥ 0, got {penalty}")
        cost = np.ones(self.shape)
        if inflation_m > 0.0:
            cost += penalty * np.clip(1.0 - self.distance / inflation_m, 0.0, 1.0)
        cost[self.occupancy] = np.inf
        return cost

    # ------------------------------------------------------------------ serialisation
    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly description (area, resolution, islands as coordinate lists)."""
        return {
            "area": list(self.area),
            "resolution": self.resolution,
            "islands": [
                {
                    "exterior": [list(c) for c in p.exterior.coords],
                    "interiors": [[list(c) for c in r.coords] for r in p.interiors],
                }
                for p in self.islands
            ],
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Chart:
        """Inverse of :meth:`to_dict`."""
        islands = [Polygon(d["exterior"], d.get("interiors", [])) for d in data.get("islands", [])]
        return cls(islands, area=tuple(data["area"]), resolution=data["resolution"])  # type: ignore[arg-type]
