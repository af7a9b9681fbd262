"""Seeded scenario generators: curriculum stages, the 5-ship crossing, the Imazu problems, random encounters.

Every generator takes an explicit ``numpy.random.Generator`` (same seed ⇒ same scenario, bit for bit)
and returns a :class:`~sb3_colregs.world.spec.ScenarioSpec` that is valid by construction (it
passes the spec validation, start and goal are in open water, and the stated geometric promises
hold; ``tests/test_generators.py`` checks them over many seeds). Use :func:`generate` with a name of
:data:`GENERATORS`:

- ``"static"`` — curriculum stage 1: random islands only; start and goal 6–8 km apart; a water path
  with clearance ``clearance`` exists (8-connected flood fill on a 50 m occupancy grid).
- ``"dynamic"`` — curriculum stage 2: ``"static"`` plus neutral vessels on straight tracks
  (behaviour ``"constant"``) whose tracks clear every island for the whole episode.
- ``"crossing"`` — the paper's 5-ship crossing (Chen et al. 2025, Sec. 4): own ship + 4 targets that
  each meet the own ship near mid-route, one per COLREGs situation, at staggered CPA times so the
  own ship meets them one after the other: head-on (Rule 14, t_CPA ≈ 0.8 T_mid), crossing from
  starboard (Rule 15 give-way, ≈ 0.9 T_mid), crossing from port (Rule 17 stand-on, T_mid), and an
  overtaking (Rule 13: a slow ship ahead, own ship give-way, ≈ 1.1 T_mid) or, with
  ``fourth="overtaken"``, a faster ship from astern (own ship stand-on; it catches up early, at
  ≈ 0.4 T_mid, because it must start inside the area behind the own ship). T_mid is the time the own
  ship needs to reach mid-route. The head-on and crossers are exact collision courses (DCPA 0 m)
  unless ``jitter``; the fourth ship shares the own ship's track line with the head-on ship, so it
  gets a 100 m lateral CPA offset (to the own ship's port side) or the two targets would collide
  with each other first. ``jitter=True`` (default) perturbs courses (±5° head-on and overtaking,
  ±20° crossing), t_CPA (±40 s) and DCPA (+U(0, 60) m, random side) within the same situations.
- ``"imazu"`` — the 22 Imazu (1987) problems from ``sb3_colregs/data/imazu.json`` (Sawada et al.
  2021, Table 4), see :func:`imazu`.
- ``"random"`` — open-water random encounters: 1–``max_targets`` targets on collision courses with
  the own ship's straight route (random relative course, speed, CPA time and DCPA).

The chart is in the default 10 km × 10 km area unless ``area`` is given. Own speed defaults to 5 m/s
(≈ 9.7 kn), half the Viknes 830's U_max (``docs/reference/vessels.md``).
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import shapely
from scipy import ndimage
from shapely.geometry import LineString, Polygon

from sb3_colregs.scenarios._common import (
    Area,
    bearing,
    check_area,
    check_positive,
    check_range,
    own_ship,
    target,
)
from sb3_colregs.scenarios.encounter_geometry import place_on_collision_course
from sb3_colregs.scenarios.imazu import imazu
from sb3_colregs.scenarios.islands import random_islands
from sb3_colregs.units import wrap_to_pi
from sb3_colregs.world.spec import DEFAULT_AREA, IslandSpec, ScenarioSpec, TargetSpec

#: Grid cell (m) of the path-existence check.
CONNECTIVITY_CELL: float = 50.0
_MAX_TRIES = 200
_ISLAND_ROUGHNESS = 0.35  # random_islands' default relative radius variation
_ISLAND_GAP = 200.0  # random_islands' default min_gap between islands (m)
#: Minimum distance (m) between the straight tracks of the crossing's targets: the head-on and the
#: overtaking ships share the own ship's track line and pass each other at about their 100 m offset.
CROSSING_TARGET_SEPARATION: float = 50.0


class GenerationError(RuntimeError):
    """A generator could not satisfy its constraints (e.g. too many targets for the area)."""


# ----------------------------------------------------------------------------- helpers
def _inside(points: np.ndarray, area: Area, margin: float) -> np.ndarray:
    p = np.atleast_2d(points)
    return (
        (p[:, 0] >= area[0] + margin)
        & (p[:, 0] <= area[1] - margin)
        & (p[:, 1] >= area[2] + margin)
        & (p[:, 1] <= area[3] - margin)
    )


def _random_route(
    rng: np.random.Generator, area: Area, distance: tuple[float, float], margin: float
) -> tuple[np.ndarray, np.ndarray]:
    """Start and goal inside ``area`` shrunk by ``margin``, separated by U(distance)."""
    lo = np.array([area[0] + margin, area[2] + margin])
    hi = np.array([area[1] - margin, area[3] - margin])
    for _ in range(_MAX_TRIES):
        start = rng.uniform(lo, hi)
        d = rng.uniform(*distance)
        phi = rng.uniform(-math.pi, math.pi)
        goal = start + d * np.array([math.cos(phi), math.sin(phi)])
        if np.all(goal >= lo) and np.all(goal <= hi):
            return start, goal
    raise GenerationError(f"area {area} cannot hold a route of length {distance} with margin {margin}")


def water_connected(
    islands: Sequence[Polygon],
    area: Area,
    start: Sequence[float],
    goal: Sequence[float],
    clearance: float,
    cell: float = CONNECTIVITY_CELL,
) -> bool:
    """Whether an 8-connected water path from ``start`` to ``goal`` keeps ``clearance`` from land.

    A cell of size ``cell`` counts as land when land lies within cell/√2 of its centre (so every
    cell that touches land is a land cell); a cell is free when its centre is at least ``clearance``
    from every land-cell centre (Euclidean distance transform). Every land point lies within cell/√2
    of a land-cell centre, so free centres are at least ``clearance − cell/√2`` from land and the
    polyline through adjacent free centres at least ``clearance − √2·cell`` (29 m for the defaults,
    several hull half-lengths of the Viknes 830).

    :return: True when start and goal cells are free and in the same connected component.
    """
    rows = max(1, math.ceil((area[1] - area[0]) / cell))
    cols = max(1, math.ceil((area[3] - area[2]) / cell))
    cn = area[0] + (np.arange(rows) + 0.5) * cell
    ce = area[2] + (np.arange(cols) + 0.5) * cell
    nn, ee = np.meshgrid(cn, ce, indexing="ij")
    land = np.zeros((rows, cols), dtype=bool)
    if len(islands):
        # quad_segs=4 arcs are chords of 22.5°: divide by cos(11.25°) so the polygon covers the true disc.
        grown = shapely.union_all(list(islands)).buffer(cell / math.sqrt(2.0) / math.cos(math.pi / 16), quad_segs=4)
        land = shapely.contains_xy(grown, nn, ee)
    free = ~land
    if land.any():
        free &= ndimage.distance_transform_edt(free) * cell >= clearance
    labels, _ = ndimage.label(free, structure=np.ones((3, 3), dtype=int))

    def cell_of(p: Sequence[float]) -> tuple[int, int]:
        i = min(rows - 1, max(0, int((p[0] - area[0]) // cell)))
        j = min(cols - 1, max(0, int((p[1] - area[2]) // cell)))
        return i, j

    a, b = labels[cell_of(start)], labels[cell_of(goal)]
    return bool(a != 0 and a == b)


def min_track_separation(
    pos: np.ndarray,
    course: np.ndarray,
    speed: np.ndarray,
    new_pos: np.ndarray,
    new_course: float,
    new_speed: float,
    horizon: float,
) -> float:
    """Smallest distance over [0, horizon] between a new straight track and existing ones (closed form).

    :return: the minimum range in m (``inf`` when there are no existing tracks).
    """
    if len(pos) == 0:
        return math.inf
    v = np.stack([speed * np.cos(course), speed * np.sin(course)], axis=-1)
    p = np.asarray(new_pos)[None, :] - pos
    dv = new_speed * np.array([math.cos(new_course), math.sin(new_course)])[None, :] - v
    v2 = np.sum(dv * dv, axis=-1)
    t = np.clip(-np.sum(p * dv, axis=-1) / np.where(v2 > 0.0, v2, 1.0), 0.0, horizon)
    return float(np.min(np.linalg.norm(p + dv * t[:, None], axis=-1)))


def _too_close(
    targets: Sequence[TargetSpec], pos: np.ndarray, course: float, speed: float, horizon: float, distance: float
) -> bool:
    """Whether a new straight track comes within ``distance`` of an existing target's track."""
    if not targets:
        return False
    return (
        min_track_separation(
            np.array([t.position for t in targets]),
            np.array([t.course for t in targets]),
            np.array([t.speed for t in targets]),
            pos,
            course,
            speed,
            horizon,
        )
        < distance
    )


