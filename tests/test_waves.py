"""Sea states: the wave-response filter against its closed forms (variance, PSD), and sea state 0 = today's world."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate, linalg, signal

from sb3_colregs.scenarios import generate
from sb3_colregs.world.waves import (
    SEA_STATES,
    WaveMotion,
    discretise,
    filter_matrices,
    jonswap,
    sea_state,
    wave_filter,
)
from sb3_colregs.world.world import World, WorldConfig


def _h2(om: np.ndarray, w0: float, lam: float, s: float) -> np.ndarray:
    """|h(jω)|² of K s / (s² + 2 λ ω0 s + ω0²), K = 2 λ ω0 σ, written out by hand."""
    k = 2 * lam * w0 * s
    return k**2 * om**2 / ((w0**2 - om**2) ** 2 + (2 * lam * w0 * om) ** 2)


@pytest.mark.parametrize("code", [1, 2, 3])
def test_filter_fit_to_jonswap(code: int) -> None:
    ss = sea_state(code)
    w0, lam, s = wave_filter(code)
    assert w0 == pytest.approx(2 * math.pi / ss.tp)
    # JONSWAP's variance is H_s²/16 to within the A_γ normalisation (~1 %); the filter's peak value is S(ω_p).
    m0 = integrate.quad(lambda w: float(jonswap(w, ss.hs, ss.tp)), 0, 40 * w0, points=[w0], limit=400)[0]
    assert m0 == pytest.approx(ss.hs**2 / 16, rel=0.02)
    assert _h2(np.array([w0]), w0, lam, s)[0] == pytest.approx(float(jonswap(w0, ss.hs, ss.tp)))
    # Fossen 2011 quotes λ ≈ 0.1 for JONSWAP (γ = 3.3).
    assert 0.08 < lam < 0.12
    # Variance three ways: the fit's closed form π λ ω0 σ², ∫|h|² dω, and the Lyapunov solution C P Cᵀ.
    closed = math.pi * lam * w0 * s**2
    assert closed == pytest.approx(m0, rel=1e-4)  # the fit integrates to 20 ω0, the test to 40 ω0
    num = integrate.quad(lambda w: float(_h2(np.array([w]), w0, lam, s)[0]), 0, np.inf, limit=400)[0]
    assert num == pytest.approx(closed, rel=1e-4)
    a, b, c, q = filter_matrices(w0, lam, s)
    p = linalg.solve_continuous_lyapunov(a, -q * b @ b.T)
    assert (c @ p @ c.T).item() == pytest.approx(closed, rel=1e-9)
    # The exact discretisation keeps the stationary covariance: Φ P Φᵀ + Q_d = P for any step.
    for h in (0.05, 1.0, 3.0):
        phi, qd = discretise(a, b, q, h)
        np.testing.assert_allclose(phi @ p @ phi.T + qd, p, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(phi, linalg.expm(a * h), rtol=1e-12, atol=1e-14)


def test_simulated_variance_and_welch_psd_match_closed_forms() -> None:
    code, h, ncol, nstep = 3, 0.25, 32, 8192
    w0, lam, s = wave_filter(code)
    # One vessel per column pair; read η directly from the filter state.
    waves = WaveMotion(code, np.full(ncol, 1.0), np.random.default_rng(0), yaw_gain=0.0, surge_gain=1.0)
    eta = np.empty((nstep, ncol))
    for k in range(nstep):
        waves.step(h)
        eta[k] = waves.surge
    closed = math.pi * lam * w0 * s**2
    # Variance over 32 × 8192 correlated samples; the correlation time ~1/(λ ω0) ≈ 9 s = 35 samples leaves
    # ~7 500 effective samples: σ of the estimate ≈ sqrt(2/7500) ≈ 1.6 %. Tolerance 6 %.
    assert eta.var() == pytest.approx(closed, rel=0.06)
    nper = 2048
    f, pxx = signal.welch(eta, fs=1 / h, nperseg=nper, axis=0)
    om = 2 * math.pi * f
    g = pxx.mean(axis=1) / (2 * math.pi)  # one-sided PSD per rad/s
    band = (om > 0.7 * w0) & (om < 1.4 * w0)
    ratio = g[band] / _h2(om[band], w0, lam, s)
    # Welch with Hann and 50 % overlap: 7 segments per column, ~0.5 effective independent segments each → relative
    # σ per bin ≈ 1/sqrt(32 · 7 / 2) ≈ 9.5 %; 4σ per bin, and the band mean (≥ 60 bins) within 5 %.
    k_eff = ncol * (2 * nstep // nper - 1) / 2
    assert band.sum() >= 60
    assert np.all(np.abs(ratio - 1) < 4 / math.sqrt(k_eff))
    assert abs(ratio.mean() - 1) < 0.05


def test_yaw_gain_is_the_peak_slope_with_the_length_factor() -> None:
    w0 = wave_filter(3)[0]
    k_p = w0**2 / 9.81
    wave_length = 2 * math.pi / k_p
    w = WaveMotion(3, np.array([8.0, 2 * wave_length]), np.random.default_rng(0))
    np.testing.assert_allclose(w.gain[:2], [k_p, k_p * 0.5])
    np.testing.assert_allclose(w.gain[2:], [1.0, 1.0])


def _run(config: WorldConfig, steps: int = 40) -> np.ndarray:
    spec = generate("crossing", np.random.default_rng(5))
    world = World(spec, np.random.default_rng(11), config)
    for _ in range(steps):
        world.step(0.05, 4.0, 1.0)
    return np.concatenate((world.fleet.get_state(), world.trajectory().position.ravel()))


def test_sea_state_zero_is_todays_world_bit_for_bit() -> None:
    assert WorldConfig().sea_state == 0
    base = _run(WorldConfig())
    assert np.array_equal(_run(WorldConfig(sea_state=0)), base)
    rough = _run(WorldConfig(sea_state=3))
    assert not np.array_equal(rough, base)
    assert np.array_equal(_run(WorldConfig(sea_state=3)), rough)  # seeded: repeats


def test_sea_state_moves_heading_by_the_filter_increments() -> None:
    spec = generate("crossing", np.random.default_rng(5))
    calm = World(spec, np.random.default_rng(2), WorldConfig())
    rough = World(spec, np.random.default_rng(2), WorldConfig(sea_state=2))
    rough.waves = None  # the same world stepped without the wave increments must equal the calm one ...
    calm.step(0.0, 3.0, 1.0)
    rough.step(0.0, 3.0, 1.0)
    # ... up to the traffic's draws, which the wave seed has shifted; the own ship has no traffic behaviour.
    assert calm.fleet.heading[0] == rough.fleet.heading[0]
    w = World(spec, np.random.default_rng(2), WorldConfig(sea_state=2))
    before = w.waves.yaw[0]
    psi_lf = calm.fleet.heading[0]
    w.step(0.0, 3.0, 1.0)
    assert w.fleet.heading[0] == pytest.approx(psi_lf + w.waves.yaw[0] - before, abs=1e-12)


def test_bad_sea_state_raises() -> None:
    assert [s.code for s in SEA_STATES] == [0, 1, 2, 3]
    for bad in (4, -1, 1.5, True):
        with pytest.raises(ValueError, match="sea_state"):
            WorldConfig(sea_state=bad)
    with pytest.raises(ValueError, match="sea_state 0"):
        wave_filter(0)
