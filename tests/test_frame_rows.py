"""The fast frame builders (``ObservationBuilder.push_state``: the numba kernel of ``_frame_numba``, or with the
Python backend the scalar twin of ``frame_rows``) against the numpy reference.

The oracle is ``ObservationBuilder.frame`` / ``ego_vector`` / ``push``, the builder the golden observations were
recorded with: every comparison is of the raw bytes (so that -0.0 against 0.0 or a last-bit difference of the
float32 observation fails; the float64 ego values are compared before the cast).
"""

from __future__ import annotations

import contextlib
import math

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import sb3_colregs  # noqa: F401  (registers the envs)
from sb3_colregs.envs.frame_rows import visible_rows
from sb3_colregs.envs.observation import ObservationBuilder
from sb3_colregs.planning import dstar_lite


@contextlib.contextmanager
def _backend(name: str):
    """``"python"``: no compiled code (the scalar frame builder); ``"auto"``: the numba kernel."""
    previous = dstar_lite.default_backend()
    dstar_lite.set_default_backend(name)
    try:
        yield
    finally:
        dstar_lite.set_default_backend(previous)


def _same(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> None:
    assert list(a) == list(b)
    for key in a:
        assert a[key].dtype == b[key].dtype and a[key].shape == b[key].shape, key
        assert a[key].tobytes() == b[key].tobytes(), f"{key}: {a[key]} != {b[key]}"


def _state(rng: np.random.Generator, n: int, spread: float) -> tuple[np.ndarray, ...]:
    position = rng.uniform(-spread, spread, (n, 2))
    if n > 2:
        position[2] = position[1]  # a tie in range: the stable order must keep fleet order
    heading = rng.uniform(-math.pi, math.pi, n)
    velocity = rng.uniform(-8.0, 8.0, (n, 2))
    velocity[0] = 0.0  # a ship at rest (signed zeros through the rotation)
    sog = np.hypot(velocity[:, 0], velocity[:, 1])
    length = rng.uniform(5.0, 300.0, n)
    roles = rng.integers(0, 6, n - 1)
    return position, heading, velocity, sog, length, roles


def _ego_kwargs(rng: np.random.Generator, n_lookahead: int, n_sectors: int) -> dict:
    goal = rng.uniform(-20_000.0, 20_000.0, 2)
    own = goal.copy() if rng.random() < 0.2 else rng.uniform(-5000.0, 5000.0, 2)  # at the goal: bearing (1, 0)
    return dict(
        own_position=own, own_heading=float(rng.uniform(-math.pi, math.pi)), sog=float(rng.uniform(0, 8)),
        yaw_rate_frac=float(rng.uniform(-1, 1)), rudder_frac=float(rng.uniform(-1, 1)),
        speed_cmd_frac=float(rng.uniform(-1, 1)), cte=float(rng.uniform(-2000.0, 2000.0)),  # beyond the clip
        heading_error=float(rng.uniform(-math.pi, math.pi)),
        waypoints=own + rng.uniform(-15_000.0, 15_000.0, (n_lookahead, 2)),  # some beyond the 10 km clip
        goal=goal, land_ranges=rng.uniform(0.0, 3000.0, n_sectors), current=rng.uniform(-1.0, 1.0, 2),
        time_left_frac=float(rng.uniform(0, 1)),
    )


@settings(max_examples=100, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 12), max_vessels=st.integers(2, 9),
       window=st.integers(1, 4), spread=st.sampled_from([10.0, 3000.0, 9000.0]), confidence=st.booleans(),
       backend=st.sampled_from(["auto", "python"]), pass_ranges=st.booleans())
def test_push_state_equals_push_of_the_numpy_frame(seed, n, max_vessels, window, spread, confidence, backend,
                                                   pass_ranges):
    with _backend(backend):
        _check_push_state(seed, n, max_vessels, window, spread, confidence, pass_ranges)


def _check_push_state(seed, n, max_vessels, window, spread, confidence, pass_ranges):
    rng = np.random.default_rng(seed)
    fast = ObservationBuilder(window, max_vessels, sensor_range=5000.0, confidence=confidence)
    slow = ObservationBuilder(window, max_vessels, sensor_range=5000.0, confidence=confidence)
    for step in range(window + 2):
        state = _state(rng, n, spread)
        ego = rng.uniform(-2.0, 2.0, slow.ego_dim)
        conf = rng.uniform(0.0, 1.0, n - 1) if confidence else None
        frame = slow.frame(*state, ego, confidence=conf)
        if step == 0:
            _same(fast.reset(frame), slow.reset(frame))
            continue
        d = state[0] - state[0][0]
        ranges = np.hypot(d[:, 0], d[:, 1])[1:] if pass_ranges else None  # as World.ranges holds them
        _same(fast.push_state(*state, ego.tolist(), confidence=conf, ranges=ranges), slow.push(frame))


