"""Batched vessel dynamics: second-order Nomoto yaw, rudder servo, turn-rate cap, first-order surge.

:class:`VesselBatch` integrates n vessels at once (numpy float64, one row per vessel, each with its
own :class:`~sb3_colregs.world.vessel.VesselParams`). Model (``docs/reference/vessels.md``):

- rudder servo ``δ' = sat((sat(δ_c, ±δ_max) − δ)/T_δ, ±δ'_max)`` and surge
  ``U' = sat((sat(U_c, [U_min, U_max]) − U)/T_U, −decel_max, accel_max)``;
- yaw ``r/δ(s) = K (1 + T3 s) / ((1 + T1 s)(1 + T2 s))`` capped at ``|r| <= r_max``;
- ``ψ' = r``, ``n' = U cos ψ + c_n``, ``e' = U sin ψ + c_e`` (ground = water velocity + current).

Discretisation of one step of length h (commands and current held over the step):

1. *Actuators, exact.* Both lags are "rate limit, then exponential": while |e| > lim·T the error
   e = y_c − y closes at the rate limit, then decays as e^(−t/T). The step solves this piecewise in
   closed form, giving the exact end value and the exact integral ∫y dt (so the mean rudder ū and the
   distance run ∫U dt are exact). T_δ = 0 (pure rate limit) is the limit T → 0, evaluated with
   T = 1e-12 s (error below 1e-12·|e| rad·s); an infinite rate limit is evaluated as 1e12 per s.
2. *Yaw, exact for the mean rudder (ZOH).* The transfer function splits into the modes
   A1/(1 + T1 s) + A2/(1 + T2 s), A1 = K (T1 − T3)/(T1 − T2), A2 = K (T2 − T3)/(T2 − T1). The modes are
   not used directly (they blow up at T1 = T2); the state is (r, y) with y = p1 x1 + p2 x2 − p1 r
   (p_i = 1/T_i, x_i the modal states), and the zero-order-hold solution for the constant input ū is
   written with the divided difference D = (e^(−p1 h) − e^(−p2 h))/(p1 − p2), evaluated through
   expm1 so that T1 = T2 (a double pole) is exact. The heading increment uses the exact integral
   ∫(r − Kū) dt = T1 T2 (g(h) − g(0)) + (T1 + T2)(d(0) − d(h)), d = r − Kū, g = −r'. Replacing the true
   rudder profile by its mean ū is the only approximation: exact once the rudder is at rest, and
   while it moves at rate s the local error in a mode is ≈ A s h³ / (12 T²) (2e-6 rad/s for the
   Mariner's T2 mode at full rate, h = 1 s; ~7e-4 rad/s for the fast Viknes, T = 10 s, whose heading
   after 300 s of random full-rate rudder differs from h = 0.01 s stepping by ~0.5°, Mariner ~0.05°).
   First-order models (T2 = T3 = 0) are run as the exact pole–zero cancellation T2 = T3 = T1/2,
   whose second mode is never excited.
3. *Turn-rate cap.* While on the cap, r = ±r_max and the yaw state is the steady turn at r_max
   (the hydrodynamic saturation that the cap stands for); the vessel leaves the cap at the instant
   the rudder profile passes back through r_max/K (found exactly from the servo solution), and from
   there the linear response runs over the rest of the step with the mean rudder of that part.
   Reaching the cap: when the unconstrained r(h) exceeds it, the part of the heading increment above
   the cap is removed assuming r linear in time within that step (error O(r'' h³) in that step only).
   An excursion above the cap that returns below it within one step is not clipped.
4. *Speed scaling.* K ∝ U, T_i ∝ 1/U and r_max ∝ U are evaluated at the step's mean speed (K and
   T_i at no less than 10 % of U_ref, :data:`SPEED_SCALING_FLOOR`), frozen over the step, with the
   state (r, y) held across parameter changes.
5. *Position, exact arcs.* The displacement is the chord of a circular arc with the step's heading
   change Δψ and the exact distance run: ∫U dt · sinc(Δψ/2) along ψ0 + Δψ/2, plus current · h. This
   is exact for constant U and r; otherwise the error is O(h³) per step.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from sb3_colregs.world.vessel import VesselParams

#: Lowest speed ratio U/U_ref at which speed-scaled K and T_i are evaluated (the cap still goes to 0).
SPEED_SCALING_FLOOR: float = 0.1

_RATE_INF = 1.0e12  # stand-in for an unlimited rate limit (per second)
_TAU_MIN = 1.0e-12  # stand-in for a zero servo time constant (s)
_TWO_PI = 2.0 * math.pi
_HALF_PI = 0.5 * math.pi
_SMALL = 64  # below this many elements, Python reductions over tolist() beat numpy's


def _yaw_coefficients(p1: np.ndarray, p2: np.ndarray, h: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold coefficients of the homogeneous yaw response over a step h.

    With d = r − K u and g = −r' (u constant), ``[d(h), g(h), ∫d dt] = C1 d(0) + C2 g(0)``.

    :param p1: (k,) slow pole 1/T1.
    :param p2: (k,) fast pole 1/T2 (p2 >= p1).
    :param h: step length(s).
    :return: C1, C2 of shape (3, k).
    """
    a1 = np.exp(-h * p1)
    a2 = np.exp(-h * p2)
    z = (p2 - p1) * h  # >= 0 since T1 >= T2
    small = z < 1.0
    zs = np.where(small, z, 1.0) + 1e-300  # never 0: expm1(1e-300)/1e-300 == 1 exactly
    d_small = -h * a2 * (np.expm1(zs) / zs)
    d_large = -h * (a1 - a2) / np.where(small, 1.0, z)
    dd = np.where(small, d_small, d_large)  # (e^{-p1 h} - e^{-p2 h}) / (p1 - p2), exact at p1 = p2
    alpha = a2 - p2 * dd
    beta = a1 + p2 * dd
    gamma = -p1 * p2 * dd
    t_sum = 1.0 / p1 + 1.0 / p2
    t_prod = 1.0 / (p1 * p2)
    # ∫d = T1 T2 (g(h) − g(0)) + (T1 + T2)(d(0) − d(h)), from T1 T2 d'' + (T1 + T2) d' + d = 0
    c1 = np.stack([alpha, gamma, -dd + t_sum * (1.0 - alpha)])
    c2 = np.stack([dd, beta, t_prod * (beta - 1.0) - t_sum * dd])
    return c1, c2


