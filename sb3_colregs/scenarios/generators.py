"""Seeded scenario generators: curriculum stages, the 5-ship crossing, the Imazu problems, random encounters.

Every generator takes an explicit ``numpy.random.Generator`` (same seed ⇒ same scenario, bit for bit)
and returns a :class:`~sb3_colregs.world.spec.ScenarioSpec` that is valid by construction (it
passes the spec validation, start and goal are in open water, and the stated geometric promises
hold; ``tests/test_generators.py`` checks them over many seeds). Use :func:`generate` with a name of
:data:`GENERATORS`:

- ``"static"`` — curriculum stage 1: random islands only; start and goal 6–8 km apart; a water path
  with clearance ``clearance`` exists (8-connected flood fill on a 50 m occupancy grid).
- ``"dynamic"`` — curriculum stage 2: ``"static"`` plus traffic with a mix of behaviours (by default a
  quarter each of ``constant``, ``waypoints``, ``give_way`` and ``erratic``; options ``colregs_fraction``,
  ``waypoint_fraction``, ``erratic_fraction``) whose planned tracks clear every island and each other for
  the whole episode.
- ``"crossing"`` — the 5-ship crossing (Chen et al. 2025, Sec. 4): own ship + 4 targets, one per COLREGs
  situation: head-on (Rule 14), crossing from starboard (Rule 15 give-way), crossing from port (Rule 17
  stand-on), and an overtaking (Rule 13: a slow ship ahead, own ship give-way) or, with
  ``fourth="overtaken"``, a faster ship from astern (own ship stand-on). ``variant="ordered"`` (default)
  schedules the encounters so that every scenario has a compliant order of manoeuvres: the stand-on
  encounters are past and clear before the give-way roles have all latched, and a window of at least
  :data:`CROSSING_MIN_WINDOW` remains for one starboard turn before the first give-way deadline (the
  condition and its derivation from the latch and stage ranges: :func:`crossing`).
  ``variant="simultaneous"`` is the paper's geometry (CPA times 0.8–1.1 T_mid, ±40 s jitter; about a
  third of its jittered scenarios have no compliant order). ``colregs_fraction`` (default 0) makes
  targets ``give_way``.
- ``"imazu"`` — the 22 Imazu (1987) problems from ``sb3_colregs/data/imazu.json`` (Sawada et al.
  2021, Table 4), see :func:`imazu`.
- ``"random"`` — open-water random encounters: 1–``max_targets`` targets on collision courses with
  the own ship's straight route (random relative course, speed, CPA time and DCPA); ``colregs_fraction``
  (default 0) makes targets ``give_way``.

Behaviour fractions are probabilities per target (independent draws from the same Generator, made after
the geometry of ``crossing`` and ``random``, which they therefore do not change; a fraction of 0 draws
nothing, so such scenarios are draw for draw the ones made before the option existed).

The chart is in the default 10 km × 10 km area unless ``area`` is given. Own speed defaults to 5 m/s
(≈ 9.7 kn), half the Viknes 830's U_max (``docs/reference/vessels.md``).
"""

from __future__ import annotations

import dataclasses
import inspect
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import shapely
from scipy import ndimage
from shapely.geometry import LineString, Polygon

from sb3_colregs.colregs import ColregsConfig
from sb3_colregs.scenarios._common import (
    Area,
    bearing,
    check_area,
    check_fraction,
    check_positive,
    check_range,
    draw_behaviours,
    own_ship,
    target,
)
from sb3_colregs.scenarios.encounter_geometry import place_on_collision_course
from sb3_colregs.scenarios.imazu import imazu
from sb3_colregs.scenarios.islands import random_islands
from sb3_colregs.units import wrap_to_pi
from sb3_colregs.world.spec import DEFAULT_AREA, IslandSpec, ScenarioSpec, TargetSpec
from sb3_colregs.world.vessel import get_vessel_class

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


