"""The env step's scalar fast paths against the numpy code they replaced (kept here as the oracles).

Covered: the action check, the role references of the compliance term, the risk monitor, the navigation stack's
own-ship shortcut past ``World.relative`` (against the stack's previous sensing, which built it every step), and the
world's own-ship CPA loop (against the array formula), the compliance term in floats (against ``compliance_term``)
and ``World.velocity`` filled in place (against ``np.stack``).
"""

from __future__ import annotations

import math
import types

import gymnasium as gym
import numpy as np
import pytest
from conftest import open_water
from hypothesis import given, settings
from hypothesis import strategies as st

import sb3_colregs  # noqa: F401  (registers the envs)
from sb3_colregs.colregs import Encounter
from sb3_colregs.envs.nav import _checked_action, _checked_action_values
from sb3_colregs.envs.reward import RewardConfig, RoleReference, compliance_from_references, compliance_term
from sb3_colregs.navigation import RiskMonitor
from sb3_colregs.scenarios.generators import generate
from sb3_colregs.world.world import World, _cpa_arrays


class _RiskMonitorReference(RiskMonitor):
    """RiskMonitor.update before the scalar loop (verbatim)."""

    def update(self, ranges, dcpa, tcpa):
        closing = tcpa > 0
        self.replanned &= closing
        danger = closing & (ranges < self.r_colregs) & (dcpa < self.d_safe)
        danger &= ~self.replanned
        self.risk_time = self.risk_time + self.dt if danger.any() else 0.0
        return danger if self.risk_time >= self.replan_time else None


class _RoleReferenceReference:
    """RoleReference.update before the list compare (verbatim)."""

    def __init__(self, n_targets: int) -> None:
        self.course = np.zeros(n_targets)
        self.speed = np.ones(n_targets)
        self._roles = np.zeros(n_targets, dtype=np.int8)

    def update(self, roles, course, speed):
        new = (roles != self._roles) & (roles != Encounter.NONE)
        if new.any():
            self.course[new] = course
            self.speed[new] = max(speed, 0.1)
        self._roles = roles.copy()


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 6))
def test_risk_monitor_equals_the_numpy_reference(seed, n):
    rng = np.random.default_rng(seed)
    fast, slow = RiskMonitor(4.0, 500.0, 2500.0, 1.0), _RiskMonitorReference(4.0, 500.0, 2500.0, 1.0)
    fast.reset(n)
    slow.reset(n)
    for _ in range(60):
        # Values around the thresholds (and exactly on them: r_colregs and d_safe are strict bounds).
        ranges = rng.choice([1000.0, 2500.0, 3000.0], n)
        dcpa = rng.choice([100.0, 500.0, 800.0], n)
        tcpa = rng.choice([-5.0, 0.0, 30.0, math.nan], n, p=[0.2, 0.1, 0.65, 0.05])
        a, b = fast.update(ranges, dcpa, tcpa), slow.update(ranges, dcpa, tcpa)
        assert (a is None) == (b is None)
        if a is not None:
            assert a.dtype == b.dtype and a.tolist() == b.tolist()
            ids = np.flatnonzero(a).tolist()
            fast.mark_replanned(ids)
            slow.mark_replanned(ids)
            fast.restart()
            slow.restart()
        assert fast.risk_time == slow.risk_time
        assert fast.replanned.tolist() == slow.replanned.tolist()
    with pytest.raises(ValueError, match="one entry per vessel"):
        fast.update(np.zeros(n + 1), np.zeros(n + 1), np.zeros(n + 1))


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(0, 6))
def test_role_reference_equals_the_numpy_reference(seed, n):
    rng = np.random.default_rng(seed)
    fast, slow = RoleReference(n), _RoleReferenceReference(n)
    roles = np.zeros(n, dtype=np.int8)
    for _ in range(40):
        flip = rng.random(n) < 0.2  # roles latch, change and clear a few times an episode
        roles = np.where(flip, rng.integers(0, 6, n), roles).astype(np.int8)
        course, speed = float(rng.uniform(-3, 3)), float(rng.choice([0.0, 0.05, 4.0]))
        fast.update(roles, course, speed)
        slow.update(roles, course, speed)
        assert fast.course.tobytes() == slow.course.tobytes() and fast.speed.tobytes() == slow.speed.tobytes()
        c = float(rng.uniform(-3, 3))
        for x, y in zip(fast.changes(c, 3.0), RoleReference.changes(slow, c, 3.0)):  # type: ignore[arg-type]
            assert np.asarray(x).tobytes() == np.asarray(y).tobytes()


@pytest.mark.parametrize("action", [
    np.array([0.25, -0.5], np.float32), np.array([3.0, -7.0]), np.array([-0.0, 0.0]), np.array([1.0, -1.0]),
    np.array([np.nextafter(1.0, 2.0), -np.nextafter(1.0, 2.0)]), np.array([1, -2]), [0.5, 2.0], (0.1, -0.3),
    np.array([0.5, 0.5], np.float16),
])
def test_action_values_equal_the_checked_array(action):
    want = _checked_action(action)
    got = _checked_action_values(action)
    assert np.array(got).tobytes() == want.tobytes()


@pytest.mark.parametrize("action", [np.array([np.nan, 0.0], np.float32), np.array([0.0, np.inf]),
                                    np.zeros(3), np.array(["0.5", "0.1"]), [True, 0.5]])
def test_action_values_refuse_what_the_check_refuses(action):
    with pytest.raises(ValueError, match="action must"):
        _checked_action_values(action)


