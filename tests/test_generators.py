"""Tests of the scenario generators: determinism, validity over many seeds, the promised geometry."""

from __future__ import annotations

import math
from importlib import resources

import numpy as np
import pytest
import shapely
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from shapely.geometry import Polygon

from sb3_colregs.colregs.encounters import ColregsConfig, Encounter, classify
from sb3_colregs.colregs.geometry import cpa
from sb3_colregs.scenarios.generators import GENERATORS, generate, water_connected
from sb3_colregs.world.spec import ScenarioSpec

#: A config whose gate admits the whole 10 km geometry (the generators place targets up to 8 km away).
WIDE = ColregsConfig(r_colregs=20000.0, d_risk=500.0)


def _vel(course: float, speed: float) -> np.ndarray:
    return speed * np.array([math.cos(course), math.sin(course)])


def _target_cpas(spec: ScenarioSpec) -> list[tuple[float, float]]:
    """(DCPA, TCPA) of each target against the own ship, both on straight tracks (helper C's cpa)."""
    os_ = spec.own_ship
    v_os = _vel(os_.heading, os_.speed)
    out = []
    for t in spec.targets:
        d, tc = cpa(np.array(t.position) - np.array(os_.start), _vel(t.course, t.speed) - v_os)
        out.append((float(d), float(tc)))
    return out


def _roles(spec: ScenarioSpec) -> list[int]:
    os_ = spec.own_ship
    ts = spec.targets
    codes = classify(
        np.array(os_.start),
        os_.heading,
        os_.speed,
        np.array([t.position for t in ts]),
        np.array([t.course for t in ts]),
        np.array([t.speed for t in ts]),
        WIDE,
    )
    return [int(c) for c in codes]


