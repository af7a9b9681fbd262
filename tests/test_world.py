"""Tests of the collision-course generator, the World and the rollout helper."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sb3_colregs.colregs.encounters import ColregsConfig, Encounter
from sb3_colregs.colregs.geometry import cpa
from sb3_colregs.colregs.tracker import RoleTracker
from sb3_colregs.scenarios.encounter_geometry import place_on_collision_course
from sb3_colregs.scenarios.generators import generate
from sb3_colregs.world.energy import brake_power
from sb3_colregs.world.rollout import goal_seeking_controller, plot_rollout, rollout
from sb3_colregs.world.spec import (
    CurrentSpec,
    IslandSpec,
    OwnShipSpec,
    ScenarioSpec,
    TargetSpec,
)
from sb3_colregs.world.vessel import VIKNES_830
from sb3_colregs.world.world import World, WorldConfig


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


# ----------------------------------------------------------------------------- World

L = VIKNES_830.length


def _open_water(start=(1000.0, 5000.0), heading=0.0, speed=5.0, goal=(9000.0, 5000.0), **kw) -> ScenarioSpec:
    return ScenarioSpec("t", OwnShipSpec(start=start, heading=heading, speed=speed, goal=goal), **kw)


def _run_straight(world: World, steps: int, speed: float = 5.0) -> None:
    for _ in range(steps):
        world.step(0.0, speed)


def test_own_ship_straight_line_and_uniform_current() -> None:
    # Zero rudder, speed command = speed: the own ship runs a straight line at U (closed form).
    w = World(_open_water(), np.random.default_rng(0))
    _run_straight(w, 100)
    assert w.time == 100.0 and w.n_steps == 100
    np.testing.assert_allclose(w.fleet.position[0], [1500.0, 5000.0], atol=1e-9)
    # Uniform current (0.5, 0.2) m/s: ground track = water track + c t.
    w = World(_open_water(current=CurrentSpec(uniform=(0.5, 0.2))), np.random.default_rng(0))
    traj0 = w.trajectory()
    assert traj0.speed[0, 0] == pytest.approx(math.hypot(5.5, 0.2))  # current already in the t=0 sample
    assert traj0.course[0, 0] == pytest.approx(math.atan2(0.2, 5.5))
    _run_straight(w, 100)
    np.testing.assert_allclose(w.fleet.position[0], [1000.0 + 550.0, 5000.0 + 20.0], atol=1e-9)
    np.testing.assert_allclose(w.velocity[0], [5.5, 0.2], atol=1e-12)


def test_energy_matches_power_times_time() -> None:
    w = World(_open_water(), np.random.default_rng(0))
    _run_straight(w, 60)
    expected = float(brake_power(VIKNES_830, 5.0, 0.0)) * 60.0 * 1e-6
    assert w.energy_mj == pytest.approx(expected, rel=1e-12)
    # With rudder and speed changes: rectangle rule on the end-of-step state, as EnergyMeter.update.
    w = World(_open_water(), np.random.default_rng(0))
    total = 0.0
    for k in range(80):
        w.step(0.3 * math.sin(0.1 * k), 3.0 + 0.05 * k)
        total += float(brake_power(VIKNES_830, w.fleet.speed[0], w.fleet.rudder[0])) * 1.0
    assert w.energy_mj == pytest.approx(total * 1e-6, rel=1e-12)


def test_grounding_and_out_of_area_steps() -> None:
    # Island edge 1000 m ahead; grounding when distance < L/2: 1000 - 5 t < L/2 first at t = 200 s.
    island = IslandSpec([(2000.0, 4000.0), (2000.0, 6000.0), (2500.0, 6000.0), (2500.0, 4000.0)])
    w = World(_open_water(islands=[island]), np.random.default_rng(0))
    t_hand = math.floor((1000.0 - L / 2) / 5.0) + 1
    while not w.grounded:
        w.step(0.0, 5.0)
        assert w.n_steps <= t_hand
    assert w.n_steps == t_hand
    assert w.land_distance == pytest.approx(1000.0 - 5.0 * t_hand, abs=1e-6)
    # Area edge at north 10000 from 9900 at 5 m/s: still inside at t = 20 (on the edge), out at t = 21.
    w = World(_open_water(start=(9900.0, 5000.0), goal=(9000.0, 5000.0)), np.random.default_rng(0))
    _run_straight(w, 20)
    assert not w.out_of_area
    w.step(0.0, 5.0)
    assert w.out_of_area


def _constant_targets(targets: list[TargetSpec], **kw) -> ScenarioSpec:
    return _open_water(targets=targets, **kw)


def test_cpa_of_hand_built_crossing() -> None:
    # generate("crossing", jitter=False, variant="simultaneous"): DCPA 0/0/0/100 m at TCPA 640/720/800/880 s.
    w = World(generate("crossing", np.random.default_rng(0), jitter=False, variant="simultaneous"),
              np.random.default_rng(0))
    np.testing.assert_allclose(w.dcpa, [0.0, 0.0, 0.0, 100.0], atol=1e-6)
    np.testing.assert_allclose(w.tcpa, [640.0, 720.0, 800.0, 880.0], atol=1e-9)
    np.testing.assert_allclose(w.ranges, np.hypot(*(w.fleet.position[1:] - w.fleet.position[0]).T))
    _run_straight(w, 100)
    np.testing.assert_allclose(w.tcpa, [540.0, 620.0, 700.0, 780.0], atol=1e-6)
    np.testing.assert_allclose(w.dcpa, [0.0, 0.0, 0.0, 100.0], atol=1e-6)


def test_collision_head_on_at_hand_step() -> None:
    # Head-on at 5 + 5 m/s from 1000 m: range 1000 - 10 t < L first at t = floor((1000 - L)/10) + 1.
    ts = TargetSpec("ho", "viknes830", 2000.0, 5000.0, math.pi, 5.0)
    w = World(_constant_targets([ts]), np.random.default_rng(0))
    t_hand = math.floor((1000.0 - L) / 10.0) + 1
    while not w.collision:
        w.step(0.0, 5.0)
        assert w.n_steps <= t_hand
    assert w.n_steps == t_hand and w.collided.tolist() == [True]
    assert w.collision_distance[0] == pytest.approx(L)


def test_swept_collision_between_samples() -> None:
    # Head-on at 10 + 10 m/s, lateral offset 5 m, closest approach at t = 100.5 s (between samples):
    # the sampled ranges at 100 and 101 s are hypot(10, 5) = 11.2 m > L = 8.45 m, the swept minimum 5 m.
    ts = TargetSpec("fast", "viknes830", 1000.0 + 2010.0, 5005.0, math.pi, 10.0)
    spec = _constant_targets([ts], speed=10.0)
    w = World(spec, np.random.default_rng(0))
    _run_straight(w, 100, speed=10.0)
    assert w.ranges[0] == pytest.approx(math.hypot(10.0, 5.0), abs=1e-6) and not w.collision
    w.step(0.0, 10.0)
    assert w.ranges[0] == pytest.approx(math.hypot(10.0, 5.0), abs=1e-6)
    assert w.collision and w.min_range[0] == pytest.approx(5.0, abs=1e-6)


def test_roles_match_an_independent_tracker() -> None:
    cfg = ColregsConfig()
    w = World(generate("crossing", np.random.default_rng(3)), np.random.default_rng(3))
    tracker = RoleTracker(4, cfg, own_length=L, ts_length=np.full(4, L))
    latched_seen = [set() for _ in range(4)]
    for _ in range(1400):
        w.step(0.0, 5.0)
        pos, vel = w.fleet.position, w.velocity
        ref = tracker.update(
            pos[0],
            math.atan2(vel[0, 1], vel[0, 0]),
            math.hypot(*vel[0]),
            pos[1:],
            np.arctan2(vel[1:, 1], vel[1:, 0]),
            np.hypot(vel[1:, 0], vel[1:, 1]),
        )
        np.testing.assert_array_equal(w.roles, ref)
        for j, r in enumerate(w.roles):
            if r:
                latched_seen[j].add(int(r))
    # A straight own ship meets each target in the situation the generator built.
    expected = [
        Encounter.HEAD_ON,
        Encounter.CROSSING_GIVE_WAY,
        Encounter.CROSSING_STAND_ON,
        Encounter.OVERTAKING_GIVE_WAY,
    ]
    assert [s for s in latched_seen] == [{int(e)} for e in expected]


def test_same_seed_same_episode_and_snapshot_restore() -> None:
    targets = [
        TargetSpec("e1", "viknes830", 6000.0, 5000.0, math.pi, 4.0, behaviour="erratic"),
        TargetSpec("e2", "viknes830", 4000.0, 7000.0, -math.pi / 2, 4.0, behaviour="erratic"),
    ]
    spec = _constant_targets(targets, current=CurrentSpec(uniform=(0.1, 0.0)))

    def drive(w: World, n: int, k0: int = 0) -> None:
        for k in range(k0, k0 + n):
            w.step(0.1 * math.sin(0.01 * k), 4.0 + math.cos(0.02 * k))

    a, b = World(spec, np.random.default_rng(7)), World(spec, np.random.default_rng(7))
    drive(a, 300)
    drive(b, 300)
    np.testing.assert_array_equal(a.trajectory().position, b.trajectory().position)
    c = World(spec, np.random.default_rng(8))
    drive(c, 300)
    assert not np.array_equal(a.trajectory().position, c.trajectory().position)

    snap = a.snapshot()
    drive(a, 200, 300)
    first = (a.trajectory(), a.roles.copy(), a.ranges.copy(), a.energy_mj, a.time)
    a.restore(snap)
    assert a.time == 300.0 and a.trajectory().n_steps == 301
    drive(a, 200, 300)
    second = (a.trajectory(), a.roles.copy(), a.ranges.copy(), a.energy_mj, a.time)
    for name in ("time", "position", "heading", "course", "speed"):
        np.testing.assert_array_equal(getattr(first[0], name), getattr(second[0], name))
    np.testing.assert_array_equal(first[1], second[1])
    np.testing.assert_array_equal(first[2], second[2])
    assert first[3] == second[3] and first[4] == second[4]


def test_trajectory_recording_and_record_off() -> None:
    w = World(generate("crossing", np.random.default_rng(0)), np.random.default_rng(0))
    _run_straight(w, 40)
    traj = w.trajectory()
    assert traj.n_steps == 41 and traj.n_vessels == 5
    np.testing.assert_allclose(traj.time, np.arange(41.0))
    np.testing.assert_array_equal(traj.position[-1], w.fleet.position)
    assert traj.names[0] == "own_ship"
    # The preallocated buffers grow past a short time limit without losing rows.
    w = World(_open_water(time_limit=10.0), np.random.default_rng(0))
    _run_straight(w, 40)
    traj = w.trajectory()
    assert traj.n_steps == 41
    np.testing.assert_allclose(traj.position[:, 0, 0], 1000.0 + 5.0 * np.arange(41.0), atol=1e-9)
    w = World(generate("crossing", np.random.default_rng(0)), np.random.default_rng(0), WorldConfig(record=False))
    _run_straight(w, 5)
    with pytest.raises(RuntimeError, match="record=False"):
        w.trajectory()
    with pytest.raises(ValueError, match="collision_margin"):
        WorldConfig(collision_margin=-1.0)


# ----------------------------------------------------------------------------- rollout + CLI


def test_rollout_reaches_goal_at_hand_step() -> None:
    # Straight at the goal 1000 m ahead at 5 m/s, goal radius 50 m: 1000 - 5 t <= 50 first at t = 190 s.
    spec = _open_water(goal=(2000.0, 5000.0))
    world = World(spec, np.random.default_rng(0))
    res = rollout(world, goal_seeking_controller(world), max_steps=1000)
    assert res.outcome == "goal" and res.steps == 190
    assert res.events == [{"time": 190.0, "step": 190, "kind": "goal", "target": None}]
    assert res.trajectory.n_steps == 191
    assert res.compliance.n_encounters == 0 and res.compliance.compliance_rate is None
    with pytest.raises(ValueError, match="rng"):
        rollout(spec, goal_seeking_controller(world))


def test_rollout_limits() -> None:
    spec = _open_water(time_limit=30.0)
    res = rollout(spec, lambda w: (0.0, 5.0), rng=np.random.default_rng(0))
    assert res.outcome == "time_limit" and res.steps == 30
    res = rollout(_open_water(), lambda w: (0.0, 5.0), max_steps=12, rng=np.random.default_rng(0))
    assert res.outcome == "max_steps" and res.steps == 12


def test_rollout_collision_scoring_and_plot(tmp_path) -> None:
    import json

    import matplotlib.image as mpimg

    spec = generate("crossing", np.random.default_rng(0), jitter=False, variant="simultaneous")
    res = rollout(spec, lambda w: (0.0, 5.0), rng=np.random.default_rng(0))
    # Exact collision course with the head-on target (DCPA 0 at 640 s): hit when 6400 - 10 t < L.
    assert res.outcome == "collision" and res.steps == math.floor((6400.0 - L) / 10.0) + 1
    assert res.events[-1]["kind"] == "collision" and res.events[-1]["target"] == "head_on"
    assert res.roles[0] == [Encounter.HEAD_ON]
    assert res.compliance.n_encounters >= 1
    assert any(e.target == 1 and not e.compliant and "safety" in e.failed_rules for e in res.compliance.encounters)
    json.dumps(res.summary())
    png = plot_rollout(res, tmp_path / "r.png")
    img = mpimg.imread(png)
    assert img.ndim == 3 and img.shape[0] > 300 and img.shape[1] > 300


def test_cli_writes_outputs(tmp_path, capsys) -> None:
    import json

    from sb3_colregs.rollout import main

    out = tmp_path / "demo"
    assert main(["--scenario", "imazu", "--opt", "case=1", "--seed", "0", "--out", str(out), "--max-steps", "50"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scenario"] == "imazu-1" and summary["steps"] == 50 and summary["outcome"] == "max_steps"
    assert (out / "imazu-1_seed0.png").stat().st_size > 10_000
    reloaded = ScenarioSpec.load(out / "scenario.yaml")
    assert reloaded.targets[0].position == pytest.approx((9000.0, 5000.0))
    assert "imazu-1" in capsys.readouterr().out
