"""Tests of the target EKF (CV and coordinated-turn models) and the multi-target tracker."""

from __future__ import annotations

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
    """Monte-Carlo NEES of a filter on truths drawn from its own (exact) noise model."""
    dt, n_steps, sigma, accel = 1.0, 120, 10.0, 0.1
    n = 4 if model == "cv" else 5
    x0 = np.array([0.0, 0.0, 4.0, 2.0, 0.01])[:n]
    q = cwna_noise(model, dt, accel, 1e-4)
    nees = np.zeros((n_runs, n_steps))
    for run in range(n_runs):
        ekf = TargetEKF(
            model,
            sigma,
            accel_filter,
            turn_rate_std=1e-4,
            position=x0[:2] + rng.normal(0.0, sigma, 2),
            velocity=x0[2:4] + rng.normal(0.0, 1.0, 2),
            init_velocity_std=1.0,
            init_turn_rate_std=0.01,
        )
        truth = x0.copy()
        if model == "ct":
            truth[4] = x0[4] + rng.normal(0.0, 0.01)
        for k in range(n_steps):
            if model == "cv":
                truth = cv_transition(dt) @ truth
            else:
                truth = ct_transition(truth[None], dt)[0][0]
            truth = truth + rng.multivariate_normal(np.zeros(n), q)
            ekf.predict(dt)
            ekf.update(truth[:2] + rng.normal(0.0, sigma, 2))
            e = ekf.state - truth
            nees[run, k] = e @ np.linalg.solve(ekf.covariance, e)
    anees = nees.mean(axis=0)
    lo, hi = stats.chi2.ppf([0.005, 0.995], n_runs * n) / n_runs
    return np.mean((anees > lo) & (anees < hi)), anees.mean(), n


@pytest.mark.parametrize("model", ["cv", "ct"])
def test_nees_consistency_in_chi_square_band(model: str) -> None:
    """Bar-Shalom's ANEES test: N·ANEES ~ χ²(N·n) at each step; 99 % band holds at ≥ 95 % of steps."""
    frac, mean, n = _nees_band_fraction(model, 40, np.random.default_rng(11), accel_filter=0.1)
    assert frac >= 0.95
    assert abs(mean - n) < 0.15 * n


def test_nees_detects_an_overconfident_filter() -> None:
    """The same check fails for a filter whose process noise is 10x too small (the test has power)."""
    frac, mean, n = _nees_band_fraction("cv", 20, np.random.default_rng(12), accel_filter=0.01)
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