def _islands_to_specs(polys: Sequence[Polygon]) -> list[IslandSpec]:
    return [IslandSpec(vertices=[(float(n), float(e)) for n, e in np.asarray(p.exterior.coords)[:-1]]) for p in polys]


# ----------------------------------------------------------------------------- stage 1 / 2
def _islands_and_route(
    rng: np.random.Generator,
    area: Area,
    n_islands: int | None,
    radius_range: tuple[float, float],
    route_length: tuple[float, float],
    clearance: float,
    n_on_route: int,
) -> tuple[np.ndarray, np.ndarray, list[Polygon]]:
    for _ in range(_MAX_TRIES):
        start, goal = _random_route(rng, area, route_length, margin=300.0)
        k = int(rng.integers(4, 9)) if n_islands is None else n_islands
        keep = max(300.0, 2.0 * clearance)
        discs: list[tuple[tuple[float, float], float]] = [(tuple(start), keep), (tuple(goal), keep)]
        polys: list[Polygon] = []
        # Islands across the straight route (so that the planner has something to do): each drawn in
        # a box around a point 30–70 % along the route and kept only if it cuts the straight line.
        line = LineString([start, goal])
        half = radius_range[1] * (1.0 + _ISLAND_ROUGHNESS) + 50.0
        for _ in range(min(n_on_route, k)):
            for _ in range(50):
                c = start + rng.uniform(0.3, 0.7) * (goal - start)
                box = (c[0] - half, c[0] + half, c[1] - half, c[1] + half)
                try:
                    got = random_islands(rng, box, 1, radius_range=radius_range, keep_clear=discs, max_tries=20)
                except ValueError:  # no room next to the islands already there
                    continue
                if got[0].intersects(line):
                    polys += got
                    discs.append(_bounding_disc(got[0], _ISLAND_GAP))
                    break
        polys += random_islands(rng, area, k - len(polys), radius_range=radius_range, keep_clear=discs)
        if water_connected(polys, area, start, goal, clearance):
            return start, goal, polys
    raise GenerationError("could not generate islands with a free path; lower n_islands or radius_range")


