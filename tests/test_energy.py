"""Energy model against hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sb3_colregs.world.dynamics import VesselBatch
from sb3_colregs.world.energy import (
    EnergyMeter,
    brake_power,
    ittc57_friction,
    quadratic_resistance_coefficient,
    rudder_drag_coefficient,
)
from sb3_colregs.world.vessel import MARINER, VIKNES_830


def test_constant_speed_energy_is_power_times_time():
    # Viknes at 6 m/s, rudder 0: R = 50·6 + 135·36 = 5160 N, P = R·U/η = 5160·6/0.5 = 61 920 W
    meter = EnergyMeter([VIKNES_830])
    for _ in range(100):
        meter.update(np.array([6.0]), np.array([0.0]), 1.0)
    assert meter.energy_j[0] == pytest.approx(61920.0 * 100.0, rel=1e-12)
    assert meter.energy_mj[0] == pytest.approx(6.192, rel=1e-12)
    assert meter.elapsed == 100.0


def test_rudder_drag_and_fleet_input():
    b = VesselBatch([VIKNES_830, MARINER], 0.0, 0.0, 0.0, [4.0, 7.0], rudder=[0.2, 0.0])
    meter = EnergyMeter(b.params)
    step = meter.update(b, dt=2.0)
    cd = VIKNES_830.rudder_drag
    p0 = (50.0 * 4.0 + (135.0 + cd * 0.04) * 16.0) * 4.0 / 0.5
    p1 = MARINER.resistance_quadratic * 7.0**3 / 0.65
    np.testing.assert_allclose(step, [2.0 * p0, 2.0 * p1], rtol=1e-12)
    assert brake_power(VIKNES_830, 4.0, 0.2) == pytest.approx(p0, rel=1e-12)
    meter.reset()
    assert meter.energy_j.sum() == 0.0


def test_coefficient_formulas():
    # ITTC-57 at Re = 1e9: 0.075 / 7² ; lifting-line slope at Λ = 2: π, so c_δ = ½ρA π² / (2π)
    assert ittc57_friction(1e9) == pytest.approx(0.075 / 49.0, rel=1e-12)
    assert rudder_drag_coefficient(1.0, 2.0, rho=1000.0) == pytest.approx(0.5 * 1000.0 * math.pi / 2.0, rel=1e-12)
    c2 = quadratic_resistance_coefficient(100.0, 10.0, 5.0, form_factor=0.0, correlation_allowance=0.0,
                                          rho=1000.0, nu=1e-6)
    assert c2 == pytest.approx(0.5 * 1000.0 * 100.0 * 0.075 / (math.log10(5e7) - 2.0) ** 2, rel=1e-12)
    # documented operating points: Viknes 280 kW at 10 m/s; Mariner ≈ 3.6 MW at 15 kn
    assert brake_power(VIKNES_830, 10.0, 0.0) == pytest.approx(280e3, rel=1e-12)
    assert 3.0e6 < brake_power(MARINER, MARINER.U_ref, 0.0) < 4.5e6


def test_validation():
    meter = EnergyMeter([VIKNES_830])
    with pytest.raises(ValueError, match="rudder"):
        meter.update(np.array([1.0]))
    with pytest.raises(ValueError, match="dt"):
        meter.update(np.array([1.0]), np.array([0.0]), 0.0)
    with pytest.raises(ValueError, match="shape"):
        meter.update(np.array([1.0, 2.0]), np.array([0.0, 0.0]), 1.0)
    with pytest.raises(ValueError, match="finite"):
        meter.update(np.array([np.nan]), np.array([0.0]), 1.0)
