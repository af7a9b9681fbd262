"""Grid path → smooth, land-free waypoints with bounded curvature (paper enhancement 4).

Pipeline of :func:`smooth_path`:

1. **Line-of-sight shortcut.** From each kept vertex jump to the farthest later grid point whose
   straight segment is clear of land by ``clearance`` (``chart.segments_clear``); this removes the
   collinear cells and the 45° zig-zags of an 8-connected grid path. Shortcuts hug the land at
   ``clearance``, which leaves no room to round a corner there: when the result breaks the
   curvature bound, the whole pipeline is retried with the clearance ×4 (up to half the turning
   radius) and the best attempt is returned.
2. **Cubic smoothing spline** (``scipy.interpolate.make_smoothing_spline``, i.e. a penalised cubic
   B-spline, Woltring's GCVSPL formulation; computed by
   :class:`~sb3_colregs.planning.spline_fit.SmoothingSplineFitter`, bit for bit the same, with the
   λ-independent setup done once for the whole λ search) through the shortcut polyline densified at ``h``, with the
   chord length as parameter and both end points pinned by large weights. The penalty ``λ`` is the
   smallest one (log-bisection) for which the spline's curvature stays below ``1 / min_turn_radius``:
   a turning circle is what a ship can actually follow (Mariner: ≈ 556 m at 35° rudder,
   ``docs/reference/vessels.md``).
3. **Land repair.** Where the spline enters land (checked with ``chart.segments_clear`` on a fine
   sampling), the weights of the path points within one turning radius of the crossing are raised
   ×10 and the spline is refitted with the same λ: the curve is pulled back to the raw path, which is
   clear. This is the "re-insert the raw points and refit" step; it iterates ``max_iter`` times.
   Land has priority over curvature, so a repaired stretch can be tighter than the bound: the
   result reports it (``SmoothingInfo.curvature_ok``) instead of hiding it.
4. **Resampling** at (at most) ``spacing`` metres of arc length; a chord that would cut land is split
   at the spline midpoint until it is clear, since the ship steers straight between waypoints.

If the spline cannot be made land-free the shortcut polyline itself is returned (method
``"polyline"``), which is land-free whenever the input path is.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from scipy.interpolate import BSpline

from sb3_colregs.planning import dstar_lite
from sb3_colregs.planning.obstacle_costs import GridGeometry
from sb3_colregs.planning.spline_fit import SmoothingSplineFitter

# The spline targets a little below the bound so that the discrete waypoints also satisfy it.
_CURVATURE_MARGIN = 0.95
_PIN_WEIGHT = 1e6
# The compiled segment_costs once imported, or the ImportError of the one attempt per process.
_kernel: Any = None


class LandChart(Protocol):
    """What smoothing needs from ``world.chart.Chart``."""

    def segments_clear(self, p0: np.ndarray, p1: np.ndarray, clearance: float = 0.0) -> np.ndarray: ...


@dataclass
class SmoothingInfo:
    """Diagnostics of :func:`smooth_path`.

    :param method: ``"line"`` (two vertices), ``"spline"`` or ``"polyline"`` (fallback).
    :param n_input: number of input points.
    :param n_vertices: vertices after the line-of-sight shortcut.
    :param clearance: shortcut clearance of the attempt returned (m).
    :param lam: the spline penalty used (nan unless ``method == "spline"``).
    :param max_curvature: largest |curvature| of the waypoints (1/m, circumcircle of consecutive points).
    :param curvature_limit: ``1 / min_turn_radius``.
    :param curvature_ok: ``max_curvature <= curvature_limit``.
    :param land_ok: every waypoint segment is clear of land (clearance ``min_clearance``).
    :param input_clear: every segment of the input path is clear (if not, neither can the output be
        guaranteed).
    :param n_land_refits: refits done to pull the spline out of land.
    :param length: arc length of the waypoint polyline (m).
    """

    method: str
    n_input: int
    n_vertices: int
    clearance: float
    lam: float
    max_curvature: float
    curvature_limit: float
    curvature_ok: bool
    land_ok: bool
    input_clear: bool
    n_land_refits: int
    length: float


def curvature(points: np.ndarray) -> np.ndarray:
    """Signed discrete curvature at the interior points of a polyline (circumcircle of each triple).

    ``κ = 2 (a × b) / (|a| |b| |a + b|)`` with ``a = p_i − p_{i−1}``, ``b = p_{i+1} − p_i``; positive
    for a turn to starboard (clockwise in NED, like a positive yaw rate); 0 for collinear points.

    :param points: (m, 2) points, m ≥ 3, consecutive points distinct.
    :return: (m − 2,) curvatures in 1/m.
    """
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] < 3:
        raise ValueError(f"points must be (m >= 3, 2), got shape {p.shape}")
    a, b = p[1:-1] - p[:-2], p[2:] - p[1:-1]
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    denom = np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1) * np.linalg.norm(a + b, axis=1)
    if np.any(denom == 0.0):
        raise ValueError("curvature needs distinct consecutive points")
    return 2.0 * cross / denom


def spline_curvature(spline: BSpline, u: np.ndarray) -> np.ndarray:
    """Signed curvature ``(x′y″ − y′x″) / |c′|³`` of a parametric (2-D valued) spline at ``u``."""
    d1, d2 = spline.derivative(1)(u), spline.derivative(2)(u)
    speed = np.maximum(np.hypot(d1[:, 0], d1[:, 1]), 1e-12)
    return (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / speed**3


def segment_costs(
    p0: np.ndarray, p1: np.ndarray, cost_grid: np.ndarray, geometry: GridGeometry, step: float
) -> np.ndarray:
    """Line integral of the cell cost along straight segments (midpoint rule, ≤ ``step`` m pieces).

    With all costs 1 this is the segment length; an inf (land) cell on the way gives inf.

    :param p0: (c, 2) segment starts.
    :param p1: (c, 2) segment ends.
    :param cost_grid: (rows, cols) cost multipliers on ``geometry``.
    :param geometry: the grid of ``cost_grid``.
    :param step: sampling length (m).
    :return: (c,) costs in cost·m.
    """
    d = p1 - p0
    length = np.hypot(d[:, 0], d[:, 1])
    n = np.maximum(np.ceil(length / step).astype(np.intp), 1)
    idx = np.repeat(np.arange(n.size), n)
    frac = (np.arange(idx.size) - np.repeat(np.cumsum(n) - n, n) + 0.5) / n[idx]
    rows, cols = geometry.cell_of(p0[idx] + frac[:, None] * d[idx])
    rows = np.clip(rows, 0, geometry.shape[0] - 1)
    cols = np.clip(cols, 0, geometry.shape[1] - 1)
    return np.bincount(idx, weights=cost_grid[rows, cols] * (length / n)[idx], minlength=n.size)


def _segment_costs_compiled() -> Any:
    """The numba kernel of :func:`segment_costs`, or None: numba missing, or the pure-Python planner backend chosen
    (``dstar_lite.set_default_backend("python")``, which then means no compiled code at all)."""
    global _kernel
    if dstar_lite.default_backend() == "python":
        return None
    if _kernel is None:
        try:
            from sb3_colregs.planning import _smoothing_numba

            _kernel = _smoothing_numba.segment_costs
        except ImportError as err:  # the planner itself warns once about the missing numba
            _kernel = err
    return None if isinstance(_kernel, ImportError) else _kernel


def _segment_costs_fast(
    p0: np.ndarray, p1: np.ndarray, cost_grid: np.ndarray, geometry: GridGeometry, step: float
) -> np.ndarray:
    """:func:`segment_costs`, compiled when numba is there (bit for bit the same: ``_smoothing_numba``)."""
    kernel = _segment_costs_compiled()
    if kernel is None:
        return segment_costs(p0, p1, cost_grid, geometry, step)
    d = p1 - p0
    length = np.hypot(d[:, 0], d[:, 1])
    n = np.maximum(np.ceil(length / step).astype(np.intp), 1)
    return kernel(np.ascontiguousarray(p0, dtype=np.float64), np.ascontiguousarray(d, dtype=np.float64), length,
                  n.astype(np.int64), np.ascontiguousarray(cost_grid, dtype=np.float64), float(geometry.n_min),
                  float(geometry.e_min), float(geometry.resolution))


def shortcut_path(
    points: np.ndarray, chart: LandChart, clearance: float = 0.0, cost_grid: np.ndarray | None = None
) -> np.ndarray:
    """Greedy line-of-sight simplification: keep only the vertices needed to stay clear of land.

    With a ``cost_grid`` (the planner's costs) a shortcut must also be no costlier than the stretch of
    path it replaces, so it removes grid zig-zags but does not cut through the cost halo near land
    or the cells inflated around predicted targets or a deviated route, i.e. it keeps the
    planner's trade-offs.

    :param points: (m, 2) path (e.g. grid cell centres), start → goal.
    :param chart: anything with ``segments_clear(p0, p1, clearance)`` (and the ``Chart`` grid
        geometry when ``cost_grid`` is given).
    :param clearance: required distance of every shortcut from land (m).
    :param cost_grid: optional (rows, cols) cell costs on the chart grid.
    :return: (q, 2) vertices, a subset of ``points`` that keeps both end points.
    """
    keep = [0]
    i, m = 0, points.shape[0]
    if cost_grid is not None:
        geometry = GridGeometry.of(chart)
        step = 0.5 * geometry.resolution
        raw = _segment_costs_fast(points[:-1], points[1:], cost_grid, geometry, step)
        prefix = np.concatenate([[0.0], np.cumsum(raw)])
    while i < m - 1:
        later = points[i + 1 :]
        anchor = np.repeat(points[i][None], later.shape[0], 0)
        clear = np.asarray(chart.segments_clear(anchor, later, clearance))
        if cost_grid is not None:
            cand = np.flatnonzero(clear)
            line = _segment_costs_fast(anchor[cand], later[cand], cost_grid, geometry, step)
            budget = prefix[i + 1 + cand] - prefix[i]
            clear[cand] = line <= budget * (1.0 + 1e-9) + 1e-9
        visible = np.flatnonzero(clear)
        # If not even the next point is visible (input touches land) step to it anyway.
        i = i + 1 + (int(visible[-1]) if visible.size else 0)
        keep.append(i)
    return points[keep]


def _densify(vertices: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray]:
    """Points every ≤ ``step`` metres along a polyline and their arc length."""
    seg = np.diff(vertices, axis=0)
    seg_len = np.hypot(seg[:, 0], seg[:, 1])
    n_sub = np.maximum(np.ceil(seg_len / step).astype(int), 1)
    idx = np.repeat(np.arange(seg.shape[0]), n_sub)
    frac = np.arange(idx.size) - np.repeat(np.cumsum(n_sub) - n_sub, n_sub)
    frac = frac / n_sub[idx]
    pts = np.concatenate([vertices[idx] + frac[:, None] * seg[idx], vertices[-1:]])
    s = np.concatenate([[0.0], np.cumsum(seg_len)])
    u = np.concatenate([s[idx] + frac * seg_len[idx], s[-1:]])
    return pts, u


def _arc_length(spline: BSpline, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    pts = spline(u)
    d = np.hypot(*np.diff(pts, axis=0).T)
    return pts, np.concatenate([[0.0], np.cumsum(d)])


def _resample_params(u: np.ndarray, s: np.ndarray, spacing: float) -> np.ndarray:
    n_seg = max(int(np.ceil(s[-1] / spacing)), 1)
    return np.interp(np.linspace(0.0, s[-1], n_seg + 1), s, u)


def _resample_polyline(vertices: np.ndarray, spacing: float) -> np.ndarray:
    """Waypoints on a polyline at ≤ ``spacing``, keeping every vertex (the corners are the point)."""
    return _densify(vertices, spacing)[0]


def _max_abs_curvature(points: np.ndarray) -> float:
    return float(np.max(np.abs(curvature(points)))) if points.shape[0] >= 3 else 0.0


def _validate(points: np.ndarray, min_turn_radius: float, spacing: float) -> np.ndarray:
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 2 or not np.all(np.isfinite(pts)):
        raise ValueError(f"points must be a finite (m >= 2, 2) array, got shape {pts.shape}")
    for name, value in (("min_turn_radius", min_turn_radius), ("spacing", spacing)):
        if not np.isfinite(value) or value <= 0.0:
            raise ValueError(f"{name} must be a finite number > 0, got {value}")
    step = np.hypot(*np.diff(pts, axis=0).T)
    pts = np.concatenate([pts[:1], pts[1:][step > 1e-9]])
    if pts.shape[0] < 2:
        raise ValueError("points must contain two distinct positions")
    return pts


def smooth_path(
    points: np.ndarray,
    chart: LandChart,
    min_turn_radius: float,
    spacing: float,
    *,
    clearance: float | None = None,
    min_clearance: float = 0.0,
    max_iter: int = 8,
    cost_grid: np.ndarray | None = None,
) -> tuple[np.ndarray, SmoothingInfo]:
    """Smooth a planner path into waypoints a ship can follow (see the module docstring).

    :param points: (m, 2) path in metres (north, east), start → goal, e.g. D* Lite cell centres.
    :param chart: a ``Chart`` (only ``segments_clear`` is used; ``resolution`` if present).
    :param min_turn_radius: smallest turning radius the ship can follow (m); curvature bound 1/R.
    :param spacing: largest distance between output waypoints (m).
    :param clearance: clearance from land required of line-of-sight shortcuts (m); default half a
        chart cell (0 if the chart has no ``resolution``); it is the room the spline has to round
        corners before touching land.
    :param min_clearance: clearance the output must keep (m); 0 = must not enter land.
    :param max_iter: land-repair refits before falling back to the polyline.
    :param cost_grid: the planner's (rows, cols) cell costs on the chart grid; shortcuts may then not
        be costlier than the path they replace (:func:`shortcut_path`).
    :return: ``(waypoints (k, 2), info)``; ``waypoints[0]`` / ``[-1]`` equal the input end points.
    """
    pts = _validate(points, min_turn_radius, spacing)
    if clearance is None:
        clearance = max(0.5 * float(getattr(chart, "resolution", 0.0)), min_clearance)
    if not (np.isfinite(clearance) and np.isfinite(min_clearance) and 0.0 <= min_clearance <= clearance):
        raise ValueError(f"need 0 <= min_clearance ({min_clearance}) <= clearance ({clearance})")
    if max_iter < 0:
        raise ValueError(f"max_iter must be >= 0, got {max_iter}")
    input_clear = bool(np.all(chart.segments_clear(pts[:-1], pts[1:], min_clearance)))
    # A shortcut hugs the land at ``clearance``, leaving the spline no room to round the corner there;
    # if land repairs then break the curvature bound, retry with shortcuts kept wider off the land.
    best: tuple[np.ndarray, SmoothingInfo] | None = None
    c = clearance
    while True:
        wp, info = _fit_waypoints(pts, chart, min_turn_radius, spacing, c, min_clearance, max_iter, cost_grid)
        info.input_clear = input_clear
        if best is None or (info.land_ok, info.curvature_ok, -info.max_curvature) > (
            best[1].land_ok,
            best[1].curvature_ok,
            -best[1].max_curvature,
        ):
            best = (wp, info)
        if (info.land_ok and info.curvature_ok) or info.n_vertices == pts.shape[0] or c >= 0.5 * min_turn_radius:
            return best
        c = max(4.0 * c, 1.0)


def _fit_waypoints(
    pts: np.ndarray,
    chart: LandChart,
    min_turn_radius: float,
    spacing: float,
    clearance: float,
    min_clearance: float,
    max_iter: int,
    cost_grid: np.ndarray | None,
) -> tuple[np.ndarray, SmoothingInfo]:
    """One smoothing attempt with shortcuts at ``clearance`` (steps 1-4 of the module docstring)."""
    kappa_max = 1.0 / min_turn_radius
    vertices = shortcut_path(pts, chart, clearance, cost_grid)

    def finish(method: str, wp: np.ndarray, lam: float, refits: int) -> tuple[np.ndarray, SmoothingInfo]:
        wp[0], wp[-1] = pts[0], pts[-1]
        kmax = _max_abs_curvature(wp)
        land_ok = bool(np.all(chart.segments_clear(wp[:-1], wp[1:], min_clearance)))
        length = float(np.sum(np.hypot(*np.diff(wp, axis=0).T)))
        info = SmoothingInfo(
            method, pts.shape[0], vertices.shape[0], clearance, lam, kmax, kappa_max, kmax <= kappa_max,
            land_ok, True, refits, length,
        )
        return wp, info

    if vertices.shape[0] == 2:
        return finish("line", _resample_polyline(vertices, spacing), float("nan"), 0)

    # Dense enough to resolve a turning circle and the waypoints; ≥ 5 points for the spline.
    total = float(np.sum(np.hypot(*np.diff(vertices, axis=0).T)))
    h = min(0.5 * min(spacing, min_turn_radius), total / 8.0)
    data, u = _densify(vertices, h)
    weights = np.ones(u.size)
    weights[0] = weights[-1] = _PIN_WEIGHT
    u_fine = np.linspace(0.0, u[-1], int(np.ceil(u[-1] / (0.25 * h))) + 1)
    # make_smoothing_spline(u, data, w=weights, lam=λ) bit for bit, its λ-free setup done once (spline_fit.py).
    fitter = SmoothingSplineFitter(u, data)
    fitter.set_weights(weights)

    def fit(lam: float) -> BSpline:
        return fitter.fit(lam)

    def curvature_ok(spl: BSpline) -> bool:
        return float(np.max(np.abs(spline_curvature(spl, u_fine)))) <= _CURVATURE_MARGIN * kappa_max

    # Smallest λ meeting the bound (least deviation from the clear raw path). λ ~ b⁴·w/h for an
    # equivalent smoothing bandwidth b, so start at b ≈ h and bracket by factors of 10 (b × 1.8).
    lam0 = h**3
    spl = fit(lam0)
    if curvature_ok(spl):
        lo, hi = lam0 * 1e-1, lam0
        while lo > lam0 * 1e-6 and curvature_ok(cand := fit(lo)):
            lo, hi, spl = lo * 1e-1, lo, cand
    else:
        lo, hi = lam0, lam0 * 10.0
        while not curvature_ok(spl := fit(hi)):
            lo, hi = hi, hi * 10.0
            if hi > 1e40:  # unreachable for finite data (λ → ∞ gives a straight line); no endless loop
                raise RuntimeError("smoothing spline failed to reach the curvature bound")
    for _ in range(8):
        mid = np.sqrt(lo * hi)
        if curvature_ok(cand := fit(mid)):
            hi, spl = mid, cand
        else:
            lo = mid
    lam = hi

    fine_check = min(0.25 * h, 0.5 * max(clearance, 1.0)) if clearance > 0 else 0.25 * h
    u_check = np.linspace(0.0, u[-1], int(np.ceil(u[-1] / fine_check)) + 1)
    window = min_turn_radius
    refits = 0
    while True:
        dense = spl(u_check)
        bad = ~np.asarray(chart.segments_clear(dense[:-1], dense[1:], min_clearance))
        if not np.any(bad):
            break
        if refits >= max_iter:
            return finish("polyline", _resample_polyline(vertices, spacing), float("nan"), refits)
        hit_u = u_check[:-1][bad]
        near = np.min(np.abs(u[:, None] - hit_u[None]), axis=1) <= window
        weights[near & (weights < _PIN_WEIGHT)] *= 10.0
        fitter.set_weights(weights)
        spl = fit(lam)
        refits += 1

    # The spline is clear at the check resolution; split waypoint chords that cut land.
    _, s_fine = _arc_length(spl, u_check)
    params = _resample_params(u_check, s_fine, spacing)
    for _ in range(12):
        wp = spl(params)
        bad = ~np.asarray(chart.segments_clear(wp[:-1], wp[1:], min_clearance))
        if not np.any(bad):
            break
        mids = 0.5 * (params[:-1][bad] + params[1:][bad])
        params = np.sort(np.concatenate([params, mids]))
    return finish("spline", spl(params), lam, refits)
