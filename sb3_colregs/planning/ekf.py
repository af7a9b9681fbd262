"""Extended Kalman filter tracking and short-term prediction of target vessels (paper enhancement 3).

Two motion models, state in NED metres / seconds (``docs/design.md``):

* ``"cv"`` -- constant velocity, ``x = [n, e, v_n, v_e]``.
* ``"ct"`` -- coordinated (constant-rate) turn with the turn rate as a state,
  ``x = [n, e, v_n, v_e, ω]``; ω > 0 turns to starboard (clockwise seen from above, like ψ).
  With ``χ' = ω`` and ``(n', e') = U (cos χ, sin χ)`` the velocity rotates,
  ``v(t) = R(ω t) v(0)``, and the position follows in closed form (Bar-Shalom, Li & Kirubarajan,
  *Estimation with Applications to Tracking and Navigation*, 2001, §11.7).

Process noise is continuous white-noise acceleration (CWNA, Bar-Shalom et al. §6.2.2): on each
axis ``Q = q [[dt³/3, dt²/2], [dt²/2, dt]]`` with spectral density ``q = accel_std²`` (m²/s³),
i.e. the velocity random-walks with std ``accel_std·√t``. CWNA is exact for any ``dt`` under the CV
model (``predict(a); predict(b)`` equals ``predict(a + b)``), which matters because AIS reports
arrive at irregular intervals. The CT model adds a turn-rate random walk of density
``turn_rate_std²`` (rad²/s³) and reuses the CWNA block for position/velocity (first order in ω·dt).

Measurements are position fixes (north, east). Typical σ (``docs/reference/vessels.md``): radar tracked
range σ ≈ 25 m and bearing 1° (IMO MSC.192(79)); NTNU simulator radar σ_range 8 m, σ_bearing 1°;
AIS position σ ≈ 5 m. :func:`radar_measurement_covariance` turns a range/bearing σ into the
Cartesian covariance for :meth:`TargetEKF.update`.

The batched functions below work on ``(M, n)`` states and ``(M, n, n)`` covariances so that
:class:`MultiTargetTracker` predicts and updates all targets with one set of numpy calls.
Predicted positions become D* Lite cost updates with
:func:`sb3_colregs.planning.obstacle_costs.predicted_obstacle_costs`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from sb3_colregs.units import check_positive

MODELS = ("cv", "ct")
_STATE_DIM = {"cv": 4, "ct": 5}
# Below this |ω·dt| the closed-form CT terms are replaced by their Taylor series (no 0/0).
_SMALL_TURN = 1e-3
# Flat (row-major) indices of the non-zero CT Jacobian entries, in the order ct_transition fills them.
_CT_JAC_ENTRIES = np.array([0, 2, 3, 4, 6, 7, 8, 9, 12, 13, 14, 17, 18, 19, 24])
_EYE = {n: np.eye(n) for n in (4, 5)}


def _check_nonnegative(name: str, value: float) -> float:
    value = float(value)
    if not np.isfinite(value) or value < 0.0:
        raise ValueError(f"{name} must be a finite number >= 0, got {value}")
    return value


def _check_model(model: str) -> str:
    if model not in MODELS:
        raise ValueError(f"model must be one of {MODELS}, got {model!r}")
    return model


def radar_measurement_covariance(
    range_m: float, bearing: float, range_std: float, bearing_std: float
) -> np.ndarray:
    """Cartesian (north, east) covariance of a radar fix from its polar noise (first-order).

    :param range_m: range from own ship to the target (m).
    :param bearing: true bearing of the target from own ship (rad, clockwise from north).
    :param range_std: range σ (m), e.g. 25 m (IMO) or 8 m (NTNU).
    :param bearing_std: bearing σ (rad), e.g. 1° = 0.01745 rad.
    :return: (2, 2) covariance ``J diag(σ_r², σ_θ²) Jᵀ`` with ``J = ∂(n, e)/∂(r, θ)``.
    """
    _check_nonnegative("range_m", range_m)
    check_positive("range_std", range_std)
    check_positive("bearing_std", bearing_std)
    c, s = np.cos(bearing), np.sin(bearing)
    jac = np.array([[c, -range_m * s], [s, range_m * c]])
    return jac @ np.diag([range_std**2, bearing_std**2]) @ jac.T


def cwna_noise(model: str, dt: float, accel_std: float, turn_rate_std: float = 0.0) -> np.ndarray:
    """Process-noise covariance ``Q(dt)`` of the CWNA model (see the module docstring).

    :param model: ``"cv"`` or ``"ct"``.
    :param dt: prediction interval (s).
    :param accel_std: √q of the white acceleration (m/s^1.5).
    :param turn_rate_std: √q of the white turn acceleration (rad/s^1.5), CT only.
    :return: (n, n) covariance.
    """
    q = accel_std**2
    n = _STATE_DIM[model]
    out = np.zeros((n, n))
    for axis in (0, 1):
        pos, vel = axis, axis + 2
        out[pos, pos] = q * dt**3 / 3.0
        out[pos, vel] = out[vel, pos] = q * dt**2 / 2.0
        out[vel, vel] = q * dt
    if model == "ct":
        out[4, 4] = turn_rate_std**2 * dt
    return out


def cv_transition(dt: float) -> np.ndarray:
    """State-transition matrix of the CV model, (4, 4)."""
    f = np.eye(4)
    f[0, 2] = f[1, 3] = dt
    return f


# CV transitions by dt: a tracker predicts with one or two dt values all episode (read-only, never handed out).
_CV_TRANSITIONS: dict[float, np.ndarray] = {}


def _cv_transition_cached(dt: float) -> np.ndarray:
    f = _CV_TRANSITIONS.get(dt)
    if f is None:
        if len(_CV_TRANSITIONS) > 64:
            _CV_TRANSITIONS.clear()
        f = _CV_TRANSITIONS[dt] = cv_transition(dt)
        f.setflags(write=False)
    return f


def ct_transition(x: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Propagate CT states and return the Jacobian of the transition.

    :param x: (M, 5) states ``[n, e, v_n, v_e, ω]``.
    :param dt: interval (s).
    :return: ``(x_next (M, 5), F (M, 5, 5))``.
    """
    vn, ve, w = x[:, 2], x[:, 3], x[:, 4]
    a = w * dt
    small = np.abs(a) < _SMALL_TURN
    a_safe = np.where(small, 1.0, a)
    s, c = np.sin(a), np.cos(a)
    a2 = a * a
    # A = sin(a)/ω, B = (1 - cos a)/ω and their ω-derivatives, written as dt·g(a), dt²·g'(a).
    amp = dt * np.where(small, 1.0 - a2 / 6.0 + a2 * a2 / 120.0, s / a_safe)
    bmp = dt * np.where(small, a / 2.0 - a * a2 / 24.0, (1.0 - c) / a_safe)
    da = dt * dt * np.where(small, -a / 3.0 + a * a2 / 30.0, (a * c - s) / a_safe**2)
    db = dt * dt * np.where(small, 0.5 - a2 / 8.0 + a2 * a2 / 144.0, (a * s - (1.0 - c)) / a_safe**2)
    one = np.ones_like(a)
    f = np.zeros((x.shape[0], 25))
    # Row-major entries of F; the motion is linear in (n, e, v_n, v_e) for a given ω.
    f[:, _CT_JAC_ENTRIES] = np.stack(
        [
            one, amp, -bmp, da * vn - db * ve,
            one, bmp, amp, db * vn + da * ve,
            c, -s, dt * (-s * vn - c * ve),
            s, c, dt * (c * vn - s * ve),
            one,
        ],
        axis=1,
    )
    f = f.reshape(-1, 5, 5)
    x_next = np.empty_like(x)
    x_next[:, :4] = (f[:, :4, :4] @ x[:, :4, None])[:, :, 0]
    x_next[:, 4] = w
    return x_next, f


