"""VesselBatch and the vessel classes against closed forms and scipy's exact ZOH discretisation."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.signal import cont2discrete, tf2ss

from sb3_colregs.world.dynamics import VesselBatch, _param_arrays
from sb3_colregs.world.vessel import MARINER, VESSEL_CLASSES, VIKNES_830, VesselParams, get_vessel_class

# Linear test vessels: no turn-rate cap in reach, rudder at its command at once.
FIRST = dataclasses.replace(VIKNES_830, r_max=50.0, delta_rate_max=math.inf, T_delta=0.0)
SECOND = dataclasses.replace(MARINER, r_max=5.0, delta_rate_max=math.inf, T_delta=0.0, speed_scaling=False)


def run(params: VesselParams, rudder: float, t_end: float, dt: float, speed: float | None = None, **kw):
    """Constant commands; returns times and (heading, yaw rate, rudder, speed, north, east) histories."""
    u = params.U_ref if speed is None else speed
    b = VesselBatch([params], 0.0, 0.0, 0.0, kw.pop("speed0", u), **kw)
    steps = round(t_end / dt)
    out = np.empty((steps + 1, 6))
    out[0] = b.heading[0], b.yaw_rate[0], b.rudder[0], b.speed[0], b.north[0], b.east[0]
    psi_unwrapped = 0.0
    for k in range(steps):
        prev = b.heading[0]
        b.step(np.array([rudder]), np.array([u]), None, dt)
        psi_unwrapped += (b.heading[0] - prev + math.pi) % (2 * math.pi) - math.pi
        out[k + 1] = psi_unwrapped, b.yaw_rate[0], b.rudder[0], b.speed[0], b.north[0], b.east[0]
    return np.arange(steps + 1) * dt, out


def test_first_order_step_response_closed_form():
    delta = 0.05
    t, h = run(FIRST, delta, 60.0, 1.0)
    K, T = FIRST.K, FIRST.T1
    np.testing.assert_allclose(h[:, 1], K * delta * (1 - np.exp(-t / T)), rtol=1e-9, atol=1e-14)
    np.testing.assert_allclose(h[:, 0], K * delta * (t - T * (1 - np.exp(-t / T))), rtol=1e-9, atol=1e-13)


def test_second_order_mariner_step_response_closed_form():
    delta = math.radians(1.0)
    t, h = run(SECOND, delta, 600.0, 1.0)
    K, T1, T2, T3 = SECOND.K, SECOND.T1, SECOND.T2, SECOND.T3
    c1, c2 = (T1 - T3) / (T1 - T2), (T2 - T3) / (T2 - T1)
    r = K * delta * (1 - c1 * np.exp(-t / T1) - c2 * np.exp(-t / T2))
    psi = K * delta * (t - c1 * T1 * (1 - np.exp(-t / T1)) - c2 * T2 * (1 - np.exp(-t / T2)))
    assert r.max() < MARINER.r_max  # the linear regime of the real Mariner
    np.testing.assert_allclose(h[:, 1], r, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(h[:, 0], psi, rtol=1e-9, atol=1e-13)


@pytest.mark.parametrize("rel", [0.0, 1e-9, 1e-4])
def test_double_pole_t1_equal_t2(rel):
    """K(1 + T3 s)/(1 + T s)^2: r = Kδ[1 − e^(−t/T) − (T − T3)/T² t e^(−t/T)]; continuous as T2 → T1."""
    T, T3, K, delta = 20.0, 5.0, 0.1, 0.02
    p = dataclasses.replace(SECOND, K=K, T1=T, T2=T * (1 - rel), T3=T3)
    t, h = run(p, delta, 200.0, 1.0)
    r = K * delta * (1 - np.exp(-t / T) - (T - T3) / T**2 * t * np.exp(-t / T))
    # first-order sensitivity of r to T2 is O(rel): the exact double-pole response is the limit
    np.testing.assert_allclose(h[:, 1], r, rtol=1e-8 + 5 * rel, atol=1e-14)


def test_yaw_matches_scipy_zoh_discretisation():
    """Independent oracle: matrix-exponential ZOH of K(1+T3 s)/((1+T1 s)(1+T2 s)) plus ψ' = r."""
    K, T1, T2, T3 = SECOND.K, SECOND.T1, SECOND.T2, SECOND.T3
    A, B, C, _D = tf2ss([K * T3, K], [T1 * T2, T1 + T2, 1.0])
    n = A.shape[0]
    Aa = np.zeros((n + 1, n + 1))
    Aa[:n, :n] = A
    Aa[n, :n] = C[0]  # ψ' = r = C x (D = 0)
    Ba = np.vstack([B, [[0.0]]])
    Ad, Bd, *_ = cont2discrete((Aa, Ba, np.eye(n + 1), np.zeros((n + 1, 1))), 1.0, method="zoh")
    rng = np.random.default_rng(3)
    cmds = rng.uniform(-1.0, 1.0, 300) * math.radians(1.5)
    b = VesselBatch([SECOND], 0.0, 0.0, 0.0, SECOND.U_ref)
    z = np.zeros(n + 1)
    psi = 0.0
    for u in cmds:
        z = Ad @ z + Bd[:, 0] * u
        prev = b.heading[0]
        b.step(np.array([u]), np.array([SECOND.U_ref]), None, 1.0)
        psi += (b.heading[0] - prev + math.pi) % (2 * math.pi) - math.pi
        assert b.yaw_rate[0] == pytest.approx(C[0] @ z[:n], rel=1e-9, abs=1e-14)
        assert psi == pytest.approx(z[n], rel=1e-9, abs=1e-12)