def _fast_sum(a: np.ndarray) -> float:
    """Sum of a small array (NaN and inf propagate)."""
    return sum(a.ravel().tolist()) if a.size <= _SMALL else float(a.sum())


def _fast_max(a: np.ndarray) -> float:
    """Max of a small 1-D array (NaN is ignored, which the callers tolerate)."""
    return max(a.tolist()) if a.size <= _SMALL else float(a.max())


def _param_arrays(params: Sequence[VesselParams]) -> dict[str, np.ndarray]:
    """The per-vessel constants of :class:`VesselBatch` (attribute name → (n,) or (2, n) float64 array)."""

    def arr(values: Sequence[float]) -> np.ndarray:
        return np.array(values, dtype=np.float64)

    def finite_rate(v: float) -> float:
        return _RATE_INF if math.isinf(v) else v

    out: dict[str, np.ndarray] = {"length": arr([p.length for p in params])}
    out["_lo"] = np.stack([arr([-p.delta_max for p in params]), arr([p.U_min for p in params])])
    out["_hi"] = np.stack([arr([p.delta_max for p in params]), arr([p.U_max for p in params])])
    rudder_rate = arr([finite_rate(p.delta_rate_max) for p in params])
    lim_pos = np.stack([rudder_rate, arr([finite_rate(p.accel_max) for p in params])])
    lim_neg = np.stack([rudder_rate, arr([finite_rate(p.decel_max) for p in params])])
    out["_lim_avg"] = 0.5 * (lim_pos + lim_neg)
    out["_lim_dif"] = 0.5 * (lim_pos - lim_neg)
    tau = np.stack([arr([max(p.T_delta, _TAU_MIN) for p in params]), arr([p.T_U for p in params])])
    out["_tau"] = tau
    out["_inv_tau"] = 1.0 / tau
    # First-order models run as the exact pole-zero cancellation T2 = T3 = T1/2.
    t2 = arr([p.T1 / 2 if p.is_first_order else p.T2 for p in params])
    t3 = arr([p.T1 / 2 if p.is_first_order else p.T3 for p in params])
    k_ref = arr([p.K for p in params])
    p1_ref = 1.0 / arr([p.T1 for p in params])
    p2_ref = 1.0 / t2
    out["_K_ref"] = k_ref
    out["_p1_ref"] = p1_ref
    out["_p2_ref"] = p2_ref
    out["_b_ref"] = k_ref * t3 * p1_ref * p2_ref  # K T3 / (T1 T2)
    out["_t3p2"] = t3 * p2_ref  # T3/T2, invariant under speed scaling
    out["_r_max"] = arr([p.r_max for p in params])
    out["_inv_u_ref"] = 1.0 / arr([p.U_ref for p in params])
    out["_scaled"] = np.array([p.speed_scaling for p in params], dtype=bool)
    return out


