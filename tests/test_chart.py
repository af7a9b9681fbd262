"""Tests of the chart (grid, land checks, distances, rays, segments, costs) and of the island generator.

Independent values: hand counts of cells, analytic distances to a square and a circle, closed-form ray
lengths to a straight wall, and shapely as an oracle for random maps.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from shapely.geometry import Point, Polygon

from sb3_colregs.scenarios.islands import random_islands
from sb3_colregs.world import chart as chart_mod
from sb3_colregs.world.chart import Chart

AREA = (0.0, 1000.0, 0.0, 1000.0)
RES = 10.0
# Square island: north 203..457, east 311..589 (not aligned with the 10 m grid).
N0, N1, E0, E1 = 203.0, 457.0, 311.0, 589.0
SQUARE = shapely.box(N0, E0, N1, E1)


def _square_distance(p: np.ndarray) -> np.ndarray:
    dn = np.maximum.reduce([N0 - p[:, 0], np.zeros(len(p)), p[:, 0] - N1])
    de = np.maximum.reduce([E0 - p[:, 1], np.zeros(len(p)), p[:, 1] - E1])
    return np.hypot(dn, de)


@pytest.fixture(scope="module")
def square_chart() -> Chart:
    return Chart([SQUARE], area=AREA, resolution=RES)


@pytest.fixture(scope="module")
def random_chart() -> tuple[Chart, shapely.Geometry]:
    islands = random_islands(np.random.default_rng(11), (0.0, 10000.0, 0.0, 10000.0), 6)
    return Chart(islands), shapely.union_all(islands)


def _both_paths(fn, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Query in chunks of 5 (scalar fast path) and all at once (vectorised path)."""
    small = np.concatenate([fn(pts[k : k + 5]) for k in range(0, len(pts), 5)])
    big = fn(np.vstack([pts, pts]))[: len(pts)]
    return small, big


def test_grid_geometry(square_chart: Chart):
    ch = square_chart
    assert ch.shape == (100, 100)
    np.testing.assert_allclose(ch.cell_center([0, 99], [3, 0]), [[5.0, 35.0], [995.0, 5.0]])
    rows, cols = ch.cell_of(np.array([[5.0, 35.0], [999.9, 0.1], [-50.0, 2000.0]]))
    np.testing.assert_array_equal(rows, [0, 99, 0])  # out-of-area points clip to the border cell
    np.testing.assert_array_equal(cols, [3, 0, 99])
    np.testing.assert_array_equal(ch.in_area(np.array([[0.0, 1000.0], [-0.01, 5.0], [500.0, 1000.01]])),
                                  [True, False, False])
    assert Chart([], area=(0.0, 95.0, 0.0, 100.0), resolution=10.0).shape == (10, 10)


def test_occupancy_hand_count(square_chart: Chart):
    # Rows whose [10 i, 10 i + 10] meets [203, 457]: i = 20..45 (26); columns for [311, 589]: 31..58 (28).
    occ = square_chart.occupancy
    assert occ.sum() == 26 * 28
    assert occ[20:46, 31:59].all()
    # Aligned square 200..400 x 300..500: cells that only touch its edges stay free, 20 x 20 occupied.
    aligned = Chart([shapely.box(200.0, 300.0, 400.0, 500.0)], area=AREA, resolution=RES).occupancy
    assert aligned.sum() == 400
    assert aligned[20:40, 30:50].all()
    # A 3 m island inside one cell still blocks that cell (conservative for the planner).
    tiny = Chart([shapely.box(501.0, 502.0, 504.0, 505.0)], area=AREA, resolution=RES).occupancy
    assert tiny.sum() == 1 and tiny[50, 50]


def test_is_land_one_centimetre_from_the_coast(square_chart: Chart):
    t = np.linspace(0.0, 1.0, 37)
    along_n = N0 + t * (N1 - N0)
    along_e = E0 + t * (E1 - E0)
    eps = 0.01
    inside = np.vstack([
        np.column_stack([np.full_like(t, N0 + eps), np.clip(along_e, E0 + eps, E1 - eps)]),
        np.column_stack([np.full_like(t, N1 - eps), np.clip(along_e, E0 + eps, E1 - eps)]),
        np.column_stack([np.clip(along_n, N0 + eps, N1 - eps), np.full_like(t, E0 + eps)]),
        np.column_stack([np.clip(along_n, N0 + eps, N1 - eps), np.full_like(t, E1 - eps)]),
        [[300.0, 450.0]],  # deep inside (a land cell)
    ])
    outside = np.vstack([
        np.column_stack([np.full_like(t, N0 - eps), along_e]),
        np.column_stack([np.full_like(t, N1 + eps), along_e]),
        np.column_stack([along_n, np.full_like(t, E0 - eps)]),
        np.column_stack([along_n, np.full_like(t, E1 + eps)]),
        [[N0 - eps, E0 - eps], [N1 + eps, E1 + eps], [100.0, 100.0], [1200.0, 500.0]],
    ])
    for answer in _both_paths(square_chart.is_land, inside):
        assert answer.all()
    for answer in _both_paths(square_chart.is_land, outside):
        assert not answer.any()
    # The coastline itself counts as land.
    assert square_chart.is_land(np.array([[N0, 400.0], [300.0, E1]])).all()


