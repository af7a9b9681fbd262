"""Controller interface, heading controller, LOS guidance, ORCA vessel controller, SB3 wrapper, factory and CLI."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import sb3_colregs  # noqa: F401  (registers the envs)
from sb3_colregs.control import (
    CLASSICAL_KINDS,
    ColregsExpert,
    ColregsExpertConfig,
    ORCAConfig,
    ORCAController,
    SB3Controller,
    load_controller,
)
from sb3_colregs.navigation.steering import HeadingController, lookahead_point
from sb3_colregs.world.dynamics import VesselBatch
from sb3_colregs.world.spec import CurrentSpec, OwnShipSpec, ScenarioSpec, TargetSpec
from sb3_colregs.world.vessel import MARINER, VIKNES_830
from sb3_colregs.world.world import World

# docs/reference/vessels.md: Viknes 830 δ_max = 30°, r_max = 15°/s.
VIKNES_DELTA_MAX = math.radians(30.0)
VIKNES_R_MAX = math.radians(15.0)


# ----------------------------------------------------------------------------- heading controller
@pytest.mark.parametrize(("params", "speed", "step_deg"), [(VIKNES_830, 5.0, 2.0), (VIKNES_830, 5.0, 120.0),
                                                          (MARINER, 7.7, 10.0)])
def test_heading_controller_settles_within_limits(params, speed, step_deg):
    hc = HeadingController(params)
    b = VesselBatch([params], north=0.0, east=0.0, heading=0.0, speed=speed)
    target = math.radians(step_deg)
    n = int(6 * hc.tau_psi)
    heading, rate, rudder = np.empty(n), np.empty(n), np.empty(n)
    for k in range(n):
        d = hc.rudder(target, b.heading, b.yaw_rate, b.speed)
        rudder[k] = d[0]
        b.step(d, np.array([speed]), None, 1.0)
        heading[k], rate[k] = b.heading[0], b.yaw_rate[0]
    assert np.abs(rudder).max() <= params.delta_max + 1e-12
    assert np.abs(rate).max() <= params.r_max * (speed / params.U_ref if params.speed_scaling else 1.0) + 1e-9
    # Cascade with τ_ψ >= 3 τ_r is near critically damped (ζ ≈ 0.97 on the linear model): overshoot well under 1 %.
    assert heading.max() <= target * 1.01
    # ...and after 5 heading time constants e^-5 < 1 % of the step remains.
    assert abs(target - heading[int(5 * hc.tau_psi)]) < 0.01 * target


def test_heading_controller_turns_the_short_way_and_rejects_bad_constants():
    hc = HeadingController(VIKNES_830)
    # From 170° to -170° is 20° to starboard, not 340° to port.
    assert hc.rudder(math.radians(-170.0), math.radians(170.0), 0.0, 5.0) > 0
    with pytest.raises(ValueError, match="rate_time_constant"):
        HeadingController(VIKNES_830, rate_time_constant=0.0)
    # Defaults from the module docstring: τ_r = T/4 and τ_ψ = 3 τ_r with T = T1 of the first-order Viknes.
    assert hc.tau_r == pytest.approx(VIKNES_830.T1 / 4)
    assert hc.tau_psi == pytest.approx(3 * VIKNES_830.T1 / 4)


def test_lookahead_point_on_an_l_shaped_route():
    route = np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 100.0]])
    # 50 m done, 80 m more: 50 m to the corner, then 30 m east.
    np.testing.assert_allclose(lookahead_point(route, 50.0, 80.0), [100.0, 30.0])
    np.testing.assert_allclose(lookahead_point(route, 0.0, 20.0), [20.0, 0.0])
    np.testing.assert_allclose(lookahead_point(route, 150.0, 500.0), [100.0, 100.0])  # clipped at the goal


# ----------------------------------------------------------------------------- ORCA
def _head_on_world(target: bool = True, current=(0.0, 0.0)) -> World:
    targets = [TargetSpec(name="ts", vessel_class="viknes830", north=3000.0, east=5000.0, course=-math.pi,
                          speed=5.0)] if target else []
    spec = ScenarioSpec(name="head-on", own_ship=OwnShipSpec(start=(1000.0, 5000.0), heading=0.0, speed=5.0,
                                                            goal=(5000.0, 5000.0)),
                        targets=targets, current=CurrentSpec(uniform=current), time_limit=2000.0)
    return World(spec, np.random.default_rng(0))


def _orca(world: World, **cfg) -> ORCAController:
    c = ORCAController(ORCAConfig(**cfg))
    c.cruise_speed = 5.0
    c.setup(world.params[0], 1.0)
    return c


def _run_orca(world: World, ctrl: ORCAController, steps: int) -> None:
    route = np.array([[1000.0, 5000.0], [5000.0, 5000.0]])
    for _ in range(steps):
        along = float(world.fleet.north[0]) - 1000.0  # projection on the straight route
        world.step(*ctrl.commands(world, route, along), 1.0)
        if world.collision or world.goal_distance < 50.0:
            break


def test_orca_avoids_a_head_on_target_in_a_world_rollout():
    # Both ships at 5 m/s on reciprocal courses, DCPA 0: without avoidance they collide at t = 200 s.
    ctrl_off = _orca(world := _head_on_world(), neighbour_range=1.0)  # sees nobody: plain LOS
    _run_orca(world, ctrl_off, 400)
    assert world.collision
    world = _head_on_world()
    ctrl = _orca(world)
    _run_orca(world, ctrl, 1200)
    assert not world.collision
    # ORCA keeps |relative velocity| out of the cone of the combined radius (L_os + L_ts)/2 + margin (158 m);
    # the ship's turn lag may eat into it, but the scorer's safe distance R_min = 100 m must hold.
    assert world.min_range[0] >= 100.0
    assert world.goal_distance < 50.0  # and it still gets to the goal


def test_orca_without_targets_steers_for_the_route_and_holds_cruise_speed():
    world = _head_on_world(target=False)
    ctrl = _orca(world)
    route = np.array([[1000.0, 5000.0], [1000.0, 6000.0]])  # route due east, ship heading north
    rudder, speed = ctrl.commands(world, route, 0.0)
    assert rudder > 0  # turn to starboard (east)
    assert ctrl.last_heading_cmd == pytest.approx(math.pi / 2)
    assert speed == pytest.approx(5.0)


def test_orca_compensates_the_current():
    # Want 5 m/s north over ground in a 1 m/s eastward current: water velocity (5, -1) m/s.
    world = _head_on_world(target=False, current=(0.0, 1.0))
    ctrl = _orca(world)
    route = np.array([[1000.0, 5000.0], [5000.0, 5000.0]])
    _, speed = ctrl.commands(world, route, 0.0)
    assert speed == pytest.approx(math.sqrt(26.0))
    assert ctrl.last_heading_cmd == pytest.approx(math.atan2(-1.0, 5.0))


def test_orca_config_validation_names_the_field():
    with pytest.raises(ValueError, match="time_horizon"):
        ORCAConfig(time_horizon=0.0)
    with pytest.raises(ValueError, match="safety_margin"):
        ORCAConfig(safety_margin=-1.0)


def test_orca_controller_drives_the_env():
    env = gym.make("ColregsCrossing-v0")
    ctrl = load_controller("orca")
    obs, _ = env.reset(seed=0)
    ctrl.reset(env)
    action = ctrl.act(env, obs)
    assert action.shape == (2,) and action.dtype == np.float32
    assert np.all(np.abs(action) <= 1.0)
    u = env.unwrapped
    rudder, speed = ctrl.commands(u.world, u.coordinator.route, u.guidance.along_track)
    np.testing.assert_allclose(u.action_to_commands(action), (rudder, speed), atol=1e-5 * 10.0)
    # At the start the crossing's targets are kilometres away: ORCA keeps the preferred velocity, and the speed
    # part maps the cruise speed 5 m/s into [U_min, U_max] = [0, 10] m/s: action 0.
    np.testing.assert_allclose(ctrl.last_velocity, ctrl.last_preferred)
    assert action[1] == pytest.approx(0.0, abs=1e-6)
    env.close()


# ----------------------------------------------------------------------------- factory and SB3 wrapper
def test_load_controller_errors(tmp_path):
    with pytest.raises(ValueError, match="unknown controller 'pid'"):
        load_controller("pid")
    with pytest.raises(ValueError, match="takes no model"):
        load_controller("orca", tmp_path / "x.zip")
    with pytest.raises(ValueError, match="needs a model file"):
        load_controller("tesac")
    env = gym.make("ColregsCrossing-v0")
    with pytest.raises(FileNotFoundError, match="model file not found"):
        load_controller("sac", tmp_path / "missing.zip", env)
    bad = tmp_path / "bad.zip"
    bad.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="could not load"):
        load_controller("sac", bad, env)
    env.close()


def _sac(env):
    from stable_baselines3 import SAC

    return SAC("MlpPolicy", env, buffer_size=1, learning_starts=0, policy_kwargs={"net_arch": [16]}, seed=0,
               device="cpu")


def test_sb3_controller_flattens_for_a_flat_model_and_rejects_a_foreign_one(tmp_path):
    from gymnasium.wrappers import FlattenObservation

    env = gym.make("ColregsNav-v0", scenario="crossing", scenario_kwargs={"route_length": 1500.0})
    model = _sac(FlattenObservation(env))
    path = tmp_path / "flat_sac.zip"
    model.save(path)
    ctrl = load_controller("sac", path, env)
    assert isinstance(ctrl, SB3Controller)
    obs, _ = env.reset(seed=0)
    ctrl.reset(env)
    a = ctrl.act(env, obs)
    expected, _ = model.predict(gym.spaces.flatten(env.observation_space, obs), deterministic=True)
    np.testing.assert_array_equal(a, expected.astype(np.float32))
    foreign = _sac(gym.make("Pendulum-v1"))
    foreign.save(tmp_path / "pendulum.zip")
    with pytest.raises(ValueError, match="does not match"):
        load_controller("sac", tmp_path / "pendulum.zip", env)
    env.close()


# ----------------------------------------------------------------------------- the COLREGs expert
def test_load_controller_builds_the_colregs_expert(tmp_path):
    assert "colregs" in CLASSICAL_KINDS
    ctrl = load_controller("colregs")
    assert isinstance(ctrl, ColregsExpert) and ctrl.name == "colregs"
    assert isinstance(load_controller("COLREGS", config=ColregsExpertConfig(lookahead=200.0)), ColregsExpert)
    with pytest.raises(ValueError, match="takes no model"):
        load_controller("colregs", tmp_path / "x.zip")


def test_colregs_expert_drives_the_env_with_its_own_role_aware_stack():
    env = gym.make("ColregsCrossing-v0")
    u = env.unwrapped
    obs, _ = env.reset(seed=0)
    state = u.np_random.bit_generator.state
    ctrl = load_controller("colregs")
    ctrl.reset(env)
    # Its stack is its own (the env's stays role-agnostic) and draws its radar noise from a private generator.
    assert u.navigation.config.coordination == "role_agnostic"
    assert ctrl.stack is not u.navigation and ctrl.stack.config.coordination == "role_aware"
    assert u.np_random.bit_generator.state == state
    for _ in range(5):
        action = ctrl.act(env, obs)
        assert action.shape == (2,) and action.dtype == np.float32 and np.all(np.abs(action) <= 1.0)
        obs, *_ = env.step(action)
    # Far from every target: the route's line-of-sight course at the cruise speed (5 m/s → speed action 0).
    assert ctrl.stack.manoeuvre is None and action[1] == pytest.approx(0.0, abs=1e-6)
    env.close()


def test_evaluate_cli_accepts_the_colregs_controller(tmp_path):
    import json

    from sb3_colregs import evaluate

    out = tmp_path / "out"
    code = evaluate.main(["--controller", "colregs", "--controller", "orca", "--opt",
                          "scenario_kwargs={route_length: 1500}", "--episodes", "1", "--seeds", "3", "--out", str(out),
                          "--no-progress", "--no-plots"])
    assert code == 0
    doc = json.loads((out / "results.json").read_text())
    assert {e["controller"] for e in doc["episodes"]} == {"colregs", "orca"}
    assert all(e["status"] == "ok" and not e["collision"] for e in doc["episodes"])
    assert "colregs" in doc["summary"]