def _segment_min(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Smallest |p| on the straight segments from a[k] to b[k] (relative positions moving linearly in time)."""
    d = b - a
    d2 = np.sum(d * d, axis=-1)
    s = np.clip(-np.sum(a * d, axis=-1) / np.where(d2 > 0.0, d2, 1.0), 0.0, 1.0)
    return np.linalg.norm(a + s[:, None] * d, axis=-1)


def _track_distance(a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]) -> float:
    """Exact minimum distance between two planned tracks, each ``(times, points)`` piecewise linear in time.

    Both tracks are sampled at the union of their break times; between two break times the relative
    position moves on a straight segment, whose minimum is closed form.
    """
    t = np.union1d(a[0], b[0])
    t = t[t <= min(a[0][-1], b[0][-1])]
    pa = np.stack([np.interp(t, a[0], a[1][:, i]) for i in (0, 1)], axis=-1)
    pb = np.stack([np.interp(t, b[0], b[1][:, i]) for i in (0, 1)], axis=-1)
    rel = pb - pa
    if len(t) == 1:
        return float(np.linalg.norm(rel[0]))
    return float(_segment_min(rel[:-1], rel[1:]).min())


def _straight_track(pos: np.ndarray, course: float, speed: float, horizon: float) -> tuple[np.ndarray, np.ndarray]:
    end = pos + speed * horizon * np.array([math.cos(course), math.sin(course)])
    return np.array([0.0, horizon]), np.array([pos, end])


def _route_track(
    pos: np.ndarray, waypoints: np.ndarray, speed: float, horizon: float
) -> tuple[np.ndarray, np.ndarray]:
    """The planned track of a waypoint follower: the polyline at constant speed, then the last leg's course."""
    pts = np.vstack([pos[None, :], waypoints])
    legs = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    times = np.concatenate([[0.0], np.cumsum(legs) / speed])
    last = pts[-1] - pts[-2]
    end = pts[-1] + last / np.linalg.norm(last) * speed * max(horizon - times[-1], 0.0)
    return np.concatenate([times, [max(horizon, times[-1])]]), np.vstack([pts, end[None, :]])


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
    colregs_fraction: float = 0.25,
    waypoint_fraction: float = 0.25,
    erratic_fraction: float = 0.25,
) -> ScenarioSpec:
    """Curriculum stage 2: ``static`` plus traffic with a mix of behaviours.

    Each target is independently ``give_way`` (COLREGs-following, towards the own ship) with probability
    ``colregs_fraction``, ``waypoints`` with probability ``waypoint_fraction``, ``erratic`` with probability
    ``erratic_fraction``, else ``constant`` (defaults: a quarter each, the four behaviours of the
    curriculum's stage 2). With all three fractions 0 every target is ``constant`` and the scenario is,
    seed for seed, the one drawn before the behaviour mix existed (no behaviour draw is made).

    Targets start at least ``min_start_range`` from the own ship and are not aimed at it (that is
    ``"random"``). Their *planned* tracks over the whole ``time_limit`` stay at least ``min_separation``
    from each other and (up to where they leave the area) at least ``clearance`` from every island: the
    straight track of a ``constant``, ``give_way`` or ``erratic`` target (for the last two the track they
    follow when not reacting), the route of a ``waypoints`` target (start → 2 waypoints → on along the
    last leg; legs of 15–35 % of the distance run in ``time_limit``, a turn of 30°–90° to either side
    between them, waypoints at least 100 m inside the area). The reactions are not planned: a give-way
    target's avoiding turns and an erratic target's random course changes (``traffic.py``) can leave
    those tracks.

    :param n_targets: number of targets; None draws 2–5.
    :param target_speed: target speed range in m/s.
    :param min_start_range: minimum initial range to the own ship in m.
    :param min_separation: minimum distance between planned target tracks in m.
    :param target_class: target vessel class.
    :param colregs_fraction: probability that a target has behaviour ``give_way``.
    :param waypoint_fraction: probability that a target has behaviour ``waypoints``.
    :param erratic_fraction: probability that a target has behaviour ``erratic``. The three fractions
        must sum to at most 1; the rest is ``constant``.
    :return: the scenario (other parameters as :func:`static`).
    """
    if n_targets is not None and (not isinstance(n_targets, (int, np.integer)) or n_targets < 0):
        raise ValueError(f"n_targets: must be an int >= 0 or None, got {n_targets!r}")
    target_speed = check_range("target_speed", target_speed)
    shares = {
        "give_way": check_fraction("colregs_fraction", colregs_fraction),
        "waypoints": check_fraction("waypoint_fraction", waypoint_fraction),
        "erratic": check_fraction("erratic_fraction", erratic_fraction),
    }
    if sum(shares.values()) > 1.0 + 1e-12:
        raise ValueError(f"colregs_fraction + waypoint_fraction + erratic_fraction: must be <= 1, got "
                         f"{sum(shares.values()):g}")
    spec = static(rng, area, n_islands, radius_range, route_length, own_speed, clearance, vessel_class, n_on_route)
    area = spec.area
    n = int(rng.integers(2, 6)) if n_targets is None else int(n_targets)
    kinds = draw_behaviours(rng, n, shares)
    land = shapely.union_all(spec.island_polygons()) if spec.islands else None
    box = shapely.box(area[0], area[2], area[1], area[3])
    start = np.array(spec.own_ship.start)
    horizon = float(spec.time_limit)  # type: ignore[arg-type]
    targets: list[TargetSpec] = []
    tracks: list[tuple[np.ndarray, np.ndarray]] = []  # planned tracks of the targets placed so far
    straight: list[TargetSpec] = []  # the targets among them on straight tracks
    for k, kind in enumerate(kinds):
        for _ in range(_MAX_TRIES * 5):
            pos = rng.uniform([area[0] + 100.0, area[2] + 100.0], [area[1] - 100.0, area[3] - 100.0])
            course = rng.uniform(-math.pi, math.pi)
            speed = rng.uniform(*target_speed)
            if np.linalg.norm(pos - start) < min_start_range:
                continue
            wps = None
            if kind == "waypoints":
                wps = _draw_waypoints(rng, pos, course, speed, horizon, area)
                if wps is None:
                    continue
                track = _route_track(pos, wps, speed, horizon)
                if any(_track_distance(track, other) < min_separation for other in tracks):
                    continue
                line = LineString(track[1])
            else:
                # Straight against straight: the closed form the constant-only generator always used (same
                # accept/reject decisions, hence the same scenarios when every target is constant).
                if _too_close(straight, pos, course, speed, horizon, min_separation):
                    continue
                track = _straight_track(pos, course, speed, horizon)
                if any(_track_distance(track, other) < min_separation for other, t in zip(tracks, targets)
                       if t.behaviour == "waypoints"):
                    continue
                line = LineString(track[1])
            if land is not None:
                clipped = line.intersection(box)
                if clipped.is_empty or clipped.distance(land) < clearance:
                    continue
            ts = target(f"ts{k + 1}", pos, course, speed, target_class, behaviour=kind, waypoints=wps)
            targets.append(ts)
            tracks.append(track)
            if wps is None:
                straight.append(ts)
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


