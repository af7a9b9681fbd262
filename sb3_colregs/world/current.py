"""Ocean current field: a uniform current plus Lamb–Oseen vortices.

A Lamb–Oseen vortex of circulation Γ and core radius r_c has the purely tangential velocity

    v_θ(r) = Γ / (2π r) · (1 − exp(−r² / r_c²)),

(Lamb, *Hydrodynamics*, 1932, §334a; Oseen 1912). Sign convention in NED: a positive Γ rotates
positively about the down axis, i.e. **clockwise seen from above** (north → east → south → west), the
same sense as a positive heading change. With ``(Δn, Δe)`` the offset from the vortex centre the
velocity is ``v_θ(r)/r · (−Δe, Δn)``.

Peak speed: d/dr [(1 − e^{−x})/r] = 0 with x = r²/r_c² gives e^x = 1 + 2x, so x* = 1.25643 and
r* = √x*·r_c ≈ 1.12091 r_c with v_max = Γ/(2π r_c) · (1 − e^{−x*})/√x* ≈ 0.638 · Γ/(2π r_c).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from numbers import Real
from typing import Any

import numpy as np


def _peak_x() -> float:
    """Root x* > 0 of e^x = 1 + 2x (Newton from x = 1.3; the function is convex there)."""
    x = 1.3
    for _ in range(50):
        x -= (math.exp(x) - 1.0 - 2.0 * x) / (math.exp(x) - 2.0)
    return x


#: x* = (r*/r_c)² at the peak of the Lamb–Oseen speed profile.
PEAK_X: float = _peak_x()
#: r*/r_c ≈ 1.12091.
PEAK_RADIUS_RATIO: float = math.sqrt(PEAK_X)
#: v_max / (Γ/(2π r_c)) ≈ 0.63817.
PEAK_SPEED_FACTOR: float = (1.0 - math.exp(-PEAK_X)) / math.sqrt(PEAK_X)


@dataclass(frozen=True)
class Vortex:
    """A Lamb–Oseen vortex.

    :param north: centre north in m.
    :param east: centre east in m.
    :param circulation: Γ in m²/s; positive = clockwise seen from above.
    :param core_radius: r_c in m (> 0).
    """

    north: float
    east: float
    circulation: float
    core_radius: float

    def __post_init__(self) -> None:
        # The scenario spec holds Vortex objects directly, so this is also the validation of scenario files:
        # reject what YAML can produce by mistake (bools, strings) and store plain floats.
        for name in ("north", "east", "circulation", "core_radius"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(value):
                raise ValueError(f"{name}: must be a finite number, got {value!r}")
            object.__setattr__(self, name, float(value))
        if self.core_radius <= 0.0:
            raise ValueError(f"core_radius: must be > 0 (m), got {self.core_radius!r}")

    def tangential_speed(self, r: np.ndarray | float) -> np.ndarray:
        """v_θ(r) = Γ/(2π r)·(1 − exp(−r²/r_c²)) (signed; 0 at r = 0)."""
        r = np.asarray(r, dtype=np.float64)
        safe = np.where(r > 0.0, r, 1.0)
        core = -np.expm1(-((r / self.core_radius) ** 2))
        return np.where(r > 0.0, self.circulation / (2.0 * math.pi * safe) * core, 0.0)

    @property
    def peak_speed(self) -> float:
        """max_r |v_θ(r)|, reached at r = 1.12091·r_c."""
        return abs(self.circulation) / (2.0 * math.pi * self.core_radius) * PEAK_SPEED_FACTOR


@dataclass
class CurrentField:
    """Uniform current plus Lamb–Oseen vortices (superposition).

    :param uniform: ``(c_north, c_east)`` in m/s.
    :param vortices: the vortices.
    """

    uniform: tuple[float, float] = (0.0, 0.0)
    vortices: Sequence[Vortex] = field(default_factory=list)

    def __post_init__(self) -> None:
        u = tuple(float(c) for c in self.uniform)
        if len(u) != 2 or not all(math.isfinite(c) for c in u):
            raise ValueError(f"CurrentField.uniform must be 2 finite numbers (m/s), got {self.uniform}")
        self.uniform = u  # type: ignore[assignment]
        self.vortices = list(self.vortices)
        for k, v in enumerate(self.vortices):
            if not isinstance(v, Vortex):
                raise ValueError(f"CurrentField.vortices[{k}] must be a Vortex, got {type(v).__name__}")
        self._u = np.array(u)
        self._cn = np.array([v.north for v in self.vortices])
        self._ce = np.array([v.east for v in self.vortices])
        self._k = np.array([v.circulation / (2.0 * math.pi) for v in self.vortices])
        self._inv_rc2 = np.array([1.0 / v.core_radius**2 for v in self.vortices])

    @classmethod
    def none(cls) -> CurrentField:
        """No current."""
        return cls()

    @property
    def is_zero(self) -> bool:
        """True when the field is identically zero."""
        return not self.vortices and self.uniform == (0.0, 0.0)

    def velocity(self, points: Any) -> np.ndarray:
        """Current velocity at points.

        :param points: (m, 2) positions (north, east) in m.
        :return: (m, 2) velocities (north, east) in m/s, a new array.
        """
        pts = np.asarray(points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise ValueError(f"points must have shape (m, 2) (north, east), got {pts.shape}")
        out = np.empty_like(pts)
        out[:] = self._u
        if self.vortices:
            dn = pts[:, 0:1] - self._cn  # (m, V)
            de = pts[:, 1:2] - self._ce
            # v_θ/r = Γ/(2π)·(1 − e^{−r²/r_c²})/r², whose limit at r → 0 is Γ/(2π r_c²): expm1 keeps full
            # precision for tiny r², and flooring r² at 1e-200 gives exactly that limit at the centre.
            r2 = np.maximum(dn * dn + de * de, 1e-200)
            g = -np.expm1(-r2 * self._inv_rc2)
            g *= self._k
            g /= r2
            out[:, 0] -= (g * de).sum(axis=1)
            out[:, 1] += (g * dn).sum(axis=1)
        return out

    def max_speed(self, area: tuple[float, float, float, float] | None = None) -> float:
        """Upper bound of |c| over the area (everywhere when ``area`` is None).

        Proof: |c| ≤ |u| + Σ |v_i| (triangle inequality). Each |v_i| depends only on the distance r to its
        centre and is increasing for r < r* and decreasing beyond (unimodal profile), so over the area it is
        at most |v_θ| at r* clamped to [r_min, r_max], the nearest and farthest distances from the centre to
        the area rectangle; without an area, at most the peak speed.

        :param area: ``(north_min, north_max, east_min, east_max)`` in m, or None.
        :return: the bound in m/s.
        """
        bound = math.hypot(*self.uniform)
        for v in self.vortices:
            if area is None:
                bound += v.peak_speed
                continue
            n0, n1, e0, e1 = area
            dn_near = max(n0 - v.north, 0.0, v.north - n1)
            de_near = max(e0 - v.east, 0.0, v.east - e1)
            r_min = math.hypot(dn_near, de_near)
            r_max = math.hypot(max(abs(v.north - n0), abs(v.north - n1)), max(abs(v.east - e0), abs(v.east - e1)))
            r = min(max(PEAK_RADIUS_RATIO * v.core_radius, r_min), r_max)
            bound += abs(float(v.tangential_speed(r)))
        return bound

    def on_grid(self, chart: Any) -> np.ndarray:
        """Current at every cell centre of a chart (for the current-aware planner).

        :param chart: any object with ``shape`` and ``cell_center(rows, cols)`` (a :class:`~.chart.Chart`).
        :return: (rows, cols, 2) velocities (north, east) in m/s.
        """
        rows, cols = chart.shape
        rr, cc = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
        return self.velocity(chart.cell_center(rr.ravel(), cc.ravel())).reshape(rows, cols, 2)
