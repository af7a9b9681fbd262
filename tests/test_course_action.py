"""The ``action="course"`` interface of the ColregsNav env (``NavConfig.action``, ``course_reference``)."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import sb3_colregs  # noqa: F401  (registers the envs)
from sb3_colregs.control import load_controller
from sb3_colregs.control.base import SB3Controller
from sb3_colregs.envs.nav import NavConfig
from sb3_colregs.navigation.steering import HeadingController
from sb3_colregs.units import wrap_to_pi

_ROLE_AWARE = {"coordination": "role_aware", "observe_manoeuvre": True}
# Crossing seed 0: the expert gives way to the starboard crosser between steps ~520 and ~780.
_STEPS = 650


def _expert_run(action: str, steps: int, **kwargs) -> tuple[np.ndarray, list[np.ndarray], object, object]:
    env = gym.make("ColregsCrossing-v0", action=action, **_ROLE_AWARE, **kwargs)
    expert = load_controller("colregs")
    obs, _ = env.reset(seed=0)
    expert.reset(env)
    track, actions = [], []
    for _ in range(steps):
        a = expert.act(env, obs)
        actions.append(a)
        obs, _, terminated, truncated, _ = env.step(a)
        track.append(env.unwrapped.world.fleet.position[0].copy())
        assert not (terminated or truncated)
    return np.array(track), actions, expert, env


@pytest.fixture(scope="module")
def rudder_track() -> np.ndarray:
    return _expert_run("rudder", _STEPS)[0]


@pytest.mark.parametrize("scale", ["linear", "square"])
def test_the_expert_sails_the_same_track_through_either_interface(scale, rudder_track):
    # The rudder interface is the oracle: through the course interface the env's course loop must rebuild the
    # expert's own rudder, so the tracks agree to the float32 rounding of the action (not bit for bit).
    course_track, actions, _, _ = _expert_run("course", _STEPS, course_scale=scale)
    assert np.abs(rudder_track - course_track).max() < 1e-3
    a0 = np.array([a[0] for a in actions])
    # The give-way leg is in the window: the expert's course left the route's by more than 30° (a = 0.25 × 120°
    # linear, a = 0.5 square).
    assert a0.max() > (0.25 if scale == "linear" else 0.5) and np.mean(np.abs(a0) < 1e-3) > 0.5


def test_a_course_action_is_the_route_segment_course_plus_its_offset():
    env = gym.make("ColregsCrossing-v0", action="course", **_ROLE_AWARE)
    env.reset(seed=3)
    u = env.unwrapped
    env.step(np.array([0.0, 0.0], np.float32))
    world, params = u.world, u.own_params
    a0 = 0.3
    course_cmd = u.navigation.guidance.course + a0 * (2 * math.pi / 3)
    v = world.velocity[0]
    cog = math.atan2(v[1], v[0])
    heading = float(world.fleet.heading[0])
    heading_cmd = heading + float(wrap_to_pi(course_cmd - cog))  # keep the drift angle
    expected = float(HeadingController(params).rudder(heading_cmd, heading, float(world.fleet.yaw_rate[0]),
                                                      float(world.fleet.speed[0])))
    rudder, speed = u.action_to_commands(np.array([a0, 1.0]))
    assert rudder == pytest.approx(expected, abs=1e-12)
    assert speed == pytest.approx(params.U_max)
    back = u.course_to_action(course_cmd, params.U_min)
    assert back[0] == pytest.approx(a0, abs=1e-6) and back[1] == pytest.approx(-1.0)


def test_the_square_scale_maps_an_action_to_range_times_its_signed_square():
    env = gym.make("ColregsCrossing-v0", action="course", course_scale="square", **_ROLE_AWARE)
    env.reset(seed=3)
    u = env.unwrapped
    route = u.navigation.guidance.course
    linear = gym.make("ColregsCrossing-v0", action="course", **_ROLE_AWARE)
    linear.reset(seed=3)  # the same state: the course loop's rudder for a linear action of a·|a| is the oracle
    for a0 in (-0.6, -0.05, 0.0, 0.05, 0.6):
        expected = linear.unwrapped.action_to_commands(np.array([a0 * abs(a0), 0.0]))
        assert u.action_to_commands(np.array([a0, 0.0])) == pytest.approx(expected, abs=1e-12)
        back = u.course_to_action(route + a0 * abs(a0) * (2 * math.pi / 3), 3.0)
        assert back[0] == pytest.approx(a0, abs=1e-6)


def test_a_constant_action_holds_a_course_where_a_constant_rudder_would_turn():
    env = gym.make("ColregsCrossing-v0", action="course", **_ROLE_AWARE)
    env.reset(seed=0)
    u = env.unwrapped
    a0 = 0.25  # 30° to starboard of the route segment
    cogs, refs = [], []
    for _ in range(90):  # the targets are still far, and the cross-track error (~210 m) not yet replanned
        env.step(np.array([a0, 0.0], np.float32))
        v = u.world.velocity[0]
        cogs.append(math.atan2(v[1], v[0]))
        refs.append(u.course_reference())
    err = np.degrees(wrap_to_pi(np.array(cogs) - np.array(refs) - math.radians(30.0)))
    # the heading loop is a first-order lag of τ_ψ = 7.6 s: settled after 40 s; then held within 0.1°
    assert np.abs(err[40:]).max() < 0.1
    # the same action on the rudder interface is a held 0.25 δ_max, which turns the ship on and on
    rudder_env = gym.make("ColregsCrossing-v0", **_ROLE_AWARE)
    rudder_env.reset(seed=0)
    headings = []
    for _ in range(90):
        rudder_env.step(np.array([a0, 0.0], np.float32))
        headings.append(float(rudder_env.unwrapped.world.fleet.heading[0]))
    turned = np.unwrap(np.array(headings))
    assert math.degrees(turned[-1] - turned[0]) > 150.0


def test_the_nominal_reference_makes_the_expert_action_its_mpc_offset():
    env = gym.make("ColregsCrossing-v0", action="course", course_reference="nominal", **_ROLE_AWARE)
    expert = load_controller("colregs")
    obs, _ = env.reset(seed=0)
    expert.reset(env)
    u = env.unwrapped
    apart = 0.0  # how far the nominal reference got from the route segment's course (the other reference)
    for _ in range(_STEPS):
        a = expert.act(env, obs)
        d = expert.last_decision
        assert a[0] == pytest.approx(float(d.offsets[d.index]) / (2 * math.pi / 3), abs=1e-6)
        apart = max(apart, abs(float(wrap_to_pi(u.course_reference() - u.navigation.guidance.course))))
        obs, *_ = env.step(a)
    # the window holds the give-way leg, where the two references differ: the test tells them apart
    assert math.degrees(apart) > 30.0


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"action": "heading"}, "NavConfig.action must be one of"),
    ({"action": "course", "course_range": 0.0}, "course_range must be a number in"),
    ({"action": "course", "course_range": 4.0}, "course_range must be a number in"),
    ({"action": "course", "course_reference": "goal"}, "course_reference must be one of"),
    ({"action": "course", "course_scale": "cubic"}, "course_scale must be one of"),
])
def test_bad_interface_options_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        NavConfig(**kwargs)


def test_a_rudder_controller_on_the_course_interface_is_refused_by_name():
    env = gym.make("ColregsCrossing-v0", action="course")
    obs, _ = env.reset(seed=0)
    orca = load_controller("orca")
    orca.reset(env)
    with pytest.raises(ValueError, match=r"action interface is 'course'.*ORCA, DWA"):
        orca.act(env, obs)
    rudder_env = gym.make("ColregsCrossing-v0")
    rudder_env.reset(seed=0)
    with pytest.raises(ValueError, match="action='course' to command courses"):
        rudder_env.unwrapped.course_to_action(0.0, 3.0)


class _Model:
    """What SB3Controller reads of a model: the spaces and the recorded action interface."""

    def __init__(self, env, interface=None):
        self.observation_space, self.action_space = env.observation_space, env.action_space
        if interface is not None:
            self.nav_action_interface = interface


_SQUARE = {"action": "course", "course_range": 2 * math.pi / 3, "course_reference": "route", "course_scale": "square"}


def test_a_model_is_refused_on_an_env_with_another_action_interface():
    course_env = gym.make("ColregsCrossing-v0", action="course")
    square_env = gym.make("ColregsCrossing-v0", action="course", course_scale="square")
    rudder_env = gym.make("ColregsCrossing-v0")
    rudder_record = r"trained with the action interface \{'action': 'rudder'\}.*--opt action=rudder"
    with pytest.raises(ValueError, match=rudder_record):
        SB3Controller(_Model(course_env), course_env)  # no record: a checkpoint from before the option
    with pytest.raises(ValueError, match="--opt course_scale=square"):
        SB3Controller(_Model(course_env, _SQUARE), course_env)  # the same action, another scale
    with pytest.raises(ValueError, match="trained with the action interface"):
        SB3Controller(_Model(rudder_env, _SQUARE), rudder_env)
    SB3Controller(_Model(square_env, _SQUARE), square_env)
    SB3Controller(_Model(rudder_env, {"action": "rudder"}), rudder_env)


def test_the_action_interface_is_saved_in_the_checkpoint(tmp_path):
    from stable_baselines3 import SAC

    from sb3_colregs.training.errors import SetupError
    from sb3_colregs.training.recipe import _record_action_interface

    model = SAC("MlpPolicy", "Pendulum-v1", buffer_size=10, learning_starts=0)
    _record_action_interface(model, {"action": "course", "course_scale": "square", "window": 4}, loaded=False)
    model.save(tmp_path / "m.zip")
    loaded = SAC.load(tmp_path / "m.zip", buffer_size=1)
    assert loaded.nav_action_interface == _SQUARE
    with pytest.raises(SetupError, match="trained with the action interface"):
        _record_action_interface(loaded, {"action": "course"}, loaded=True)
    with pytest.raises(SetupError, match=r"--env-kwargs: NavConfig\.course_scale must be one of"):
        _record_action_interface(model, {"action": "course", "course_scale": "cube"}, loaded=False)