def _draw_waypoints(
    rng: np.random.Generator, pos: np.ndarray, course: float, speed: float, horizon: float, area: Area
) -> np.ndarray | None:
    """Two waypoints: a leg along ``course``, a turn of 30°–90° to either side, a second leg (None: outside)."""
    run = speed * horizon
    l1, l2 = rng.uniform(0.15, 0.35, 2) * run
    turn = rng.choice([-1.0, 1.0]) * rng.uniform(math.radians(30.0), math.radians(90.0))
    w1 = pos + l1 * np.array([math.cos(course), math.sin(course)])
    w2 = w1 + l2 * np.array([math.cos(course + turn), math.sin(course + turn)])
    wps = np.array([w1, w2])
    return wps if bool(np.all(_inside(wps, area, 100.0))) else None


# ----------------------------------------------------------------------------- 5-ship crossing
#: Shortest give-way window (s) of the ordered crossing (see :func:`crossing`): time for the own ship to start
#: its turn after the last give-way role has latched and before the first deadline.
CROSSING_MIN_WINDOW: float = 60.0
#: Nominal gap (s) of the ordered crossing between the stand-on encounters' past-and-clear and the opening of
#: the give-way window (the latch of the head-on role); the per-target jitter eats at most a third of it.
CROSSING_GAP: float = 60.0
_CROSSING_T_JITTER = 40.0  # common shift of all CPA times of a jittered crossing (s)
_CROSSING_SLOT_JITTER = 20.0  # shift of each other target's CPA time against its slot (s)
_CROSSING_START_MARGIN = 30.0  # the port crosser latches at least this long after the start, where the area allows
_CROSSING_EDGE = 150.0  # targets start at least this far inside the area (m)
CROSSING_VARIANTS: tuple[str, ...] = ("ordered", "simultaneous")


