"""World with several controlled ships: commands, events between ships, relative kinematics, snapshots."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sb3_colregs.world.dynamics import VesselBatch
from sb3_colregs.world.spec import CurrentSpec, IslandSpec, OwnShipSpec, ScenarioSpec, TargetSpec
from sb3_colregs.world.traffic import BehaviourSpec, Traffic
from sb3_colregs.world.vessel import MARINER, VIKNES_830
from sb3_colregs.world.world import World, WorldConfig

L = VIKNES_830.length
DELTA_MAX = VIKNES_830.delta_max


def _spec(targets: list[TargetSpec], start=(1000.0, 5000.0), heading=0.0, speed=5.0, **kw) -> ScenarioSpec:
    own = OwnShipSpec(start=start, heading=heading, speed=speed, goal=(9000.0, 5000.0))
    return ScenarioSpec("multi", own, targets=targets, **kw)


def _far(name: str = "far", behaviour: str = "constant", **kw) -> TargetSpec:
    """A target far from everything else (north-bound, slow)."""
    return TargetSpec(name, "viknes830", 500.0, 500.0, 0.0, 2.0, behaviour=behaviour, **kw)


def _mixed_targets() -> list[TargetSpec]:
    return [
        TargetSpec("c", "viknes830", 1000.0, 8000.0, 0.0, 4.0),
        TargetSpec("e", "viknes830", 6000.0, 2000.0, 1.0, 4.0, behaviour="erratic",
                   behaviour_params={"mean_interval": 15.0}),
        TargetSpec("g", "viknes830", 3000.0, 5000.0, math.pi, 5.0, behaviour="give_way"),
    ]


# ----------------------------------------------------------------------------- commands
def test_two_controlled_ships_follow_their_own_commands() -> None:
    targets = _mixed_targets()
    w = World(_spec(targets), np.random.default_rng(4), controlled=(0, 1))
    assert w.controlled == (0, 1)
    # Independent integrations of the same commands, one vessel per batch.
    own = VesselBatch([VIKNES_830], 1000.0, 5000.0, 0.0, 5.0)
    ts = VesselBatch([VIKNES_830], 1000.0, 8000.0, 0.0, 4.0)
    for _ in range(300):
        w.step(np.array([DELTA_MAX, 0.0]), [5.0, 4.0])
        own.step(np.array([DELTA_MAX]), np.array([5.0]), None, 1.0)
        ts.step(np.array([0.0]), np.array([4.0]), None, 1.0)
    traj = w.trajectory()
    # Ship 1, zero rudder at its own speed, holds its course: the closed-form straight line.
    np.testing.assert_array_equal(traj.heading[:, 1], 0.0)
    np.testing.assert_allclose(traj.position[:, 1, 0], 1000.0 + 4.0 * np.arange(301.0), atol=1e-9)
    np.testing.assert_allclose(traj.position[:, 1, 1], 8000.0, atol=1e-9)
    np.testing.assert_array_equal(w.fleet.position[1], ts.position[0])
    # Ship 0, full starboard rudder, turns clockwise (heading increasing) along the single-vessel track.
    assert traj.heading[1, 0] > 0.0 and w.fleet.yaw_rate[0] > 0.0
    np.testing.assert_array_equal(w.fleet.position[0], own.position[0])
    np.testing.assert_array_equal(w.fleet.heading[0], own.heading[0])
    # The targets left uncontrolled (erratic: the only draws from the rng; give-way: reacts to the own ship)
    # move exactly as in a world where they are the only targets.
    w2 = World(_spec(targets[1:]), np.random.default_rng(4))
    for _ in range(300):
        w2.step(DELTA_MAX, 5.0)
    traj2 = w2.trajectory()
    np.testing.assert_array_equal(traj.position[:, 2:], traj2.position[:, 1:])
    np.testing.assert_array_equal(traj.heading[:, 2:], traj2.heading[:, 1:])
    np.testing.assert_array_equal(traj.position[:, 0], traj2.position[:, 0])
    assert np.ptp(traj2.heading[:, 1]) > 0.1  # the erratic target did change course


def test_target_commanded_as_its_behaviour_changes_nothing() -> None:
    # A constant-behaviour target heading due north in still water gets rudder 0 and its own speed from its
    # autopilot (exactly); driving it from outside with those commands must not change the own ship's view.
    # The third target stays with its behaviour in both worlds.
    targets = [
        TargetSpec("ahead", "viknes830", 1400.0, 5000.0, 0.0, 3.0),
        TargetSpec("side", "viknes830", 1200.0, 5300.0, 0.0, 5.0),
        TargetSpec("ho", "viknes830", 4000.0, 5030.0, math.pi, 5.0),
    ]
    a = World(_spec(targets), np.random.default_rng(0))
    b = World(_spec(targets), np.random.default_rng(0), controlled=(0, 1, 2))
    met = False
    for k in range(400):
        r = 0.05 * math.sin(0.02 * k)
        a.step(r, 5.0)
        b.step([r, 0.0, 0.0], [5.0, 3.0, 5.0])
        for name in ("ranges", "dcpa", "tcpa", "roles", "min_range", "collided"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
        assert (a.collision, a.goal_distance, a.energy_mj) == (b.collision, b.goal_distance, b.energy_mj)
        met |= bool(a.roles.any())
    np.testing.assert_array_equal(a.trajectory().position, b.trajectory().position)
    assert met  # the own ship did meet the targets (latched roles)


# ----------------------------------------------------------------------------- events between controlled ships
def test_head_on_between_controlled_targets_at_hand_step() -> None:
    # Ships 1 (Viknes, 5 m/s north) and 2 (Mariner, 4 m/s south) head-on from 3000 m apart, margin 2 m:
    # contact when 3000 - 9 t < (L1 + L2)/2 + 2, first at t = floor((3000 - d)/9) + 1. The own ship is far.
    margin = 2.0
    d = 0.5 * (VIKNES_830.length + MARINER.length) + margin
    targets = [
        TargetSpec("a", "viknes830", 3000.0, 8000.0, 0.0, 5.0),
        TargetSpec("b", "mariner", 6000.0, 8000.0, math.pi, 4.0),
        _far(),
    ]
    w = World(_spec(targets), np.random.default_rng(0), WorldConfig(collision_margin=margin), controlled=(0, 1, 2))
    t_hand = math.floor((3000.0 - d) / 9.0) + 1
    assert (3000.0 - d) / 9.0 % 1.0 > 0.01  # not on a sample boundary
    while not w.ship_collided.any():
        assert w.collided_pairs == [] and not w.collision
        w.step([0.0, 0.0, 0.0], [5.0, 5.0, 4.0])
        assert w.n_steps <= t_hand
    assert w.n_steps == t_hand
    assert w.collided_pairs == [(1, 2)]
    assert w.ship_collided.tolist() == [False, True, True]
    assert not w.collision and not w.collided.any()
    gap = w.fleet.north[2] - w.fleet.north[1]
    assert gap == pytest.approx(3000.0 - 9.0 * t_hand, abs=1e-6) and gap < d


def test_head_on_own_ship_with_controlled_and_uncontrolled() -> None:
    # Own ship and controlled ship 1 head-on at 5 + 5 m/s from 1000 m; an uncontrolled constant target runs
    # into ship 2 (controlled, slow) from 600 m at 6 + 2 m/s. Contact steps by hand.
    targets = [
        TargetSpec("ho", "viknes830", 2000.0, 5000.0, math.pi, 5.0),
        TargetSpec("slow", "viknes830", 3000.0, 9000.0, 0.0, 2.0),
        TargetSpec("ram", "viknes830", 3600.0, 9000.0, math.pi, 6.0),
    ]
    w = World(_spec(targets), np.random.default_rng(0), controlled=(0, 1, 2))
    t_own = math.floor((1000.0 - L) / 10.0) + 1  # 100
    t_ram = math.floor((600.0 - L) / 8.0) + 1  # 74
    seen: dict[int, list[tuple[int, int]]] = {}
    for _ in range(t_own):
        w.step([0.0, 0.0, 0.0], [5.0, 5.0, 2.0])
        if w.collided_pairs:
            seen.setdefault(w.n_steps, w.collided_pairs)
            # the per-ship flags agree with the pairs, and the own ship's flags with its own test
            flags = [any(r in p for p in w.collided_pairs) for r in w.controlled]
            assert w.ship_collided.tolist() == flags
            assert w.ship_collided[0] == w.collision
    assert min(seen) == t_ram and seen[t_ram] == [(2, 3)]
    assert min(k for k, p in seen.items() if (0, 1) in p) == t_own
    assert w.collision and w.collided.tolist() == [True, False, False]
    assert (0, 1) in w.collided_pairs


def test_fast_crossing_between_samples_is_caught_by_the_swept_test() -> None:
    # Ship 1 north-bound and ship 2 east-bound at 10 m/s both reach (5000, 5000) at t = 101 s; with dt = 2 s the
    # samples at 100 and 102 s are hypot(10, 10) = 14.1 m apart (> L), the straight segment passes through 0 m.
    targets = [
        TargetSpec("n", "viknes830", 5000.0 - 1010.0, 5000.0, 0.0, 10.0),
        TargetSpec("e", "viknes830", 5000.0, 5000.0 - 1010.0, math.pi / 2, 10.0),
    ]
    w = World(_spec(targets, start=(500.0, 500.0)), np.random.default_rng(0), controlled=(0, 1, 2))
    for _ in range(50):
        w.step([0.0, 0.0, 0.0], [5.0, 10.0, 10.0], 2.0)
        assert w.collided_pairs == []
    rel = w.relative(1)
    assert rel.ranges[1] == pytest.approx(math.hypot(10.0, 10.0), abs=1e-6)
    w.step([0.0, 0.0, 0.0], [5.0, 10.0, 10.0], 2.0)
    assert w.relative(1).ranges[1] == pytest.approx(math.hypot(10.0, 10.0), abs=1e-6)
    assert w.collided_pairs == [(1, 2)] and w.ship_collided.tolist() == [False, True, True]
    w.step([0.0, 0.0, 0.0], [5.0, 10.0, 10.0], 2.0)
    assert w.collided_pairs == []  # opening again


def test_grounding_and_out_of_area_of_a_controlled_target() -> None:
    # Ship 1 runs north at 5 m/s at an island 1000 m ahead (grounding when 1000 - 5 t < L/2, t = 200 s);
    # ship 2 runs north from 9900 m and leaves the area (edge 10000 m) at t = 21 s. The own ship stays clear.
    island = IslandSpec([(3000.0, 7000.0), (3000.0, 9000.0), (3500.0, 9000.0), (3500.0, 7000.0)])
    targets = [
        TargetSpec("g", "viknes830", 2000.0, 8000.0, 0.0, 5.0),
        TargetSpec("o", "viknes830", 9900.0, 2000.0, 0.0, 5.0),
    ]
    w = World(_spec(targets, islands=[island]), np.random.default_rng(0), controlled=(0, 1, 2))
    t_ground = math.floor((1000.0 - L / 2) / 5.0) + 1
    for _ in range(t_ground):
        assert not w.ship_grounded.any()
        assert w.ship_out_of_area.tolist() == [False, False, w.n_steps >= 21]
        w.step([0.0, 0.0, 0.0], [5.0, 5.0, 5.0])
    assert w.ship_grounded.tolist() == [False, True, False] and not w.grounded
    assert w.ship_land_distance[1] == pytest.approx(1000.0 - 5.0 * t_ground, abs=1e-6)
    assert w.ship_land_distance[0] == w.land_distance
    assert w.ship_out_of_area.tolist() == [False, False, True] and not w.out_of_area


def test_single_controlled_ship_events_are_the_own_ships() -> None:
    ts = TargetSpec("ho", "viknes830", 2000.0, 5000.0, math.pi, 5.0)
    island = IslandSpec([(9000.0, 9000.0), (9000.0, 9500.0), (9500.0, 9500.0)])
    w = World(_spec([ts, _far()], islands=[island]), np.random.default_rng(0))
    assert w.controlled == (0,)
    while not w.collision:
        assert w.ship_collided.tolist() == [False] and w.collided_pairs == []
        w.step(0.0, 5.0)
    assert w.ship_collided.tolist() == [True] and w.collided_pairs == [(0, 1)]
    assert w.ship_grounded.tolist() == [w.grounded] and w.ship_out_of_area.tolist() == [w.out_of_area]
    assert w.ship_land_distance.tolist() == [w.land_distance]
    # a (1,)-shaped command is one command for the one controlled ship
    v = World(_spec([ts]), np.random.default_rng(0))
    u = World(_spec([ts]), np.random.default_rng(0))
    for k in range(20):
        v.step(0.01 * k, 4.0)
        u.step(np.array([0.01 * k]), [4.0])
    np.testing.assert_array_equal(v.trajectory().position, u.trajectory().position)


# ----------------------------------------------------------------------------- relative kinematics
def test_relative_zero_is_the_own_ship_arrays() -> None:
    current = CurrentSpec(uniform=(0.3, -0.2))
    for controlled in ((0,), (0, 2)):
        w = World(_spec(_mixed_targets(), current=current), np.random.default_rng(1), controlled=controlled)
        for k in range(60):
            if k % 20 == 0:  # t = 0 too: the ground velocity before the first step includes the current
                rel = w.relative(0)
                np.testing.assert_array_equal(rel.rows, [1, 2, 3])
                np.testing.assert_array_equal(rel.ranges, w.ranges)
                np.testing.assert_array_equal(rel.dcpa, w.dcpa)
                np.testing.assert_array_equal(rel.tcpa, w.tcpa)
                np.testing.assert_array_equal(rel.position, w.fleet.position[1:])
                np.testing.assert_array_equal(rel.velocity, w.velocity[1:])
                assert rel.ship == 0
            cmd = 0.1 * math.sin(0.1 * k)
            w.step(cmd, 5.0) if len(controlled) == 1 else w.step([cmd, -cmd], [5.0, 4.0])


def _hand_cpa(p: tuple[float, float], v: tuple[float, float]) -> tuple[float, float, float]:
    """(range, dcpa, tcpa) of relative position p and velocity v, plain floats."""
    rng = math.hypot(*p)
    v2 = v[0] ** 2 + v[1] ** 2
    if v2 < 1e-12:
        return rng, rng, 0.0
    return rng, abs(p[0] * v[1] - p[1] * v[0]) / math.sqrt(v2), -(p[0] * v[0] + p[1] * v[1]) / v2


def test_relative_of_a_target_against_hand_computation() -> None:
    # Straight lines at constant speed in a uniform current c: position p0 + (U (cos ψ, sin ψ) + c) t.
    c = (0.2, 0.1)
    starts = [((1000.0, 5000.0), 0.0, 5.0), ((3000.0, 4000.0), math.pi / 2, 4.0),
              ((2500.0, 7000.0), math.pi, 3.0), ((1500.0, 5500.0), 0.0, 5.0)]  # row 3: ship 0's velocity
    targets = [TargetSpec(f"t{i}", "viknes830", s[0][0], s[0][1], s[1], s[2]) for i, s in enumerate(starts[1:])]
    w = World(_spec(targets, current=CurrentSpec(uniform=c)), np.random.default_rng(0), controlled=(0, 1, 2, 3))
    t = 40.0
    for _ in range(int(t)):
        w.step([0.0] * 4, [s[2] for s in starts])
    pos = [(s[0][0] + (s[2] * math.cos(s[1]) + c[0]) * t, s[0][1] + (s[2] * math.sin(s[1]) + c[1]) * t)
           for s in starts]
    vel = [(s[2] * math.cos(s[1]) + c[0], s[2] * math.sin(s[1]) + c[1]) for s in starts]
    for ship in range(4):
        rel = w.relative(ship)
        others = [j for j in range(4) if j != ship]
        np.testing.assert_array_equal(rel.rows, others)
        np.testing.assert_allclose(rel.position, [pos[j] for j in others], atol=1e-8)
        np.testing.assert_allclose(rel.velocity, [vel[j] for j in others], atol=1e-9)
        for k, j in enumerate(others):
            p = (pos[j][0] - pos[ship][0], pos[j][1] - pos[ship][1])
            v = (vel[j][0] - vel[ship][0], vel[j][1] - vel[ship][1])
            rng, dcpa, tcpa = _hand_cpa(p, v)
            assert rel.ranges[k] == pytest.approx(rng, abs=1e-8)
            assert rel.dcpa[k] == pytest.approx(dcpa, abs=1e-6)
            assert rel.tcpa[k] == pytest.approx(tcpa, abs=1e-6)
    # rows 0 and 3 share a velocity: TCPA 0 and DCPA = range by convention
    rel = w.relative(3)
    assert rel.tcpa[0] == 0.0 and rel.dcpa[0] == rel.ranges[0] == pytest.approx(math.hypot(500.0, 500.0), abs=1e-8)
    # the views are fresh copies
    rel.ranges[:] = -1.0
    assert (w.relative(3).ranges > 0.0).all()


# ----------------------------------------------------------------------------- validation
def test_bad_controlled_commands_and_rows_raise() -> None:
    spec = _spec([_far("a"), TargetSpec("b", "viknes830", 500.0, 700.0, 0.0, 2.0)])  # n = 3
    rng = np.random.default_rng(0)
    for bad in ((1,), (), (0, 0), (0, 2, 1), (0, 3), (0, -1), (0, 1.0), (0, True), "0", 0, None):
        with pytest.raises(ValueError, match="controlled"):
            World(spec, rng, controlled=bad)
    w = World(spec, rng, controlled=[0, 2])
    assert w.controlled == (0, 2)
    for rudder, speed, name in (
        ([0.0, 0.0, 0.0], [5.0, 2.0], "rudder_cmd"),
        (0.0, [5.0, 2.0], "rudder_cmd"),
        ([0.0, 0.0], 5.0, "speed_cmd"),
        ([0.0, 0.0], [[5.0, 2.0]], "speed_cmd"),
        (["a", "b"], [5.0, 2.0], "rudder_cmd"),
    ):
        with pytest.raises(ValueError, match=name):
            w.step(rudder, speed)
    single = World(spec, rng)
    with pytest.raises(ValueError, match="rudder_cmd"):
        single.step([0.0, 0.1], 5.0)
    with pytest.raises(ValueError, match="speed_cmd"):
        single.step(0.0, np.zeros((1, 1)))
    with pytest.raises(ValueError, match="rudder_cmd"):
        single.step("hard a-starboard", 5.0)
    for bad in (-1, 3, 1.0, True):
        with pytest.raises(ValueError, match="ship"):
            w.relative(bad)
    specs = [BehaviourSpec("constant")]
    for bad in ([0], [1, 2], [2.0], [True]):
        with pytest.raises(ValueError, match="rows"):
            Traffic(specs, rng, rows=bad)
    fleet = VesselBatch([VIKNES_830] * 3, np.array([0.0, 500.0, 900.0]), 0.0, 0.0, 4.0)
    tr = Traffic(specs * 2, rng, rows=[1, 2])
    hdg, spd = tr.commands(0.0, fleet)
    np.testing.assert_array_equal(hdg, [0.0, 0.0])
    np.testing.assert_array_equal(spd, [4.0, 4.0])
    with pytest.raises(ValueError, match="rows"):
        Traffic(specs, rng, rows=[5]).commands(0.0, fleet)


# ----------------------------------------------------------------------------- snapshot / restore
def test_snapshot_restore_with_two_controlled_ships_repeats_the_future() -> None:
    # Controlled ship 2 runs head-on into the uncontrolled constant target 3 (contact from t = 60 s) and then
    # onto an island (t ~ 240 s); the snapshot is taken at t = 55 s, inside the swept test's gate, so the
    # pairwise state and the events are part of what must repeat. An erratic target draws from the rng.
    targets = [
        TargetSpec("e", "viknes830", 6000.0, 2000.0, 1.0, 4.0, behaviour="erratic",
                   behaviour_params={"mean_interval": 15.0}),
        TargetSpec("ctl", "viknes830", 1000.0, 5600.0, 0.0, 5.0),
        TargetSpec("ho", "viknes830", 1600.0, 5600.0, math.pi, 5.0),
    ]
    island = IslandSpec([(2200.0, 5400.0), (2200.0, 5800.0), (2600.0, 5800.0), (2600.0, 5400.0)])
    spec = _spec(targets, current=CurrentSpec(uniform=(0.05, 0.0)), islands=[island])
    w = World(spec, np.random.default_rng(9), controlled=(0, 2))

    def drive(k0: int, n: int) -> list[tuple]:
        out = []
        for k in range(k0, k0 + n):
            w.step([0.1 * math.sin(0.01 * k), 0.0], [4.0 + math.cos(0.02 * k), 5.0])
            rel = w.relative(2)
            out.append((w.collided_pairs, w.ship_collided.tolist(), w.ship_grounded.tolist(),
                        w.ship_out_of_area.tolist(), w.ship_land_distance.tolist(), rel.ranges.tolist(),
                        rel.dcpa.tolist(), rel.tcpa.tolist(), w.ranges.tolist(), w.dcpa.tolist(), w.roles.tolist(),
                        w.min_range.tolist(), w.energy_mj))
        return out

    drive(0, 55)
    snap = w.snapshot()
    first = drive(55, 250)
    traj1 = w.trajectory()
    assert first[60 - 56][0] == [(2, 3)] and first[60 - 57][0] == []  # contact from step 60 (hand: 600 m, 10 m/s)
    assert any(step[2][1] for step in first)  # ship 2 did ground
    w.restore(snap)
    assert w.time == 55.0
    second = drive(55, 250)
    traj2 = w.trajectory()
    assert first == second
    for name in ("time", "position", "heading", "course", "speed"):
        np.testing.assert_array_equal(getattr(traj1, name), getattr(traj2, name))
    # the snapshot stays reusable
    w.restore(snap)
    assert drive(55, 250) == first
