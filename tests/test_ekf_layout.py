"""The EKF's batched updates fill S⁻¹ and I − KH in place: bit for bit the stacked/concatenated originals.

numpy's ``matmul`` may pick its kernel (BLAS or its own loop) from the operands' strides, and the kernels round
differently, so the in-place construction keeps the values and the C-contiguous layout. The oracle is the
previous implementation, kept here verbatim (``np.stack`` / ``np.concatenate`` / ``np.sum`` / a fresh ``cv_transition``
per call).
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from sb3_colregs.planning.ekf import MultiTargetTracker, batch_predict, batch_update, cv_transition, cwna_noise

_EYE = {n: np.eye(n) for n in (4, 5)}


def _batch_update_reference(x, p, z, r):
    n = x.shape[1]
    y = z - x[:, :2]
    s = p[:, :2, :2] + r
    det = s[:, 0, 0] * s[:, 1, 1] - s[:, 0, 1] * s[:, 1, 0]
    s_inv = np.stack([s[:, 1, 1], -s[:, 0, 1], -s[:, 1, 0], s[:, 0, 0]], axis=1).reshape(-1, 2, 2)
    s_inv /= det[:, None, None]
    k = p[:, :, :2] @ s_inv
    x_new = x + (k @ y[:, :, None])[:, :, 0]
    i_kh = np.concatenate([_EYE[n][:, :2] - k, np.broadcast_to(_EYE[n][:, 2:], (x.shape[0], n, n - 2))], axis=2)
    p_new = i_kh @ p @ i_kh.transpose(0, 2, 1) + k @ r @ k.transpose(0, 2, 1)
    p_new = 0.5 * (p_new + p_new.transpose(0, 2, 1))
    sy = (s_inv @ y[:, :, None])[:, :, 0]
    return x_new, p_new, np.sum(y * sy, axis=1)


def _spd(rng: np.random.Generator, m: int, n: int, scale: float) -> np.ndarray:
    a = rng.normal(0.0, scale, (m, n, n))
    return a @ a.transpose(0, 2, 1) + np.eye(n) * scale


@settings(max_examples=80, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), m=st.integers(1, 9), n=st.sampled_from([4, 5]),
       shared_r=st.booleans())
def test_batch_update_equals_the_stacked_reference(seed, m, n, shared_r):
    rng = np.random.default_rng(seed)
    x = rng.normal(0.0, 1000.0, (m, n))
    p = _spd(rng, m, n, float(rng.uniform(0.1, 100.0)))
    z = x[:, :2] + rng.normal(0.0, 30.0, (m, 2))
    # The tracker's default R is a broadcast (stride-0) view; AIS fixes bring their own contiguous R.
    r = np.broadcast_to(np.eye(2) * 64.0, (m, 2, 2)) if shared_r else _spd(rng, m, 2, 8.0)
    for got, want in zip(batch_update(x, p, z, r), _batch_update_reference(x, p, z, r)):
        assert got.shape == want.shape and got.tobytes() == want.tobytes()


def test_tracker_over_a_long_coast_equals_the_reference_filter():
    rng = np.random.default_rng(7)
    tracker = MultiTargetTracker("cv", meas_std=8.0)
    truth = rng.uniform(-3000.0, 3000.0, (4, 2))
    vel = rng.uniform(-6.0, 6.0, (4, 2))
    x = p = None
    q = cwna_noise("cv", 2.0, tracker.accel_std)
    r = np.broadcast_to(np.eye(2) * 64.0, (4, 2, 2))
    for sweep in range(300):
        truth = truth + 2.0 * vel
        z = truth + rng.normal(0.0, 8.0, truth.shape)
        if sweep:
            tracker.predict(2.0)
            f = cv_transition(2.0)
            x = x @ f.T
            pp = f @ p @ np.swapaxes(f, -1, -2) + q
            p = 0.5 * (pp + np.swapaxes(pp, -1, -2))
            tracker.update([0, 1, 2, 3], z, velocity=vel)
            x, p, _ = _batch_update_reference(x, p, z, r)
        else:
            tracker.update([0, 1, 2, 3], z, velocity=vel)
            x = np.concatenate([z, vel], axis=1)
            p = np.zeros((4, 4, 4))
            p[:, :2, :2] = r
            p[:, 2, 2] = p[:, 3, 3] = tracker.init_velocity_std**2
    assert tracker.states.tobytes() == x.tobytes()
    assert tracker.covariances.tobytes() == p.tobytes()
    # And batch_predict itself against the fresh transition matrix of each call.
    got = batch_predict("cv", x, p, 2.0, q)
    f = cv_transition(2.0)
    pp = f @ p @ np.swapaxes(f, -1, -2) + q
    assert got[0].tobytes() == (x @ f.T).tobytes()
    assert got[1].tobytes() == (0.5 * (pp + np.swapaxes(pp, -1, -2))).tobytes()
