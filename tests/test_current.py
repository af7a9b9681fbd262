"""Tests of the current field against closed forms of the Lamb–Oseen vortex and scipy oracles."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from sb3_colregs.world.chart import Chart
from sb3_colregs.world.current import PEAK_RADIUS_RATIO, CurrentField, Vortex

GAMMA, RC = 4000.0, 300.0


def _single(gamma: float = GAMMA, rc: float = RC) -> CurrentField:
    return CurrentField(vortices=[Vortex(1000.0, 2000.0, gamma, rc)])


def test_tangential_speed_closed_form_and_direction():
    field = _single()
    radii = np.array([10.0, 150.0, 300.0, 700.0, 5000.0])
    # North of the centre: a clockwise (seen from above) vortex flows east there.
    pts = np.column_stack([1000.0 + radii, np.full_like(radii, 2000.0)])
    v = field.velocity(pts)
    expected = GAMMA / (2 * math.pi * radii) * (1 - np.exp(-(radii**2) / RC**2))
    np.testing.assert_allclose(v[:, 0], 0.0, atol=1e-15)
    np.testing.assert_allclose(v[:, 1], expected, rtol=1e-12)
    # West of the centre the flow is north (clockwise); the speed depends on r only.
    v_w = field.velocity(np.column_stack([np.full_like(radii, 1000.0), 2000.0 - radii]))
    np.testing.assert_allclose(v_w[:, 0], expected, rtol=1e-12)
    np.testing.assert_allclose(v_w[:, 1], 0.0, atol=1e-15)
    # Negative circulation reverses the sense; the centre itself is still and finite.
    np.testing.assert_allclose(_single(-GAMMA).velocity(pts), -v, rtol=1e-12)
    assert np.all(field.velocity(np.array([[1000.0, 2000.0]])) == 0.0)
    # Far field tends to the point vortex Γ/(2πr); near field to solid rotation Γ r/(2π r_c²).
    assert v[-1, 1] == pytest.approx(GAMMA / (2 * math.pi * 5000.0), rel=1e-12)
    assert v[0, 1] == pytest.approx(GAMMA * 10.0 / (2 * math.pi * RC**2), rel=2e-3)


def test_peak_location_and_value_against_scipy():
    vortex = Vortex(0.0, 0.0, GAMMA, RC)
    res = minimize_scalar(lambda r: -float(vortex.tangential_speed(r)), bounds=(1.0, 5 * RC), method="bounded",
                          options={"xatol": 1e-9})
    assert PEAK_RADIUS_RATIO == pytest.approx(1.12091, abs=1e-5)  # literature value of r*/r_c
    assert res.x / RC == pytest.approx(PEAK_RADIUS_RATIO, rel=1e-5)
    assert vortex.peak_speed == pytest.approx(-res.fun, rel=1e-10)
    assert CurrentField(vortices=[vortex]).max_speed() == pytest.approx(-res.fun, rel=1e-10)


def test_divergence_free_and_vorticity_closed_form():
    vortices = [Vortex(0.0, 0.0, GAMMA, RC), Vortex(400.0, -300.0, -2500.0, 150.0)]
    field = CurrentField(uniform=(0.3, -0.2), vortices=vortices)
    rng = np.random.default_rng(3)
    pts = rng.uniform(-800.0, 800.0, (200, 2))
    h = 0.5
    dn = np.array([h, 0.0])
    de = np.array([0.0, h])
    dvn_dn = (field.velocity(pts + dn)[:, 0] - field.velocity(pts - dn)[:, 0]) / (2 * h)
    dve_de = (field.velocity(pts + de)[:, 1] - field.velocity(pts - de)[:, 1]) / (2 * h)
    # Each derivative is O(Γ/(2π r_c²)) ~ 1e-2 s⁻¹ and its central-difference error is O((h/r_c)²) of that;
    # the divergence is analytically 0, so the residual must be within that truncation error.
    gradient = max(abs(v.circulation) / (2 * math.pi * v.core_radius**2) for v in vortices)
    assert np.max(np.abs(dvn_dn)) > 1e-4
    assert np.max(np.abs(dvn_dn + dve_de)) < (h / 150.0) ** 2 * gradient
    # Vorticity about the down axis, ω = ∂v_e/∂n − ∂v_n/∂e = Γ/(π r_c²)·exp(−r²/r_c²) for one vortex.
    one = _single()
    for r in (0.0, RC, 2 * RC):
        p = np.array([[1000.0 + r, 2000.0]])
        w = ((one.velocity(p + dn)[:, 1] - one.velocity(p - dn)[:, 1])
             - (one.velocity(p + de)[:, 0] - one.velocity(p - de)[:, 0])) / (2 * h)
        assert w[0] == pytest.approx(GAMMA / (math.pi * RC**2) * math.exp(-(r**2) / RC**2), rel=1e-5)


def test_uniform_superposition():
    vortices = [Vortex(0.0, 0.0, GAMMA, RC), Vortex(500.0, 800.0, -1000.0, 90.0)]
    pts = np.random.default_rng(0).uniform(-1000.0, 1000.0, (50, 2))
    total = CurrentField(uniform=(0.5, 0.25), vortices=vortices).velocity(pts)
    parts = sum(CurrentField(vortices=[v]).velocity(pts) for v in vortices) + np.array([0.5, 0.25])
    np.testing.assert_allclose(total, parts, rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(CurrentField(uniform=(0.5, 0.25)).velocity(pts), np.tile([0.5, 0.25], (50, 1)))


def test_max_speed_is_an_upper_bound_on_a_dense_sample():
    area = (0.0, 10000.0, 0.0, 10000.0)
    rng = np.random.default_rng(7)
    for _ in range(5):
        vortices = [Vortex(*rng.uniform(-2000, 12000, 2), rng.uniform(-8000, 8000), rng.uniform(100, 800))
                    for _ in range(3)]
        field = CurrentField(uniform=tuple(rng.uniform(-0.5, 0.5, 2)), vortices=vortices)
        n, e = np.meshgrid(np.linspace(0, 10000, 301), np.linspace(0, 10000, 301), indexing="ij")
        pts = np.column_stack([n.ravel(), e.ravel()])
        # Add rings at the peak radius of each vortex, where the speed is largest.
        for v in vortices:
            a = np.linspace(0, 2 * np.pi, 720)
            ring = np.column_stack([v.north + PEAK_RADIUS_RATIO * v.core_radius * np.cos(a),
                                    v.east + PEAK_RADIUS_RATIO * v.core_radius * np.sin(a)])
            inside = (ring[:, 0] >= 0) & (ring[:, 0] <= 1e4) & (ring[:, 1] >= 0) & (ring[:, 1] <= 1e4)
            pts = np.vstack([pts, ring[inside]])
        speed = np.hypot(*field.velocity(pts).T).max()
        assert speed <= field.max_speed(area) + 1e-12
        assert field.max_speed(area) <= field.max_speed() + 1e-12
    # A lone vortex far outside the area: the area bound is the speed at the nearest point of the area.
    far = CurrentField(vortices=[Vortex(-5000.0, 5000.0, GAMMA, RC)])
    assert far.max_speed(area) == pytest.approx(GAMMA / (2 * math.pi * 5000.0) * (1 - math.exp(-(5000.0 / RC) ** 2)))


def test_on_grid_and_none():
    chart = Chart([], area=(0.0, 500.0, 0.0, 400.0), resolution=50.0)
    field = _single()
    grid = field.on_grid(chart)
    assert grid.shape == (10, 8, 2)
    centre = np.array([[50.0 * 3 + 25.0, 50.0 * 5 + 25.0]])
    np.testing.assert_allclose(grid[3, 5], field.velocity(centre)[0], rtol=1e-14)
    zero = CurrentField.none()
    assert zero.is_zero and zero.max_speed() == 0.0
    assert np.all(zero.on_grid(chart) == 0.0)


def test_validation():
    with pytest.raises(ValueError, match="core_radius"):
        Vortex(0.0, 0.0, 1.0, 0.0)
    with pytest.raises(ValueError, match="circulation"):
        Vortex(0.0, 0.0, math.nan, 1.0)
    with pytest.raises(ValueError, match="uniform"):
        CurrentField(uniform=(0.0, math.inf))
    with pytest.raises(ValueError, match=r"vortices\[0\]"):
        CurrentField(vortices=[(0.0, 0.0, 1.0, 1.0)])  # type: ignore[list-item]
    with pytest.raises(ValueError, match="points"):
        _single().velocity(np.zeros(4))
