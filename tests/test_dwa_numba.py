"""The compiled DWA rollouts (``control/_dwa_numba.py``) against the numpy rollouts, their oracle.

Two planners, one per backend, decide on the very same world at every step of a closed loop driven by the compiled
one; every decision must be the numpy path's bit for bit: the chosen rudder and speed commands and candidate, and
every candidate's rollout positions, clearances, admissibility and score. The loops cover a role-aware crossing
episode (turns, COLREGs manoeuvres and rejected candidates), an Imazu case, and a speed-scaled second-order Mariner
with a rudder servo lag, a uniform current and an island; a vortex current falls back to the numpy rollouts.
"""

from __future__ import annotations

import math
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest

import sb3_colregs  # noqa: F401  (registers the envs)
from sb3_colregs.control import dwa
from sb3_colregs.control.dwa import DWAConfig, DWAController, DWAPlan, DWAPlanner
from sb3_colregs.planning import dstar_lite
from sb3_colregs.world.current import Vortex
from sb3_colregs.world.spec import CurrentSpec, IslandSpec, OwnShipSpec, ScenarioSpec, TargetSpec
from sb3_colregs.world.vessel import MARINER, VIKNES_830
from sb3_colregs.world.world import World

numba_kernel = pytest.importorskip("sb3_colregs.control._dwa_numba")
if not numba_kernel.libm_matches_numpy():  # pragma: no cover (AVX-512 numpy: the DWA keeps its numpy rollouts)
    pytest.skip("numba's libm differs from numpy's ufuncs here: no compiled DWA rollouts", allow_module_level=True)

ARRAYS = ("rudder", "speed", "positions", "vessel_clearance", "land_clearance", "admissible", "score", "aim")


def _assert_same_plan(got: DWAPlan, want: DWAPlan, where: str) -> None:
    assert (got.index, got.rudder_cmd, got.speed_cmd) == (want.index, want.rudder_cmd, want.speed_cmd), where
    for name in ARRAYS:
        a, b = getattr(got, name), getattr(want, name)
        assert a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes(), f"{where}: {name} differs"


@pytest.mark.parametrize(("env_id", "kwargs", "steps"), [
    ("ColregsCrossing-v0", {}, 500),
    ("ColregsImazu-v0", {"case": 17}, 250),
], ids=["crossing", "imazu17"])
def test_compiled_decisions_are_the_numpy_decisions_in_an_episode(env_id, kwargs, steps):
    env = gym.make(env_id, coordination="role_aware", **kwargs)
    compiled, oracle = DWAController(backend="numba"), DWAController(backend="python")
    obs, _ = env.reset(seed=0)
    compiled.reset(env)
    oracle.reset(env)
    assert (compiled.planner.backend, oracle.planner.backend) == ("numba", "python")
    manoeuvring = rejected = 0
    rudders = set()
    for k in range(steps):
        action = compiled.act(env, obs)
        np.testing.assert_array_equal(oracle.act(env, obs), action)
        _assert_same_plan(compiled.last_plan, oracle.last_plan, f"step {k}")
        manoeuvring += env.unwrapped.navigation.manoeuvre is not None
        rejected += not compiled.last_plan.admissible.all()
        rudders.add(compiled.last_plan.rudder_cmd)
        obs, _, terminated, truncated, _ = env.step(action)
        assert not (terminated or truncated)
    env.close()
    # the loop exercised what the decisions are about: turns, active COLREGs manoeuvres (and in the crossing, rollouts
    # rejected for coming too close to a target)
    assert len(rudders) >= 10 and manoeuvring >= 50
    if env_id == "ColregsCrossing-v0":
        assert rejected >= 50


def _world(vessel_class: str, start: tuple[float, float], heading: float, speed: float,
           target: tuple[float, float, float, float], island: list[tuple[float, float]], current: CurrentSpec) -> World:
    spec = ScenarioSpec(
        name="dwa-numba",
        area=(0.0, 20000.0, 0.0, 20000.0),
        own_ship=OwnShipSpec(start=start, heading=heading, speed=speed, goal=(18000.0, start[1]),
                             vessel_class=vessel_class),
        targets=[TargetSpec(name="ts0", vessel_class=vessel_class, north=target[0], east=target[1], course=target[2],
                            speed=target[3])],
        islands=[IslandSpec(vertices=island)],
        current=current,
        time_limit=5000.0,
    )
    return World(spec, np.random.default_rng(0))


def _closed_loop(world: World, params, dt: float, cfg: DWAConfig, cruise: float, decisions: int) -> tuple[int, int]:  # type: ignore[no-untyped-def]
    """Drive ``world`` with the compiled planner, checking each decision against the numpy one; returns the number of
    distinct rudder commands chosen and of decisions with rejected candidates."""
    compiled = DWAPlanner(params, dt=dt, config=cfg, backend="numba")
    oracle = DWAPlanner(params, dt=dt, config=cfg, backend="python")
    aim = np.array([18000.0, float(world.fleet.east[0])])
    prev = None
    rudders, rejected = set(), 0
    for k in range(decisions):
        plan = compiled.plan(world, aim, cruise, prev)
        _assert_same_plan(plan, oracle.plan(world, aim, cruise, prev), f"decision {k}")
        prev = plan.rudder_cmd
        rudders.add(prev)
        rejected += not plan.admissible.all()
        for _ in range(round(dt)):
            world.step(plan.rudder_cmd, plan.speed_cmd, 1.0)
    assert np.isfinite(plan.land_clearance).all()  # the island was in reach of the rollouts
    return len(rudders), rejected


