"""Steering helpers shared by the classical controllers: a Nomoto heading controller and the LOS look-ahead point.

:class:`HeadingController` turns a heading command into a rudder command that respects the vessel's
turn-rate cap and rudder limit. It is a cascade designed on the first-order Nomoto model
``T r' + r = K δ`` (``docs/reference/vessels.md``; a second-order model is represented by its first-order
equivalent ``T = T1 + T2 − T3``):

- outer loop: desired turn rate ``r_d = sat(wrap(ψ_d − ψ) / τ_ψ, ±r_cap)``, so the heading converges
  as a first-order lag with time constant τ_ψ and the command never asks for more than the cap;
- inner loop: ``δ = sat(r_d / K + (T / K)(r_d − r) / τ_r, ±δ_max)``: the steady-state rudder of r_d
  plus a proportional rate correction. On the linear model the closed rate loop is
  ``r' = (r_d − r)(1/T + 1/τ_r)``, a first-order lag of time constant ``τ_r T / (T + τ_r)`` ≤ τ_r with
  unit gain, so the cascade is well damped when τ_ψ ≥ 3 τ_r (the default).

Defaults: ``τ_r = max(1 s, T/4)`` and ``τ_ψ = 3 τ_r``: 2.5 s and 7.6 s for the Viknes 830 (T = 10.1 s),
27 s and 80 s for the Mariner (T = 107 s). With ``speed_scaling`` K, T and the cap follow the speed
(``VesselParams.nomoto``). Everything is vectorised, so DWA rollouts steer M clones in one call.

:func:`lookahead_point` is line-of-sight guidance on the D* Lite route: the route point ``distance``
metres beyond the own ship's along-track progress (the Coordinator's projection on its route).
"""

from __future__ import annotations

import math

import numpy as np

from sb3_colregs.units import wrap_to_pi
from sb3_colregs.world.vessel import VesselParams

#: Lower bound of the speed (fraction of U_ref) used to evaluate speed-scaled Nomoto constants.
_MIN_SPEED_FRACTION = 0.1
#: m/s: below this speed over ground the course is undefined, and a course command steers the heading instead.
STILL_SPEED = 0.3


def course_over_ground(heading: float, v_north: float, v_east: float) -> float:
    """The course over ground (rad) of a ground velocity, or the heading when the ship is nearly still.

    :param heading: ψ (rad), returned below :data:`STILL_SPEED`.
    :param v_north: ground velocity north (m/s).
    :param v_east: ground velocity east (m/s).
    """
    if math.hypot(v_north, v_east) > STILL_SPEED:
        return math.atan2(v_east, v_north)
    return heading


def heading_for_course(course: float, heading: float, v_north: float, v_east: float) -> float:
    """The heading command that makes good a course over ground: ψ + wrap(χ_c − χ), which keeps the present
    drift angle χ − ψ (current, sideslip); the course itself when the ship is nearly still.

    :param course: χ_c, the course over ground to make good (rad).
    :param heading: ψ (rad).
    :param v_north: ground velocity north (m/s).
    :param v_east: ground velocity east (m/s).
    """
    if math.hypot(v_north, v_east) > STILL_SPEED:
        return heading + float(wrap_to_pi(course - math.atan2(v_east, v_north)))
    return course


