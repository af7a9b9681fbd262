"""Validated building blocks shared by the scenario generators (own-ship and target specs, option checks)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from sb3_colregs.units import check_positive
from sb3_colregs.world.spec import OwnShipSpec, TargetSpec

Area = tuple[float, float, float, float]

__all__ = ["Area", "bearing", "check_area", "check_positive", "check_range", "own_ship", "target"]


def check_range(name: str, value: Sequence[float], lo: float = 0.0) -> tuple[float, float]:
    if len(value) != 2 or not all(math.isfinite(v) for v in value) or not (lo <= value[0] <= value[1]):
        raise ValueError(f"{name}: must be (min, max) with {lo:g} <= min <= max, got {value!r}")
    return float(value[0]), float(value[1])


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


def target(name: str, pos: np.ndarray, course: float, speed: float, vessel_class: str) -> TargetSpec:
    return TargetSpec(
        name=name,
        vessel_class=vessel_class,
        north=float(pos[0]),
        east=float(pos[1]),
        course=float(course),
        speed=float(speed),
    )
