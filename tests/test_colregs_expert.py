"""The rule-based COLREGs expert (role-aware stack + SB-MPC) in constructed encounters, scored by ``score_episode``.

Own ship: Viknes 830 northbound at 5 m/s from (1000, 5000) to (8000, 5000), one Viknes 830 target per case;
small-craft COLREGs set (R_min 100 m, stage 3 1100 m, stage 4 200 m). "Filtered" course: a centred 10 s moving
average of the course over ground (the yaw period of the Viknes 830), as the scorer judges it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sb3_colregs.colregs import ColregsConfig, Encounter, score_episode
from sb3_colregs.control import ColregsExpert, ColregsExpertConfig
from sb3_colregs.control.sbmpc import SBMPCConfig, ScenarioMPC
from sb3_colregs.units import wrap_to_pi
from sb3_colregs.world.spec import IslandSpec, OwnShipSpec, ScenarioSpec, TargetSpec
from sb3_colregs.world.world import World

CC = ColregsConfig()
START = np.array([1000.0, 5000.0])
U = 5.0


def _target(course_deg: float, speed: float, t_cpa: float, offset=(0.0, 0.0), behaviour: str = "constant"
            ) -> TargetSpec:
    """A target that meets the own ship (straight north at 5 m/s) at t_cpa, shifted by ``offset`` (m)."""
    c = math.radians(course_deg)
    p = START + np.array([U * t_cpa, 0.0]) - speed * t_cpa * np.array([math.cos(c), math.sin(c)]) + np.asarray(offset)
    return TargetSpec(name="ts", vessel_class="viknes830", north=float(p[0]), east=float(p[1]), course=c, speed=speed,
                      behaviour=behaviour)


def _drive(*targets: TargetSpec, islands=(), t_max: float = 2500.0) -> tuple[World, ColregsExpert, dict]:
    spec = ScenarioSpec(name="case", own_ship=OwnShipSpec(start=tuple(START), heading=0.0, speed=U, goal=(8000.0,
                                                                                                        5000.0)),
                        targets=list(targets), islands=[IslandSpec(vertices=list(v)) for v in islands],
                        time_limit=t_max)
    world = World(spec, np.random.default_rng(0))
    expert = ColregsExpert()
    expert.start(world, cruise_speed=U)
    log: dict[str, list] = {"kind": [], "speed": []}
    while world.time < t_max and world.goal_distance > 50.0:
        world.step(*expert.commands(world), 1.0)
        m = expert.stack.manoeuvre
        log["kind"].append(None if m is None else m.kind)
        assert not world.collision and not world.grounded and not world.out_of_area
    return world, expert, log


def _filtered_course(world: World) -> np.ndarray:
    chi = np.unwrap(world.trajectory().course[:, 0])
    k = np.ones(11) / 11.0
    padded = np.concatenate([np.full(5, chi[0]), chi, np.full(5, chi[-1])])
    return np.convolve(padded, k, mode="valid")


def _encounter(world: World):
    result = score_episode(world.trajectory(), world.config.colregs)
    assert result.n_encounters == 1, [e.role for e in result.encounters]
    return result.encounters[0]


def _samples(world: World, t: float) -> int:
    return int(np.searchsorted(world.trajectory().time, t))


# ----------------------------------------------------------------------------- stand-on
def test_stand_on_with_an_acting_give_way_ship_holds_course_until_the_cpa():
    world, _, log = _drive(_target(90.0, 4.5, 700.0, behaviour="give_way"))
    e = _encounter(world)
    assert e.role == Encounter.CROSSING_STAND_ON and e.compliant, e.failed_rules
    i0, i3, i_cpa = _samples(world, e.t_start), _samples(world, e.t_stage3 or e.t_cpa), _samples(world, e.t_cpa)
    chi = _filtered_course(world)
    assert np.abs(chi[i0:i3 + 1] - chi[i0]).max() <= math.radians(2.0)  # Rule 17(a)(i), to stage 3 and beyond
    assert np.abs(chi[i0:i_cpa - 5] - chi[i0]).max() <= math.radians(2.0)
    speed = world.trajectory().speed[i0:i_cpa, 0]
    assert np.abs(speed - speed[0]).max() <= 0.2
    assert {k for k in log["kind"][i0:i_cpa]} == {"stand_on"}  # no avoiding manoeuvre from the stack
    assert world.goal_distance <= 50.0


def test_stand_on_with_a_passive_give_way_ship_turns_to_starboard_from_stage_3():
    world, _, log = _drive(_target(90.0, 4.5, 700.0))
    e = _encounter(world)
    assert e.role == Encounter.CROSSING_STAND_ON and e.stand_on_exempt and e.compliant, e.failed_rules
    i0, i3, i_cpa = _samples(world, e.t_start), _samples(world, e.t_stage3), _samples(world, e.t_cpa)
    chi = _filtered_course(world)
    dev = wrap_to_pi(chi - chi[i0])
    assert np.abs(dev[i0:i3 - 5]).max() <= math.radians(2.0)  # kept course and speed until stage 3
    assert dev[i0:i_cpa].min() >= -math.radians(2.0)  # never to port (Rule 17(c)) ...
    assert dev[i3:i_cpa].max() >= math.radians(30.0)  # ... but a readily apparent turn to starboard
    assert log["kind"][i3 - 1] == "stand_on" and log["kind"][i3] == "stand_on_action"  # log[k]: decided at k s
    assert e.cpa_range >= CC.r_min and world.goal_distance <= 50.0


# ----------------------------------------------------------------------------- give-way
def test_head_on_starboard_turn_from_the_latch_and_port_to_port():
    world, expert, _ = _drive(_target(180.0, 5.0, 420.0))
    e = _encounter(world)
    assert e.role == Encounter.HEAD_ON and e.compliant, e.failed_rules
    assert e.maneuver_start - e.t_start <= 5.0  # begun at the latch
    assert e.max_starboard >= math.radians(30.0) and e.max_port <= math.radians(2.0)
    assert e.beta_at_cpa < 0.0  # the target on the own port side: port to port
    assert world.goal_distance <= 50.0 and expert.stack.manoeuvre is None  # route rejoined, goal reached


def test_crossing_give_way_passes_astern_of_the_crosser():
    world, expert, _ = _drive(_target(270.0, 4.5, 500.0))  # from starboard, heading west
    e = _encounter(world)
    assert e.role == Encounter.CROSSING_GIVE_WAY and e.compliant, e.failed_rules
    alpha = math.degrees(e.alpha_at_cpa)
    assert not -25.0 < alpha < 165.0  # our bearing from her bow at the CPA: astern of her (Rule 15)
    assert e.max_starboard >= math.radians(30.0) and e.cpa_range >= CC.r_min
    assert world.goal_distance <= 50.0 and expert.stack.manoeuvre is None


def test_overtaking_passes_clear_and_reaches_the_goal():
    world, expert, _ = _drive(_target(0.0, 2.0, 700.0, offset=(0.0, -30.0)))
    e = _encounter(world)
    assert e.role == Encounter.OVERTAKING_GIVE_WAY and e.compliant, e.failed_rules
    assert e.cpa_range >= CC.r_min and abs(e.alpha_at_cpa) >= math.radians(45.0)
    assert world.goal_distance <= 50.0 and expert.stack.manoeuvre is None


def test_keeps_clear_of_land_on_the_starboard_side():
    # An island 150 m east of the track where the head-on manoeuvre would run: the leg check and the MPC keep
    # the ship off it, and she still passes the head-on ship.
    island = [(2200.0, 5150.0), (4200.0, 5150.0), (4200.0, 6500.0), (2200.0, 6500.0)]
    world, _, _ = _drive(_target(180.0, 5.0, 420.0), islands=[island])
    assert world.min_range[0] >= CC.r_min and world.goal_distance <= 50.0


# ----------------------------------------------------------------------------- the MPC
def test_mpc_keeps_the_nominal_course_when_it_is_safe_and_avoids_a_collision_when_not():
    mpc = ScenarioMPC(tau=7.6, rate_cap=math.radians(15.0), speed_time_constant=5.0, length=8.45)
    common = dict(position=np.zeros(2), course=0.0, speed=5.0, current=np.zeros(2), nominal_course=0.0,
                  nominal_speed=5.0, previous_offset=None, contact=np.array([8.45]), safe=np.array([100.0]),
                  crossing_give_way=np.zeros(1, bool), give_way=False, port_crosser=False)
    far = mpc.choose(ts_pos=np.array([[2000.0, 800.0]]), ts_vel=np.array([[-5.0, 0.0]]), keep=np.zeros(1, bool),
                     **common)
    assert far.offsets[far.index] == 0.0 and far.factors[far.index] == 1.0
    near = mpc.choose(ts_pos=np.array([[600.0, 0.0]]), ts_vel=np.array([[-5.0, 0.0]]), keep=np.zeros(1, bool),
                      **common)
    assert near.hard[near.index] == 0.0 and near.hard[far.index] > 0.0  # the nominal course would collide
    # While a stand-on course is kept the MPC holds it unless a collision is imminent (Rule 17(b)).
    kept = mpc.choose(ts_pos=np.array([[1200.0, 0.0]]), ts_vel=np.array([[-5.0, 0.0]]), keep=np.ones(1, bool),
                      **common)
    assert kept.offsets[kept.index] == 0.0 and kept.factors[kept.index] == 1.0
    with pytest.raises(ValueError, match="offsets_deg"):
        SBMPCConfig(offsets_deg=(15.0,))
    with pytest.raises(ValueError, match="lookahead"):
        ColregsExpertConfig(lookahead=0.0)
