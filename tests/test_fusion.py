"""Track fusion: the Kalman update by hand, optimal gated association, M-of-N, NIS health and injected faults."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sb3_colregs.navigation.fusion import FusionConfig, TrackFusion
from sb3_colregs.navigation.sensor_models import AISModel, CameraModel, Detections, RadarModel


def _det(source: str, t: float, pos: list[list[float]], var: float, truth: list[int] | None = None) -> Detections:
    p = np.asarray(pos, dtype=float).reshape(-1, 2)
    k = p.shape[0]
    cov = np.tile(np.eye(2) * var, (k, 1, 1))
    return Detections(source, t, p, cov, np.asarray(truth if truth is not None else range(k), dtype=np.intp),
                      np.full(k, np.nan))


def test_kalman_update_matches_the_hand_computation() -> None:
    f = TrackFusion(FusionConfig(accel_std=0.1, init_speed_std=5.0, heartbeat=()))
    f.step(0.0, [_det("s", 0.0, [[100.0, 0.0]], 100.0)])
    f.step(1.0, [_det("s", 1.0, [[110.0, 0.0]], 100.0)])
    q = 0.01
    p00 = 100 + 25 + q / 3  # P_pos + dt² P_vel + q dt³/3
    p02 = 25 + q / 2  # dt P_vel + q dt²/2
    s = p00 + 100
    assert f.x[0, 0] == pytest.approx(100 + p00 / s * 10)
    assert f.x[0, 2] == pytest.approx(p02 / s * 10)
    assert f.x[0, 1] == pytest.approx(0.0) and f.x[0, 3] == pytest.approx(0.0)
    assert f.P[0, 0, 0] == pytest.approx(p00 - p00**2 / s)


def test_association_is_the_optimal_assignment_not_the_greedy_one() -> None:
    f = TrackFusion(FusionConfig(heartbeat=(), accel_std=1e-6, init_speed_std=1e-3))
    # Two precise tracks (σ 1 m) 10 m apart: distinct vessels, not merged.
    f.step(0.0, [_det("s", 0.0, [[0.0, 0.0], [0.0, 10.0]], 1.0, truth=[1, 2])])
    # Greedy (track A first) would give A the nearest detection d1 at 6 m and leave B the far d2 (19 m):
    # 36 + 361 = 397 against 81 + 16 = 97 for A–d2, B–d1.
    f.step(1.0, [_det("s", 1.0, [[0.0, 6.0], [0.0, -9.0]], 100.0, truth=[10, 20])])
    assert f.truth.tolist() == [20, 10]
    assert len(f) == 2  # both assigned, nothing started


def test_duplicate_tracks_of_one_vessel_are_merged() -> None:
    f = TrackFusion(FusionConfig(heartbeat=(), confirm_m=1, confirm_n=1, accel_std=1e-3, init_speed_std=1.0))
    # Far apart (1 km, χ² ≫ 13.3): two vessels, two tracks.
    f.step(0.0, [_det("a", 0.0, [[0.0, 0.0]], 400.0, truth=[5]), _det("b", 0.0, [[1000.0, 0.0]], 1.0, truth=[6])])
    assert len(f) == 2  # 1 km apart: two vessels
    f.reset()
    f.step(0.0, [_det("a", 0.0, [[0.0, 0.0]], 400.0, truth=[5])])
    f.step(0.0, [_det("b", 0.0, [[30.0, 0.0]], 100.0, truth=[5])])  # inside a's gate: assigned, no new track
    assert len(f) == 1
    g = TrackFusion(FusionConfig(heartbeat=(), confirm_m=1, confirm_n=1, gate=0.5, exclusion_nis=0.5,
                                 accel_std=1e-3, init_speed_std=1.0))
    g.step(0.0, [_det("a", 0.0, [[0.0, 0.0]], 400.0, truth=[5])])
    # A tight association gate (χ²₂(0.5) = 1.39 < 900 / 500) and no exclusion let "b" start a second track; the
    # merge (χ²(4) of the state difference 1.8 < 13.3) removes it.
    g.step(0.0, [_det("b", 0.0, [[30.0, 0.0]], 100.0, truth=[5])])
    # The confirmed track stays and takes both estimates: σ² = 1 / (1/400 + 1/100) = 80, x = (30/100)·80 = 24.
    assert len(g) == 1 and g.ids.tolist() == [0] and g.sigma()[0] == pytest.approx(math.sqrt(80.0))
    assert g.x[0, 0] == pytest.approx(24.0)


def test_gate_rejects_far_detections_and_starts_new_tracks() -> None:
    f = TrackFusion(FusionConfig(heartbeat=(), accel_std=1e-6, init_speed_std=1e-3))
    f.step(0.0, [_det("s", 0.0, [[0.0, 0.0]], 1.0)])
    # χ²₂(0.999) = 13.8: d² = 100 / (1 + 1) = 50 is outside.
    f.step(1.0, [_det("s", 1.0, [[10.0, 0.0]], 1.0, truth=[7])])
    assert len(f) == 2 and f.truth.tolist() == [0, 7]


def test_m_of_n_confirmation_and_deletion() -> None:
    f = TrackFusion(FusionConfig(heartbeat=(), confirm_m=3, confirm_n=5, accel_std=1e-3, init_speed_std=0.1))
    # Target a is seen in scans 0, 2, 4 (3 of 5: confirmed at scan 4); target b in scans 0, 3 only (dropped).
    seen = {0: [0, 1], 1: [], 2: [0], 3: [1], 4: [0], 5: []}
    where = {0: [0.0, 0.0], 1: [500.0, 0.0]}
    status = []
    for scan, who in seen.items():
        f.step(float(scan), [_det("s", float(scan), [where[j] for j in who], 25.0, truth=who)] if who else [])
        status.append((sorted(f.truth[f.confirmed].tolist()), sorted(f.truth.tolist())))
    assert [c for c, _ in status] == [[], [], [], [], [0], [0]]
    assert status[4][1] == [0]  # b had 5 scans and 2 hits: dropped
    assert status[3][1] == [0, 1]


def test_confirmed_track_deleted_after_silence_and_confidence_decays() -> None:
    cfg = FusionConfig(heartbeat=(), confirm_m=1, confirm_n=1, delete_after=10.0, confidence_time=10.0)
    f = TrackFusion(cfg)
    f.step(0.0, [_det("s", 0.0, [[0.0, 0.0]], 25.0)])
    assert f.confirmed.tolist() == [True]
    f.step(5.0, [])
    c = f.confidence()[0]
    sigma = f.sigma()[0]
    assert c == pytest.approx(math.exp(-0.5) * min(1.0, 25.0 / sigma))
    f.step(10.0, [])
    assert len(f) == 1
    f.step(10.5, [])
    assert len(f) == 0


def _scene(t: float) -> tuple[np.ndarray, np.ndarray]:
    """One target 1.5 km north-east moving east at 4 m/s, seen from the origin looking north-east."""
    v = np.array([[0.0, 4.0]])
    return np.array([[1000.0, 800.0]]) + v * t, v


def _run(t_end: float, fault: tuple[str, str, dict] | None = None, seed: int = 0) -> tuple[TrackFusion, float]:
    radar, camera, ais = RadarModel(), CameraModel(), AISModel()
    f, rng = TrackFusion(), np.random.default_rng(seed)
    err = 0.0
    for k in range(int(t_end) + 1):
        t = float(k)
        if fault is not None and t == 30.0:
            {"radar": radar, "camera": camera, "ais": ais}[fault[0]].inject(fault[1], time=t, **fault[2])
        pos, v = _scene(t)
        dets = [radar.sweep(t, np.zeros(2), pos, rng), camera.frame(t, np.zeros(2), math.atan2(800, 1000), pos,
                                                                     np.array([12.0]), rng),
                ais.receive(t, pos, v, np.hypot(*v.T), np.zeros(1), np.array([12.0]), rng)]
        f.step(t, [d for d in dets if d is not None])
        tr = f.tracks()
        if t >= t_end - 20 and len(tr):
            err = max(err, float(np.hypot(*(tr.position[tr.truth == 0] - pos).T).max(initial=0.0)))
    return f, err


def test_consistent_sources_are_healthy_and_the_track_accurate() -> None:
    f, err = _run(120.0)
    h = f.healths
    assert set(h) == {"radar", "camera", "ais"} and min(h.values()) == 1.0
    # The mean NIS of a consistent source is 2 (χ²₂); the running mean (memory 0.1, ~10 samples) stays near it.
    assert all(0.5 < s.mean_nis < 4.0 for s in f.sources.values())
    tr = f.tracks()
    assert len(tr) == 1 and tr.truth.tolist() == [0] and tr.length[0] == pytest.approx(12.0)
    assert err < 10.0


def test_drifting_radar_is_detected_and_down_weighted() -> None:
    f, err = _run(150.0, ("radar", "drift", {"drift": (2.0, 0.0)}))
    h = f.healths
    assert h["radar"] < 0.3, h  # 240 m of bias by the end, against σ ≈ 12 m
    assert h["ais"] > 0.7 and h["camera"] > 0.7, h
    assert err < 15.0  # the track follows the healthy sources


def test_frozen_camera_and_lost_radar_get_zero_health_and_recover() -> None:
    f, _ = _run(40.0, ("camera", "freeze", {}))
    assert f.health("camera") == 0.0 and f.health("radar") == 1.0
    f, _ = _run(40.0, ("radar", "loss", {}))
    assert f.health("radar") == 0.0 and f.health("camera") == 1.0  # silent for 10 s > 3 periods of 2 s


def test_sea_clutter_starts_no_confirmed_track() -> None:
    radar, f, rng = RadarModel(sea_state=3), TrackFusion(), np.random.default_rng(7)
    n_tentative = 0
    for k in range(200):
        f.step(float(k), [d for d in [radar.sweep(float(k), np.zeros(2), np.zeros((0, 2)), rng)] if d is not None])
        n_tentative = max(n_tentative, len(f))
        assert not f.confirmed.any()
    assert n_tentative > 0  # the clutter was there and was rejected by M-of-N


@settings(max_examples=40, derandomize=True, deadline=None)
@given(st.floats(-500, 500), st.floats(-500, 500), st.floats(1.0, 1e4), st.floats(1.0, 1e4), st.floats(-0.99, 0.99))
def test_closed_form_mahalanobis_equals_a_linear_solve(y0: float, y1: float, a: float, d: float, rho: float) -> None:
    from sb3_colregs.navigation.fusion import _mahalanobis

    b = rho * math.sqrt(a * d)
    s = np.array([[a, b], [b, d]])
    y = np.array([y0, y1])
    assert _mahalanobis(y[None], s[None])[0] == pytest.approx(float(y @ np.linalg.solve(s, y)), rel=1e-9, abs=1e-12)


@settings(max_examples=30, derandomize=True, deadline=None)
@given(st.floats(0.01, 0.6), st.floats(1.0, 20.0))
def test_gilbert_elliott_transitions_give_the_configured_rate_and_burst(loss: float, burst: float) -> None:
    from sb3_colregs.navigation.channel import ChannelConfig

    p_max = 1.0 / burst * loss / (1 - loss)
    if p_max > 1:
        return
    p, r = ChannelConfig(loss=loss, loss_model="gilbert_elliott", burst_length=burst).transitions
    # Stationary distribution of the two-state chain by an eigenvector solve (independent of the closed form).
    t = np.array([[1 - p, p], [r, 1 - r]])
    w, v = np.linalg.eig(t.T)
    pi = np.real(v[:, np.argmin(np.abs(w - 1))])
    pi /= pi.sum()
    assert pi[1] == pytest.approx(loss, rel=1e-9) and 1 / r == pytest.approx(burst)
