"""Tests of path smoothing: curvature helper, land-free spline waypoints, curvature bound."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from sb3_colregs.planning.smoothing import curvature, shortcut_path, smooth_path

try:  # the real chart (helper B) when it exists; the stand-in has the same method names
    from sb3_colregs.world.chart import Chart as _RealChart
except ImportError:  # pragma: no cover - depends on the build state of the repository
    _RealChart = None


class PolygonChart:
    """Minimal stand-in for ``world.chart.Chart``: exact shapely land checks."""

    def __init__(self, islands: list, area: tuple[float, float, float, float], resolution: float) -> None:
        self.land = shapely.union_all(islands) if islands else shapely.Polygon()
        shapely.prepare(self.land)
        self.area, self.resolution = area, resolution

    def segments_clear(self, p0: np.ndarray, p1: np.ndarray, clearance: float = 0.0) -> np.ndarray:
        lines = shapely.linestrings(np.stack([np.atleast_2d(p0), np.atleast_2d(p1)], axis=1))
        if self.land.is_empty:
            return np.ones(len(lines), dtype=bool)
        if clearance <= 0.0:
            return ~shapely.intersects(self.land, lines)
        return shapely.distance(self.land, lines) > clearance


def _make_chart(islands: list, area: tuple, resolution: float):
    if _RealChart is not None:
        return _RealChart(islands, area=area, resolution=resolution)
    return PolygonChart(islands, area, resolution)


def _grid_path(islands: list, area: tuple, res: float, start: np.ndarray, goal: np.ndarray) -> np.ndarray | None:
    """8-connected shortest path between cell centres whose centre is > res from land (scipy oracle).

    Any segment between two such neighbouring centres stays > res − res·√2/2 from land, so the raw
    path is land-free by construction.
    """
    n_min, n_max, e_min, e_max = area
    rows, cols = int((n_max - n_min) / res), int((e_max - e_min) / res)
    rr, cc = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    centres = np.stack([n_min + (rr + 0.5) * res, e_min + (cc + 0.5) * res], -1).reshape(-1, 2)
    land = shapely.union_all(islands)
    free = shapely.distance(land, shapely.points(centres)) > res
    src, dst, w = [], [], []
    idx = np.arange(rows * cols).reshape(rows, cols)
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        a = idx[max(0, -dr) : rows - max(0, dr), max(0, -dc) : cols - max(0, dc)]
        b = idx[max(0, dr) : rows + min(0, dr) or None, max(0, dc) : cols + min(0, dc) or None]
        a, b = a.ravel(), b.ravel()
        ok = free[a] & free[b]
        src += [a[ok], b[ok]]
        dst += [b[ok], a[ok]]
        w += [np.full(2 * ok.sum(), np.hypot(dr, dc))]
    graph = coo_matrix((np.concatenate(w), (np.concatenate(src), np.concatenate(dst))), (rows * cols,) * 2)
    s = int((start[0] - n_min) // res) * cols + int((start[1] - e_min) // res)
    g = int((goal[0] - n_min) // res) * cols + int((goal[1] - e_min) // res)
    if not (free[s] and free[g]):
        return None
    dist, pred = dijkstra(graph.tocsr(), indices=s, return_predecessors=True)
    if not np.isfinite(dist[g]):
        return None
    path = [g]
    while path[-1] != s:
        path.append(pred[path[-1]])
    return centres[path[::-1]]


def _random_islands(rng: np.random.Generator, n: int, size: float) -> list:
    out = []
    for _ in range(n):
        centre = rng.uniform(0.2 * size, 0.8 * size, 2)
        pts = centre + rng.normal(0.0, rng.uniform(60.0, 220.0), (7, 2))
        out.append(shapely.MultiPoint(pts).convex_hull.buffer(10.0))
    return out


def test_curvature_of_sampled_circle_and_hand_values() -> None:
    radius = 300.0
    t = np.sort(np.random.default_rng(0).uniform(0.0, 2 * np.pi, 60))
    circle = radius * np.stack([np.cos(t), np.sin(t)], axis=1)  # clockwise in NED: a starboard turn
    np.testing.assert_allclose(curvature(circle), 1.0 / radius, rtol=1e-2)
    np.testing.assert_allclose(curvature(circle[::-1]), -1.0 / radius, rtol=1e-2)
    # Right triangle with unit legs: circumradius = hypotenuse / 2 = √2 / 2.
    np.testing.assert_allclose(curvature(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])), [np.sqrt(2.0)])
    np.testing.assert_allclose(curvature(np.array([[0.0, 0.0], [1.0, 1.0], [3.0, 3.0]])), [0.0])


def test_corner_around_an_island_respects_curvature_and_keeps_endpoints() -> None:
    res, radius, spacing = 25.0, 300.0, 50.0
    island = shapely.box(0.0, 300.0, 1900.0, 3000.0)  # fills the inside of the corner
    chart = _make_chart([island], (0.0, 3000.0, 0.0, 3000.0), res)
    leg1 = np.stack([np.arange(100.0, 2100.0, res), np.full(80, 100.0)], 1)
    leg2 = np.stack([np.full(81, 2100.0), np.arange(100.0, 2125.0, res)], 1)
    path = np.concatenate([leg1, leg2])
    wp, info = smooth_path(path, chart, radius, spacing)
    assert info.method == "spline" and info.curvature_ok and info.land_ok
    legs = shapely.linestrings(np.stack([wp[:-1], wp[1:]], axis=1))
    assert not np.any(shapely.intersects(island, legs))
    kappa = np.max(np.abs(curvature(wp)))
    # Bounded, and tight: λ is the smallest meeting the bound, so the turn uses most of it.
    assert 0.8 / radius <= kappa <= 1.0 / radius
    np.testing.assert_array_equal(wp[0], path[0])
    np.testing.assert_array_equal(wp[-1], path[-1])
    assert np.max(np.hypot(*np.diff(wp, axis=0).T)) <= spacing + 1e-9


def test_open_water_path_becomes_the_straight_line() -> None:
    chart = PolygonChart([], (0.0, 3000.0, 0.0, 3000.0), 25.0)
    path = np.concatenate([np.stack([np.arange(0.0, 1000.0, 25.0), np.zeros(40)], 1), [[1000.0, 1000.0]]])
    wp, info = smooth_path(path, chart, 300.0, 100.0)
    assert info.method == "line" and info.n_vertices == 2
    # Points on the start-goal chord at ≤ 100 m spacing: ceil(1414.2 / 100) = 15 legs.
    np.testing.assert_allclose(wp, np.linspace(path[0], path[-1], 16), atol=1e-9)


def test_shortcut_on_open_water_and_around_an_island() -> None:
    area = (0.0, 2000.0, 0.0, 2000.0)
    open_chart = PolygonChart([], area, 25.0)
    stairs = np.cumsum(np.tile([[25.0, 0.0], [0.0, 25.0]], (20, 1)), axis=0)
    np.testing.assert_array_equal(shortcut_path(stairs, open_chart), stairs[[0, -1]])
    island = [shapely.box(800.0, 800.0, 1200.0, 1200.0)]
    path = _grid_path(island, area, 25.0, np.array([500.0, 500.0]), np.array([1500.0, 1500.0]))
    v = shortcut_path(path, PolygonChart(island, area, 25.0), clearance=12.5)
    assert 3 <= v.shape[0] < path.shape[0] // 4
    lines = shapely.linestrings(np.stack([v[:-1], v[1:]], axis=1))
    assert np.all(shapely.distance(island[0], lines) > 12.5)


def test_smoothed_paths_never_enter_land_on_random_maps() -> None:
    rng = np.random.default_rng(2025)
    size, res, radius, spacing = 3000.0, 25.0, 200.0, 60.0
    area = (0.0, size, 0.0, size)
    start, goal = np.array([60.0, 60.0]), np.array([size - 60.0, size - 60.0])
    n_maps = n_curv_ok = n_refits = 0
    while n_maps < 10:
        islands = _random_islands(rng, int(rng.integers(8, 14)), size)
        path = _grid_path(islands, area, res, start, goal)
        if path is None:
            continue
        n_maps += 1
        land = shapely.union_all(islands)
        wp, info = smooth_path(path, _make_chart(islands, area, res), radius, spacing)
        # Independent check of the result: exact shapely intersection of every waypoint leg.
        legs = shapely.linestrings(np.stack([wp[:-1], wp[1:]], axis=1))
        assert not np.any(shapely.intersects(land, legs)), f"map {n_maps}: {info}"
        assert info.land_ok and info.input_clear
        np.testing.assert_array_equal(wp[[0, -1]], path[[0, -1]])
        assert np.max(np.hypot(*np.diff(wp, axis=0).T)) <= spacing + 1e-9
        n_refits += info.n_land_refits
        kappa = np.max(np.abs(curvature(wp)))
        assert info.max_curvature == pytest.approx(kappa)
        if info.curvature_ok:
            n_curv_ok += 1
            assert kappa <= 1.0 / radius
    # Land repairs may tighten a corner beyond the bound (reported); most maps meet it everywhere.
    assert n_curv_ok >= 7
    assert n_refits >= 1  # the land repair was exercised on these maps


def test_falls_back_to_polyline_when_spline_cannot_be_repaired() -> None:
    area = (0.0, 2000.0, 0.0, 2000.0)
    island = [shapely.box(0.0, 1000.0, 1500.0, 2000.0)]  # a wall with its corner at (1500, 1000)
    chart = PolygonChart(island, area, 25.0)
    path = np.array([[200.0, 950.0], [1550.0, 950.0], [1550.0, 1900.0]])
    wp, info = smooth_path(path, chart, 800.0, 50.0, max_iter=0)
    assert info.method == "polyline" and info.land_ok and not info.curvature_ok
    assert not np.any(shapely.intersects(island[0], shapely.linestrings(np.stack([wp[:-1], wp[1:]], 1))))
    # With repairs allowed the spline is pulled out of the land instead.
    wp, info = smooth_path(path, chart, 800.0, 50.0)
    assert info.method == "spline" and info.land_ok and info.n_land_refits >= 1


@pytest.mark.parametrize(
    ("args", "kwargs", "match"),
    [
        ((np.zeros((1, 2)), 100.0, 10.0), {}, "points"),
        ((np.array([[0.0, 0.0], [np.nan, 1.0]]), 100.0, 10.0), {}, "points"),
        ((np.array([[0.0, 0.0], [0.0, 0.0]]), 100.0, 10.0), {}, "distinct"),
        ((np.array([[0.0, 0.0], [100.0, 0.0]]), 0.0, 10.0), {}, "min_turn_radius"),
        ((np.array([[0.0, 0.0], [100.0, 0.0]]), 100.0, -1.0), {}, "spacing"),
        ((np.array([[0.0, 0.0], [100.0, 0.0]]), 100.0, 10.0), {"clearance": 1.0, "min_clearance": 5.0}, "clearance"),
    ],
)
def test_invalid_arguments_raise(args: tuple, kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        smooth_path(args[0], PolygonChart([], (0, 1, 0, 1), 1.0), *args[1:], **kwargs)
    with pytest.raises(ValueError, match="points"):
        curvature(np.zeros((2, 2)))