# Rows of the state matrix (one column per vessel).
_N, _E, _PSI, _R, _Y, _DELTA, _U, _VN, _VE, _SOG, _COG, _KEY, _ON = range(13)
_N_ROWS = 13


class VesselBatch:
    """n vessels integrated together (see the module docstring for the model and discretisation).

    The kinematic attributes (``north``, ``east``, ``heading``, ``speed`` (through water),
    ``yaw_rate``, ``rudder``, ``vel_north``, ``vel_east``, ``sog``, ``cog`` (over ground)) are (n,)
    float64 views of the internal state, updated in place by :meth:`step`; copy them to keep a
    snapshot. Before the first step the ground velocity is the water velocity (no current known).

    :param params: one :class:`VesselParams` per vessel.
    :param north: (n,) or scalar north positions (m).
    :param east: (n,) or scalar east positions (m).
    :param heading: (n,) or scalar headings ψ (rad), wrapped to [-π, π).
    :param speed: (n,) or scalar speeds through water (m/s), >= 0.
    :param yaw_rate: (n,) initial turn rates (rad/s), |r| <= the cap at that speed; the yaw dynamics
        start in the steady turn at this rate. Default 0.
    :param rudder: (n,) initial rudder angles (rad), |δ| <= δ_max. Default 0.
    """

    def __init__(
        self,
        params: Sequence[VesselParams],
        north: float | np.ndarray,
        east: float | np.ndarray,
        heading: float | np.ndarray,
        speed: float | np.ndarray,
        yaw_rate: float | np.ndarray | None = None,
        rudder: float | np.ndarray | None = None,
    ) -> None:
        params = tuple(params)
        if len(params) == 0 or not all(isinstance(p, VesselParams) for p in params):
            raise ValueError("params must be a non-empty sequence of VesselParams")
        n = len(params)
        self._init_params(params)

        def column(name: str, value: float | np.ndarray | None) -> np.ndarray:
            arr = np.zeros(n) if value is None else np.asarray(value, dtype=np.float64)
            if arr.ndim == 0:
                arr = np.full(n, float(arr))
            if arr.shape != (n,):
                raise ValueError(f"{name} must be a scalar or have shape ({n},), got {arr.shape}")
            if not np.isfinite(arr).all():
                raise ValueError(f"{name} must be finite")
            return arr

        x = np.zeros((_N_ROWS, n))
        x[_N] = column("north", north)
        x[_E] = column("east", east)
        x[_PSI] = (column("heading", heading) + math.pi) % _TWO_PI - math.pi
        x[_U] = column("speed", speed)
        x[_DELTA] = column("rudder", rudder)
        r0 = column("yaw_rate", yaw_rate)
        if (x[_U] < 0.0).any():
            raise ValueError("speed must be >= 0 (the Nomoto model is for headway)")
        if (np.abs(x[_DELTA]) > self._hi[0]).any():
            raise ValueError("rudder must satisfy |rudder| <= delta_max of each vessel")
        self._x = x
        self._h = -1.0
        self._refresh_yaw(self._ratio_of(x[_U]), 1.0)
        if (np.abs(r0) > self._cap * (1.0 + 1e-12)).any():
            raise ValueError("yaw_rate must satisfy |yaw_rate| <= r_max (scaled by U/U_ref when speed_scaling)")
        x[_R] = r0
        x[_Y] = r0 * self._y_cap_factor
        x[_ON] = np.where((self._cap > 0.0) & (np.abs(r0) >= self._cap), np.sign(r0), 0.0)
        self._any_on = bool(x[_ON].any())
        x[_VN] = x[_U] * np.cos(x[_PSI])
        x[_VE] = x[_U] * np.sin(x[_PSI])
        x[_SOG] = x[_U]
        x[_COG] = -np.arctan2(0.0 - x[_VE], x[_VN])
        self._alloc()

    # ------------------------------------------------------------------ construction helpers
    def _init_params(self, params: tuple[VesselParams, ...]) -> None:
        self.params = params
        self.n = len(params)
        p0 = params[0]
        if self.n > 1 and all(p is p0 for p in params):
            # n clones of one vessel (``repeat``: a DWA decision's ~400 rollouts): every per-vessel constant is
            # elementwise in its own parameters, so it is computed once and repeated (the same values, without
            # ~1.5 ms of per-vessel Python).
            for name, value in _param_arrays((p0,)).items():
                setattr(self, name, np.repeat(value, self.n, axis=-1))
        else:
            for name, value in _param_arrays(params).items():
                setattr(self, name, value)
        self._any_scaled = bool(self._scaled.any())

    def _alloc(self) -> None:
        """Work buffers and row views of the state, created once (the state buffer never moves)."""
        n = self.n
        x = self._x
        self._cmd = np.empty((4, n))  # rows: rudder, speed commands; current north, east
        self._cmd2 = self._cmd[:2]
        self._cur = self._cmd[2:]
        self._ang = np.empty((3, n))  # rows: ψm = ψ0 + Δψ/2, ψ1 (unwrapped), Δψ/2
        self._trig = np.empty((4, n))  # rows: cos ψm, cos ψ1, sin ψm, sin ψ1
        self._pos = x[_N:_E + 1]  # (north, east) and (vel_north, vel_east) as (2, n) blocks: one call for both
        self._vel = x[_VN:_VE + 1]
        self._zeros2 = np.zeros((2, n))
        self._zeros = self._zeros2[0]
        self._pi = np.full(n, math.pi)
        self._two_pi = np.full(n, _TWO_PI)
        self._views = {
            "north": x[_N], "east": x[_E], "heading": x[_PSI], "yaw_rate": x[_R], "y": x[_Y],
            "rudder": x[_DELTA], "speed": x[_U], "vel_north": x[_VN], "vel_east": x[_VE], "sog": x[_SOG],
            "cog": x[_COG], "act": x[_DELTA:_U + 1],
        }

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        # The attributes are views of one state buffer; copied one by one (deepcopy, pickle) they would come
        # apart from it and a copy would never move. A copy is rebuilt from the parameters and the state instead.
        return (type(self)._from_state, (self.params, self._x.copy()))

    @classmethod
    def _from_state(cls, params: tuple[VesselParams, ...], x: np.ndarray) -> VesselBatch:
        obj = cls.__new__(cls)
        obj._init_params(params)
        obj._x = x
        obj._h = -1.0
        obj._alloc()
        obj._refresh_yaw(x[_KEY].copy(), 1.0)
        obj._any_on = bool(x[_ON].any())
        return obj

    def _ratio_of(self, speed: np.ndarray) -> np.ndarray:
        """Speed ratio used for scaling (1 for vessels without speed scaling)."""
        if not self._any_scaled:
            return np.ones(self.n)
        return np.where(self._scaled, speed * self._inv_u_ref, 1.0)

    def _refresh_yaw(self, ratio: np.ndarray, h: float) -> None:
        """Recompute the yaw step coefficients for the speed ratios ``ratio`` and step ``h``."""
        q = np.maximum(ratio, SPEED_SCALING_FLOOR) if self._any_scaled else ratio
        self._K = self._K_ref * q
        p1 = self._p1_ref * q
        p2 = self._p2_ref * q
        self._p1 = p1
        self._b = self._b_ref * q * q
        self._cap = self._r_max * ratio
        self._y_cap_factor = p1 * (self._t3p2 - 1.0)
        self._p2 = p2
        self._C1, self._C2 = _yaw_coefficients(p1, p2, h)
        self._x[_KEY] = ratio
        self._h = h
        # ratio = (∫U dt)·w + c: U/U_ref at the mean speed for scaled vessels, 1 for the others
        self._ratio_w = np.where(self._scaled, self._inv_u_ref / h, 0.0)
        self._ratio_c = np.where(self._scaled, 0.0, 1.0)
        # step-length constants as arrays: array-array ufuncs are cheaper than array-scalar ones
        self._h2 = np.full((2, self.n), h)
        self._h1 = self._h2[0]
        self._inv_h = np.full(self.n, 1.0 / h)
        self._tau2 = 2.0 * self._tau

    # ------------------------------------------------------------------ state views
    @property
    def north(self) -> np.ndarray:
        """(n,) north positions (m)."""
        return self._views["north"]

    @property
    def east(self) -> np.ndarray:
        """(n,) east positions (m)."""
        return self._views["east"]

    @property
    def heading(self) -> np.ndarray:
        """(n,) headings ψ (rad) in [-π, π)."""
        return self._views["heading"]

    @property
    def yaw_rate(self) -> np.ndarray:
        """(n,) turn rates r (rad/s)."""
        return self._views["yaw_rate"]

    @property
    def rudder(self) -> np.ndarray:
        """(n,) rudder angles δ (rad)."""
        return self._views["rudder"]

    @property
    def speed(self) -> np.ndarray:
        """(n,) speeds through water U (m/s)."""
        return self._views["speed"]

    @property
    def vel_north(self) -> np.ndarray:
        """(n,) north ground velocities (m/s), current included."""
        return self._views["vel_north"]

    @property
    def vel_east(self) -> np.ndarray:
        """(n,) east ground velocities (m/s), current included."""
        return self._views["vel_east"]

    @property
    def sog(self) -> np.ndarray:
        """(n,) speeds over ground (m/s)."""
        return self._views["sog"]

    @property
    def cog(self) -> np.ndarray:
        """(n,) courses over ground (rad) in [-π, π) (0 when the ground speed is 0)."""
        return self._views["cog"]

    @property
    def position(self) -> np.ndarray:
        """(n, 2) ground positions (north, east) in m, a fresh array."""
        return self._x[_N:_E + 1].T.copy()

    @property
    def turn_rate_cap(self) -> np.ndarray:
        """(n,) turn-rate cap (rad/s) used in the last step (at the initial speed before any step)."""
        return self._cap.copy()

    def displace(self, d_heading: np.ndarray, d_surge: np.ndarray) -> None:
        """Add a wave-frequency motion increment to the pose (``sb3_colregs.world.waves``): the heading turns by
        ``d_heading`` (rad, wrapped to [-π, π)) and the position moves ``d_surge`` m along the new heading. The
        velocities (the low-frequency motion) are left as they are.

        :param d_heading: (n,) heading increments, rad.
        :param d_surge: (n,) surge displacements, m.
        """
        x = self._x
        psi = x[_PSI] + d_heading
        x[_PSI] = (psi + math.pi) % _TWO_PI - math.pi
        x[_N] += d_surge * np.cos(x[_PSI])
        x[_E] += d_surge * np.sin(x[_PSI])

    # ------------------------------------------------------------------ copies and state
    def copy(self) -> VesselBatch:
        """An independent copy (same parameters, same state, same future)."""
        return self._from_state(self.params, self._x.copy())

    def get_state(self) -> np.ndarray:
        """The full state as a fresh flat float64 array (restore it with :meth:`set_state`)."""
        return self._x.ravel().copy()

    def set_state(self, state: np.ndarray) -> None:
        """Restore a state from :meth:`get_state` of a batch with the same parameters (exact).

        :param state: flat array of length 13 n.
        """
        state = np.asarray(state, dtype=np.float64)
        if state.shape != (_N_ROWS * self.n,):
            raise ValueError(f"state must have shape ({_N_ROWS * self.n},), got {state.shape}")
        self._x[...] = state.reshape(_N_ROWS, self.n)
        self._refresh_yaw(self._x[_KEY].copy(), 1.0)
        self._any_on = bool(self._x[_ON].any())

    def repeat(self, index: int, m: int) -> VesselBatch:
        """m independent clones of vessel ``index`` (e.g. for rollouts of m candidate commands).

        :param index: row of the vessel to clone (negative counts from the end).
        :param m: number of clones, >= 1.
        :return: a new batch of m vessels in vessel ``index``'s current state.
        """
        if not -self.n <= index < self.n:
            raise ValueError(f"index must be in [-{self.n}, {self.n}), got {index}")
        if m < 1:
            raise ValueError(f"m must be >= 1, got {m}")
        i = index % self.n
        x = np.repeat(self._x[:, i:i + 1], m, axis=1)
        return self._from_state((self.params[i],) * m, x)

    def model_constants(self, index: int) -> dict[str, float]:
        """The constants that :meth:`step` integrates vessel ``index`` with, for a compiled twin of :meth:`step`
        (:mod:`sb3_colregs.control._dwa_numba`), which must use these very values to reproduce it bit for bit.

        Keys: the command limits ``rudder_lo``, ``rudder_hi``, ``speed_lo``, ``speed_hi``; per actuator
        (``rudder_``, ``speed_``) the mean ``lim_avg`` and half difference ``lim_dif`` of the rate limits up and
        down (an infinite rate as 1e12 per s), the time constant ``tau`` (a zero T_δ as 1e-12 s) and ``inv_tau``;
        the Nomoto constants at U_ref ``K_ref``, ``p1_ref`` = 1/T1, ``p2_ref`` = 1/T2, ``b_ref`` = K T3/(T1 T2),
        ``t3p2`` = T3/T2 (a first-order model as T2 = T3 = T1/2); ``r_max``, ``inv_u_ref`` = 1/U_ref, and
        ``scaled`` (1.0 with speed scaling, else 0.0).

        :param index: row of the vessel (negative counts from the end).
        :return: name → value.
        """
        i = index % self.n
        out = {}
        for k, actuator in enumerate(("rudder", "speed")):
            for name, arr in (("lo", self._lo), ("hi", self._hi), ("lim_avg", self._lim_avg),
                              ("lim_dif", self._lim_dif), ("tau", self._tau), ("inv_tau", self._inv_tau)):
                out[f"{actuator}_{name}"] = float(arr[k, i])
        for name in ("K_ref", "p1_ref", "p2_ref", "b_ref", "t3p2", "r_max", "inv_u_ref"):
            out[name] = float(getattr(self, f"_{name}")[i])
        out["scaled"] = 1.0 if self._scaled[i] else 0.0
        return out

    def integrator_state(self, index: int) -> dict[str, float]:
        """The full integration state of vessel ``index`` by name (for a compiled twin of :meth:`step`, as
        :meth:`model_constants`): ``north``, ``east``, ``heading``, ``yaw_rate``, ``y`` (the second yaw state),
        ``rudder``, ``speed``, ``ratio`` (the speed ratio the yaw coefficients were last evaluated at) and
        ``on_cap`` (±1 while on the turn-rate cap, else 0).

        :param index: row of the vessel (negative counts from the end).
        :return: name → value.
        """
        col = self._x[:, index % self.n].tolist()
        return {"north": col[_N], "east": col[_E], "heading": col[_PSI], "yaw_rate": col[_R], "y": col[_Y],
                "rudder": col[_DELTA], "speed": col[_U], "ratio": col[_KEY], "on_cap": col[_ON]}

    # ------------------------------------------------------------------ integration
    def step(
        self,
        rudder_cmd: np.ndarray,
        speed_cmd: np.ndarray,
        current: np.ndarray | None = None,
        dt: float = 1.0,
    ) -> None:
        """Advance every vessel by ``dt`` with the commands held over the step (in place).

        :param rudder_cmd: (n,) rudder commands (rad), saturated at ±δ_max.
        :param speed_cmd: (n,) speed commands through water (m/s), clipped to [U_min, U_max].
        :param current: (n, 2) current (north, east) in m/s at each vessel, or None for none.
        :param dt: step length (s), > 0.
        """
        n = self.n
        if getattr(rudder_cmd, "shape", None) != (n,) or getattr(speed_cmd, "shape", None) != (n,):
            if np.shape(rudder_cmd) != (n,) or np.shape(speed_cmd) != (n,):
                raise ValueError(
                    f"rudder_cmd and speed_cmd must have shape ({n},), got {np.shape(rudder_cmd)} and "
                    f"{np.shape(speed_cmd)}"
                )
        v = self._views
        cmd = self._cmd
        cmd[0] = rudder_cmd
        cmd[1] = speed_cmd
        if current is None:
            total = _fast_sum(self._cmd2)
        else:
            if getattr(current, "shape", None) != (n, 2):
                raise ValueError(f"current must have shape ({n}, 2) or be None, got {np.shape(current)}")
            self._cur[...] = current.T
            total = _fast_sum(cmd)
        if not math.isfinite(total):
            for name, row in (("rudder_cmd", cmd[0]), ("speed_cmd", cmd[1]), ("current", self._cur)):
                if not np.isfinite(row).all():
                    raise ValueError(f"{name} must be finite")
        h = float(dt)
        if h != self._h:
            if not (h > 0.0 and math.isfinite(h)):
                raise ValueError(f"dt must be a finite number > 0, got {dt}")
            self._refresh_yaw(self._x[_KEY].copy(), h)
        c2 = self._cmd2
        np.maximum(c2, self._lo, out=c2)
        np.minimum(c2, self._hi, out=c2)
        h2 = self._h2

        # 1. actuators (rows: rudder, speed), exact rate-limited first-order lag
        act = v["act"]
        e0 = c2 - act
        ae = np.abs(e0)
        sgn = np.sign(e0)
        lim = self._lim_dif * sgn
        lim += self._lim_avg  # the limit in the direction of motion
        ts = ae / lim
        ts -= self._tau  # time on the rate limit, clipped to [0, h] below
        np.maximum(ts, self._zeros2, out=ts)
        np.minimum(ts, h2, out=ts)
        emid = lim * ts
        np.subtract(ae, emid, out=emid)  # |e| when the rate limit ends
        ex = ts - h2
        ex *= self._inv_tau
        eend = np.exp(ex, out=ex)
        eend *= emid  # |e| at the end of the step
        integ = ae + emid
        integ *= ts
        emid -= eend
        emid *= self._tau2
        integ += emid  # 2 ∫|e| dt
        integ *= sgn
        area = c2 * h2
        integ *= 0.5
        area -= integ  # ∫y dt
        eend *= sgn
        np.subtract(c2, eend, out=act)
        u = area[0] * self._inv_h  # mean rudder over the step
        dist = area[1]  # distance run through the water

        # 2. yaw
        if self._any_scaled:
            ratio = dist * self._ratio_w
            ratio += self._ratio_c
            if ratio.tobytes() != self._x[_KEY].tobytes():
                self._refresh_yaw(ratio, h)
        r = v["yaw_rate"]
        ku = self._K * u
        bu = self._b * u
        d0 = r - ku
        g0 = self._p1 * r
        g0 += v["y"]
        g0 -= bu
        out = self._C1 * d0
        g0 = self._C2 * g0
        out += g0  # rows: d(h), g(h), ∫d dt
        r1 = out[0] + ku
        ang = self._ang
        dpsi = np.multiply(ku, self._h1, out=ang[1])
        dpsi += out[2]
        over = np.abs(r1)
        over -= self._cap
        y1 = out[1] + bu
        y1 -= self._p1 * r1
        if self._any_on or _fast_max(over) > 0.0:
            r1, dpsi[...], y1 = self._constrain(r, r1, dpsi, y1, over, u, area[0], e0[0], ae[0], sgn[0], lim[0],
                                                ts[0], h)
        v["y"][...] = y1
        r[...] = r1

        # 3. heading and position (exact arc)
        psi = v["heading"]
        half = np.multiply(dpsi, 0.5, out=ang[2])
        np.add(psi, half, out=ang[0])
        dpsi += psi  # ψ1, unwrapped (ang[1])
        trig = self._trig
        np.cos(ang[:2], out=trig[:2])
        np.sin(ang[:2], out=trig[2:])
        half += np.copysign(1e-300, half)  # never 0, so sin(x)/x is finite (== 1 at 0)
        chord = np.sin(half)
        chord /= half
        chord *= dist
        psi1 = dpsi + self._pi
        np.mod(psi1, self._two_pi, out=psi1)
        np.subtract(psi1, self._pi, out=psi)
        pos = self._pos
        pos += trig[0::2] * chord  # rows (cos ψm, sin ψm)
        vel = np.multiply(trig[1::2], v["speed"], out=self._vel)  # rows (cos ψ1, sin ψ1)
        if current is not None:
            cur = self._cur
            pos += cur * self._h2
            vel += cur
        vn, ve = vel
        np.hypot(vn, ve, out=v["sog"])
        # -atan2(0 - ve, vn) is atan2(ve, vn) except that the result lies in [-π, π)
        cog = np.arctan2(self._zeros - ve, vn, out=v["cog"])
        np.negative(cog, out=cog)

    def _constrain(
        self,
        r0: np.ndarray,
        r1: np.ndarray,
        dpsi: np.ndarray,
        y1: np.ndarray,
        over: np.ndarray,
        u: np.ndarray,
        rudder_area: np.ndarray,
        e0: np.ndarray,
        ae: np.ndarray,
        sgn: np.ndarray,
        lim: np.ndarray,
        ts: np.ndarray,
        h: float,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Apply the turn-rate cap (module docstring, item 3) to the unconstrained step results.

        :return: r(h), Δψ and y(h) with the cap applied; updates the on-cap flags.
        """
        x = self._x
        on = x[_ON]
        cap = self._cap
        K = self._K
        r1 = r1.copy()
        dpsi = dpsi.copy()
        y1 = y1.copy()
        stay = np.zeros(self.n, dtype=bool)
        if self._any_on:
            c = self._cmd[0]
            dstar = cap / K  # rudder angle whose steady turn rate is the cap
            start_on = (on != 0.0) & (on * (c - e0) > dstar)
            if start_on.any():
                # first time the rudder profile δ(τ) = c − sgn |e|(τ) passes back through on·dstar
                estar = np.abs(c - on * dstar)
                crosses = start_on & (on * c < dstar)
                tau = self._tau[0]
                emid = ae - lim * ts
                in_ramp = estar >= emid
                t_ramp = (ae - estar) / lim
                with np.errstate(divide="ignore", invalid="ignore"):
                    t_exp = ts + tau * np.log(emid / estar)
                tl = np.where(crosses, np.where(in_ramp, t_ramp, t_exp), np.inf)
                stay = start_on & (tl >= h)
                leave = start_on & ~stay
                r_cap = on * cap
                if leave.any():
                    # on the cap over [0, tl], then the linear response from the steady turn
                    i = np.flatnonzero(leave)
                    t_l = tl[i]
                    length = h - t_l
                    int_e = np.where(in_ramp[i], ae[i] * t_l - 0.5 * lim[i] * t_l * t_l,
                                     0.5 * ts[i] * (ae[i] + emid[i]) + tau[i] * (emid[i] - estar[i]))
                    u_rest = (rudder_area[i] - (c[i] * t_l - sgn[i] * int_e)) / length
                    c1, c2 = _yaw_coefficients(self._p1[i], self._p2[i], length)
                    ku = K[i] * u_rest
                    bu = self._b[i] * u_rest
                    rc = r_cap[i]
                    d0 = rc - ku
                    g0 = rc * (self._y_cap_factor[i] + self._p1[i]) - bu
                    res = c1 * d0 + c2 * g0
                    r1[i] = res[0] + ku
                    dpsi[i] = rc * t_l + ku * length + res[2]
                    y1[i] = res[1] + bu - self._p1[i] * r1[i]
                    over[i] = np.abs(r1[i]) - cap[i]
                r1[stay] = r_cap[stay]
                dpsi[stay] = r_cap[stay] * h
                y1[stay] = r_cap[stay] * self._y_cap_factor[stay]
                over[stay] = 0.0
        sat = over > 0.0
        if sat.any():
            # reaching the cap within the step: remove the part above it, r taken linear in time
            s = np.sign(r1)
            rb = s * r1
            ra = np.minimum(s * r0, cap)
            excess = 0.5 * (rb - cap) ** 2 / np.maximum(rb - ra, 1e-300) * h
            dpsi_cap = s * np.minimum(s * dpsi - excess, cap * h)
            r_cap = s * cap
            dpsi = np.where(sat, dpsi_cap, dpsi)
            r1 = np.where(sat, r_cap, r1)
            y1 = np.where(sat, r_cap * self._y_cap_factor, y1)
            on[...] = np.where(stay, on, np.where(sat, s, 0.0))
        else:
            on[...] = np.where(stay, on, 0.0)
        self._any_on = bool(on.any())
        return r1, dpsi, y1
