"""Tests of the scenario specs: validation, unit conversion at the file edge, YAML/JSON round trips."""

from __future__ import annotations

import copy
import json
import math
from importlib import resources
from typing import Any

import numpy as np
import pytest
import yaml

from sb3_colregs.world.current import Vortex
from sb3_colregs.world.spec import (
    CurrentSpec,
    IslandSpec,
    OwnShipSpec,
    ScenarioSpec,
    TargetSpec,
)


def _base() -> dict[str, Any]:
    """A valid file-format scenario with an island, a current and three targets."""
    return {
        "name": "unit",
        "area": [0, 10000, 0, 8000],
        "resolution": 20.0,
        "time_limit": 1500,
        "current": {
            "uniform_kn": [1.0, 0.0],
            "vortices": [{"north": 5000, "east": 4000, "circulation": 1500.0, "core_radius": 300.0}],
        },
        "islands": [{"vertices": [[4000, 1000], [4000, 2000], [5000, 2000], [5000, 1000]]}],
        "own_ship": {"start": [1000, 4000], "heading_deg": 90.0, "speed_kn": 10.0, "goal": [9000, 4000]},
        "targets": [
            {"name": "a", "north": 8000, "east": 4000, "course_deg": 180.0, "speed_mps": 5.0},
            {
                "name": "b",
                "vessel_class": "viknes830",
                "north": 5000,
                "east": 7000,
                "course_deg": 270.0,
                "speed_kn": 6.0,
                "behaviour": "waypoints",
                "waypoints": [[5000, 3000], [6000, 500]],
            },
            {
                "name": "c",
                "north": 3000,
                "east": 6000,
                "course_deg": -30.0,
                "speed_kn": 4.0,
                "behaviour": "give_way",
                "behaviour_params": {"turn_deg": 30},
            },
        ],
    }


def _spec() -> ScenarioSpec:
    return ScenarioSpec.from_dict(_base())


def test_file_units_are_converted_to_si() -> None:
    spec = _spec()
    knot = 1852.0 / 3600.0  # hand value of 1 kn in m/s
    assert spec.own_ship.speed == pytest.approx(10.0 * knot, rel=1e-15)
    assert spec.own_ship.heading == pytest.approx(math.pi / 2)
    assert spec.targets[0].course == pytest.approx(-math.pi)  # 180° wraps to -π in [-π, π)
    assert spec.targets[1].course == pytest.approx(-math.pi / 2)  # 270° -> -90°
    assert spec.targets[2].course == pytest.approx(math.radians(-30.0))
    assert spec.targets[1].speed == pytest.approx(6.0 * knot)
    assert spec.current.uniform == pytest.approx((knot, 0.0))
    assert spec.current.vortices[0] == Vortex(5000.0, 4000.0, 1500.0, 300.0)
    assert spec.targets[0].vessel_class == "viknes830" and spec.targets[0].behaviour == "constant"
    assert spec.targets[1].waypoints == [(5000.0, 3000.0), (6000.0, 500.0)]
    assert spec.area == (0.0, 10000.0, 0.0, 8000.0) and spec.time_limit == 1500.0
    assert spec.n_vessels == 4


def _assert_specs_equal(a: ScenarioSpec, b: ScenarioSpec) -> None:
    """Equal up to the degree<->radian conversion (a few ulp); every other field exactly."""
    da, db = a.to_dict(), b.to_dict()
    for d in (da, db):
        d["own_ship"]["heading_deg"] = round(d["own_ship"]["heading_deg"], 9)
        for t in d["targets"]:
            t["course_deg"] = round(t["course_deg"], 9)
    assert da == db
    assert a.own_ship.heading == pytest.approx(b.own_ship.heading, abs=1e-14)
    for ta, tb in zip(a.targets, b.targets):
        assert ta.course == pytest.approx(tb.course, abs=1e-14)


@pytest.mark.parametrize("suffix", [".yaml", ".yml", ".json"])
def test_round_trip(tmp_path, suffix: str) -> None:
    spec = _spec()
    path = tmp_path / f"s{suffix}"
    spec.save(path)
    loaded = ScenarioSpec.load(path)
    _assert_specs_equal(spec, loaded)
    # Lengths and speeds are written in SI and come back bit-exact.
    assert loaded.own_ship.speed == spec.own_ship.speed
    assert loaded.islands == spec.islands and loaded.current == spec.current
    assert [t.position for t in loaded.targets] == [t.position for t in spec.targets]
    # Saving the loaded spec gives the same text again (a fixed point).
    path2 = tmp_path / f"t{suffix}"
    loaded.save(path2)
    _assert_specs_equal(loaded, ScenarioSpec.load(path2))


