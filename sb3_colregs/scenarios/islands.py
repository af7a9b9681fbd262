"""Random island generation for training scenarios.

Each island is star-shaped around its centre: the coastline radius is a smooth random function of the
polar angle, ``ρ(θ) = r · (1 + Σ_{k=1..K} a_k cos(kθ + φ_k))`` with ``Σ |a_k| ≤ roughness < 1``, so
``ρ > 0`` everywhere and the polygon is simple (a single-valued positive radius function cannot
self-intersect). Higher harmonics get amplitudes ∝ 1/k, which keeps the outline smooth but irregular.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import shapely
from shapely.geometry import Point, Polygon

#: Harmonics of the radius function.
N_HARMONICS: int = 6


def _star_polygon(
    rng: np.random.Generator, centre: np.ndarray, radius: float, n_vertices: int, roughness: float
) -> Polygon:
    k = np.arange(1, N_HARMONICS + 1)
    amp = rng.uniform(0.0, 1.0, N_HARMONICS) / k
    amp *= roughness / amp.sum()
    phase = rng.uniform(0.0, 2.0 * math.pi, N_HARMONICS)
    theta = np.linspace(0.0, 2.0 * math.pi, n_vertices, endpoint=False)
    rho = radius * (1.0 + (amp[:, None] * np.cos(k[:, None] * theta[None] + phase[:, None])).sum(axis=0))
    return Polygon(np.column_stack([centre[0] + rho * np.cos(theta), centre[1] + rho * np.sin(theta)]))


def random_islands(
    rng: np.random.Generator,
    area: tuple[float, float, float, float],
    n_islands: int,
    radius_range: tuple[float, float] = (150.0, 600.0),
    keep_clear: Sequence[tuple[Sequence[float], float]] = (),
    min_gap: float = 200.0,
    n_vertices: int = 48,
    roughness: float = 0.35,
    max_tries: int = 200,
) -> list[Polygon]:
    """Non-overlapping irregular islands inside ``area`` that stay out of the keep-clear discs.

    Centres are drawn uniformly so that the whole island lies inside the area; a candidate is rejected
    if it comes within ``min_gap`` of an accepted island or touches a keep-clear disc. Deterministic for
    a given generator state.

    :param rng: the random generator (the only source of randomness).
    :param area: ``(north_min, north_max, east_min, east_max)`` in m.
    :param n_islands: number of islands (≥ 0).
    :param radius_range: ``(min, max)`` mean island radius in m, ``0 < min ≤ max``.
    :param keep_clear: ``[((north, east), radius), ...]`` discs no island may touch (start, goal).
    :param min_gap: minimum water gap between islands in m (≥ 0).
    :param n_vertices: polygon vertices per island (≥ 8).
    :param roughness: relative radius variation in [0, 1).
    :param max_tries: candidates per island before giving up.
    :return: the islands as shapely polygons in (north, east) coordinates.
    :raises ValueError: on a bad argument or when the islands cannot be placed.
    """
    n0, n1, e0, e1 = (float(a) for a in area)
    if not (n0 < n1 and e0 < e1):
        raise ValueError(f"area must satisfy north_min < north_max and east_min < east_max, got {area}")
    if int(n_islands) != n_islands or n_islands < 0:
        raise ValueError(f"n_islands must be an integer ≥ 0, got {n_islands}")
    r_lo, r_hi = (float(r) for r in radius_range)
    if not (0.0 < r_lo <= r_hi):
        raise ValueError(f"radius_range must satisfy 0 < min ≤ max (m), got {radius_range}")
    if not 0.0 <= roughness < 1.0:
        raise ValueError(f"roughness must be in [0, 1), got {roughness}")
    outer = r_hi * (1.0 + roughness)  # no vertex is farther than this from its centre
    if 2.0 * outer >= min(n1 - n0, e1 - e0):
        raise ValueError(f"radius_range max {r_hi} m (x{1 + roughness:.2f} roughness) does not fit the area {area}")
    if not (math.isfinite(min_gap) and min_gap >= 0.0):
        raise ValueError(f"min_gap must be a finite number ≥ 0 (m), got {min_gap}")
    if n_vertices < 8:
        raise ValueError(f"n_vertices must be ≥ 8, got {n_vertices}")
    if max_tries < 1:
        raise ValueError(f"max_tries must be ≥ 1, got {max_tries}")
    discs = []
    for k, (pt, radius) in enumerate(keep_clear):
        if not (math.isfinite(radius) and radius >= 0.0):
            raise ValueError(f"keep_clear[{k}] radius must be a finite number ≥ 0 (m), got {radius}")
        discs.append((np.asarray(pt, dtype=np.float64).reshape(2), float(radius)))

    islands: list[Polygon] = []
    bounds: list[tuple[np.ndarray, float]] = []  # (centre, outer radius) of accepted islands
    for _ in range(int(n_islands)):
        for _ in range(max_tries):
            radius = rng.uniform(r_lo, r_hi)
            r_out = radius * (1.0 + roughness)
            centre = np.array([rng.uniform(n0 + r_out, n1 - r_out), rng.uniform(e0 + r_out, e1 - r_out)])
            poly = _star_polygon(rng, centre, radius, n_vertices, roughness)
            if _clear(poly, centre, r_out, discs, bounds, islands, min_gap):
                islands.append(poly)
                bounds.append((centre, r_out))
                break
        else:
            raise ValueError(
                f"could not place n_islands={n_islands} islands in {max_tries} tries each (placed {len(islands)}); "
                "reduce n_islands, radius_range or min_gap"
            )
    return islands


def _clear(
    poly: Polygon,
    centre: np.ndarray,
    r_out: float,
    discs: list[tuple[np.ndarray, float]],
    bounds: list[tuple[np.ndarray, float]],
    islands: list[Polygon],
    min_gap: float,
) -> bool:
    """Whether ``poly`` keeps out of every disc and ``min_gap`` from every island (bounding circles first)."""
    for pt, radius in discs:
        gap = float(np.hypot(*(pt - centre)))
        if gap <= r_out + radius and shapely.distance(poly, Point(pt)) <= radius:
            return False
    for (c, r), other in zip(bounds, islands):
        if float(np.hypot(*(c - centre))) <= r_out + r + min_gap and shapely.distance(poly, other) < min_gap:
            return False
    return True
