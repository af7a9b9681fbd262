"""Vectorised heading autopilot: PD (+ optional I) with gains from Nomoto pole placement.

For the first-order Nomoto model ``T r' + r = K δ`` (second-order models use the equivalent
T = T1 + T2 − T3, ``docs/reference/vessels.md``) and the control law

    δ_c = sat(Kp ψ̃ − Kd r + Ki ∫ψ̃ dt, ±δ_max),   ψ̃ = wrap_to_pi(ψ_d − ψ),

the closed loop without the integral is ``T ψ'' + (1 + K Kd) ψ' + K Kp ψ = K Kp ψ_d``. Placing its
poles at natural frequency ω_n and relative damping ζ gives (Fossen, *Handbook of Marine Craft
Hydrodynamics and Motion Control*, 2011, ch. 15, PID pole placement for the Nomoto model)

    Kp = T ω_n² / K,   Kd = (2 ζ ω_n T − 1) / K,   Ki = Kp ω_n / 10 (Fossen's rule of thumb).

Because the derivative acts on r (not on ψ̃), the closed loop has no zero: a small step (rudder and
turn rate unsaturated) overshoots by exp(−π ζ / √(1 − ζ²)) for ζ < 1 and not at all for ζ ≥ 1, and
the error stays below the envelope e^(−ζ ω_n t)/√(1 − ζ²) of the step.

ω_n defaults to ``bandwidth / T`` (``bandwidth`` = 3: the closed loop is three times faster than the
open-loop yaw time constant, well below the fast pole 1/T2 and the rudder servo). With this
dimensionless choice the gains of a speed-scaled vessel (K ∝ U, T ∝ 1/U) schedule as Kp = const,
Kd ∝ 1/U, Ki ∝ U, which :meth:`HeadingAutopilot.rudder` applies at the vessel's current speed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sb3_colregs.world.dynamics import SPEED_SCALING_FLOOR, VesselBatch
from sb3_colregs.world.vessel import VesselParams


@dataclass(frozen=True)
class AutopilotConfig:
    """Design parameters of :class:`HeadingAutopilot`.

    :param zeta: relative damping ζ of the closed loop, in (0, 2].
    :param bandwidth: ω_n T (dimensionless), in (0.5/ζ, 20]: Kd >= 0 needs ω_n T >= 1/(2ζ).
    :param omega_n: fixed natural frequency ω_n (rad/s) for every vessel instead of ``bandwidth``/T;
        None (default) or > 0.
    :param integral: add the integral term (with conditional integration as anti-windup).
    :param ki_factor: Ki = ki_factor · ω_n · Kp, in (0, 1]; Fossen's rule of thumb is 0.1.
    """

    zeta: float = 1.0
    bandwidth: float = 3.0
    omega_n: float | None = None
    integral: bool = False
    ki_factor: float = 0.1

    def __post_init__(self) -> None:
        if not (isinstance(self.zeta, (int, float)) and 0.0 < self.zeta <= 2.0):
            raise ValueError(f"AutopilotConfig.zeta must be in (0, 2], got {self.zeta!r}")
        lo = 0.5 / self.zeta
        if not (isinstance(self.bandwidth, (int, float)) and lo <= self.bandwidth <= 20.0):
            raise ValueError(
                f"AutopilotConfig.bandwidth must be in [1/(2ζ) = {lo:g}, 20], got {self.bandwidth!r}"
            )
        if self.omega_n is not None and not (
            isinstance(self.omega_n, (int, float)) and math.isfinite(self.omega_n) and self.omega_n > 0.0
        ):
            raise ValueError(f"AutopilotConfig.omega_n must be None or a finite number > 0, got {self.omega_n!r}")
        if not isinstance(self.integral, bool):
            raise ValueError(f"AutopilotConfig.integral must be a bool, got {self.integral!r}")
        if not (isinstance(self.ki_factor, (int, float)) and 0.0 < self.ki_factor <= 1.0):
            raise ValueError(f"AutopilotConfig.ki_factor must be in (0, 1], got {self.ki_factor!r}")


class HeadingAutopilot:
    """Heading autopilot for k vessels (see the module docstring for the law and the gains).

    :param params: one :class:`VesselParams` per controlled vessel.
    :param config: design parameters; default :class:`AutopilotConfig`.
    """

    def __init__(self, params: Sequence[VesselParams], config: AutopilotConfig | None = None) -> None:
        params = tuple(params)
        if len(params) == 0:
            raise ValueError("params must name at least one vessel")
        self.params = params
        self.config = config or AutopilotConfig()
        self.k = len(params)
        arr = np.array
        self._K_ref = arr([p.K for p in params], dtype=np.float64)
        self._T_ref = arr([p.T_equivalent for p in params], dtype=np.float64)
        self._inv_u_ref = arr([1.0 / p.U_ref for p in params], dtype=np.float64)
        self._scaled = arr([p.speed_scaling for p in params], dtype=bool)
        self._any_scaled = bool(self._scaled.any())
        self._delta_max = arr([p.delta_max for p in params], dtype=np.float64)
        self._delta_min = -self._delta_max
        self.integral = np.zeros(self.k)
        self.kp, self.kd, self.ki = self.gains(np.ones(self.k))
        # Gains of the last speeds seen (targets mostly hold their speed: the schedule is recomputed on change).
        self._gain_key = b""
        self._gain_cache = (self.kp, self.kd, self.ki)

    def gains(self, ratio: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Gains (Kp, Kd, Ki) at speed ratios U/U_ref (ignored for vessels without speed scaling).

        :param ratio: (k,) speed ratios.
        :return: three (k,) arrays: Kp (rad/rad), Kd (rad·s/rad), Ki (rad/(rad·s)).
        """
        cfg = self.config
        q = np.where(self._scaled, np.maximum(ratio, SPEED_SCALING_FLOOR), 1.0)
        K = self._K_ref * q
        T = self._T_ref / q
        wn = cfg.bandwidth / T if cfg.omega_n is None else np.full(self.k, float(cfg.omega_n))
        kp = T * wn * wn / K
        kd = (2.0 * cfg.zeta * wn * T - 1.0) / K
        ki = cfg.ki_factor * wn * kp if cfg.integral else np.zeros(self.k)
        return kp, kd, ki

    @property
    def omega_n(self) -> np.ndarray:
        """(k,) design natural frequencies ω_n (rad/s) at U_ref."""
        cfg = self.config
        return self.config.bandwidth / self._T_ref if cfg.omega_n is None else np.full(self.k, float(cfg.omega_n))

    def rudder(
        self, heading_cmd: np.ndarray, fleet: VesselBatch, dt: float = 1.0, rows: slice | np.ndarray | None = None
    ) -> np.ndarray:
        """Rudder commands for the controlled vessels.

        :param heading_cmd: (k,) desired headings ψ_d (rad).
        :param fleet: the vessel batch holding the controlled vessels.
        :param dt: control period (s), > 0, used by the integral term.
        :param rows: which rows of ``fleet`` are the k controlled vessels; default rows 1..k (the
            targets, row 0 being the own ship) when ``fleet.n > k``, else rows 0..k−1.
        :return: (k,) rudder commands (rad) in [−δ_max, δ_max] (a fresh array).
        """
        if rows is None:
            rows = slice(1, 1 + self.k) if fleet.n > self.k else slice(0, self.k)
        psi = fleet.heading[rows]
        r = fleet.yaw_rate[rows]
        heading_cmd = np.asarray(heading_cmd, dtype=np.float64)
        if heading_cmd.shape != (self.k,) or psi.shape != (self.k,):
            raise ValueError(
                f"heading_cmd and the selected fleet rows must have shape ({self.k},), got {heading_cmd.shape} "
                f"and {psi.shape}"
            )
        # sum() of a short list is ~10x cheaper than np.isfinite(...).all() and is non-finite iff an entry is
        total = sum(heading_cmd.tolist()) if self.k <= 64 else float(heading_cmd.sum())
        if not math.isfinite(total) and not np.isfinite(heading_cmd).all():
            raise ValueError("heading_cmd must be finite")
        err = heading_cmd - psi
        err += math.pi
        err %= 2.0 * math.pi
        err -= math.pi
        if self._any_scaled:
            speed = fleet.speed[rows]
            key = speed.tobytes()
            if key != self._gain_key:
                self._gain_cache = self.gains(speed * self._inv_u_ref)
                self._gain_key = key
            kp, kd, ki = self._gain_cache
        else:
            kp, kd, ki = self.kp, self.kd, self.ki
        cmd = kp * err
        cmd -= kd * r
        if self.config.integral:
            if not (math.isfinite(dt) and dt > 0.0):
                raise ValueError(f"dt must be a finite number > 0, got {dt}")
            # conditional integration: freeze the integrator while the rudder is saturated
            unsaturated = np.abs(cmd + ki * self.integral) < self._delta_max
            self.integral += np.where(unsaturated, err * dt, 0.0)
            cmd += ki * self.integral
        np.maximum(cmd, self._delta_min, out=cmd)  # np.clip's Python-level dispatch costs ~3 µs more
        return np.minimum(cmd, self._delta_max, out=cmd)

    def reset(self) -> None:
        """Zero the integrators."""
        self.integral[:] = 0.0