def test_programmatic_spec_round_trip(tmp_path) -> None:
    spec = ScenarioSpec(
        name="code",
        own_ship=OwnShipSpec(start=(100.0, 200.0), heading=3.0, speed=4.5, goal=(9000.0, 9000.0)),
        islands=[IslandSpec([(3000.0, 3000.0), (3000.0, 3500.0), (3400.0, 3200.0)])],
        current=CurrentSpec(uniform=(0.1, -0.2), vortices=[Vortex(1.0, 2.0, -3.0, 4.0)]),
        targets=[TargetSpec("x", "viknes830", 5000.0, 5000.0, 1.0, 3.0)],
    )
    spec.save(tmp_path / "c.json")
    _assert_specs_equal(spec, ScenarioSpec.load(tmp_path / "c.json"))


def _set(d: dict[str, Any], path: str, value: Any) -> None:
    keys = path.replace("]", "").replace("[", ".").split(".")
    for k in keys[:-1]:
        d = d[int(k)] if k.isdigit() else d[k]
    last = keys[-1]
    if value is _DELETE:
        del d[int(last) if last.isdigit() else last]
    else:
        d[int(last) if last.isdigit() else last] = value


_DELETE = object()

BAD_FILES = [
    ("targets[2].speed_kn", -3, r"^targets\[2\]\.speed_kn: must be >= 0, got -3$"),
    ("bogus", 1, r"^bogus: unknown key"),
    ("targets[0].colour", "red", r"^targets\[0\]\.colour: unknown key"),
    ("own_ship.speed_kn", float("nan"), r"^own_ship\.speed_kn: must be finite"),
    ("own_ship.start", [4500, 1500], r"^own_ship\.start: .* is on land"),
    ("own_ship.goal", [12000, 4000], r"^own_ship\.goal: .* outside the area"),
    ("targets[1].north", 4500.0, None),  # (4500, 7000) is water: valid, checked below
    ("targets[0].north", "north", r"^targets\[0\]\.north: must be a number"),
    ("targets[0].vessel_class", "titanic", r"^targets\[0\]\.vessel_class: must be one of"),
    ("own_ship.vessel_class", "titanic", r"^own_ship\.vessel_class: must be one of"),
    ("targets[0].behaviour", "drunk", r"^targets\[0\]\.behaviour: must be one of"),
    ("targets[1].waypoints", None, r"^targets\[1\]\.waypoints: required"),
    ("targets[1].waypoints", [[1.0, 2.0, 3.0]], r"^targets\[1\]\.waypoints\[0\]: must be a pair"),
    ("targets[0].speed_kn", 3.0, r"^targets\[0\]\.speed_mps: give exactly one of speed_mps or speed_kn"),
    ("own_ship.heading_deg", _DELETE, r"^own_ship\.heading_deg: required key missing"),
    ("targets[2].name", "a", r"^targets\[2\]\.name: duplicate name 'a'"),
    ("islands[0].vertices", [[0, 0], [1000, 1000], [0, 1000], [1000, 0]], r"^islands\[0\]\.vertices: must form"),
    ("islands[0].vertices", [[0, 0], [1000, 1000]], r"^islands\[0\]\.vertices: needs at least 3"),
    ("time_limit", -5, r"^time_limit: must be > 0, got -5$"),
    ("area", [0, 100, 50, 10], r"^area: need north_min < north_max"),
    ("resolution", 0.001, r"^resolution: gives .* grid cells"),
    ("current.vortices[0].core_radius", 0.0, r"^current\.vortices\[0\]\.core_radius: must be > 0"),
    ("current.uniform_mps", [0.0, 0.0], r"^current\.uniform_mps: give at most one"),
    ("targets[2].behaviour_params.turn_deg", "lots", r"^targets\[2\]\.behaviour_params\.turn_deg: must be a number"),
    ("targets[0].east", 9000.0, r"^targets\[0\]\.north/east: .* outside the area"),
    ("targets[0].speed_mps", True, r"^targets\[0\]\.speed_mps: must be a number"),
    ("targets", {"a": 1}, r"^targets: must be a list"),
    # Behaviour parameters are checked by the traffic module's BehaviourSpec (names and ranges).
    ("targets[2].behaviour_params.turn_deg", 120, r"^targets\[2\]\.behaviour_params: .*turn_deg.* must be in"),
    ("targets[2].behaviour_params.wobble", 1.0, r"^targets\[2\]\.behaviour_params: .*unknown key 'wobble'"),
    ("targets[0].waypoints", [[1000, 1000]], r"^targets\[0\]\.waypoints: only allowed for behaviours"),
]