def _bounding_disc(poly: Polygon, gap: float) -> tuple[tuple[float, float], float]:
    """A disc covering ``poly`` plus ``gap`` (keep-clear disc for later islands)."""
    c = np.asarray(poly.centroid.coords[0])
    r = float(np.max(np.linalg.norm(np.asarray(poly.exterior.coords) - c, axis=1)))
    return (float(c[0]), float(c[1])), r + gap


def static(
    rng: np.random.Generator,
    area: Sequence[float] = DEFAULT_AREA,
    n_islands: int | None = None,
    radius_range: tuple[float, float] = (200.0, 700.0),
    route_length: tuple[float, float] = (6000.0, 8000.0),
    own_speed: float = 5.0,
    clearance: float = 100.0,
    vessel_class: str = "viknes830",
    n_on_route: int = 2,
) -> ScenarioSpec:
    """Curriculum stage 1: islands only.

    :param rng: random generator.
    :param area: (north_min, north_max, east_min, east_max) in m.
    :param n_islands: number of islands; None draws 4–8.
    :param radius_range: island radius range in m (``random_islands``).
    :param route_length: start–goal distance range in m (paper: 6–8 km).
    :param own_speed: initial own speed in m/s.
    :param clearance: minimum water clearance (m) of the guaranteed start–goal path, see
        :func:`water_connected`; start and goal are at least max(300 m, 2 × clearance) from land
        (``keep_clear`` of ``random_islands``).
    :param vessel_class: own ship class.
    :param n_on_route: how many of the islands are placed across the straight start–goal line
        (30–70 % along it, each redrawn up to 50 times until it cuts the line, left out after
        that), so that the direct course is blocked.
    :return: the scenario; ``time_limit`` = 2 × straight-line time + 300 s.
    """
    area = check_area(area)
    own_speed = check_positive("own_speed", own_speed)
    radius_range = check_range("radius_range", radius_range, lo=1.0)
    route_length = check_range("route_length", route_length, lo=1.0)
    if n_islands is not None and (not isinstance(n_islands, (int, np.integer)) or n_islands < 0):
        raise ValueError(f"n_islands: must be an int >= 0 or None, got {n_islands!r}")
    if not isinstance(n_on_route, (int, np.integer)) or n_on_route < 0:
        raise ValueError(f"n_on_route: must be an int >= 0, got {n_on_route!r}")
    start, goal, polys = _islands_and_route(rng, area, n_islands, radius_range, route_length, clearance, n_on_route)
    dist = float(np.linalg.norm(goal - start))
    return ScenarioSpec(
        name="static",
        own_ship=own_ship(start, goal, own_speed, vessel_class),
        area=area,
        islands=_islands_to_specs(polys),
        time_limit=2.0 * dist / own_speed + 300.0,
    )


