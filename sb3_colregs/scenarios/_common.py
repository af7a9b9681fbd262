"""Validated building blocks shared by the scenario generators (own-ship and target specs, option checks)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from sb3_colregs.units import check_positive
from sb3_colregs.world.spec import OwnShipSpec, TargetSpec

Area = tuple[float, float, float, float]

__all__ = [
    "Area",
    "bearing",
    "check_area",
    "check_fraction",
    "check_positive",
    "check_range",
    "draw_behaviours",
    "own_ship",
    "target",
]


def check_range(name: str, value: Sequence[float], lo: float = 0.0) -> tuple[float, float]:
    if len(value) != 2 or not all(math.isfinite(v) for v in value) or not (lo <= value[0] <= value[1]):
        raise ValueError(f"{name}: must be (min, max) with {lo:g} <= min <= max, got {value!r}")
    return float(value[0]), float(value[1])


def check_fraction(name: str, value: float) -> float:
    """A share in [0, 1] (e.g. the fraction of targets with one behaviour)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)) or not 0.0 <= value <= 1.0:
        raise ValueError(f"{name}: must be a number in [0, 1], got {value!r}")
    return float(value)


def draw_behaviours(rng: np.random.Generator, n: int, shares: dict[str, float]) -> list[str]:
    """Behaviour of each of ``n`` targets: independently ``kind`` with probability ``shares[kind]``, else constant.

    One uniform draw per target, in target order; none at all when every share is 0, so that a generator
    with only constant targets draws exactly what it drew before behaviour mixes existed.

    :param rng: random generator.
    :param n: number of targets.
    :param shares: probability per behaviour kind (summing to at most 1); the rest is ``"constant"``.
    :return: one behaviour kind per target.
    """
    total = sum(shares.values())
    if total > 1.0 + 1e-12:
        raise ValueError(f"behaviour fractions must sum to at most 1, got {total:g} ({shares})")
    if n == 0 or total == 0.0:
        return ["constant"] * n
    kinds = list(shares)
    edges = np.cumsum([shares[k] for k in kinds])
    idx = np.searchsorted(edges, rng.random(n), side="right")  # u < edges[0] -> kinds[0], ...
    return [kinds[i] if i < len(kinds) else "constant" for i in idx]


def check_area(area: Sequence[float]) -> Area:
    if len(area) != 4 or not (area[0] < area[1] and area[2] < area[3]):
        raise ValueError(f"area: must be (north_min, north_max, east_min, east_max) increasing, got {area!r}")
    return tuple(float(a) for a in area)  # type: ignore[return-value]


def bearing(a: np.ndarray, b: np.ndarray) -> float:
    return float(math.atan2(b[1] - a[1], b[0] - a[0]))


def own_ship(start: np.ndarray, goal: np.ndarray, speed: float, vessel_class: str) -> OwnShipSpec:
    return OwnShipSpec(
        start=(float(start[0]), float(start[1])),
        heading=bearing(start, goal),
        speed=speed,
        goal=(float(goal[0]), float(goal[1])),
        vessel_class=vessel_class,
    )


def target(
    name: str,
    pos: np.ndarray,
    course: float,
    speed: float,
    vessel_class: str,
    behaviour: str = "constant",
    waypoints: np.ndarray | None = None,
) -> TargetSpec:
    return TargetSpec(
        name=name,
        vessel_class=vessel_class,
        north=float(pos[0]),
        east=float(pos[1]),
        course=float(course),
        speed=float(speed),
        behaviour=behaviour,
        waypoints=None if waypoints is None else [(float(n), float(e)) for n, e in waypoints],
    )
