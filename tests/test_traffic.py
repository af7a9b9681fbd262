"""Heading autopilot (pole placement, scipy oracle) and target behaviours."""

from __future__ import annotations

import copy
import dataclasses
import math

import numpy as np
import pytest
from scipy.signal import cont2discrete

from sb3_colregs.world.autopilot import AutopilotConfig, HeadingAutopilot
from sb3_colregs.world.dynamics import VesselBatch
from sb3_colregs.world.traffic import BehaviourSpec, Traffic
from sb3_colregs.world.vessel import MARINER, VIKNES_830

LINEAR = dataclasses.replace(VIKNES_830, r_max=50.0, delta_rate_max=math.inf, T_delta=0.0, delta_max=1.5)


def closed_loop(params, config, step, dt, t_end):
    pilot = HeadingAutopilot([params], config)
    b = VesselBatch([params], 0.0, 0.0, 0.0, params.U_ref)
    psi = [0.0]
    for _ in range(round(t_end / dt)):
        rc = pilot.rudder(np.array([step]), b, dt)
        b.step(rc, np.array([params.U_ref]), None, dt)
        psi.append(b.heading[0])
    return pilot, np.arange(len(psi)) * dt, np.array(psi)


def test_autopilot_gains_and_discrete_closed_loop_match_scipy():
    """At dt = 1 s the sampled closed loop equals the ZOH discretisation (scipy) of the Nomoto plant
    under the same PD law, δ_k = Kp (ψd − ψ_k) − Kd r_k."""
    cfg = AutopilotConfig(zeta=0.8)
    pilot, _t, psi = closed_loop(LINEAR, cfg, 0.1, 1.0, 80.0)
    K, T = LINEAR.K, LINEAR.T1
    wn = 3.0 / T
    assert pilot.kp[0] == pytest.approx(T * wn**2 / K) and pilot.kd[0] == pytest.approx((2 * 0.8 * wn * T - 1) / K)
    A = np.array([[0.0, 1.0], [0.0, -1.0 / T]])
    B = np.array([[0.0], [K / T]])
    Ad, Bd, *_ = cont2discrete((A, B, np.eye(2), np.zeros((2, 1))), 1.0, method="zoh")
    x = np.zeros(2)
    ref = [0.0]
    for _ in range(80):
        u = pilot.kp[0] * (0.1 - x[0]) - pilot.kd[0] * x[1]
        x = Ad @ x + Bd[:, 0] * u
        ref.append(x[0])
    np.testing.assert_allclose(psi, ref, rtol=1e-9, atol=1e-13)


@pytest.mark.parametrize("zeta", [0.6, 0.8, 1.0])
def test_autopilot_small_step_overshoot_and_envelope(zeta):
    """Continuous second-order closed loop: overshoot exp(−πζ/√(1−ζ²)), |e| <= e^(−ζ ωn t)/√(1−ζ²)."""
    step = math.radians(5.0)
    _, t, psi = closed_loop(LINEAR, AutopilotConfig(zeta=zeta), step, 0.01, 60.0)
    wn = 3.0 / LINEAR.T1
    mp = math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2)) if zeta < 1 else 0.0
    overshoot = psi.max() / step - 1.0
    # the 0.01 s sample-and-hold adds a delay of dt/2: its effect on Mp is O(ωn dt) = 3e-3 relative
    assert overshoot == pytest.approx(mp, abs=3e-3 * max(mp, 1e-3) + 1e-4)
    env = np.exp(-zeta * wn * t) / math.sqrt(max(1 - zeta**2, 1e-12)) if zeta < 1 else (1 + wn * t) * np.exp(-wn * t)
    assert np.all(np.abs(step - psi) <= step * env * (1 + 1e-2) + 1e-6)


def test_autopilot_large_step_with_saturation_settles():
    """90° with rudder/rate limits and the turn-rate cap (Mariner): the turn runs at the cap, so it
    cannot end before 90°/r_max; it must settle within 1° by then + 6/(ζ ωn) and stay within 5°."""
    _, t, psi = closed_loop(MARINER, AutopilotConfig(), math.pi / 2, 1.0, 1200.0)
    t_min = (math.pi / 2) / MARINER.r_max
    wn = 3.0 / MARINER.T_equivalent
    settled = t >= t_min + 6.0 / wn
    assert np.all(np.abs(psi[settled] - math.pi / 2) < math.radians(1.0))
    assert psi.max() < math.pi / 2 + math.radians(5.0)