def test_is_land_matches_shapely_on_random_islands(random_chart):
    ch, land = random_chart
    rng = np.random.default_rng(5)
    pts = rng.uniform(-200.0, 10200.0, (3000, 2))
    coast = shapely.get_coordinates(shapely.segmentize(land.boundary, 40.0))
    pts = np.vstack([pts, coast + rng.normal(0.0, 0.5, coast.shape)])
    expected = shapely.intersects_xy(land, pts[:, 0], pts[:, 1])
    for answer in _both_paths(ch.is_land, pts):
        np.testing.assert_array_equal(answer, expected)


def test_distance_to_square_exact_near_and_bounded_far(square_chart: Chart):
    ch = square_chart
    rng = np.random.default_rng(2)
    pts = rng.uniform(0.0, 1000.0, (4000, 2))
    d = _square_distance(pts)
    for answer in _both_paths(ch.distance_to_land, pts):
        # Exact (shapely) within EXACT_BAND_CELLS cells of a coast cell, which covers d ≤ 2 cells.
        near = d <= 2 * RES
        np.testing.assert_allclose(answer[near], d[near], atol=1e-9)
        # Elsewhere: never below the true distance (the value is the distance to a coastline point).
        assert np.all(answer >= d - 1e-9)
        # Upper bound for convex land: with c the cell centre (|p − c| ≤ τ = res/√2) and q the coastline
        # point nearest to c or to a field node g, |p − g| ≤ G: the supporting half-plane at q (normal n)
        # holds the land, so h = (p − q)·n ≤ d(p) and h ≥ d(g) − G ≥ d(p) − 2G, while the tangential part of
        # p − q is at most G: |p − q| = sqrt(h² + τ²) ≤ d(p) + G²/(2(d − 2G)); plus s/2 = res/8 for sampling.
        tau = RES / math.sqrt(2.0)
        g = tau + chart_mod.FAR_STRIDE * RES / math.sqrt(2.0)
        far = d > 4 * g
        bound = g**2 / (2.0 * (d[far] - 2 * g)) + RES / 8.0
        assert np.all(answer[far] - d[far] <= bound)


def test_distance_field_matches_analytic_values(square_chart: Chart):
    ch = square_chart
    rr, cc = np.meshgrid(np.arange(100), np.arange(100), indexing="ij")
    centres = ch.cell_center(rr.ravel(), cc.ravel())
    d = _square_distance(centres).reshape(100, 100)
    field = ch.distance
    assert np.all(field[SQUARE.contains(shapely.points(centres)).reshape(100, 100)] == 0.0)
    band = d <= 2 * RES
    np.testing.assert_allclose(field[band], d[band], atol=1e-9)
    assert np.all(field >= d - 1e-9)
    # Same convex bound as above, with p = c.
    g = chart_mod.FAR_STRIDE * RES / math.sqrt(2.0)
    far = d > 4 * g
    assert np.all(field[far] - d[far] <= g**2 / (2.0 * (d[far] - 2 * g)) + RES / 8.0)


def test_distance_to_circle_in_the_exact_band():
    radius = 300.0
    circle = Point(5000.0, 5000.0).buffer(radius, quad_segs=64)
    ch = Chart([circle], area=(0.0, 10000.0, 0.0, 10000.0), resolution=25.0)
    rng = np.random.default_rng(4)
    ang = rng.uniform(0.0, 2 * np.pi, 300)
    r = radius + rng.uniform(0.0, 50.0, 300)
    pts = np.column_stack([5000.0 + r * np.cos(ang), 5000.0 + r * np.sin(ang)])
    # The 256-gon lies between the circle and its inner circle of radius R cos(π/256) (the sagitta).
    sagitta = radius * (1 - math.cos(math.pi / 256))
    for answer in _both_paths(ch.distance_to_land, pts):
        assert np.all(answer >= r - radius - 1e-9)
        assert np.all(answer <= r - radius + sagitta + 1e-9)


