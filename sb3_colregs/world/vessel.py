"""Vessel classes: Nomoto manoeuvring parameters, actuator limits and energy coefficients.

Model (``docs/reference/vessels.md``): second-order Nomoto yaw dynamics
``T1 T2 r'' + (T1 + T2) r' + r = K (δ + T3 δ')`` (first order when ``T2 = T3 = 0``), rudder servo
``δ' = sat((sat(δ_c, ±δ_max) − δ)/T_δ, ±δ'_max)``, turn-rate cap ``r_max`` and first-order surge
``U' = sat((U_c − U)/T_U, −decel_max, accel_max)``. With ``speed_scaling`` the Nomoto constants follow
``K = K' U / L`` and ``T_i = T_i' L / U`` (Nomoto's non-dimensional form, docs/reference/vessels.md), i.e. the
constants given are those at ``U_ref``; the turn-rate cap then scales with U as well (a constant
minimum turning radius U_ref / r_max, as for a displacement ship). The dynamics are integrated by
:class:`sb3_colregs.world.dynamics.VesselBatch`; the energy model is :mod:`sb3_colregs.world.energy`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sb3_colregs.units import KNOT
from sb3_colregs.world.energy import RHO_SEA, quadratic_resistance_coefficient, rudder_drag_coefficient


@dataclass(frozen=True)
class VesselParams:
    """Manoeuvring, actuator and energy parameters of one vessel class (SI units, radians).

    :param name: class name (a key of :data:`VESSEL_CLASSES` for the built-in ones).
    :param length: length L (m), > 0.
    :param beam: beam B (m), > 0.
    :param K: Nomoto gain K (1/s) at ``U_ref``, > 0.
    :param T1: Nomoto time constant T1 (s) at ``U_ref``, > 0 (the slow pole).
    :param T2: Nomoto time constant T2 (s) at ``U_ref``, 0 <= T2 <= T1 (0: first-order model).
    :param T3: Nomoto zero T3 (s) at ``U_ref``, >= 0 (must be 0 when T2 = 0).
    :param U_ref: speed (m/s) at which K and T_i are given, > 0.
    :param delta_max: rudder angle limit δ_max (rad), in (0, π/2].
    :param delta_rate_max: rudder rate limit δ'_max (rad/s), > 0 (``math.inf``: unlimited).
    :param T_delta: rudder servo time constant T_δ (s), >= 0 (0: pure rate limit).
    :param r_max: turn-rate cap (rad/s) at ``U_ref``, > 0.
    :param U_min: lowest speed command (m/s), >= 0.
    :param U_max: highest speed command (m/s), >= U_min and > 0.
    :param T_U: surge time constant (s), > 0.
    :param accel_max: acceleration limit (m/s²), > 0 (``math.inf``: unlimited).
    :param decel_max: deceleration limit (m/s², positive number), > 0 (``math.inf``: unlimited).
    :param speed_scaling: scale K, T_i and r_max with the speed through water (see module docstring).
    :param mass: displacement mass (kg), > 0.
    :param resistance_linear: hull resistance coefficient c₁ (N·s/m), >= 0.
    :param resistance_quadratic: hull resistance coefficient c₂ (N·s²/m²), >= 0.
    :param rudder_drag: rudder drag coefficient c_δ (N·s²/(m²·rad²)), >= 0.
    :param propulsive_efficiency: η_D in (0, 1].
    """

    name: str
    length: float
    beam: float
    K: float
    T1: float
    T2: float
    T3: float
    U_ref: float
    delta_max: float
    delta_rate_max: float
    T_delta: float
    r_max: float
    U_min: float
    U_max: float
    T_U: float
    accel_max: float
    decel_max: float
    speed_scaling: bool
    mass: float
    resistance_linear: float
    resistance_quadratic: float
    rudder_drag: float
    propulsive_efficiency: float

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"VesselParams.name must be a non-empty string, got {self.name!r}")
        positive = ("length", "beam", "K", "T1", "U_ref", "r_max", "U_max", "T_U", "mass")
        non_negative = ("T2", "T3", "T_delta", "U_min", "resistance_linear", "resistance_quadratic",
                        "rudder_drag")
        positive_or_inf = ("delta_rate_max", "accel_max", "decel_max")
        for field_name in positive + non_negative + positive_or_inf:
            value = getattr(self, field_name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or math.isnan(value):
                raise ValueError(f"VesselParams.{field_name} must be a real number, got {value!r}")
            if math.isinf(value) and field_name not in positive_or_inf:
                raise ValueError(f"VesselParams.{field_name} must be finite, got {value}")
        for field_name in positive + positive_or_inf:
            if getattr(self, field_name) <= 0.0:
                raise ValueError(f"VesselParams.{field_name} must be > 0, got {getattr(self, field_name)}")
        for field_name in non_negative:
            if getattr(self, field_name) < 0.0:
                raise ValueError(f"VesselParams.{field_name} must be >= 0, got {getattr(self, field_name)}")
        if not 0.0 < self.delta_max <= math.pi / 2:
            raise ValueError(f"VesselParams.delta_max must be in (0, π/2] rad, got {self.delta_max}")
        if self.T2 > self.T1:
            raise ValueError(
                f"VesselParams.T2 must be in [0, T1 = {self.T1}] (T1 is the slow pole), got {self.T2}"
            )
        if self.T2 == 0.0 and self.T3 != 0.0:
            raise ValueError(f"VesselParams.T3 must be 0 when T2 = 0 (first-order model), got {self.T3}")
        if self.U_min > self.U_max:
            raise ValueError(f"VesselParams.U_min must be in [0, U_max = {self.U_max}], got {self.U_min}")
        if not isinstance(self.speed_scaling, bool):
            raise ValueError(f"VesselParams.speed_scaling must be a bool, got {self.speed_scaling!r}")
        eta = self.propulsive_efficiency
        if isinstance(eta, bool) or not isinstance(eta, (int, float)) or not 0.0 < eta <= 1.0:
            raise ValueError(f"VesselParams.propulsive_efficiency must be in (0, 1], got {eta!r}")

    @property
    def is_first_order(self) -> bool:
        """True for a first-order Nomoto model (T2 = T3 = 0)."""
        return self.T2 == 0.0

    @property
    def T_equivalent(self) -> float:
        """First-order equivalent time constant T = T1 + T2 − T3 (s) at ``U_ref`` (docs/reference/vessels.md)."""
        return self.T1 + self.T2 - self.T3

    def nomoto(self, speed: float) -> tuple[float, float, float, float]:
        """Nomoto constants (K, T1, T2, T3) at a speed through water.

        :param speed: U (m/s), > 0 when ``speed_scaling``.
        :return: (K, T1, T2, T3) at U (unchanged without ``speed_scaling``).
        """
        if not self.speed_scaling:
            return self.K, self.T1, self.T2, self.T3
        if not speed > 0.0:
            raise ValueError(f"speed must be > 0 for a speed-scaled model, got {speed}")
        q = speed / self.U_ref
        return self.K * q, self.T1 / q, self.T2 / q, self.T3 / q

    @property
    def turning_radius(self) -> float:
        """Steady turning radius U_ref / r_max (m) at the turn-rate cap."""
        return self.U_ref / self.r_max


# --- Viknes 830 ("Telemetron") own-ship USV --------------------------------------------------------------
# Source: NTNU colav-simulator TelemetronParams (Loe 2008; docs/reference/vessels.md): L 8.45 m, B 2.71 m,
# m = 3980 kg, rigid-body yaw inertia I_z = 19703 kg·m², yaw damping N(r) = 1281 r + 3224 r³ N·m,
# lateral force limit ±645 N at the rudder lever l_r = 4 m, surge thrust −6550…13100 N, surge damping
# X(u) = 50 u + 135 u² N, r_max = 15°/s. That 3-DOF model has diagonal mass and damping matrices, so its
# yaw is decoupled from sway and its linearisation is exactly first order (T2 = T3 = 0):
#   T = I_z / (∂N/∂r at r_max) = 19703 / (1281 + 3·3224·r_max²) = 10.1 s      (in the 6–15 s range)
#   K δ_max = N_max / (∂N/∂r at r_max) = 2580 / 1944 = 1.33 rad/s
# With δ_max = 30° this gives K = 2.53 s⁻¹: full rudder reaches the 15°/s cap after 2.2 s (the
# Telemetron model needs 2.4 s from rest), rudder angles above ~6° saturate the turn rate, and the
# steady turning radius U / r_max is 19 m (2.3 L) at 5 m/s and 38 m at 10 m/s. The speed-independent
# constants follow the NTNU kinematic models (no speed scaling for a planing hull).
# δ'_max = 20°/s (hydraulic outboard steering, hard over to hard over in 3 s) is our assumption; the
# Telemetron model has no rudder. T_U = 5 s is the NTNU kinematic default (docs/reference/vessels.md);
# accel/decel limits are the thrust limits over the mass (13100/3980, 6550/3980). Energy: c₁ = 50, c₂ = 135 from the
# Telemetron surge damping; η_D = 0.5 (typical of planing craft; assumption) ⇒ 280 kW at 10 m/s.
# Rudder: area L·T/60 with draft T = 0.5 m, Λ = 1.5 (assumptions).
_VIKNES_DELTA_MAX = math.radians(30.0)
_VIKNES_R_MAX = math.radians(15.0)
_VIKNES_YAW_DAMPING = 1281.0 + 3.0 * 3224.0 * _VIKNES_R_MAX**2

VIKNES_830 = VesselParams(
    name="viknes830",
    length=8.45,
    beam=2.71,
    K=(645.0 * 4.0 / _VIKNES_YAW_DAMPING) / _VIKNES_DELTA_MAX,
    T1=19703.0 / _VIKNES_YAW_DAMPING,
    T2=0.0,
    T3=0.0,
    U_ref=5.0,
    delta_max=_VIKNES_DELTA_MAX,
    delta_rate_max=math.radians(20.0),
    T_delta=0.0,
    r_max=_VIKNES_R_MAX,
    U_min=0.0,
    U_max=10.0,
    T_U=5.0,
    accel_max=13100.0 / 3980.0,
    decel_max=6550.0 / 3980.0,
    speed_scaling=False,
    mass=3980.0,
    resistance_linear=50.0,
    resistance_quadratic=135.0,
    rudder_drag=rudder_drag_coefficient(area=8.45 * 0.5 / 60.0, aspect_ratio=1.5),
    propulsive_efficiency=0.5,
)

# --- Mariner-class cargo ship ------------------------------------------------------------------------------
# Source: Fossen MSS toolbox mariner.m / exNomoto.m (Chislett & Strøm-Tejsen 1965; docs/reference/vessels.md):
# L = 160.93 m, U0 = 15 kn, K = 0.185 s⁻¹, T1 = 118 s, T2 = 7.8 s, T3 = 18.5 s (K' 3.86, T1' 5.66,
# T2' 0.37, T3' 0.89 ⇒ speed scaling), δ_max = 40°, δ'_max = 5°/s; mariner.m's servo is
# δ' = sat(δ_c − δ, δ'_max), i.e. T_δ = 1 s. Non-dimensional mass m' = 798e-5 and surge added mass
# X_u̇' = −42e-5 (mariner.m, scaled by ½ρL³). B = 23.17 m, draft 8.23 m (Mariner principal dimensions).
# r_max: K δ must not be extrapolated: the full nonlinear model turns at only ~0.62°/s at 35° rudder
# (docs/reference/vessels.md), so the linear model is capped there (K δ reaches the cap at 3.4° rudder). Without the
# speed loss of a real hard turn the steady radius is U0 / r_max = 713 m (the nonlinear model: ~556 m
# after losing ~20 % speed).
# Speeds: U_max = 20 kn (the Mariner class's design service speed). Surge: linearised resistance,
# T_U = (m + m_a) / (2 c₂ U0) ≈ 230 s; accel_max = spare thrust at U0 of an engine sized for U_max,
# c₂ (U_max² − U0²) / (m + m_a); decel_max = (50 % astern thrust + R(U0)) / (m + m_a) (assumption).
# Energy: c₂ = ½ ρ S C_T with the Mumford wetted surface S = L (1.7 T + C_B B), C_B = 0.6 (assumption),
# C_T = 1.2 C_F(ITTC-57 at U0) + 4e-4 (form factor k = 0.2, C_A = 4e-4, wave resistance neglected at
# Fn 0.19), η_D = 0.65 ⇒ 3.6 MW at 15 kn. Rudder: area L T / 60, Λ = 1.5 (typical; assumption).
_MARINER_L = 160.93
_MARINER_DRAFT = 8.23
_MARINER_BEAM = 23.17
_MARINER_U0 = 15.0 * KNOT
_MARINER_UMAX = 20.0 * KNOT
_HALF_RHO_L3 = 0.5 * RHO_SEA * _MARINER_L**3
_MARINER_MASS = 798e-5 * _HALF_RHO_L3
_MARINER_SURGE_MASS = (798e-5 + 42e-5) * _HALF_RHO_L3
_MARINER_C2 = quadratic_resistance_coefficient(
    wetted_surface=_MARINER_L * (1.7 * _MARINER_DRAFT + 0.6 * _MARINER_BEAM),
    length=_MARINER_L,
    speed=_MARINER_U0,
)

MARINER = VesselParams(
    name="mariner",
    length=_MARINER_L,
    beam=_MARINER_BEAM,
    K=0.185,
    T1=118.0,
    T2=7.8,
    T3=18.5,
    U_ref=_MARINER_U0,
    delta_max=math.radians(40.0),
    delta_rate_max=math.radians(5.0),
    T_delta=1.0,
    r_max=math.radians(0.62),
    U_min=0.0,
    U_max=_MARINER_UMAX,
    T_U=_MARINER_SURGE_MASS / (2.0 * _MARINER_C2 * _MARINER_U0),
    accel_max=_MARINER_C2 * (_MARINER_UMAX**2 - _MARINER_U0**2) / _MARINER_SURGE_MASS,
    decel_max=(0.5 * _MARINER_C2 * _MARINER_UMAX**2 + _MARINER_C2 * _MARINER_U0**2) / _MARINER_SURGE_MASS,
    speed_scaling=True,
    mass=_MARINER_MASS,
    resistance_linear=0.0,
    resistance_quadratic=_MARINER_C2,
    rudder_drag=rudder_drag_coefficient(area=_MARINER_L * _MARINER_DRAFT / 60.0, aspect_ratio=1.5),
    propulsive_efficiency=0.65,
)

#: Built-in vessel classes by name.
VESSEL_CLASSES: dict[str, VesselParams] = {"viknes830": VIKNES_830, "mariner": MARINER}


def get_vessel_class(name: str) -> VesselParams:
    """Look up a built-in vessel class.

    :param name: a key of :data:`VESSEL_CLASSES` (case-insensitive).
    :return: its :class:`VesselParams`.
    """
    key = name.lower() if isinstance(name, str) else name
    if key not in VESSEL_CLASSES:
        raise ValueError(f"unknown vessel class {name!r}; known: {sorted(VESSEL_CLASSES)}")
    return VESSEL_CLASSES[key]
