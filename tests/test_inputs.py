"""Hostile and careless inputs (issue "Nothing lost"): each is refused with a message naming what is wrong."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import open_water

from sb3_colregs.envs.nav import ColregsNavEnv
from sb3_colregs.world.spec import MAX_TIME_LIMIT, OwnShipSpec, ScenarioSpec, TargetSpec
from sb3_colregs.world.vessel import VESSEL_CLASSES
from sb3_colregs.world.world import World

BASE = """name: t
own_ship: {start: [1000, 5000], heading_deg: 0, speed_mps: 5, goal: [9000, 5000]}
"""


def _write(tmp_path, text: str, name: str = "s.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_speed_is_bounded_by_the_vessel_class():
    u_max = VESSEL_CLASSES["viknes830"].U_max
    with pytest.raises(ValueError, match=r"^speed: 1e\+06 m/s is above the viknes830 top speed"):
        OwnShipSpec(start=(0.0, 0.0), heading=0.0, speed=1e6, goal=(100.0, 0.0))
    with pytest.raises(ValueError, match="speed"):
        TargetSpec("ts", "viknes830", 0.0, 0.0, 0.0, u_max + 0.1)
    TargetSpec("ts", "viknes830", 0.0, 0.0, 0.0, u_max)  # the top speed itself is legal


def test_vessels_starting_in_contact_are_refused():
    with pytest.raises(ValueError, match=r"targets\[0\]\.north/east: starts in contact with own_ship\.start"):
        open_water([(1000.0, 5000.0, 0.0, 1.0)])
    with pytest.raises(ValueError, match=r"targets\[1\]\.north/east: starts in contact with targets\[0\]"):
        open_water([(3000.0, 5000.0, 0.0, 1.0), (3000.0, 5003.0, 0.0, 1.0)])
    open_water([(3000.0, 5000.0, 0.0, 1.0), (3000.0, 5009.0, 0.0, 1.0)])  # 9 m apart: two 8.3 m hulls clear


def test_start_equal_to_goal_and_waypoints_off_the_chart_or_on_land(tmp_path):
    with pytest.raises(ValueError, match=r"^goal: must differ from start"):
        OwnShipSpec(start=(10.0, 10.0), heading=0.0, speed=1.0, goal=(10.0, 10.0))
    target = "targets:\n  - {name: a, north: 5000, east: 2000, course_deg: 90, speed_mps: 3, behaviour: waypoints, "
    with pytest.raises(ValueError, match=r"targets\[0\]\.waypoints\[1\]: .* is outside the area"):
        ScenarioSpec.load(_write(tmp_path, BASE + target + "waypoints: [[5000, 4000], [5000, 20000]]}\n"))
    island = "islands:\n  - {vertices: [[4000, 3000], [4000, 3500], [4500, 3250]]}\n"
    with pytest.raises(ValueError, match=r"targets\[0\]\.waypoints\[0\]: .* is on land"):
        ScenarioSpec.load(_write(tmp_path, BASE + island + target + "waypoints: [[4200, 3250]]}\n"))


def test_duplicate_keys_are_refused_in_yaml_and_json(tmp_path):
    with pytest.raises(ValueError, match=r"duplicate key 'name' \(line 3\)"):
        ScenarioSpec.load(_write(tmp_path, BASE + "name: again\n"))
    text = ('{"name": "t", "own_ship": {"start": [1000, 5000], "heading_deg": 0, "speed_mps": 5, "speed_mps": 6, '
            '"goal": [9000, 5000]}}')
    with pytest.raises(ValueError, match="duplicate key 'speed_mps'"):
        ScenarioSpec.load(_write(tmp_path, text, "s.json"))


def test_overflowing_numbers_and_binary_files_name_the_field_or_file(tmp_path):
    with pytest.raises(ValueError, match=r"^resolution: must be a finite number, got an integer of 400 digits"):
        ScenarioSpec.load(_write(tmp_path, BASE + "resolution: " + "9" * 400 + "\n"))
    with pytest.raises(ValueError, match=r"^area: the extent overflows a float"):
        ScenarioSpec.load(_write(tmp_path, BASE + "area: [-1.0e+308, 1.0e+308, -1.0e+308, 1.0e+308]\n"))
    binary = tmp_path / "b.yaml"
    binary.write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe\x00")
    with pytest.raises(ValueError, match=r"b\.yaml: not a UTF-8 text file"):
        ScenarioSpec.load(binary)


def test_time_limit_is_bounded_and_the_trajectory_grows_in_chunks():
    with pytest.raises(ValueError, match=r"^time_limit: must be <= 864000 s"):
        open_water(time_limit=1e300)
    world = World(open_water(time_limit=MAX_TIME_LIMIT), np.random.default_rng(0))
    assert world._recorder.time.shape[0] <= 3602  # an hour of rows, not 10 days'
    for _ in range(4000):  # past the first chunk: the buffers double and keep every row
        world.step(0.0, 5.0, 1.0)
    traj = world.trajectory()
    assert traj.time.shape[0] == 4001 and traj.time[-1] == 4000.0


def test_many_targets_and_duplicate_names():
    targets = [TargetSpec(f"t{i}", "viknes830", 100.0 + 20.0 * (i % 400), 100.0 + 20.0 * (i // 400), 0.0, 1.0)
               for i in range(40_000)]
    own = OwnShipSpec(start=(9900.0, 9900.0), heading=0.0, speed=1.0, goal=(9800.0, 9900.0))
    # 40k targets took 26.8 s with the quadratic check (speed is a benchmark matter, not asserted here); the spec
    # must build and keep every target.
    assert len(ScenarioSpec(name="many", own_ship=own, targets=targets).targets) == 40_000
    with pytest.raises(ValueError, match=r"targets\[2\]\.name: duplicate name 't0' \(also targets\[0\]\)"):
        ScenarioSpec(name="dup", own_ship=own, targets=[targets[0], targets[1], TargetSpec(
            "t0", "viknes830", 5000.0, 5000.0, 0.0, 1.0)])


def test_stepping_after_the_end_raises():
    spec = open_water(goal=(1040.0, 5000.0))  # 40 m ahead: inside the 50 m goal radius at once
    env = ColregsNavEnv(scenario=spec)
    env.reset(seed=0)
    _, _, term, _, info = env.step(np.zeros(2))
    assert term and info["is_success"]
    with pytest.raises(RuntimeError, match="episode has ended"):
        env.step(np.zeros(2))
    env.reset(seed=0)
    env.step(np.zeros(2))  # reset starts a new episode


@pytest.mark.parametrize("action", [np.array([0.1 + 1j, 0.0]), np.array([True, False]), np.array(["0.5", "0"]),
                                    ["0.5", "0"]])
def test_non_real_actions_are_refused(action):
    env = ColregsNavEnv(scenario=open_water())
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must be real numbers"):
        env.step(action)
    env.step(np.array([0, 1]))  # integers are real numbers


def test_imazu_case_true_is_not_case_1():
    with pytest.raises(ValueError, match=r"case must be an int in 1\.\.22, got True"):
        ColregsNavEnv(scenario="imazu", case=True)
    assert math.isfinite(ColregsNavEnv(scenario="imazu", case=1).reset(seed=0)[1]["time_limit"])


def test_evaluate_never_deletes_earlier_results(tmp_path, capsys):
    from sb3_colregs.evaluate import main as evaluate

    out = tmp_path / "eval"
    out.mkdir()
    (out / "episodes.jsonl").write_text('{"earlier": true}\n')
    argv = ["--controller", "orca", "--env", "ColregsStatic-v0", "--episodes", "1", "--seeds", "0", "--no-progress",
            "--no-plots", "--opt", "scenario_kwargs={route_length: [1500.0, 2000.0], n_islands: 1}"]
    with pytest.raises(SystemExit):
        evaluate([*argv, "--out", str(out)])
    assert "already holds episodes.jsonl" in capsys.readouterr().err
    assert (out / "episodes.jsonl").read_text() == '{"earlier": true}\n'  # untouched
    afile = tmp_path / "file.txt"
    afile.write_text("x")
    with pytest.raises(SystemExit):
        evaluate([*argv, "--out", str(afile)])
    assert "is a file, not a folder" in capsys.readouterr().err
    assert evaluate([*argv, "--out", str(out), "--overwrite"]) == 0
    assert '"earlier"' not in (out / "episodes.jsonl").read_text()