def make_fleet(targets, os_pos=(0.0, 0.0), os_course=0.0, os_speed=5.0, params=VIKNES_830):
    """Own ship + targets [(north, east, heading, speed)]."""
    rows = [(os_pos[0], os_pos[1], os_course, os_speed), *targets]
    n, e, h, u = (np.array(c, dtype=float) for c in zip(*rows))
    return VesselBatch([VIKNES_830] + [params] * len(targets), n, e, h, u)


def simulate(fleet, traffic, t_end, dt=1.0, own=None, current=None):
    pilot = HeadingAutopilot(fleet.params[1:])
    hist = []
    rudder = np.zeros(fleet.n)
    speed = fleet.speed.copy()
    for k in range(int(t_end / dt)):
        hdg, spd = traffic.commands(k * dt, fleet)
        rudder[1:] = pilot.rudder(hdg, fleet, dt)
        speed[1:] = spd
        if own is not None:
            rudder[0], speed[0] = own(fleet)
        fleet.step(rudder, speed, current, dt)
        hist.append(np.c_[fleet.position, fleet.heading, fleet.cog])
    return np.array(hist)


def test_constant_holds_course_and_speed_in_current():
    fleet = make_fleet([(1000.0, 0.0, 1.0, 4.0)])
    tr = Traffic([BehaviourSpec("constant")], np.random.default_rng(0))
    current = np.tile([0.3, -0.4], (2, 1))
    h = simulate(fleet, tr, 600, current=current)
    # course over ground converges to the initial course; speed through water unchanged
    assert abs(h[-1, 1, 3] - 1.0) < 1e-3
    assert fleet.speed[1] == pytest.approx(4.0)


def test_waypoint_follower_passes_each_waypoint():
    wps = [(600.0, 300.0), (900.0, 900.0), (400.0, 1300.0)]
    fleet = make_fleet([(0.0, 0.0, 0.5, 4.0)])
    tr = Traffic([BehaviourSpec("waypoints", waypoints=wps, params={"acceptance_radius": 30.0,
                                                                     "lookahead": 60.0})],
                 np.random.default_rng(0))
    h = simulate(fleet, tr, 700)
    for w in wps:
        assert np.hypot(*(h[:, 1, :2] - w).T).min() <= 30.0
    # after the last waypoint: hold the last leg's course
    last = math.atan2(1300.0 - 900.0, 400.0 - 900.0)
    assert abs(((h[-1, 1, 3] - last) + math.pi) % (2 * math.pi) - math.pi) < math.radians(1.0)


def _give_way_run(target, t_end):
    fleet = make_fleet([target], os_speed=5.0)
    tr = Traffic([BehaviourSpec("give_way", params={"turn_deg": 30.0, "clear_range": 400.0})],
                 np.random.default_rng(0))
    course0 = target[2]
    h = simulate(fleet, tr, t_end)
    dev = (h[:, 1, 3] - course0 + math.pi) % (2 * math.pi) - math.pi
    return h, dev, tr


def test_give_way_turns_starboard_head_on_and_resumes():
    # target 2 km ahead on the reciprocal course, both on the same line: head-on (Rule 14)
    h, dev, tr = _give_way_run((2000.0, 0.0, math.pi, 5.0), 900)
    assert dev.max() == pytest.approx(math.radians(30.0), abs=math.radians(2.0))  # starboard = +
    assert dev.min() > -math.radians(2.0)  # never to port
    assert abs(dev[-1]) < math.radians(1.0) and not tr.avoiding[0]  # resumed after past and clear
    rng = np.hypot(*(h[:, 1, :2] - h[:, 0, :2]).T)
    assert rng.min() > 100.0  # the alteration opened the passing


def test_give_way_turns_starboard_crossing_and_resumes():
    # OS on the target's starboard bow (bearing 045° relative): target east-bound, OS north-bound
    _h, dev, tr = _give_way_run((1000.0, -1000.0, math.pi / 2, 5.0), 1200)
    assert dev.max() == pytest.approx(math.radians(30.0), abs=math.radians(2.0))
    assert abs(dev[-1]) < math.radians(1.0) and not tr.avoiding[0]


def test_give_way_stand_on_keeps_course():
    # OS on the target's port bow (bearing 315° relative): the target is stand-on and holds course
    _h, dev, _ = _give_way_run((1000.0, 1000.0, -math.pi / 2, 5.0), 600)
    assert np.abs(dev).max() < math.radians(0.5)