@settings(max_examples=200, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n_lookahead=st.integers(1, 5), n_sectors=st.integers(1, 16),
       manoeuvre=st.sampled_from([None, "idle", "active"]), fine=st.booleans())
def test_ego_values_equal_the_numpy_ego_vector(seed, n_lookahead, n_sectors, manoeuvre, fine):
    rng = np.random.default_rng(seed)
    scale = math.radians(5.0) if fine and manoeuvre is not None else None
    builder = ObservationBuilder(n_lookahead=n_lookahead, n_sectors=n_sectors, land_range=2000.0,
                                 manoeuvre=manoeuvre is not None, manoeuvre_error_scale=scale)
    kwargs = _ego_kwargs(rng, n_lookahead, n_sectors)
    if manoeuvre is not None:
        kwargs["manoeuvre"] = None if manoeuvre == "idle" else (float(rng.uniform(-3, 3)), float(rng.uniform(0, 1)))
    want = builder.ego_vector(**kwargs)
    got = np.array(builder.ego_values(**kwargs), dtype=np.float64)
    assert got.tobytes() == want.tobytes(), (got, want)
    # Lists for the land ranges and the current, as the env passes them without islands or current.
    kwargs.update(land_ranges=kwargs["land_ranges"].tolist(), current=tuple(kwargs["current"].tolist()))
    assert np.array(builder.ego_values(**kwargs)).tobytes() == want.tobytes()


def test_visible_rows_by_hand():
    # ranges of fleet rows 1..5: row 4 is out of range, rows 2 and 5 tie (fleet order kept), nearest first.
    ranges = [300.0, 100.0, 200.0, 5000.1, 100.0]
    assert visible_rows(ranges, 5000.0, 7) == [2, 5, 3, 1]
    assert visible_rows(ranges, 5000.0, 2) == [2, 5]
    assert visible_rows([float("nan"), 10.0], 5000.0, 3) == [2]  # NaN is never in range, as in numpy
    assert visible_rows([], 5000.0, 3) == []


@pytest.mark.parametrize("backend", ["auto", "python"])
def test_push_state_refuses_bad_input_and_leaves_the_window(backend):
    with _backend(backend):
        _check_refusals()


def _check_refusals():
    b = ObservationBuilder(window=3, max_vessels=4)
    rng = np.random.default_rng(0)
    state = _state(rng, 3, 1000.0)
    ego = np.zeros(b.ego_dim)
    with pytest.raises(RuntimeError, match="before reset"):
        b.push_state(*state, ego.tolist())
    b.reset(b.frame(*state, ego))
    before = {k: v.copy() for k, v in b._window.items()}
    with pytest.raises(ValueError, match="ego: expected"):
        b.push_state(*state, ego[:-1].tolist())
    bad_roles = (*state[:5], np.array([6, 0]))  # the first target is shown (both are, 2 of at most 3)
    with pytest.raises(ValueError, match="roles: Encounter codes"):
        b.push_state(*bad_roles, ego.tolist())
    _same(b._window, before)
    fused = ObservationBuilder(window=3, max_vessels=4, confidence=True)
    fused.reset(fused.frame(*state, ego, confidence=np.ones(2)))
    with pytest.raises(ValueError, match="confidence"):
        fused.push_state(*state, ego.tolist())
    with pytest.raises(ValueError, match=r"frame\['ego'\]: expected shape"):
        b.push({"ego": np.zeros(b.ego_dim + 1)})


_CROSSING_FUSED = {"observation": "fused", "sea_state": 2}


@pytest.mark.parametrize("env_id, kwargs, backend", [
    ("ColregsCrossing-v0", {}, "auto"),
    ("ColregsStatic-v0", {}, "auto"),  # islands: the land sectors
    ("ColregsCrossing-v0", _CROSSING_FUSED, "auto"),  # tracks, confidence
    ("ColregsCrossing-v0", {"coordination": "role_aware", "observe_manoeuvre": True}, "auto"),
    ("ColregsNav-v0", {"scenario": "random", "scenario_kwargs": {"n_targets": 9}, "max_vessels": 5}, "auto"),  # cut
    ("ColregsCrossing-v0", {}, "python"),  # the scalar builder (no numba)
    ("ColregsCrossing-v0", _CROSSING_FUSED, "python"),
])
def test_env_observations_equal_the_numpy_builders(env_id, kwargs, backend):
    def run(fast: bool) -> list[dict[str, np.ndarray]]:
        env = gym.make(env_id, **kwargs).unwrapped
        env._fast_frames = fast
        obs, _ = env.reset(seed=4)
        out, rng = [obs], np.random.default_rng(4)
        for _ in range(120):
            obs, _, terminated, truncated, _ = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
            out.append(obs)
            if terminated or truncated:
                break
        return out

    with _backend(backend):
        fast, slow = run(True), run(False)
    assert len(fast) == len(slow) > 50
    for a, b in zip(fast, slow):
        _same(a, b)