def dynamic(
    rng: np.random.Generator,
    area: Sequence[float] = DEFAULT_AREA,
    n_targets: int | None = None,
    n_islands: int | None = None,
    radius_range: tuple[float, float] = (200.0, 700.0),
    route_length: tuple[float, float] = (6000.0, 8000.0),
    own_speed: float = 5.0,
    target_speed: tuple[float, float] = (1.5, 6.0),
    clearance: float = 100.0,
    min_start_range: float = 1500.0,
    min_separation: float = 100.0,
    vessel_class: str = "viknes830",
    target_class: str = "viknes830",
    n_on_route: int = 2,
) -> ScenarioSpec:
    """Curriculum stage 2: ``static`` plus neutral vessels on straight tracks.

    Targets start at least ``min_start_range`` from the own ship; their straight tracks stay at least
    ``min_separation`` from each other over the whole ``time_limit`` and (up to where they leave the
    area) at least ``clearance`` from every island. They are not aimed at the own ship (that is
    ``"random"``).

    :param n_targets: number of targets; None draws 2–5.
    :param target_speed: target speed range in m/s.
    :param min_start_range: minimum initial range to the own ship in m.
    :param min_separation: minimum distance between target tracks in m.
    :param target_class: target vessel class.
    :return: the scenario (other parameters as :func:`static`).
    """
    if n_targets is not None and (not isinstance(n_targets, (int, np.integer)) or n_targets < 0):
        raise ValueError(f"n_targets: must be an int >= 0 or None, got {n_targets!r}")
    target_speed = check_range("target_speed", target_speed)
    spec = static(rng, area, n_islands, radius_range, route_length, own_speed, clearance, vessel_class, n_on_route)
    area = spec.area
    n = int(rng.integers(2, 6)) if n_targets is None else int(n_targets)
    land = shapely.union_all(spec.island_polygons()) if spec.islands else None
    box = shapely.box(area[0], area[2], area[1], area[3])
    start = np.array(spec.own_ship.start)
    horizon = float(spec.time_limit)  # type: ignore[arg-type]
    targets: list[TargetSpec] = []
    for k in range(n):
        for _ in range(_MAX_TRIES * 5):
            pos = rng.uniform([area[0] + 100.0, area[2] + 100.0], [area[1] - 100.0, area[3] - 100.0])
            course = rng.uniform(-math.pi, math.pi)
            speed = rng.uniform(*target_speed)
            if np.linalg.norm(pos - start) < min_start_range or _too_close(
                targets, pos, course, speed, horizon, min_separation
            ):
                continue
            end = pos + speed * horizon * np.array([math.cos(course), math.sin(course)])
            track = LineString([pos, end]).intersection(box)
            if land is not None and (track.is_empty or track.distance(land) < clearance):
                continue
            targets.append(target(f"ts{k + 1}", pos, course, speed, target_class))
            break
        else:
            raise GenerationError(f"could not place target {k + 1} of {n} clear of land and other vessels")
    return ScenarioSpec(
        name="dynamic",
        own_ship=spec.own_ship,
        area=spec.area,
        islands=spec.islands,
        targets=targets,
        time_limit=spec.time_limit,
    )


