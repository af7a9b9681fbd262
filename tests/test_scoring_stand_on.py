"""Rule 17 on a filtered course: the filter itself, yaw wobble, deviations before stage 3 and the stand-on ramps.

Own ship (OS) north at 5 m/s from the origin, the target crossing from port (the OS is the stand-on ship), as in
``test_scoring.py``; hand values in the comments.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_scoring import GIVEWAY_TS, make_traj, only

from sb3_colregs.colregs import ColregsConfig, Encounter, centred_mean, score_episode
from sb3_colregs.colregs.trajectory import Trajectory

E = Encounter
# TS from (2000, −2000) heading 090° at 5 m/s, never giving way: both ships reach (2000, 0) at t = 400 s, range
# √2 (2000 − 5t): 1100 m (stage 3) at t = 244.44 s, so the first stage-3 sample is t = 245 s (1096.0 m).
CR_TS_PORT_FIXED = ((2000.0, -2000.0), 90.0, [(1.0, 0.0, 5.0)])


def test_centred_mean_hand_values():
    t = np.arange(0.0, 41.0)
    ramp = 0.3 * t + 2.0
    np.testing.assert_allclose(centred_mean(t, ramp, 10.0), ramp)  # a straight line passes, ends included
    # One full period of a sinusoid sampled at 1 s: the trapezoid-weighted 10 s window sums it to zero.
    wobble = np.sin(2 * np.pi * t / 10.0)
    np.testing.assert_allclose(centred_mean(t, wobble, 10.0)[5:-5], 0.0, atol=1e-12)
    # A unit step between the samples at 19 s (0) and 20 s (1), linear in between: at t = 20 s the window
    # [15, 25] holds ∫ = 0.5 (19→20) + 5 (20→25) = 5.5, so 0.55; at 17 s ([12, 22]) 0.5 + 2 = 2.5, so 0.25.
    step = (t >= 20.0).astype(float)
    f = centred_mean(t, step, 10.0)
    assert f[20] == pytest.approx(0.55) and f[14] == 0.0 and f[25] == 1.0
    assert f[17] == pytest.approx(0.25)
    # Non-uniform sampling: still exact on a line; W = 0 leaves the signal alone.
    tn = np.cumsum(np.r_[0.0, np.random.default_rng(1).uniform(0.2, 2.0, 60)])
    np.testing.assert_allclose(centred_mean(tn, 4.0 - 0.1 * tn, 10.0), 4.0 - 0.1 * tn)
    np.testing.assert_array_equal(centred_mean(t, wobble, 0.0), wobble)


def _integrated(t_end: float, course_deg, speed=lambda t: np.full_like(t, 5.0), dt: float = 1.0, sub: int = 20):
    """The OS path for a course law ``course_deg(t)`` (degrees) and speed law, integrated on a 1/``sub`` grid
    (trapezoid), sampled every ``dt``."""
    tf = np.arange(0.0, t_end, dt / sub)
    chi = np.radians(course_deg(tf))
    u = speed(tf)
    v = u[:, None] * np.stack([np.cos(chi), np.sin(chi)], -1)
    p = np.concatenate([[[0.0, 0.0]], np.cumsum(0.5 * (v[1:] + v[:-1]) * (dt / sub), 0)])
    return tf[::sub], p[::sub], (chi[::sub] + np.pi) % (2 * np.pi) - np.pi, u[::sub]


def _with_target(t, p, chi, u, ts) -> Trajectory:
    ref = make_traj(t[-1] + 1.0, ((0.0, 0.0), 0.0, [(1.0, 0.0, 5.0)]), ts)  # the target's closed-form path
    pos = np.stack([p, ref.position[:, 1]], 1)
    course = np.stack([chi, ref.course[:, 1]], 1)
    return Trajectory(time=t, position=pos, heading=course.copy(), course=course,
                      speed=np.stack([u, ref.speed[:, 1]], 1), length=np.full(2, 8.0))


def _wobble_then_act(period: float, t_act: float, amplitude: float = 3.0):
    """±``amplitude``° yaw wobble of period ``period`` around 000°, then a 60° starboard turn at 3°/s from
    ``t_act``."""
    def course(tt):
        return amplitude * np.sin(2 * np.pi * tt / period) + 3.0 * np.clip(tt - t_act, 0.0, 20.0)
    return course


@pytest.mark.parametrize("period", [8.0, 10.0, 12.5])
def test_yaw_wobble_then_act_at_stage_3_is_compliant(period):
    # The audit's case: the OS holds 000° with ±3° yaw wobble (period ~10 s, the Viknes 830's yaw period), the
    # TS never gives way (DCPA ≈ 0), and the OS turns to starboard at stage 3 (t = 245 s, 1096 m) under Rule
    # 17(a)(ii). Filtered, the wobble is gone: residual amplitude 3°·|sinc(10/P)| = 0, 0.54°, 0.69° < 2°.
    tr = _with_target(*_integrated(900.0, _wobble_then_act(period, 245.0)), CR_TS_PORT_FIXED)
    e = only(score_episode(tr))
    assert e.role == E.CROSSING_STAND_ON and e.t_stage3 == 245.0
    assert e.stand_on_exempt  # the TS's predicted DCPA stayed < R_min = 100 m until stage 3
    assert e.compliant and e.failed_rules == ()
    residual = 3.0 * abs(np.sinc(10.0 / period))
    assert math.degrees(e.stand_on_course_dev) <= 2 * residual + 0.05  # peak-to-peak of the residual
    assert e.rule_scores["17"] == 1.0 and e.score == pytest.approx((1.0 + e.safety_score) / 2)


def test_unfiltered_yaw_wobble_fails_rule_17():
    # The same ship scored on the raw course (W = 0, the old behaviour): a 3° wobble is a "course change".
    tr = _with_target(*_integrated(900.0, _wobble_then_act(10.0, 245.0)), CR_TS_PORT_FIXED)
    e = only(score_episode(tr, ColregsConfig(course_filter_window=0.0)))
    assert e.failed_rules == ("17",)
    # Raw samples 3° sin(36° k) between the latch and stage 3, referenced to the latch sample: the largest
    # deviation is max − min of the samples there, at most 2·3°·sin 72° = 5.71°.
    raw = np.degrees(tr.course[:, 0])
    i0 = int(np.flatnonzero(tr.time == e.t_start)[0])
    dev = np.abs(raw[i0:246] - raw[i0]).max()
    assert math.degrees(e.stand_on_course_dev) == pytest.approx(dev)
    assert e.rule_scores["17"] == pytest.approx(1.0 - (dev - 2.0) / 28.0)


def test_acting_before_stage_3_fails():
    # Same wobble, but the turn starts 20 s before stage 3 (t = 225 s): the TS's predicted DCPA opens before
    # stage 3, so there is no 17(a)(ii) exemption, and the check (until the CPA) sees the whole 60° turn.
    tr = _with_target(*_integrated(900.0, _wobble_then_act(10.0, 225.0)), CR_TS_PORT_FIXED)
    e = only(score_episode(tr))
    assert not e.stand_on_exempt and e.failed_rules == ("17",)
    assert math.degrees(e.stand_on_course_dev) == pytest.approx(60.0, abs=0.01)
    assert e.rule_scores["17"] == 0.0


def test_port_deviation_of_10_degrees_before_stage_3_fails_rule_17():
    # The TS gives way (GIVEWAY_TS: 70° to starboard at 60–80 s); the OS alters 10° to port at t = 100 s
    # (range ≈ 2.2 km, before stage 3): Rule 17(a)(i) (10° > 2°) and 17(c) (a port turn for a ship on the port
    # side) both fail. Filtered deviation: the held 10°. Rule score: course ramp 1 − (10 − 2)/28, times 0 for 17(c).
    os_ = ((0.0, 0.0), 0.0, [(100.0, 0.0, 5.0), (5.0, -2.0, 5.0), (1.0, 0.0, 5.0)])
    e = only(score_episode(make_traj(900, os_, GIVEWAY_TS)))
    assert e.role == E.CROSSING_STAND_ON and not e.stand_on_exempt
    assert e.failed_rules == ("17",)
    assert math.degrees(e.stand_on_course_dev) == pytest.approx(10.0)
    assert e.rule_scores == {"17": 0.0, "safety": 1.0} and e.score == 0.5


@pytest.mark.parametrize("deg, expected", [(1.5, 1.0), (5.0, 1 - 3 / 28), (9.0, 0.75), (16.0, 0.5), (30.0, 0.0),
                                           (40.0, 0.0)])
def test_stand_on_course_ramp_from_tolerance_to_30_degrees(deg, expected):
    # A held starboard alteration of `deg` at t = 100 s (2°/s): Rule-17 score 1 − clip((deg − 2°)/(30° − 2°)),
    # the Woerner/Hagen course penalty between the minimum detectable 2° and the readily apparent 30°.
    os_ = ((0.0, 0.0), 0.0, [(100.0, 0.0, 5.0), (deg / 2.0, 2.0, 5.0), (1.0, 0.0, 5.0)])
    e = only(score_episode(make_traj(900, os_, GIVEWAY_TS)))
    assert e.role == E.CROSSING_STAND_ON
    assert math.degrees(e.stand_on_course_dev) == pytest.approx(deg)
    assert e.rule_scores["17"] == pytest.approx(expected)
    assert ("17" in e.failed_rules) == (deg > 2.0)


@pytest.mark.parametrize("u1, expected", [(5.1, 1.0), (3.65, 0.5), (5.5, 1 - 0.3 / 2.3), (2.0, 0.0)])
def test_stand_on_speed_ramp_from_tolerance_to_half_speed(u1, expected):
    # A speed change from 5 m/s to u1 at t = 100 s: score 1 − clip((|ΔU| − 0.2)/(0.5·5 − 0.2)); e.g. slowing by
    # 1.35 m/s → 1 − 1.15/2.3 = 0.5; +0.5 m/s → 1 − 0.3/2.3.
    os_ = ((0.0, 0.0), 0.0, [(100.0, 0.0, 5.0), (1.0, 0.0, u1)])
    e = only(score_episode(make_traj(900, os_, GIVEWAY_TS)))
    assert e.role == E.CROSSING_STAND_ON
    assert e.stand_on_speed_dev == pytest.approx(abs(u1 - 5.0))
    assert e.rule_scores["17"] == pytest.approx(expected)
    assert ("17" in e.failed_rules) == (abs(u1 - 5.0) > 0.2)