def _oracle_path_exists(spec: ScenarioSpec, clearance: float, cell: float = 50.0) -> bool:
    """Independent oracle: exact shapely distances at cell centres + a sparse-graph component search."""
    n0, n1, e0, e1 = spec.area
    rows, cols = math.ceil((n1 - n0) / cell), math.ceil((e1 - e0) / cell)
    nn, ee = np.meshgrid(n0 + (np.arange(rows) + 0.5) * cell, e0 + (np.arange(cols) + 0.5) * cell, indexing="ij")
    land = shapely.union_all(spec.island_polygons())
    dist = shapely.distance(land, shapely.points(nn.ravel(), ee.ravel())).reshape(rows, cols)
    free = dist >= clearance - cell / math.sqrt(2.0)
    idx = np.arange(rows * cols).reshape(rows, cols)
    src, dst = [], []
    for di, dj in ((0, 1), (1, 0), (1, 1), (1, -1)):
        a = free[max(0, -di) : rows - max(0, di), max(0, -dj) : cols - max(0, dj)]
        b = free[max(0, di) : rows + min(0, di) or None, max(0, dj) : cols + min(0, dj) or None]
        ia = idx[max(0, -di) : rows - max(0, di), max(0, -dj) : cols - max(0, dj)]
        ib = idx[max(0, di) : rows + min(0, di) or None, max(0, dj) : cols + min(0, dj) or None]
        ok = a & b
        src.append(ia[ok])
        dst.append(ib[ok])
    s, d = np.concatenate(src), np.concatenate(dst)
    graph = coo_matrix((np.ones(s.size), (s, d)), shape=(rows * cols, rows * cols))
    _, labels = connected_components(graph, directed=False)

    def cell_id(p: tuple[float, float]) -> int:
        return int(idx[int((p[0] - n0) // cell), int((p[1] - e0) // cell)])

    a, b = cell_id(spec.own_ship.start), cell_id(spec.own_ship.goal)
    return bool(free.ravel()[a] and labels[a] == labels[b])


# ----------------------------------------------------------------------------- registry / determinism
def test_registry_and_errors() -> None:
    assert set(GENERATORS) == {"static", "dynamic", "crossing", "imazu", "random"}
    with pytest.raises(ValueError, match=r"unknown generator 'nope'; known: \['crossing', 'dynamic'"):
        generate("nope", np.random.default_rng(0))
    with pytest.raises(ValueError, match=r"imazu: unknown option\(s\) \['cas'\]"):
        generate("imazu", np.random.default_rng(0), cas=3)
    with pytest.raises(ValueError, match=r"case: must be an int in 1\.\.22"):
        generate("imazu", np.random.default_rng(0), case=23)
    with pytest.raises(ValueError, match=r"rng: must be a numpy\.random\.Generator"):
        generate("crossing", 0)  # type: ignore[arg-type]


@pytest.mark.parametrize("name", sorted(GENERATORS))
def test_same_seed_same_scenario(name: str) -> None:
    a = generate(name, np.random.default_rng(123)).to_dict()
    b = generate(name, np.random.default_rng(123)).to_dict()
    assert a == b
    if name != "imazu":  # imazu uses the generator only to pick a case
        assert generate(name, np.random.default_rng(124)).to_dict() != a


# ----------------------------------------------------------------------------- stage 1 / 2
def test_static_scenarios_have_a_free_path() -> None:
    for seed in range(8):
        spec = generate("static", np.random.default_rng(seed))
        assert not spec.targets and len(spec.islands) >= 4
        d = math.dist(spec.own_ship.start, spec.own_ship.goal)
        assert 6000.0 <= d <= 8000.0
        land = shapely.union_all(spec.island_polygons())
        for p in (spec.own_ship.start, spec.own_ship.goal):
            assert shapely.distance(land, shapely.Point(p)) >= 300.0 - 1e-6
        assert _oracle_path_exists(spec, clearance=100.0), seed
        # Islands block the direct course (n_on_route = 2 by default)...
        assert land.intersects(shapely.LineString([spec.own_ship.start, spec.own_ship.goal]))
        # The own ship starts pointing at the goal.
        dn, de = np.subtract(spec.own_ship.goal, spec.own_ship.start)
        assert spec.own_ship.heading == pytest.approx(math.atan2(de, dn))


def test_static_without_route_islands_and_bad_options() -> None:
    spec = generate("static", np.random.default_rng(0), n_islands=0)
    assert spec.islands == []
    with pytest.raises(ValueError, match="n_on_route"):
        generate("static", np.random.default_rng(0), n_on_route=-1)
    with pytest.raises(ValueError, match="own_speed"):
        generate("static", np.random.default_rng(0), own_speed=0.0)


def test_water_connected_hand_cases() -> None:
    area = (0.0, 2000.0, 0.0, 2000.0)
    # A wall across the area at north 900–1100 with a gap east 950–1150 (200 m wide).
    wall = [
        Polygon([(900, 0), (1100, 0), (1100, 950), (900, 950)]),
        Polygon([(900, 1150), (1100, 1150), (1100, 2000), (900, 2000)]),
    ]
    a, b = (200.0, 1000.0), (1800.0, 1000.0)
    assert water_connected(wall, area, a, b, clearance=50.0)  # 100 m half-gap: passable
    assert not water_connected(wall, area, a, b, clearance=150.0)  # needs a 300 m gap
    closed = [Polygon([(900, 0), (1100, 0), (1100, 2000), (900, 2000)])]
    assert not water_connected(closed, area, a, b, clearance=0.0)
    assert water_connected([], area, a, b, clearance=500.0)


def _planned_track(ts, t: np.ndarray) -> np.ndarray:
    """Positions at times ``t`` on the planned track: straight, or the route at constant speed, then straight on."""
    if ts.behaviour != "waypoints":
        return np.array(ts.position) + t[:, None] * _vel(ts.course, ts.speed)
    pts = np.vstack([ts.position, ts.waypoints])
    legs = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    s_break = np.concatenate([[0.0], np.cumsum(legs)])
    s = ts.speed * t
    out = np.stack([np.interp(s, s_break, pts[:, i]) for i in (0, 1)], axis=-1)
    u = (pts[-1] - pts[-2]) / legs[-1]
    beyond = s > s_break[-1]
    out[beyond] = pts[-1] + (s[beyond] - s_break[-1])[:, None] * u
    return out


def test_dynamic_scenarios() -> None:
    kinds: dict[str, int] = {}
    for seed in range(12):
        spec = generate("dynamic", np.random.default_rng(seed))
        assert 2 <= len(spec.targets) <= 5
        assert _oracle_path_exists(spec, clearance=100.0)
        land = shapely.union_all(spec.island_polygons())
        box = shapely.box(spec.area[0], spec.area[2], spec.area[1], spec.area[3])
        # 1 s samples: the planned tracks move at most 6 m between samples, well inside the 100 m separation
        t = np.arange(0.0, spec.time_limit, 1.0)
        tracks = []
        for ts in spec.targets:
            kinds[ts.behaviour] = kinds.get(ts.behaviour, 0) + 1
            assert (ts.waypoints is not None) == (ts.behaviour == "waypoints")
            assert math.dist(ts.position, spec.own_ship.start) >= 1500.0
            pts = _planned_track(ts, t)
            tracks.append(pts)
            pts_in = shapely.points(pts)[shapely.contains(box, shapely.points(pts))]
            assert np.min(shapely.distance(land, pts_in)) >= 100.0 - 1e-6
            if ts.behaviour == "waypoints":
                wps = np.array(ts.waypoints)
                assert len(wps) == 2 and np.all((wps >= 100.0) & (wps <= 9900.0))
                legs = np.diff(np.vstack([ts.position, wps]), axis=0)
                turn = abs(math.remainder(math.atan2(legs[1, 1], legs[1, 0]) - math.atan2(legs[0, 1], legs[0, 0]),
                                          2 * math.pi))
                assert math.radians(30.0) - 1e-9 <= turn <= math.radians(90.0) + 1e-9
                assert math.atan2(legs[0, 1], legs[0, 0]) == pytest.approx(ts.course, abs=1e-9)
        for i in range(len(tracks)):
            for j in range(i):
                assert np.min(np.linalg.norm(tracks[i] - tracks[j], axis=1)) >= 100.0 - 1e-6, seed
    assert set(kinds) == {"constant", "waypoints", "give_way", "erratic"}  # the stage-2 mix (a quarter each)


def test_dynamic_behaviour_fractions() -> None:
    for seed in range(3):
        only = generate("dynamic", np.random.default_rng(seed), colregs_fraction=1.0, waypoint_fraction=0.0,
                        erratic_fraction=0.0)
        assert all(t.behaviour == "give_way" for t in only.targets)
        none = generate("dynamic", np.random.default_rng(seed), colregs_fraction=0.0, waypoint_fraction=0.0,
                        erratic_fraction=0.0)
        assert all(t.behaviour == "constant" for t in none.targets)
    counts = {"give_way": 0, "waypoints": 0, "erratic": 0, "constant": 0}
    for seed in range(40):
        for t in generate("dynamic", np.random.default_rng(seed), n_islands=0, colregs_fraction=0.5,
                          waypoint_fraction=0.3, erratic_fraction=0.0).targets:
            counts[t.behaviour] += 1
    n = sum(counts.values())
    assert counts["erratic"] == 0
    # binomial shares: 3.5 standard deviations at n ~ 140
    assert abs(counts["give_way"] / n - 0.5) < 3.5 * math.sqrt(0.25 / n)
    assert abs(counts["waypoints"] / n - 0.3) < 3.5 * math.sqrt(0.21 / n)
    with pytest.raises(ValueError, match="colregs_fraction"):
        generate("dynamic", np.random.default_rng(0), colregs_fraction=1.5)
    with pytest.raises(ValueError, match="must be <= 1"):
        generate("dynamic", np.random.default_rng(0), colregs_fraction=0.5, waypoint_fraction=0.4, erratic_fraction=0.2)
    with pytest.raises(ValueError, match=r"dynamic: unknown option\(s\) \['colregs_share'\]"):
        generate("dynamic", np.random.default_rng(0), colregs_share=0.5)


# ----------------------------------------------------------------------------- 5-ship crossing
def test_crossing_without_jitter_matches_hand_computed_file() -> None:
    # The file holds the paper's geometry: the "simultaneous" variant.
    spec = generate("crossing", np.random.default_rng(0), jitter=False, variant="simultaneous")
    path = resources.files("sb3_colregs.data").joinpath("scenarios").joinpath("crossing_5ship.yaml")
    hand = ScenarioSpec.load(path)
    assert [t.name for t in spec.targets] == [t.name for t in hand.targets]
    for a, b in zip(spec.targets, hand.targets):
        np.testing.assert_allclose(a.position, b.position, atol=1e-9)
        assert a.course == pytest.approx(b.course, abs=1e-12) and a.speed == pytest.approx(b.speed)
    assert spec.own_ship.start == hand.own_ship.start and spec.own_ship.goal == hand.own_ship.goal


EXPECTED_CROSSING = [
    Encounter.HEAD_ON,
    Encounter.CROSSING_GIVE_WAY,
    Encounter.CROSSING_STAND_ON,
    Encounter.OVERTAKING_GIVE_WAY,
]


@pytest.mark.parametrize("fourth", ["overtaking", "overtaken"])
def test_crossing_roles_and_cpas(fourth: str) -> None:
    """The paper's (simultaneous) variant: staggered CPA times 0.8–1.1 T_mid, ±40 s jitter."""
    fourth_role = Encounter.OVERTAKING_GIVE_WAY if fourth == "overtaking" else Encounter.OVERTAKEN_STAND_ON
    expected = [*EXPECTED_CROSSING[:3], fourth_role]
    for seed in range(40):
        spec = generate("crossing", np.random.default_rng(seed), fourth=fourth, variant="simultaneous")
        assert len(spec.targets) == 4
        assert _roles(spec) == [int(e) for e in expected], seed
        t_mid = 4000.0 / 5.0
        cpas = _target_cpas(spec)
        for (d, t), (lo, hi), dmax in zip(
            cpas,
            [(0.8, 0.8), (0.9, 0.9), (1.0, 1.0), (1.1, 1.1) if fourth == "overtaking" else (0.0, 0.4)],
            [60.0, 60.0, 60.0, 160.0],
        ):
            assert d <= dmax + 1e-6
            assert lo * t_mid - 40.0 - 1e-6 <= t <= hi * t_mid + 40.0 + 1e-6
        # Each CPA happens near mid-route (the own ship's along-track position at TCPA).
        assert all(2500.0 < 5.0 * t < 5500.0 for _, t in cpas[:3])


@pytest.mark.parametrize("fourth", ["overtaking", "overtaken"])
def test_ordered_crossing_roles_and_cpas(fourth: str) -> None:
    """The default (ordered) variant: same situations; port crosser first (passing astern), then head-on and
    starboard close together, the overtaken ship last (or the overtaking one first); see test_generators_crossing
    for the windows."""
    fourth_role = Encounter.OVERTAKING_GIVE_WAY if fourth == "overtaking" else Encounter.OVERTAKEN_STAND_ON
    expected = [*EXPECTED_CROSSING[:3], fourth_role]
    for seed in range(40):
        spec = generate("crossing", np.random.default_rng(seed), fourth=fourth)
        assert [t.name for t in spec.targets] == ["head_on", "starboard", "port",
                                                  "overtaken" if fourth == "overtaking" else "overtaking"]
        assert all(t.behaviour == "constant" for t in spec.targets)
        assert _roles(spec) == [int(e) for e in expected], seed
        (d_ho, t_ho), (d_sb, t_sb), (d_p, t_p), (d_4, t_4) = _target_cpas(spec)
        assert d_ho <= 60.0 + 1e-6 and d_sb <= 60.0 + 1e-6 and 250.0 - 1e-6 <= d_p <= 350.0 + 1e-6
        assert 150.0 - 1e-6 <= d_4 <= 210.0 + 1e-6
        assert 0.0 < t_p < t_ho < t_sb < spec.time_limit / 2
        if fourth == "overtaking":
            assert t_sb < t_4 < spec.time_limit / 2
        else:
            assert 0.0 < t_4 < t_ho
        # the port crosser passes astern of the own ship (relative position at its CPA points aft)
        ts = spec.targets[2]
        own = np.array(spec.own_ship.start) + t_p * _vel(0.0, 5.0)
        rel = np.array(ts.position) + t_p * _vel(ts.course, ts.speed) - own
        assert rel[0] < 0.0 and rel[1] < 0.0
    a = generate("crossing", np.random.default_rng(5), jitter=False)
    assert a.to_dict() == generate("crossing", np.random.default_rng(6), jitter=False).to_dict()
    with pytest.raises(ValueError, match="fourth"):
        generate("crossing", np.random.default_rng(0), fourth="abeam")


@pytest.mark.parametrize("variant", ["ordered", "simultaneous"])
def test_crossing_colregs_fraction_changes_behaviours_not_geometry(variant: str) -> None:
    for seed in range(6):
        specs = [generate("crossing", np.random.default_rng(seed), variant=variant, colregs_fraction=f)
                 for f in (0.0, 0.5, 1.0)]
        geometry = [[(t.name, t.north, t.east, t.course, t.speed) for t in s.targets] for s in specs]
        assert geometry[0] == geometry[1] == geometry[2]
        assert [t.behaviour for t in specs[0].targets] == ["constant"] * 4
        assert [t.behaviour for t in specs[2].targets] == ["give_way"] * 4
    with pytest.raises(ValueError, match="colregs_fraction"):
        generate("crossing", np.random.default_rng(0), colregs_fraction=-0.1)


def test_ordered_crossing_short_routes_and_other_speeds_still_generate() -> None:
    for kw in ({"route_length": 1500.0}, {"route_length": 9000.0}, {"own_speed": 2.0}, {"own_speed": 9.0}):
        spec = generate("crossing", np.random.default_rng(1), **kw)
        assert _roles(spec) == [int(e) for e in EXPECTED_CROSSING], kw


# ----------------------------------------------------------------------------- Imazu
@pytest.mark.parametrize("variant", ["table", "alternate"])
def test_imazu_all_cases(variant: str) -> None:
    table = __import__("json").loads(resources.files("sb3_colregs.data").joinpath("imazu.json").read_text())
    scale = 4000.0 / (6.0 * 1852.0)
    for entry in table["cases"]:
        spec = generate("imazu", np.random.default_rng(0), case=entry["case"], variant=variant)
        assert spec.name == f"imazu-{entry['case']}"
        assert spec.own_ship.start == (1000.0, 5000.0) and spec.own_ship.goal == (9000.0, 5000.0)
        assert spec.own_ship.heading == 0.0 and spec.own_ship.speed == 5.0
        rows = entry["targets"]
        if variant == "alternate" and entry.get("alternates_not_authoritative"):
            rows = entry["alternates_not_authoritative"][0]["targets"]
        assert len(spec.targets) == len(rows)
        for ts, row in zip(spec.targets, rows):
            # Hand scaling: 6 nm -> 4 km about the centre, speeds × 5 m/s / 12 kn.
            np.testing.assert_allclose(
                ts.position, (5000.0 + row["north_nm"] * 1852.0 * scale, 5000.0 + row["east_nm"] * 1852.0 * scale)
            )
            assert ts.speed == pytest.approx(row["speed_kn"] / 12.0 * 5.0)
        for d, t in _target_cpas(spec):
            # Collision course at the centre after 800 s; the table's 3-decimal nm positions leave < 1 m.
            assert d < 1.0 and t == pytest.approx(800.0, abs=1.0)
        assert _roles(spec) == [int(Encounter[_NAMES[r["derived_encounter_proposed_rules"]]]) for r in rows]


_NAMES = {
    "HEAD_ON": "HEAD_ON",
    "CR_GIVEWAY": "CROSSING_GIVE_WAY",
    "CR_STANDON": "CROSSING_STAND_ON",
    "OT_GIVEWAY": "OVERTAKING_GIVE_WAY",
    "OT_STANDON": "OVERTAKEN_STAND_ON",
}


def test_imazu_uncertain_cases_variants() -> None:
    rng = np.random.default_rng(0)

    def geom(case: int, variant: str) -> list[tuple]:
        s = generate("imazu", rng, case=case, variant=variant)
        return sorted((round(t.north, 6), round(t.east, 6), round(t.course, 9)) for t in s.targets)

    for dup, orig in ((8, 5), (12, 6), (22, 15)):
        assert geom(dup, "table") == geom(orig, "table")  # the transcription repeats these
        assert geom(dup, "alternate") != geom(orig, "alternate")
    assert len(generate("imazu", rng, case=12, variant="alternate").targets) == 3
    # Case 1 by hand: head-on target 4 km north of the centre, heading south at 5 m/s.
    t = generate("imazu", rng, case=1).targets[0]
    assert t.position == pytest.approx((9000.0, 5000.0)) and t.course == pytest.approx(-math.pi)
    cases = {generate("imazu", np.random.default_rng(s)).name for s in range(60)}
    assert len(cases) > 15  # case=None draws over the whole set


# ----------------------------------------------------------------------------- random encounters
def test_random_encounters_are_collision_courses() -> None:
    counts = set()
    for seed in range(40):
        spec = generate("random", np.random.default_rng(seed))
        n = len(spec.targets)
        counts.add(n)
        assert 1 <= n <= 5
        route_time = math.dist(spec.own_ship.start, spec.own_ship.goal) / spec.own_ship.speed
        for (d, t), ts in zip(_target_cpas(spec), spec.targets):
            assert d <= 100.0 + 1e-6
            assert 0.0 < t <= 0.8 * route_time + 1e-6
            assert math.dist(ts.position, spec.own_ship.start) >= 1000.0
        # Every target gets a COLREGs role at the start under the wide gate (collision courses).
        assert all(r != Encounter.NONE for r in _roles(spec))
    assert counts == {1, 2, 3, 4, 5}
    spec = generate("random", np.random.default_rng(1), n_targets=19)
    assert len(spec.targets) == 19


def test_random_encounters_colregs_fraction() -> None:
    for seed in range(6):
        base = generate("random", np.random.default_rng(seed))
        assert all(t.behaviour == "constant" for t in base.targets)  # default 0: today's non-cooperating targets
        mixed = generate("random", np.random.default_rng(seed), colregs_fraction=1.0)
        assert all(t.behaviour == "give_way" for t in mixed.targets)
        strip = [(t.name, t.north, t.east, t.course, t.speed) for t in base.targets]
        assert strip == [(t.name, t.north, t.east, t.course, t.speed) for t in mixed.targets]  # geometry drawn first
    with pytest.raises(ValueError, match="colregs_fraction"):
        generate("random", np.random.default_rng(0), colregs_fraction=2.0)