def test_erratic_is_reproducible_and_seed_dependent():
    def run(seed):
        fleet = make_fleet([(500.0, 500.0, 0.0, 4.0), (-500.0, 0.0, 2.0, 3.0)])
        tr = Traffic([BehaviourSpec("erratic", params={"mean_interval": 30.0})] * 2, np.random.default_rng(seed))
        return simulate(fleet, tr, 400), tr

    a, tr_a = run(5)
    b, _ = run(5)
    c, _ = run(6)
    np.testing.assert_array_equal(a, b)
    assert np.abs(a - c).max() > 1.0
    # set-points move at bounded rates: the commanded course never jumps by more than turn_rate·dt
    assert np.all(np.abs(tr_a._rate) > 0)
    turn = np.abs((np.diff(a[:, 1:, 2], axis=0) + math.pi) % (2 * math.pi) - math.pi)
    assert turn.max() <= VIKNES_830.r_max * 1.0 + 1e-12
    # deep copies continue identically (world snapshots rely on it)
    fleet = make_fleet([(500.0, 500.0, 0.0, 4.0)])
    tr = Traffic([BehaviourSpec("erratic", params={"mean_interval": 10.0})], np.random.default_rng(1))
    tr.commands(0.0, fleet)
    tr2 = copy.deepcopy(tr)
    for t in range(1, 100):
        np.testing.assert_array_equal(tr.commands(float(t), fleet)[0], tr2.commands(float(t), fleet)[0])


def test_behaviour_spec_validation():
    with pytest.raises(ValueError, match="kind"):
        BehaviourSpec("zigzag")
    with pytest.raises(ValueError, match="waypoints"):
        BehaviourSpec("waypoints")
    with pytest.raises(ValueError, match="unknown key"):
        BehaviourSpec("constant", params={"turn": 0.1})
    with pytest.raises(ValueError, match="turn"):
        BehaviourSpec("give_way", params={"turn_deg": 120.0})
    with pytest.raises(ValueError, match="finite"):
        BehaviourSpec("erratic", params={"mean_interval": math.nan})
    assert BehaviourSpec("give_way", params={"turn_deg": 45.0}).get("turn", 0.0) == pytest.approx(math.pi / 4)


def test_traffic_on_selected_rows_matches_default_rows():
    """Targets at fleet rows 1 and 3 (row 2 driven from outside) move exactly as rows 1 and 2 of a fleet
    without the extra vessel: route, give-way (towards row 0) and erratic behaviours, index gathers included."""
    specs = [
        BehaviourSpec("give_way", waypoints=[(3000.0, 300.0)], params={"clear_range": 400.0}),
        BehaviourSpec("erratic", params={"mean_interval": 20.0}),
    ]
    targets = [(2000.0, 0.0, math.pi, 5.0), (-500.0, 0.0, 2.0, 3.0)]
    base = make_fleet(targets)
    ref = simulate(base, Traffic(specs, np.random.default_rng(3)), 500)

    def with_stranger(fleet):
        n, e, h, u = (np.insert(a, 2, v) for a, v in zip((fleet.north, fleet.east, fleet.heading, fleet.speed),
                                                           (900.0, 900.0, 1.0, 2.0)))
        return VesselBatch([VIKNES_830] * 4, n, e, h, u)

    fleet = with_stranger(make_fleet(targets))
    tr = Traffic(specs, np.random.default_rng(3), rows=[1, 3])
    pilot = HeadingAutopilot([VIKNES_830] * 2)
    rows = np.array([1, 3])
    rudder, speed = np.zeros(4), fleet.speed.copy()
    hist = []
    for k in range(500):
        hdg, spd = tr.commands(float(k), fleet)
        rudder[rows] = pilot.rudder(hdg, fleet, 1.0, rows=rows)
        speed[rows] = spd
        rudder[2] = 0.01  # the stranger circles slowly
        fleet.step(rudder, speed, None, 1.0)
        hist.append(np.c_[fleet.position, fleet.heading, fleet.cog][[0, 1, 3]])
    np.testing.assert_array_equal(np.array(hist), ref)
    assert tr.avoiding.size == 1 and np.ptp(ref[:, 1, 3]) > 0.3  # the give-way target did turn
    with pytest.raises(ValueError, match="rows"):
        Traffic(specs, np.random.default_rng(3), rows=[1]).commands(0.0, fleet)