def _sense_reference(stack, world):
    rel = world.relative(stack.ship)
    fix = stack.radar.sweep(world.time, rel.ranges, rel.position, rel.velocity, stack._rng)
    if fix is not None:
        stack.tracking.add(fix)
    if stack.sensing is not None:
        stack.tracks = stack.sensing.update(world, rel, stack.ship, stack._rng)
    return rel


def test_stack_without_the_relative_view_equals_the_full_one():
    def run(full_view: bool) -> tuple[list, list, np.ndarray]:
        env = gym.make("ColregsCrossing-v0").unwrapped
        env.reset(seed=1)
        if full_view:  # the stack's sensing before the shortcut (verbatim): World.relative every step
            env.navigation._sense = types.MethodType(_sense_reference, env.navigation)
        rng = np.random.default_rng(1001)
        trace = []
        for _ in range(750):  # the risk replan of this episode comes at step 730
            g = env.guidance
            a = np.clip(np.array([g.heading_error / 0.35, 0.0]) + rng.uniform(-0.1, 0.1, 2), -1, 1)
            _, reward, terminated, truncated, _ = env.step(a.astype(np.float32))
            g = env.guidance
            trace.append((reward, g.cross_track_error, g.heading_error, g.segment, g.replanned,
                          g.waypoints.tobytes(), env.navigation.risk.risk_time))
            assert not (terminated or truncated)
        tracker = env.navigation.tracking.tracker
        return trace, env.navigation.coordinator.replan_log, tracker.states

    fast, slow = run(False), run(True)
    assert fast[0] == slow[0]
    assert fast[1] == slow[1] and any(reason == "predicted obstacles" for _, reason in fast[1])  # a risk replan ran
    assert fast[2].tobytes() == slow[2].tobytes()


@pytest.mark.parametrize("n_targets", [1, 4, 19])
def test_own_ship_cpa_loop_equals_the_array_formula(n_targets):
    spec = generate("random", np.random.default_rng(n_targets), n_targets=n_targets)
    world = World(spec, np.random.default_rng(0))
    for step in range(30):
        world.step(0.1 * math.sin(0.3 * step), 5.0)
        dcpa, tcpa = world.dcpa, world.tcpa
        want = _cpa_arrays(world._pn, world._pe, world._vn[1:] - world._vn[0], world._ve[1:] - world._ve[0],
                           world.ranges)
        assert dcpa.tobytes() == want[0].tobytes() and tcpa.tobytes() == want[1].tobytes()


def test_own_ship_cpa_without_relative_motion_is_the_range():
    # ts0 sails with the own ship (same course and speed): no relative motion, DCPA = range, TCPA = 0 (by hand).
    world = World(open_water([(3000.0, 5000.0, 0.0, 5.0), (5000.0, 6000.0, math.pi, 5.0)]), np.random.default_rng(0))
    world.step(0.0, 5.0)
    assert world.tcpa[0] == 0.0 and world.dcpa[0] == world.ranges[0] == pytest.approx(2000.0)
    # ts1 on the reciprocal course 1 km to the east, 4 km ahead (less the 10 m closed in the first second):
    # DCPA 1 km, TCPA 3990 m / 10 m/s = 399 s.
    assert world.dcpa[1] == pytest.approx(1000.0) and world.tcpa[1] == pytest.approx(399.0)


@settings(max_examples=150, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(0, 20))
def test_compliance_from_references_equals_compliance_term(seed, n):
    rng = np.random.default_rng(seed)
    cfg = RewardConfig()
    reference = RoleReference(n)
    reference.course = rng.uniform(-4.0, 4.0, n)
    reference.speed = rng.choice([0.1, 0.5, 5.0], n)
    roles = rng.choice(6, n, p=[0.3, 0.14, 0.14, 0.14, 0.14, 0.14]).astype(np.int8)  # up to 20 shown: both sums
    course, speed = float(rng.uniform(-math.pi, math.pi)), float(rng.uniform(0.0, 8.0))
    dcpa, ranges = rng.uniform(0.0, 1500.0, n), rng.uniform(100.0, 5000.0, n)
    want = compliance_term(cfg, roles, *reference.changes(course, speed), dcpa, ranges)
    got = compliance_from_references(cfg, roles, reference, course, speed, dcpa, ranges)
    assert np.float64(got).tobytes() == np.float64(want).tobytes()


def test_world_velocity_equals_the_stacked_components():
    world = World(generate("random", np.random.default_rng(5), n_targets=6), np.random.default_rng(0))
    world.step(0.1, 5.0)
    v = world.velocity
    want = np.stack((world._vn, world._ve), axis=-1)
    assert v.tobytes() == want.tobytes() and v.strides == want.strides and v.flags.owndata


@pytest.mark.parametrize("code", [1, 2, 4, 3, 5])
def test_compliance_from_references_with_many_targets_of_one_role(code):
    # 8-15 targets of one role: numpy's pairwise sum then differs from a plain loop in the last bit for about one
    # draw in five, so the float path must hand over to compliance_term; small course changes keep the terms unclipped.
    cfg = RewardConfig()
    for seed in range(40):
        rng = np.random.default_rng(seed)
        n = int(rng.integers(8, 16))
        reference = RoleReference(n)
        course = float(rng.uniform(-math.pi, math.pi))
        reference.course = course + rng.uniform(-0.4, 0.4, n)
        reference.speed = rng.uniform(4.0, 6.0, n)
        roles = np.full(n, code, dtype=np.int8)
        dcpa, ranges = rng.uniform(600.0, 1500.0, n), rng.uniform(100.0, 5000.0, n)
        want = compliance_term(cfg, roles, *reference.changes(course, 5.0), dcpa, ranges)
        got = compliance_from_references(cfg, roles, reference, course, 5.0, dcpa, ranges)
        assert np.float64(got).tobytes() == np.float64(want).tobytes()
