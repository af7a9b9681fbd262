"""Tests of the target EKF (CV and coordinated-turn models), the multi-target tracker and the
predicted-target planner costs."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import linalg, stats

from sb3_colregs.planning.ekf import (
    MultiTargetTracker,
    TargetEKF,
    ct_transition,
    cv_transition,
    cwna_noise,
    radar_measurement_covariance,
)
from sb3_colregs.planning.obstacle_costs import (
    GridGeometry,
    ObstacleCostLayer,
    obstacle_multipliers,
    predicted_obstacle_costs,
)
from sb3_colregs.world.chart import Chart


def _straight_truth(n_steps: int, dt: float, p0: np.ndarray, v: np.ndarray) -> np.ndarray:
    t = dt * np.arange(1, n_steps + 1)
    return p0[None] + t[:, None] * v[None]


def _turn_truth(n_steps: int, dt: float, speed: float, omega: float) -> np.ndarray:
    """Closed-form circle: start at the origin heading north, turning at ω (> 0 = starboard)."""
    t = dt * np.arange(1, n_steps + 1)
    radius = speed / omega
    return np.stack([radius * np.sin(omega * t), radius * (1.0 - np.cos(omega * t))], axis=1)


def _run_filter(ekf: TargetEKF, fixes: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    est = np.empty((fixes.shape[0], ekf.state.size))
    for k, z in enumerate(fixes):
        ekf.predict(dt)
        ekf.update(z)
        est[k] = ekf.state
    return est, ekf.covariance


def test_cv_straight_track_rmse_below_sigma_and_velocity_converges() -> None:
    rng = np.random.default_rng(1)
    sigma, dt, n = 25.0, 1.0, 600
    v_true = np.array([3.0, 4.0])
    truth = _straight_truth(n, dt, np.array([1000.0, -500.0]), v_true)
    errors, vel_err = [], []
    for _ in range(10):
        fixes = truth + rng.normal(0.0, sigma, truth.shape)
        ekf = TargetEKF("cv", meas_std=sigma, accel_std=0.02, position=fixes[0] - dt * v_true)
        est, _ = _run_filter(ekf, fixes, dt)
        errors.append(est[300:, :2] - truth[300:])
        vel_err.append(est[-1, 2:4] - v_true)
    rmse = np.sqrt(np.mean(np.sum(np.concatenate(errors) ** 2, axis=1) / 2.0))
    # After convergence the filter averages many fixes: per-axis RMSE below 0.3 of the fix σ.
    assert rmse < 0.3 * sigma
    assert np.sqrt(np.mean(np.square(vel_err))) < 0.3


def test_cv_steady_state_covariance_matches_riccati() -> None:
    """The converged posterior P equals the discrete algebraic Riccati solution (scipy oracle)."""
    sigma, q_std, dt = 25.0, 0.05, 1.0
    ekf = TargetEKF("cv", meas_std=sigma, accel_std=q_std, position=[0.0, 0.0])
    for _ in range(2000):
        ekf.predict(dt)
        ekf.update([0.0, 0.0])
    f, q = cv_transition(dt), cwna_noise("cv", dt, q_std)
    h = np.hstack([np.eye(2), np.zeros((2, 2))])
    r = np.eye(2) * sigma**2
    prior = linalg.solve_discrete_are(f.T, h.T, q, r)
    gain = prior @ h.T @ np.linalg.inv(h @ prior @ h.T + r)
    posterior = prior - gain @ h @ prior
    np.testing.assert_allclose(ekf.covariance, posterior, rtol=1e-6)


def test_cwna_prediction_composes_exactly() -> None:
    """CWNA is exact for any dt: predict(a) then predict(b) equals predict(a + b)."""
    a = TargetEKF("cv", 10.0, 0.3, position=[5.0, 7.0], velocity=[1.0, -2.0])
    b = TargetEKF("cv", 10.0, 0.3, position=[5.0, 7.0], velocity=[1.0, -2.0])
    a.predict(2.0)
    a.predict(5.0)
    b.predict(7.0)
    np.testing.assert_allclose(a.state, b.state, rtol=1e-12)
    np.testing.assert_allclose(a.covariance, b.covariance, rtol=1e-12)


def test_ct_transition_is_exact_circle_and_jacobian_matches_finite_differences() -> None:
    speed, omega, dt = 5.0, 0.02, 10.0
    x = np.array([[0.0, 0.0, speed, 0.0, omega]])
    x1, _ = ct_transition(x, dt)
    np.testing.assert_allclose(x1[0, :2], _turn_truth(1, dt, speed, omega)[0], rtol=1e-12)
    np.testing.assert_allclose(x1[0, 2:4], speed * np.array([np.cos(omega * dt), np.sin(omega * dt)]))
    for state in (x[0], np.array([10.0, -3.0, 4.0, 3.0, 1e-6]), np.array([0.0, 0.0, -2.0, 6.0, 0.0])):
        numeric = np.zeros((5, 5))
        for i in range(5):
            d = np.zeros(5)
            d[i] = 1e-6
            numeric[:, i] = (ct_transition((state + d)[None], dt)[0] - ct_transition((state - d)[None], dt)[0])[
                0
            ] / 2e-6
        np.testing.assert_allclose(ct_transition(state[None], dt)[1][0], numeric, atol=1e-6)
    # ω = 0 reduces to the CV transition.
    x0 = np.array([[1.0, 2.0, 3.0, -4.0, 0.0]])
    np.testing.assert_allclose(ct_transition(x0, dt)[0][0, :4], cv_transition(dt) @ x0[0, :4])


def test_ct_follows_turning_target_where_cv_lags() -> None:
    rng = np.random.default_rng(7)
    sigma, dt, n, speed, omega = 8.0, 1.0, 400, 6.0, np.deg2rad(1.5)
    truth = _turn_truth(n, dt, speed, omega)
    err = {"cv": [], "ct": []}
    pred_err = {"cv": [], "ct": []}
    horizon = 60.0
    future = _turn_truth(n + 60, dt, speed, omega)[n + 59]
    for _ in range(5):
        fixes = truth + rng.normal(0.0, sigma, truth.shape)
        for model in ("cv", "ct"):
            ekf = TargetEKF(model, sigma, 0.05, turn_rate_std=1e-4, position=[0.0, 0.0], velocity=[speed, 0.0])
            est, _ = _run_filter(ekf, fixes, dt)
            err[model].append(est[200:, :2] - truth[200:])
            pred_err[model].append(np.linalg.norm(ekf.predict_positions(horizon, dt)[-1] - future))
    rmse = {m: np.sqrt(np.mean(np.sum(np.concatenate(e) ** 2, axis=1) / 2.0)) for m, e in err.items()}
    assert rmse["ct"] < sigma  # bounded: below the fix σ
    assert rmse["ct"] < 0.7 * rmse["cv"]
    # One minute ahead the CV prediction runs off the circle tangentially; CT stays on it.
    assert np.mean(pred_err["ct"]) < 0.25 * np.mean(pred_err["cv"])


def _nees_band_fraction(model: str, n_runs: int, rng: np.random.Generator, accel_filter: float) -> tuple:
    """Monte-Carlo NEES of filters on truths drawn from their own (exact) noise model.

    The runs are the tracks of one :class:`MultiTargetTracker` (vectorised). Each initial truth is drawn
    so that ``truth − x̂₀ ~ N(0, P₀)``: the first fix, the given velocity and ω̂₀ = 0 all carry exactly
    the prior noise the filter assumes.
    """
    dt, n_steps, sigma, accel, vel_std, omega_std = 1.0, 150, 10.0, 0.1, 1.0, 0.01
    n = 4 if model == "cv" else 5
    truth = np.tile(np.array([0.0, 0.0, 4.0, 2.0, 0.0])[:n], (n_runs, 1))
    if model == "ct":
        truth[:, 4] = rng.normal(0.0, omega_std, n_runs)
    tracker = MultiTargetTracker(
        model, sigma, accel_filter, turn_rate_std=1e-4, init_velocity_std=vel_std, init_turn_rate_std=omega_std
    )
    ids = list(range(n_runs))
    tracker.update(
        ids,
        truth[:, :2] + rng.normal(0.0, sigma, (n_runs, 2)),
        velocity=truth[:, 2:4] + rng.normal(0.0, vel_std, (n_runs, 2)),
    )
    q = cwna_noise(model, dt, accel, 1e-4)
    nees = np.zeros((n_runs, n_steps))
    for k in range(n_steps):
        truth = truth @ cv_transition(dt).T if model == "cv" else ct_transition(truth, dt)[0]
        truth = truth + rng.multivariate_normal(np.zeros(n), q, n_runs)
        tracker.predict(dt)
        tracker.update(ids, truth[:, :2] + rng.normal(0.0, sigma, (n_runs, 2)))
        e = tracker.states - truth
        nees[:, k] = np.einsum("mi,mi->m", e, np.linalg.solve(tracker.covariances, e[..., None])[..., 0])
    anees = nees.mean(axis=0)
    lo, hi = stats.chi2.ppf([0.005, 0.995], n_runs * n) / n_runs
    return np.mean((anees > lo) & (anees < hi)), anees.mean(), n


@pytest.mark.parametrize("model", ["cv", "ct"])
def test_nees_consistency_in_chi_square_band(model: str) -> None:
    """Bar-Shalom's ANEES test: N·ANEES ~ χ²(N·n) at each step; 99 % band holds at ≥ 95 % of steps."""
    frac, mean, n = _nees_band_fraction(model, 100, np.random.default_rng(11), accel_filter=0.1)
    assert frac >= 0.95
    assert abs(mean - n) < 0.1 * n