@pytest.mark.parametrize(("path", "value", "message"), BAD_FILES)
def test_bad_files_name_the_field(tmp_path, path: str, value: Any, message: str | None) -> None:
    data = _base()
    _set(data, path, value)
    if message is None:
        ScenarioSpec.from_dict(data)  # a legal edit: must load
        return
    with pytest.raises(ValueError, match=message):
        ScenarioSpec.from_dict(data)
    # The same error through a YAML file (JSON cannot carry every value, e.g. NaN is fine, objects are not).
    f = tmp_path / "bad.yaml"
    f.write_text(yaml.safe_dump(data))
    with pytest.raises(ValueError, match=message):
        ScenarioSpec.load(f)


def test_load_errors_for_files(tmp_path) -> None:
    with pytest.raises(ValueError, match="suffix"):
        ScenarioSpec.load(tmp_path / "s.txt")
    bad = tmp_path / "s.json"
    bad.write_text("{not json")
    with pytest.raises(ValueError, match="cannot parse JSON"):
        ScenarioSpec.load(bad)
    bad_yaml = tmp_path / "s.yaml"
    bad_yaml.write_text("- just\n- a list\n")
    with pytest.raises(ValueError, match="scenario: must be a mapping"):
        ScenarioSpec.load(bad_yaml)
    # NaN written by json.dumps (allow_nan) is rejected with the path.
    data = _base()
    data["targets"][1]["east"] = float("nan")
    bad.write_text(json.dumps(data))
    with pytest.raises(ValueError, match=r"^targets\[1\]\.east: must be finite"):
        ScenarioSpec.load(bad)


def test_dataclasses_validate_in_code() -> None:
    with pytest.raises(ValueError, match=r"^speed: must be >= 0"):
        OwnShipSpec(start=(0.0, 0.0), heading=0.0, speed=-1.0, goal=(1.0, 1.0))
    with pytest.raises(ValueError, match=r"^course: must be finite"):
        TargetSpec("t", "viknes830", 0.0, 0.0, np.inf, 1.0)
    own = OwnShipSpec(start=(0.0, 0.0), heading=0.0, speed=1.0, goal=(1.0, 1.0))
    with pytest.raises(ValueError, match=r"^own_ship\.start: .* outside the area"):
        ScenarioSpec("s", own, area=(10.0, 20.0, 0.0, 10.0))
    with pytest.raises(ValueError, match=r"^targets\[0\]: must be a TargetSpec"):
        ScenarioSpec("s", own, targets=[{"name": "x"}])  # type: ignore[list-item]
    # Heading wrapped to [-π, π).
    assert OwnShipSpec(start=(0.0, 0.0), heading=3 * math.pi, speed=1.0, goal=(1.0, 1.0)).heading == pytest.approx(
        -math.pi
    )


def test_nothing_half_loads() -> None:
    """A bad last target leaves no partially built spec behind and the input dict untouched."""
    data = _base()
    data["targets"][2]["speed_kn"] = -1.0
    before = copy.deepcopy(data)
    with pytest.raises(ValueError, match=r"targets\[2\]"):
        ScenarioSpec.from_dict(data)
    assert data == before


def test_example_files_load() -> None:
    folder = resources.files("sb3_colregs.data").joinpath("scenarios")
    files = sorted(p for p in folder.iterdir() if p.name.endswith(".yaml"))
    assert len(files) >= 2
    for f in files:
        spec = ScenarioSpec.load(f)
        assert spec.name and spec.n_vessels >= 1