def test_compiled_decisions_are_the_numpy_decisions_for_a_speed_scaled_ship_in_a_current():
    # The Mariner: speed-scaled Nomoto constants (the yaw depends on the speed, so no rollout shares another's
    # heading), a second-order yaw, a rudder servo lag T_δ = 1 s; a uniform current and an island on the way. The
    # loop starts in a turn on the turn-rate cap (10° rudder for 2 min), so that candidates leave the cap while the
    # rudder is on its ramp and on its exponential tail (the two branches of the exit time).
    world = _world("mariner", (2000.0, 10000.0), 0.2, 6.0, (7000.0, 10300.0, math.pi, 6.0),
                   [(4000.0, 10900.0), (6000.0, 10900.0), (6000.0, 12000.0), (4000.0, 12000.0)],
                   CurrentSpec(uniform=(0.3, -0.4)))
    for _ in range(120):
        world.step(math.radians(10.0), 6.0, 1.0)
    assert world.fleet.integrator_state(0)["on_cap"] == 1.0
    n_rudders, rejected = _closed_loop(world, MARINER, 5.0, DWAConfig(n_rudder=15, n_speed=5), 6.0, 60)
    assert n_rudders >= 5 and rejected >= 10


def test_compiled_decisions_are_the_numpy_decisions_in_a_uniform_current():
    # The Viknes (rollouts that share one heading track per rudder command) in a cross current, a target head-on
    # and an island to starboard.
    world = _world("viknes830", (2000.0, 10000.0), 0.0, 5.0, (3500.0, 10050.0, math.pi, 5.0),
                   [(2600.0, 10150.0), (3400.0, 10150.0), (3400.0, 10600.0), (2600.0, 10600.0)],
                   CurrentSpec(uniform=(-0.2, 0.5)))
    n_rudders, rejected = _closed_loop(world, VIKNES_830, 1.0, DWAConfig(), 5.0, 150)
    assert n_rudders >= 5 and rejected >= 10


def test_a_vortex_current_falls_back_to_the_numpy_rollouts(monkeypatch):
    vortex = Vortex(north=1500.0, east=5100.0, circulation=3000.0, core_radius=200.0)
    spec = ScenarioSpec(name="dwa-numba-vortex", own_ship=OwnShipSpec(start=(1000.0, 5000.0), heading=0.0, speed=5.0,
                                                                       goal=(9000.0, 5000.0)),
                        current=CurrentSpec(uniform=(0.2, 0.0), vortices=[vortex]), time_limit=3000.0)
    world = World(spec, np.random.default_rng(0))
    compiled = DWAPlanner(VIKNES_830, dt=1.0, backend="numba")
    oracle = DWAPlanner(VIKNES_830, dt=1.0, backend="python")
    calls = []
    kernel = numba_kernel.rollout

    def counted(*args):  # the compiled path must not run: the kernel has no vortex field
        calls.append(1)
        return kernel(*args)

    monkeypatch.setattr(numba_kernel, "rollout", counted)
    aim = np.array([9000.0, 5000.0])
    for k in range(5):
        plan = compiled.plan(world, aim, 5.0)
        _assert_same_plan(plan, oracle.plan(world, aim, 5.0), f"step {k}")
        world.step(plan.rudder_cmd, plan.speed_cmd, 1.0)
    assert calls == []
    # without the vortex the same planner runs the kernel
    uniform = ScenarioSpec(name="dwa-numba-uniform", own_ship=spec.own_ship, current=CurrentSpec(uniform=(0.2, 0.0)),
                           time_limit=3000.0)
    world = World(uniform, np.random.default_rng(0))
    _assert_same_plan(compiled.plan(world, aim, 5.0), oracle.plan(world, aim, 5.0), "uniform")
    assert calls == [1]


def test_backend_choice_follows_the_planner_default_and_refuses_a_machine_whose_libm_differs(monkeypatch):
    monkeypatch.setattr(dstar_lite, "_default_backend", "python")
    assert DWAPlanner(VIKNES_830).backend == "python"  # set_default_backend("python"): no compiled code at all
    monkeypatch.setattr(dstar_lite, "_default_backend", "auto")
    planner = DWAPlanner(VIKNES_830)
    assert planner.backend == "numba"
    assert pickle.loads(pickle.dumps(planner)).backend == "numba"  # a flag, not the kernel module
    with pytest.raises(ValueError, match="backend"):
        DWAPlanner(VIKNES_830, backend="fortran")
    with pytest.raises(ValueError, match="backend"):
        DWAController(backend="fortran")
    # Where numba's exp/sin/... are not numpy's bits, "auto" keeps the numpy rollouts (with a warning) and "numba"
    # refuses.
    monkeypatch.setattr(dwa, "_kernel", None)
    monkeypatch.setattr(numba_kernel, "libm_matches_numpy", lambda: False)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert DWAPlanner(VIKNES_830, backend="auto").backend == "python"
    assert any("differ from numpy" in str(w.message) for w in caught)
    with pytest.raises(ImportError, match="differ from numpy"):
        DWAPlanner(VIKNES_830, backend="numba")