def encounter_timing(
    rel_speed: float, t_cpa: float, d_cpa: float, config: ColregsConfig, r_exit: float
) -> tuple[float, float, float]:
    """Straight-line timing of one encounter: when its role latches, its stage-3 deadline, when it is past and clear.

    With both ships on straight tracks the range is √(d² + w²(t − t_cpa)²) (w the relative speed, d the DCPA),
    so it falls below a range R at t_cpa − √(R² − d²)/w. The role latches when the range falls below
    ``r_colregs`` (the DCPA, constant, must be below ``d_risk``; a target already inside latches at t = 0);
    the give-way deadline is the time the range reaches ``stage3_range``; the role is released, past and
    clear, once TCPA <= 0 and the range exceeds ``r_exit`` (clear_factor · R_min_eff).

    :param rel_speed: relative speed w in m/s (> 0).
    :param t_cpa: time of the CPA in s.
    :param d_cpa: DCPA in m (< d_risk and < stage3_range).
    :param config: the latch and stage ranges.
    :param r_exit: the past-and-clear range in m.
    :return: (latch, deadline, clear) times in s.
    """
    lead, s3, lag = _leads(rel_speed, d_cpa, config, r_exit)
    return max(0.0, t_cpa - lead), t_cpa - s3, t_cpa + lag


def _leads(rel_speed: float, d_cpa: float, config: ColregsConfig, r_exit: float) -> tuple[float, float, float]:
    """(latch → CPA, deadline → CPA, CPA → past and clear) durations in s of a straight-line encounter."""
    lead = math.sqrt(max(config.r_colregs**2 - d_cpa**2, 0.0)) / rel_speed
    s3 = math.sqrt(max(config.stage3_range**2 - d_cpa**2, 0.0)) / rel_speed
    lag = math.sqrt(max(r_exit**2 - d_cpa**2, 0.0)) / rel_speed
    return lead, s3, lag


