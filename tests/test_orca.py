"""ORCA solver: a hand-computed two-agent case, the RVO2 library as an oracle, and the collision-free guarantee."""

import numpy as np
import pytest

from sb3_colregs.control.orca import orca_velocities


def test_head_on_pair_by_hand():
    # A at (0,0) moving +x at 1 m/s, B at (10,0) moving -x, radii 1, τ = 10 s.
    # Hand computation: relPos p = (10,0), relVel = (2,0), w = relVel - p/τ = (1,0); w·p > 0 -> the leg
    # projection; leg = √(100 - 4) = √96; det(p, w) = 0 -> right leg, direction d = -(10√96, -20)/100;
    # u = (relVel·d) d - relVel = (-0.08, -0.04√96); the half-plane passes through vA + u/2 = (0.96, -0.02√96)
    # and the preferred velocity (1,0) violates it and projects exactly onto that point.
    leg = np.sqrt(96.0)
    d = -np.array([10 * leg, -20.0]) / 100.0
    rel_vel = np.array([2.0, 0.0])
    u = (rel_vel @ d) * d - rel_vel
    expected_a = np.array([1.0, 0.0]) + 0.5 * u
    out = orca_velocities(
        np.array([[0.0, 0.0], [10.0, 0.0]]), np.array([[1.0, 0.0], [-1.0, 0.0]]), np.ones(2),
        np.array([[1.0, 0.0], [-1.0, 0.0]]), np.full(2, 2.0), time_horizon=10.0, time_step=1.0,
    )
    np.testing.assert_allclose(out[0], expected_a, atol=1e-12)
    np.testing.assert_allclose(out[1], -expected_a, atol=1e-12)  # reciprocal: mirror image
    np.testing.assert_allclose(expected_a, [0.96, -0.02 * leg], atol=1e-12)


def test_free_preferred_velocity_is_kept_and_speed_limited():
    # Agents far apart and diverging: the preferred velocity is returned (clipped to the max speed disc).
    out = orca_velocities(
        np.array([[0.0, 0.0], [100.0, 0.0]]), np.array([[-1.0, 0.0], [1.0, 0.0]]), np.ones(2),
        np.array([[-3.0, 4.0], [0.5, 0.0]]), np.array([2.5, 1.0]), time_horizon=5.0, time_step=0.5,
    )
    np.testing.assert_allclose(out[0], [-1.5, 2.0])  # |(-3,4)| = 5 scaled to 2.5
    np.testing.assert_allclose(out[1], [0.5, 0.0])


def _min_distance(p, v, horizon):
    # Distance between two straight-line movers minimised in closed form over [0, horizon].
    dp, dv = p[1] - p[0], v[1] - v[0]
    t = 0.0 if dv @ dv == 0 else np.clip(-(dp @ dv) / (dv @ dv), 0.0, horizon)
    return np.linalg.norm(dp + t * dv)


def test_reciprocal_pairs_are_collision_free_within_the_horizon():
    rng = np.random.default_rng(1)
    tau = 8.0
    checked = 0
    for _ in range(300):
        p = rng.uniform(-15, 15, (2, 2))
        r = rng.uniform(0.5, 1.5, 2)
        if np.linalg.norm(p[1] - p[0]) <= r.sum() + 0.1:
            continue
        pref = rng.uniform(-2, 2, (2, 2))
        out = orca_velocities(p, pref, r, pref, np.full(2, 4.0), tau, 0.5)
        # Feasible two-agent case: ORCA guarantees no collision within τ (up to round-off).
        assert _min_distance(p, out, tau) >= r.sum() - 1e-6
        checked += 1
    assert checked > 200


def test_full_responsibility_avoids_a_non_reciprocating_target():
    rng = np.random.default_rng(2)
    tau = 10.0
    for _ in range(200):
        own = np.zeros(2)
        target = rng.uniform(-30, 30, 2)
        if np.linalg.norm(target) < 6:
            continue
        v_t = rng.uniform(-1.5, 1.5, 2)
        pref = rng.uniform(-2, 2, 2)
        out = orca_velocities(np.stack([own, target]), np.stack([pref, v_t]), np.array([2.0, 2.0]),
                              np.stack([pref, v_t]), np.array([3.0, 1e-9]), tau, 1.0, responsibility=1.0)
        # The target keeps its velocity (it does not reciprocate); own ship alone must clear it.
        assert _min_distance(np.stack([own, target]), np.stack([out[0], v_t]), tau) >= 4.0 - 1e-6


def test_matches_rvo2_library():
    pyrvo = pytest.importorskip("pyrvo")
    rng = np.random.default_rng(0)
    tau, dt = 5.0, 0.25
    for _ in range(150):
        n = int(rng.integers(2, 7))
        p = rng.uniform(-20, 20, (n, 2))
        v = rng.uniform(-2, 2, (n, 2))
        r = rng.uniform(0.5, 2, n)
        pref = rng.uniform(-2, 2, (n, 2))
        s = rng.uniform(1, 3, n)
        sim = pyrvo.RVOSimulator()
        sim.set_time_step(dt)
        for i in range(n):
            sim.add_agent((p[i, 0], p[i, 1]), 1e6, 100, tau, tau, float(r[i]), float(s[i]), (v[i, 0], v[i, 1]))
            sim.set_agent_pref_velocity(i, (pref[i, 0], pref[i, 1]))
        sim.do_step()
        oracle = np.array([[sim.get_agent_velocity(i).x, sim.get_agent_velocity(i).y] for i in range(n)])
        # RVO2 computes in float32: agreement to ~1e-5 m/s is the best that can be expected.
        np.testing.assert_allclose(orca_velocities(p, v, r, pref, s, tau, dt), oracle, atol=2e-5)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"positions": np.zeros((2, 3))}, "positions"),
        ({"velocities": np.full((2, 2), np.nan)}, "velocities"),
        ({"time_horizon": 0.0}, "time_horizon"),
        ({"responsibility": 1.5}, "responsibility"),
    ],
)
def test_bad_input_is_rejected(kwargs, message):
    args = {
        "positions": np.array([[0.0, 0.0], [5.0, 0.0]]), "velocities": np.zeros((2, 2)), "radii": np.ones(2),
        "preferred_velocities": np.zeros((2, 2)), "max_speeds": np.ones(2), "time_horizon": 5.0, "time_step": 1.0,
    }
    args.update(kwargs)
    with pytest.raises(ValueError, match=message):
        orca_velocities(**args)