# ----------------------------------------------------------------------------- 5-ship crossing
def crossing(
    rng: np.random.Generator,
    own_speed: float = 5.0,
    route_length: float = 8000.0,
    jitter: bool = True,
    fourth: str = "overtaking",
    target_class: str = "viknes830",
    vessel_class: str = "viknes830",
) -> ScenarioSpec:
    """The 5-ship crossing: own ship northbound on the area's centre line + 4 targets (module docstring).

    Targets, in the order of their CPA: ``head_on`` (course 180°, own speed), ``starboard`` (from the
    east, course 270°, 0.9 × own speed), ``port`` (from the west, course 090°, 0.9 × own speed),
    ``overtaken`` (course 000° at 0.4 × own speed; ``fourth="overtaking"``) or ``overtaking``
    (course 000° at 1.5 × own speed from astern; ``fourth="overtaken"``).

    :param own_speed: own speed in m/s (and the scale of the target speeds).
    :param route_length: start–goal distance (m), centred in the 10 km area.
    :param jitter: randomise courses, CPA times and distances within the same situations.
    :param fourth: ``"overtaking"`` (own ship overtakes) or ``"overtaken"`` (own ship is overtaken).
    :return: the scenario; ``time_limit`` = 2 × route time.
    """
    own_speed = check_positive("own_speed", own_speed)
    route_length = check_positive("route_length", route_length)
    if route_length > 9000.0:
        raise ValueError(f"route_length: must be <= 9000 m to fit the 10 km area, got {route_length:g}")
    if fourth not in ("overtaking", "overtaken"):
        raise ValueError(f"fourth: must be 'overtaking' or 'overtaken', got {fourth!r}")
    area = DEFAULT_AREA
    start = np.array([5000.0 - route_length / 2, 5000.0])
    goal = np.array([5000.0 + route_length / 2, 5000.0])
    t_mid = route_length / 2 / own_speed
    fourth_speed = 0.4 * own_speed if fourth == "overtaking" else 1.5 * own_speed
    fourth_name = "overtaken" if fourth == "overtaking" else "overtaking"
    # name, course (deg), speed, t_cpa / t_mid, d_cpa, side, course jitter (deg)
    plan = [
        ("head_on", 180.0, own_speed, 0.8, 0.0, 1, 5.0),
        ("starboard", 270.0, 0.9 * own_speed, 0.9, 0.0, 1, 20.0),
        ("port", 90.0, 0.9 * own_speed, 1.0, 0.0, 1, 20.0),
        (fourth_name, 0.0, fourth_speed, 1.1 if fourth == "overtaking" else 0.4, 100.0, -1, 5.0),
    ]
    # A faster ship from astern must start inside the area: cap its CPA time by the room behind.
    t_overtaken_max = (start[0] - area[0] - 150.0) / (fourth_speed - own_speed) if fourth == "overtaken" else math.inf
    horizon = 2.0 * route_length / own_speed
    for _ in range(_MAX_TRIES):
        targets: list[TargetSpec] = []
        for name, course_deg, speed, frac, d_base, side0, dc in plan:
            course, t_cpa, d_cpa, side = math.radians(course_deg), frac * t_mid, d_base, side0
            if jitter:
                course += math.radians(rng.uniform(-dc, dc))
                t_cpa += rng.uniform(-40.0, 40.0)
                if d_base == 0.0:  # exact collision course: either side is the same situation
                    side = int(rng.choice([-1, 1]))
                d_cpa += rng.uniform(0.0, 60.0)
            if name == "overtaking":
                t_cpa = min(t_cpa, t_overtaken_max)
            pos = place_on_collision_course(start, 0.0, own_speed, course, speed, t_cpa, d_cpa, side)
            if _too_close(targets, pos, course, speed, horizon, CROSSING_TARGET_SEPARATION):
                break
            targets.append(target(name, pos, float(wrap_to_pi(course)), speed, target_class))
        if len(targets) == len(plan):
            break
    else:
        raise GenerationError("could not draw a crossing whose targets keep clear of each other")
    return ScenarioSpec(
        name="crossing",
        own_ship=own_ship(start, goal, own_speed, vessel_class),
        area=area,
        targets=targets,
        time_limit=horizon,
    )