def crossing(
    rng: np.random.Generator,
    own_speed: float = 5.0,
    route_length: float = 8000.0,
    jitter: bool = True,
    fourth: str = "overtaking",
    target_class: str = "viknes830",
    vessel_class: str = "viknes830",
    variant: str = "ordered",
    colregs_fraction: float = 0.0,
    colregs_config: ColregsConfig | None = None,
) -> ScenarioSpec:
    """The 5-ship crossing: own ship northbound on the area's centre line + 4 targets.

    Targets (in this order in ``targets``): ``head_on`` (course 180°, own speed; Rule 14), ``starboard``
    (from the east, course 270°, 0.9 × own speed; Rule 15, own ship give-way), ``port`` (from the west,
    course 090°, 0.9 × own speed; Rules 15/17, own ship stand-on) and ``overtaken`` (course 000° at 0.4 ×
    own speed, ahead; Rule 13, own ship give-way; ``fourth="overtaking"``) or ``overtaking`` (course 000°
    at 1.5 × own speed from astern; own ship stand-on; ``fourth="overtaken"``). The fourth ship shares the
    own ship's track line with the head-on ship, so it is offset to the own ship's port side or the two
    targets would collide with each other first.

    ``variant="ordered"`` (default): an order of manoeuvres that complies with every rule exists in every
    scenario. Times of the straight-line encounters (:func:`encounter_timing`, own ship holding course and
    speed; latch at ``r_colregs`` = 2500 m, deadline at ``stage3_range`` = 1100 m, past and clear at
    clear_factor·R_min_eff = 200 m: the small-craft set of ``colregs_config``)::

        W_open  = max(latch of every give-way role, past-and-clear of every stand-on role)
        W_close = min(deadline of every give-way role)
        W_close − W_open >= CROSSING_MIN_WINDOW (60 s)

    A single starboard turn of >= 30° begun in [W_open, W_close] and held until the head-on and starboard
    ships are past and clear satisfies Rules 8, 13–16 for the give-way encounters (head-on, starboard,
    overtaken: all latched by then, none at its deadline yet) and Rule 17 for the stand-on ones (all past
    and clear before it, the own ship having kept course and speed through them); no role latches after
    it. With relative speed w and DCPA d a role latches √(2500² − d²)/w before its CPA and reaches its
    deadline √(1100² − d²)/w before it: at 5 m/s own speed the windows [latch, deadline] are
    [CPA − 250 s, CPA − 110 s] head-on (w = 10 m/s), about [CPA − 372 s, CPA − 164 s] for a crosser
    (6.7 m/s, longer or shorter with the course jitter) and [CPA − 832 s, CPA − 363 s] for the overtaken
    ship (3 m/s). The schedule that meets the condition: the port crosser (stand-on) comes first and passes
    astern of the own ship at 300 m (250–350 m jittered: beyond R_min, so standing on is safe and needs
    no Rule 17(b) action, and beyond 2 R_min, so it is past and clear at its CPA; a ``give_way`` port
    crosser turns away and passes further off), ``CROSSING_GAP`` (60 s) before the head-on role latches;
    the CPA times of the starboard and overtaken ships put the middles of their windows on the middle of
    the head-on window (the shortest; the others contain it); the overtaking ship from astern
    (``fourth="overtaken"``, stand-on, 150 m to port) is past and clear ``CROSSING_GAP`` before the
    head-on latch too, or earlier where the room behind the own ship requires. The head-on CPA is as
    late as keeps the port crosser's latch 30 s after the start (709 s without jitter at the defaults,
    769 ± 40 s with it, whose margins it includes) and no later than the head-on ship's start inside the
    area allows (on short routes the port crosser then latches at the start). ``jitter`` shifts all CPA
    times by ±40 s together and each of the other three by ±20 s against its slot, turns the courses by
    up to ±5° (head-on, fourth) or ±20° (crossers; the slots follow the drawn courses), and moves the
    CPAs by U(0, 60) m (head-on and starboard, random side; fourth: 150 + U(0, 60) m to port) or ±50 m
    (port); every draw is checked against the condition and redrawn if it fails.

    ``variant="simultaneous"``: the paper's geometry (Chen et al. 2025, Sec. 4), unchanged: CPA times
    0.8, 0.9, 1.0, 1.1 T_mid (fourth ``overtaking``: ≈ 0.4 T_mid) with T_mid the time to mid-route,
    exact collision courses (DCPA 0 m; fourth 100 m to port) unless ``jitter`` (±5° / ±20° courses,
    ±40 s CPA times, +U(0, 60) m DCPA). Its manoeuvre windows overlap: the condition above never holds
    (the port crosser is still latched when the others must act), and in 33 % of jittered scenarios
    (2,000 seeds) there is not even a time for one turn after the head-on and starboard roles latch,
    before their deadlines and before the port crosser latches (median such window 24 s).

    :param own_speed: own speed in m/s (and the scale of the target speeds).
    :param route_length: start–goal distance (m), centred in the 10 km area.
    :param jitter: randomise courses, CPA times and distances within the same situations.
    :param fourth: ``"overtaking"`` (own ship overtakes) or ``"overtaken"`` (own ship is overtaken).
    :param variant: ``"ordered"`` or ``"simultaneous"``, see above.
    :param colregs_fraction: probability that each target has the behaviour ``give_way`` (COLREGs-following
        towards the own ship; from their side the head-on ship and the port crosser give way, the
        others stand on), else ``constant``; drawn after the geometry, which it does not change.
    :param colregs_config: the ranges the ordered schedule is built for; default :class:`ColregsConfig`.
    :return: the scenario; ``time_limit`` = 2 × route time.
    """
    own_speed = check_positive("own_speed", own_speed)
    route_length = check_positive("route_length", route_length)
    if route_length > 9000.0:
        raise ValueError(f"route_length: must be <= 9000 m to fit the 10 km area, got {route_length:g}")
    if fourth not in ("overtaking", "overtaken"):
        raise ValueError(f"fourth: must be 'overtaking' or 'overtaken', got {fourth!r}")
    if variant not in CROSSING_VARIANTS:
        raise ValueError(f"variant: must be one of {CROSSING_VARIANTS}, got {variant!r}")
    colregs_fraction = check_fraction("colregs_fraction", colregs_fraction)
    if colregs_config is not None and not isinstance(colregs_config, ColregsConfig):
        raise ValueError(f"colregs_config: must be a ColregsConfig or None, got {type(colregs_config).__name__}")
    area = DEFAULT_AREA
    start = np.array([5000.0 - route_length / 2, 5000.0])
    goal = np.array([5000.0 + route_length / 2, 5000.0])
    horizon = 2.0 * route_length / own_speed
    if variant == "simultaneous":
        targets = _crossing_simultaneous(rng, start, own_speed, route_length, jitter, fourth, target_class, horizon)
    else:
        cfg = colregs_config or ColregsConfig()
        targets = _crossing_ordered(rng, start, own_speed, jitter, fourth, target_class, vessel_class, horizon, cfg)
    kinds = draw_behaviours(rng, len(targets), {"give_way": colregs_fraction})
    targets = [dataclasses.replace(t, behaviour=k) for t, k in zip(targets, kinds)]
    return ScenarioSpec(
        name="crossing",
        own_ship=own_ship(start, goal, own_speed, vessel_class),
        area=area,
        targets=targets,
        time_limit=horizon,
    )