def test_rudder_angle_and_rate_saturation():
    # pure rate limit: a ramp at δ'_max, then the command saturated at δ_max
    p = dataclasses.replace(MARINER, T_delta=0.0)
    t, h = run(p, 2.0, 12.0, 1.0)
    ramp = np.minimum(np.radians(5.0) * t, p.delta_max)
    np.testing.assert_allclose(h[:, 2], ramp, rtol=1e-12, atol=1e-15)
    # mariner.m's servo (T_δ = 1 s): ramp while |e| > δ'_max T_δ = 5°, then exponential
    t, h = run(MARINER, math.radians(20.0), 10.0, 0.5)
    ts = (20.0 - 5.0) / 5.0
    expected = np.where(t <= ts, 5.0 * t, 20.0 - 5.0 * np.exp(-(t - ts) / 1.0))
    np.testing.assert_allclose(np.degrees(h[:, 2]), expected, rtol=1e-10, atol=1e-12)


def test_turn_rate_cap_and_heading_on_cap():
    p = dataclasses.replace(VIKNES_830, delta_rate_max=math.inf)
    t, h = run(p, p.delta_max, 30.0, 0.01)
    K, T, cap = p.K, p.T1, p.r_max
    kd = K * p.delta_max
    t_star = -T * math.log(1 - cap / kd)  # first-order response reaches the cap
    assert h[:, 1].max() <= cap * (1 + 1e-12)
    psi_star = kd * (t_star - T * (1 - math.exp(-t_star / T)))
    expected = np.where(t < t_star, kd * (t - T * (1 - np.exp(-t / T))), psi_star + cap * (t - t_star))
    # reaching the cap inside a step removes the excess with r linear in time: error < |r''| h³
    np.testing.assert_allclose(h[:, 0], expected, atol=kd / T**2 * 0.01**3 * 2)
    assert np.all(h[t > t_star + 0.01, 1] == cap)


def test_turn_rate_cap_scales_with_speed_for_mariner():
    _t, h = run(MARINER, MARINER.delta_max, 200.0, 1.0, speed=0.5 * MARINER.U_ref)
    assert h[-1, 1] == pytest.approx(0.5 * MARINER.r_max, rel=1e-12)
    assert MARINER.r_max == pytest.approx(math.radians(0.62))


def test_leaving_the_cap_when_the_rudder_reverses():
    """On the cap the state is the steady turn; with an instant rudder reversal the first-order
    response from r = cap is r(t) = −Kδ + (cap + Kδ) e^(−t/T) (exact, no step-size dependence)."""
    p = dataclasses.replace(VIKNES_830, delta_rate_max=math.inf)
    b = VesselBatch([p], 0.0, 0.0, 0.0, 5.0, yaw_rate=p.r_max, rudder=p.delta_max)
    b.step(np.array([p.delta_max]), np.array([5.0]), None, 1.0)
    assert b.yaw_rate[0] == p.r_max
    d = 0.02  # K d < cap: the new steady turn is inside the linear range
    for k in range(1, 11):
        b.step(np.array([-d]), np.array([5.0]), None, 1.0)
        expected = -p.K * d + (p.r_max + p.K * d) * math.exp(-k / p.T1)
        assert b.yaw_rate[0] == pytest.approx(expected, rel=1e-9)