# ----------------------------------------------------------------------------- random encounters
def random_encounter(
    rng: np.random.Generator,
    n_targets: int | None = None,
    max_targets: int = 5,
    area: Sequence[float] = DEFAULT_AREA,
    route_length: tuple[float, float] = (6000.0, 8000.0),
    own_speed: float = 5.0,
    target_speed: tuple[float, float] = (1.0, 8.0),
    d_cpa_max: float = 100.0,
    min_start_range: float = 1000.0,
    min_separation: float = 100.0,
    target_class: str = "viknes830",
    vessel_class: str = "viknes830",
) -> ScenarioSpec:
    """Open-water random encounters: every target is on a (near-)collision course with the own ship.

    Per target: relative course U(−π, π), speed U(target_speed), CPA time uniform over the first 80 %
    of the own ship's route time (from 150 s), DCPA U(0, d_cpa_max) on a random side; positions are
    back-propagated with :func:`~sb3_colregs.scenarios.encounter_geometry.place_on_collision_course` and
    redrawn until the target starts inside the area (100 m margin) at least ``min_start_range`` from
    the own ship, its relative speed is at least 0.5 m/s, and its straight track stays at least
    ``min_separation`` from every other target's over the time limit (targets do not collide with
    each other; only the own ship is on collision courses).

    :param n_targets: number of targets; None draws 1–``max_targets``.
    :param max_targets: upper bound for the random count.
    :param d_cpa_max: largest DCPA in m.
    :param min_start_range: minimum initial range to the own ship in m.
    :param min_separation: minimum distance between target tracks in m.
    :return: the scenario; ``time_limit`` = 2 × route time.
    """
    area = check_area(area)
    own_speed = check_positive("own_speed", own_speed)
    target_speed = check_range("target_speed", target_speed)
    if not isinstance(max_targets, (int, np.integer)) or max_targets < 1:
        raise ValueError(f"max_targets: must be an int >= 1, got {max_targets!r}")
    if n_targets is not None and (not isinstance(n_targets, (int, np.integer)) or n_targets < 1):
        raise ValueError(f"n_targets: must be an int >= 1 or None, got {n_targets!r}")
    n = int(rng.integers(1, max_targets + 1)) if n_targets is None else int(n_targets)
    start, goal = _random_route(rng, area, check_range("route_length", route_length, lo=1.0), margin=300.0)
    heading = bearing(start, goal)
    route_time = float(np.linalg.norm(goal - start)) / own_speed
    h = np.array([math.cos(heading), math.sin(heading)])
    targets: list[TargetSpec] = []
    for k in range(n):
        for _ in range(_MAX_TRIES * 10):
            course = float(wrap_to_pi(heading + rng.uniform(-math.pi, math.pi)))
            speed = rng.uniform(*target_speed)
            t_cpa = rng.uniform(min(150.0, 0.8 * route_time), 0.8 * route_time)
            d_cpa = rng.uniform(0.0, d_cpa_max)
            side = int(rng.choice([-1, 1]))
            v_rel = speed * np.array([math.cos(course), math.sin(course)]) - own_speed * h
            if np.linalg.norm(v_rel) < 0.5:
                continue
            pos = place_on_collision_course(start, heading, own_speed, course, speed, t_cpa, d_cpa, side)
            if (
                not _inside(pos, area, 100.0)[0]
                or np.linalg.norm(pos - start) < min_start_range
                or _too_close(targets, pos, course, speed, 2.0 * route_time, min_separation)
            ):
                continue
            targets.append(target(f"ts{k + 1}", pos, course, speed, target_class))
            break
        else:
            raise GenerationError(f"could not place target {k + 1} of {n}; relax min_start_range/min_separation")
    return ScenarioSpec(
        name="random",
        own_ship=own_ship(start, goal, own_speed, vessel_class),
        area=area,
        targets=targets,
        time_limit=2.0 * route_time,
    )


# ----------------------------------------------------------------------------- registry
#: Generator registry: name -> callable(rng, **kwargs) -> ScenarioSpec.
GENERATORS: dict[str, Callable[..., ScenarioSpec]] = {
    "static": static,
    "dynamic": dynamic,
    "crossing": crossing,
    "imazu": imazu,
    "random": random_encounter,
}


def generate(name: str, rng: np.random.Generator, **kwargs: Any) -> ScenarioSpec:
    """Generate a scenario by registry name.

    :param name: a key of :data:`GENERATORS`.
    :param rng: the random generator (the only source of randomness).
    :param kwargs: generator-specific options (see each generator).
    :return: a validated :class:`ScenarioSpec`.
    :raises ValueError: for an unknown name or keyword (listing the allowed ones).
    """
    if name not in GENERATORS:
        raise ValueError(f"scenario: unknown generator {name!r}; known: {sorted(GENERATORS)}")
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng: must be a numpy.random.Generator, got {type(rng).__name__}")
    fn = GENERATORS[name]
    allowed = [p for p in inspect.signature(fn).parameters if p != "rng"]
    unknown = sorted(set(kwargs) - set(allowed))
    if unknown:
        raise ValueError(f"{name}: unknown option(s) {unknown}; allowed: {allowed}")
    return fn(rng, **kwargs)


__all__ = [
    "GENERATORS",
    "GenerationError",
    "crossing",
    "dynamic",
    "generate",
    "random_encounter",
    "static",
    "water_connected",
]