def test_nees_detects_an_overconfident_filter() -> None:
    """The same check fails for a filter whose process noise is 10x too small (the test has power)."""
    frac, mean, n = _nees_band_fraction("cv", 100, np.random.default_rng(12), accel_filter=0.01)
    assert frac < 0.5 and mean > 2 * n


def test_radar_covariance_hand_values() -> None:
    r, sr, sb = 2000.0, 25.0, np.deg2rad(1.0)
    np.testing.assert_allclose(radar_measurement_covariance(r, 0.0, sr, sb), np.diag([sr**2, (r * sb) ** 2]))
    np.testing.assert_allclose(
        radar_measurement_covariance(r, np.pi / 2, sr, sb), np.diag([(r * sb) ** 2, sr**2]), atol=1e-9
    )
    # 45°: eigenvalues are still σ_r² and (r σ_b)², eigenvector of σ_r² along the line of sight.
    cov = radar_measurement_covariance(r, np.pi / 4, sr, sb)
    np.testing.assert_allclose(cov @ np.array([1.0, 1.0]), sr**2 * np.array([1.0, 1.0]))


def test_update_with_own_covariance_and_nis() -> None:
    ekf = TargetEKF("cv", 10.0, 0.1, position=[0.0, 0.0])
    p0 = ekf.covariance[:2, :2]
    r = np.diag([4.0, 9.0])
    nis = ekf.update([3.0, -6.0], r)
    s = p0 + r
    assert nis == pytest.approx(np.array([3.0, -6.0]) @ np.linalg.solve(s, [3.0, -6.0]))
    # Scalar Kalman gain per axis (P diagonal): x = p/(p + r)·z.
    np.testing.assert_allclose(ekf.state[:2], [100 / 104 * 3.0, 100 / 109 * -6.0])


