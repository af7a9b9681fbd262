"""CPA geometry and bearing helpers against closed forms, IMO MSC.192(79) vectors and a scipy oracle."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from sb3_colregs.colregs import contact_angle, cpa, relative_bearing, velocity
from sb3_colregs.units import KNOT, NM

# IMO MSC.192(79) radar tracking test scenarios (docs/reference/colregs.md), own course 000°:
# (own speed kn, target range nm, target bearing deg, relative course deg, relative speed kn, DCPA nm, TCPA min)
IMO_VECTORS = [
    (10.0, 8.0, 0.0, 180.0, 20.0, 0.0, 24.0),
    (10.0, 1.0, 0.0, 90.0, 10.0, 1.0, 0.0),
    (5.0, 8.0, 45.0, 225.0, 20.0, 0.0, 24.0),
    (25.0, 8.0, 45.0, 225.0, 20.0, 0.0, 24.0),
]


@pytest.mark.parametrize("own_kn, rng_nm, brg, rel_course, rel_kn, dcpa_nm, tcpa_min", IMO_VECTORS)
def test_imo_msc192_vectors(own_kn, rng_nm, brg, rel_course, rel_kn, dcpa_nm, tcpa_min):
    own_vel = velocity(0.0, own_kn * KNOT)
    rel = velocity(math.radians(rel_course), rel_kn * KNOT)
    ts_vel = own_vel + rel  # true target velocity from own motion + relative motion
    own_pos = np.array([123.0, -45.0])  # arbitrary origin: only differences matter
    ts_pos = own_pos + rng_nm * NM * np.array([math.cos(math.radians(brg)), math.sin(math.radians(brg))])
    dcpa, tcpa = cpa(ts_pos - own_pos, ts_vel - own_vel)
    assert dcpa == pytest.approx(dcpa_nm * NM, abs=1e-6)
    assert tcpa == pytest.approx(tcpa_min * 60.0, abs=1e-6)


def test_zero_relative_velocity():
    p = np.array([[300.0, -400.0], [0.0, 0.0]])
    dcpa, tcpa = cpa(p, np.zeros(2))
    np.testing.assert_array_equal(tcpa, [0.0, 0.0])
    np.testing.assert_allclose(dcpa, [500.0, 0.0])


def test_opening_gives_negative_tcpa():
    # Target 100 m north moving north at 2 m/s: CPA was 50 s ago, at distance 0.
    dcpa, tcpa = cpa(np.array([100.0, 0.0]), np.array([2.0, 0.0]))
    assert tcpa == pytest.approx(-50.0)
    assert dcpa == pytest.approx(0.0)


def test_broadcasting_and_scipy_oracle():
    rng = np.random.default_rng(7)
    p = rng.uniform(-2000, 2000, size=(3, 1, 2))
    v = rng.uniform(-10, 10, size=(5, 2))
    dcpa, tcpa = cpa(p, v)
    assert dcpa.shape == tcpa.shape == (3, 5)
    for i in range(3):
        for j in range(5):
            pi, vj = p[i, 0], v[j]
            res = minimize_scalar(lambda t, pi=pi, vj=vj: float(np.sum((pi + t * vj) ** 2)),
                                  bracket=(-1e3, 1e3), tol=1e-12)
            assert tcpa[i, j] == pytest.approx(res.x, rel=1e-6, abs=1e-6)
            assert dcpa[i, j] == pytest.approx(math.sqrt(res.fun), rel=1e-6, abs=1e-6)


def test_cpa_rejects_bad_last_axis():
    with pytest.raises(ValueError, match="last axis"):
        cpa(np.zeros(3), np.zeros(3))


def test_relative_bearing_hand_values():
    o = np.zeros(2)
    # Target due east of an OS heading north: 90° on the starboard beam.
    assert math.degrees(relative_bearing(o, 0.0, np.array([0.0, 100.0]))) == pytest.approx(90.0)
    # OS heading east, target due north: 270° (port beam).
    assert math.degrees(relative_bearing(o, math.pi / 2, np.array([100.0, 0.0]))) == pytest.approx(270.0)
    # OS heading 045°, target at bearing 030°: 345°.
    t = 100.0 * np.array([math.cos(math.radians(30)), math.sin(math.radians(30))])
    assert math.degrees(relative_bearing(o, math.radians(45), t)) == pytest.approx(345.0)
    # Vectorised over targets and always in [0, 2π).
    ts = np.array([[100.0, 0.0], [0.0, 100.0], [-100.0, 0.0], [0.0, -100.0]])
    np.testing.assert_allclose(np.degrees(relative_bearing(o, 0.0, ts)), [0.0, 90.0, 180.0, 270.0])
    b = relative_bearing(o, np.random.default_rng(0).uniform(-10, 10, 100)[:, None], ts)
    assert b.shape == (100, 4) and np.all((b >= 0) & (b < 2 * math.pi))


def test_contact_angle_hand_values_and_symmetry():
    o = np.zeros(2)
    # TS 1 km north heading south: the OS is dead ahead of it (α = 0°).
    assert math.degrees(contact_angle(o, np.array([1000.0, 0.0]), math.pi)) == pytest.approx(0.0, abs=1e-12)
    # TS due east heading north: the OS (to its west) is on its port beam, α = 270°.
    assert math.degrees(contact_angle(o, np.array([0.0, 100.0]), 0.0)) == pytest.approx(270.0)
    # TS ahead heading north (same as OS): OS is dead astern of it, α = 180°.
    assert math.degrees(contact_angle(o, np.array([100.0, 0.0]), 0.0)) == pytest.approx(180.0)
    rng = np.random.default_rng(1)
    op, tp, h = rng.normal(size=(50, 2)), rng.normal(size=(50, 2)), rng.uniform(-4, 4, 50)
    np.testing.assert_allclose(contact_angle(op, tp, h), relative_bearing(tp, h, op))


def test_velocity():
    np.testing.assert_allclose(velocity(math.pi / 2, 3.0), [0.0, 3.0], atol=1e-15)
    assert velocity(np.zeros((4, 3)), 1.0).shape == (4, 3, 2)
