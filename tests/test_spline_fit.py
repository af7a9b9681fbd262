"""The cached smoothing-spline fitter and the compiled segment costs against their references, bit for bit.

Oracles: ``scipy.interpolate.make_smoothing_spline`` (what ``smooth_path`` called before) for
:class:`SmoothingSplineFitter`, and the numpy :func:`~sb3_colregs.planning.smoothing.segment_costs` for its numba
kernel; ``smooth_path`` with the kernel is compared with ``smooth_path`` on the numpy segment costs (the planner
backend switched to Python).
"""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import make_smoothing_spline

from sb3_colregs.planning import dstar_lite, smoothing
from sb3_colregs.planning.obstacle_costs import GridGeometry
from sb3_colregs.planning.spline_fit import SmoothingSplineFitter
from sb3_colregs.world.chart import Chart


def _same_spline(a, b) -> None:
    assert a.k == b.k
    assert a.t.tobytes() == b.t.tobytes()
    assert a.c.shape == b.c.shape and a.c.tobytes() == b.c.tobytes()


@settings(max_examples=80, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(5, 120), dims=st.sampled_from([(), (2,), (3,)]))
def test_fits_equal_make_smoothing_spline(seed, n, dims):
    rng = np.random.default_rng(seed)
    x = np.cumsum(rng.uniform(0.01, 200.0, n)) + rng.uniform(-1e4, 1e4)
    y = rng.normal(0.0, 1000.0, (n, *dims))
    fitter = SmoothingSplineFitter(x, y)
    for w in (None, rng.uniform(0.1, 10.0, n)):
        if w is not None:
            w[0] = w[-1] = 1e6  # pinned ends, as smooth_path weights them
        fitter.set_weights(w)
        for lam in (0.0, float(rng.uniform(0.0, 1.0)), float(10.0 ** rng.uniform(-3, 12)), np.sqrt(2.0) * 1e5):
            _same_spline(fitter.fit(lam), make_smoothing_spline(x, y, w=w, lam=lam))


def test_fitter_refuses_what_scipy_refuses():
    x = np.arange(6.0)
    with pytest.raises(ValueError, match="ascending"):
        SmoothingSplineFitter(x[::-1], np.zeros(6))
    with pytest.raises(ValueError, match="at least 5"):
        SmoothingSplineFitter(x[:4], np.zeros(4))
    with pytest.raises(ValueError, match="shape"):
        SmoothingSplineFitter(x, np.zeros(5))
    fitter = SmoothingSplineFitter(x, np.zeros(6))
    with pytest.raises(ValueError, match="weights"):
        fitter.set_weights(np.array([1.0, 1.0, 0.0, 1.0, 1.0, 1.0]))
    with pytest.raises(ValueError, match="non-negative"):
        fitter.fit(-1.0)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), m=st.integers(1, 60), step=st.sampled_from([25.0, 50.0, 333.3]))
def test_compiled_segment_costs_equal_the_numpy_ones(seed, m, step):
    kernel = pytest.importorskip("sb3_colregs.planning._smoothing_numba").segment_costs
    rng = np.random.default_rng(seed)
    geometry = GridGeometry(-1000.0, 500.0, 50.0, (80, 60))
    costs = rng.uniform(1.0, 5.0, geometry.shape)
    costs[rng.random(geometry.shape) < 0.05] = np.inf  # land cells: an inf line integral
    # Segments inside and beyond the grid (clipped cells), of zero length (one piece) and long.
    p0 = rng.uniform(-1500.0, 4000.0, (m, 2))
    p1 = p0 + rng.uniform(-3000.0, 3000.0, (m, 2)) * (rng.random((m, 1)) < 0.9)
    with np.errstate(invalid="ignore"):  # a zero-length segment on land: inf · 0 = nan, in both
        want = smoothing.segment_costs(p0, p1, costs, geometry, step)
    d = p1 - p0
    length = np.hypot(d[:, 0], d[:, 1])
    n = np.maximum(np.ceil(length / step).astype(np.int64), 1)
    got = kernel(p0, d, length, n, costs, geometry.n_min, geometry.e_min, geometry.resolution)
    assert got.tobytes() == want.tobytes()
    # By hand for one straight east-going segment over cells of cost 2 then 3: 2·100 + 3·100.
    flat = np.ones(geometry.shape)
    flat[20, 30], flat[20, 31] = 2.0, 3.0
    a = np.array([[-1000.0 + 20.5 * 50.0, 500.0 + 30 * 50.0]])
    b = a + np.array([[0.0, 100.0]])
    assert smoothing.segment_costs(a, b, flat, geometry, 25.0)[0] == pytest.approx(2.0 * 50.0 + 3.0 * 50.0)


def test_smooth_path_equals_the_pure_python_pipeline():
    islands = [shapely.Polygon([(3000.0, 2000.0), (3000.0, 4200.0), (4300.0, 4200.0), (4300.0, 2000.0)]),
               shapely.Polygon([(6200.0, 5000.0), (7400.0, 6200.0), (6000.0, 7000.0)])]
    chart = Chart(islands, area=(0.0, 10_000.0, 0.0, 10_000.0), resolution=50.0)
    costs = chart.cost_grid(250.0, 4.0)
    rng = np.random.default_rng(3)
    # A staircase grid path around the first island, as D* Lite's cells would be.
    path = np.array([[1000.0 + 25.0 * k, 1000.0 + 40.0 * k + 5.0 * (k % 2)] for k in range(0, 200)])
    path[:, 0] += rng.uniform(-10.0, 10.0, path.shape[0])
    previous = dstar_lite.default_backend()
    try:
        dstar_lite.set_default_backend("python")
        want_wp, want_info = smoothing.smooth_path(path, chart, 300.0, 100.0, clearance=50.0, cost_grid=costs)
    finally:
        dstar_lite.set_default_backend(previous)
    wp, info = smoothing.smooth_path(path, chart, 300.0, 100.0, clearance=50.0, cost_grid=costs)
    assert wp.tobytes() == want_wp.tobytes()
    assert repr(info) == repr(want_info)
    assert info.method == "spline" and info.n_vertices > 2  # the shortcut and the λ search both had work to do