def test_speed_step_response_with_and_without_acceleration_limit():
    # T_U only: U = Uc − (Uc − U0) e^(−t/T_U); distance run = ∫U dt exactly (heading 0, no rudder)
    p = VIKNES_830
    t, h = run(p, 0.0, 20.0, 1.0, speed=6.0, speed0=2.0)
    np.testing.assert_allclose(h[:, 3], 6.0 - 4.0 * np.exp(-t / p.T_U), rtol=1e-12)
    np.testing.assert_allclose(h[:, 4], 6.0 * t - 4.0 * p.T_U * (1 - np.exp(-t / p.T_U)), rtol=1e-10, atol=1e-12)
    # acceleration-limited: ramp at 0.2 m/s² until |e| = 0.2 T_U = 1 m/s (t = 15 s), then exponential
    q = dataclasses.replace(p, accel_max=0.2, decel_max=0.1)
    t, h = run(q, 0.0, 40.0, 1.0, speed=6.0, speed0=2.0)
    ts = (4.0 - 1.0) / 0.2
    u = np.where(t <= ts, 2.0 + 0.2 * t, 6.0 - np.exp(-(t - ts) / q.T_U))
    dist = np.where(t <= ts, 2.0 * t + 0.1 * t**2, 2.0 * ts + 0.1 * ts**2 + 6.0 * (t - ts)
                    - q.T_U * (1 - np.exp(-(t - ts) / q.T_U)))
    np.testing.assert_allclose(h[:, 3], u, rtol=1e-12)
    np.testing.assert_allclose(h[:, 4], dist, rtol=1e-10)
    # deceleration limit and clipping of the command to [U_min, U_max]
    t, h = run(q, 0.0, 10.0, 1.0, speed=-3.0, speed0=2.0)
    np.testing.assert_allclose(h[:, 3], np.maximum(2.0 - 0.1 * t, 0.0), atol=1e-12)
    t, h = run(q, 0.0, 400.0, 1.0, speed=50.0, speed0=9.0)
    assert h[-1, 3] == pytest.approx(q.U_max, abs=1e-9) and h[:, 3].max() <= q.U_max


def test_current_drift_ground_track():
    b = VesselBatch([VIKNES_830, MARINER], [0.0, 100.0], [0.0, -50.0], [0.0, 1.0], [3.0, 7.0])
    current = np.array([[0.5, -0.2], [-0.3, 0.4]])
    for _ in range(100):
        b.step(np.zeros(2), np.array([3.0, 7.0]), current, 1.0)
    water = np.array([[3.0, 0.0], [7.0 * math.cos(1.0), 7.0 * math.sin(1.0)]])
    expected = np.array([[0.0, 0.0], [100.0, -50.0]]) + (water + current) * 100.0
    np.testing.assert_allclose(b.position, expected, rtol=1e-12)
    np.testing.assert_allclose(b.vel_north, water[:, 0] + current[:, 0], rtol=1e-12)
    np.testing.assert_allclose(b.sog, np.hypot(*(water + current).T), rtol=1e-12)
    np.testing.assert_allclose(b.cog, np.arctan2((water + current)[:, 1], (water + current)[:, 0]), rtol=1e-12)


@pytest.mark.parametrize("params", [VIKNES_830, MARINER], ids=["viknes", "mariner"])
def test_steady_turning_circle_radius(params):
    delta = 0.5 * params.r_max / params.K  # half the cap: linear range
    r0 = params.K * delta
    u = params.U_ref
    b = VesselBatch([params], 10.0, 20.0, 0.3, u, yaw_rate=r0, rudder=delta)
    radius = u / r0
    centre = np.array([10.0 - radius * math.sin(0.3), 20.0 + radius * math.cos(0.3)])  # starboard turn
    for _ in range(500):
        b.step(np.array([delta]), np.array([u]), None, 1.0)
        assert np.hypot(*(b.position[0] - centre)) == pytest.approx(radius, rel=1e-10)
    assert b.yaw_rate[0] == pytest.approx(r0, rel=1e-12)