def _wall_chart(normal: float, dist: float, origin: np.ndarray) -> Chart:
    """A 20 km wide, 1 km thick wall whose near face is at ``dist`` from origin along bearing ``normal``."""
    u = np.array([math.cos(normal), math.sin(normal)])
    v = np.array([-u[1], u[0]])
    c = origin + u * dist
    poly = Polygon([c - 1e4 * v, c + 1e4 * v, c + 1e4 * v + 1e3 * u, c - 1e4 * v + 1e3 * u])
    return Chart([poly], area=(2500.0, 7500.0, 2500.0, 7500.0), resolution=25.0)


@pytest.mark.parametrize(("normal_deg", "heading_deg"), [(0.0, 0.0), (37.0, -80.0), (200.0, 170.0)])
def test_sector_ranges_to_a_wall(normal_deg: float, heading_deg: float):
    origin = np.array([5000.0, 5000.0])
    dist = 800.0
    normal, heading = math.radians(normal_deg), math.radians(heading_deg)
    ch = _wall_chart(normal, dist, origin)
    n_sectors, m, max_range = 12, 3, 2000.0
    got = ch.sector_ranges(origin, heading, n_sectors=n_sectors, max_range=max_range, rays_per_sector=m)
    # Closed form: the ray at relative bearing b meets the wall at dist / cos(heading + b − normal).
    w = 2 * math.pi / n_sectors
    expected = np.empty(n_sectors)
    for k in range(n_sectors):
        b = k * w - w / 2 + (np.arange(m) + 0.5) * w / m
        cos = np.cos(heading + b - normal)
        ray = np.where(cos > 1e-12, dist / np.where(cos > 1e-12, cos, 1.0), np.inf)
        expected[k] = min(ray.min(), max_range)
    np.testing.assert_allclose(got, expected, rtol=1e-9)
    # The sector containing the wall normal reads within the ray-spacing error of the true minimum dist.
    k_normal = int(((normal - heading + w / 2) % (2 * math.pi)) // w)
    assert dist - 1e-9 <= got[k_normal] <= dist / math.cos(w / (2 * m)) + 1e-9


def test_sector_ranges_special_cases(square_chart: Chart, random_chart):
    ch = square_chart
    np.testing.assert_array_equal(ch.sector_ranges(np.array([300.0, 400.0]), 0.0), np.zeros(12))
    # 2000 m sensor, but only 300 m of range available: the far point sees the square only ahead.
    r = ch.sector_ranges(np.array([100.0, 450.0]), 0.0, max_range=300.0)
    assert r[0] == pytest.approx(N0 - 100.0)
    assert np.all(r[3:10] == 300.0)
    assert np.all(Chart([], area=AREA).sector_ranges(np.array([500.0, 500.0]), 1.0, n_sectors=8) == 2000.0)
    with pytest.raises(ValueError, match="n_sectors"):
        ch.sector_ranges(np.array([100.0, 100.0]), 0.0, n_sectors=0)
    # Random islands: every ray against a shapely line intersection.
    rch, land = random_chart
    rng = np.random.default_rng(9)
    tested = 0
    while tested < 30:
        o = rng.uniform(0.0, 10000.0, 2)
        if land.intersects(Point(o)):
            continue
        tested += 1
        h = rng.uniform(-math.pi, math.pi)
        b = h + (np.arange(36) + 0.5) * (2 * math.pi / 36) - math.pi / 12
        ends = o + 2000.0 * np.column_stack([np.cos(b), np.sin(b)])
        hits = shapely.intersection(shapely.linestrings(np.stack([np.tile(o, (36, 1)), ends], axis=1)), land)
        ray = np.where(shapely.is_empty(hits), 2000.0, shapely.distance(Point(o), hits))
        np.testing.assert_allclose(rch.sector_ranges(o, h), ray.reshape(12, 3).min(axis=1), atol=1e-6)


def test_segments_clear_hand_cases(square_chart: Chart, random_chart):
    ch = square_chart
    p0 = np.array([[N0 - 5.0, 100.0], [100.0, 450.0], [N0 - 10.0, E0 + 10.0], [900.0, 100.0], [N0 - 5.0, 100.0]])
    p1 = np.array([[N0 - 5.0, 900.0], [900.0, 450.0], [N0 + 10.0, E0 - 10.0], [900.0, 900.0], [N0 - 5.0, 900.0]])
    # Parallel 5 m off the edge; through the island; diagonal touching the corner; far; same as first.
    np.testing.assert_array_equal(ch.segments_clear(p0, p1, clearance=4.0), [True, False, False, True, True])
    np.testing.assert_array_equal(ch.segments_clear(p0, p1, clearance=5.0), [False, False, False, True, False])
    assert not ch.segments_clear(p0[2:3], p1[2:3], clearance=0.0)[0]  # touching the corner is not clear
    assert ch.segments_clear(p0[:1], p0[:1])[0]  # degenerate segment in water
    rch, land = random_chart
    rng = np.random.default_rng(1)
    a = rng.uniform(0.0, 10000.0, (400, 2))
    b = a + rng.uniform(-1500.0, 1500.0, (400, 2))
    lines = shapely.linestrings(np.stack([a, b], axis=1))
    np.testing.assert_array_equal(rch.segments_clear(a, b, clearance=50.0), shapely.distance(land, lines) > 50.0)


def test_cost_grid(square_chart: Chart):
    ch = square_chart
    cost = ch.cost_grid(inflation_m=15.0, penalty=3.0)
    np.testing.assert_array_equal(np.isinf(cost), ch.occupancy)
    assert np.all(cost[~ch.occupancy] >= 1.0)
    rr, cc = np.nonzero(~ch.occupancy)
    d = _square_distance(ch.cell_center(rr, cc))
    np.testing.assert_allclose(cost[rr, cc], 1.0 + 3.0 * np.clip(1.0 - d / 15.0, 0.0, 1.0), atol=1e-12)
    assert np.all(ch.cost_grid(inflation_m=0.0)[~ch.occupancy] == 1.0)
    with pytest.raises(ValueError, match="penalty"):
        ch.cost_grid(penalty=-1.0)


def test_validation_and_serialisation(square_chart: Chart):
    with pytest.raises(ValueError, match="area"):
        Chart([], area=(10.0, 0.0, 0.0, 10.0))
    with pytest.raises(ValueError, match="resolution"):
        Chart([], resolution=0.0)
    with pytest.raises(ValueError, match=r"islands\[0\]"):
        Chart([Polygon([(0, 0), (10, 10), (10, 0), (0, 10)])], area=AREA)  # bow-tie
    with pytest.raises(ValueError, match=r"islands\[1\]"):
        Chart([SQUARE, shapely.box(5000.0, 5000.0, 5100.0, 5100.0)], area=AREA)
    with pytest.raises(ValueError, match=r"islands\[0\]"):
        Chart([Point(1.0, 1.0)], area=AREA)  # type: ignore[list-item]
    with pytest.raises(ValueError, match="points"):
        square_chart.is_land(np.zeros(2))
    again = Chart.from_dict(square_chart.to_dict())
    np.testing.assert_array_equal(again.occupancy, square_chart.occupancy)
    np.testing.assert_array_equal(again.distance, square_chart.distance)
    empty = Chart([], area=AREA)
    pts = np.array([[1.0, 2.0], [500.0, 500.0]])
    assert not empty.is_land(pts).any() and np.all(np.isinf(empty.distance_to_land(pts)))
    assert empty.segments_clear(pts, pts[::-1]).all() and not empty.occupancy.any()


def test_random_islands_keep_clear_gap_and_reproducible():
    area = (0.0, 10000.0, 0.0, 10000.0)
    start, goal = (1000.0, 1000.0), (9000.0, 9000.0)
    keep = [(start, 500.0), (goal, 500.0)]
    for seed in range(25):
        islands = random_islands(np.random.default_rng(seed), area, 7, keep_clear=keep, min_gap=150.0)
        assert len(islands) == 7
        for poly in islands:
            assert poly.is_valid and shapely.box(0, 0, 10000, 10000).contains(poly)
            for pt, radius in keep:
                assert poly.distance(Point(pt)) >= radius
        for i in range(7):
            for j in range(i):
                assert islands[i].distance(islands[j]) >= 150.0
    a = random_islands(np.random.default_rng(3), area, 5, keep_clear=keep)
    b = random_islands(np.random.default_rng(3), area, 5, keep_clear=keep)
    c = random_islands(np.random.default_rng(4), area, 5, keep_clear=keep)
    assert all(np.array_equal(np.asarray(p.exterior.coords), np.asarray(q.exterior.coords)) for p, q in zip(a, b))
    assert not np.array_equal(np.asarray(a[0].exterior.coords), np.asarray(c[0].exterior.coords))
    with pytest.raises(ValueError, match="n_islands"):
        random_islands(np.random.default_rng(0), (0.0, 2000.0, 0.0, 2000.0), 30, radius_range=(300.0, 400.0))
    with pytest.raises(ValueError, match="radius_range"):
        random_islands(np.random.default_rng(0), area, 2, radius_range=(0.0, 100.0))