def _crossing_simultaneous(
    rng: np.random.Generator,
    start: np.ndarray,
    own_speed: float,
    route_length: float,
    jitter: bool,
    fourth: str,
    target_class: str,
    horizon: float,
) -> list[TargetSpec]:
    """The paper's crossing (the generator's geometry before the ordered variant existed, draw for draw)."""
    area = DEFAULT_AREA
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
            return targets
    raise GenerationError("could not draw a crossing whose targets keep clear of each other")


def _crossing_ordered(
    rng: np.random.Generator,
    start: np.ndarray,
    own_speed: float,
    jitter: bool,
    fourth: str,
    target_class: str,
    vessel_class: str,
    horizon: float,
    cfg: ColregsConfig,
) -> list[TargetSpec]:
    """The ordered crossing (see :func:`crossing`): draw, schedule, place, check the window; redraw on failure."""
    area = DEFAULT_AREA
    u = own_speed
    fourth_speed = 0.4 * u if fourth == "overtaking" else 1.5 * u
    fourth_name = "overtaken" if fourth == "overtaking" else "overtaking"
    # name, course (deg), speed, DCPA (m), side (+1 starboard / -1 port, see place_on_collision_course),
    # course jitter (deg), DCPA jitter: "side" = U(0, 60) m on a random side, "+" = + U(0, 60) m, "±" = ± 50 m
    plan = [
        ("head_on", 180.0, u, 0.0, 1, 5.0, "side"),
        ("starboard", 270.0, 0.9 * u, 0.0, 1, 20.0, "side"),
        # -1 puts the port crosser on the own ship's port side at the CPA, i.e. astern of her (its relative
        # velocity points south-east, never exactly east: the crosser is slower than the own ship).
        ("port", 90.0, 0.9 * u, 300.0, -1, 20.0, "±"),
        (fourth_name, 0.0, fourth_speed, 150.0, -1, 5.0, "+"),
    ]
    give_way = {"head_on", "starboard", "overtaken"}
    length_os = get_vessel_class(vessel_class).length
    r_exit = cfg.clear_factor * float(cfg.effective_distances(length_os, get_vessel_class(target_class).length)[2])
    j_all = _CROSSING_T_JITTER if jitter else 0.0
    j_slot = _CROSSING_SLOT_JITTER if jitter else 0.0
    h = np.array([1.0, 0.0])
    for _ in range(_MAX_TRIES):
        drawn = []
        for name, course_deg, speed, d_cpa, side, dc, dj in plan:
            course = math.radians(course_deg)
            if jitter:
                course += math.radians(rng.uniform(-dc, dc))
                if dj == "side":
                    side = int(rng.choice([-1, 1]))
                    d_cpa += rng.uniform(0.0, 60.0)
                elif dj == "+":
                    d_cpa += rng.uniform(0.0, 60.0)
                else:
                    d_cpa += rng.uniform(-50.0, 50.0)
            w = float(np.linalg.norm(speed * np.array([math.cos(course), math.sin(course)]) - u * h))
            drawn.append((name, course, speed, d_cpa, side, w, *_leads(w, d_cpa, cfg, r_exit)))
        shifts = rng.uniform(-1.0, 1.0, 4) * np.array([j_all, j_slot, j_slot, j_slot])
        ho, sb, port, last = drawn
        ho_lead, ho_s3 = ho[6], ho[7]
        # The head-on CPA: late enough for the port crosser to latch _CROSSING_START_MARGIN after the start (its
        # CPA comes CROSSING_GAP + its lag before the head-on latch), early enough to start inside the area.
        t_pref = _CROSSING_START_MARGIN + port[6] + CROSSING_GAP + port[8] + ho_lead + j_all + j_slot
        t_max = (area[1] - _CROSSING_EDGE - start[0]) / (2.0 * u) - j_all
        t_ho = min(t_pref, t_max) + shifts[0]
        mid = t_ho - 0.5 * (ho_lead + ho_s3)  # middle of the head-on window [latch, deadline]
        t_cpa = {
            "head_on": t_ho,
            "starboard": mid + 0.5 * (sb[6] + sb[7]) + shifts[1],
            "port": t_ho - ho_lead - CROSSING_GAP - port[8] + shifts[2],
        }
        if fourth_name == "overtaken":
            t_cpa[fourth_name] = mid + 0.5 * (last[6] + last[7]) + shifts[3]
        else:  # from astern: clear before the head-on latch, and no later than the room behind the own ship allows
            t_room = (start[0] - area[0] - _CROSSING_EDGE) / (fourth_speed - u)
            t_cpa[fourth_name] = min(t_ho - ho_lead - CROSSING_GAP - last[8] + shifts[3], t_room)
        if min(t_cpa.values()) <= 0.0:
            continue
        targets: list[TargetSpec] = []
        windows = []
        for name, course, speed, d_cpa, side, w, *_ in drawn:
            pos = place_on_collision_course(start, 0.0, u, course, speed, t_cpa[name], d_cpa, side)
            if not _inside(pos, area, _CROSSING_EDGE)[0] or _too_close(
                targets, pos, course, speed, horizon, CROSSING_TARGET_SEPARATION
            ):
                break
            targets.append(target(name, pos, float(wrap_to_pi(course)), speed, target_class))
            windows.append((name in give_way, *encounter_timing(w, t_cpa[name], d_cpa, cfg, r_exit)))
        else:
            gw = [wdw for wdw in windows if wdw[0]]
            so = [wdw for wdw in windows if not wdw[0]]
            w_open = max([wdw[1] for wdw in gw] + [wdw[3] for wdw in so])
            w_close = min(wdw[2] for wdw in gw)
            if w_close - w_open >= CROSSING_MIN_WINDOW:
                return targets
    raise GenerationError("could not draw an ordered crossing (window, area or target separation); "
                          "try variant='simultaneous'")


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
    colregs_fraction: float = 0.0,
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
    :param colregs_fraction: probability that each target has the behaviour ``give_way`` (it then takes its
        own share of the avoidance, as the roles give it), else ``constant``; default 0: the own ship alone
        must avoid. Drawn after the geometry, which it does not change.
    :return: the scenario; ``time_limit`` = 2 × route time.
    """
    area = check_area(area)
    colregs_fraction = check_fraction("colregs_fraction", colregs_fraction)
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
    kinds = draw_behaviours(rng, len(targets), {"give_way": colregs_fraction})
    targets = [dataclasses.replace(t, behaviour=b) for t, b in zip(targets, kinds)]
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
    "CROSSING_MIN_WINDOW",
    "CROSSING_VARIANTS",
    "GENERATORS",
    "GenerationError",
    "crossing",
    "dynamic",
    "encounter_timing",
    "generate",
    "random_encounter",
    "static",
    "water_connected",
]