def test_dt_1_agrees_with_dt_001():
    """Random rudder commands through the servo limits and the cap, 300 s. The per-step error
    bounds of the module docstring give about 0.5° (Viknes) / 0.05° (Mariner) of heading."""
    rng = np.random.default_rng(1)
    for p, tol_deg, tol_m in ((VIKNES_830, 1.0, 3.0), (MARINER, 0.1, 2.0)):
        cmds = rng.uniform(-1, 1, 30) * p.delta_max * np.where(rng.random(30) < 0.5, 0.1, 1.0)
        res = []
        for dt in (1.0, 0.01):
            b = VesselBatch([p], 0.0, 0.0, 0.0, p.U_ref)
            k = round(1.0 / dt)
            hist = []
            for t in range(300):
                for _ in range(k):
                    b.step(np.array([cmds[t // 10]]), np.array([p.U_ref]), None, dt)
                hist.append((b.heading[0], b.north[0], b.east[0]))
            res.append(np.array(hist))
        d = res[0] - res[1]
        dpsi = (d[:, 0] + math.pi) % (2 * math.pi) - math.pi
        assert np.degrees(np.abs(dpsi).max()) < tol_deg
        assert np.hypot(d[:, 1], d[:, 2]).max() < tol_m


def test_copy_state_repeat_are_exact():
    rng = np.random.default_rng(7)
    b = VesselBatch([VIKNES_830, MARINER, MARINER], [0, 1, 2], [0, 5, 9], [0, 1, -2], [4, 7, 3])
    cur = np.full((3, 2), 0.2)
    for _ in range(20):
        b.step(rng.uniform(-0.5, 0.5, 3), rng.uniform(2, 8, 3), cur, 1.0)
    state = b.get_state()
    c = b.copy()
    r = b.repeat(1, 4)
    cmds = [(rng.uniform(-0.5, 0.5, 3), rng.uniform(2, 8, 3)) for _ in range(30)]
    for rc, sc in cmds:
        b.step(rc, sc, cur, 1.0)
        c.step(rc, sc, cur, 1.0)
        r.step(np.full(4, rc[1]), np.full(4, sc[1]), np.full((4, 2), 0.2), 1.0)
    np.testing.assert_array_equal(b.get_state(), c.get_state())
    np.testing.assert_array_equal(r.heading, np.full(4, b.heading[1]))
    end = b.get_state()
    b.set_state(state)
    for rc, sc in cmds:
        b.step(rc, sc, cur, 1.0)
    np.testing.assert_array_equal(b.get_state(), end)


def test_input_validation():
    b = VesselBatch([VIKNES_830], 0.0, 0.0, 0.0, 3.0)
    with pytest.raises(ValueError, match="rudder_cmd"):
        b.step(np.array([np.nan]), np.array([3.0]), None, 1.0)
    with pytest.raises(ValueError, match="speed_cmd"):
        b.step(np.array([0.0]), np.array([np.inf]), None, 1.0)
    with pytest.raises(ValueError, match="current"):
        b.step(np.array([0.0]), np.array([3.0]), np.array([[np.nan, 0.0]]), 1.0)
    with pytest.raises(ValueError, match="shape"):
        b.step(np.zeros(2), np.array([3.0]), None, 1.0)
    with pytest.raises(ValueError, match="dt"):
        b.step(np.zeros(1), np.array([3.0]), None, 0.0)
    with pytest.raises(ValueError, match="yaw_rate"):
        VesselBatch([VIKNES_830], 0.0, 0.0, 0.0, 3.0, yaw_rate=1.0)
    with pytest.raises(ValueError, match="T2"):
        dataclasses.replace(MARINER, T2=200.0)
    with pytest.raises(ValueError, match="delta_max"):
        dataclasses.replace(MARINER, delta_max=2.0)
    with pytest.raises(ValueError, match="known"):
        get_vessel_class("titanic")
    assert get_vessel_class("Mariner") is MARINER and set(VESSEL_CLASSES) == {"viknes830", "mariner"}


def test_vessel_class_constants():
    # Mariner: K' = K L / U0 etc. (docs/reference/vessels.md); Viknes: yaw time constant in the 6–15 s range
    assert MARINER.K * MARINER.length / MARINER.U_ref == pytest.approx(3.86, abs=0.01)
    assert MARINER.T1 * MARINER.U_ref / MARINER.length == pytest.approx(5.66, abs=0.01)
    assert MARINER.T_equivalent == pytest.approx(107.3)
    assert 6.0 <= VIKNES_830.T_equivalent <= 15.0
    assert VIKNES_830.r_max == pytest.approx(math.radians(15.0))
    # the speed-scaled Nomoto constants at U: K ∝ U, T ∝ 1/U
    K, T1, T2, T3 = MARINER.nomoto(2 * MARINER.U_ref)
    assert (K, T1, T2, T3) == pytest.approx((0.37, 59.0, 3.9, 9.25))
    # a matrix-exponential check of the first-order model's exact step (oracle: scipy expm)
    A = np.array([[0.0, 1.0], [0.0, -1.0 / FIRST.T1]])
    M = expm(np.block([[A, np.array([[0.0], [FIRST.K / FIRST.T1]])], [np.zeros((1, 3))]]) * 7.0)
    _t, h = run(FIRST, 0.1, 7.0, 7.0)
    assert h[-1, 0] == pytest.approx(M[0, 2] * 0.1, rel=1e-10)


@pytest.mark.parametrize("how", ["deepcopy", "pickle"])
def test_a_copied_batch_moves_like_the_original_and_apart_from_it(how):
    """Copies used to lose the link between the row attributes and the state buffer and never moved."""
    import copy
    import pickle

    batch = VesselBatch([VIKNES_830, MARINER], north=[0.0, 500.0], east=[0.0, -200.0], heading=[0.3, 2.0],
                        speed=[6.0, 7.0])
    rudder, speed = np.array([0.2, -0.1]), np.array([8.0, 5.0])
    batch.step(rudder, speed, dt=1.0)  # a turning, accelerating state, then copy
    clone = copy.deepcopy(batch) if how == "deepcopy" else pickle.loads(pickle.dumps(batch))
    before = batch.position.copy()
    for _ in range(20):
        clone.step(rudder, speed, dt=1.0)
    np.testing.assert_array_equal(batch.position, before)  # the original did not move with its copy
    assert np.abs(clone.position - before).max() > 100.0
    for _ in range(20):
        batch.step(rudder, speed, dt=1.0)
    np.testing.assert_array_equal(clone.position, batch.position)  # same commands: the same state, bit for bit
    np.testing.assert_array_equal(clone.heading, batch.heading)
    np.testing.assert_array_equal(clone.yaw_rate, batch.yaw_rate)


@pytest.mark.parametrize("params", [VIKNES_830, MARINER], ids=lambda p: p.name)
def test_clones_of_one_vessel_are_the_batch_of_separate_equal_vessels(params):
    """``repeat`` builds the parameter arrays of m clones once (one VesselParams object for all): the same arrays, and
    the same bits step after step, as a batch whose m vessels are separate (equal) parameter objects."""
    m = 37
    rng = np.random.default_rng(3)
    kw = dict(north=rng.uniform(-100, 100, m), east=rng.uniform(-100, 100, m), heading=rng.uniform(-3, 3, m),
              speed=rng.uniform(1.0, params.U_max, m))
    shared = VesselBatch([params] * m, **kw)
    separate = VesselBatch([dataclasses.replace(params) for _ in range(m)], **kw)
    clones = shared.repeat(5, 3)
    # the parameter arrays, and those derived from them for the step (the others are state and work buffers)
    names = [*_param_arrays((params,)), "_K", "_p1", "_p2", "_b", "_cap", "_y_cap_factor", "_C1", "_C2", "_tau2"]
    assert {"_lo", "_lim_avg", "_tau", "_K_ref", "_b_ref", "_scaled"} <= set(names)
    for name in names:
        a, b = getattr(shared, name), getattr(separate, name)
        assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), name
        assert getattr(clones, name).shape[-1] == 3
    for _ in range(50):
        rudder = rng.uniform(-params.delta_max, params.delta_max, m)
        speed = rng.uniform(0.0, params.U_max, m)
        current = rng.uniform(-0.5, 0.5, (m, 2))
        shared.step(rudder, speed, current, dt=2.0)
        separate.step(rudder, speed, current, dt=2.0)
        assert shared.get_state().tobytes() == separate.get_state().tobytes()
    assert np.abs(shared.yaw_rate).max() > 0.5 * params.r_max  # some turned near or on the cap
    # the compiled twins' view of a clone's model and state (VesselBatch.model_constants / integrator_state)
    one = separate.repeat(7, 1)
    const, state = one.model_constants(0), one.integrator_state(0)
    assert const["rudder_hi"] == params.delta_max and const["speed_lo"] == params.U_min
    assert const["p1_ref"] == 1.0 / params.T1 and const["scaled"] == float(params.speed_scaling)
    assert state["heading"] == separate.heading[7] and state["on_cap"] == separate.get_state()[12 * m + 7]
    assert state["ratio"] == separate.get_state()[11 * m + 7]
