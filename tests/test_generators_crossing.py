"""The ordered 5-ship crossing: a compliant order of manoeuvres exists in every scenario.

Two independent checks of the generator's promise (``scenarios/generators.py::crossing``):

- the manoeuvre windows, recomputed here from the spec alone by sampling the straight-line kinematics
  (own ship holding course and speed) every 0.25 s, are ordered and at least 60 s long;
- a scripted rule-following own ship, driven through :class:`World` with the real traffic behaviours,
  scores every encounter compliant (``score_episode`` on the recorded trajectory).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sb3_colregs.colregs import ColregsConfig, Encounter, classify, is_give_way, is_stand_on, score_episode
from sb3_colregs.scenarios.generators import CROSSING_MIN_WINDOW, generate
from sb3_colregs.world.autopilot import HeadingAutopilot
from sb3_colregs.world.spec import ScenarioSpec
from sb3_colregs.world.world import World

CFG = ColregsConfig()
DT = 0.25  # sampling step of the independent window computation (s)
#: The own ship's duty towards each target of the crossing, by name.
DUTY = {
    "head_on": Encounter.HEAD_ON,
    "starboard": Encounter.CROSSING_GIVE_WAY,
    "port": Encounter.CROSSING_STAND_ON,
    "overtaken": Encounter.OVERTAKING_GIVE_WAY,
    "overtaking": Encounter.OVERTAKEN_STAND_ON,
}


def straight_line_windows(spec: ScenarioSpec) -> dict[str, tuple[int, float, float, float]]:
    """Per target: (latched role, latch time, stage-3 deadline, past-and-clear time), own ship on a straight track.

    Sampled, not solved: the role latches at the first sample inside r_colregs that is closing with DCPA
    < d_risk, the deadline is the first sample with range < stage3_range, past and clear the first sample
    after the latch with TCPA <= 0 and range > clear_factor·R_min (two Viknes 830s: no size margin).
    """
    os_ = spec.own_ship
    t = np.arange(0.0, float(spec.time_limit), DT)
    v_os = os_.speed * np.array([math.cos(os_.heading), math.sin(os_.heading)])
    p_os = np.array(os_.start) + t[:, None] * v_os
    out = {}
    for ts in spec.targets:
        v_ts = ts.speed * np.array([math.cos(ts.course), math.sin(ts.course)])
        rel = np.array(ts.position) + t[:, None] * v_ts - p_os
        v = v_ts - v_os
        rng = np.hypot(rel[:, 0], rel[:, 1])
        tcpa = -(rel @ v) / (v @ v)
        dcpa = np.abs(rel[:, 0] * v[1] - rel[:, 1] * v[0]) / math.hypot(*v)
        i_latch = int(np.flatnonzero((rng < CFG.r_colregs) & (tcpa > 0.0) & (dcpa < CFG.d_risk))[0])
        role = int(classify(p_os[i_latch], os_.heading, os_.speed, np.array(ts.position) + t[i_latch] * v_ts,
                            ts.course, ts.speed, CFG))
        i_dead = int(np.flatnonzero(rng < CFG.stage3_range)[0]) if (rng < CFG.stage3_range).any() else len(t) - 1
        after = np.arange(len(t)) > i_latch
        i_clear = int(np.flatnonzero(after & (tcpa <= 0.0) & (rng > CFG.clear_factor * CFG.r_min))[0])
        out[ts.name] = (role, float(t[i_latch]), float(t[i_dead]), float(t[i_clear]))
    return out


def give_way_window(windows: dict[str, tuple[int, float, float, float]]) -> tuple[float, float]:
    """[W_open, W_close]: after every give-way latch and stand-on past-and-clear, before every give-way deadline."""
    gw = [w for w in windows.values() if is_give_way(w[0])]
    so = [w for w in windows.values() if is_stand_on(w[0])]
    return max([w[1] for w in gw] + [w[3] for w in so]), min(w[2] for w in gw)


@pytest.mark.parametrize(("fourth", "n_seeds"), [("overtaking", 500), ("overtaken", 200)])
def test_ordered_crossing_windows_are_ordered_and_long_enough(fourth: str, n_seeds: int) -> None:
    for seed in range(n_seeds):
        spec = generate("crossing", np.random.default_rng(seed), fourth=fourth)
        windows = straight_line_windows(spec)
        assert {name: w[0] for name, w in windows.items()} == {t.name: int(DUTY[t.name]) for t in spec.targets}, seed
        w_open, w_close = give_way_window(windows)
        assert w_close - w_open >= CROSSING_MIN_WINDOW - 2 * DT, (seed, w_open, w_close)
        # Each stand-on encounter is over before the window; each give-way role latches before it, outside stage 3
        # (so its deadline is the stage-3 time), and reaches its deadline after it.
        for role, latch, dead, clear in windows.values():
            if is_stand_on(role):
                assert clear <= w_open
            else:
                assert 0.0 < latch <= w_open < w_close <= dead


def test_simultaneous_crossing_has_no_ordered_window_and_often_no_single_turn() -> None:
    """The paper's variant: the port crosser is still latched when the give-way encounters must act (the ordered
    condition never holds), and often not even one turn fits after the head-on and starboard latches, before their
    deadlines and before the port crosser latches (issue 11: a third of the jittered scenarios)."""
    no_turn = 0
    for seed in range(60):
        windows = straight_line_windows(generate("crossing", np.random.default_rng(seed), variant="simultaneous"))
        w_open, w_close = give_way_window(windows)
        assert w_close < w_open
        ho, sb, port = windows["head_on"], windows["starboard"], windows["port"]
        no_turn += min(ho[2], sb[2], port[1]) <= max(ho[1], sb[1])
    assert 5 <= no_turn <= 35
    with pytest.raises(ValueError, match="variant"):
        generate("crossing", np.random.default_rng(0), variant="staggered")


# ----------------------------------------------------------------------------- scripted own ship
TURN = math.radians(35.0)  # > 30°: readily apparent (Rule 8) with margin for the autopilot's settling


def scripted_episode(spec: ScenarioSpec, seed: int) -> tuple[World, list[str]]:
    """A rule-following own ship: stand on while a stand-on role is latched; once every give-way role of the
    scenario has latched (and no stand-on one is), one 35° starboard turn, held until the head-on and starboard
    ships are past and clear; then back to the goal course."""
    w = World(spec, np.random.default_rng(seed))
    pilot = HeadingAutopilot([w.params[0]])
    names = [t.name for t in spec.targets]
    give_way = [j for j, n in enumerate(names) if is_give_way(DUTY[n])]
    crossing_gw = [names.index("head_on"), names.index("starboard")]
    goal = np.array(spec.own_ship.goal)
    mode, course_cmd, log = "track", 0.0, []
    while w.time < float(spec.time_limit) and w.goal_distance > 100.0:
        roles = w.roles
        pos = w.fleet.position[0]
        goal_course = math.atan2(goal[1] - pos[1], goal[0] - pos[0])
        if mode == "track":
            if is_stand_on(roles).any():
                pass  # hold the course and speed of the latch (Rule 17(a)(i))
            elif all(is_give_way(roles[j]) for j in give_way):
                mode, course_cmd = "turn", float(w.fleet.cog[0]) + TURN
                log.append(f"turn at {w.time:.0f} s")
            else:
                course_cmd = goal_course
        elif mode == "turn" and all(roles[j] == Encounter.NONE for j in crossing_gw):
            mode = "resume"
            log.append(f"resume at {w.time:.0f} s")
        if mode == "resume":
            course_cmd = goal_course
        rudder = pilot.rudder(np.array([course_cmd]), w.fleet, 1.0, rows=slice(0, 1))
        w.step(float(rudder[0]), spec.own_ship.speed)
    return w, log


#: 20 episodes (about 1 s each): constant targets, COLREGs-following targets, a mix; both fourth ships.
SCRIPTED_CASES = (
    [(seed, "overtaking", 0.0) for seed in range(5)]
    + [(seed, "overtaking", 1.0) for seed in range(5, 9)]
    + [(seed, "overtaking", 0.5) for seed in range(9, 12)]
    + [(seed, "overtaken", frac) for seed, frac in zip(range(12, 20), [0.0, 1.0] * 4)]
)


@pytest.mark.parametrize(("seed", "fourth", "colregs_fraction"), SCRIPTED_CASES)
def test_scripted_rule_following_own_ship_is_fully_compliant(seed: int, fourth: str, colregs_fraction: float) -> None:
    spec = generate("crossing", np.random.default_rng(seed), fourth=fourth, colregs_fraction=colregs_fraction)
    w, log = scripted_episode(spec, seed)
    assert w.goal_distance <= 100.0 and not w.collision, log
    result = score_episode(w.trajectory(), CFG)
    got = sorted((e.target, e.role) for e in result.encounters)
    assert got == [(j + 1, DUTY[t.name]) for j, t in enumerate(spec.targets)], (got, log)
    failed = [(spec.targets[e.target - 1].name, e.failed_rules) for e in result.encounters if not e.compliant]
    assert not failed, (failed, log, [t.behaviour for t in spec.targets])
    assert result.compliance_rate == 1.0