def batch_predict(
    model: str, x: np.ndarray, p: np.ndarray, dt: float, q: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """EKF time update of M filters of one model.

    :param model: ``"cv"`` or ``"ct"``.
    :param x: (M, n) states.
    :param p: (M, n, n) covariances.
    :param dt: interval (s), > 0.
    :param q: (n, n) process noise for this ``dt`` (:func:`cwna_noise`).
    :return: predicted ``(x, P)`` (new arrays).
    """
    if model == "cv":
        f = _cv_transition_cached(dt)
        x_next = x @ f.T
    else:
        x_next, f = ct_transition(x, dt)
    p_next = f @ p @ np.swapaxes(f, -1, -2) + q
    # Keep P symmetric: round-off asymmetry accumulates over long coasts otherwise.
    return x_next, 0.5 * (p_next + np.swapaxes(p_next, -1, -2))


def batch_update(
    x: np.ndarray, p: np.ndarray, z: np.ndarray, r: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """EKF measurement update with position fixes ``z = H x + v``, ``H = [I₂ 0]``.

    The Joseph form keeps P positive definite with small σ (AIS) and large prior uncertainty.

    :param x: (M, n) states.
    :param p: (M, n, n) covariances.
    :param z: (M, 2) fixes (north, east).
    :param r: (M, 2, 2) measurement covariances.
    :return: ``(x, P, nis)`` where nis (M,) is the normalised innovation squared ``yᵀ S⁻¹ y``.
    """
    m, n = x.shape
    y = z - x[:, :2]
    s = p[:, :2, :2] + r
    det = s[:, 0, 0] * s[:, 1, 1] - s[:, 0, 1] * s[:, 1, 0]
    # S⁻¹ and I − KH are filled in place: the same values in the same C-contiguous layout as stacking or
    # concatenating them (so the same matmul kernels run), for half the numpy calls.
    s_inv = np.empty((m, 2, 2))
    s_inv[:, 0, 0] = s[:, 1, 1]
    np.negative(s[:, 0, 1], out=s_inv[:, 0, 1])
    np.negative(s[:, 1, 0], out=s_inv[:, 1, 0])
    s_inv[:, 1, 1] = s[:, 0, 0]
    s_inv /= det[:, None, None]
    k = p[:, :, :2] @ s_inv  # (M, n, 2)
    x_new = x + (k @ y[:, :, None])[:, :, 0]
    i_kh = np.empty((m, n, n))
    np.subtract(_EYE[n][:, :2], k, out=i_kh[:, :, :2])
    i_kh[:, :, 2:] = _EYE[n][:, 2:]
    p_new = i_kh @ p @ i_kh.transpose(0, 2, 1) + k @ r @ k.transpose(0, 2, 1)
    p_new = 0.5 * (p_new + p_new.transpose(0, 2, 1))
    sy = (s_inv @ y[:, :, None])[:, :, 0]
    nis = (y * sy).sum(axis=1)
    return x_new, p_new, nis


def initial_state(
    model: str,
    z: np.ndarray,
    r: np.ndarray,
    velocity: np.ndarray | None,
    init_velocity_std: float,
    init_turn_rate_std: float,
) -> tuple[np.ndarray, np.ndarray]:
    """One-point initialisation from a first fix (and optionally a velocity, e.g. AIS SOG/COG).

    :return: ``(x (M, n), P (M, n, n))`` for M fixes ``z (M, 2)`` with covariances ``r (M, 2, 2)``.
    """
    m, n = z.shape[0], _STATE_DIM[model]
    x = np.zeros((m, n))
    x[:, :2] = z
    if velocity is not None:
        x[:, 2:4] = velocity
    p = np.zeros((m, n, n))
    p[:, :2, :2] = r
    p[:, 2, 2] = p[:, 3, 3] = init_velocity_std**2
    if model == "ct":
        p[:, 4, 4] = init_turn_rate_std**2
    return x, p


def _as_fix(z: np.ndarray | Sequence[float], name: str = "z") -> np.ndarray:
    arr = np.asarray(z, dtype=np.float64)
    if arr.shape != (2,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be a finite (2,) array (north, east), got {arr!r}")
    return arr


def _as_covariance(r: np.ndarray | None, default: np.ndarray) -> np.ndarray:
    if r is None:
        return default
    arr = np.asarray(r, dtype=np.float64)
    if arr.shape != (2, 2) or not np.all(np.isfinite(arr)) or not np.allclose(arr, arr.T):
        raise ValueError(f"R must be a finite symmetric (2, 2) covariance, got {arr!r}")
    if np.any(np.linalg.eigvalsh(arr) <= 0.0):
        raise ValueError("R must be positive definite")
    return arr


class TargetEKF:
    """EKF of one target vessel.

    :param model: ``"cv"`` (constant velocity) or ``"ct"`` (coordinated turn).
    :param meas_std: position-fix σ per axis (m); radar ≈ 25 m, AIS ≈ 5 m (``docs/reference/vessels.md``).
    :param accel_std: √q of the CWNA acceleration (m/s^1.5). Ships holding course: 0.01–0.1.
    :param turn_rate_std: √q of the white turn acceleration (rad/s^1.5), CT model only.
    :param position: first fix (north, east); if None the first :meth:`update` initialises the filter.
    :param velocity: optional initial velocity (v_n, v_e), e.g. from AIS; zero with ``init_velocity_std`` σ
        otherwise.
    :param init_velocity_std: prior σ of each velocity component (m/s).
    :param init_turn_rate_std: prior σ of ω (rad/s), CT only.
    """

    def __init__(
        self,
        model: str = "cv",
        meas_std: float = 25.0,
        accel_std: float = 0.05,
        *,
        turn_rate_std: float = 1e-3,
        position: np.ndarray | Sequence[float] | None = None,
        velocity: np.ndarray | Sequence[float] | None = None,
        init_velocity_std: float = 5.0,
        init_turn_rate_std: float = np.deg2rad(1.0),
    ) -> None:
        self.model = _check_model(model)
        self.meas_std = check_positive("meas_std", meas_std)
        self.accel_std = _check_nonnegative("accel_std", accel_std)
        self.turn_rate_std = _check_nonnegative("turn_rate_std", turn_rate_std)
        self.init_velocity_std = check_positive("init_velocity_std", init_velocity_std)
        self.init_turn_rate_std = check_positive("init_turn_rate_std", init_turn_rate_std)
        self._r = np.eye(2) * self.meas_std**2
        self._x: np.ndarray | None = None
        self._p: np.ndarray | None = None
        self._velocity = None if velocity is None else _as_fix(velocity, "velocity")
        if position is not None:
            self._init(_as_fix(position, "position"), self._r)

    def _init(self, z: np.ndarray, r: np.ndarray) -> None:
        vel = None if self._velocity is None else self._velocity[None]
        self._x, self._p = initial_state(
            self.model, z[None], r[None], vel, self.init_velocity_std, self.init_turn_rate_std
        )

    @property
    def initialized(self) -> bool:
        """Whether the filter has a state (a first fix was given)."""
        return self._x is not None

    def _require(self) -> tuple[np.ndarray, np.ndarray]:
        if self._x is None or self._p is None:
            raise RuntimeError("TargetEKF has no state yet: pass position= or call update(z) first")
        return self._x, self._p

    @property
    def state(self) -> np.ndarray:
        """State estimate (copy): ``[n, e, v_n, v_e]`` or ``[n, e, v_n, v_e, ω]``."""
        return self._require()[0][0].copy()

    @property
    def covariance(self) -> np.ndarray:
        """State covariance (copy), (n, n)."""
        return self._require()[1][0].copy()

    def predict(self, dt: float) -> None:
        """Time update over ``dt`` seconds (> 0)."""
        dt = check_positive("dt", dt)
        x, p = self._require()
        q = cwna_noise(self.model, dt, self.accel_std, self.turn_rate_std)
        self._x, self._p = batch_predict(self.model, x, p, dt, q)

    def update(self, z: np.ndarray | Sequence[float], r: np.ndarray | None = None) -> float:
        """Measurement update with a position fix.

        :param z: (2,) fix (north, east) in m.
        :param r: optional (2, 2) covariance of this fix (default ``meas_std² I``), e.g. from
            :func:`radar_measurement_covariance`.
        :return: normalised innovation squared (χ² with 2 dof when consistent; 0 on initialisation).
        """
        z = _as_fix(z)
        r = _as_covariance(r, self._r)
        if self._x is None:
            self._init(z, r)
            return 0.0
        x, p = self._require()
        self._x, self._p, nis = batch_update(x, p, z[None], r[None])
        return float(nis[0])

    def predict_trajectory(self, horizon_s: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Predicted positions and their covariances, leaving the filter unchanged.

        :param horizon_s: prediction horizon (s).
        :param dt: step (s); samples at ``dt, 2 dt, …, k dt`` with ``k = round(horizon_s / dt)``.
        :return: ``(positions (k, 2), covariances (k, 2, 2))``.
        """
        x, p = self._require()
        pos, cov = _predict_batch(self.model, x, p, horizon_s, dt, self.accel_std, self.turn_rate_std)
        return pos[0], cov[0]

    def predict_positions(self, horizon_s: float, dt: float) -> np.ndarray:
        """Predicted positions ``(k, 2)`` (see :meth:`predict_trajectory`)."""
        return self.predict_trajectory(horizon_s, dt)[0]


def _predict_batch(
    model: str,
    x: np.ndarray,
    p: np.ndarray,
    horizon_s: float,
    dt: float,
    accel_std: float,
    turn_rate_std: float,
) -> tuple[np.ndarray, np.ndarray]:
    horizon_s = check_positive("horizon_s", horizon_s)
    dt = check_positive("dt", dt)
    k = round(horizon_s / dt)
    if k < 1:
        raise ValueError(f"horizon_s ({horizon_s}) must be at least dt ({dt})")
    q = cwna_noise(model, dt, accel_std, turn_rate_std)
    pos = np.empty((x.shape[0], k, 2))
    cov = np.empty((x.shape[0], k, 2, 2))
    for j in range(k):
        x, p = batch_predict(model, x, p, dt, q)
        pos[:, j] = x[:, :2]
        cov[:, j] = p[:, :2, :2]
    return pos, cov


class MultiTargetTracker:
    """One EKF per target id, all of one model, predicted and updated together (vectorised).

    Tracks are created by the first :meth:`update` of an id and dropped by :meth:`predict` once they
    have coasted (no fix) for longer than ``max_coast_s``.

    :param model: ``"cv"`` or ``"ct"``.
    :param meas_std: default fix σ (m).
    :param accel_std: CWNA √q (m/s^1.5).
    :param turn_rate_std: CT turn √q (rad/s^1.5).
    :param init_velocity_std: prior velocity σ (m/s) of a new track without a velocity.
    :param init_turn_rate_std: prior ω σ (rad/s), CT.
    :param max_coast_s: drop a track after this long without an update (s).
    """

    def __init__(
        self,
        model: str = "cv",
        meas_std: float = 25.0,
        accel_std: float = 0.05,
        *,
        turn_rate_std: float = 1e-3,
        init_velocity_std: float = 5.0,
        init_turn_rate_std: float = np.deg2rad(1.0),
        max_coast_s: float = 120.0,
    ) -> None:
        self.model = _check_model(model)
        self.meas_std = check_positive("meas_std", meas_std)
        self.accel_std = _check_nonnegative("accel_std", accel_std)
        self.turn_rate_std = _check_nonnegative("turn_rate_std", turn_rate_std)
        self.init_velocity_std = check_positive("init_velocity_std", init_velocity_std)
        self.init_turn_rate_std = check_positive("init_turn_rate_std", init_turn_rate_std)
        self.max_coast_s = check_positive("max_coast_s", max_coast_s)
        n = _STATE_DIM[model]
        self._ids: list[int] = []
        self._x = np.zeros((0, n))
        self._p = np.zeros((0, n, n))
        self._coast = np.zeros(0)
        self._q_cache: dict[float, np.ndarray] = {}
        self._r_default = np.eye(2) * self.meas_std**2
        # Read-only (m, 2, 2) views of the default R by fix count (the batch update only reads them).
        self._r_broadcast: dict[int, np.ndarray] = {}

    def __len__(self) -> int:
        return len(self._ids)

    @property
    def ids(self) -> list[int]:
        """Target ids in row order of :attr:`states`."""
        return list(self._ids)

    @property
    def states(self) -> np.ndarray:
        """(M, n) state estimates (copy)."""
        return self._x.copy()

    @property
    def covariances(self) -> np.ndarray:
        """(M, n, n) covariances (copy)."""
        return self._p.copy()

    def _row(self, target_id: int) -> int:
        try:
            return self._ids.index(target_id)
        except ValueError:
            raise KeyError(f"no track with id {target_id}") from None

    def state(self, target_id: int) -> np.ndarray:
        """State estimate of one target (copy)."""
        return self._x[self._row(target_id)].copy()

    def covariance(self, target_id: int) -> np.ndarray:
        """Covariance of one target (copy)."""
        return self._p[self._row(target_id)].copy()

    def predict(self, dt: float) -> None:
        """Time update of every track; drops tracks coasting longer than ``max_coast_s``."""
        dt = check_positive("dt", dt)
        if not self._ids:
            return
        q = self._q_cache.get(dt)
        if q is None:
            q = self._q_cache[dt] = cwna_noise(self.model, dt, self.accel_std, self.turn_rate_std)
        self._x, self._p = batch_predict(self.model, self._x, self._p, dt, q)
        self._coast += dt
        keep = self._coast <= self.max_coast_s
        if not keep.all():
            self._ids = [i for i, k in zip(self._ids, keep) if k]
            self._x, self._p, self._coast = self._x[keep], self._p[keep], self._coast[keep]

    def update(
        self,
        ids: Sequence[int],
        z: np.ndarray,
        r: np.ndarray | None = None,
        velocity: np.ndarray | None = None,
    ) -> np.ndarray:
        """Fuse one fix per listed target; unknown ids start new tracks.

        :param ids: (m,) distinct target ids.
        :param z: (m, 2) fixes (north, east).
        :param r: optional (m, 2, 2) fix covariances (default ``meas_std² I``).
        :param velocity: optional (m, 2) velocities used only to initialise new tracks (AIS).
        :return: (m,) normalised innovation squared (0 for new tracks).
        """
        ids = [int(i) for i in ids]
        z = np.asarray(z, dtype=np.float64).reshape(-1, 2)
        m = len(ids)
        # ``array.all()`` rather than ``np.all(array)``: the same test without numpy's Python dispatch layer (this
        # runs once per radar sweep for hundreds of sweeps at a risk replan).
        if z.shape[0] != m or len(set(ids)) != m or not np.isfinite(z).all():
            raise ValueError(f"ids must be distinct and z must be finite ({m}, 2), got z {z.shape}")
        if r is None:
            r = self._r_broadcast.get(m)
            if r is None:
                r = self._r_broadcast[m] = np.broadcast_to(self._r_default, (m, 2, 2))
        else:
            r = np.asarray(r, dtype=np.float64)
            if r.shape != (m, 2, 2) or not np.isfinite(r).all():
                raise ValueError(f"r must be finite ({m}, 2, 2), got {r.shape}")
        if velocity is not None:
            velocity = np.asarray(velocity, dtype=np.float64)
            if velocity.shape != (m, 2) or not np.isfinite(velocity).all():
                raise ValueError(f"velocity must be finite ({m}, 2), got {velocity.shape}")
        if ids == self._ids:  # the usual case: a fix for every track, in track order
            self._x, self._p, nis = batch_update(self._x, self._p, z, r)
            self._coast[:] = 0.0
            return nis
        nis = np.zeros(m)
        rows = {tid: k for k, tid in enumerate(self._ids)}
        old = np.array([k for k, tid in enumerate(ids) if tid in rows], dtype=np.intp)
        new = np.array([k for k, tid in enumerate(ids) if tid not in rows], dtype=np.intp)
        if old.size:
            tr = np.array([rows[ids[k]] for k in old], dtype=np.intp)
            self._x[tr], self._p[tr], nis[old] = batch_update(self._x[tr], self._p[tr], z[old], r[old])
            self._coast[tr] = 0.0
        if new.size:
            x0, p0 = initial_state(
                self.model,
                z[new],
                r[new],
                None if velocity is None else velocity[new],
                self.init_velocity_std,
                self.init_turn_rate_std,
            )
            self._ids.extend(ids[k] for k in new)
            self._x = np.concatenate([self._x, x0])
            self._p = np.concatenate([self._p, p0])
            self._coast = np.concatenate([self._coast, np.zeros(new.size)])
        return nis

    def remove(self, target_id: int) -> None:
        """Drop one track."""
        row = self._row(target_id)
        del self._ids[row]
        self._x = np.delete(self._x, row, axis=0)
        self._p = np.delete(self._p, row, axis=0)
        self._coast = np.delete(self._coast, row)

    def predict_positions(self, horizon_s: float, dt: float) -> tuple[list[int], np.ndarray, np.ndarray]:
        """Predicted positions of all tracks, leaving the filters unchanged.

        :param horizon_s: horizon (s).
        :param dt: step (s); samples at ``dt … k dt``, ``k = round(horizon_s / dt)``.
        :return: ``(ids, positions (M, k, 2), covariances (M, k, 2, 2))``.
        """
        pos, cov = _predict_batch(
            self.model, self._x, self._p, horizon_s, dt, self.accel_std, self.turn_rate_std
        )
        return list(self._ids), pos, cov

