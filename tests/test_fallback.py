"""The safety fallback: sensor loss mid-encounter hands control to the COLREGs expert and back (hysteresis)."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import sb3_colregs  # noqa: F401
from sb3_colregs.control import Controller
from sb3_colregs.control.fallback import FallbackConfig, HoldCourse, SafetyFallback
from sb3_colregs.envs.graph_features import IDX, POS_SCALE
from sb3_colregs.tesac.demonstrations import guidance_action
from sb3_colregs.world.spec import CurrentSpec, OwnShipSpec, ScenarioSpec, TargetSpec

LOSS_AT, BACK_AT = 60.0, 260.0


class Lookout(Controller):
    """Follows the route and turns hard to starboard while a node of the observation is ahead within 900 m: an
    observation-driven controller, blind when the observation is."""

    name = "lookout"

    def act(self, env, obs):
        nodes, mask = obs["nodes"][-1], obs["mask"][-1]
        x, y = nodes[1:, IDX["x"]] * POS_SCALE, nodes[1:, IDX["y"]] * POS_SCALE
        ahead = (mask[1:] > 0) & (x > 0) & (x < 900) & (np.abs(y) < 300)
        if ahead.any():
            return np.array([0.6, 0.0], dtype=np.float32)
        return guidance_action(env.unwrapped, 200.0, 0.0)


def _env(observation: str) -> gym.Env:
    ts = TargetSpec(name="ts", vessel_class="viknes830", north=3500.0, east=5000.0, course=-math.pi, speed=5.0)
    spec = ScenarioSpec(name="head-on", own_ship=OwnShipSpec(start=(1000.0, 5000.0), heading=0.0, speed=5.0,
                                                            goal=(6000.0, 5000.0)),
                        targets=[ts], current=CurrentSpec(uniform=(0.0, 0.0)), time_limit=600.0)
    # No risk replans: the route stays straight through the target, so only the look-out avoids it.
    return gym.make("ColregsNav-v0", scenario=spec, observation=observation, risk_replan_time=1e6)


def _run(observation: str, controller: Controller, lose: bool) -> tuple[bool, float, Controller]:
    env = _env(observation)
    obs, _ = env.reset(seed=0)
    controller.reset(env)
    u = env.unwrapped
    sensors = () if u.navigation.sensing is None else (u.navigation.sensing.radar, u.navigation.sensing.camera,
                                                       u.navigation.sensing.ais)
    collided, min_range = False, math.inf
    for _ in range(450):
        t = u.world.time
        if lose and t == LOSS_AT:
            for s in sensors:
                s.inject("loss", time=t)
        if lose and t == BACK_AT:
            for s in sensors:
                s.clear_fault()
        obs, _, term, trunc, _ = env.step(controller.act(env, obs))
        min_range = min(min_range, float(u.world.ranges.min()))
        collided |= bool(u.world.collision)
        if term or trunc:
            break
    return collided, min_range, controller


def test_sensor_loss_mid_encounter_fallback_avoids_the_collision() -> None:
    gt_collided, gt_range, _ = _run("ground_truth", Lookout(), lose=False)
    assert not gt_collided and gt_range > 50.0  # the ground-truth controller passes clear
    blind_collided, _, _ = _run("fused", Lookout(), lose=True)
    assert blind_collided  # without a fallback the lost tracks mean no look-out
    collided, min_range, fb = _run("fused", SafetyFallback(Lookout()), lose=True)
    assert not collided and min_range > 20.0
    modes = [(t, mode) for t, mode, _ in fb.log]
    assert modes[0][1] == "fallback" and LOSS_AT < modes[0][0] <= LOSS_AT + 10  # within seconds of the loss
    assert modes[1][1] == "primary" and modes[1][0] > BACK_AT  # handed back once the sensors are back
    assert len(modes) == 2  # no chattering
    assert fb.info()["steps_in_fallback"] == pytest.approx(modes[1][0] - modes[0][0], abs=1.0)


def test_hysteresis_and_minimum_time_in_fallback() -> None:
    class Env:
        def __init__(self):
            self.unwrapped = self
            self.h, self.world = 1.0, type("W", (), {"time": 0.0})()

        def sensing_health(self):
            return self.h

    class Const(Controller):
        def __init__(self, v):
            self.v = v

        def act(self, env, obs):
            return np.array([self.v, 0.0], dtype=np.float32)

    env = Env()
    fb = SafetyFallback(Const(0.0), Const(1.0), FallbackConfig(engage=0.5, release=0.8, recover_steps=3, min_steps=4))
    healths = [1.0, 0.4, 0.9, 0.9, 0.9, 0.9, 0.6, 0.9, 0.9, 0.9, 0.9]
    used = []
    for k, h in enumerate(healths):
        env.h, env.world.time = h, float(k)
        used.append(float(fb.act(env, None)[0]))
    # Engaged at step 1; healthy at steps 2–5 (3 in a row by step 4, min 4 steps by step 4) → primary at step 5.
    # Step 6 (0.6) is between the thresholds: the primary keeps control.
    assert used == [0, 1, 1, 1, 1, 0, 0, 0, 0, 0, 0]
    assert [m for _, m, _ in fb.log] == ["fallback", "primary"]


def test_hold_course_slows_down_and_keeps_the_heading() -> None:
    env = _env("ground_truth")
    env.reset(seed=0)
    hc = HoldCourse(0.5)
    hc.reset(env)
    u = env.unwrapped
    psi0 = float(u.world.fleet.heading[0])
    for _ in range(60):
        env.step(hc.act(env, None))
    assert abs(float(u.world.fleet.heading[0]) - psi0) < math.radians(2)
    assert float(u.world.fleet.speed[0]) == pytest.approx(2.5, abs=0.2)
    with pytest.raises(ValueError, match="safe"):
        SafetyFallback(Lookout(), "nothing")
