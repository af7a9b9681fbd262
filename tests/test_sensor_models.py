"""Radar, camera and AIS models against hand-computed detection probabilities, noise, clutter and intervals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sb3_colregs.navigation.channel import ChannelConfig
from sb3_colregs.navigation.sensor_models import (
    AISConfig,
    AISModel,
    CameraModel,
    RadarModel,
    report_interval,
)

Z = 4.0
OWN = np.zeros(2)


def _ring(r: float, n: int, spread: float = 2 * math.pi) -> np.ndarray:
    b = np.linspace(-spread / 2, spread / 2, n, endpoint=False)
    return np.stack((r * np.cos(b), r * np.sin(b)), axis=-1)


@pytest.mark.parametrize(("sea", "cnr"), [(0, 0.0), (3, 5.0)])
def test_radar_detection_probability_is_swerling_one(sea: int, cnr: float) -> None:
    r, n = 4500.0, 4000
    snr_ref = math.log(1e-6) / math.log(0.9) - 1  # P_D(5 km, calm) = 0.9
    pd = 1e-6 ** (1 / (1 + snr_ref / (1 + cnr) * (5000 / r) ** 4))
    radar = RadarModel(sea_state=sea)
    assert radar.detection_probability(np.array([r]))[0] == pytest.approx(pd)
    det = radar.sweep(0.0, OWN, _ring(r, n), np.random.default_rng(0))
    hits = int((det.truth >= 0).sum())
    assert abs(hits / n - pd) < Z * math.sqrt(pd * (1 - pd) / n)
    assert radar.detection_probability(np.array([5001.0, 10.0])).tolist() == [0.0, 0.0]


def test_radar_clutter_is_poisson_with_the_sea_state_rate() -> None:
    radar, rng = RadarModel(sea_state=3), np.random.default_rng(1)
    counts, ranges = [], []
    for k in range(1500):
        det = radar.sweep(2.0 * k, OWN, np.zeros((0, 2)), rng)
        counts.append(len(det))
        ranges += np.hypot(*det.position.T).tolist()
    counts = np.array(counts)
    assert abs(counts.mean() - 5.0) < Z * math.sqrt(5.0 / counts.size)
    assert abs(counts.var() / counts.mean() - 1.0) < 0.15  # Poisson: variance = mean
    assert RadarModel(sea_state=0).sweep(0.0, OWN, np.zeros((0, 2)), rng).truth.size == 0
    # Uniform in range out to 2 km (plus the noise).
    assert 0 < min(ranges) and max(ranges) < 2100 and abs(np.mean(ranges) - 1010) < 40


def test_radar_noise_grows_with_range_and_matches_its_covariance() -> None:
    radar, rng, n, r = RadarModel(sea_state=2), np.random.default_rng(2), 3000, 3000.0
    truth = np.tile([[r, 0.0]], (n, 1))  # due north: range error along north, bearing error along east
    pos = np.concatenate([radar.sweep(2.0 * k, OWN, truth[:100], rng).position for k in range(n // 100)])
    pos = pos[np.hypot(*(pos - truth[0]).T) < 1000]  # detections of the target (no clutter at 3 km)
    sr = (8.0 + 0.002 * r) * 1.25
    sb = r * math.radians(1.0) * 1.25
    err = pos - truth[0]
    tol = Z / math.sqrt(2 * err.shape[0])
    assert err[:, 0].std() == pytest.approx(sr, rel=tol)
    assert err[:, 1].std() == pytest.approx(sb, rel=tol + 0.01)
    det = radar.sweep(1e6, OWN, truth[:1], rng)
    np.testing.assert_allclose(np.sqrt(np.diag(det.cov[0])), [sr, sb], rtol=0.05)


def test_camera_field_of_view_range_and_bearing_accuracy() -> None:
    cam, rng = CameraModel(), np.random.default_rng(3)
    b = np.radians([30.0, 40.0, -30.0, 0.0, 0.0])
    r = np.array([1000.0, 1000.0, 1000.0, 1900.0, 2100.0])
    tgt = np.stack((r * np.cos(b), r * np.sin(b)), axis=-1)
    seen = np.zeros(5)
    n = 400
    for k in range(n):
        det = cam.frame(float(k), OWN, 0.0, tgt, np.full(5, 10.0), rng)
        seen[det.truth] += 1
    assert seen[1] == 0 and seen[4] == 0  # outside ±35° / beyond 2 km
    p = 0.95
    for j in (0, 2, 3):
        assert abs(seen[j] / n - p) < Z * math.sqrt(p * (1 - p) / n)
    # Bearing σ 0.2°, range σ 10 %: the covariance is long along the line of sight.
    det = cam.frame(1e6, OWN, 0.0, tgt[3:4], np.array([10.0]), np.random.default_rng(0))
    while len(det) == 0:
        det = cam.frame(det.time + 1, OWN, 0.0, tgt[3:4], np.array([10.0]), rng)
    # The eigenvalues of the covariance (rotation invariant) are σ_r² along and (r σ_b)² across the line of sight.
    r_meas = np.hypot(*det.position[0])
    np.testing.assert_allclose(np.sqrt(np.linalg.eigvalsh(det.cov[0])), [r_meas * math.radians(0.2), 0.1 * r_meas],
                               rtol=1e-9)


def test_ais_report_intervals_follow_itu_r_m1371() -> None:
    kn = 1852 / 3600
    sog = np.array([0.0, 5 * kn, 5 * kn, 15 * kn, 15 * kn, 25 * kn])
    turning = np.array([False, False, True, False, True, False])
    np.testing.assert_allclose(report_interval(sog, turning), [180, 10, 10 / 3, 6, 2, 2])


def test_ais_reports_arrive_at_interval_and_latency_extrapolated_to_now() -> None:
    kn = 1852 / 3600
    cfg = AISConfig(sigma_position=1e-6, sigma_velocity=1e-6, channel=ChannelConfig(latency=0.2))
    ais, rng = AISModel(cfg), np.random.default_rng(4)
    v = np.array([[5 * kn, 0.0], [0.0, 15 * kn]])
    p0 = np.array([[1000.0, 0.0], [0.0, 1000.0]])
    times: dict[int, list[float]] = {0: [], 1: []}
    for k in range(61):
        t = float(k)
        pos = p0 + v * t
        det = ais.receive(t, pos, v, np.hypot(*v.T), np.zeros(2), np.array([10.0, 20.0]), rng)
        if det is None:
            continue
        # Extrapolated with the reported velocity: equal to the present truth up to the noise.
        np.testing.assert_allclose(det.position, pos[det.truth], atol=1e-3)
        np.testing.assert_allclose(det.length, np.array([10.0, 20.0])[det.truth])
        for j in det.truth.tolist():
            times[j].append(t)
    for j, interval in ((0, 10.0), (1, 6.0)):
        gaps = np.diff(times[j])
        assert np.all(np.abs(gaps - interval) <= 1.0), gaps  # sent every interval, seen at the next whole step


def test_faults_freeze_drift_and_loss() -> None:
    tgt = np.array([[1000.0, 0.0]])
    radar = RadarModel(sea_state=0)
    rng = np.random.default_rng(5)
    first = radar.sweep(0.0, OWN, tgt, rng)
    radar.inject("freeze", time=1.0)
    frozen = radar.sweep(2.0, OWN, tgt + 50, rng)
    np.testing.assert_array_equal(frozen.position, first.position)
    radar.inject("drift", time=4.0, drift=(1.0, -2.0))
    d = radar.sweep(14.0, OWN, tgt, np.random.default_rng(9))
    ref = RadarModel(sea_state=0)
    ref._next = 14.0
    clean = ref.sweep(14.0, OWN, tgt, np.random.default_rng(9))
    np.testing.assert_allclose(d.position - clean.position, [[10.0, -20.0]])
    radar.inject("loss", time=15.0)
    assert radar.sweep(16.0, OWN, tgt, rng) is None
    with pytest.raises(ValueError, match="fault kind"):
        radar.inject("smoke")


def test_ais_keeps_the_newest_report_per_vessel() -> None:
    # Latency 25 s > the 10 s interval: several reports of one vessel arrive together; only the newest is used.
    cfg = AISConfig(sigma_position=1e-6, sigma_velocity=1e-6, channel=ChannelConfig(latency=25.0))
    ais, rng = AISModel(cfg), np.random.default_rng(0)
    v = np.array([[3.0, 0.0]])
    got = None
    for k in range(0, 61, 30):  # steps 30 s apart: three reports are in flight at each
        det = ais.receive(float(k), np.array([[0.0, 0.0]]) + v * k, v, np.array([3.0]), np.zeros(1), np.ones(1), rng)
        got = det if det is not None else got
    assert got is not None and got.truth.tolist() == [0]
    np.testing.assert_allclose(got.position, [[180.0, 0.0]], atol=1e-3)  # extrapolated to now all the same