class HeadingController:
    """Cascade heading → turn-rate → rudder controller for a Nomoto vessel (module docstring).

    :param params: the vessel's parameters.
    :param rate_time_constant: τ_r in s (> 0); default ``max(1, T/4)``.
    :param heading_time_constant: τ_ψ in s (> 0); default ``3 τ_r``.
    """

    def __init__(
        self,
        params: VesselParams,
        rate_time_constant: float | None = None,
        heading_time_constant: float | None = None,
    ) -> None:
        if not isinstance(params, VesselParams):
            raise ValueError(f"params: must be a VesselParams, got {type(params).__name__}")
        self.params = params
        t_eq = params.T_equivalent
        tau_r = max(1.0, 0.25 * t_eq) if rate_time_constant is None else rate_time_constant
        tau_psi = 3.0 * tau_r if heading_time_constant is None else heading_time_constant
        for name, v in (("rate_time_constant", tau_r), ("heading_time_constant", tau_psi)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name}: must be a finite number > 0 (s), got {v!r}")
        self.tau_r = float(tau_r)
        self.tau_psi = float(tau_psi)
        self._t_eq = t_eq

    def constants(self, speed: float | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(K, T, r_cap) at the given speed(s) through water (speed scaling applied when the class has it).

        :param speed: U in m/s (scalar or array).
        :return: K (1/s), first-order equivalent T (s), turn-rate cap (rad/s), broadcast to ``speed``'s shape.
        """
        p = self.params
        u = np.asarray(speed, dtype=np.float64)
        if not p.speed_scaling:
            ones = np.ones_like(u)
            return p.K * ones, self._t_eq * ones, p.r_max * ones
        q = np.maximum(u, _MIN_SPEED_FRACTION * p.U_ref) / p.U_ref
        return p.K * q, self._t_eq / q, p.r_max * q

    def rudder(
        self,
        heading_cmd: float | np.ndarray,
        heading: float | np.ndarray,
        yaw_rate: float | np.ndarray,
        speed: float | np.ndarray,
    ) -> np.ndarray:
        """Rudder command(s) in rad, within ±δ_max.

        :param heading_cmd: ψ_d (rad).
        :param heading: ψ (rad).
        :param yaw_rate: r (rad/s).
        :param speed: U through water (m/s).
        :return: δ_c, array broadcast over the inputs.
        """
        k, t, cap = self.constants(speed)
        err = wrap_to_pi(np.asarray(heading_cmd, dtype=np.float64) - heading)
        r_d = np.clip(err / self.tau_psi, -cap, cap)
        delta = (r_d + (t / self.tau_r) * (r_d - yaw_rate)) / k
        dmax = self.params.delta_max
        return np.clip(delta, -dmax, dmax)

    def course_rudder(self, course: float, heading: float, yaw_rate: float, speed: float, v_north: float,
                      v_east: float) -> float:
        """The rudder command (rad) that makes good a course over ground: :meth:`rudder` of
        :func:`heading_for_course`'s heading command (the course loop of the COLREGs expert and of the env's
        ``action="course"``).

        :param course: χ_c (rad).
        :param heading: ψ (rad).
        :param yaw_rate: r (rad/s).
        :param speed: U through water (m/s).
        :param v_north: ground velocity north (m/s).
        :param v_east: ground velocity east (m/s).
        """
        heading_cmd = heading_for_course(course, heading, v_north, v_east)
        return float(self.rudder(heading_cmd, heading, yaw_rate, speed))


def lookahead_point(route: np.ndarray, along_track: float, distance: float) -> np.ndarray:
    """Point ``distance`` m further along the route than the own ship's progress (line-of-sight guidance).

    :param route: (k, 2) route waypoints (north, east), k >= 1, from ``Coordinator.route``.
    :param along_track: the own ship's progress along the route (m), ``Guidance.along_track``.
    :param distance: look-ahead distance (m), >= 0.
    :return: (2,) the route point at arc length ``min(along_track + distance, route length)``.
    """
    wp = np.asarray(route, dtype=np.float64).reshape(-1, 2)
    if wp.shape[0] == 0:
        raise ValueError("route: need at least one waypoint")
    if not distance >= 0.0:
        raise ValueError(f"distance: must be >= 0 (m), got {distance!r}")
    seg = np.diff(wp, axis=0)
    cum = np.concatenate(([0.0], np.cumsum(np.hypot(seg[:, 0], seg[:, 1]))))
    s = min(max(float(along_track), 0.0) + float(distance), float(cum[-1]))
    return np.array([np.interp(s, cum, wp[:, 0]), np.interp(s, cum, wp[:, 1])])
