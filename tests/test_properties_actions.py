"""Property-based tests (Hypothesis) of the action path of ``ColregsNavEnv.step`` (issue "Nothing lost").

Any array or sequence given as an action either makes a valid step — real finite numbers of shape (2,), clipped to
[-1, 1], the commanded rudder = clip(a0)·δ_max and speed = U_min + (clip(a1) + 1)/2·(U_max − U_min), computed here
from the vessel class — or raises ``ValueError`` and leaves the env exactly as it was (world time, fleet state,
random generator, episode return). No other exception escapes. Deterministic: ``derandomize=True``, no database.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from conftest import open_water
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from sb3_colregs.envs.nav import ColregsNavEnv
from sb3_colregs.world.vessel import VESSEL_CLASSES

PROPS = settings(derandomize=True, database=None, deadline=None, print_blob=False, max_examples=200,
                 suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
OWN = VESSEL_CLASSES["viknes830"]
REAL_DTYPES = [np.float16, np.float32, np.float64, np.longdouble, np.int8, np.int16, np.int32, np.int64, np.uint8,
               np.uint16, np.uint32, np.uint64]


@pytest.fixture(scope="module")
def env():
    # A small fixed scenario: the own ship heading north, one target well clear to the east (no collision).
    env = ColregsNavEnv(scenario=open_water([(5000.0, 8000.0, math.pi, 3.0)]))
    env.reset(seed=0)
    yield env
    env.close()


def _real(x: Any) -> float | None:
    """x as a Python float when it is a real number (not bool, complex, str, None, a list), else None."""
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, (int, float, np.integer, np.floating)):
        return None
    try:
        return float(x)
    except OverflowError:  # an int beyond float64
        return math.inf


def _expected(action: Any) -> tuple[float, float] | str:
    """What the env must do with ``action``, from how it was built: the (a0, a1) it stands for, "refuse", or
    "either" (real numbers that numpy cannot put in one real array, e.g. ints beyond uint64: refusing is fine)."""
    if isinstance(action, np.ndarray):
        if action.dtype.kind not in "fiu" or action.shape != (2,):
            return "refuse"
        with np.errstate(over="ignore"):
            values = [float(v) for v in action.astype(np.float64)]  # a longdouble beyond float64 is inf
        return (values[0], values[1]) if all(math.isfinite(v) for v in values) else "refuse"
    if not isinstance(action, (list, tuple)) or len(action) != 2:
        return "refuse"
    values = [_real(v) for v in action]
    if any(v is None or not math.isfinite(v) for v in values):
        return "refuse"  # bools (also mixed with numbers), complex, strings, None, lists, NaN, inf, 10**400
    if any(isinstance(v, int) and not -(2**63) <= v < 2**63 for v in action):
        return "either"  # numpy makes ints past int64 an object array (or a float one)
    return values[0], values[1]


def _snapshot(env: ColregsNavEnv) -> dict[str, Any]:
    world = env.unwrapped.world
    fleet = world.fleet
    return {
        "world": id(world), "time": world.time, "n_steps": world.n_steps,
        "fleet": {k: getattr(fleet, k).copy() for k in ("north", "east", "heading", "speed", "yaw_rate", "rudder",
                                                       "vel_north", "vel_east", "sog", "cog")},
        "rng": env.unwrapped.np_random.bit_generator.state,
        "return": env.unwrapped._episode_return, "over": env.unwrapped._episode_over,
    }


def _assert_same(a: dict[str, Any], b: dict[str, Any]) -> None:
    assert {k: v for k, v in a.items() if k != "fleet"} == {k: v for k, v in b.items() if k != "fleet"}
    for k in a["fleet"]:
        np.testing.assert_array_equal(a["fleet"][k], b["fleet"][k], err_msg=k)


finite = st.floats(allow_nan=False, allow_infinity=False)
elements = st.one_of(finite, st.floats(-2.0, 2.0), st.just(float("nan")), st.just(float("inf")), st.integers(),
                     st.booleans(), st.complex_numbers(max_magnitude=2.0), st.text(max_size=3), st.none(),
                     st.just(2**63), st.just(2**64 - 1), st.just(-(2**63)), st.just(10**30), st.just(10**400),
                     st.sampled_from([np.True_, np.float32(0.5), np.int64(-3), np.uint8(200), np.float16(np.inf)]))
ACTIONS = st.one_of(
    # real arrays of shape (2,) over every real dtype, with their extreme values
    st.sampled_from(REAL_DTYPES).flatmap(lambda dt: hnp.arrays(dt, 2)),
    hnp.arrays(np.float64, 2, elements=st.floats(-3.0, 3.0)),
    hnp.arrays(st.sampled_from([np.float32, np.float16]), 2, elements=st.floats(-3.0, 3.0, width=16)),
    hnp.arrays(st.sampled_from([np.int8, np.int64, np.uint8]), 2, elements=st.integers(0, 2)),
    st.tuples(st.floats(-3.0, 3.0), st.floats(-3.0, 3.0)),
    st.lists(st.one_of(finite, st.integers(-(2**63), 2**63 - 1)), min_size=2, max_size=2),
    # other shapes, other dtypes
    hnp.arrays(st.sampled_from(REAL_DTYPES), hnp.array_shapes(min_dims=0, max_dims=3, max_side=3)),
    hnp.arrays(st.sampled_from([np.bool_, np.complex64, np.complex128, "U3", "S3", "M8[s]", "m8[s]"]),
               st.sampled_from([(2,), (1,), (3,), (2, 1)])),
    hnp.arrays(object, 2, elements=st.one_of(finite, st.none())),
    # plain sequences and scalars
    st.lists(elements, min_size=0, max_size=3),
    st.tuples(elements, elements),
    st.lists(st.lists(finite, max_size=2), min_size=2, max_size=2),  # nested, possibly ragged
    elements,
)


@PROPS
@given(action=ACTIONS)
# Found by this property: numpy turns a sequence mixing bools with numbers into a number array, so True was read
# as 1.0 (a bool array was already refused).
@example(action=[True, 0.5])
@example(action=(0.0, np.True_))
@example(action=[10**400, 0.5])  # no float64 holds it: an object array, refused
@example(action=np.array(["1e4000", "0"], dtype=np.longdouble))  # finite in 80 bits, inf as float64: refused
def test_any_action_is_a_clipped_step_or_a_value_error_that_changes_nothing(env, action):
    env = env.unwrapped
    if env._episode_over:
        env.reset(seed=0)
    world = env.world
    before = _snapshot(env)
    commands: list[tuple[Any, Any]] = []
    step = world.step

    def spy(rudder, speed, dt):
        commands.append((rudder, speed))
        return step(rudder, speed, dt)

    world.step = spy
    expected = _expected(action)
    try:
        try:
            obs, reward, terminated, truncated, _ = env.step(action)
        except ValueError:
            assert expected in ("refuse", "either"), f"a valid action was refused: {action!r}"
            assert commands == []
            _assert_same(before, _snapshot(env))
            return
        except Exception as exc:  # the property: nothing but ValueError escapes
            raise AssertionError(f"{type(exc).__name__} escaped for action {action!r}: {exc}") from exc
    finally:
        del world.step
    assert expected != "refuse", f"an invalid action was accepted: {action!r}"
    if expected == "either":
        expected = tuple(float(v) for v in action)
    a0, a1 = (min(1.0, max(-1.0, v)) for v in expected)
    assert commands == [(a0 * OWN.delta_max, OWN.U_min + 0.5 * (a1 + 1.0) * (OWN.U_max - OWN.U_min))]
    assert env.action_to_commands(np.asarray(expected)) == commands[0]
    assert world.time == pytest.approx(before["time"] + env.dt, abs=1e-9)
    assert abs(float(world.fleet.rudder[0])) <= OWN.delta_max
    assert math.isfinite(reward) and isinstance(terminated, bool) and isinstance(truncated, bool)
    assert env.observation_space.contains(obs)


def test_a_refused_action_leaves_the_next_step_unchanged():
    # Two envs from the same seed: one gets a refused action before every step, the other not; same trajectory.
    envs = [ColregsNavEnv(scenario=open_water([(5000.0, 8000.0, math.pi, 3.0)])) for _ in range(2)]
    for e in envs:
        e.reset(seed=3)
    for k in range(5):
        a = np.array([0.3 * k - 0.6, 0.5])
        with pytest.raises(ValueError):
            envs[0].step(np.array([np.nan, 0.0]))
        with pytest.raises(ValueError):
            envs[0].step([0.1, "0.2"])
        steps = [e.step(a) for e in envs]
        np.testing.assert_array_equal(steps[0][0]["ego"], steps[1][0]["ego"])
        assert steps[0][1] == steps[1][1]
    np.testing.assert_array_equal(envs[0].world.fleet.north, envs[1].world.fleet.north)