def test_tracker_matches_individual_filters_and_drops_stale_tracks() -> None:
    rng = np.random.default_rng(3)
    tracker = MultiTargetTracker("ct", 15.0, 0.05, turn_rate_std=1e-4, max_coast_s=10.0)
    singles = {tid: TargetEKF("ct", 15.0, 0.05, turn_rate_std=1e-4) for tid in (4, 9, 2)}
    for step in range(30):
        ids = [4, 9] if step < 5 else [4, 9, 2]
        z = rng.normal(0.0, 100.0, (len(ids), 2))
        if step > 0:
            tracker.predict(1.0)
        for tid, zi in zip(ids, z):
            if singles[tid].initialized and step > 0:
                singles[tid].predict(1.0)
            singles[tid].update(zi)
        tracker.update(ids, z)
    for tid, ekf in singles.items():
        np.testing.assert_allclose(tracker.state(tid), ekf.state, rtol=1e-10, atol=1e-9)
        np.testing.assert_allclose(tracker.covariance(tid), ekf.covariance, rtol=1e-10, atol=1e-9)
    ids, pos, cov = tracker.predict_positions(30.0, 2.0)
    assert ids == [4, 9, 2] and pos.shape == (3, 15, 2) and cov.shape == (3, 15, 2, 2)
    np.testing.assert_allclose(pos[1], singles[9].predict_positions(30.0, 2.0), rtol=1e-10)
    for _ in range(11):
        tracker.predict(1.0)
    assert len(tracker) == 0


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"model": "imm"}, "model"),
        ({"meas_std": 0.0}, "meas_std"),
        ({"accel_std": -1.0}, "accel_std"),
        ({"init_velocity_std": float("nan")}, "init_velocity_std"),
        ({"position": [1.0, 2.0, 3.0]}, "position"),
    ],
)
def test_invalid_configuration_raises(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        TargetEKF(**kwargs)


def test_invalid_use_raises() -> None:
    ekf = TargetEKF("cv")
    with pytest.raises(RuntimeError):
        ekf.predict(1.0)
    ekf.update([0.0, 0.0])
    with pytest.raises(ValueError, match="dt"):
        ekf.predict(0.0)
    with pytest.raises(ValueError, match="z"):
        ekf.update([np.nan, 0.0])
    with pytest.raises(ValueError, match="positive definite"):
        ekf.update([0.0, 0.0], np.diag([1.0, -1.0]))
    with pytest.raises(ValueError, match="horizon_s"):
        ekf.predict_positions(0.5, 1.0)
    with pytest.raises(ValueError, match="distinct"):
        MultiTargetTracker().update([1, 1], np.zeros((2, 2)))


# ---------------------------------------------------------------- predicted targets → planner costs


def test_disk_cells_hand_value_and_chart_geometry() -> None:
    geo = GridGeometry(0.0, 0.0, 10.0, (10, 10))
    cells, mult = obstacle_multipliers(geo, np.array([[[55.0, 55.0]]]), 10.0, 3.0, dt=1.0, decay_s=np.inf)
    assert {tuple(c) for c in cells} == {(5, 5), (4, 5), (6, 5), (5, 4), (5, 6)}  # diagonals at 14.1 m
    np.testing.assert_allclose(mult, 3.0)
    # A radius below half a cell still marks the cell containing the point.
    cells, _ = obstacle_multipliers(geo, np.array([[[51.0, 59.0]]]), 1.0, 3.0, dt=1.0)
    np.testing.assert_array_equal(cells, [[5, 5]])
    chart = Chart([], area=(100.0, 600.0, -200.0, 300.0), resolution=25.0)
    g = GridGeometry.of(chart)
    assert (g.n_min, g.e_min, g.resolution, g.shape) == (100.0, -200.0, 25.0, chart.shape)


def test_obstacle_costs_match_brute_force_oracle_and_restore() -> None:
    rng = np.random.default_rng(5)
    geo = GridGeometry(-100.0, 50.0, 20.0, (30, 40))
    base = rng.uniform(1.0, 3.0, geo.shape)
    base[10:12, 5:30] = np.inf
    pred = rng.uniform([-100.0, 50.0], [500.0, 850.0], (3, 6, 2))
    radius, factor, dt, tau = 45.0, 8.0, 10.0, 30.0
    cells, costs = predicted_obstacle_costs(geo, pred, radius, factor, base, dt, tau)
    # Oracle: every cell, every sample, by definition.
    rr, cc = np.meshgrid(np.arange(30), np.arange(40), indexing="ij")
    centres = np.stack([-100.0 + (rr + 0.5) * 20.0, 50.0 + (cc + 0.5) * 20.0], -1)
    expected = np.ones(geo.shape)
    for k in range(6):
        m = 1.0 + (factor - 1.0) * math.exp(-(k + 1) * dt / tau)
        for p in pred[:, k]:
            hit = np.hypot(*(centres - p).transpose(2, 0, 1)) <= radius
            hit[int((p[0] + 100.0) // 20.0), int((p[1] - 50.0) // 20.0)] = True
            expected[hit] = np.maximum(expected[hit], m)
    grid = base.copy()
    grid[cells[:, 0], cells[:, 1]] = costs
    np.testing.assert_allclose(grid, base * expected)
    assert np.all(np.isinf(grid[10:12, 5:30]))
    # The layer restores stale cells: applying its updates in turn equals the fresh result.
    layer = ObstacleCostLayer(geo, base, radius, factor, dt, tau)
    grid = base.copy()
    for shift in (0.0, 200.0, 400.0):
        moved = pred + np.array([shift, 0.0])
        c, v = layer.update(moved)
        grid[c[:, 0], c[:, 1]] = v
        fresh_c, fresh_v = predicted_obstacle_costs(geo, moved, radius, factor, base, dt, tau)
        want = base.copy()
        want[fresh_c[:, 0], fresh_c[:, 1]] = fresh_v
        np.testing.assert_array_equal(grid, want)
    c, v = layer.clear()
    grid[c[:, 0], c[:, 1]] = v
    np.testing.assert_array_equal(grid, base)


def test_obstacle_cost_validation() -> None:
    geo = GridGeometry(0.0, 0.0, 10.0, (5, 5))
    with pytest.raises(ValueError, match="factor"):
        obstacle_multipliers(geo, np.zeros((1, 1, 2)), 10.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="predicted_positions"):
        obstacle_multipliers(geo, np.zeros((1, 2)), 10.0, 2.0, 1.0)
    with pytest.raises(ValueError, match="base_costs"):
        predicted_obstacle_costs(geo, np.zeros((1, 1, 2)), 10.0, 2.0, np.zeros((5, 5)), 1.0)
    with pytest.raises(ValueError, match="radius_m"):
        ObstacleCostLayer(geo, np.ones((5, 5)), -1.0, 2.0, 1.0)
