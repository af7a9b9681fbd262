"""Propulsion and rudder-drag energy model.

Brake power of vessel i at speed through water U (m/s) and rudder angle δ (rad)::

    P(U, δ) = (R_hull(U) + R_rudder(δ, U)) · U / η_D
    R_hull(U) = c₁ U + c₂ U²                 (N)
    R_rudder(δ, U) = c_δ δ² U²               (N)

``c₁`` (``resistance_linear``, N·s/m), ``c₂`` (``resistance_quadratic``, N·s²/m²), ``c_δ``
(``rudder_drag``, N·s²/(m²·rad²)) and the propulsive efficiency η_D (``propulsive_efficiency``) are
fields of :class:`~sb3_colregs.world.vessel.VesselParams`; their per-class values and derivations are
in :mod:`sb3_colregs.world.vessel`. The helpers below give the standard formulas they come from:

- :func:`ittc57_friction`: ITTC-1957 model–ship correlation line C_F = 0.075 / (log₁₀ Re − 2)².
- :func:`quadratic_resistance_coefficient`: c₂ = ½ ρ S C_T with C_T = (1 + k) C_F + C_A (ITTC-1978
  form-factor method without wave resistance, which is small at Froude numbers below ~0.2).
- :func:`rudder_drag_coefficient`: the induced drag of a rudder of area A and effective aspect
  ratio Λ, C_D,i = C_L² / (π Λ) with the lifting-line slope C_L = C_Lα δ, C_Lα = 2πΛ / (Λ + 2),
  i.e. c_δ = ½ ρ A C_Lα² / (π Λ). The rudder's profile (zero-lift) drag is part of R_hull. Beyond
  stall (~35°) the δ² law overestimates the lift and thus the drag: it is an upper estimate there.

:class:`EnergyMeter` integrates P over simulation steps with the rectangle rule on the values it is
given (the state at the end of the step), which is exact for piecewise-constant speed and rudder.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # imported for annotations only: vessel.py imports this module at run time
    from sb3_colregs.world.dynamics import VesselBatch
    from sb3_colregs.world.vessel import VesselParams

#: Sea-water density (kg/m³) at 15 °C (ITTC-2011 fresh/sea water tables).
RHO_SEA: float = 1025.0
#: Kinematic viscosity of sea water (m²/s) at 15 °C (ITTC-2011).
NU_SEA: float = 1.1883e-6


def ittc57_friction(reynolds: float) -> float:
    """ITTC-1957 frictional resistance coefficient.

    :param reynolds: Reynolds number U L / ν (> 100, where log₁₀ Re > 2).
    :return: C_F = 0.075 / (log₁₀ Re − 2)².
    """
    if not math.isfinite(reynolds) or reynolds <= 100.0:
        raise ValueError(f"reynolds must be a finite number > 100, got {reynolds}")
    return 0.075 / (math.log10(reynolds) - 2.0) ** 2


def quadratic_resistance_coefficient(
    wetted_surface: float,
    length: float,
    speed: float,
    form_factor: float = 0.2,
    correlation_allowance: float = 4.0e-4,
    rho: float = RHO_SEA,
    nu: float = NU_SEA,
) -> float:
    """c₂ = ½ ρ S C_T of a displacement hull, with C_T frozen at ``speed``.

    :param wetted_surface: wetted surface S (m²).
    :param length: waterline length L (m), for the Reynolds number.
    :param speed: speed (m/s) at which C_F is evaluated.
    :param form_factor: k in (1 + k) C_F.
    :param correlation_allowance: C_A.
    :param rho: water density (kg/m³).
    :param nu: kinematic viscosity (m²/s).
    :return: c₂ in N·s²/m², such that R_hull(U) ≈ c₂ U² near ``speed``.
    """
    c_t = (1.0 + form_factor) * ittc57_friction(speed * length / nu) + correlation_allowance
    return 0.5 * rho * wetted_surface * c_t


def rudder_drag_coefficient(area: float, aspect_ratio: float, rho: float = RHO_SEA) -> float:
    """Induced-drag coefficient c_δ of a rudder: R_rudder = c_δ δ² U².

    :param area: rudder area A (m²).
    :param aspect_ratio: effective aspect ratio Λ (span² / area, doubled by the hull's mirror effect).
    :param rho: water density (kg/m³).
    :return: c_δ = ½ ρ A C_Lα² / (π Λ) with C_Lα = 2πΛ / (Λ + 2), in N·s²/(m²·rad²).
    """
    if area <= 0.0 or aspect_ratio <= 0.0:
        raise ValueError(f"area and aspect_ratio must be > 0, got {area}, {aspect_ratio}")
    c_l_alpha = 2.0 * math.pi * aspect_ratio / (aspect_ratio + 2.0)
    return 0.5 * rho * area * c_l_alpha**2 / (math.pi * aspect_ratio)


def brake_power(params: VesselParams, speed: float | np.ndarray, rudder: float | np.ndarray) -> np.ndarray:
    """Brake power P(U, δ) in W (see the module docstring); negative speeds are treated as |U|.

    :param params: the vessel class.
    :param speed: speed through water U (m/s).
    :param rudder: rudder angle δ (rad).
    :return: P in W, broadcast shape of ``speed`` and ``rudder``.
    """
    u = np.abs(np.asarray(speed, dtype=np.float64))
    d = np.asarray(rudder, dtype=np.float64)
    resistance = params.resistance_linear * u + (params.resistance_quadratic + params.rudder_drag * d * d) * u * u
    return resistance * u / params.propulsive_efficiency


class EnergyMeter:
    """Accumulates the propulsion energy of a fixed set of vessels over simulation steps.

    :param params: one :class:`VesselParams` per vessel (the same order as the fleet's rows).
    """

    def __init__(self, params: Sequence[VesselParams]) -> None:
        if len(params) == 0:
            raise ValueError("params must name at least one vessel")
        self.params = tuple(params)
        self.n = len(self.params)
        self._c1 = np.array([p.resistance_linear for p in self.params])
        self._c2 = np.array([p.resistance_quadratic for p in self.params])
        self._cd = np.array([p.rudder_drag for p in self.params])
        self._inv_eta = np.array([1.0 / p.propulsive_efficiency for p in self.params])
        self.energy_j = np.zeros(self.n)
        self.elapsed = 0.0

    def power(self, speed: np.ndarray, rudder: np.ndarray) -> np.ndarray:
        """Brake power (W) of every vessel.

        :param speed: (n,) speeds through water (m/s).
        :param rudder: (n,) rudder angles (rad).
        :return: (n,) powers in W (a fresh array).
        """
        u = np.abs(speed)
        return (self._c1 * u + (self._c2 + self._cd * rudder * rudder) * u * u) * u * self._inv_eta

    def update(
        self, fleet_or_speed: VesselBatch | np.ndarray, rudder: np.ndarray | None = None, dt: float = 1.0
    ) -> np.ndarray:
        """Add P·dt for one step.

        :param fleet_or_speed: a :class:`~sb3_colregs.world.dynamics.VesselBatch` (its ``speed`` and
            ``rudder`` are used) or an (n,) array of speeds through water (m/s).
        :param rudder: (n,) rudder angles (rad); required with a speed array, ignored with a fleet
            unless given (then it overrides the fleet's rudder).
        :param dt: step length (s), > 0.
        :return: (n,) energy of this step in J (a fresh array).
        """
        if hasattr(fleet_or_speed, "speed"):
            speed = fleet_or_speed.speed
            if rudder is None:
                rudder = fleet_or_speed.rudder
        else:
            speed = np.asarray(fleet_or_speed, dtype=np.float64)
            if rudder is None:
                raise ValueError("rudder is required when fleet_or_speed is a speed array")
        rudder = np.asarray(rudder, dtype=np.float64)
        if speed.shape != (self.n,) or rudder.shape != (self.n,):
            raise ValueError(
                f"speed and rudder must have shape ({self.n},), got {speed.shape} and {rudder.shape}"
            )
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt must be a finite number > 0, got {dt}")
        step = self.power(speed, rudder) * dt
        if not np.isfinite(step).all():
            raise ValueError("speed and rudder must be finite")
        self.energy_j += step
        self.elapsed += dt
        return step

    @property
    def energy_mj(self) -> np.ndarray:
        """(n,) accumulated energy in MJ (a fresh array)."""
        return self.energy_j * 1.0e-6

    def reset(self) -> None:
        """Zero the accumulated energy and time."""
        self.energy_j[:] = 0.0
        self.elapsed = 0.0
