"""Tests of the collision-course generator, the World and the rollout helper."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sb3_colregs.colregs.geometry import cpa
from sb3_colregs.world.encounter_geometry import place_on_collision_course


def _brute_force_cpa(p0: np.ndarray, v: np.ndarray, t_max: float, dt: float = 0.01) -> tuple[float, float]:
    """Closest approach by sampling the straight-line relative motion densely (independent of the formula)."""
    t = np.arange(0.0, t_max, dt)
    d = np.linalg.norm(p0[None, :] + t[:, None] * v[None, :], axis=1)
    i = int(np.argmin(d))
    return float(d[i]), float(t[i])


# ----------------------------------------------------------------------------- encounter geometry
def test_collision_course_realises_requested_cpa() -> None:
    rng = np.random.default_rng(0)
    own_pos = np.array([1000.0, 2000.0])
    for _ in range(25):
        own_course = rng.uniform(-math.pi, math.pi)
        own_speed = rng.uniform(0.0, 8.0)
        ts_course = rng.uniform(-math.pi, math.pi)
        ts_speed = rng.uniform(1.0, 8.0)
        t_cpa = rng.uniform(60.0, 900.0)
        d_cpa = rng.uniform(0.0, 500.0)
        side = int(rng.choice([-1, 1]))
        v_os = own_speed * np.array([math.cos(own_course), math.sin(own_course)])
        v_ts = ts_speed * np.array([math.cos(ts_course), math.sin(ts_course)])
        if np.linalg.norm(v_ts - v_os) < 0.3:
            continue
        ts_pos = place_on_collision_course(own_pos, own_course, own_speed, ts_course, ts_speed, t_cpa, d_cpa, side)
        p0, v = ts_pos - own_pos, v_ts - v_os
        dcpa, tcpa = cpa(p0, v)
        assert dcpa == pytest.approx(d_cpa, abs=1e-6)
        assert tcpa == pytest.approx(t_cpa, rel=1e-9)
        # Independent check: sampled distance (0.01 s grid => time error <= 0.005 s, range error tiny).
        d_bf, t_bf = _brute_force_cpa(p0, v, 2.0 * t_cpa)
        assert d_bf == pytest.approx(d_cpa, abs=1e-3 + 0.01 * np.linalg.norm(v))
        assert t_bf == pytest.approx(t_cpa, abs=0.011)


def test_collision_course_side_convention() -> None:
    # Head-on: OS north at 5 m/s, TS south at 5 m/s, CPA 100 m at 100 s.
    for side, expected_east in ((1, 100.0), (-1, -100.0)):
        pos = place_on_collision_course((0.0, 0.0), 0.0, 5.0, math.pi, 5.0, 100.0, 100.0, side)
        # At t = 100 s the OS is at (500, 0); the TS at pos + 100 * (-5, 0).
        at_cpa = pos + 100.0 * np.array([-5.0, 0.0])
        np.testing.assert_allclose(at_cpa, [500.0, expected_east], atol=1e-9)
    # Relative velocity perpendicular to the OS course (TS from starboard, same north speed): +1 = ahead.
    v_ts_course = math.atan2(-5.0, 5.0)  # north 5, east -5 m/s
    pos = place_on_collision_course((0.0, 0.0), 0.0, 5.0, v_ts_course, math.hypot(5, 5), 100.0, 50.0, 1)
    at_cpa = pos + 100.0 * np.array([5.0, -5.0]) - np.array([500.0, 0.0])
    np.testing.assert_allclose(at_cpa, [50.0, 0.0], atol=1e-9)


def test_collision_course_vectorised_and_errors() -> None:
    courses = np.array([math.pi, -math.pi / 2, math.pi / 2])
    pos = place_on_collision_course((0.0, 0.0), 0.0, 5.0, courses, 4.0, np.array([100.0, 200.0, 300.0]), 0.0)
    assert pos.shape == (3, 2)
    for k in range(3):
        np.testing.assert_allclose(
            pos[k], place_on_collision_course((0.0, 0.0), 0.0, 5.0, courses[k], 4.0, 100.0 * (k + 1), 0.0)
        )
    with pytest.raises(ValueError, match="relative speed"):
        place_on_collision_course((0.0, 0.0), 0.0, 5.0, 0.0, 5.0, 100.0, 0.0)
    with pytest.raises(ValueError, match="d_cpa"):
        place_on_collision_course((0.0, 0.0), 0.0, 5.0, math.pi, 5.0, 100.0, -1.0)
    with pytest.raises(ValueError, match="side"):
        place_on_collision_course((0.0, 0.0), 0.0, 5.0, math.pi, 5.0, 100.0, 0.0, side=0)
